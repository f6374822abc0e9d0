"""The ``carmkin`` command line: one module per verb. Errors in the user's input exit with code 2 and one
message; the verbs' modules are imported only when their verb runs."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from carmkin.process import run_guarded

PATIENT_HELP = (
    "the CT on the table top: none, example (DiffDRR's chest CT), a NIfTI file or a DICOM series folder "
    "(default: robot.patient of --params); the C-arm is kept off it, its clearance in patient_clearance_mm"
)


def _file_arguments(verb: argparse.ArgumentParser, input_help: str) -> None:
    """--dof, --input, --output and --no-progress of the file-to-file verbs."""
    verb.add_argument("--dof", required=True, help="DoF configuration: 5, 6, 7, 8 or 9")
    verb.add_argument("--input", required=True, type=Path, help=input_help)
    verb.add_argument(
        "--output", required=True, type=Path, help="CSV to write (only written if every row is valid)"
    )
    verb.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="carmkin",
        description="Kinematics of a C-arm fluoroscope on an operating table: models, data and checks.",
        epilog="Bad input exits with code 2 and a message naming the file, row, column and allowed range.",
    )
    verbs = parser.add_subparsers(dest="verb", required=True, metavar="VERB")
    fk = verbs.add_parser(
        "fk",
        help="forward kinematics + collision check of joint rows in a CSV file",
        description="Read joint columns by code (CL CV CW CH CT CO TV TL TT; prismatic in m, "
        "revolute in deg) and write the same rows plus tx ty tz (m), rx ry rz (deg; C-arm isocentre "
        "in the table-top frame; params.yaml robot.pose_convention: zyx, the default, is "
        "R = Rz(rz) Ry(ry) Rx(rx), xyz is R = Rx(rx) Ry(ry) Rz(rz), the paper's), collides "
        "and clearance_mm (empty when colliding).",
    )
    _file_arguments(fk, "CSV with exactly the DoF's joint columns")
    fk.add_argument(
        "--params",
        type=Path,
        default=Path("params.yaml"),
        help="params file for robot.pose_convention (default params.yaml; zyx without one)",
    )
    fk.add_argument(
        "--convention",
        default=None,
        help="rx ry rz as zyx (R = Rz Ry Rx) or xyz (R = Rx Ry Rz, the paper's); default: "
        "robot.pose_convention of --params, zyx without one. Recorded in the output's pose_convention column",
    )
    ik = verbs.add_parser(
        "ik",
        help="joints for the poses of a CSV file: analytic, ml, numeric or hybrid inverse kinematics",
        description="Read tx ty tz (m) and rx ry rz (deg; the table-top frame; in params.yaml's "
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
        "positions; a view without either is placed where it is free (docs/planning.md).",
    )
    _file_arguments(ik, "CSV with the columns tx ty tz rx ry rz (and those carmkin fk writes beside them)")
    ik.add_argument(
        "--method", default="analytic", help="analytic (closed form; the default), ml, numeric or hybrid"
    )
    ik.add_argument(
        "--continuity",
        action="store_true",
        help="analytic: treat the rows as a path (each solution closest to the previous one)",
    )
    ik.add_argument(
        "--convention",
        default=None,
        help="rx ry rz as zyx or xyz (default: robot.pose_convention of --params, zyx without one); a "
        "pose_convention column in the file must name the same",
    )
    ik.add_argument(
        "--tol-mm",
        type=float,
        default=None,
        help="analytic: a pose is solved when FK is within this many mm of it (default ik_solver.tol_mm)",
    )
    ik.add_argument(
        "--tol-deg",
        type=float,
        default=None,
        help="analytic: ... and within this many deg (default ik_solver.tol_deg)",
    )
    ik.add_argument(
        "--model", default=None, help="MLflow model URI (default models:/carmkin-ik-<dof>dof@best)"
    )
    ik.add_argument(
        "--params",
        type=Path,
        default=Path("params.yaml"),
        help="params file for the MLflow store, ik_solver settings and robot.pose_convention "
        "(default params.yaml)",
    )
    ik.add_argument("--patient", default=None, help=PATIENT_HELP)
    show = verbs.add_parser(
        "show",
        help="a 3D scene of the robot at the configurations of a joint file (HTML, optionally PNG)",
        description="Read the DoF's joint columns (m, deg; other columns, such as those `carmkin ik` "
        "writes, are ignored; rows with every joint empty are skipped) and write a self-contained "
        "interactive 3D page of the robot's collision shapes at each configuration (meshcat, opens "
        "offline; at most 50 configurations, choose with --rows), shapes in a colliding C-arm/table "
        "pair in red. --png also writes a static rendering (matplotlib). Prints each row's contacts.",
    )
    show.add_argument("--dof", required=True, help="DoF configuration: 5, 6, 7, 8 or 9")
    show.add_argument("--input", required=True, type=Path, help="CSV with at least the DoF's joint columns")
    show.add_argument("--output", required=True, type=Path, help="the page to write (.html)")
    show.add_argument("--png", type=Path, default=None, help="also write a static rendering (.png)")
    show.add_argument("--rows", default=None, help="data rows to show, 1-based, e.g. 1,5,9 (default: all)")
    show.add_argument("--patient", default=None, help=PATIENT_HELP + "; drawn with the X-ray cone")
    show.add_argument(
        "--params", type=Path, default=Path("params.yaml"), help="params file (default params.yaml)"
    )
    plan = verbs.add_parser(
        "plan",
        help="collision-free, time-parametrised motion through the waypoints of a CSV file",
        description="Read waypoints: a 'view' column (named views of params.yaml planning.views, e.g. "
        "AP, LAO30, lateral; optional prismatic joint columns give the table position in m), or the DoF's "
        "joint columns (m, deg), or the pose columns tx ty tz (m) rx ry rz (deg). Each waypoint's "
        "configuration is the exact IK's collision-free solution closest to the current one (other solutions "
        "tried where it cannot be reached); each segment the direct joint motion where it is certified free "
        "of the table along its whole length (planning.near_margin_mm), else an OMPL RRT-Connect path around "
        "it, shortcut; then timed under the joint limits of planning (--profile). Writes one row per time "
        "step (segment, t_s, joints, v_*, a_*, pose, pose_convention, clearance_mm) and a summary per "
        "segment (status direct, planned or failed, with the reason). See docs/planning.md.",
    )
    _file_arguments(plan, "CSV of waypoints: a view column, the DoF's joint columns, or tx..rz")
    plan.add_argument(
        "--summary", type=Path, default=None, help="CSV of the segments (default: OUTPUT with .segments.csv)"
    )
    plan.add_argument(
        "--start",
        default=None,
        help="start configuration, the DoF's joints in column order (m, deg), e.g. 0.1,0,0.05,0,0 "
        "(default: the first waypoint's)",
    )
    plan.add_argument(
        "--profile",
        default=None,
        help="time_optimal (TOPP-RA), jerk_limited (Ruckig), trapezoidal or minimum_jerk "
        "(default: planning.profile)",
    )
    plan.add_argument(
        "--convention", default=None, help="rx ry rz of pose waypoints as zyx or xyz (as carmkin ik)"
    )
    plan.add_argument(
        "--params", type=Path, default=Path("params.yaml"), help="params file (default params.yaml)"
    )
    plan.add_argument("--patient", default=None, help=PATIENT_HELP)
    xray = verbs.add_parser(
        "xray",
        help="the digitally reconstructed radiograph (DRR) each configuration of a file takes of the patient",
        description="Read the DoF's joint columns (m, deg), or the pose columns tx ty tz (m) rx ry rz (deg; "
        "solved by the exact IK, kept off the table and the patient), or a 'view' column of named views (as "
        "carmkin plan), and render the DRR of each row with DiffDRR: the source and detector from the "
        "robot's "
        "forward kinematics (imaging in params: SID, detector size, pixels), the patient's CT placed on the "
        "table top (imaging.patient). One row writes OUTPUT, several OUTPUT_0001.png ... (by data row), each "
        "with a scale bar at the isocentre and the patient's orientation (L/R, H/F). --geometry writes per "
        "image the 3x4 projection matrix from the CT's world mm (its affine's frame) to pixels, the source "
        "and detector centre in the table-top frame, the SID, the pixel spacing and the clearances. See "
        "docs/imaging.md.",
    )
    _file_arguments(xray, "CSV of configurations: the DoF's joint columns, tx..rz, or a view column")
    xray.add_argument("--patient", default=None, help=PATIENT_HELP)
    xray.add_argument("--geometry", type=Path, default=None, help="JSON file of each image's geometry")
    xray.add_argument("--rows", default=None, help="data rows to render, 1-based, e.g. 1,5,9 (default: all)")
    xray.add_argument(
        "--convention", default=None, help="rx ry rz of pose rows as zyx or xyz (as carmkin ik)"
    )
    xray.add_argument(
        "--params", type=Path, default=Path("params.yaml"), help="params file (default params.yaml)"
    )
    tune = verbs.add_parser(
        "tune",
        help="an Optuna worker: run trials of one study in a shared storage",
        description="Run trials of one of the train stage's studies in the Optuna storage "
        "--storage (default: params.yaml tuning.storage) until the study holds its budget "
        "(the family's model.NAME.n_trials in params.yaml, or --until N) of finished trials, "
        "counting every worker's; or exactly --n-trials K more. Start the same command on "
        "several processes or machines to share the study. On a server database (postgresql://) "
        "a worker that dies mid-trial is noticed by its missing heartbeat (tuning.heartbeat) and "
        "the trial is run again by another worker. Name the study (--study, as in `optuna "
        "studies` or MLflow's optuna_study tag) or give --dof --direction --family --component; "
        "--n-trials 0 only creates it and prints its name.",
    )
    tune.add_argument(
        "--study", default=None, help="study name <profile>-dof<N>-<direction>-<family>-<component>-<hash>"
    )
    tune.add_argument(
        "--dof", default=None, help="with --direction, --family, --component instead of --study"
    )
    tune.add_argument("--direction", default=None, help="fk or ik")
    tune.add_argument("--family", default=None, help="model family, e.g. gbm")
    tune.add_argument("--component", default=None, help="pose component (fk) or joint code (ik)")
    tune.add_argument(
        "--n-trials", type=int, default=None, help="trials this worker adds (0: create the study only)"
    )
    tune.add_argument(
        "--until", type=int, default=None, help="finished trials the study must hold (default: its budget)"
    )
    tune.add_argument("--storage", default=None, help="Optuna storage URL (sqlite:///..., postgresql://...)")
    tune.add_argument(
        "--params", type=Path, default=Path("params.yaml"), help="params file (default params.yaml)"
    )
    params = verbs.add_parser(
        "params",
        help="compose conf/ into params.yaml (the file every stage reads)",
        description="Compose conf/config.yaml with Hydra (plus optional overrides such "
        "as profile=smoke) and write it to params.yaml, or --check it.",
    )
    params.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. profile=smoke generate.seed=7")
    params.add_argument(
        "--output", type=Path, default=Path("params.yaml"), help="file to write (default params.yaml)"
    )
    params.add_argument(
        "--check", action="store_true", help="exit 1 if the file differs from the composition"
    )
    sandbox = verbs.add_parser(
        "sandbox",
        help="copy the project to a folder and compose its params there",
        description="Copy the project (git-tracked and unignored files) to DEST as a new "
        "git repository with params.yaml composed from the overrides, e.g. "
        "`carmkin sandbox build/smoke profile=smoke`; then run `dvc repro` in DEST. "
        "The working copy, its outputs and its MLflow store are not touched.",
    )
    sandbox.add_argument("dest", type=Path, help="folder to create (replaced if it exists)")
    sandbox.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. profile=smoke")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    status = 0

    def action() -> None:
        nonlocal status
        if args.verb == "fk":
            from carmkin.cli.fk import fk_command

            rows = fk_command(
                args.dof,
                args.input,
                args.output,
                progress=not args.no_progress,
                params_path=args.params,
                convention=args.convention,
            )
            print(f"wrote {rows} rows to {args.output}")
        elif args.verb == "ik":
            from carmkin.cli.ik import ik_command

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
            )
            print(f"wrote {rows} rows to {args.output}")
        elif args.verb == "show":
            from carmkin.cli.show import show_command

            for line in show_command(
                args.dof, args.input, args.output, args.png, args.rows, args.patient, args.params
            ):
                print(line)
            print(f"wrote {args.output}" + (f" and {args.png}" if args.png else ""))
        elif args.verb == "plan":
            from carmkin.cli.plan import plan_command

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
        elif args.verb == "xray":
            from carmkin.cli.xray import xray_command

            for line in xray_command(
                args.dof,
                args.input,
                args.output,
                args.patient,
                args.geometry,
                args.rows,
                args.params,
                args.convention,
                progress=not args.no_progress,
            ):
                print(line)
        elif args.verb == "tune":
            from carmkin.cli.tune import tune_main

            print(json.dumps(tune_main(args), sort_keys=True))
        elif args.verb == "params":
            from carmkin.cli.params import params_command

            status = params_command(args.overrides, args.output, args.check)
        elif args.verb == "sandbox":
            from carmkin.cli.sandbox import sandbox_command

            sandbox_command(args.dest, args.overrides)

    run_guarded(action)
    return status


if __name__ == "__main__":
    sys.exit(main())
