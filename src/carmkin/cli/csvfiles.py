"""Reading the user's CSV files in chunks, refusing the first bad header, cell or joint value by row and
column."""

from __future__ import annotations

import csv
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from carmkin.choices import CONVENTION_COLUMN
from carmkin.config import user_params
from carmkin.errors import CarmkinError, InputDataError
from carmkin.kinematics.robot import check_pose_convention
from carmkin.settings import Params, pose_convention

FK_CHUNK_ROWS = 10_000  # rows read, solved and written at a time (the memory does not grow with the file)
#: The columns ``carmkin fk`` adds to a joint file beside the pose: ``carmkin ik`` reads such a file as it is.
FK_EXTRAS = ("collides", "clearance_mm")
IK_CHUNK_ROWS = 10_000
#: A numeric cell of this magnitude or more is refused: no joint (m, deg) or pose value of a C-arm comes near
#: it, and 1e308 in a pose is an export or unit error (it would overflow the solvers).
ABSURD = 1e6


def numeric_column(
    chunk: pd.DataFrame, column: str, first_row: int, source: str, row_numbers: np.ndarray | None = None
) -> np.ndarray:
    """Column as floats; InputDataError naming the first empty, NaN or non-numeric cell (by its row:
    ``first_row`` + position, or ``row_numbers[position]``)."""
    text = chunk[column].astype(str).str.strip()
    values = pd.to_numeric(text, errors="coerce").to_numpy(dtype=float)
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(values) | (np.abs(values) >= ABSURD)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        shown = text.iloc[i]
        if shown == "":
            problem = "is empty"
        elif shown.lower() in ("nan", "na"):
            problem = "is NaN"
        elif np.isfinite(values[i]):
            problem = f"{shown} is absurd (a magnitude of {ABSURD:g} or more: a unit or export error?)"
        else:
            problem = f"{shown!r} is not a finite number"
        row = first_row + i if row_numbers is None else int(row_numbers[i])
        raise InputDataError(source, f"value {problem}", row=row, column=column)
    return values


def check_utf8(path: Path) -> None:
    """InputDataError naming the line of the first byte that is not UTF-8 (read in blocks; a UTF-8 BOM and
    CRLF line ends are fine)."""
    import codecs

    decoder, line = codecs.getincrementaldecoder("utf-8-sig")(), 1
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            try:
                decoder.decode(block)
            except UnicodeDecodeError as exc:
                line += block[: exc.start].count(b"\n")
                raise InputDataError(
                    str(path),
                    f"line {line}: byte 0x{block[exc.start]:02x} is not UTF-8; save the file as UTF-8",
                ) from None
            line += block.count(b"\n")


def check_input(path: Path) -> None:
    """Before any work: ``path`` is a file, UTF-8 (:func:`check_utf8`), and its header names each column
    once (a header that looks ';'-separated gets a hint); InputDataError naming the file and line."""
    source = str(path)
    if not path.is_file():
        raise InputDataError(source, "file not found" if not path.exists() else "not a file (a folder?)")
    check_utf8(path)
    with open(path, encoding="utf-8-sig", newline="") as handle:
        names = next(csv.reader([handle.readline()]), [])
    names = [n.strip() for n in names]
    repeated = [n for n in dict.fromkeys(names) if n and names.count(n) > 1]
    if repeated:
        raise InputDataError(
            source,
            f"line 1: the column {repeated[0]!r} appears {names.count(repeated[0])} times; name each once",
        )
    if len(names) == 1 and ";" in names[0]:
        raise InputDataError(
            source,
            f"line 1: one column {names[0]!r}: the file looks ';'-separated (a spreadsheet's export in some "
            "locales); save it comma-separated",
        )


def check_numbers(path: Path, columns: Sequence[str]) -> None:
    """Before any work (a patient loaded, a plan started): every non-empty cell of those ``columns`` the file
    has (a waypoint file's joints and pose) is a finite number below :data:`ABSURD`; InputDataError naming
    the row and column. Empty cells and the other columns are left to the file's reader."""
    frame = read_text(path)
    for column in (c for c in columns if c in frame.columns):
        filled = frame[column].astype(str).str.strip() != ""
        numeric_column(frame[filled], column, 1, str(path), np.flatnonzero(filled.to_numpy()) + 1)


def check_output(flag: str, path: Path, inputs: Sequence[Path] = ()) -> None:
    """Before any work: ``path`` (the value of ``flag``) can be written as a file: not a folder, not one of
    the ``inputs``, in a folder that exists and can be written (probed with a temporary file)."""
    if path.is_dir():
        raise CarmkinError(f"{flag} {path}: a folder; give a file name")
    for given in inputs:
        if path.resolve() == Path(given).resolve():
            raise CarmkinError(f"{flag} {path}: the input file itself; it would be overwritten")
    parent = path.parent
    if not parent.is_dir():
        raise CarmkinError(f"{flag} {path}: the folder {parent} does not exist; create it first")
    try:
        with tempfile.NamedTemporaryFile(dir=parent, prefix=".carmkin-probe-"):
            pass
    except OSError as exc:
        raise CarmkinError(f"{flag} {path}: the folder {parent} cannot be written ({exc.strerror})") from None


def header(path: Path) -> list[str]:
    """The column names of a CSV file (none where it cannot be read: its reader then says why)."""
    try:
        return list(pd.read_csv(path, nrows=0).columns)
    except (OSError, ValueError, pd.errors.ParserError, pd.errors.EmptyDataError):
        return []


def read_text(path: Path) -> pd.DataFrame:
    """A whole CSV file with a header, every cell as text; InputDataError if it is unreadable. The verb has
    checked the file once on entry (:func:`check_input`: it exists, is UTF-8, names each column once)."""
    source = str(path)
    try:
        return pd.read_csv(path, dtype=str, keep_default_na=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise InputDataError(source, f"not a readable CSV file with a header ({exc})") from None


def read_checked(
    path: Path,
    expected: list[str],
    what: str,
    units: str,
    chunk_rows: int = FK_CHUNK_ROWS,
    optional: tuple[str, ...] = (),
):
    """Yield (first row number, chunk, (n, k) float values of ``expected``) of a CSV read in chunks; the
    ``optional`` columns may be there too (in the chunk, as text).

    Raises InputDataError naming the file, row and column on the first bad header, cell or empty file. The
    verb has checked the file once on entry (:func:`check_input`); a large file is not scanned again on
    every pass.
    """
    source = str(path)
    rows = 0
    try:
        for chunk in pd.read_csv(path, dtype=str, keep_default_na=False, chunksize=chunk_rows):
            columns = [c for c in chunk.columns if c not in optional]
            check_columns(columns, expected, what, units, source)
            values = np.column_stack([numeric_column(chunk, c, rows + 1, source) for c in expected])
            yield rows + 1, chunk, values
            rows += len(chunk)
    except pd.errors.ParserError as exc:
        raise InputDataError(source, f"not a readable CSV file ({exc})") from None
    except pd.errors.EmptyDataError:
        raise InputDataError(source, f"the file is empty; expected a header with {expected}") from None
    if rows == 0:
        raise InputDataError(source, f"no data rows; expected a header with {expected} and one row per line")


def check_columns(
    columns: list[str], expected: list[str], what: str, units: str, source: str, extra: bool = False
) -> None:
    """InputDataError unless ``columns`` are ``expected`` (in any order; with ``extra``, at least them)."""
    missing = [c for c in expected if c not in columns]
    unknown = [] if extra else [c for c in columns if c not in expected]
    if missing or unknown:
        problem = f"missing columns {missing}" if missing else f"unknown columns {unknown}"
        has = "has at least" if extra else "has exactly"
        raise InputDataError(source, f"{problem}; {what} {has} the columns {expected} ({units})")


def check_limits(robot, values: np.ndarray, first_row: int, source: str, tol: float = 1e-9) -> None:
    for i, joint in enumerate(robot.joints):
        lo, hi = joint.limits_in_file_units
        outside = (values[:, i] < lo - tol) | (values[:, i] > hi + tol)
        if outside.any():
            r = int(np.flatnonzero(outside)[0])
            raise InputDataError(
                source,
                f"value {values[r, i]:g} is outside the joint range {joint.describe_range()}",
                row=first_row + r,
                column=joint.code,
            )


def chosen_convention(flag: str | None, params_path: Path) -> tuple[str, str]:
    """The pose convention of ``carmkin fk``/``ik``/``plan``: ``--convention`` if given, else
    ``robot.pose_convention`` of the params :func:`carmkin.config.user_params` finds (``params_path``, or
    conf/ of the project here, or of the installed checkout: the same in every folder); and why."""
    if flag is not None:
        return check_pose_convention(flag), "--convention"
    params, where = user_params(params_path)
    return pose_convention(Params(params)), f"robot.pose_convention of {where}; --convention overrides"


def say_convention(verb: str, convention: str, why: str) -> None:
    """Say on stderr which convention the poses are in and why (once the input has been checked): a pose file
    must not mean different angles in different folders without saying so."""
    formula = {"zyx": "R = Rz(rz) Ry(ry) Rx(rx)", "xyz": "R = Rx(rx) Ry(ry) Rz(rz)"}[convention]
    print(f"carmkin {verb}: rx ry rz in the {convention} convention, {formula} ({why})", file=sys.stderr)


def check_recorded_convention(chunk: pd.DataFrame, first_row: int, source: str, convention: str, why: str):
    """InputDataError where the file's ``pose_convention`` column records another convention than the one
    it would be read in."""
    if CONVENTION_COLUMN not in chunk.columns:
        return
    values = chunk[CONVENTION_COLUMN].to_numpy()
    other = np.flatnonzero(values != convention)
    if len(other):
        row = first_row + int(other[0])
        raise InputDataError(
            source,
            f"row {row}, column {CONVENTION_COLUMN!r}: the pose is recorded in the {values[other[0]]!r} "
            f"convention, but would be read in the {convention!r} one ({why}); pass --convention "
            f"{values[other[0]]} if the file is right",
        )
