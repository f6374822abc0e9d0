"""The named choices every layer shares: joint codes, DoF configurations, pose components,
directions, model families, encodings, and the URDF's frame and link names.

Pure data (no imports beyond the error types), so that checking a setting never loads a model
or a library, and so that the independent engine (:mod:`carmkin.crosscheck`) can share the
names without sharing any kinematics code.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from carmkin.errors import UnknownChoiceError

#: Joint codes in file column order, with their URDF joint names.
JOINT_URDF_NAMES: dict[str, str] = {
    "CL": "CArm_Lateral_jnt",
    "CV": "CArm_Vertical_jnt",
    "CW": "CArm_WigWag_jnt",
    "CH": "CArm_Horizontal_jnt",
    "CT": "CArm_Tilt_jnt",
    "CO": "CArm_Orbital_jnt",
    "TV": "Table_Vertical_jnt",
    "TL": "Table_Longitudinal_jnt",
    "TT": "Table_Transverse_jnt",
}
JOINT_CODES: tuple[str, ...] = tuple(JOINT_URDF_NAMES)

#: Active joints of each DoF configuration (Jaheen et al. 2026, section 3.1); the others are locked at 0.
DOF_CONFIGURATIONS: dict[int, tuple[str, ...]] = {
    5: ("CV", "CW", "CH", "CT", "CO"),
    6: ("CL", "CV", "CW", "CH", "CT", "CO"),
    7: ("CL", "CV", "CW", "CH", "CT", "CO", "TT"),
    8: ("CL", "CV", "CW", "CH", "CT", "CO", "TV", "TT"),
    9: ("CL", "CV", "CW", "CH", "CT", "CO", "TV", "TL", "TT"),
}

#: The learned pose: translation in m, roll-pitch-yaw in degrees (R = Rz(rz) Ry(ry) Rx(rx)).
POSE_COMPONENTS: tuple[str, ...] = ("tx", "ty", "tz", "rx", "ry", "rz")
TRANSLATION_COMPONENTS = POSE_COMPONENTS[:3]
ROTATION_COMPONENTS = POSE_COMPONENTS[3:]

DIRECTIONS = ("fk", "ik")
REVOLUTE_ENCODINGS = ("sincos", "degrees")
#: ``robot.pose_convention``, how rx ry rz (deg) give the rotation: ``zyx`` R = Rz(rz) Ry(ry) Rx(rx)
#: (carmkin's), ``xyz`` R = Rx(rx) Ry(ry) Rz(rz) (MATLAB's "XYZ", the paper's). ry is in [-90, 90] deg.
POSE_CONVENTIONS = ("zyx", "xyz")
#: The column in which a pose file of ``carmkin fk`` records its convention (checked by ``carmkin ik``).
CONVENTION_COLUMN = "pose_convention"
ROTATION_ENCODINGS = ("matrix", "sincos", "euler")

#: The paper's families, by the names they train under (``model.<name>``; conf/protocol/paper.yaml).
PAPER_FAMILIES = (
    "ridge",
    "knn",
    "rf",
    "gbm",
    "mlp_small",
    "mlp",
    "mlp_pca",
    "mlp_small_multi",
    "mlp_multi",
    "mlp_pca_multi",
)
#: ``model.gbm.fixed.booster``: scikit-learn's histogram booster (every feature binned into at most 255
#: values), its exact-split ``GradientBoostingRegressor`` (the paper's, scikit-learn 1.4.2), or LightGBM
#: grown the same way on fine bins (``max_bin``, set in conf/model/paper_gbm.yaml).
GBM_BOOSTERS = ("hist", "exact", "lightgbm")
#: The result components summarised in DVC metrics and registry tags: one number per (direction, family).
HEADLINE_COMPONENTS = ("overall", "rotation_geodesic", "task_position", "task_rotation", "task")


def check_dof(dof: object) -> int:
    """Return ``dof`` as an int if it names a DoF configuration, else raise UnknownChoiceError."""
    try:
        value = int(dof)  # type: ignore[call-overload]
    except (TypeError, ValueError):
        value = None
    if value is None or value not in DOF_CONFIGURATIONS or str(dof).strip() != str(value):
        raise UnknownChoiceError("DoF configuration", dof, DOF_CONFIGURATIONS)
    return value


#: Names in the project's URDF (``carmkin/data/carm_table.urdf``).
CARM_EE_FRAME = "CArm_EndEffector"
TABLE_TOP_FRAME = "Table_EndEffector"
CARM_LINK_PREFIX = "CArm_"
TABLE_LINK_PREFIX = "Table_"
#: Collision shapes of the patient on the table top (``carmkin.imaging.patient``): checked against the C-arm.
PATIENT_PREFIX = "Patient_"


def urdf_path() -> Path:
    """Path of the URDF shipped inside the package."""
    return Path(str(resources.files("carmkin") / "data" / "carm_table.urdf"))


def shapes_path() -> Path:
    """Path of the URDF's sidecar of collision shapes URDF cannot describe (ellipsoids)."""
    return Path(str(resources.files("carmkin") / "data" / "carm_table.shapes.yaml"))


def ellipsoids(path: Path | None = None) -> dict[str, tuple[float, float, float]]:
    """``"<link>/<collision name>" -> (a, b, c)``: the collision elements both engines model as
    ellipsoids with these semi-axes (m), read from :func:`shapes_path`."""
    import yaml

    path = path or shapes_path()
    entries = yaml.safe_load(path.read_text()) or {}
    out = {}
    for label, shape in entries.items():
        axes = shape.get("ellipsoid") if isinstance(shape, dict) and set(shape) == {"ellipsoid"} else None
        if not (
            isinstance(axes, list)
            and len(axes) == 3
            and all(isinstance(a, (int, float)) and a > 0 for a in axes)
        ):
            raise ValueError(
                f"{path}: {label!r} must be {{ellipsoid: [a, b, c]}} with semi-axes > 0 m, not {shape!r}"
            )
        out[str(label)] = (float(axes[0]), float(axes[1]), float(axes[2]))
    return out
