"""`carmkin fk`: right numbers for good files; exit 2, one clear message and no output for bad ones."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from carmkin.cli import main
from carmkin.collision import CollisionChecker
from carmkin.robot import POSE_COMPONENTS


def write_joints(path, rows: dict[str, list]) -> str:
    pd.DataFrame(rows).to_csv(path, index=False)
    return str(path)


def test_fk_writes_poses_collision_and_clearance(tmp_path, robots):
    robot = robots[9]
    q = robot.sample_uniform(np.random.default_rng(0), 40)
    q[0] = 0.0
    values = robot.from_si(q)
    source = write_joints(tmp_path / "joints.csv", {c: values[:, i] for i, c in enumerate(robot.codes)})
    out = tmp_path / "poses.csv"
    assert main(["fk", "--dof", "9", "--input", source, "--output", str(out), "--no-progress"]) == 0
    result = pd.read_csv(out)
    assert list(result.columns) == [*robot.codes, *POSE_COMPONENTS, "collides", "clearance_mm"]
    assert np.allclose(result[list(POSE_COMPONENTS)].to_numpy(), robot.fk(q).as_components(), atol=1e-9)
    assert result.loc[0, ["tx", "ty", "tz"]].tolist() == pytest.approx([0.31, -0.075, 0.35])
    report = CollisionChecker(robot).check(q)
    assert result["collides"].tolist() == report.collides.tolist()
    assert np.allclose(result["clearance_mm"], report.clearance_m * 1000, equal_nan=True)
    assert result["collides"].any() and not result["collides"].all()


@pytest.mark.parametrize("dof, rows, message", [
    ("4", {"CV": [0.1]}, "unknown DoF configuration '4'; valid choices: 5, 6, 7, 8, 9"),
    ("5", {"CV": [0.1], "CW": [0], "CH": [0], "CT": [0]}, "missing columns ['CO']"),
    ("5", {"CV": [0.1], "CW": [0], "CH": [0], "CT": [0], "CO": [0], "TL": [0]}, "unknown columns ['TL']"),
    ("5", {"CV": [0.1, "high"], "CW": [0, 0], "CH": [0, 0], "CT": [0, 0], "CO": [0, 0]},
     "row 2, column 'CV': value 'high' is not a finite number"),
    ("5", {"CV": [0.1, 0.2], "CW": [0, np.nan], "CH": [0, 0], "CT": [0, 0], "CO": [0, 0]},
     "row 2, column 'CW': value is empty"),
    ("5", {"CV": [0.1], "CW": [0], "CH": [0], "CT": [0], "CO": ["nan"]}, "row 1, column 'CO': value is NaN"),
    ("5", {"CV": [0.1], "CW": [25.0], "CH": [0], "CT": [0], "CO": [0]},
     "row 1, column 'CW': value 25 is outside the joint range [-10, 10] deg"),
    ("9", {c: [0] for c in ["CL", "CV", "CW", "CH", "CT", "CO", "TV", "TL"]} | {"TT": [0.2]},
     "row 1, column 'TT': value 0.2 is outside the joint range [-0.13, 0.13] m"),
])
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
    for verb in ("fk", "params", "sandbox"):
        assert verb in text
    with pytest.raises(SystemExit):
        main(["fk", "--help"])
    assert "clearance_mm" in capsys.readouterr().out
