"""``carmkin xray``: the digitally reconstructed radiograph each configuration of a file takes of the patient
(joint rows, pose rows through the exact IK, or named views), with its projection geometry."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

from carmkin.choices import JOINT_CODES, POSE_COMPONENTS, check_dof
from carmkin.cli.arguments import PATIENT_HELP, file_arguments, params_argument
from carmkin.cli.csvfiles import check_input, check_numbers, check_output, chosen_convention
from carmkin.cli.patient import checker_for, chosen_patient
from carmkin.cli.plan import read_waypoints
from carmkin.cli.show import parse_rows
from carmkin.config import user_params
from carmkin.errors import CarmkinError
from carmkin.files import atomic_path
from carmkin.imaging.drr import DrrRenderer
from carmkin.imaging.geometry import view
from carmkin.kinematics.ik import AnalyticSolver
from carmkin.kinematics.robot import CarmTable
from carmkin.planning.settings import planning
from carmkin.reporting.radiograph import radiograph_png
from carmkin.settings import Params, ik_rule, solver


def image_paths(output: Path, rows: list[int]) -> list[Path]:
    """OUT.png for one image; OUT_0001.png ... (by data row) for several."""
    if len(rows) == 1:
        return [output]
    return [output.with_name(f"{output.stem}_{row:04d}{output.suffix}") for row in rows]


def xray_command(
    dof: int | str,
    input_path: Path,
    output_path: Path,
    patient_flag: str | None = None,
    geometry_path: Path | None = None,
    rows: str | None = None,
    params_path: Path = Path("params.yaml"),
    convention: str | None = None,
    progress: bool = True,
) -> list[str]:
    """Render the DRR of each selected row of ``input_path`` and write the images (and the geometry file)."""
    dof = check_dof(dof)
    if output_path.suffix.lower() != ".png" or output_path.is_dir():
        raise CarmkinError(f"--output {output_path}: expected a .png file name (not a folder)")
    if geometry_path is not None and geometry_path.suffix.lower() != ".json":
        raise CarmkinError(f"--geometry {geometry_path}: expected a .json file name")
    check_input(input_path)
    for path, option in ((output_path, "--output"), (geometry_path, "--geometry")):
        if path is not None:
            check_output(option, path, [input_path])
    params = Params(user_params(params_path)[0])
    convention, why = chosen_convention(convention, params_path)
    robot = CarmTable(dof, pose_convention=convention)
    rule = ik_rule(params)
    check_numbers(input_path, [*JOINT_CODES, *POSE_COMPONENTS])
    patient, settings = chosen_patient(patient_flag, params)
    if patient is None:
        raise CarmkinError("carmkin xray needs a patient: --patient example, a NIfTI file or a DICOM folder")
    checker = checker_for(robot, patient)
    waypoints = read_waypoints(robot, input_path, planning(params), rule, convention, why, checker, patient)
    numbers = selected_rows(rows, len(waypoints), input_path)
    ik = AnalyticSolver(robot, rule, checker, solver(params))
    entries, views, isocentres = [], [], []
    for number in numbers:
        entry, q = image_entry(robot, checker, ik, waypoints[number - 1], number, input_path)
        views.append(view(robot, q, patient.ct_from_table, settings.detector))
        isocentres.append(patient.to_ct(robot.relative_placement(q).translation[None])[0])
        entries.append(entry)
    renderer = DrrRenderer(patient.body_volume, settings.drr)
    paths = image_paths(output_path, numbers)
    images = []
    for start in tqdm(
        range(0, len(views), settings.drr.batch), desc="carmkin xray", unit="batch", disable=not progress
    ):
        images.extend(renderer.render(views[start : start + settings.drr.batch]))
    lines = []
    for path, entry, v, image, iso in zip(paths, entries, views, images, isocentres):
        title = f"{dof}-DoF, {input_path.name} {entry['label']}: " + ", ".join(
            f"{c} {x:.3g}" for c, x in entry["joints"].items()
        )
        with atomic_path(path) as tmp:
            radiograph_png(image, v, iso, tmp, title)
        entry.update(file=path.name, isocentre_ct_mm=iso.tolist(), **v.as_dict())
        entry["line_integral_range"] = [float(image.min()), float(image.max())]
        lines.append(f"row {entry['row']}: {path} ({_clearances(entry)})")
    if geometry_path is not None:
        write_geometry(geometry_path, patient, entries)
        lines.append(f"wrote the geometry of {len(entries)} images to {geometry_path}")
    return lines


def selected_rows(rows: str | None, count: int, input_path: Path) -> list[int]:
    """The 1-based data rows ``--rows`` selects (all ``count`` without it)."""
    selected = parse_rows(rows)
    if selected is None:
        return list(range(1, count + 1))
    beyond = [r for r in selected if r > count]
    if beyond:
        raise CarmkinError(f"--rows {beyond}: {input_path} has {count} data rows")
    return selected


def image_entry(robot, checker, ik, waypoint, number: int, input_path: Path) -> tuple[dict, np.ndarray]:
    """One image's geometry-file entry (row, label, IK status, joints, contact and clearances) and its
    configuration (a pose row solved by the exact IK; refused where it cannot be reached)."""
    entry = {"row": number, "label": waypoint.label}
    if waypoint.impossible:
        raise CarmkinError(f"{input_path}, {waypoint.label}: {waypoint.impossible}")
    if waypoint.q is not None:
        q = waypoint.q
    else:
        solved = ik.solve(np.asarray(waypoint.pose, dtype=float)[None])
        q = solved.q[0]
        entry["ik_status"] = solved.status[0]
        if solved.status[0] == "unreachable":
            raise CarmkinError(
                f"{input_path}, row {number}: the pose is out of reach ({solved.pos_err_mm[0]:.1f} mm, "
                f"{solved.rot_err_deg[0]:.2f} deg from the nearest configuration within the limits)"
            )
    report = checker.check(q[None])
    entry.update(
        joints={j.code: float(v) for j, v in zip(robot.joints, robot.from_si(q[None])[0])},
        collides=bool(report.collides[0]),
        table_clearance_mm=_mm(report.clearance_m[0]),
        patient_clearance_mm=_mm(report.patient_clearance_m[0]),
    )
    return entry, q


def write_geometry(path: Path, patient, entries: list[dict]) -> None:
    """The ``--geometry`` file: the CT (source, shape, affine), its placement on the table top, the images."""
    document = {
        "ct": {
            "source": patient.volume.source,
            "shape": list(patient.volume.shape),
            "affine": patient.volume.affine.tolist(),
        },
        "table_from_ct": patient.table_from_ct.tolist(),
        "table_from_ct_units": "CT world mm -> table-top frame m",
        "images": entries,
    }
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(document, indent=2) + "\n")


def _clearances(entry: dict) -> str:
    parts = []
    for what, key in (("the table", "table_clearance_mm"), ("the patient", "patient_clearance_mm")):
        value = entry[key]
        parts.append(f"touches {what}" if value is None else f"{value:.1f} mm from {what}")
    return ", ".join(parts)


def _mm(metres: float) -> float | None:
    return None if np.isnan(metres) else float(metres) * 1000.0


DESCRIPTION = (
    "Read the DoF's joint columns (m, deg), or the pose columns tx ty tz (m) rx ry rz (deg; "
    "solved by the exact IK, kept off the table and the patient), or a 'view' column of named views (as "
    "carmkin plan), and render the DRR of each row with DiffDRR: the source and detector from the "
    "robot's forward kinematics (imaging in params: SID, detector size, pixels), the patient's CT placed on "
    "the table top (imaging.patient). One row writes OUTPUT, several OUTPUT_0001.png ... (by data row), "
    "each with a scale bar at the isocentre and the patient's orientation (L/R, H/F). --geometry writes per "
    "image the 3x4 projection matrix from the CT's world mm (its affine's frame) to pixels, the source "
    "and detector centre in the table-top frame, the SID, the pixel spacing and the clearances. See "
    "docs/imaging.md."
)


def arguments(verb: argparse.ArgumentParser) -> None:
    file_arguments(verb, "CSV of configurations: the DoF's joint columns, tx..rz, or a view column")
    verb.add_argument("--patient", default=None, help=PATIENT_HELP)
    verb.add_argument("--geometry", type=Path, default=None, help="JSON file of each image's geometry")
    verb.add_argument("--rows", default=None, help="data rows to render, 1-based, e.g. 1,5,9 (default: all)")
    verb.add_argument(
        "--convention", default=None, help="rx ry rz of pose rows as zyx or xyz (as carmkin ik)"
    )
    params_argument(verb)


def run(args: argparse.Namespace) -> int:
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
    return 0
