"""``carmkin show``: the robot's collision shapes at the configurations of a joint file, as a
self-contained interactive 3D page (and optionally a PNG), colliding shapes highlighted."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from carmkin.choices import DOF_CONFIGURATIONS, JOINT_CODES, check_dof
from carmkin.cli.csvfiles import check_columns, check_limits, numeric_column
from carmkin.errors import CarmkinError, InputDataError
from carmkin.files import atomic_path
from carmkin.kinematics.robot import CarmTable
from carmkin.reporting.scene import describe, scene_html, scene_png

#: Configurations one scene shows at most (choose rows with --rows beyond that).
MAX_ROWS = 50


def _check_suffix(path: Path, suffix: str, option: str) -> None:
    if path.suffix.lower() != suffix:
        raise CarmkinError(f"{option} {path}: expected a {suffix} file name")


def parse_rows(text: str | None) -> list[int] | None:
    """'1,4,7' -> [1, 4, 7] (data rows, 1-based as in error messages); CarmkinError on anything else."""
    if text is None:
        return None
    try:
        rows = [int(part) for part in text.split(",")]
    except ValueError:
        raise CarmkinError(
            f"--rows {text!r}: expected data row numbers separated by commas, e.g. 1,5,9"
        ) from None
    if not rows or min(rows) < 1:
        raise CarmkinError(f"--rows {text!r}: row numbers start at 1 (the first data row)")
    return rows


def read_configurations(robot: CarmTable, path: Path, rows: list[int] | None) -> tuple[list[int], np.ndarray]:
    """(data row numbers, (N, nq) SI configurations) of a joint file (extra columns, e.g. those of
    ``carmkin ik``, are ignored; rows whose joints are all empty, e.g. unreachable poses, are skipped)."""
    source = str(path)
    if not path.is_file():
        raise InputDataError(source, "file not found")
    try:
        frame = pd.read_csv(path, dtype=str, keep_default_na=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise InputDataError(source, f"not a readable CSV file with a header ({exc})") from None
    codes = list(DOF_CONFIGURATIONS[robot.dof])
    check_columns(
        list(frame.columns), codes, f"a {robot.dof}-DoF joint file", "m and deg", source, extra=True
    )
    foreign = [c for c in frame.columns if c in JOINT_CODES and c not in codes]
    if foreign:
        raise InputDataError(
            source, f"joint columns {foreign} are not joints of the {robot.dof}-DoF configuration {codes}"
        )
    numbers = np.arange(1, len(frame) + 1)
    if rows is not None:
        beyond = [r for r in rows if r > len(frame)]
        if beyond:
            raise CarmkinError(f"--rows {beyond}: {source} has {len(frame)} data rows")
        frame, numbers = frame.iloc[[r - 1 for r in rows]], np.array(rows)
    blank = (frame[codes].apply(lambda column: column.str.strip()) == "").all(axis=1).to_numpy()
    frame, numbers = frame[~blank], numbers[~blank]
    if not len(frame):
        raise InputDataError(source, "no configuration to show (every selected row has empty joints)")
    if len(frame) > MAX_ROWS:
        raise CarmkinError(
            f"{source} has {len(frame)} configurations; a scene shows at most {MAX_ROWS}: choose rows with "
            "--rows, e.g. --rows 1,10,20"
        )
    values = np.column_stack([numeric_column(frame, c, 1, source, numbers) for c in codes])
    for i in range(len(values)):  # name the file's own row on a value outside the limits
        check_limits(robot, values[i : i + 1], int(numbers[i]), source)
    return [int(n) for n in numbers], robot.to_si(values)


def show_command(
    dof: int | str, input_path: Path, output_path: Path, png_path: Path | None = None, rows: str | None = None
) -> list[str]:
    """Write the scene of the joint file's configurations; return one line per configuration."""
    dof = check_dof(dof)
    _check_suffix(output_path, ".html", "--output")
    if png_path is not None:
        _check_suffix(png_path, ".png", "--png")
    robot = CarmTable(dof)
    numbers, q = read_configurations(robot, input_path, parse_rows(rows))
    html = scene_html(robot, q)
    with atomic_path(output_path) as tmp:
        tmp.write_text(html)
    if png_path is not None:
        with atomic_path(png_path) as tmp:
            shown = ", ".join(map(str, numbers)) if len(numbers) <= 6 else f"{len(numbers)} rows"
            scene_png(robot, q, tmp, title=f"{dof}-DoF, {input_path.name}, row {shown}")
    return describe(robot, numbers, q)
