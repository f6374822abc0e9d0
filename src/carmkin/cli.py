"""The ``carmkin`` command line. Errors in the user's input exit with code 2 and one message."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from carmkin.errors import CarmkinError, InputDataError

EXIT_USAGE = 2
FK_CHUNK_ROWS = 50_000


def run_guarded(action: Callable[[], object]) -> None:
    """Run ``action``; a CarmkinError becomes one line on stderr and exit code 2."""
    try:
        action()
    except CarmkinError as exc:
        print(f"carmkin: error: {exc}", file=sys.stderr)
        raise SystemExit(EXIT_USAGE) from None


def stage_main(doc: str, stage: Callable[..., object], per_dof: bool = True,
               argv: Sequence[str] | None = None) -> None:
    """Entry point of a DVC stage: ``[--dof N] [--params params.yaml]``; ``stage(params[, dof])``."""
    from carmkin.config import load_params
    from carmkin.robot import check_dof

    parser = argparse.ArgumentParser(description=doc)
    if per_dof:
        parser.add_argument("--dof", required=True, help="DoF configuration: 5, 6, 7, 8 or 9")
    parser.add_argument("--params", default="params.yaml", help="composed params file (default: params.yaml)")
    args = parser.parse_args(argv)
    if per_dof:
        run_guarded(lambda: stage(load_params(args.params), check_dof(args.dof)))
    else:
        run_guarded(lambda: stage(load_params(args.params)))


def _numeric_column(chunk: pd.DataFrame, column: str, first_row: int, source: str) -> np.ndarray:
    """Column as floats; InputDataError naming the first empty, NaN or non-numeric cell."""
    text = chunk[column].astype(str).str.strip()
    values = pd.to_numeric(text, errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(values)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        shown = text.iloc[i]
        problem = "is empty" if shown == "" else ("is NaN" if shown.lower() in ("nan", "na") else
                                                  f"{shown!r} is not a finite number")
        raise InputDataError(source, f"value {problem}", row=first_row + i, column=column)
    return values


def fk_command(dof: int | str, input_path: Path, output_path: Path, progress: bool = True) -> int:
    """``carmkin fk``: poses, collision status and clearance for the joint rows of a CSV file."""
    from tqdm import tqdm

    from carmkin.collision import CollisionChecker
    from carmkin.files import atomic_path
    from carmkin.robot import DOF_CONFIGURATIONS, POSE_COMPONENTS, CarmTable, check_dof

    dof = check_dof(dof)
    source = str(input_path)
    if not input_path.is_file():
        raise InputDataError(source, "file not found")
    robot = CarmTable(dof)
    checker = CollisionChecker(robot)
    expected = list(DOF_CONFIGURATIONS[dof])
    rows = 0
    with atomic_path(output_path) as tmp, tqdm(desc="carmkin fk", unit="rows", disable=not progress) as bar:
        try:
            for chunk in pd.read_csv(input_path, dtype=str, keep_default_na=False, chunksize=FK_CHUNK_ROWS):
                _check_columns(list(chunk.columns), expected, dof, source)
                values = np.column_stack([_numeric_column(chunk, c, rows + 1, source) for c in expected])
                _check_limits(robot, values, rows + 1, source)
                q = robot.to_si(values)
                out = chunk.copy()
                out[list(POSE_COMPONENTS)] = robot.fk(q).as_components()
                report = checker.check(q)
                out["collides"] = report.collides
                out["clearance_mm"] = report.clearance_m * 1000.0
                out.to_csv(tmp, mode="a", header=rows == 0, index=False)
                rows += len(chunk)
                bar.update(len(chunk))
        except pd.errors.ParserError as exc:
            raise InputDataError(source, f"not a readable CSV file ({exc})") from None
        except pd.errors.EmptyDataError:
            raise InputDataError(source, f"the file is empty; expected a header with {expected}") from None
        if rows == 0:
            raise InputDataError(source, f"no data rows; expected a header with {expected} and one row per configuration")
    return rows


def _check_columns(columns: list[str], expected: list[str], dof: int, source: str) -> None:
    missing = [c for c in expected if c not in columns]
    unknown = [c for c in columns if c not in expected]
    if missing or unknown:
        problem = f"missing columns {missing}" if missing else f"unknown columns {unknown}"
        raise InputDataError(source, f"{problem}; a {dof}-DoF joint file has exactly the columns {expected} "
                                     "(prismatic joints in m, revolute in deg)")


def _check_limits(robot, values: np.ndarray, first_row: int, source: str, tol: float = 1e-9) -> None:
    for i, joint in enumerate(robot.joints):
        lo, hi = joint.limits_in_file_units
        outside = (values[:, i] < lo - tol) | (values[:, i] > hi + tol)
        if outside.any():
            r = int(np.flatnonzero(outside)[0])
            raise InputDataError(source, f"value {values[r, i]:g} is outside the joint range {joint.describe_range()}",
                                 row=first_row + r, column=joint.code)


def params_command(overrides: Sequence[str], output: Path, check: bool) -> int:
    """``carmkin params``: compose conf/ into params.yaml, or check that it is up to date."""
    import yaml

    from carmkin.config import compose, dump, validate

    composed = compose(overrides)
    validate(composed)
    if check:
        current = yaml.safe_load(output.read_text()) if output.is_file() else None
        if current != composed:
            print(f"{output} differs from conf/ composed with {list(overrides)}; run `carmkin params`",
                  file=sys.stderr)
            return 1
        print(f"{output} matches conf/")
        return 0
    from carmkin.files import write_atomic

    write_atomic(output, lambda tmp: tmp.write_text(dump(composed)))
    print(f"wrote {output}")
    return 0


def sandbox_command(dest: Path, overrides: Sequence[str]) -> Path:
    """``carmkin sandbox``: a fresh copy of the project with params composed from ``overrides``."""
    from carmkin.sandbox import make_sandbox

    made = make_sandbox(dest, overrides)
    print(f"project copied to {made} with params composed from {list(overrides)}; "
          f"run `dvc repro` there (MLflow store: {made / 'mlflow.db'})")
    return made


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="carmkin",
        description="Kinematics of a C-arm fluoroscope on an operating table: models, data and checks.",
        epilog="Bad input exits with code 2 and a message naming the file, row, column and allowed range.")
    verbs = parser.add_subparsers(dest="verb", required=True, metavar="VERB")
    fk = verbs.add_parser("fk", help="forward kinematics + collision check of joint rows in a CSV file",
                          description="Read joint columns by code (CL CV CW CH CT CO TV TL TT; prismatic in m, "
                                      "revolute in deg) and write the same rows plus tx ty tz (m), rx ry rz (deg, "
                                      "R = Rz(rz) Ry(ry) Rx(rx), C-arm isocentre in the table-top frame), collides "
                                      "and clearance_mm (empty when colliding).")
    fk.add_argument("--dof", required=True, help="DoF configuration: 5, 6, 7, 8 or 9")
    fk.add_argument("--input", required=True, type=Path, help="CSV with exactly the DoF's joint columns")
    fk.add_argument("--output", required=True, type=Path, help="CSV to write (only written if every row is valid)")
    fk.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    params = verbs.add_parser("params", help="compose conf/ into params.yaml (the file every stage reads)",
                              description="Compose conf/config.yaml with Hydra (plus optional overrides such "
                                          "as profile=smoke) and write it to params.yaml, or --check it.")
    params.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. profile=smoke generate.seed=7")
    params.add_argument("--output", type=Path, default=Path("params.yaml"), help="file to write (default params.yaml)")
    params.add_argument("--check", action="store_true", help="exit 1 if the file differs from the composition")
    sandbox = verbs.add_parser("sandbox", help="copy the project to a folder and compose its params there",
                               description="Copy the project (git-tracked and unignored files) to DEST as a new "
                                           "git repository with params.yaml composed from the overrides, e.g. "
                                           "`carmkin sandbox build/smoke profile=smoke`; then run `dvc repro` in DEST. "
                                           "The working copy, its outputs and its MLflow store are not touched.")
    sandbox.add_argument("dest", type=Path, help="folder to create (replaced if it exists)")
    sandbox.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. profile=smoke")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    status = 0

    def action() -> None:
        nonlocal status
        if args.verb == "fk":
            rows = fk_command(args.dof, args.input, args.output, progress=not args.no_progress)
            print(f"wrote {rows} rows to {args.output}")
        elif args.verb == "params":
            status = params_command(args.overrides, args.output, args.check)
        elif args.verb == "sandbox":
            sandbox_command(args.dest, args.overrides)

    run_guarded(action)
    return status


if __name__ == "__main__":
    sys.exit(main())
