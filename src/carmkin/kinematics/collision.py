"""C-arm versus table (and patient) collision checks with Pinocchio's geometry module (coal, FCL-based).

Every collision shape of a ``CArm_*`` link is paired with every shape of a ``Table_*``
link; contact between C-arm links is not counted, as in the paper's Blender set-up. A
:class:`TableObstacle` (the patient: convex pieces fixed in the table-top frame) adds its shapes to the
table's side, so that every query (contact, clearance, the IK's search, the planner's certified motions)
also keeps the C-arm off it; its clearance is reported apart from the table's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from carmkin.choices import CARM_LINK_PREFIX, PATIENT_PREFIX, TABLE_LINK_PREFIX
from carmkin.kinematics.robot import CarmTable


@dataclass(frozen=True)
class TableObstacle:
    """A rigid body lying on the table top (the patient): coal shapes whose coordinates are in the
    table-top frame (m), so that it moves with the table joints."""

    name: str
    shapes: tuple


@dataclass
class CollisionReport:
    """Collision status of N configurations.

    ``collides`` (N,) bool; ``clearance_m`` (N,) minimum C-arm/table distance in m for
    collision-free configurations, NaN for colliding ones; ``pair`` (N,) the first
    colliding pair, or the closest pair when free, as ``"carm_shape|table_shape"``.
    """

    collides: np.ndarray
    clearance_m: np.ndarray
    pair: np.ndarray
    #: With a patient: (N,) its minimum distance to the C-arm (m), NaN where in contact; then ``collides``
    #: counts contact with either and ``clearance_m`` is the table's alone (NaN where in contact).
    patient_clearance_m: np.ndarray | None = None


class _PatientBound:
    """The C-arm shapes against one box around the patient (its pieces' bounds): only the patient pairs of a
    C-arm shape that touches the box can be in contact."""

    def __init__(self, robot: CarmTable, geometry: pin.GeometryModel, patient_pairs: np.ndarray):
        import coal

        patient = sorted({geometry.collisionPairs[int(k)].second for k in np.flatnonzero(patient_pairs)})
        objects = geometry.geometryObjects
        points = []
        for g in patient:
            shape = objects[g].geometry
            shape.computeLocalAABB()
            points += [np.asarray(shape.aabb_local.min_), np.asarray(shape.aabb_local.max_)]
        lo, hi = np.min(points, axis=0), np.max(points, axis=0)
        frame = robot.model.frames[robot.table_frame]
        centre = frame.placement * pin.SE3(np.eye(3), (lo + hi) / 2.0)
        self.geometry = robot.collision_model.copy()
        self.geometry.removeAllCollisionPairs()
        box = self.geometry.addGeometryObject(
            pin.GeometryObject(
                "PatientBound", frame.parentJoint, robot.table_frame, centre, coal.Box(*(hi - lo))
            )
        )
        carm = [i for i, o in enumerate(self.geometry.geometryObjects) if o.name.startswith(CARM_LINK_PREFIX)]
        for i in carm:
            self.geometry.addCollisionPair(pin.CollisionPair(i, box))
        self.data = pin.GeometryData(self.geometry)
        # the checker's patient pairs of each C-arm shape (the same object indices: the robot's come first)
        by_shape: dict[int, list[int]] = {}
        for k in np.flatnonzero(patient_pairs):
            by_shape.setdefault(geometry.collisionPairs[int(k)].first, []).append(int(k))
        self.pairs_of = [by_shape.get(i, []) for i in carm]

    def lower_bounds(self, robot: CarmTable) -> np.ndarray:
        """(n_carm,) each C-arm shape's distance to the box (m; <= 0 inside it): a lower bound on its distance
        to every piece of the patient, at the configuration of the robot's data."""
        pin.updateGeometryPlacements(robot.model, robot.data, self.geometry, self.data)
        pin.computeDistances(self.geometry, self.data)
        return np.array([r.min_distance for r in self.data.distanceResults])

    def near_pairs(self, robot: CarmTable) -> list[int]:
        """The patient pairs to test at the configuration of the robot's data (placements already updated)."""
        pin.updateGeometryPlacements(robot.model, robot.data, self.geometry, self.data)
        if not pin.computeCollisions(self.geometry, self.data, True):  # the usual case: stops at no contact
            return []
        pin.computeCollisions(self.geometry, self.data, False)  # which C-arm shapes touch the box
        near = []
        for k, result in enumerate(self.data.collisionResults):
            if result.isCollision():
                near += self.pairs_of[k]
        return near


class CollisionChecker:
    """Checks configurations of one :class:`CarmTable` for C-arm/table contact, and C-arm/patient contact
    where an ``obstacle`` is given."""

    def __init__(self, robot: CarmTable, obstacle: TableObstacle | None = None):
        self.robot, self.obstacle = robot, obstacle
        self.geometry = robot.collision_model.copy()
        labels = list(robot.geometry_labels)
        if obstacle is not None:
            frame = robot.model.frames[robot.table_frame]
            for k, shape in enumerate(obstacle.shapes):
                name = f"{PATIENT_PREFIX}{obstacle.name}_{k}"
                self.geometry.addGeometryObject(
                    pin.GeometryObject(name, frame.parentJoint, robot.table_frame, frame.placement, shape)
                )
                labels.append(f"{PATIENT_PREFIX}{obstacle.name}/{k}")
        objects = self.geometry.geometryObjects
        carm = [i for i, o in enumerate(objects) if o.name.startswith(CARM_LINK_PREFIX)]
        table = [i for i, o in enumerate(objects) if o.name.startswith(TABLE_LINK_PREFIX)]
        patient = [i for i, o in enumerate(objects) if o.name.startswith(PATIENT_PREFIX)]
        if not carm or not table:
            raise RuntimeError(f"{robot.urdf}: needs collision shapes on both CArm_* and Table_* links")
        self.geometry.removeAllCollisionPairs()
        for i in carm:
            for j in table + patient:
                self.geometry.addCollisionPair(pin.CollisionPair(i, j))
        self.patient_pairs = np.array([p.second in patient for p in self.geometry.collisionPairs])
        self._last_contact: int | None = None  # the pair :meth:`collides` last found in contact (patient)
        self._patient_filter = _PatientBound(robot, self.geometry, self.patient_pairs) if patient else None
        self.reset()
        self.labels = labels
        self.pair_labels = [f"{labels[p.first]}|{labels[p.second]}" for p in self.geometry.collisionPairs]

    def reset(self) -> None:
        """Fresh solver state: coal warm-starts from earlier queries, which moves distances by ~1e-14 m."""
        self.geometry_data = pin.GeometryData(self.geometry)
        if self._patient_filter is not None:  # the table's pairs alone, for :meth:`collides`
            self._table_data = pin.GeometryData(self.geometry)
            for k in np.flatnonzero(self.patient_pairs):
                self._table_data.deactivateCollisionPair(int(k))

    def collides(self, q: np.ndarray) -> bool:
        """True if configuration q (SI) puts any C-arm shape in contact with any table shape, or with a piece
        of the patient (tested only for the C-arm shapes that touch the box around it)."""
        if self._patient_filter is None:
            return bool(
                pin.computeCollisions(
                    self.robot.model, self.robot.data, self.geometry, self.geometry_data, q, True
                )
            )
        data = self._table_data
        self._last_contact = None
        if pin.computeCollisions(self.robot.model, self.robot.data, self.geometry, data, q, True):
            self._last_contact = next(k for k, r in enumerate(data.collisionResults) if r.isCollision())
            return True
        for k in self._patient_filter.near_pairs(self.robot):
            if pin.computeCollision(self.geometry, data, int(k)):
                self._last_contact = int(k)
                return True
        return False

    def touching_shapes(self, q: np.ndarray) -> set[int]:
        """Indices (into the collision model) of every shape in a colliding C-arm/table pair at q (SI)."""
        pin.computeCollisions(self.robot.model, self.robot.data, self.geometry, self.geometry_data, q, False)
        touching = set()
        for pair, result in zip(self.geometry.collisionPairs, self.geometry_data.collisionResults):
            if result.isCollision():
                touching |= {pair.first, pair.second}
        return touching

    def first_contact(self) -> int:
        """Index of the first colliding pair of the last :meth:`collides` call that returned True."""
        if self._patient_filter is not None and self._last_contact is not None:
            return self._last_contact
        for k, result in enumerate(self.geometry_data.collisionResults):
            if result.isCollision():
                return k
        raise RuntimeError("first_contact() called without a colliding configuration")

    def closest_pair(self, q: np.ndarray) -> tuple[int, float]:
        """Index and distance (m) of the closest C-arm/table pair for configuration q (SI)."""
        k = pin.computeDistances(self.robot.model, self.robot.data, self.geometry, self.geometry_data, q)
        return k, float(self.geometry_data.distanceResults[k].min_distance)

    def pair_distances(self, q: np.ndarray) -> np.ndarray:
        """(n_pairs,) signed distance (m; negative: penetration depth) of every C-arm/table pair at q (SI)."""
        pin.computeDistances(self.robot.model, self.robot.data, self.geometry, self.geometry_data, q)
        return np.array([result.min_distance for result in self.geometry_data.distanceResults])

    def side_distances(self, q: np.ndarray) -> tuple[float, float]:
        """The smallest signed distance (m; negative: penetration) of the C-arm to the table and to the
        patient (NaN without one) at configuration q (SI)."""
        distances = self.pair_distances(q)
        table = float(distances[~self.patient_pairs].min())
        patient = float(distances[self.patient_pairs].min()) if self.patient_pairs.any() else float("nan")
        return table, patient

    def check(self, q: np.ndarray) -> CollisionReport:
        """Collision status, clearance and pair for (N, nq) configurations (SI); with a patient, its
        clearance apart from the table's."""
        q = np.atleast_2d(q)
        if self.obstacle is not None:
            return self._check_with_patient(q)
        collides = np.zeros(len(q), dtype=bool)
        clearance = np.full(len(q), np.nan)
        pair = np.empty(len(q), dtype=object)
        for i, qi in enumerate(q):
            if self.collides(qi):
                collides[i] = True
                pair[i] = self.pair_labels[self.first_contact()]
            else:
                k, clearance[i] = self.closest_pair(qi)
                pair[i] = self.pair_labels[k]
        return CollisionReport(collides, clearance, pair)

    def _patient_side(self) -> tuple[float, int]:
        """The C-arm's smallest distance to the patient (m; <= 0: in contact) and its pair, at the placements
        of the last query: the pieces of the C-arm shapes nearest the patient's box first, until no other
        shape's distance to the box (a lower bound) can beat the best found."""
        bound = self._patient_filter
        lower = bound.lower_bounds(self.robot)
        best, best_pair = np.inf, -1
        for i in np.argsort(lower):
            if lower[i] >= best:
                break
            for k in bound.pairs_of[i]:
                distance = pin.computeDistance(self.geometry, self._table_data, k).min_distance
                if distance < best:
                    best, best_pair = distance, k
        return float(best), best_pair

    def _check_with_patient(self, q: np.ndarray) -> CollisionReport:
        """:meth:`check` with a patient: the table's pairs' distances and the patient's (branch and bound on
        the box around it), each side NaN where in contact."""
        n = len(q)
        collides = np.zeros(n, dtype=bool)
        clearance, patient = np.full(n, np.nan), np.full(n, np.nan)
        pair = np.empty(n, dtype=object)
        model, data = self.robot.model, self.robot.data
        table_pairs = np.flatnonzero(~self.patient_pairs)
        for i, qi in enumerate(q):
            collides[i] = self.collides(qi)
            pin.computeDistances(model, data, self.geometry, self._table_data, qi)
            distances = np.array([self._table_data.distanceResults[int(k)].min_distance for k in table_pairs])
            table_touch = collides[i] and not self.patient_pairs[self._last_contact]
            nearest_table = int(table_pairs[np.argmin(distances)])
            if not table_touch:
                clearance[i] = distances.min()
            distance, nearest_patient = self._patient_side()
            if distance > 0 and not (collides[i] and self.patient_pairs[self._last_contact]):
                patient[i] = distance
            closest = nearest_table if distances.min() <= distance else nearest_patient
            pair[i] = self.pair_labels[self._last_contact if collides[i] else closest]
        return CollisionReport(collides, clearance, pair, patient)
