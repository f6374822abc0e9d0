"""``carmkin show``: the robot's collision shapes at the configurations of a joint file, as a
self-contained interactive 3D page (and optionally a PNG), colliding shapes highlighted."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from carmkin.choices import DOF_CONFIGURATIONS, JOINT_CODES, check_dof, dof_help
from carmkin.cli.arguments import PATIENT_HELP, params_argument
from carmkin.cli.csvfiles import (
    check_columns,
    check_input,
    check_limits,
    check_output,
    header,
    numeric_column,
    read_text,
)
from carmkin.cli.patient import chosen_patient
from carmkin.config import user_params
from carmkin.errors import CarmkinError, InputDataError
from carmkin.files import atomic_path
from carmkin.kinematics.robot import CarmTable
from carmkin.reporting.scene import Clinic, contact_shapes, describe, scene_html, scene_png, trajectory_html
from carmkin.settings import Params

#: Configurations one scene shows at most (choose rows with --rows beyond that).
MAX_ROWS = 50
#: A trajectory's time column (``carmkin plan``): such a file is animated, and its PNG shows this many frames.
TIME_COLUMN = "t_s"
PNG_FRAMES = 8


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


def read_configurations(
    robot: CarmTable, path: Path, rows: list[int] | None, max_rows: int | None = MAX_ROWS
) -> tuple[list[int], np.ndarray]:
    """(data row numbers, (N, nq) SI configurations) of a joint file (extra columns, e.g. those of
    ``carmkin ik``, are ignored; rows whose joints are all empty, e.g. unreachable poses, are skipped)."""
    source, frame = str(path), read_text(path)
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
    if max_rows is not None and len(frame) > max_rows:
        raise CarmkinError(
            f"{source} has {len(frame)} configurations; a scene shows at most {MAX_ROWS}: choose rows with "
            "--rows, e.g. --rows 1,10,20"
        )
    values = np.column_stack([numeric_column(frame, c, 1, source, numbers) for c in codes])
    for i in range(len(values)):  # name the file's own row on a value outside the limits
        check_limits(robot, values[i : i + 1], int(numbers[i]), source)
    return [int(n) for n in numbers], robot.to_si(values)


def read_times(path: Path, numbers: list[int]) -> np.ndarray:
    """The ``t_s`` column of a trajectory file at the given data rows, checked to increase."""
    frame = pd.read_csv(path, dtype=str, keep_default_na=False, usecols=[TIME_COLUMN])
    t = numeric_column(frame.iloc[[n - 1 for n in numbers]], TIME_COLUMN, 1, str(path), np.array(numbers))
    if np.any(np.diff(t) < 0):
        row = numbers[int(np.flatnonzero(np.diff(t) < 0)[0]) + 1]
        raise InputDataError(str(path), "times must not decrease", row=row, column=TIME_COLUMN)
    return t


def show_trajectory(
    robot: CarmTable,
    input_path: Path,
    rows: tuple[list[int], np.ndarray, np.ndarray],
    output_path: Path,
    png_path: Path | None,
    clinic: Clinic | None = None,
) -> list[str]:
    """Animate a trajectory file (``carmkin plan``'s output: a ``t_s`` column) whose ``rows`` (data row
    numbers, configurations, times) are read; the PNG: frames spread evenly in time, ghosted into one picture
    (the swept path)."""
    numbers, q, t = rows
    html = trajectory_html(robot, t, q, clinic)
    with atomic_path(output_path) as tmp:
        tmp.write_text(html)
    picked = np.unique(np.searchsorted(t, np.linspace(t[0], t[-1], PNG_FRAMES)).clip(0, len(t) - 1))
    if png_path is not None:
        with atomic_path(png_path) as tmp:
            title = f"{robot.dof}-DoF, {input_path.name}: {len(picked)} frames over {t[-1] - t[0]:.1f} s"
            scene_png(robot, q[picked], tmp, title=title, clinic=clinic)
    touching = [n for n, shapes in zip(numbers, contact_shapes(robot, q, clinic)) if shapes]
    return [
        f"trajectory: {len(q)} rows, {t[-1] - t[0]:.2f} s; "
        + (
            f"contact in {len(touching)} rows, the first row {touching[0]}"
            if touching
            else "no row in contact"
        )
    ]


def show_command(
    dof: int | str,
    input_path: Path,
    output_path: Path,
    png_path: Path | None = None,
    rows: str | None = None,
    patient: str | None = None,
    params_path: Path = Path("params.yaml"),
) -> list[str]:
    """Write the scene of the joint file's configurations; return one line per configuration. ``patient``
    (``--patient``, default ``robot.patient`` of the params): drawn on the table top with the X-ray cone."""
    dof = check_dof(dof)
    _check_suffix(output_path, ".html", "--output")
    if png_path is not None:
        _check_suffix(png_path, ".png", "--png")
    check_input(input_path)
    for path, option in ((output_path, "--output"), (png_path, "--png")):
        if path is not None:
            check_output(option, path, [input_path])
    robot = CarmTable(dof)
    trajectory = TIME_COLUMN in header(input_path)
    if trajectory and rows is not None:
        raise CarmkinError(
            f"--rows: {input_path} is a trajectory (a {TIME_COLUMN} column); it is played whole"
        )
    if trajectory:
        numbers, q = read_configurations(robot, input_path, None, max_rows=None)
        times = read_times(input_path, numbers)
    else:
        numbers, q = read_configurations(robot, input_path, parse_rows(rows))
    body, imaging = chosen_patient(patient, Params(user_params(params_path)[0]))  # once the input is checked
    clinic = None if body is None else Clinic(body, imaging.detector)
    if trajectory:
        return show_trajectory(robot, input_path, (numbers, q, times), output_path, png_path, clinic)
    html = scene_html(robot, q, clinic)
    with atomic_path(output_path) as tmp:
        tmp.write_text(html)
    if png_path is not None:
        with atomic_path(png_path) as tmp:
            shown = ", ".join(map(str, numbers)) if len(numbers) <= 6 else f"{len(numbers)} rows"
            scene_png(robot, q, tmp, title=f"{dof}-DoF, {input_path.name}, row {shown}", clinic=clinic)
    return describe(robot, numbers, q, clinic)


DESCRIPTION = (
    "Read the DoF's joint columns (m, deg; other columns, such as those `carmkin ik` "
    "writes, are ignored; rows with every joint empty are skipped) and write a self-contained "
    "interactive 3D page of the robot's collision shapes at each configuration (meshcat, opens "
    "offline; at most 50 configurations, choose with --rows), shapes in a colliding C-arm/table "
    "pair in red. --png also writes a static rendering (matplotlib). Prints each row's contacts."
)


def arguments(verb: argparse.ArgumentParser) -> None:
    verb.add_argument("--dof", required=True, help=dof_help())
    verb.add_argument("--input", required=True, type=Path, help="CSV with at least the DoF's joint columns")
    verb.add_argument("--output", required=True, type=Path, help="the page to write (.html)")
    verb.add_argument("--png", type=Path, default=None, help="also write a static rendering (.png)")
    verb.add_argument("--rows", default=None, help="data rows to show, 1-based, e.g. 1,5,9 (default: all)")
    verb.add_argument("--patient", default=None, help=PATIENT_HELP + "; drawn with the X-ray cone")
    params_argument(verb)


def run(args: argparse.Namespace) -> int:
    for line in show_command(
        args.dof, args.input, args.output, args.png, args.rows, args.patient, args.params
    ):
        print(line)
    print(f"wrote {args.output}" + (f" and {args.png}" if args.png else ""))
    return 0
