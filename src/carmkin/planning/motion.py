"""Certified collision checks of straight joint-space motions ``q(s) = qa + s (qb - qa)``, s in [0, 1].

Checking sampled points of a motion does not make it collision-free: the C-arm can pass through the table
between two samples. :class:`MotionChecker` uses conservative advancement instead. For every C-arm/table
pair of shapes it bounds how fast their distance can change along the motion, from the chain alone: a
prismatic joint moves every point below it by at most its own travel; a revolute joint moves a point at
most by the angle times the point's distance from the joint, which is bounded by the link offsets, the
prismatic travels and the shape's radius between them (:func:`pair_rates`). With ``rate_k`` the bound of
pair k per unit of s, a distance ``d_k`` measured at ``s_k`` cannot fall below ``floor / 2`` before
``s_k + (d_k - floor / 2) / rate_k``; the check jumps to the earliest such s, re-measures only the pairs
whose bound there is below ``floor`` (coal, one pair at a time) and stops when one is below ``floor``
(blocked) or the bound reaches s = 1 (certified: every point of the motion at least ``floor / 2`` from
the table). Each step advances s by at least ``floor / (2 max rate)``, so a check ends.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.robot import CarmTable

#: A check gives up (``certified`` False, not ``blocked``) after this many pair distance queries.
MAX_QUERIES = 200_000


def shape_radius(shape) -> float:
    """Radius (m) of a sphere about the shape's centre that contains it."""
    if isinstance(shape, coal.Box):
        return float(np.linalg.norm(shape.halfSide))
    if isinstance(shape, coal.Cylinder):
        return float(np.hypot(shape.radius, shape.halfLength))
    if isinstance(shape, coal.Ellipsoid):
        return float(np.max(shape.radii))
    if isinstance(shape, coal.Sphere):
        return float(shape.radius)
    if isinstance(shape, coal.ConvexBase):  # the patient's pieces: their vertices about the shape's origin
        return float(np.linalg.norm(np.asarray(shape.points()), axis=1).max())
    raise TypeError(f"no radius bound for collision shape {type(shape).__name__}")


def joint_levers(robot: CarmTable, geometry: pin.GeometryModel) -> np.ndarray:
    """(n_shapes, nq): how far (m) a point of each shape can move per unit of each joint (m or rad): 1 for a
    prismatic joint above the shape, for a revolute one a bound on the shape's distance from the joint's
    origin over every configuration within the limits, 0 for a joint that does not move it."""
    model = robot.model
    travel = np.zeros(model.njoints)
    for joint in robot.joints:
        if not joint.is_revolute:
            travel[model.getJointId(joint.urdf_name)] = max(abs(joint.lower), abs(joint.upper))
    levers = np.zeros((len(geometry.geometryObjects), robot.nq))
    for g, obj in enumerate(geometry.geometryObjects):
        reach = float(np.linalg.norm(obj.placement.translation)) + shape_radius(obj.geometry)
        joint = obj.parentJoint
        while joint > 0:
            index = model.joints[joint].idx_q
            levers[g, index] = reach if robot.joints[index].is_revolute else 1.0
            reach += travel[joint] + float(np.linalg.norm(model.jointPlacements[joint].translation))
            joint = model.parents[joint]
    return levers


def pair_rates(checker: CollisionChecker) -> np.ndarray:
    """(n_pairs, nq): bound on the rate of change (m per unit of each joint) of each pair's distance."""
    levers = joint_levers(checker.robot, checker.geometry)
    first = [p.first for p in checker.geometry.collisionPairs]
    second = [p.second for p in checker.geometry.collisionPairs]
    return levers[first] + levers[second]


@dataclass
class MotionCheck:
    """One straight motion: ``certified`` (every point at least ``floor_m / 2`` from the table), ``blocked``
    (a measured distance below ``floor_m``, at ``blocked_at`` in s), ``min_clearance_m`` (the smallest
    distance measured), ``queries`` (pair distances computed)."""

    certified: bool
    blocked: bool
    blocked_at: float
    min_clearance_m: float
    floor_m: float
    queries: int


class MotionChecker:
    """Conservative-advancement checks of straight joint-space motions of one :class:`CarmTable`."""

    def __init__(self, robot: CarmTable, checker: CollisionChecker | None = None):
        self.robot = robot
        self.checker = checker or CollisionChecker(robot)
        self.rates = pair_rates(self.checker)
        self.queries = 0  # pair distances computed so far (the benchmark's checks per second)

    @property
    def levers(self) -> np.ndarray:
        """(nq,) the largest distance (m) any shape moves per unit of each joint: a metric for joint space."""
        return self.rates.max(axis=0)

    def clearance(self, q: np.ndarray) -> float:
        """Smallest C-arm/table distance (m; negative: penetration depth) at configuration q (SI)."""
        self.queries += len(self.rates)
        return float(self.checker.pair_distances(q).min())

    def _distances(self, q: np.ndarray, pairs: np.ndarray) -> np.ndarray:
        checker = self.checker
        pin.updateGeometryPlacements(
            self.robot.model, self.robot.data, checker.geometry, checker.geometry_data, q
        )
        self.queries += len(pairs)
        return np.array(
            [pin.computeDistance(checker.geometry, checker.geometry_data, int(k)).min_distance for k in pairs]
        )

    def check(self, qa: np.ndarray, qb: np.ndarray, floor_m: float) -> MotionCheck:
        """Check the straight motion from qa to qb (SI) against ``floor_m`` (> 0)."""
        if not floor_m > 0:
            raise ValueError(f"floor_m must be > 0 m, not {floor_m!r}")
        delta = qb - qa
        rate = self.rates @ np.abs(delta)
        every = np.arange(len(rate))
        last_d = self._distances(qa, every)
        last_s = np.zeros(len(rate))
        queries, lowest, half = len(rate), float(last_d.min()), floor_m / 2.0
        if lowest < floor_m:
            return MotionCheck(False, True, 0.0, lowest, floor_m, queries)
        moving = rate > 0
        while True:
            s = float(np.min(last_s[moving] + (last_d[moving] - half) / rate[moving], initial=np.inf))
            if s >= 1.0:
                return MotionCheck(True, False, np.nan, lowest, floor_m, queries)
            if queries > MAX_QUERIES:
                return MotionCheck(False, False, np.nan, lowest, floor_m, queries)
            tight = np.flatnonzero(moving & (last_d - rate * (s - last_s) < floor_m))
            measured = self._distances(qa + s * delta, tight)
            queries += len(tight)
            lowest = min(lowest, float(measured.min()))
            if lowest < floor_m:
                return MotionCheck(False, True, s, lowest, floor_m, queries)
            last_d[tight], last_s[tight] = measured, s
