"""``carmkin xray``: the digitally reconstructed radiograph each configuration of a file takes of the patient
(joint rows, pose rows through the exact IK, or named views), with its projection geometry."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

from carmkin.choices import check_dof
from carmkin.cli.csvfiles import chosen_convention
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
    params = Params(user_params(params_path)[0])
    convention, why = chosen_convention(convention, params_path)
    robot = CarmTable(dof, pose_convention=convention)
    rule = ik_rule(params)
    patient, settings = chosen_patient(patient_flag, params)
    if patient is None:
        raise CarmkinError("carmkin xray needs a patient: --patient example, a NIfTI file or a DICOM folder")
    checker = checker_for(robot, patient)
    waypoints = read_waypoints(robot, input_path, planning(params), rule, convention, why, checker, patient)
    numbers = list(range(1, len(waypoints) + 1))
    selected = parse_rows(rows)
    if selected is not None:
        beyond = [r for r in selected if r > len(waypoints)]
        if beyond:
            raise CarmkinError(f"--rows {beyond}: {input_path} has {len(waypoints)} data rows")
        numbers = selected
    ik = AnalyticSolver(robot, rule, checker, solver(params))
    entries, views, isocentres = [], [], []
    for number in numbers:
        waypoint = waypoints[number - 1]
        entry = {"row": number, "label": waypoint.label}
        if waypoint.impossible:
            raise CarmkinError(f"{input_path}, {waypoint.label}: {waypoint.impossible}")
        if waypoint.q is not None:
            q, status = waypoint.q, None
        else:
            solved = ik.solve(np.asarray(waypoint.pose, dtype=float)[None])
            q = solved.q[0]
            status = solved.status[0]
            entry["ik_status"] = status
            if status == "unreachable":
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
        v = view(robot, q, patient.ct_from_table, settings.detector)
        isocentres.append(patient.to_ct(robot.relative_placement(q).translation[None])[0])
        views.append(v)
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
        with atomic_path(geometry_path) as tmp:
            tmp.write_text(json.dumps(document, indent=2) + "\n")
        lines.append(f"wrote the geometry of {len(entries)} images to {geometry_path}")
    return lines


def _clearances(entry: dict) -> str:
    parts = []
    for what, key in (("the table", "table_clearance_mm"), ("the patient", "patient_clearance_mm")):
        value = entry[key]
        parts.append(f"touches {what}" if value is None else f"{value:.1f} mm from {what}")
    return ", ".join(parts)


def _mm(metres: float) -> float | None:
    return None if np.isnan(metres) else float(metres) * 1000.0
