"""The named choices every layer shares: joint codes, DoF configurations, pose components,
directions, model families, encodings, and the URDF's frame and link names.

Pure data (no imports beyond the error types; the DoF configurations are read from conf/), so that
checking a setting never loads a model or a library, and so that the independent engine
(:mod:`carmkin.crosscheck`) can share the names without sharing any kinematics code.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from carmkin.errors import ConfigError, UnknownChoiceError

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

#: The revolute joints; the rest are prismatic.
REVOLUTE_CODES = ("CW", "CT", "CO")
#: Active joints of each DoF configuration; the others are locked at 0. Read from ``robot.configurations``
#: (conf/robot/carm_table.yaml: the paper's five, Jaheen et al. 2026, section 3.1): at import from the conf/
#: of the checkout carmkin is installed from, then from every params file or composition loaded
#: (:func:`register_configurations`, called by :func:`carmkin.config.validate`).
DOF_CONFIGURATIONS: dict[int, tuple[str, ...]] = {}
CONFIGURATIONS_KEY = "robot.configurations"


def configurations(entries: object, key: str = CONFIGURATIONS_KEY) -> dict[int, tuple[str, ...]]:
    """``{"dof<N>": [codes]}`` checked against what the code assumes of a configuration: N joints, known
    codes in file column order, the three revolute joints (the closed-form IK reads CW, CT, CO from the
    rotation ``Rx(CW) Ry(CT) Rz(CO)``, carmkin.kinematics.analytic), at least one prismatic joint (it then
    solves the translation, affine in them) and a largest configuration with every joint (the datasets' and
    the redundancy rule's columns). Raises ConfigError naming the entry and the assumption."""
    if not isinstance(entries, dict) or not entries:
        raise ConfigError(key, entries, "a mapping dof<N>: [joint codes], one entry per DoF configuration")
    out: dict[int, tuple[str, ...]] = {}
    for name, codes in entries.items():
        at = f"{key}.{name}"
        dof = str(name)[3:]
        if not str(name).startswith("dof") or not dof.isdigit() or str(int(dof)) != dof:
            raise ConfigError(at, codes, "a key dof<N>, N the number of active joints")
        if not isinstance(codes, list) or len(codes) != int(dof) or len(set(map(str, codes))) != len(codes):
            raise ConfigError(at, codes, f"a list of {dof} different joint codes")
        unknown = [c for c in codes if c not in JOINT_CODES]
        if unknown:
            raise UnknownChoiceError(f"joint code in {at}", unknown[0], JOINT_CODES)
        if list(codes) != [c for c in JOINT_CODES if c in codes]:
            raise ConfigError(at, codes, f"the codes in file column order {list(JOINT_CODES)}")
        missing = [c for c in REVOLUTE_CODES if c not in codes]
        if missing:
            raise ConfigError(
                at, codes, f"every revolute joint {list(REVOLUTE_CODES)}: the closed-form IK reads them from "
                f"the rotation Rx(CW) Ry(CT) Rz(CO) (missing {missing})"
            )
        if len(codes) == len(REVOLUTE_CODES):
            raise ConfigError(at, codes, "at least one prismatic joint: the closed-form IK solves the "
                              "translation for them")
        out[int(dof)] = tuple(codes)
    largest = max(out)
    if out[largest] != JOINT_CODES:
        raise ConfigError(f"{key}.dof{largest}", list(out[largest]), f"the largest configuration holds every "
                          f"joint {list(JOINT_CODES)} (the datasets' columns)")
    return dict(sorted(out.items()))


def register_configurations(entries: object, key: str = CONFIGURATIONS_KEY) -> dict[int, tuple[str, ...]]:
    """Check ``entries`` (:func:`configurations`) and make them the DoF configurations every layer uses."""
    checked = configurations(entries, key)
    DOF_CONFIGURATIONS.clear()
    DOF_CONFIGURATIONS.update(checked)
    return checked


def _installed_configurations() -> None:
    """The configurations of the checkout carmkin is installed from (none outside one: then a params file
    or a composition registers them)."""
    path = Path(__file__).resolve().parents[2] / "conf" / "robot" / "carm_table.yaml"
    if path.is_file():
        import yaml

        register_configurations((yaml.safe_load(path.read_text()) or {}).get("configurations"))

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


_installed_configurations()

def dof_help() -> str:
    """The help text of every ``--dof``: the registered configurations."""
    listed = ", ".join(map(str, DOF_CONFIGURATIONS)) or "none registered"
    return f"DoF configuration, one of robot.configurations in conf/robot/ ({listed})"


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
