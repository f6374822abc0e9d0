"""Inverse kinematics for users: the closed form with the redundancy rule (``analytic``, the default:
:mod:`carmkin.kinematics.analytic`), a learned model's prediction (``ml``), damped least squares on
Pinocchio Jacobians from a cold start (``numeric``), or the prediction as the seed of that
same refinement (``hybrid``).

The refinement is Levenberg-Marquardt on the 6D pose error of the C-arm isocentre in the
table-top frame, ``log6(T(q)^-1 T_target)``, with the step projected onto the joint limits.
Cold start: the middle of every joint's range. When a solution misses the pose or collides
(coal, :class:`carmkin.kinematics.collision.CollisionChecker`), the solver retries from further seeds:
the next is mid-range (hybrid), then seeded uniform draws within the limits.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import pandas as pd
import pinocchio as pin

from carmkin.choices import POSE_COMPONENTS
from carmkin.errors import UnknownChoiceError
from carmkin.kinematics.analytic import AnalyticIk, Tolerance, search_table
from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.redundancy import RedundancyResolver
from carmkin.kinematics.robot import CarmTable, rotation_matrices
from carmkin.kinematics.search import FreeSolutionSearch
from carmkin.settings import IkRule, SolverSettings

METHODS = ("analytic", "ml", "numeric", "hybrid")
#: A solve succeeds when FK(q) is within these of the requested pose, q within limits and free of contact.
SUCCESS_MM, SUCCESS_DEG = 0.01, 0.01
OUTPUT_EXTRAS = (
    "pos_err_mm",
    "rot_err_deg",
    "converged",
    "within_limits",
    "collides",
    "iterations",
    "time_us",
    "clearance_mm",
    "status",
)
#: Per-row ``status``: ``ok`` (exact, within limits, collision-free), ``collides`` (reaches the pose
#: within the limits but touches the table), ``unreachable`` (analytic: no joint vector within the limits
#: reaches the pose within the tolerance; its errors are then the distance to the nearest configuration within
#: the limits), ``missed`` (the iterative methods did not reach it; it may still be reachable).
STATUSES = ("ok", "collides", "unreachable", "missed")


def check_method(method: str) -> str:
    if method not in METHODS:
        raise UnknownChoiceError("IK method", method, METHODS)
    return method


@dataclass
class IkSolutions:
    """N solutions: ``q`` (N, nq) SI; errors of FK(q) against the pose; flags; iterations; time per solve."""

    q: np.ndarray
    pos_err_mm: np.ndarray
    rot_err_deg: np.ndarray
    converged: np.ndarray
    within_limits: np.ndarray
    collides: np.ndarray
    iterations: np.ndarray
    time_us: np.ndarray
    unreachable: np.ndarray | None = None  # known to have no solution (analytic only)
    clearance_mm: np.ndarray | None = None  # analytic: measured where the search ran, else NaN
    tol_mm: float = SUCCESS_MM  # reached: FK within these of the pose
    tol_deg: float = SUCCESS_DEG

    def __post_init__(self) -> None:
        if self.clearance_mm is None:
            self.clearance_mm = np.full(len(self.q), np.nan)

    @property
    def reached(self) -> np.ndarray:
        """(N,) within ``tol_mm`` and ``tol_deg`` of the pose (0.01 mm and 0.01 deg; analytic: its
        tolerance) and within the limits."""
        return (self.pos_err_mm <= self.tol_mm) & (self.rot_err_deg <= self.tol_deg) & self.within_limits

    @property
    def success(self) -> np.ndarray:
        """(N,) reached and collision-free."""
        return self.reached & ~self.collides

    @property
    def status(self) -> np.ndarray:
        """(N,) one of :data:`STATUSES` per row."""
        missed = (
            np.where(self.unreachable, "unreachable", "missed") if self.unreachable is not None else "missed"
        )
        return np.where(self.success, "ok", np.where(self.reached, "collides", missed))


def target_placements(poses: np.ndarray, convention: str = "zyx") -> list[pin.SE3]:
    """SE3 targets from (N, 6) poses: tx ty tz (m), rx ry rz (deg, in the pose convention)."""
    rotations = rotation_matrices(pd.DataFrame(poses, columns=list(POSE_COMPONENTS)), convention)
    return [pin.SE3(r, t.copy()) for r, t in zip(rotations, poses[:, :3])]


def _error_norms(error: np.ndarray) -> tuple[float, float]:
    """Position (mm) and rotation (deg) norms of a 6D log6 error."""
    return float(np.linalg.norm(error[:3]) * 1000.0), float(np.rad2deg(np.linalg.norm(error[3:])))


class NumericIk:
    """Projected Levenberg-Marquardt IK of one :class:`CarmTable` with collision-aware restarts."""

    def __init__(
        self,
        robot: CarmTable,
        settings: SolverSettings,
        checker: CollisionChecker | None = None,
    ):
        self.robot, self.settings = robot, settings
        self.checker = checker or CollisionChecker(robot)
        self.mid_range = (robot.lower + robot.upper) / 2.0
        self._tol_m, self._tol_rad = (
            self.settings.tolerance_mm / 1000.0,
            np.deg2rad(self.settings.tolerance_deg),
        )
        self._eye = self.settings.damping * np.eye(robot.nq)

    def _error_and_jacobian(self, q: np.ndarray, target: pin.SE3) -> tuple[np.ndarray, np.ndarray | None]:
        relative, jacobian = self.robot.relative_placement_and_jacobian(q)
        error = pin.log6(relative.actInv(target)).vector
        if np.linalg.norm(error[:3]) < self._tol_m and np.linalg.norm(error[3:]) < self._tol_rad:
            return error, None
        return error, jacobian

    def refine(self, target: pin.SE3, q0: np.ndarray) -> tuple[np.ndarray, int, np.ndarray]:
        """Iterate from ``q0`` (clipped to the limits); return q, the iterations taken and the 6D error at
        q."""
        q = np.clip(q0, self.robot.lower, self.robot.upper)
        for iteration in range(self.settings.max_iterations + 1):
            error, jacobian = self._error_and_jacobian(q, target)
            if jacobian is None or iteration == self.settings.max_iterations:
                return q, iteration, error
            step = np.linalg.solve(jacobian.T @ jacobian + self._eye, jacobian.T @ error)
            q = np.clip(q + step, self.robot.lower, self.robot.upper)
        raise AssertionError("unreachable")

    def pose_error(self, q: np.ndarray, target: pin.SE3) -> np.ndarray:
        """6D error log6(T(q)^-1 T_target): translation (m) and rotation (rad) in the end-effector frame."""
        return pin.log6(self.robot.relative_placement(q).actInv(target)).vector

    def seeds(self, index: int, first: np.ndarray | None) -> Iterator[np.ndarray]:
        """Seeds tried for pose ``index``: ``first`` (ML), mid-range, then seeded uniform draws."""
        listed = ([first] if first is not None else []) + [self.mid_range]
        yield from listed[: self.settings.max_seeds]
        extra = self.settings.max_seeds - len(listed)
        if extra > 0:
            yield from self.robot.sample_uniform(np.random.default_rng([self.settings.seed, index]), extra)

    def solve(
        self,
        poses: np.ndarray,
        first_seeds: np.ndarray | None = None,
        progress: bool = False,
        seed_time_us: np.ndarray | None = None,
    ) -> IkSolutions:
        """Solve (N, 6) poses; ``first_seeds`` (N, nq) SI for hybrid. ``seed_time_us`` is added to time_us."""
        from tqdm import tqdm

        n, nq = len(poses), self.robot.nq
        out = IkSolutions(
            np.empty((n, nq)),
            np.empty(n),
            np.empty(n),
            np.zeros(n, bool),
            np.zeros(n, bool),
            np.zeros(n, bool),
            np.zeros(n, np.int64),
            np.zeros(n),
        )
        for i, target in enumerate(
            tqdm(
                target_placements(poses, self.robot.pose_convention),
                desc="ik",
                unit="pose",
                disable=not progress,
            )
        ):
            start = time.perf_counter()
            total = 0
            for q0 in self.seeds(i, None if first_seeds is None else first_seeds[i]):
                q, iterations, error = self.refine(target, q0)
                total += iterations
                converged = iterations < self.settings.max_iterations
                collides = self.checker.collides(q)
                if converged and not collides:
                    break
            out.time_us[i] = (time.perf_counter() - start) * 1e6
            out.q[i], out.iterations[i], out.converged[i], out.collides[i] = q, total, converged, collides
            out.pos_err_mm[i], out.rot_err_deg[i] = _error_norms(error)
        out.within_limits[:] = self.robot.within_limits(out.q)
        if seed_time_us is not None:
            out.time_us += seed_time_us
        return out

    def assess(self, poses: np.ndarray, q: np.ndarray, time_us: np.ndarray) -> IkSolutions:
        """Errors and flags of given raw joint solutions (the ``ml`` method): FK of q clipped to the
        limits."""
        clipped = np.clip(q, self.robot.lower, self.robot.upper)
        errors = np.array(
            [
                _error_norms(self.pose_error(qi, t))
                for qi, t in zip(clipped, target_placements(poses, self.robot.pose_convention))
            ]
        )
        errors = errors.reshape(len(q), 2)
        collides = np.array([self.checker.collides(qi) for qi in clipped], dtype=bool)  # no clearance needed
        return IkSolutions(
            clipped,
            errors[:, 0],
            errors[:, 1],
            (errors[:, 0] < SUCCESS_MM) & (errors[:, 1] < SUCCESS_DEG),
            self.robot.within_limits(q),
            collides,
            np.zeros(len(q), np.int64),
            time_us,
        )


class AnalyticSolver:
    """``carmkin ik --method analytic``: the closed form over a chunk of poses (a pose is solved where a
    configuration within the limits reaches it within ``settings.tol_mm`` and ``tol_deg``), the collision
    check of every solution (coal), and for a colliding one the search for a free solution of the same pose
    (:class:`carmkin.kinematics.search.FreeSolutionSearch`: candidates in order of cost, then clearance
    ascent towards ``settings.clearance_floor_mm``). ``time_us`` per pose: its share of the chunk's
    vectorised work plus its own fallback, collision checks and search, so p50 and p99 show the pose
    without and with a search."""

    def __init__(
        self,
        robot: CarmTable,
        rule: IkRule,
        checker: CollisionChecker | None,
        settings: SolverSettings,
    ):
        self.robot, self.settings = robot, settings
        self.tolerance = Tolerance.from_file_units(self.settings.tol_mm, self.settings.tol_deg)
        self.ik = AnalyticIk(robot, RedundancyResolver(robot, rule.preferred, rule.weights), self.tolerance)
        self.fk = self.ik.fk
        self.checker = checker or CollisionChecker(robot)
        self.search = FreeSolutionSearch(
            self.ik,
            self.checker,
            search_table(self.settings.search_candidates, self.settings.seed),
            self.settings.search_evaluations,
        )
        self.floor_m = self.settings.clearance_floor_mm / 1000.0

    def solve(
        self, poses: np.ndarray, continuity: bool = False, previous: np.ndarray | None = None
    ) -> IkSolutions:
        """Solve (N, 6) poses (tx ty tz in m, rx ry rz in deg in the robot's pose convention). With
        ``continuity`` the rows are a path: each solution is the collision-free one closest to the previous
        row's, the first row's closest to ``previous`` (the path's last solution so far, (nq,) SI) or,
        without one, the rule's. Unreachable rows keep NaN joints and report, as their errors, the distance
        to the nearest configuration within the limits."""
        n = len(poses)
        start = time.perf_counter()
        rotations = rotation_matrices(
            pd.DataFrame(poses, columns=list(POSE_COMPONENTS)), self.robot.pose_convention
        )
        time_us = np.full(n, (time.perf_counter() - start) * 1e6 / max(n, 1))
        solved = self.ik.solve(poses[:, :3], rotations, time_us)
        found = solved.status == "ok"
        rule_q = solved.q.copy()
        collides = np.zeros(n, dtype=bool)
        clearance = np.full(n, np.nan)
        for i in np.flatnonzero(found):
            start = time.perf_counter()
            if continuity and previous is not None:
                closest = self.ik.closest(solved.q[i], previous)
                if closest is not None:
                    solved.q[i] = closest
            collides[i] = self.checker.collides(solved.q[i])
            if collides[i]:
                preferred = previous[self.ik.prismatic] if continuity and previous is not None else None
                result = self.search.find(solved.q[i], self.checker.collides, self.floor_m, preferred)
                clearance[i] = result.clearance_m
                if result.q is not None:
                    solved.q[i], collides[i] = result.q, False
            if continuity:
                previous = solved.q[i].copy()
            time_us[i] += (time.perf_counter() - start) * 1e6
        pos_err, rot_err = solved.pos_err_m, solved.rot_err_rad  # of the closed form's joints
        moved = np.flatnonzero(found & np.any(solved.q != rule_q, axis=1))  # continuity or search moved them
        pos_err[moved], rot_err[moved] = self.ik.residual(solved.q[moved], poses[moved, :3], rotations[moved])
        off = moved[~self.tolerance.within(pos_err[moved], rot_err[moved])]
        if len(off):  # a candidate that no longer reaches the pose (a safeguard; none seen)
            solved.q[off], collides[off] = rule_q[off], True
            pos_err[off], rot_err[off] = self.ik.residual(solved.q[off], poses[off, :3], rotations[off])
        return IkSolutions(
            solved.q,
            pos_err * 1000.0,
            np.rad2deg(rot_err),
            found,
            found,
            collides,
            np.zeros(len(poses), np.int64),
            time_us,
            unreachable=~found,
            clearance_mm=clearance * 1000.0,
            tol_mm=self.settings.tol_mm,
            tol_deg=self.settings.tol_deg,
        )
