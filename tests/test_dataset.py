"""Dataset generation: labels, poses and IK labels are right, and the same seed gives the same bytes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from carmkin.choices import DOF_CONFIGURATIONS, POSE_COMPONENTS
from carmkin.data.generation import generate, summarise
from carmkin.data.samples import IK_LABELLED, ik_column, read_samples, sample_columns
from carmkin.errors import CarmkinError, InputDataError
from carmkin.files import sha256_file, write_parquet
from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.redundancy import RedundancyResolver
from carmkin.kinematics.robot import CarmTable
from carmkin.settings import UNIFORM, GenerationSettings, Sampling
from tests.conftest import IK_PREFERRED, IK_WEIGHTS, rule_from_configurations, solver_settings


def settings(dof=9, n_free=250, seed=1, workers=1, batch_size=128):
    conf = solver_settings()  # the IK labels' analytic IK as conf/ sets it
    return GenerationSettings(
        dof=dof,
        joints=DOF_CONFIGURATIONS[dof],
        n_free=n_free,
        seed=seed,
        batch_size=batch_size,
        near_margin_mm=20.0,
        ik_preferred=IK_PREFERRED,
        ik_weights=IK_WEIGHTS,
        search_candidates=conf.search_candidates,
        search_seed=conf.seed,
        search_evaluations=conf.search_evaluations,
        tol_mm=conf.tol_mm,
        tol_deg=conf.tol_deg,
        pose_convention="zyx",
        workers=workers,
        sampling=UNIFORM,
    )


def lattice(levels: int, centred: bool = False) -> Sampling:
    return Sampling("lattice", levels, centred, {}, {}, 0.0, {}, 0)


@pytest.fixture(scope="module")
def nine_dof():
    return generate(settings(), progress=False)


def test_counts_labels_and_columns(nine_dof):
    frame = nine_dof.frame
    assert list(frame.columns) == sample_columns(9)
    assert (frame["label"] == "free").sum() == 250
    assert frame["label"].iloc[-1] == "free"  # drawing stopped at the target
    assert frame["sample"].tolist() == list(range(len(frame)))
    colliding = frame["label"] == "colliding"
    assert colliding.any() and (frame["label"] == "near").any()
    assert frame.loc[colliding, "clearance_mm"].isna().all()
    assert (frame.loc[frame["label"] == "near", "clearance_mm"] < 20.0).all()
    assert (frame.loc[frame["label"] == "free", "clearance_mm"] >= 20.0).all()
    summary = summarise(nine_dof, settings())
    assert summary["counts"]["free"] == 250 and summary["n_drawn"] == len(frame)
    assert 0.3 < summary["collision_rate"] < 0.6


def test_poses_and_ik_labels_are_consistent(robots, nine_dof):
    robot, frame = robots[9], nine_dof.frame
    q = robot.to_si(frame[list(robot.codes)].to_numpy())
    assert np.allclose(robot.fk(q).as_components(), frame[list(POSE_COMPONENTS)].to_numpy(), atol=1e-9)
    ok = frame["ik_status"].isin(IK_LABELLED)
    assert ok.sum() > 0.9 * 250
    assert set(frame.loc[frame["label"] != "free", "ik_status"]) == {""}
    q_ik_cols = [ik_column(c) for c in robot.codes]
    assert frame.loc[~ok, q_ik_cols].isna().all().all()
    q_ik = robot.to_si(frame.loc[ok, q_ik_cols].to_numpy())
    pose_ik = robot.fk(q_ik).as_components()
    pose = frame.loc[ok, list(POSE_COMPONENTS)].to_numpy()
    assert np.abs(pose_ik[:, :3] - pose[:, :3]).max() < 1e-9
    assert np.abs((pose_ik[:, 3:] - pose[:, 3:] + 180) % 360 - 180).max() < 1e-7
    assert robot.within_limits(q_ik).all()


def test_ik_labels_are_the_rule_where_free_else_the_searchs_free_solution(robots, nine_dof):
    """One code path: the closed form of the pose equals the labels computed from q (Pinocchio Jacobian at
    q, the same QP) to 1e-12 where the rule's solution is free; elsewhere the label is a free solution of
    the same pose costing at least the rule's optimum, and the summary counts them."""
    robot, frame = robots[9], nine_dof.frame
    resolver = RedundancyResolver(robot, IK_PREFERRED, IK_WEIGHTS)
    checker = CollisionChecker(robot)
    free = frame[frame["label"] == "free"]
    q = robot.to_si(free[list(robot.codes)].to_numpy())
    q_ik = robot.to_si(free[[ik_column(c) for c in robot.codes]].to_numpy())
    rule, resolved = rule_from_configurations(robot, resolver, q)
    assert resolved.all()
    status = free["ik_status"].to_numpy()
    ruled = status == "ok"
    assert np.abs(q_ik[ruled] - rule[ruled]).max() < 1e-12
    searched = status == "searched"
    assert 0 < searched.sum() < 0.2 * len(free)  # the rule's solution comes within 20 mm of the table
    report = checker.check(rule[searched])
    assert np.all(report.collides | (report.clearance_m < 0.020))  # the rule's one is not free ...
    report = checker.check(q_ik[searched])
    assert np.all(~report.collides & (report.clearance_m >= 0.020))  # ... the label is
    assert np.all(resolver.cost(q_ik[searched]) >= resolver.cost(rule[searched]) - 1e-12)
    assert np.allclose(
        robot.fk(q_ik[searched]).as_components(), robot.fk(q[searched]).as_components(), atol=1e-9
    )
    summary = summarise(nine_dof, settings())["ik"]
    assert summary["searched"] == searched.sum()
    assert summary["resolved"] == ruled.sum() + searched.sum()
    assert sum(summary["failed"].values()) == len(free) - summary["resolved"]


def test_same_seed_same_bytes_whatever_the_worker_count(tmp_path, nine_dof):
    again = generate(settings(workers=2), progress=False)
    other_seed = generate(settings(seed=2), progress=False)
    paths = [
        write_parquet(tmp_path / f"{name}.parquet", result.frame)
        for name, result in (("one", nine_dof), ("two", again), ("other", other_seed))
    ]
    hashes = [sha256_file(p) for p in paths]
    assert hashes[0] == hashes[1]
    assert hashes[0] != hashes[2]


def test_target_smaller_than_a_batch_cuts_the_batch():
    small = generate(dataclasses.replace(settings(dof=5), n_free=7), progress=False)
    assert (small.frame["label"] == "free").sum() == 7
    assert len(small.frame) < 128


def test_read_samples_refuses_broken_files(tmp_path, nine_dof):
    good = write_parquet(tmp_path / "good.parquet", nine_dof.frame)
    assert len(read_samples(good, 9)) == len(nine_dof.frame)
    missing_column = write_parquet(tmp_path / "cut.parquet", nine_dof.frame.drop(columns=["TT"]))
    with pytest.raises(InputDataError, match=r"cut.parquet: missing columns \['TT'\]"):
        read_samples(missing_column, 9)
    truncated = tmp_path / "truncated.parquet"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(InputDataError, match="truncated.parquet: not a readable Parquet file"):
        read_samples(truncated, 9)
    nan_frame = nine_dof.frame.copy()
    nan_frame.loc[3, "CV"] = np.nan
    with pytest.raises(InputDataError, match="row 3, column 'CV': value is NaN"):
        read_samples(write_parquet(tmp_path / "nan.parquet", nan_frame), 9)
    with pytest.raises(InputDataError, match="file not found"):
        read_samples(tmp_path / "absent.parquet", 9)


def test_a_lattice_dataset_draws_each_lattice_point_at_most_once_and_the_same_every_time():
    """The explain stage's lattice dataset: every joint on one of its ``levels`` values spanning the limits,
    no configuration twice, the same bytes from the same seed whatever the worker count; a lattice too small
    for the target is refused with its size."""
    chosen = dataclasses.replace(settings(dof=5, n_free=120, batch_size=64), sampling=lattice(5))
    frame = generate(chosen, progress=False).frame
    codes = ["CV", "CW", "CH", "CT", "CO"]
    robot = CarmTable(5)
    low, high = robot.from_si(np.array([robot.lower, robot.upper]))
    steps = (frame[codes].to_numpy() - low) / (high - low) * 4
    assert np.allclose(steps, np.round(steps), atol=1e-9) and steps.min() > -1e-9 and steps.max() < 4 + 1e-9
    assert not frame.duplicated(codes).any() and (frame["label"] == "free").sum() == 120
    again = generate(dataclasses.replace(chosen, workers=2), progress=False).frame
    assert frame.equals(again)
    tiny = dataclasses.replace(chosen, sampling=lattice(2), n_free=40)  # 2^5 = 32 points
    with pytest.raises(CarmkinError, match="32 points"):
        generate(tiny, progress=False)


def test_a_centred_lattice_keeps_the_tilt_off_the_gimbal_lock_and_the_limits():
    """Six cell centres of CT's -90..270 deg: -60, 0, 60, 120, 180, 240 (none at +-90 or 270, where the xyz
    angles lock); every joint strictly inside its limits."""
    robot = CarmTable(9)
    q = robot.from_si(robot.lattice_points(np.arange(6**9, step=997), 6, centred=True))
    tilt = q[:, robot.codes.index("CT")]
    assert sorted(set(np.round(tilt, 6))) == [-60.0, 0.0, 60.0, 120.0, 180.0, 240.0]
    low, high = robot.from_si(np.array([robot.lower, robot.upper]))
    assert (q > low).all() and (q < high).all()


def test_clinical_levels_put_each_joint_on_its_values_or_steps_the_same_every_time():
    """CT and CO on listed values, CW in whole degrees, the prismatic joints in 1 cm steps from their lower
    limits (CH's 0-0.15 m: 16 values)."""
    steps = {"CW": 1.0, "CV": 0.01, "CH": 0.01}
    sampling = Sampling("levels", 0, False, {"CT": (0.0, 20.0), "CO": (-45.0, 0.0, 45.0)}, steps, 0.0, {}, 0)
    chosen = dataclasses.replace(settings(dof=5, n_free=150, batch_size=64), sampling=sampling)
    frame = generate(chosen, progress=False).frame
    assert set(frame["CT"]) == {0.0, 20.0} and set(frame["CO"]) == {-45.0, 0.0, 45.0}
    assert np.allclose(frame["CW"], np.round(frame["CW"]), atol=1e-9)
    for code in ("CV", "CH"):
        assert np.allclose(frame[code] * 100, np.round(frame[code] * 100), atol=1e-6)
    assert frame["CH"].nunique() <= 16 and frame["CH"].max() <= 0.15 + 1e-12
    assert frame.equals(generate(dataclasses.replace(chosen, workers=2), progress=False).frame)


def test_subranges_give_the_prismatic_joints_the_asked_spread_about_their_centres():
    """sd_mm 10: each prismatic joint uniform on 34.6 mm about its centre (moved inside the limits where the
    centre sits at one: CH at 0.15 m), so its SD is 10 mm within sampling error; revolute joints untouched."""
    centres = {"CV": 0.23, "CH": 0.15}
    sampling = Sampling("subranges", 0, False, {}, {}, 10.0, centres, 0)
    frame = generate(
        dataclasses.replace(settings(dof=5, n_free=300), sampling=sampling), progress=False
    ).frame
    width = np.sqrt(12) * 0.010
    assert frame["CV"].between(0.23 - width / 2, 0.23 + width / 2).all()
    assert frame["CH"].between(0.15 - width, 0.15).all()
    for code in centres:
        assert abs(frame[code].std() * 1000 - 10.0) < 1.5, frame[code].std()
    assert frame["CO"].max() - frame["CO"].min() > 150  # of -100..100 deg


def test_trajectories_move_smoothly_between_waypoints_and_rest_at_each():
    """Consecutive samples of a segment differ little; a segment starts where the one before ended (the
    minimum-jerk profile starts and ends at rest); the same bytes in batches of any size."""
    from carmkin.data.sampling import trajectory_points, waypoint

    robot = CarmTable(9)
    sampling = Sampling("trajectories", 0, False, {}, {}, 0.0, {}, 100)
    q = trajectory_points(robot, sampling, 3, np.arange(400))
    assert np.allclose(q[::100], np.array([waypoint(robot, 3, k) for k in range(4)]))
    jumps = np.abs(np.diff(q, axis=0)).max(axis=0)
    assert (jumps <= (robot.upper - robot.lower) * 1.875 / 100 + 1e-12).all()  # the profile's peak slope
    assert np.array_equal(q[150:250], trajectory_points(robot, sampling, 3, np.arange(150, 250)))
