"""``--patient`` of the clinical verbs (ik, plan, show, xray): which CT lies on the table top, loaded and
placed before any work (``robot.patient`` of the params without the flag)."""

from __future__ import annotations

import sys

from carmkin.imaging.patient import Patient
from carmkin.imaging.settings import PATIENT_NONE, ImagingSettings, imaging, patient_source
from carmkin.imaging.volume import load_ct
from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.robot import CarmTable
from carmkin.settings import Params


def chosen_patient(flag: str | None, params: Params) -> tuple[Patient | None, ImagingSettings]:
    """The patient ``--patient`` (or ``robot.patient``) names, placed by ``imaging.patient``; None for
    none."""
    settings = imaging(params)
    spec = (flag if flag is not None else patient_source(params)).strip()
    if spec == PATIENT_NONE:
        return None, settings
    patient = Patient(load_ct(spec, settings.max_ct_mib), settings.placement)
    print(
        f"carmkin: patient {patient.volume.source} ({' x '.join(map(str, patient.volume.shape))} voxels), "
        f"{settings.placement.position}, head towards {settings.placement.head} of the table top",
        file=sys.stderr,
    )
    return patient, settings


def checker_for(robot: CarmTable, patient: Patient | None) -> CollisionChecker:
    """The C-arm against the table, and against the patient's body where there is one."""
    return CollisionChecker(robot, None if patient is None else patient.obstacle)
