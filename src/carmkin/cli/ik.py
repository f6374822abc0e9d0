"""``carmkin ik``: joints for the poses of a CSV file by analytic, ml, numeric or hybrid IK (see
carmkin.kinematics.ik)."""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from carmkin.choices import CONVENTION_COLUMN, JOINT_CODES, POSE_COMPONENTS, check_dof
from carmkin.cli.arguments import (
    PATIENT_HELP,
    check_chunk_rows,
    chunk_argument,
    file_arguments,
    params_argument,
)
from carmkin.cli.csvfiles import (
    FK_EXTRAS,
    IK_CHUNK_ROWS,
    check_input,
    check_numbers,
    check_output,
    check_recorded_convention,
    chosen_convention,
    header,
    read_checked,
    say_convention,
)
from carmkin.cli.patient import checker_for, chosen_patient
from carmkin.cli.plan import VIEW_COLUMN, read_waypoints
from carmkin.config import load_params, user_params
from carmkin.errors import CarmkinError
from carmkin.files import atomic_path
from carmkin.kinematics.ik import OUTPUT_EXTRAS, AnalyticSolver, NumericIk, check_method
from carmkin.kinematics.robot import CarmTable
from carmkin.planning.settings import planning
from carmkin.settings import Params, ik_rule, tracking
from carmkin.settings import solver as solver_settings
from carmkin.tracking.runs import tracking_uri


def load_ik_model(dof: int, uri: str | None, params_path: Path):
    """The MLflow model behind ``--model`` (default ``models:/carmkin-ik-<dof>dof@best``) as a
    KinematicsModel."""
    import mlflow
    from mlflow.exceptions import MlflowException

    uri = uri or f"models:/carmkin-ik-{dof}dof@best"
    if params_path.is_file():
        mlflow.set_tracking_uri(tracking_uri(tracking(Params(load_params(params_path)))))
    try:
        model = mlflow.pyfunc.load_model(uri).unwrap_python_model().model
    except (MlflowException, OSError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CarmkinError(
            f"model {uri!r} cannot be loaded from the MLflow store {mlflow.get_tracking_uri()} "
            f"({first}); run `make repro` to train and register models, or pass --model "
            "with an existing models:/NAME@ALIAS, models:/NAME/VERSION or runs:/ URI"
        ) from None
    if getattr(model, "direction", None) != "ik" or getattr(model, "dof", None) != dof:
        raise CarmkinError(
            f"model {uri!r} is a {getattr(model, 'dof', '?')}-DoF {getattr(model, 'direction', '?')} "
            f"model; --dof {dof} needs a {dof}-DoF ik model"
        )
    return model


def clearances(checker, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N,) the C-arm's clearance (mm) to the table and to the patient at (N, nq) configurations (SI; NaN
    rows: unsolved): NaN where in contact, or for the patient where there is none."""
    table, patient = np.full(len(q), np.nan), np.full(len(q), np.nan)
    solved = np.flatnonzero(np.all(np.isfinite(q), axis=1))
    if len(solved):
        report = checker.check(q[solved])
        table[solved] = report.clearance_m * 1000.0
        if report.patient_clearance_m is not None:
            patient[solved] = report.patient_clearance_m * 1000.0
    return table, patient


def solve_views(
    dof: int,
    input_path: Path,
    output_path: Path,
    params_path: Path,
    convention: str,
    why: str,
    patient: str | None,
    continuity: bool,
) -> int:
    """``carmkin ik`` of a view file: each row's view placed (aimed at its target, at its table position, or
    where it is free nearest ``planning.view_position``) and solved by the exact IK; a view no reachable
    position of which is free is written with empty joints, status ``collides``, and the reason on stderr."""
    params = Params(user_params(params_path)[0])
    robot = CarmTable(dof, pose_convention=convention)
    check_numbers(input_path, [*JOINT_CODES, *POSE_COMPONENTS])
    body, _ = chosen_patient(patient, params)
    checker = checker_for(robot, body)
    rule = ik_rule(params)
    waypoints = read_waypoints(robot, input_path, planning(params), rule, convention, why, checker, body)
    solver = AnalyticSolver(robot, rule, checker, solver_settings(params))
    frames, previous = [], None
    for waypoint in waypoints:
        if waypoint.impossible:
            print(f"carmkin ik: {waypoint.label}: {waypoint.impossible}", file=sys.stderr)
            out = pd.DataFrame(np.full((1, robot.nq), np.nan), columns=list(robot.codes))
            for column in OUTPUT_EXTRAS:
                out[column] = np.nan
            out["status"], out["collides"] = "collides", True
        else:
            solved = solver.solve(np.asarray(waypoint.pose, dtype=float)[None], continuity, previous)
            if continuity and solved.converged[0]:
                previous = solved.q[0]
            out = pd.DataFrame(robot.from_si(solved.q), columns=list(robot.codes))
            for column in OUTPUT_EXTRAS:
                out[column] = getattr(solved, column)
        frames.append(out)
    result = pd.concat(frames, ignore_index=True)
    q = robot.to_si(result[list(robot.codes)].to_numpy(dtype=float))
    result["table_clearance_mm"], result["patient_clearance_mm"] = clearances(checker, q)
    with atomic_path(output_path) as tmp:
        result.to_csv(tmp, index=False, float_format="%.10g")
    return len(result)


def ik_command(
    dof: int | str,
    input_path: Path,
    output_path: Path,
    method: str,
    model_uri: str | None = None,
    params_path: Path = Path("params.yaml"),
    progress: bool = True,
    continuity: bool = False,
    tol_mm: float | None = None,
    tol_deg: float | None = None,
    convention: str | None = None,
    patient: str | None = None,
    chunk_rows: int = IK_CHUNK_ROWS,
) -> int:
    """Solve every pose of ``input_path``, ``chunk_rows`` at a time, and write the joints and flags to
    ``output_path``; return the rows.
    ``continuity`` (analytic only): the rows are a path, each solution the one closest to the previous row's
    (see :meth:`AnalyticSolver.solve`); ``tol_mm``, ``tol_deg`` (analytic only): the tolerance instead of
    ``ik_solver.tol_mm`` and ``tol_deg``; ``convention``: the poses' convention instead of
    ``robot.pose_convention`` of ``params_path`` (zyx without one). A ``pose_convention`` column (as ``carmkin
    fk`` writes) must name the same one. ``patient``: the CT on the table top (``--patient``; default
    ``robot.patient``): the solutions keep off it too, and each row's clearance to the table and to the
    patient is written (``table_clearance_mm``, ``patient_clearance_mm``; empty where in contact or without
    one). A file with a ``view`` column is read as ``carmkin plan`` reads one (named views, an optional
    ``target`` in the patient, optional table positions; analytic only): :func:`solve_views`."""
    dof, method = check_dof(dof), check_method(method)
    check_flags(method, continuity, tol_mm, tol_deg)
    check_chunk_rows(chunk_rows)
    check_input(input_path)
    check_output("--output", output_path, [input_path])
    convention, why = chosen_convention(convention, params_path)
    if VIEW_COLUMN in header(input_path):
        if method != "analytic":
            raise CarmkinError(f"a view file needs --method analytic (got --method {method})")
        return solve_views(dof, input_path, output_path, params_path, convention, why, patient, continuity)
    optional = (CONVENTION_COLUMN, *JOINT_CODES, *FK_EXTRAS)  # a carmkin fk file is read as it is
    n_rows = 0
    for first_row, chunk, _ in read_checked(input_path, *POSE_FILE, optional=optional):
        check_recorded_convention(chunk, first_row, str(input_path), convention, why)
        n_rows += len(chunk)  # every row checked before any work
    say_convention("ik", convention, why)
    model = load_ik_model(dof, model_uri, params_path) if method in ("ml", "hybrid") else None
    params = Params(user_params(params_path)[0])
    if model is not None and model.pose_convention != convention:
        raise CarmkinError(
            f"the model learned poses in the {model.pose_convention!r} convention; the poses are read in "
            f"{convention!r} ({why}): pass --convention {model.pose_convention} or use another model"
        )
    solve = PoseSolver(dof, method, model, params, convention, patient, tol_mm, tol_deg, continuity)
    rows = 0
    with (
        atomic_path(output_path) as tmp,
        tqdm(total=n_rows, desc=f"carmkin ik ({method})", unit="poses", disable=not progress) as bar,
    ):
        for _, chunk, poses in read_checked(input_path, *POSE_FILE, chunk_rows=chunk_rows, optional=optional):
            solve(poses).to_csv(tmp, mode="a", header=rows == 0, index=False, float_format="%.10g")
            rows += len(chunk)
            bar.update(len(chunk))
    return rows


#: What ``carmkin ik`` reads: the pose columns, what the file is, its units.
POSE_FILE = (list(POSE_COMPONENTS), "a pose file", "tx ty tz in m, rx ry rz in deg")


def check_flags(method: str, continuity: bool, tol_mm: float | None, tol_deg: float | None) -> None:
    """Refuse flags the method does not take, and tolerances that are not numbers > 0."""
    if continuity and method != "analytic":
        raise CarmkinError(f"--continuity needs --method analytic (got --method {method})")
    for flag, value in (("--tol-mm", tol_mm), ("--tol-deg", tol_deg)):
        if value is not None and method != "analytic":
            raise CarmkinError(f"{flag} needs --method analytic (got --method {method})")
        if value is not None and not (np.isfinite(value) and value > 0):
            raise CarmkinError(f"{flag} must be a number > 0 (got {value})")


class PoseSolver:
    """One method's solutions of chunks of poses, as the output rows (joints, flags, clearances); the
    analytic solver's ``continuity`` carries the last solution from one chunk to the next."""

    def __init__(self, dof, method, model, params, convention, patient, tol_mm, tol_deg, continuity):
        settings = solver_settings(params)
        settings = replace(
            settings,
            tol_mm=settings.tol_mm if tol_mm is None else tol_mm,
            tol_deg=settings.tol_deg if tol_deg is None else tol_deg,
        )
        self.robot = robot = CarmTable(dof, pose_convention=convention)
        body, _ = chosen_patient(patient, params)
        self.solver = NumericIk(robot, settings, checker_for(robot, body))
        self.analytic = (
            AnalyticSolver(robot, ik_rule(params), self.solver.checker, settings)
            if method == "analytic"
            else None
        )
        self.method, self.model, self.continuity, self.previous = method, model, continuity, None

    def __call__(self, poses: np.ndarray) -> pd.DataFrame:
        robot, seeds, seed_us = self.robot, None, None
        if self.model is not None:
            start = time.perf_counter()
            predicted = self.model.predict(pd.DataFrame(poses, columns=list(POSE_COMPONENTS)))
            seed_us = np.full(len(poses), (time.perf_counter() - start) * 1e6 / len(poses))
            seeds = robot.to_si(predicted[list(robot.codes)].to_numpy())
        if self.analytic is not None:
            solved = self.analytic.solve(poses, self.continuity, self.previous)
            found = np.flatnonzero(solved.converged)
            self.previous = solved.q[found[-1]] if len(found) else self.previous
        elif self.method == "ml":
            solved = self.solver.assess(poses, seeds, seed_us)
        else:
            solved = self.solver.solve(poses, seeds, seed_time_us=seed_us)
        out = pd.DataFrame(robot.from_si(solved.q), columns=list(robot.codes))
        for column in OUTPUT_EXTRAS:
            out[column] = getattr(solved, column)
        out["table_clearance_mm"], out["patient_clearance_mm"] = clearances(self.solver.checker, solved.q)
        return out


DESCRIPTION = (
    "Read tx ty tz (m) and rx ry rz (deg; the table-top frame; in params.yaml's "
    "robot.pose_convention: zyx, the default, R = Rz(rz) Ry(ry) Rx(rx); xyz, R = Rx(rx) Ry(ry) Rz(rz)) "
    "per row and write the DoF's joint codes (m, deg) plus pos_err_mm, rot_err_deg (FK of the "
    "joints against the pose), converged, within_limits, collides, iterations, time_us and "
    "status (ok, collides, unreachable, missed). analytic (default): the closed form, revolute "
    "joints from the rotation and the redundancy rule (params.yaml robot.ik) for the prismatic "
    "ones, exact; a pose is solved where a configuration within the limits reaches it within --tol-mm "
    "and --tol-deg (pos_err_mm, rot_err_deg: the residual); unreachable beyond them, its errors then the "
    "distance to the nearest configuration within the limits; clearance_mm: measured where the rule's "
    "solution collided and another was searched. ml: the "
    "registered model's prediction (clipped to the limits); numeric: Levenberg-Marquardt on "
    "Pinocchio Jacobians from mid-range; hybrid: the prediction as its seed. numeric and "
    "hybrid retry from further seeds when a solution collides or misses the pose (missed). "
    "--continuity (analytic): the rows are a path, each row's solution the collision-free one "
    "closest to the previous row's (weighted as the rule), the first row the rule's. A file with a "
    "'view' column is read as carmkin plan reads one: named views, an optional target (a structure "
    "of the patient's label map or x y z in the CT's mm: the isocentre is put there), optional table "
    "positions; a view without either is placed where it is free (docs/planning.md)."
)


def arguments(verb: argparse.ArgumentParser) -> None:
    file_arguments(verb, "CSV with the columns tx ty tz rx ry rz (and those carmkin fk writes beside them)")
    verb.add_argument(
        "--method", default="analytic", help="analytic (closed form; the default), ml, numeric or hybrid"
    )
    verb.add_argument(
        "--continuity",
        action="store_true",
        help="analytic: treat the rows as a path (each solution closest to the previous one)",
    )
    verb.add_argument(
        "--convention",
        default=None,
        help="rx ry rz as zyx or xyz (default: robot.pose_convention of --params, zyx without one); a "
        "pose_convention column in the file must name the same",
    )
    verb.add_argument(
        "--tol-mm",
        type=float,
        default=None,
        help="analytic: a pose is solved when FK is within this many mm of it (default ik_solver.tol_mm)",
    )
    verb.add_argument(
        "--tol-deg",
        type=float,
        default=None,
        help="analytic: ... and within this many deg (default ik_solver.tol_deg)",
    )
    verb.add_argument(
        "--model", default=None, help="MLflow model URI (default models:/carmkin-ik-<dof>dof@best)"
    )
    params_argument(verb, " for the MLflow store, ik_solver settings and robot.pose_convention")
    verb.add_argument("--patient", default=None, help=PATIENT_HELP)
    chunk_argument(verb, IK_CHUNK_ROWS)


def run(args: argparse.Namespace) -> int:
    rows = ik_command(
        args.dof,
        args.input,
        args.output,
        args.method,
        args.model,
        args.params,
        progress=not args.no_progress,
        continuity=args.continuity,
        tol_mm=args.tol_mm,
        tol_deg=args.tol_deg,
        convention=args.convention,
        patient=args.patient,
        chunk_rows=args.chunk_rows,
    )
    print(f"wrote {rows} rows to {args.output}")
    return 0
