"""``carmkin plan``: collision-free motion through the waypoints of a CSV file (named views, poses or joint
configurations), time-parametrised; writes the trajectory's rows and a summary per segment."""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from carmkin.choices import CONVENTION_COLUMN, DOF_CONFIGURATIONS, JOINT_CODES, POSE_COMPONENTS, check_dof
from carmkin.cli.arguments import PATIENT_HELP, file_arguments, params_argument
from carmkin.cli.csvfiles import (
    check_input,
    check_limits,
    check_numbers,
    check_output,
    check_recorded_convention,
    chosen_convention,
    numeric_column,
    read_text,
    say_convention,
)
from carmkin.cli.patient import checker_for, chosen_patient
from carmkin.config import user_params
from carmkin.errors import CarmkinError, InputDataError
from carmkin.files import atomic_path
from carmkin.imaging.patient import Patient
from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.ik import AnalyticSolver
from carmkin.kinematics.robot import CarmTable
from carmkin.planning.planner import Segment, TourPlanner, Waypoint, joint_limits
from carmkin.planning.settings import PlanningSettings, planning
from carmkin.planning.timing import check_profile
from carmkin.planning.trajectory import Trajectory, sample, timed
from carmkin.planning.views import place_view, view_configuration
from carmkin.settings import IkRule, Params, ik_rule, solver

VIEW_COLUMN = "view"
#: A view row's optional aim: a structure of the patient's label map or a point in the CT's world mm.
TARGET_COLUMN = "target"
#: Waypoints one command plans at most.
MAX_WAYPOINTS = 1000


def _frame(path: Path) -> pd.DataFrame:
    source, frame = str(path), read_text(path)
    if not len(frame):
        raise InputDataError(source, "no data rows; expected one waypoint per row")
    if len(frame) > MAX_WAYPOINTS:
        raise InputDataError(source, f"{len(frame)} waypoints; carmkin plan takes at most {MAX_WAYPOINTS}")
    return frame


def read_waypoints(
    robot: CarmTable,
    path: Path,
    settings: PlanningSettings,
    rule: IkRule,
    convention: str,
    why: str,
    checker: CollisionChecker | None = None,
    patient: Patient | None = None,
) -> list[Waypoint]:
    """The waypoints of a file whose columns are ``view`` (a name of ``planning.views``) with an optional
    ``target`` (a structure of the patient's label map, or a point ``x y z`` in the CT's world mm: the
    isocentre is put there) and optional prismatic joint columns (the table position, m), or the DoF's joint
    columns (m, deg; other columns ignored), or the pose columns tx..rz (m, deg; optionally
    ``pose_convention``). A view row with neither a target nor a position is placed where it is free (the
    nearest free position to ``planning.view_position``, :func:`carmkin.planning.views.free_view`, against
    ``checker``'s table and patient); where none is, the waypoint says why. Every row is checked before any
    work; InputDataError names the row and column."""
    frame, source = _frame(path), str(path)
    rows = np.arange(1, len(frame) + 1)
    codes = list(DOF_CONFIGURATIONS[robot.dof])
    columns = list(frame.columns)
    if VIEW_COLUMN in columns:
        return _view_waypoints(robot, frame, source, settings, rule, checker, patient)
    if all(c in columns for c in codes):
        values = np.column_stack([numeric_column(frame, c, 1, source) for c in codes])
        check_limits(robot, values, 1, source)
        return [Waypoint(f"row {r}", q=q) for r, q in zip(rows, robot.to_si(values))]
    pose_columns = list(POSE_COMPONENTS)
    if all(c in columns for c in pose_columns):
        unknown = [c for c in columns if c not in [*pose_columns, CONVENTION_COLUMN]]
        if unknown:
            raise InputDataError(source, f"unknown columns {unknown}; a pose file has {pose_columns}")
        check_recorded_convention(frame, 1, source, convention, why)
        poses = np.column_stack([numeric_column(frame, c, 1, source) for c in pose_columns])
        return [Waypoint(f"row {r}", pose=p) for r, p in zip(rows, poses)]
    raise InputDataError(
        source,
        f"columns {columns}: a waypoint file has a 'view' column (a name of planning.views: "
        f"{list(settings.views)}), or the {robot.dof}-DoF joint columns {codes} (m, deg), or the pose "
        "columns "
        f"{pose_columns} (m, deg)",
    )


def _view_waypoints(
    robot: CarmTable,
    frame: pd.DataFrame,
    source: str,
    settings: PlanningSettings,
    rule: IkRule,
    checker: CollisionChecker | None,
    patient: Patient | None,
) -> list[Waypoint]:
    """The waypoints of a view file (see :func:`read_waypoints`): every row checked first, then placed."""
    prismatic = [j.code for j in robot.joints if not j.is_revolute]
    columns = list(frame.columns)
    unknown = [c for c in columns if c not in [VIEW_COLUMN, TARGET_COLUMN, *prismatic]]
    if unknown:
        raise InputDataError(
            source,
            f"unknown columns {unknown}; a view file has the column 'view', optionally 'target' (a structure "
            "or "
            f"x y z in the CT's mm) and the {robot.dof}-DoF prismatic joints {prismatic} (m) for the table "
            "position",
        )
    requests = []
    for k, row in enumerate(frame.itertuples(index=False)):
        number, values = k + 1, dict(zip(columns, row))
        name = values[VIEW_COLUMN].strip()
        if name not in settings.views:
            raise InputDataError(
                source,
                f"unknown view {name!r}; planning.views has {list(settings.views)}",
                row=number,
                column=VIEW_COLUMN,
            )
        given = {c: values[c].strip() for c in prismatic if c in values and values[c].strip()}
        position = {c: float(numeric_column(frame.iloc[[k]], c, number, source)[0]) for c in given}
        target = values.get(TARGET_COLUMN, "").strip()
        point = None
        if target:
            if patient is None:
                raise InputDataError(
                    source,
                    "a target needs a patient (--patient, or robot.patient)",
                    row=number,
                    column=TARGET_COLUMN,
                )
            try:
                point = target_point(patient, target)
            except InputDataError as exc:
                raise InputDataError(source, str(exc), row=number, column=TARGET_COLUMN) from None
        requests.append((number, name, position, point))
    checker = checker or CollisionChecker(robot)
    waypoints = []
    for number, name, position, point in requests:
        label = f"row {number} ({name})"
        start = {**settings.view_position, **position}
        try:
            q = view_configuration(robot, settings.views, name, start, rule.preferred)
        except CarmkinError as exc:
            raise InputDataError(source, str(exc), row=number) from None
        if point is not None:  # the isocentre at the target: the pose, solved by the exact IK
            pose = robot.fk(q[None]).as_components()[0]
            pose[:3] = patient.to_table(point[None])[0]
            waypoints.append(Waypoint(f"{label} at {point.round(1).tolist()} mm", pose=pose))
        elif position:
            waypoints.append(Waypoint(label, pose=robot.fk(q[None]).as_components()[0]))
        else:
            found = place_view(robot, checker, settings, rule, name, start)
            pose = None if found.q is None else robot.fk(found.q[None]).as_components()[0]
            waypoints.append(Waypoint(label, pose=pose, impossible=found.reason))
    return waypoints


def target_point(patient: Patient, text: str) -> np.ndarray:
    """The CT world point (mm) a ``target`` cell names: ``x y z`` (or ``x;y;z``) mm, or a structure's
    centroid."""
    parts = text.replace(";", " ").split()
    if len(parts) == 3:
        try:
            point = np.array([float(p) for p in parts])
        except ValueError:
            point = None
        if point is not None:
            if not np.all(np.isfinite(point)):
                raise InputDataError(patient.volume.source, f"target {text!r}: not a finite point")
            return point
    return patient.structure_centroid(text)


def parse_start(robot: CarmTable, text: str | None) -> np.ndarray | None:
    """``--start`` 'v1,v2,...' (the DoF's joints in column order, m and deg) as (nq,) SI, refused where it is
    malformed or outside the limits (before the patient is loaded: :func:`refuse_touching_start` checks its
    clearance)."""
    if text is None:
        return None
    codes = list(robot.codes)
    try:
        values = np.array([float(part) for part in text.split(",")])
    except ValueError:
        values = np.array([])
    if len(values) != len(codes) or not np.all(np.isfinite(values)):
        raise CarmkinError(
            f"--start {text!r}: expected {len(codes)} numbers for {codes} (m, deg), separated by commas"
        )
    for i, joint in enumerate(robot.joints):
        lo, hi = joint.limits_in_file_units
        if not lo - 1e-9 <= values[i] <= hi + 1e-9:
            raise CarmkinError(f"--start: {joint.code} = {values[i]:g} is outside {joint.describe_range()}")
    return robot.to_si(values[None])[0]


def refuse_touching_start(q: np.ndarray | None, text: str | None, checker: CollisionChecker) -> None:
    """CarmkinError where the ``--start`` configuration ``q`` (from ``text``) touches the table or the
    patient of ``checker``."""
    if q is not None and checker.collides(q):
        raise CarmkinError(
            f"--start {text!r}: the configuration touches the table ({checker.check(q[None]).pair[0]})"
        )


def trajectory_frame(robot: CarmTable, trajectory: Trajectory, clearance_m: np.ndarray) -> pd.DataFrame:
    """The trajectory's rows: segment, t_s, joints (m, deg), v_<joint> (per s), a_<joint> (per s^2), the pose
    (tx..rz, in the robot's convention, recorded in ``pose_convention``) and clearance_mm."""
    codes = list(robot.codes)
    frame = pd.DataFrame({"segment": trajectory.segment, "t_s": trajectory.t})
    for prefix, values in (("", trajectory.q), ("v_", trajectory.qd), ("a_", trajectory.qdd)):
        frame[[prefix + c for c in codes]] = robot.from_si(values)
    frame[list(POSE_COMPONENTS)] = robot.fk(trajectory.q).as_components()
    frame[CONVENTION_COLUMN] = robot.pose_convention
    frame["clearance_mm"] = clearance_m * 1000.0
    return frame


def summary_frame(
    segments: list[Segment], trajectory: Trajectory, clearance_m: np.ndarray, robot: CarmTable
) -> pd.DataFrame:
    """One row per segment: status and reason, duration against the time-optimal bound, joint path length
    (prismatic m, revolute deg), clearances (mm), planning time (ms), waypoint solutions tried."""
    revolute = np.array([j.is_revolute for j in robot.joints])
    rows = []
    for k, segment in enumerate(segments):
        steps = (
            np.abs(np.diff(segment.vertices, axis=0)) if len(segment.vertices) else np.zeros((0, robot.nq))
        )
        mine = trajectory.segment == segment.index
        rows.append(
            {
                "segment": segment.index,
                "from": segment.source,
                "to": segment.target,
                "status": segment.status,
                "reason": segment.reason,
                "duration_s": trajectory.durations[k],
                "time_optimal_s": trajectory.bounds[k],
                "vertices": len(segment.vertices),
                "path_m": float(steps[:, ~revolute].sum()),
                "path_deg": float(np.rad2deg(steps[:, revolute].sum())),
                "min_clearance_mm": float(clearance_m[mine].min() * 1000.0) if mine.any() else np.nan,
                "floor_mm": segment.floor_m * 1000.0,
                "planning_ms": segment.planning_s * 1000.0,
                "solutions_tried": segment.tried,
            }
        )
    return pd.DataFrame(rows)


def _segment_line(row: pd.Series) -> str:
    head = f"segment {row.segment} ({row['from']} -> {row.to}): {row.status}"
    if row.status == "failed":
        return f"{head}: {row.reason}"
    if not row.duration_s > 0:
        return f"{head}, no motion (already there), {row.planning_ms:.0f} ms"
    return (
        f"{head}, {row.duration_s:.2f} s (time-optimal {row.time_optimal_s:.2f} s), "
        f"min clearance {row.min_clearance_mm:.1f} mm, {row.planning_ms:.0f} ms"
    )


def plan_command(
    dof: int | str,
    input_path: Path,
    output_path: Path,
    summary_path: Path | None = None,
    start: str | None = None,
    profile: str | None = None,
    params_path: Path = Path("params.yaml"),
    convention: str | None = None,
    progress: bool = True,
    patient: str | None = None,
) -> list[str]:
    """Plan the waypoints of ``input_path``, write the trajectory and the summary; a line per segment.
    ``patient`` (``--patient``; default ``robot.patient``): the CT on the table top, kept off like the table;
    the trajectory's ``patient_clearance_mm`` column gives its clearance."""
    dof = check_dof(dof)
    summary_path = summary_path or output_path.with_suffix(".segments.csv")
    for path, option in ((output_path, "--output"), (summary_path, "--summary")):
        if path.suffix.lower() != ".csv":
            raise CarmkinError(f"{option} {path}: expected a .csv file name")
    if output_path.resolve() == summary_path.resolve():
        raise CarmkinError(f"--summary {summary_path} is the --output file; name another")
    check_input(input_path)
    for path, option in ((output_path, "--output"), (summary_path, "--summary")):
        check_output(option, path, [input_path])
    params = Params(user_params(params_path)[0])
    settings = planning(params)
    if profile is not None:
        settings = replace(settings, profile=check_profile(profile))
    convention, why = chosen_convention(convention, params_path)
    robot = CarmTable(dof, pose_convention=convention)
    rule = ik_rule(params)
    check_numbers(input_path, [*JOINT_CODES, *POSE_COMPONENTS])
    initial = parse_start(robot, start)
    body, _ = chosen_patient(patient, params)
    solver_ = AnalyticSolver(robot, rule, checker_for(robot, body), solver(params))
    refuse_touching_start(initial, start, solver_.checker)
    waypoints = read_waypoints(robot, input_path, settings, rule, convention, why, solver_.checker, body)
    if initial is None and len(waypoints) < 2:
        raise InputDataError(
            str(input_path), "one waypoint and no --start: nothing to plan (give two waypoints, or --start)"
        )
    if any(w.pose is not None for w in waypoints):
        say_convention("plan", convention, why)
    planner = TourPlanner(solver_, settings)
    origin, segments = planner.plan(waypoints, initial, progress=progress)
    limits = joint_limits(robot, settings)
    trajectory = sample(
        segments, timed(segments, limits, settings.profile), limits, settings.sample_period_s, origin
    )
    clearance = np.array([planner.motion.clearance(q) for q in trajectory.q])
    summary = summary_frame(segments, trajectory, clearance, robot)
    rows = trajectory_frame(robot, trajectory, clearance)
    if body is not None:  # the table's and the patient's apart
        sides = np.array([solver_.checker.side_distances(q) for q in trajectory.q]) * 1000.0
        rows["clearance_mm"], rows["patient_clearance_mm"] = sides[:, 0], sides[:, 1]
    with atomic_path(output_path) as tmp, atomic_path(summary_path) as tmp_summary:
        rows.to_csv(tmp, index=False)  # full precision: rows differentiate
        summary.to_csv(tmp_summary, index=False, float_format="%.10g")
    lines = [_segment_line(row) for _, row in summary.iterrows()]
    failed = int((summary["status"] == "failed").sum())
    lines.append(
        f"{len(summary) - failed} of {len(summary)} segments reached ({settings.profile}), "
        f"{trajectory.t[-1]:.2f} s in all; wrote {len(trajectory.t)} rows to {output_path} and the summary "
        f"to {summary_path}"
    )
    return lines


DESCRIPTION = (
    "Read waypoints: a 'view' column (named views of params.yaml planning.views, e.g. "
    "AP, LAO30, lateral; optional prismatic joint columns give the table position in m), or the DoF's "
    "joint columns (m, deg), or the pose columns tx ty tz (m) rx ry rz (deg). Each waypoint's "
    "configuration is the exact IK's collision-free solution closest to the current one (other solutions "
    "tried where it cannot be reached); each segment the direct joint motion where it is certified free "
    "of the table along its whole length (planning.near_margin_mm), else an OMPL RRT-Connect path around "
    "it, shortcut; then timed under the joint limits of planning (--profile). Writes one row per time "
    "step (segment, t_s, joints, v_*, a_*, pose, pose_convention, clearance_mm) and a summary per "
    "segment (status direct, planned or failed, with the reason). See docs/planning.md."
)


def arguments(verb: argparse.ArgumentParser) -> None:
    file_arguments(verb, "CSV of waypoints: a view column, the DoF's joint columns, or tx..rz")
    verb.add_argument(
        "--summary", type=Path, default=None, help="CSV of the segments (default: OUTPUT with .segments.csv)"
    )
    verb.add_argument(
        "--start",
        default=None,
        help="start configuration, the DoF's joints in column order (m, deg), e.g. 0.1,0,0.05,0,0 "
        "(default: the first waypoint's)",
    )
    verb.add_argument(
        "--profile",
        default=None,
        help="time_optimal (TOPP-RA), jerk_limited (Ruckig), trapezoidal or minimum_jerk "
        "(default: planning.profile)",
    )
    verb.add_argument(
        "--convention", default=None, help="rx ry rz of pose waypoints as zyx or xyz (as carmkin ik)"
    )
    params_argument(verb)
    verb.add_argument("--patient", default=None, help=PATIENT_HELP)


def run(args: argparse.Namespace) -> int:
    for line in plan_command(
        args.dof,
        args.input,
        args.output,
        args.summary,
        args.start,
        args.profile,
        args.params,
        args.convention,
        progress=not args.no_progress,
        patient=args.patient,
    ):
        print(line)
    return 0
