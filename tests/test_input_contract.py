"""One input contract for every verb: each bad input below exits 2 with one message (no traceback) that
names what is wrong and where, before any work, and leaves nothing written."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest

from carmkin.cli.main import main
from carmkin.kinematics.robot import CarmTable

ROOT = Path(__file__).resolve().parents[1]
DOF = 5
#: A folder every user (root included) is refused writing in.
UNWRITABLE = Path("/sys")


def joint_rows(n: int = 2) -> list[list[float]]:
    """``n`` 5-DoF configurations within the limits, in file units (m, deg), by hand: mid-range."""
    robot = CarmTable(DOF)
    rows = []
    for k in range(n):
        row = []
        for joint in robot.joints:
            lo, hi = joint.limits_in_file_units
            row.append(round(lo + (hi - lo) * (0.4 + 0.1 * k), 6))
        rows.append(row)
    return rows


def pose_rows(n: int = 2) -> list[list[float]]:
    robot = CarmTable(DOF)
    q = robot.to_si(joint_rows(n))
    return robot.fk(q).as_components().round(9).tolist()


def csv_text(columns: list[str], rows: list[list], sep: str = ",") -> str:
    return sep.join(columns) + "\n" + "".join(sep.join(str(v) for v in row) + "\n" for row in rows)


JOINTS = list(CarmTable(DOF).codes)
POSE = ["tx", "ty", "tz", "rx", "ry", "rz"]
#: Per file verb: its input columns and rows, its output suffix and its own arguments.
VERBS = {
    "fk": (JOINTS, joint_rows, ".csv", []),
    "ik": (POSE, pose_rows, ".csv", ["--patient", "none"]),
    "show": (JOINTS, joint_rows, ".html", ["--patient", "none"]),
    "plan": (JOINTS, joint_rows, ".csv", ["--patient", "none"]),
    "xray": (JOINTS, joint_rows, ".png", ["--patient", "COARSE"]),
}


def good_input(verb: str) -> tuple[list[str], list[list]]:
    columns, rows, _, _ = VERBS[verb]
    return columns, rows()


def with_cell(rows: list[list], row: int, col: int, value) -> list[list]:
    out = [list(r) for r in rows]
    out[row][col] = value
    return out


#: Each case: (name, what to write as the input (text or bytes) from the verb's columns and rows, the output
#: path relative to the folder (or an absolute one), the words the message must hold).
def cases(verb: str):
    columns, rows = good_input(verb)
    suffix = VERBS[verb][2]
    good = csv_text(columns, rows)
    return {
        "not UTF-8": (good.encode().replace(b"\n", b"\n\xff", 1), f"out{suffix}", ["line 2", "not UTF-8"]),
        "output is a folder": (good, f"folder{suffix}", ["a folder"]),
        "output folder missing": (good, f"missing/out{suffix}", ["does not exist"]),
        "output folder unwritable": (good, str(UNWRITABLE / f"out{suffix}"), ["cannot be written"]),
        "output is the input": (good, "INPUT", ["the input file itself"]),
        "absurd value": (
            csv_text(columns, with_cell(rows, 1, 0, "1e308")),
            f"out{suffix}",
            ["row 2", columns[0], "absurd"],
        ),
        "non-finite value": (
            csv_text(columns, with_cell(rows, 0, 2, "inf")),
            f"out{suffix}",
            ["row 1", columns[2], "finite"],
        ),
        "NaN value": (
            csv_text(columns, with_cell(rows, 1, 1, "nan")),
            f"out{suffix}",
            ["row 2", columns[1], "NaN"],
        ),
        "duplicated header": (
            csv_text([*columns[:-1], columns[0]], rows),
            f"out{suffix}",
            [f"'{columns[0]}' appears 2 times"],
        ),
        "semicolons": (csv_text(columns, rows, sep=";"), f"out{suffix}", ["';'-separated"]),
    }


CASES = [(verb, case) for verb in VERBS for case in cases(verb)]
#: The cases about the output path (the message names the path, not the input file).
OUTPUT_CASES = (
    "output is a folder",
    "output folder missing",
    "output folder unwritable",
    "output is the input",
)


def test_the_unwritable_folder_cannot_be_written():
    """The cases below that name UNWRITABLE test something only where it really cannot be written."""
    with pytest.raises(OSError):
        tempfile.NamedTemporaryFile(dir=UNWRITABLE)


def refused(argv: list[str], capsys) -> str:
    """Run the command line; it must exit 2 with one 'carmkin: error:' line on stderr; return that line."""
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2, argv
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("carmkin: error: "), err
    assert "Traceback" not in err[0]
    return err[0]


def listing(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize(("verb", "case"), CASES, ids=[f"{v}: {c}" for v, c in CASES])
def test_every_file_verb_refuses_bad_input_before_any_work(verb, case, tmp_path, capsys, coarse_example):
    content, output, words = cases(verb)[case]
    # an input named like the output (its suffix) so that "output is the input" passes the suffix check
    source = tmp_path / (f"input{VERBS[verb][2]}" if case == "output is the input" else "input.csv")
    source.write_bytes(content if isinstance(content, bytes) else content.encode())
    (tmp_path / f"folder{VERBS[verb][2]}").mkdir()
    target = (
        source if output == "INPUT" else Path(output) if Path(output).is_absolute() else tmp_path / output
    )
    before = listing(tmp_path)
    argv = [verb, "--dof", str(DOF), "--input", str(source), "--output", str(target)]
    argv += [str(coarse_example) if a == "COARSE" else a for a in VERBS[verb][3]]
    argv += [] if verb == "show" else ["--no-progress"]
    message = refused(argv, capsys)
    for word in words:
        assert word in message, (message, word)
    assert str(target if case in OUTPUT_CASES else source) in message  # names the file
    assert listing(tmp_path) == before  # nothing written, nothing lost (the input untouched)


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["params", "--output", "FOLDER"], ["a folder"]),
        (["params", "--output", "MISSING/params.yaml"], ["does not exist"]),
        (["params", "--output", str(UNWRITABLE / "params.yaml")], ["cannot be written"]),
        (["params", "not_a_key=1", "--output", "OUT/params.yaml"], ["not_a_key", "Could not override"]),
        (["tune", "--params", "NOT_UTF8", "--study", "s"], ["UTF-8", "line 2"]),
        (["tune", "--params", "NOT_YAML", "--study", "s"], ["YAML"]),
        (["tune", "--params", "FOLDER", "--study", "s"], ["a folder"]),
        (["sandbox", "EXISTING"], ["exists", "--force"]),
        (["sandbox", str(ROOT / "src" / "sandbox")], ["inside the project"]),
        (["sandbox", "OUT/new", "not_a_key=1"], ["not_a_key"]),
        (
            ["fk", "--dof", "5", "--input", "JOINTS", "--output", "OUT/p.csv", "--chunk-rows", "0"],
            ["--chunk-rows"],
        ),
        (
            ["ik", "--dof", "5", "--input", "JOINTS", "--output", "OUT/q.csv", "--chunk-rows", "-1"],
            ["integer >= 1"],
        ),
    ],
    ids=[
        "params: output a folder",
        "params: output folder missing",
        "params: output folder unwritable",
        "params: an unknown override",
        "tune: params not UTF-8",
        "tune: params not YAML",
        "tune: params a folder",
        "sandbox: an existing folder without --force",
        "sandbox: inside the project",
        "sandbox: an unknown override",
        "fk: chunk rows 0",
        "ik: chunk rows -1",
    ],
)
def test_the_other_verbs_refuse_bad_input_before_any_work(argv, words, tmp_path, capsys):
    (tmp_path / "FOLDER").mkdir()
    (tmp_path / "OUT").mkdir()
    (tmp_path / "EXISTING").mkdir()
    (tmp_path / "EXISTING" / "keep.txt").write_text("the user's file\n")
    (tmp_path / "NOT_UTF8").write_bytes(b"dofs: [5]\n\xff: 1\n")
    (tmp_path / "NOT_YAML").write_text("dofs: [5\n")
    (tmp_path / "JOINTS").write_text("CV,CW,CH,CT,CO\n0.1,0,0.05,0,0\n")
    names = ("FOLDER", "OUT", "EXISTING", "NOT_UTF8", "NOT_YAML", "MISSING", "JOINTS")
    argv = [str(tmp_path / a) if a.split("/")[0] in names else a for a in argv]
    before = listing(tmp_path)
    message = refused(argv, capsys)
    for word in words:
        assert word in message, (message, word)
    assert listing(tmp_path) == before
    assert not (ROOT / "src" / "sandbox").exists()
