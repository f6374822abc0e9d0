"""The arguments several verbs share (imported by each verb's module as it declares its own)."""

from __future__ import annotations

import argparse
from pathlib import Path

from carmkin.choices import dof_help
from carmkin.errors import CarmkinError

PATIENT_HELP = (
    "the CT on the table top: none, example (DiffDRR's chest CT), a NIfTI file or a DICOM series folder "
    "(default: robot.patient of --params); the C-arm is kept off it, its clearance in patient_clearance_mm"
)


def file_arguments(verb: argparse.ArgumentParser, input_help: str) -> None:
    """--dof, --input, --output and --no-progress of the file-to-file verbs."""
    verb.add_argument("--dof", required=True, help=dof_help())
    verb.add_argument("--input", required=True, type=Path, help=input_help)
    verb.add_argument(
        "--output", required=True, type=Path, help="CSV to write (only written if every row is valid)"
    )
    verb.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def chunk_argument(verb: argparse.ArgumentParser, default: int) -> None:
    """--chunk-rows: rows read, solved and written at a time."""
    verb.add_argument(
        "--chunk-rows",
        type=int,
        default=default,
        help=f"rows read, solved and written at a time (default {default:,}): the memory grows with it, not "
        "with the file",
    )


def check_chunk_rows(chunk_rows: int) -> int:
    if isinstance(chunk_rows, bool) or not isinstance(chunk_rows, int) or chunk_rows < 1:
        raise CarmkinError(f"--chunk-rows must be an integer >= 1 (got {chunk_rows})")
    return chunk_rows


def params_argument(verb: argparse.ArgumentParser, what: str = "") -> None:
    """--params (default params.yaml), ``what`` saying what the verb reads from it."""
    verb.add_argument(
        "--params", type=Path, default=Path("params.yaml"), help=f"params file{what} (default params.yaml)"
    )
