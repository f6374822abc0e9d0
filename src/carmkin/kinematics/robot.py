"""The C-arm + operating-table robot as Pinocchio models, one per DoF configuration.

Everything is built from the project's own URDF (``carmkin/data/carm_table.urdf``): the
joint limits below are read from it, never restated. Internally all values are SI
(m, rad); files and the command line use metres for prismatic and degrees for revolute
joints, and :class:`Joint` converts between the two.
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from carmkin.choices import (
    CARM_EE_FRAME,
    DOF_CONFIGURATIONS,
    JOINT_CODES,
    JOINT_URDF_NAMES,
    POSE_CONVENTIONS,
    TABLE_TOP_FRAME,
    check_dof,
    ellipsoids,
    shapes_path,
    urdf_path,
)
from carmkin.errors import UnknownChoiceError


def wrap_degrees(angles: np.ndarray) -> np.ndarray:
    """Wrap angles in degrees to [-180, 180)."""
    return (np.asarray(angles, dtype=float) + 180.0) % 360.0 - 180.0


def check_pose_convention(convention: str) -> str:
    if convention not in POSE_CONVENTIONS:
        raise UnknownChoiceError("pose convention (robot.pose_convention)", convention, POSE_CONVENTIONS)
    return convention


def rotation_matrices(frame, convention: str = "zyx") -> np.ndarray:
    """(N, 3, 3) rotation matrices from the rx ry rz columns (deg) of a pose table: R = Rz Ry Rx
    (``zyx``) or R = Rx Ry Rz (``xyz``)."""
    angles = frame[["rx", "ry", "rz"]].to_numpy(dtype=float)
    if check_pose_convention(convention) == "zyx":
        return Rotation.from_euler("ZYX", angles[:, ::-1], degrees=True).as_matrix()
    return Rotation.from_euler("XYZ", angles, degrees=True).as_matrix()


def euler_deg(rotation: np.ndarray, convention: str = "zyx") -> np.ndarray:
    """(N, 3) rx ry rz (deg, wrapped to [-180, 180), ry in [-90, 90]) of (N, 3, 3) rotations."""
    if len(rotation) == 0:
        return np.zeros((0, 3))
    with warnings.catch_warnings():  # at ry = +-90 deg only a sum of rx and rz is defined; scipy sets one
        warnings.simplefilter("ignore", UserWarning)
        if check_pose_convention(convention) == "zyx":
            angles = Rotation.from_matrix(rotation).as_euler("ZYX", degrees=True)[:, ::-1]
        else:
            angles = Rotation.from_matrix(rotation).as_euler("XYZ", degrees=True)
    return wrap_degrees(angles)


@dataclass(frozen=True)
class Joint:
    """One actuated joint: its code, URDF name, type and limits (SI: m or rad)."""

    code: str
    urdf_name: str
    kind: str  # "prismatic" or "revolute"
    lower: float
    upper: float

    @property
    def is_revolute(self) -> bool:
        return self.kind == "revolute"

    @property
    def unit(self) -> str:
        """Unit used in files and on the command line."""
        return "deg" if self.is_revolute else "m"

    def to_si(self, values: np.ndarray) -> np.ndarray:
        """File units (m or deg) to SI (m or rad)."""
        return np.deg2rad(values) if self.is_revolute else np.asarray(values, dtype=float)

    def from_si(self, values: np.ndarray) -> np.ndarray:
        """SI (m or rad) to file units (m or deg)."""
        return np.rad2deg(values) if self.is_revolute else np.asarray(values, dtype=float)

    @property
    def limits_in_file_units(self) -> tuple[float, float]:
        lo, hi = self.from_si(np.array([self.lower, self.upper]))
        return float(lo), float(hi)

    def describe_range(self) -> str:
        lo, hi = self.limits_in_file_units
        return f"[{lo:g}, {hi:g}] {self.unit}"


@dataclass
class Pose:
    """C-arm end-effector poses expressed in the table-top frame, for N configurations.

    ``translation`` is (N, 3) in m and ``rotation`` (N, 3, 3) rotation matrices; ``convention`` says
    how :meth:`euler_deg` writes them (see ``choices.POSE_CONVENTIONS``).
    """

    translation: np.ndarray
    rotation: np.ndarray
    convention: str = "zyx"

    def __len__(self) -> int:
        return len(self.translation)

    def euler_deg(self) -> np.ndarray:
        """(N, 3) rx ry rz in degrees in the pose's convention, wrapped to [-180, 180)."""
        return euler_deg(self.rotation, self.convention)

    def quaternion_xyzw(self) -> np.ndarray:
        """(N, 4) unit quaternions, scalar last."""
        return Rotation.from_matrix(self.rotation).as_quat()

    def as_components(self) -> np.ndarray:
        """(N, 6) array in POSE_COMPONENTS order: tx ty tz (m), rx ry rz (deg)."""
        return np.hstack([self.translation, self.euler_deg()])


class CarmTable:
    """Pinocchio model of one DoF configuration, joints outside it locked at 0.

    Attributes: ``model``/``data`` (reduced kinematic model), ``collision_model`` (its
    reduced geometry), ``joints`` (active joints in file column order).
    """

    def __init__(self, dof: int, urdf: Path | None = None, pose_convention: str = "zyx"):
        self.dof = check_dof(dof)
        self.pose_convention = check_pose_convention(pose_convention)
        self.urdf = Path(urdf) if urdf is not None else urdf_path()
        full = pin.buildModelFromUrdf(str(self.urdf))
        full_geometry = pin.buildGeomFromUrdf(full, str(self.urdf), pin.GeometryType.COLLISION)
        active = DOF_CONFIGURATIONS[self.dof]
        locked = [full.getJointId(JOINT_URDF_NAMES[c]) for c in JOINT_CODES if c not in active]
        self.model, geometries = pin.buildReducedModel(full, [full_geometry], locked, pin.neutral(full))
        self.collision_model = geometries[0]
        self._place_ellipsoids()
        self.data = self.model.createData()
        self.joints = tuple(self._joint(code) for code in active)
        if [self.model.names[i] for i in range(1, self.model.njoints)] != [j.urdf_name for j in self.joints]:
            raise RuntimeError(f"{self.urdf}: joint order differs from {JOINT_CODES}")
        self.lower = np.array([j.lower for j in self.joints])
        self.upper = np.array([j.upper for j in self.joints])
        self.ee_frame = self.model.getFrameId(CARM_EE_FRAME)
        self.table_frame = self.model.getFrameId(TABLE_TOP_FRAME)

    def _place_ellipsoids(self) -> None:
        """Swap in the ellipsoids of the URDF's shape sidecar (``choices.ellipsoids``) for their
        collision elements' URDF geometry (the bounding cylinder)."""
        wanted = ellipsoids()
        labels = self.geometry_labels
        for label, axes in wanted.items():
            if label not in labels:
                raise RuntimeError(f"{shapes_path()}: no collision element {label!r} in {self.urdf}")
            self.collision_model.geometryObjects[labels.index(label)].geometry = coal.Ellipsoid(*axes)

    def _joint(self, code: str) -> Joint:
        jid = self.model.getJointId(JOINT_URDF_NAMES[code])
        kind = "revolute" if self.model.joints[jid].shortname().startswith("JointModelR") else "prismatic"
        idx = self.model.joints[jid].idx_q
        return Joint(
            code,
            JOINT_URDF_NAMES[code],
            kind,
            float(self.model.lowerPositionLimit[idx]),
            float(self.model.upperPositionLimit[idx]),
        )

    @property
    def codes(self) -> tuple[str, ...]:
        return tuple(j.code for j in self.joints)

    @property
    def nq(self) -> int:
        return len(self.joints)

    def to_si(self, values: np.ndarray) -> np.ndarray:
        """(N, nq) joint values in file units (m, deg) to SI (m, rad)."""
        values = np.asarray(values, dtype=float)
        return np.column_stack([j.to_si(values[:, i]) for i, j in enumerate(self.joints)])

    def from_si(self, q: np.ndarray) -> np.ndarray:
        """(N, nq) joint values in SI (m, rad) to file units (m, deg)."""
        q = np.asarray(q, dtype=float)
        return np.column_stack([j.from_si(q[:, i]) for i, j in enumerate(self.joints)])

    def sample_uniform(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """(n, nq) configurations drawn uniformly within the joint limits (SI)."""
        return rng.uniform(self.lower, self.upper, size=(n, self.nq))

    def lattice_points(self, indices: np.ndarray, levels: int, centred: bool = False) -> np.ndarray:
        """(n, nq) configurations (SI) of the regular lattice of ``levels`` values per joint spanning its
        limits (``centred``: the centres of ``levels`` equal cells of each range, the limits excluded), for
        lattice indices in ``[0, levels ** nq)`` (joint k's step: digit k of the index in base ``levels``)."""
        indices = np.asarray(indices, dtype=np.int64)
        steps = np.stack([(indices // levels**k) % levels for k in range(self.nq)], axis=1)
        if centred:
            return self.lower + (self.upper - self.lower) * (steps + 0.5) / levels
        return self.lower + (self.upper - self.lower) * steps / (levels - 1)

    def within_limits(self, q: np.ndarray, tol: float = 1e-12) -> np.ndarray:
        """(N,) True where every joint of a configuration lies within its limits."""
        q = np.atleast_2d(q)
        return np.all((q >= self.lower - tol) & (q <= self.upper + tol), axis=1)

    def relative_placement(self, q: np.ndarray) -> pin.SE3:
        """Placement of the C-arm end-effector in the table-top frame for one configuration (SI)."""
        pin.forwardKinematics(self.model, self.data, q)
        ee = pin.updateFramePlacement(self.model, self.data, self.ee_frame)
        table = pin.updateFramePlacement(self.model, self.data, self.table_frame)
        return table.actInv(ee)

    def relative_placement_and_jacobian(self, q: np.ndarray) -> tuple[pin.SE3, np.ndarray]:
        """For one configuration (SI): the end-effector's placement T in the table-top frame and the (6, nq)
        Jacobian of its body velocity ``T^-1 dT/dq`` (Pinocchio's LOCAL: linear, then angular velocity, in
        the end-effector frame)."""
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        ee, table = data.oMf[self.ee_frame], data.oMf[self.table_frame]
        relative = table.actInv(ee)
        j_ee = pin.getFrameJacobian(model, data, self.ee_frame, pin.ReferenceFrame.LOCAL)
        j_table = pin.getFrameJacobian(model, data, self.table_frame, pin.ReferenceFrame.LOCAL)
        return relative, j_ee - relative.inverse().action @ j_table

    def fk(self, q: np.ndarray) -> Pose:
        """Forward kinematics for (N, nq) configurations (SI): the pose that is learned."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        translation = np.empty((len(q), 3))
        rotation = np.empty((len(q), 3, 3))
        for i, qi in enumerate(q):
            placement = self.relative_placement(qi)
            translation[i] = placement.translation
            rotation[i] = placement.rotation
        return Pose(translation, rotation, self.pose_convention)

    def translation_jacobian(self, q: np.ndarray) -> np.ndarray:
        """(3, nq) derivative of the pose translation (table-top frame) with respect to q."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        j_ee = pin.getFrameJacobian(self.model, self.data, self.ee_frame, frame)
        j_table = pin.getFrameJacobian(self.model, self.data, self.table_frame, frame)
        table = self.data.oMf[self.table_frame]
        offset = self.data.oMf[self.ee_frame].translation - table.translation
        # d/dq [R_t^T (p_ee - p_t)] = R_t^T (J_ee - J_t - w_t x (p_ee - p_t))
        lever = np.cross(j_table[3:].T, offset).T
        return table.rotation.T @ (j_ee[:3] - j_table[:3] - lever)

    @cached_property
    def geometry_labels(self) -> list[str]:
        """Readable name of each collision geometry: ``Link/shape`` from the URDF's collision names."""
        names: dict[str, list[str]] = {}
        for link in ET.parse(self.urdf).getroot().iter("link"):
            names[link.get("name", "")] = [
                c.get("name") or str(k) for k, c in enumerate(link.findall("collision"))
            ]
        labels = []
        for obj in self.collision_model.geometryObjects:
            link, _, index = obj.name.rpartition("_")
            shapes = names.get(link, [])
            shape = shapes[int(index)] if index.isdigit() and int(index) < len(shapes) else index
            labels.append(link if shape.isdigit() and len(shapes) == 1 else f"{link}/{shape}")
        return labels
