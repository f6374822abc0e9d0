"""Reading the user's CSV files in chunks, refusing the first bad header, cell or joint value by row and
column."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from carmkin.errors import InputDataError

FK_CHUNK_ROWS = 50_000
IK_CHUNK_ROWS = 10_000


def numeric_column(
    chunk: pd.DataFrame, column: str, first_row: int, source: str, row_numbers: np.ndarray | None = None
) -> np.ndarray:
    """Column as floats; InputDataError naming the first empty, NaN or non-numeric cell (by its row:
    ``first_row`` + position, or ``row_numbers[position]``)."""
    text = chunk[column].astype(str).str.strip()
    values = pd.to_numeric(text, errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(values)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        shown = text.iloc[i]
        problem = (
            "is empty"
            if shown == ""
            else ("is NaN" if shown.lower() in ("nan", "na") else f"{shown!r} is not a finite number")
        )
        row = first_row + i if row_numbers is None else int(row_numbers[i])
        raise InputDataError(source, f"value {problem}", row=row, column=column)
    return values


def read_checked(path: Path, expected: list[str], what: str, units: str, chunk_rows: int = FK_CHUNK_ROWS):
    """Yield (first row number, chunk, (n, k) float values of ``expected``) of a CSV read in chunks.

    Raises InputDataError naming the file, row and column on the first bad header, cell or empty file.
    """
    source = str(path)
    if not path.is_file():
        raise InputDataError(source, "file not found")
    rows = 0
    try:
        for chunk in pd.read_csv(path, dtype=str, keep_default_na=False, chunksize=chunk_rows):
            check_columns(list(chunk.columns), expected, what, units, source)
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
