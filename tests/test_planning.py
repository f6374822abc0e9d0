"""``carmkin plan`` and the planning package: the certified motion check against dense checks, detours where
the direct interpolation touches the table, every time profile within every limit (recomputed from the
rows), an independent dense re-check of whole trajectories (python-fcl), and refusals of bad input."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from carmkin.cli.main import main
from carmkin.crosscheck.fcl_engine import FclCarmTable
from carmkin.kinematics.robot import CarmTable
from carmkin.planning.motion import MotionChecker
from carmkin.planning.timing import PROFILES, JointLimits, time_edge

NEAR = {"CV": 0.0, "CL": -0.3}  # planning.view_position: every named view free at 9 DoF
FAR = {"CV": 0.1, "CL": 0.0, "TV": 0.2, "TL": 0.35, "TT": -0.1}  # AP there -> lateral: the direct motion hits
SUBSTEPS = 20  # the re-check's points per row interval: far finer than the 0.05 s rows the planner writes


def free_pairs(robot, motion, n, seed, margin=0.005):
    q = robot.sample_uniform(np.random.default_rng(seed), 6 * n)
    free = q[[motion.clearance(x) > margin for x in q]]
    return list(zip(free[0 : 2 * n : 2], free[1 : 2 * n : 2]))


def test_pair_rates_bound_how_fast_every_distance_changes(robots):
    robot = robots[9]
    motion = MotionChecker(robot)
    rng = np.random.default_rng(3)
    worst = 0.0
    for q in robot.sample_uniform(rng, 40):
        step = rng.normal(size=robot.nq) * 1e-3
        before = motion.checker.pair_distances(q)
        after = motion.checker.pair_distances(np.clip(q + step, robot.lower, robot.upper))
        moved = np.clip(q + step, robot.lower, robot.upper) - q
        worst = max(worst, float(np.max(np.abs(after - before) / (motion.rates @ np.abs(moved) + 1e-15))))
    assert 0.0 < worst <= 1.0  # a distance never changes faster than its bound


def test_a_certified_motion_keeps_half_the_floor_everywhere_and_a_blocked_one_is_near(robots):
    robot = robots[9]
    motion, floor = MotionChecker(robot), 0.005
    verdicts = {"certified": 0, "blocked": 0}
    for qa, qb in free_pairs(robot, motion, 40, seed=11):
        check = motion.check(qa, qb, floor)
        dense = min(motion.clearance(qa + s * (qb - qa)) for s in np.linspace(0.0, 1.0, 300))
        if check.certified:
            verdicts["certified"] += 1
            assert dense >= floor / 2
        else:
            assert check.blocked and check.min_clearance_m < floor
            verdicts["blocked"] += 1
    assert verdicts["certified"] >= 5 and verdicts["blocked"] >= 5  # both branches ran


def view_file(path, rows):
    frame = pd.DataFrame([{"view": name, **position} for name, position in rows])
    frame.to_csv(path, index=False)
    return path


def plan(tmp_path, dof, rows, *extra, name="tour"):
    waypoints = view_file(tmp_path / f"{name}.csv", rows) if not isinstance(rows, type(tmp_path)) else rows
    out = tmp_path / f"{name}_trajectory.csv"
    args = [
        "plan",
        "--dof",
        str(dof),
        "--input",
        str(waypoints),
        "--output",
        str(out),
        "--no-progress",
        *extra,
    ]
    assert main(args) == 0
    return pd.read_csv(out), pd.read_csv(out.with_suffix(".segments.csv"))


def recheck(robot: CarmTable, trajectory: pd.DataFrame) -> np.ndarray:
    """python-fcl contact flags along the whole trajectory, SUBSTEPS points per row interval (each segment's
    rows lie on straight edges in joint space, so joint interpolation between rows is the motion itself)."""
    q = robot.to_si(trajectory[list(robot.codes)].to_numpy())
    s = np.linspace(0.0, 1.0, SUBSTEPS, endpoint=False)
    dense = (q[:-1, None] + s[None, :, None] * (q[1:] - q[:-1])[:, None]).reshape(-1, robot.nq)
    flags, _ = FclCarmTable(robot.dof).collides(np.vstack([dense, q[-1:]]))
    return flags


def test_a_tour_of_the_named_views_at_9_dof_stays_within_limits_and_off_the_table(tmp_path, robots):
    robot = robots[9]
    views = ["AP", "LAO30", "LAO45", "lateral", "RAO30", "RAO45", "cranial20", "caudal20", "AP"]
    trajectory, segments = plan(tmp_path, 9, [(v, NEAR) for v in views] + [("lateral", FAR), ("AP", NEAR)])
    assert list(segments["status"]) != [] and (segments["status"] != "failed").all(), segments["reason"]
    assert "planned" in set(segments["status"])  # AP -> lateral at another table position: a detour
    q = robot.to_si(trajectory[list(robot.codes)].to_numpy())
    assert robot.within_limits(q, tol=1e-12).all()
    assert not recheck(robot, trajectory).any()
    assert (trajectory["clearance_mm"] > 0).all() and (trajectory["pose_convention"].nunique() == 1)


def test_the_planner_detours_where_the_direct_interpolation_touches_the_table(tmp_path, robots):
    robot = robots[9]
    trajectory, segments = plan(tmp_path, 9, [("AP", NEAR), ("lateral", FAR)])
    assert list(segments["status"]) == ["planned"] and segments.loc[0, "vertices"] > 2
    ends = robot.to_si(trajectory[list(robot.codes)].to_numpy()[[0, -1]])
    straight = ends[0] + np.linspace(0, 1, 2000)[:, None] * (ends[1] - ends[0])
    assert FclCarmTable(9).collides(straight)[0].any()  # the authors' interpolation would hit the table
    assert not recheck(robot, trajectory).any()  # the planned motion does not


@pytest.mark.parametrize("profile", PROFILES)
def test_every_profile_keeps_every_joint_within_its_limits(tmp_path, robots, profile):
    robot = robots[9]
    trajectory, segments = plan(
        tmp_path, 9, [("AP", NEAR), ("lateral", FAR), ("RAO30", NEAR)], "--profile", profile
    )
    from carmkin.config import compose
    from carmkin.planning.planner import joint_limits
    from carmkin.planning.settings import planning
    from carmkin.settings import Params

    limits = joint_limits(robot, planning(Params(compose([]))))
    t = trajectory["t_s"].to_numpy()
    q = robot.to_si(trajectory[list(robot.codes)].to_numpy())
    v = robot.to_si(trajectory[[f"v_{c}" for c in robot.codes]].to_numpy())
    a = robot.to_si(trajectory[[f"a_{c}" for c in robot.codes]].to_numpy())
    slack = 1 + 1e-6
    assert (np.abs(v) <= limits.velocity * slack).all() and (np.abs(a) <= limits.acceleration * slack).all()
    dt = np.diff(t)
    rate = np.diff(q, axis=0) / dt[:, None]  # velocities recomputed from the rows: mean over each interval
    assert (np.abs(rate) <= limits.velocity * slack).all()
    steady = (dt[1:] > 1e-9) & (dt[:-1] > 1e-9)
    mid = (t[2:] - t[:-2]) / 2
    accel = np.diff(rate, axis=0)[steady] / mid[steady, None]
    assert (np.abs(accel) <= limits.acceleration * slack).all()
    assert (segments["duration_s"] >= segments["time_optimal_s"] * (1 - 1e-3)).all()
    if profile in ("time_optimal", "trapezoidal"):
        assert np.allclose(segments["duration_s"], segments["time_optimal_s"], rtol=0.01)


def test_topp_ra_and_the_closed_form_trapezoid_agree_on_a_straight_edge():
    limits = JointLimits(np.array([0.1, 0.2, 0.3]), np.array([0.2, 0.3, 0.5]), np.array([0.8, 1.2, 2.0]))
    qa, qb = np.array([0.0, 0.1, 0.2]), np.array([0.5, -0.3, 0.9])
    optimal, trapezoid = (time_edge(qa, qb, limits, p) for p in ("time_optimal", "trapezoidal"))
    assert trapezoid.duration == pytest.approx(5.5)  # 0.5 m at 0.1 m/s after a 0.5 s ramp each way
    assert optimal.duration == pytest.approx(trapezoid.duration, rel=1e-3)
    t = np.linspace(0, optimal.duration, 50)
    assert np.allclose(
        optimal.sample(t)[0], trapezoid.sample(t * trapezoid.duration / optimal.duration)[0], atol=2e-3
    )


def test_plan_reports_an_unreachable_waypoint_as_a_failed_segment(tmp_path, cli_robots):
    robot = cli_robots[5]
    poses = robot.fk(robot.to_si(np.array([[0.02, 0.0, 0.05, 0.0, 0.0], [0.02, 0.0, 0.05, 0.0, 5.0]])))
    frame = pd.DataFrame(poses.as_components(), columns=["tx", "ty", "tz", "rx", "ry", "rz"])
    frame.loc[2] = frame.loc[1]
    frame.loc[1] = frame.loc[0] + [0, 0, 0.5, 0, 0, 0]  # 0.5 m along the table: beyond a 5-DoF C-arm
    frame.to_csv(tmp_path / "poses.csv", index=False)
    _, segments = plan(tmp_path, 5, tmp_path / "poses.csv", name="poses")
    assert list(segments["status"]) == ["failed", "direct"] and "unreachable" in segments.loc[0, "reason"]
    assert segments.loc[1, "from"] == "row 1"  # the next segment starts where the arm is


#: Bad waypoint files and options, each refused with exit 2 and its message, nothing written; the flag says
#: whether the refusal comes after the patient is loaded (a bad option or --start: before).
@pytest.mark.parametrize(
    "content, extra, message, after_patient",
    [
        ("view\nAP\nsideways\n", [], "row 2, column 'view': unknown view 'sideways'", True),
        ("view,CV\nAP,0.9\nRAO30,0\n", [], "row 1: view 'AP' at", True),
        ("view,TL\nAP,0\n", [], "unknown columns ['TL']", True),
        ("view\nAP\n", [], "one waypoint and no --start", True),
        ("view\nAP\nRAO30\n", ["--start", "0,0,0"], "expected 5 numbers", False),
        ("view\nAP\nRAO30\n", ["--start", "0.9,0,0,0,0"], "CV = 0.9 is outside", False),
        ("view\nAP\nRAO30\n", ["--start", "0.23,0,0.075,0,30"], "touches the table", True),
        ("view\nAP\nRAO30\n", ["--profile", "fast"], "unknown time profile", False),
        ("a,b\n1,2\n", [], "a waypoint file has a 'view' column", True),
    ],
)
def test_plan_refuses_bad_input_before_any_work(tmp_path, capsys, content, extra, message, after_patient):
    source, out = tmp_path / "waypoints.csv", tmp_path / "out.csv"
    source.write_text(content)
    args = ["plan", "--dof", "5", "--input", str(source), "--output", str(out), "--no-progress", *extra]
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert message in err
    assert ("carmkin: patient " in err) == after_patient, err
    assert not out.exists() and not out.with_suffix(".segments.csv").exists()
