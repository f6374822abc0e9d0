"""`carmkin fk`: right numbers for good files; exit 2, one clear message and no output for bad ones."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from carmkin.choices import POSE_COMPONENTS
from carmkin.cli.main import main
from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.robot import CarmTable
from tests.conftest import ROOT, tool_env


def write_joints(path, rows: dict[str, list]) -> str:
    pd.DataFrame(rows).to_csv(path, index=False)
    return str(path)


def test_fk_writes_poses_collision_and_clearance(tmp_path, cli_robots):
    robot = cli_robots[9]
    q = robot.sample_uniform(np.random.default_rng(0), 40)
    q[0] = 0.0
    values = robot.from_si(q)
    source = write_joints(tmp_path / "joints.csv", {c: values[:, i] for i, c in enumerate(robot.codes)})
    out = tmp_path / "poses.csv"
    assert main(["fk", "--dof", "9", "--input", source, "--output", str(out), "--no-progress"]) == 0
    result = pd.read_csv(out)
    extras = ["pose_convention", "collides", "clearance_mm"]
    assert list(result.columns) == [*robot.codes, *POSE_COMPONENTS, *extras]
    # against another engine: numpy FK from the URDF and python-fcl (crosscheck), rotations through scipy
    from scipy.spatial.transform import Rotation

    from carmkin.crosscheck.fcl_engine import FclCarmTable

    engine = FclCarmTable(9)
    translation, rotation = engine.pose(q)
    assert np.allclose(result[["tx", "ty", "tz"]].to_numpy(), translation, atol=1e-9)
    angles = result[["rx", "ry", "rz"]].to_numpy()
    convention = result["pose_convention"].iloc[0]  # R = Rx Ry Rz (xyz) or Rz Ry Rx (zyx): intrinsic
    written = Rotation.from_euler("XYZ" if convention == "xyz" else "ZYX", angles if convention == "xyz"
                                  else angles[:, ::-1], degrees=True).as_matrix()  # fmt: skip
    assert np.allclose(written, rotation, atol=1e-9)
    assert result.loc[0, ["tx", "ty", "tz"]].tolist() == pytest.approx([0.31, -0.075, 0.35])
    flags, _ = engine.collides(q)
    assert result["collides"].tolist() == flags.tolist()
    free = ~flags
    assert np.abs(result["clearance_mm"][free] - engine.distance(q[free]) * 1000).max() < 0.1  # GJK: 0.1 mm
    assert result["clearance_mm"][flags].isna().all() and flags.any() and not flags.all()


@pytest.mark.parametrize(
    "dof, rows, message",
    [
        ("4", {"CV": [0.1]}, "unknown DoF configuration '4'; valid choices: 5, 6, 7, 8, 9"),
        ("5", {"CV": [0.1], "CW": [0], "CH": [0], "CT": [0]}, "missing columns ['CO']"),
        ("5", {"CV": [0.1], "CW": [0], "CH": [0], "CT": [0], "CO": [0], "TL": [0]}, "unknown columns ['TL']"),
        (
            "5",
            {"CV": [0.1, "high"], "CW": [0, 0], "CH": [0, 0], "CT": [0, 0], "CO": [0, 0]},
            "row 2, column 'CV': value 'high' is not a finite number",
        ),
        (
            "5",
            {"CV": [0.1, 0.2], "CW": [0, np.nan], "CH": [0, 0], "CT": [0, 0], "CO": [0, 0]},
            "row 2, column 'CW': value is empty",
        ),
        (
            "5",
            {"CV": [0.1], "CW": [0], "CH": [0], "CT": [0], "CO": ["nan"]},
            "row 1, column 'CO': value is NaN",
        ),
        (
            "5",
            {"CV": [0.1], "CW": [25.0], "CH": [0], "CT": [0], "CO": [0]},
            "row 1, column 'CW': value 25 is outside the joint range [-10, 10] deg",
        ),
        (
            "9",
            {c: [0] for c in ["CL", "CV", "CW", "CH", "CT", "CO", "TV", "TL"]} | {"TT": [0.2]},
            "row 1, column 'TT': value 0.2 is outside the joint range [-0.13, 0.13] m",
        ),
    ],
)
def test_bad_input_exits_2_with_one_message_and_no_output(tmp_path, capsys, dof, rows, message):
    source = write_joints(tmp_path / "joints.csv", rows)
    out = tmp_path / "poses.csv"
    with pytest.raises(SystemExit) as exit_info:
        main(["fk", "--dof", dof, "--input", source, "--output", str(out), "--no-progress"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and "Traceback" not in err
    assert not out.exists() and list(tmp_path.iterdir()) == [tmp_path / "joints.csv"]


def test_missing_input_file_and_empty_file(tmp_path, capsys):
    for path, message in ((tmp_path / "absent.csv", "file not found"), (tmp_path / "empty.csv", "empty")):
        if path.name == "empty.csv":
            path.write_text("")
        with pytest.raises(SystemExit) as exit_info:
            main(["fk", "--dof", "5", "--input", str(path), "--output", str(tmp_path / "out.csv")])
        assert exit_info.value.code == 2
        assert message in capsys.readouterr().err
        assert not (tmp_path / "out.csv").exists()


def test_help_documents_every_verb(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    listed = re.findall(r"^    (\w+)\s{2,}\S", text, flags=re.MULTILINE)  # one help line per verb
    assert listed == ["fk", "ik", "show", "plan", "xray", "tune", "params", "sandbox"]
    with pytest.raises(SystemExit):
        main(["fk", "--help"])
    assert "clearance_mm" in capsys.readouterr().out


def write_poses(path, robot, q) -> str:
    poses = robot.fk(q).as_components()
    pd.DataFrame(poses, columns=list(POSE_COMPONENTS)).to_csv(path, index=False)
    return str(path)


def test_ik_numeric_reaches_every_pose(tmp_path, cli_robots):
    robot = cli_robots[7]
    q = robot.sample_uniform(np.random.default_rng(1), 200)
    q = q[~CollisionChecker(robot).check(q).collides][:30]
    source = write_poses(tmp_path / "poses.csv", robot, q)
    out = tmp_path / "joints.csv"
    assert (
        main(
            [
                "ik",
                "--dof",
                "7",
                "--input",
                source,
                "--output",
                str(out),
                "--method",
                "numeric",
                "--params",
                str(tmp_path / "absent.yaml"),
                "--patient",
                "none",
                "--no-progress",
            ]
        )
        == 0
    )
    result = pd.read_csv(out)
    assert list(result.columns) == [
        *robot.codes,
        "pos_err_mm",
        "rot_err_deg",
        "converged",
        "within_limits",
        "collides",
        "iterations",
        "time_us",
        "clearance_mm",
        "status",
        "table_clearance_mm",
        "patient_clearance_mm",
    ]
    assert result["patient_clearance_mm"].isna().all()  # no patient
    free = (result["converged"] & ~result["collides"]).to_numpy()
    solved = robot.to_si(result.loc[free, list(robot.codes)].to_numpy())
    table = CollisionChecker(robot).check(solved).clearance_m * 1000
    assert np.allclose(result.loc[free, "table_clearance_mm"], table, atol=1e-6)
    reached = robot.fk(robot.to_si(result[list(robot.codes)].to_numpy()))
    good = result["converged"] & ~result["collides"]
    assert good.mean() >= 0.95
    assert np.allclose(reached.translation[good], robot.fk(q).translation[good], atol=1e-5)
    assert (result.loc[good, "pos_err_mm"] < 0.01).all() and result["within_limits"].all()
    assert set(result.loc[good, "status"]) == {"ok"} and set(result["status"]) <= {"ok", "collides", "missed"}


def test_ik_analytic_is_the_default_and_says_what_it_could_not_solve(tmp_path, cli_robots):
    robot = cli_robots[9]
    q = robot.sample_uniform(np.random.default_rng(2), 200)
    q = q[~CollisionChecker(robot).check(q).collides][:40]
    poses = pd.DataFrame(robot.fk(q).as_components(), columns=list(POSE_COMPONENTS))
    poses.loc[len(poses)] = [5.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # 5 m away: out of reach
    poses.to_csv(tmp_path / "poses.csv", index=False)
    out = tmp_path / "joints.csv"
    args = [
        "ik",
        "--dof",
        "9",
        "--input",
        str(tmp_path / "poses.csv"),
        "--output",
        str(out),
        "--patient",
        "none",
    ]
    assert main([*args, "--params", str(ROOT / "params.yaml"), "--no-progress"]) == 0
    result = pd.read_csv(out)
    assert result["status"].iloc[-1] == "unreachable" and result[list(robot.codes)].iloc[-1].isna().all()
    assert result["pos_err_mm"].iloc[-1] > 1000.0  # its distance: metres from anything reachable
    solved = result.iloc[:-1]
    assert (solved["status"] == "ok").all(), solved["status"].value_counts()  # a free solution exists: q
    assert (solved["pos_err_mm"] < 1e-6).all() and (solved["rot_err_deg"] < 1e-6).all()
    assert solved["within_limits"].all() and (solved["iterations"] == 0).all()


def test_ik_tolerance_flags_decide_what_is_solved(tmp_path, cli_robots):
    """6-DoF poses made with CW 0.01 deg beyond its limit: unreachable at the default tolerance, with the
    distance in the output; solved with --tol-deg 0.02, CW on its limit."""
    robot = cli_robots[6]
    q = robot.sample_uniform(np.random.default_rng(4), 400)
    q = q[~CollisionChecker(robot).check(q).collides]
    q = q[np.abs(np.cos(q[:, robot.codes.index("CT")])) > 0.3][:10]
    q[:, robot.codes.index("CW")] = np.deg2rad(10.01)
    source = write_poses(tmp_path / "poses.csv", robot, q)
    args = ["ik", "--dof", "6", "--input", source, "--params", str(ROOT / "params.yaml"), "--no-progress"]
    args += ["--patient", "none"]
    assert main([*args, "--output", str(tmp_path / "tight.csv")]) == 0
    tight = pd.read_csv(tmp_path / "tight.csv")
    assert (tight["status"] == "unreachable").all() and tight["CW"].isna().all()
    assert ((tight["rot_err_deg"] > 1e-3) | (tight["pos_err_mm"] > 1e-3)).all()
    assert main([*args, "--output", str(tmp_path / "loose.csv"), "--tol-deg", "0.02"]) == 0
    loose = pd.read_csv(tmp_path / "loose.csv")
    assert (loose["status"] != "unreachable").all() and (loose["rot_err_deg"] <= 0.02).all()
    assert (loose["CW"] == 10.0).all()


@pytest.mark.parametrize(
    "args, rows, message",
    [
        (["--dof", "4"], {c: [0.1] for c in POSE_COMPONENTS}, "unknown DoF configuration '4'"),
        (["--dof", "5"], {c: [0.1] for c in POSE_COMPONENTS[:5]}, "missing columns ['rz']"),
        (["--dof", "5"], {c: [0.1, "nan"] for c in POSE_COMPONENTS}, "row 2, column 'tx': value is NaN"),
        (["--dof", "5", "--method", "best"], {c: [0.1] for c in POSE_COMPONENTS}, "unknown IK method 'best'"),
        (
            ["--dof", "5", "--method", "numeric", "--continuity"],
            {c: [0.1] for c in POSE_COMPONENTS},
            "--continuity needs --method analytic (got --method numeric)",
        ),
        (
            ["--dof", "5", "--tol-mm", "0"],
            {c: [0.1] for c in POSE_COMPONENTS},
            "--tol-mm must be a number > 0 (got 0.0)",
        ),
        (
            ["--dof", "5", "--method", "numeric", "--tol-deg", "0.1"],
            {c: [0.1] for c in POSE_COMPONENTS},
            "--tol-deg needs --method analytic (got --method numeric)",
        ),
        (
            ["--dof", "5", "--method", "hybrid", "--model", "models:/no-such-model@best"],
            {c: [0.1] for c in POSE_COMPONENTS},
            "model 'models:/no-such-model@best' cannot be loaded",
        ),
    ],
)
def test_ik_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, monkeypatch, args, rows, message):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'empty.db'}")
    pd.DataFrame(rows).to_csv(tmp_path / "poses.csv", index=False)
    with pytest.raises(SystemExit) as exit_info:
        main(["ik", *args, "--input", "poses.csv", "--output", "joints.csv", "--no-progress"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "joints.csv").exists()


def free_inputs(folder: Path, rows: int, dof: int = 9) -> tuple[Path, Path]:
    """A joint file of ``rows`` seeded collision-free configurations, a pose file of their FK (zyx)."""
    robot, rng = CarmTable(dof), np.random.default_rng(rows)
    q = robot.sample_uniform(rng, 2 * rows)
    q = q[~CollisionChecker(robot).check(q).collides][:rows]
    assert len(q) == rows
    joints, poses = folder / "joints.csv", folder / "poses.csv"
    pd.DataFrame(robot.from_si(q), columns=list(robot.codes)).to_csv(joints, index=False)
    pd.DataFrame(robot.fk(q).as_components(), columns=list(POSE_COMPONENTS)).to_csv(poses, index=False)
    return joints, poses


@pytest.mark.parametrize(("verb", "dof"), [("fk", 9), ("ik", 5)])
def test_fk_and_ik_stream_in_chunks_whose_size_bounds_the_memory(tmp_path, verb, dof):
    """One file of 12,000 rows read in chunks of 1,000 (``--chunk-rows``) and in one chunk: the same rows
    written (but ik's measured times), and the memory the chunked run's rows took (its peak RSS above the
    imported verbs') at least 10 MiB below the one-chunk run's (measured on a fresh clone: fk 19.5 against
    43.0 MiB, ik 27.7 against 47.7; a verb that loaded the file whole would show no difference). ik: the
    analytic solver, at 5 DoF where it needs no redundancy QP per pose: the reading and writing streamed are
    the verb's, not the DoF's. The memory of a million rows at the default chunk: ``python -m
    carmkin.bench.stream``."""
    from carmkin.bench.stream import measure

    rows = 12_000
    joints, poses = free_inputs(tmp_path, rows, dof)
    peaks, written = {}, {}
    for chunk in (1_000, rows):
        out = tmp_path / f"out_{chunk}.csv"
        args = [
            verb,
            "--dof",
            str(dof),
            "--input",
            str(joints if verb == "fk" else poses),
            "--output",
            str(out),
        ]
        args += ["--chunk-rows", str(chunk)]
        args += ["--patient", "none", "--convention", "zyx"] if verb == "ik" else []
        peaks[chunk] = measure(args)["growth_mib"]
        written[chunk] = pd.read_csv(out).drop(columns=["time_us"], errors="ignore")  # ik's measured times
    table = written[rows]
    assert len(table) == rows and (verb == "fk" or (table["status"] == "ok").all())
    pd.testing.assert_frame_equal(written[1_000], table, check_exact=True)
    assert peaks[1_000] < peaks[rows] - 10, peaks


def test_sigterm_exits_143_even_when_cleanup_fails_on_the_way_out(capsys):
    from carmkin.errors import Terminated
    from carmkin.process import run_guarded

    def stage_whose_cleanup_breaks():
        try:
            raise Terminated("terminated by signal 15")
        finally:
            raise UnboundLocalError("as Optuna's trial bookkeeping does when interrupted")

    with pytest.raises(SystemExit) as exit_info:
        run_guarded(stage_whose_cleanup_breaks)
    assert exit_info.value.code == 143
    assert "stopped (terminated by signal 15)" in capsys.readouterr().err
    with pytest.raises(UnboundLocalError):  # a failure that is not an interruption stays a failure
        run_guarded(lambda: (_ for _ in ()).throw(UnboundLocalError("plain bug")))


def test_fk_and_ik_files_in_the_papers_xyz_convention(tmp_path, robots):
    """params.yaml robot.pose_convention=xyz: `carmkin fk` writes rx ry rz = CW CT CO (|CT| < 90 deg here)
    and `carmkin ik` reads such files back to the same poses."""
    params = tmp_path / "params.yaml"
    assert main(["params", "--output", str(params), "robot.pose_convention=xyz"]) == 0
    robot = robots[9]
    q = robot.sample_uniform(np.random.default_rng(5), 300)
    q[:, robot.codes.index("CT")] = np.deg2rad(np.random.default_rng(6).uniform(-80, 80, len(q)))
    q = q[~CollisionChecker(robot).check(q).collides][:30]
    joints = tmp_path / "joints.csv"
    pd.DataFrame(robot.from_si(q), columns=list(robot.codes)).to_csv(joints, index=False)
    poses_file, solved_file = tmp_path / "poses.csv", tmp_path / "solved.csv"
    args = ["--dof", "9", "--params", str(params), "--no-progress"]
    assert main(["fk", "--input", str(joints), "--output", str(poses_file), *args]) == 0
    poses = pd.read_csv(poses_file)
    for angle, code in (("rx", "CW"), ("ry", "CT"), ("rz", "CO")):
        assert np.allclose(poses[angle], np.rad2deg(q[:, robot.codes.index(code)]), atol=1e-7)
    poses[list(POSE_COMPONENTS)].to_csv(poses_file, index=False)
    assert (
        main(["ik", "--input", str(poses_file), "--output", str(solved_file), *args, "--patient", "none"])
        == 0
    )
    solved = pd.read_csv(solved_file)
    assert (solved["status"] != "unreachable").all() and (solved["pos_err_mm"] < 1e-6).all()
    assert (solved["rot_err_deg"] < 1e-6).all()


def test_the_convention_is_said_recorded_and_checked(tmp_path, capsys, cli_robots):
    """fk records its convention in a pose_convention column and says on stderr which and why; ik reads
    such a file in the same convention, and refuses it (exit 2, naming both) in another; --convention
    overrides the params file."""
    robot = cli_robots[9]
    q = robot.sample_uniform(np.random.default_rng(6), 60)
    q = q[~CollisionChecker(robot).check(q).collides][:10]
    joints = tmp_path / "joints.csv"
    pd.DataFrame(robot.from_si(q), columns=list(robot.codes)).to_csv(joints, index=False)
    params = ["--params", str(ROOT / "params.yaml"), "--no-progress"]
    other = {"zyx": "xyz", "xyz": "zyx"}[robot.pose_convention]
    for convention in (robot.pose_convention, other):
        fk_out = tmp_path / f"fk_{convention}.csv"
        argv = ["fk", "--dof", "9", "--input", str(joints), "--output", str(fk_out), *params]
        assert main([*argv, "--convention", convention]) == 0
        assert f"rx ry rz in the {convention} convention" in capsys.readouterr().err
        written = pd.read_csv(fk_out)
        assert set(written["pose_convention"]) == {convention}
        expected = CarmTable(9, pose_convention=convention).fk(q).as_components()
        assert np.allclose(written[list(POSE_COMPONENTS)].to_numpy(), expected, atol=1e-9)
        poses = tmp_path / f"poses_{convention}.csv"
        written[[*POSE_COMPONENTS, "pose_convention"]].to_csv(poses, index=False)
        ik = ["ik", "--dof", "9", "--input", str(poses), *params, "--patient", "none"]
        assert main([*ik, "--output", str(tmp_path / "ik.csv"), "--convention", convention]) == 0
        solved = pd.read_csv(tmp_path / "ik.csv")
        assert (solved["status"] != "unreachable").all() and (solved["pos_err_mm"] < 1e-6).all()
        wrong = {"zyx": "xyz", "xyz": "zyx"}[convention]
        with pytest.raises(SystemExit) as exit_info:
            main([*ik, "--output", str(tmp_path / "refused.csv"), "--convention", wrong])
        assert exit_info.value.code == 2 and not (tmp_path / "refused.csv").exists()
        message = capsys.readouterr().err
        assert f"recorded in the '{convention}' convention" in message and f"read in the '{wrong}'" in message


def test_the_same_pose_file_gives_the_same_joints_inside_and_outside_a_checkout(tmp_path, cli_robots):
    """Outside a checkout (no params.yaml, no conf/ around) fk and ik read the settings of the checkout
    carmkin is installed from, and say so: a pose file means the same angles in every folder."""
    robot = cli_robots[9]
    q = robot.sample_uniform(np.random.default_rng(8), 40)
    q = q[~CollisionChecker(robot).check(q).collides][:8]
    joints, outside = tmp_path / "joints.csv", tmp_path / "elsewhere"
    outside.mkdir()
    pd.DataFrame(robot.from_si(q), columns=list(robot.codes)).to_csv(joints, index=False)

    def carmkin(verb, source, target, folder):
        argv = [
            "carmkin",
            verb,
            "--dof",
            "9",
            "--input",
            str(source),
            "--output",
            str(target),
            "--no-progress",
            *(["--patient", "none"] if verb == "ik" else []),
        ]
        run = subprocess.run(argv, cwd=folder, env=tool_env(), capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr
        assert f"in the {robot.pose_convention} convention" in run.stderr
        return run.stderr

    poses = {}
    for where, folder in (("inside", ROOT), ("outside", outside)):
        written = tmp_path / f"fk_{where}.csv"
        said = carmkin("fk", joints, written, folder)
        assert ("conf/ of the installed carmkin" in said) == (where == "outside")
        poses[where] = pd.read_csv(written)[[*POSE_COMPONENTS, "pose_convention"]]
    assert poses["inside"].equals(poses["outside"])
    poses["inside"][list(POSE_COMPONENTS)].to_csv(
        tmp_path / "poses.csv", index=False
    )  # no recorded convention
    solved = {}
    for where, folder in (("inside", ROOT), ("outside", outside)):
        carmkin("ik", tmp_path / "poses.csv", tmp_path / f"ik_{where}.csv", folder)
        frame = pd.read_csv(tmp_path / f"ik_{where}.csv")
        assert (frame["status"] == "ok").all()
        solved[where] = frame[list(robot.codes)].to_numpy()
    assert np.array_equal(solved["inside"], solved["outside"])
