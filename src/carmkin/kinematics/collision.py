"""C-arm versus table collision checks with Pinocchio's geometry module (coal, FCL-based).

Every collision shape of a ``CArm_*`` link is paired with every shape of a ``Table_*``
link; contact between C-arm links is not counted, as in the paper's Blender set-up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from carmkin.choices import CARM_LINK_PREFIX, TABLE_LINK_PREFIX
from carmkin.kinematics.robot import CarmTable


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


class CollisionChecker:
    """Checks configurations of one :class:`CarmTable` for C-arm/table contact."""

    def __init__(self, robot: CarmTable):
        self.robot = robot
        self.geometry = robot.collision_model.copy()
        objects = self.geometry.geometryObjects
        carm = [i for i, o in enumerate(objects) if o.name.startswith(CARM_LINK_PREFIX)]
        table = [i for i, o in enumerate(objects) if o.name.startswith(TABLE_LINK_PREFIX)]
        if not carm or not table:
            raise RuntimeError(f"{robot.urdf}: needs collision shapes on both CArm_* and Table_* links")
        self.geometry.removeAllCollisionPairs()
        for i in carm:
            for j in table:
                self.geometry.addCollisionPair(pin.CollisionPair(i, j))
        self.reset()
        labels = robot.geometry_labels
        self.pair_labels = [f"{labels[p.first]}|{labels[p.second]}" for p in self.geometry.collisionPairs]

    def reset(self) -> None:
        """Fresh solver state: coal warm-starts from earlier queries, which moves distances by ~1e-14 m."""
        self.geometry_data = pin.GeometryData(self.geometry)

    def collides(self, q: np.ndarray) -> bool:
        """True if configuration q (SI) puts any C-arm shape in contact with any table shape."""
        return bool(
            pin.computeCollisions(
                self.robot.model, self.robot.data, self.geometry, self.geometry_data, q, True
            )
        )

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

    def check(self, q: np.ndarray) -> CollisionReport:
        """Collision status, clearance and pair for (N, nq) configurations (SI)."""
        q = np.atleast_2d(q)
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
