"""An independent check of the generator: the URDF's kinematics in numpy and its collision
shapes in python-fcl.

Nothing here goes through Pinocchio or coal: the URDF is parsed with ``xml.etree``, link
placements are chained from the joints' ``origin`` and ``axis`` elements, and every
``CArm_*`` shape is tested against every ``Table_*`` shape with python-fcl's broad-phase
managers. It therefore shares no code with :mod:`carmkin.kinematics`
beyond the joint codes and the DoF configurations (which joints move).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import fcl
import numpy as np

from carmkin.choices import (
    CARM_EE_FRAME,
    CARM_LINK_PREFIX,
    DOF_CONFIGURATIONS,
    JOINT_URDF_NAMES,
    TABLE_LINK_PREFIX,
    TABLE_TOP_FRAME,
    check_dof,
    ellipsoids,
    shapes_path,
    urdf_path,
)


def _floats(text: str | None, default: str) -> np.ndarray:
    return np.array([float(v) for v in (text or default).split()])


def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    (cr, cp, cy), (sr, sp, sy) = np.cos(rpy), np.sin(rpy)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _origin(element: ET.Element | None) -> np.ndarray:
    """4x4 transform of a URDF ``<origin>`` element (identity when absent)."""
    transform = np.eye(4)
    if element is not None:
        transform[:3, :3] = _rpy_matrix(_floats(element.get("rpy"), "0 0 0"))
        transform[:3, 3] = _floats(element.get("xyz"), "0 0 0")
    return transform


def _axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations about a unit axis by N angles (Rodrigues)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * k + (1 - c) * (k @ k)


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray


@dataclass(frozen=True)
class Shape:
    """One collision primitive: its link, readable name, fcl geometry and placement in the link."""

    link: str
    name: str
    geometry: fcl.CollisionGeometry
    offset: np.ndarray


def _shape(link: str, k: int, collision: ET.Element, ellipsoid_axes: dict) -> Shape:
    """The python-fcl shape of one URDF collision element, or its ellipsoid from the shape sidecar."""
    geometry = collision.find("geometry")
    box, cylinder = geometry.find("box"), geometry.find("cylinder")
    label = f"{link}/{collision.get('name') or k}"
    if label in ellipsoid_axes:
        shape = fcl.Ellipsoid(*ellipsoid_axes[label])
    elif box is not None:
        shape = fcl.Box(*_floats(box.get("size"), ""))
    elif cylinder is not None:
        shape = fcl.Cylinder(float(cylinder.get("radius")), float(cylinder.get("length")))
    else:
        raise ValueError(f"link {link}: only box and cylinder collision shapes are supported")
    return Shape(link, label, shape, _origin(collision.find("origin")))


class FclCarmTable:
    """Kinematics (numpy) and C-arm/table contact (python-fcl) of one DoF configuration, from the URDF."""

    def __init__(self, dof: int, urdf: Path | None = None):
        self.dof = check_dof(dof)
        root = ET.parse(urdf or urdf_path()).getroot()
        self.joints = [
            UrdfJoint(
                j.get("name"),
                j.get("type"),
                j.find("parent").get("link"),
                j.find("child").get("link"),
                _origin(j.find("origin")),
                _floats(j.find("axis").get("xyz") if j.find("axis") is not None else None, "1 0 0"),
            )
            for j in root.iter("joint")
        ]
        self.active = [JOINT_URDF_NAMES[c] for c in DOF_CONFIGURATIONS[self.dof]]
        self.limits = {}
        for j in root.iter("joint"):
            limit = j.find("limit")
            if limit is not None:
                self.limits[j.get("name")] = (float(limit.get("lower")), float(limit.get("upper")))
        axes = ellipsoids()
        self.shapes = [
            _shape(link.get("name"), k, c, axes)
            for link in root.iter("link")
            for k, c in enumerate(link.findall("collision"))
        ]
        missing = set(axes) - {s.name for s in self.shapes}
        if missing:
            raise RuntimeError(f"{shapes_path()}: no collision element {sorted(missing)} in the URDF")
        self._objects = [fcl.CollisionObject(s.geometry, fcl.Transform()) for s in self.shapes]
        carm = [o for s, o in zip(self.shapes, self._objects) if s.link.startswith(CARM_LINK_PREFIX)]
        table = [o for s, o in zip(self.shapes, self._objects) if s.link.startswith(TABLE_LINK_PREFIX)]
        self._carm, self._table = fcl.DynamicAABBTreeCollisionManager(), fcl.DynamicAABBTreeCollisionManager()
        self._carm.registerObjects(carm)
        self._table.registerObjects(table)
        self._carm.setup()
        self._table.setup()

    @property
    def lower(self) -> np.ndarray:
        return np.array([self.limits[name][0] for name in self.active])

    @property
    def upper(self) -> np.ndarray:
        return np.array([self.limits[name][1] for name in self.active])

    def link_placements(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """(N, 4, 4) world placement of every link for (N, nq) configurations (SI); other joints at 0."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        values = {name: q[:, i] for i, name in enumerate(self.active)}
        children = {j.child for j in self.joints}
        placements = {
            link: np.broadcast_to(np.eye(4), (len(q), 4, 4)).copy()
            for link in {j.parent for j in self.joints} - children
        }
        pending = list(self.joints)
        while pending:
            ready = [j for j in pending if j.parent in placements]
            if not ready:
                raise ValueError("URDF joints do not form a tree")
            for joint in ready:
                motion = np.broadcast_to(np.eye(4), (len(q), 4, 4)).copy()
                value = values.get(joint.name, np.zeros(len(q)))
                if joint.kind == "prismatic":
                    motion[:, :3, 3] = value[:, None] * joint.axis
                elif joint.kind in ("revolute", "continuous"):
                    motion[:, :3, :3] = _axis_angle(joint.axis, value)
                placements[joint.child] = placements[joint.parent] @ joint.origin @ motion
                pending.remove(joint)
        return placements

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) translation (m) and (N, 3, 3) rotation of the C-arm end effector in the table-top frame."""
        links = self.link_placements(q)
        relative = np.linalg.inv(links[TABLE_TOP_FRAME]) @ links[CARM_EE_FRAME]
        return relative[:, :3, 3], relative[:, :3, :3]

    def collides(self, q: np.ndarray) -> tuple[np.ndarray, list[str]]:
        """(N,) contact flags for (N, nq) configurations (SI), and the first contact pair per row ('' if
        none)."""
        links = self.link_placements(q)
        flags, pairs = np.zeros(len(links[CARM_EE_FRAME]), dtype=bool), []
        for n in range(len(flags)):
            self._place(links, n)
            data = fcl.CollisionData(request=fcl.CollisionRequest(num_max_contacts=1, enable_contact=True))
            self._carm.collide(self._table, data, fcl.defaultCollisionCallback)
            flags[n] = data.result.is_collision
            pairs.append(
                self._pair_name(data.result.contacts[0]) if flags[n] and data.result.contacts else ""
            )
        return flags, pairs

    def distance(self, q: np.ndarray) -> np.ndarray:
        """(N,) minimum C-arm/table distance in m (python-fcl; 0 or negative in contact)."""
        links = self.link_placements(q)
        out = np.empty(len(links[CARM_EE_FRAME]))
        for n in range(len(out)):
            self._place(links, n)
            data = fcl.DistanceData()
            self._carm.distance(self._table, data, fcl.defaultDistanceCallback)
            out[n] = data.result.min_distance
        return out

    def _place(self, links: dict[str, np.ndarray], n: int) -> None:
        for shape, obj in zip(self.shapes, self._objects):
            placement = links[shape.link][n] @ shape.offset
            obj.setTransform(fcl.Transform(placement[:3, :3], placement[:3, 3]))
        self._carm.update()
        self._table.update()

    def _pair_name(self, contact: fcl.Contact) -> str:
        """``carm_shape|table_shape`` of a contact (python-fcl returns new wrappers that compare equal)."""
        names = [
            s.name for geometry in (contact.o1, contact.o2) for s in self.shapes if s.geometry == geometry
        ]
        return "|".join(sorted(names, key=lambda n: not n.startswith(CARM_LINK_PREFIX)))
