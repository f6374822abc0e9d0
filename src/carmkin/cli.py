"""The ``carmkin`` command line. Errors in the user's input exit with code 2 and one message."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from carmkin.errors import CarmkinError, InputDataError, Terminated, interruption

EXIT_USAGE = 2
FK_CHUNK_ROWS = 50_000
IK_CHUNK_ROWS = 10_000


def _not_an_interruption(record: logging.LogRecord) -> bool:
    """Drop Optuna's "trial failed" traceback when the failure is Ctrl-C / SIGTERM: run_guarded reports it once."""
    return not (record.exc_info and isinstance(record.exc_info[1], KeyboardInterrupt))


logging.getLogger("optuna.study._optimize").addFilter(_not_an_interruption)


def run_guarded(action: Callable[[], object]) -> None:
    """Run ``action``; a CarmkinError becomes one line on stderr and exit code 2, SIGTERM exit 143, Ctrl-C 130."""
    try:
        action()
    except CarmkinError as exc:
        print(f"carmkin: error: {exc}", file=sys.stderr)
        raise SystemExit(EXIT_USAGE) from None
    except BaseException as exc:
        stop = interruption(exc)
        if stop is None:
            raise
        print(f"carmkin: stopped ({stop or 'interrupted'}); no partial output was kept, its MLflow run is KILLED; "
              "rerun to resume", file=sys.stderr)
        raise SystemExit(143 if isinstance(stop, Terminated) else 130) from None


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
    robot = CarmTable(dof)
    checker = CollisionChecker(robot)
    expected = list(DOF_CONFIGURATIONS[dof])
    rows = 0
    what = f"a {dof}-DoF joint file"
    with atomic_path(output_path) as tmp, tqdm(desc="carmkin fk", unit="rows", disable=not progress) as bar:
        for first_row, chunk, values in _read_checked(input_path, expected, what, "prismatic joints in m, revolute in deg"):
            _check_limits(robot, values, first_row, source)
            q = robot.to_si(values)
            out = chunk.copy()
            out[list(POSE_COMPONENTS)] = robot.fk(q).as_components()
            report = checker.check(q)
            out["collides"] = report.collides
            out["clearance_mm"] = report.clearance_m * 1000.0
            out.to_csv(tmp, mode="a", header=rows == 0, index=False)
            rows += len(chunk)
            bar.update(len(chunk))
    return rows


def _read_checked(path: Path, expected: list[str], what: str, units: str, chunk_rows: int = FK_CHUNK_ROWS):
    """Yield (first row number, chunk, (n, k) float values of ``expected``) of a CSV read in chunks.

    Raises InputDataError naming the file, row and column on the first bad header, cell or empty file.
    """
    source = str(path)
    if not path.is_file():
        raise InputDataError(source, "file not found")
    rows = 0
    try:
        for chunk in pd.read_csv(path, dtype=str, keep_default_na=False, chunksize=chunk_rows):
            _check_columns(list(chunk.columns), expected, what, units, source)
            values = np.column_stack([_numeric_column(chunk, c, rows + 1, source) for c in expected])
            yield rows + 1, chunk, values
            rows += len(chunk)
    except pd.errors.ParserError as exc:
        raise InputDataError(source, f"not a readable CSV file ({exc})") from None
    except pd.errors.EmptyDataError:
        raise InputDataError(source, f"the file is empty; expected a header with {expected}") from None
    if rows == 0:
        raise InputDataError(source, f"no data rows; expected a header with {expected} and one row per line")


def _check_columns(columns: list[str], expected: list[str], what: str, units: str, source: str) -> None:
    missing = [c for c in expected if c not in columns]
    unknown = [c for c in columns if c not in expected]
    if missing or unknown:
        problem = f"missing columns {missing}" if missing else f"unknown columns {unknown}"
        raise InputDataError(source, f"{problem}; {what} has exactly the columns {expected} ({units})")


def _check_limits(robot, values: np.ndarray, first_row: int, source: str, tol: float = 1e-9) -> None:
    for i, joint in enumerate(robot.joints):
        lo, hi = joint.limits_in_file_units
        outside = (values[:, i] < lo - tol) | (values[:, i] > hi + tol)
        if outside.any():
            r = int(np.flatnonzero(outside)[0])
            raise InputDataError(source, f"value {values[r, i]:g} is outside the joint range {joint.describe_range()}",
                                 row=first_row + r, column=joint.code)


def load_ik_model(dof: int, uri: str | None, params_path: Path):
    """The MLflow model behind ``--model`` (default ``models:/carmkin-ik-<dof>dof@best``) as a KinematicsModel."""
    import mlflow
    from mlflow.exceptions import MlflowException

    from carmkin.config import load_params
    from carmkin.errors import CarmkinError
    from carmkin.tracking import tracking_uri

    uri = uri or f"models:/carmkin-ik-{dof}dof@best"
    if params_path.is_file():
        mlflow.set_tracking_uri(tracking_uri(load_params(params_path)))
    try:
        model = mlflow.pyfunc.load_model(uri).unwrap_python_model().model
    except (MlflowException, OSError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CarmkinError(f"model {uri!r} cannot be loaded from the MLflow store {mlflow.get_tracking_uri()} "
                           f"({first}); run `make repro` to train and register models, or pass --model "
                           "with an existing models:/NAME@ALIAS, models:/NAME/VERSION or runs:/ URI") from None
    if getattr(model, "direction", None) != "ik" or getattr(model, "dof", None) != dof:
        raise CarmkinError(f"model {uri!r} is a {getattr(model, 'dof', '?')}-DoF {getattr(model, 'direction', '?')} "
                           f"model; --dof {dof} needs a {dof}-DoF ik model")
    return model


def ik_command(dof: int | str, input_path: Path, output_path: Path, method: str, model_uri: str | None = None,
               params_path: Path = Path("params.yaml"), progress: bool = True) -> int:
    """``carmkin ik``: joints for the poses of a CSV file by ml, numeric or hybrid IK; see carmkin.ik."""
    import time

    from tqdm import tqdm

    from carmkin.config import get, load_params
    from carmkin.files import atomic_path
    from carmkin.ik import OUTPUT_EXTRAS, NumericIk, SolverSettings, check_method
    from carmkin.robot import POSE_COMPONENTS, CarmTable, check_dof

    dof, method = check_dof(dof), check_method(method)
    expected, what, units = list(POSE_COMPONENTS), "a pose file", "tx ty tz in m, rx ry rz in deg"
    n_rows = sum(len(chunk) for _, chunk, _ in _read_checked(input_path, expected, what, units))  # checked first
    model = load_ik_model(dof, model_uri, params_path) if method != "numeric" else None
    settings = SolverSettings(**get(load_params(params_path), "ik_solver")) if params_path.is_file() \
        else SolverSettings()
    robot = CarmTable(dof)
    solver = NumericIk(robot, settings)
    rows = 0
    with atomic_path(output_path) as tmp, tqdm(total=n_rows, desc=f"carmkin ik ({method})", unit="poses",
                                               disable=not progress) as bar:
        for _, chunk, poses in _read_checked(input_path, expected, what, units, chunk_rows=IK_CHUNK_ROWS):
            seeds, seed_us = None, None
            if model is not None:
                start = time.perf_counter()
                predicted = model.predict(pd.DataFrame(poses, columns=expected))
                seed_us = np.full(len(poses), (time.perf_counter() - start) * 1e6 / len(poses))
                seeds = robot.to_si(predicted[list(robot.codes)].to_numpy())
            if method == "ml":
                solved = solver.assess(poses, seeds, seed_us)
            else:
                solved = solver.solve(poses, seeds, seed_time_us=seed_us)
            out = pd.DataFrame(robot.from_si(solved.q), columns=list(robot.codes))
            for column in OUTPUT_EXTRAS:
                out[column] = getattr(solved, column)
            out.to_csv(tmp, mode="a", header=rows == 0, index=False, float_format="%.10g")
            rows += len(chunk)
            bar.update(len(chunk))
    return rows


def tune_main(args: argparse.Namespace) -> dict:
    """``carmkin tune``: the study from --study or from --dof/--direction/--family/--component."""
    from carmkin.config import get, load_params
    from carmkin.errors import CarmkinError
    from carmkin.robot import check_dof
    from carmkin.workers import StudyTarget, tune_command

    params = load_params(args.params)
    by_parts = [args.dof, args.direction, args.family, args.component]
    if (args.study is None) == all(v is None for v in by_parts) or (args.study is None and None in by_parts):
        raise CarmkinError("name the study with --study NAME, or give all of --dof --direction --family --component")
    target = None if args.study else StudyTarget(str(get(params, "profile.name")), check_dof(args.dof),
                                                 args.direction, args.family, args.component)
    return tune_command(params, args.storage or str(get(params, "tuning.storage")), args.n_trials, args.study, target)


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


def _file_arguments(verb: argparse.ArgumentParser, input_help: str) -> None:
    """--dof, --input, --output and --no-progress of the file-to-file verbs."""
    verb.add_argument("--dof", required=True, help="DoF configuration: 5, 6, 7, 8 or 9")
    verb.add_argument("--input", required=True, type=Path, help=input_help)
    verb.add_argument("--output", required=True, type=Path, help="CSV to write (only written if every row is valid)")
    verb.add_argument("--no-progress", action="store_true", help="hide the progress bar")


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
    _file_arguments(fk, "CSV with exactly the DoF's joint columns")
    ik = verbs.add_parser("ik", help="joints for the poses of a CSV file: ml, numeric or hybrid inverse kinematics",
                          description="Read tx ty tz (m) and rx ry rz (deg) per row and write the DoF's joint codes "
                                      "(m, deg) plus pos_err_mm, rot_err_deg (FK of the joints against the pose), "
                                      "converged, within_limits, collides, iterations and time_us. ml: the registered "
                                      "model's prediction (clipped to the limits); numeric: Levenberg-Marquardt on "
                                      "Pinocchio Jacobians from mid-range; hybrid: the prediction as its seed. numeric "
                                      "and hybrid retry from further seeds when a solution collides or misses the pose.")
    _file_arguments(ik, "CSV with exactly the columns tx ty tz rx ry rz")
    ik.add_argument("--method", default="hybrid", help="ml, numeric or hybrid (default hybrid)")
    ik.add_argument("--model", default=None, help="MLflow model URI (default models:/carmkin-ik-<dof>dof@best)")
    ik.add_argument("--params", type=Path, default=Path("params.yaml"),
                    help="params file for the MLflow store and ik_solver settings (default params.yaml)")
    tune = verbs.add_parser("tune", help="an Optuna worker: run more trials of one study in a shared storage",
                            description="Run --n-trials more trials of one of the train stage's studies in the "
                                        "Optuna storage --storage (default: params.yaml tuning.storage). Start the "
                                        "same command on several processes or machines to share the study; each "
                                        "adds its own trials. Name the study (--study, as in `optuna studies` or "
                                        "MLflow's optuna_study tag) or give --dof --direction --family --component; "
                                        "--n-trials 0 only creates it and prints its name.")
    tune.add_argument("--study", default=None, help="study name <profile>-dof<N>-<direction>-<family>-<component>-<hash>")
    tune.add_argument("--dof", default=None, help="with --direction, --family, --component instead of --study")
    tune.add_argument("--direction", default=None, help="fk or ik")
    tune.add_argument("--family", default=None, help="model family, e.g. gbm")
    tune.add_argument("--component", default=None, help="pose component (fk) or joint code (ik)")
    tune.add_argument("--n-trials", type=int, required=True, help="trials this worker adds (0: create only)")
    tune.add_argument("--storage", default=None, help="Optuna storage URL (sqlite:///..., postgresql://...)")
    tune.add_argument("--params", type=Path, default=Path("params.yaml"), help="params file (default params.yaml)")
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
        elif args.verb == "ik":
            rows = ik_command(args.dof, args.input, args.output, args.method, args.model, args.params,
                              progress=not args.no_progress)
            print(f"wrote {rows} rows to {args.output}")
        elif args.verb == "tune":
            print(json.dumps(tune_main(args), sort_keys=True))
        elif args.verb == "params":
            status = params_command(args.overrides, args.output, args.check)
        elif args.verb == "sandbox":
            sandbox_command(args.dest, args.overrides)

    run_guarded(action)
    return status


if __name__ == "__main__":
    sys.exit(main())
