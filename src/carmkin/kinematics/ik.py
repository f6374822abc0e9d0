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
from carmkin.kinematics.analytic import AnalyticIk, first_accepted, search_table
from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.redundancy import RedundancyResolver
from carmkin.kinematics.robot import CarmTable, rotation_matrices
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
    "status",
)
#: Per-row ``status``: ``ok`` (exact, within limits, collision-free), ``collides`` (reaches the pose
#: within the limits but touches the table), ``unreachable`` (analytic: no joint vector within the limits
#: reaches the pose), ``missed`` (the iterative methods did not reach it; it may still be reachable).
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

    @property
    def reached(self) -> np.ndarray:
        """(N,) within 0.01 mm and 0.01 deg of the pose and within the limits."""
        return (self.pos_err_mm < SUCCESS_MM) & (self.rot_err_deg < SUCCESS_DEG) & self.within_limits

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
        settings: SolverSettings | None = None,
        checker: CollisionChecker | None = None,
    ):
        self.robot, self.settings = robot, settings or SolverSettings()
        self.checker = checker or CollisionChecker(robot)
        self.mid_range = (robot.lower + robot.upper) / 2.0
        self._tol_m, self._tol_rad = (
            self.settings.tolerance_mm / 1000.0,
            np.deg2rad(self.settings.tolerance_deg),
        )
        self._eye = self.settings.damping * np.eye(robot.nq)

    def _error_and_jacobian(self, q: np.ndarray, target: pin.SE3) -> tuple[np.ndarray, np.ndarray | None]:
        model, data, robot = self.robot.model, self.robot.data, self.robot
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        ee, table = data.oMf[robot.ee_frame], data.oMf[robot.table_frame]
        relative = table.actInv(ee)
        error = pin.log6(relative.actInv(target)).vector
        if np.linalg.norm(error[:3]) < self._tol_m and np.linalg.norm(error[3:]) < self._tol_rad:
            return error, None
        j_ee = pin.getFrameJacobian(model, data, robot.ee_frame, pin.ReferenceFrame.LOCAL)
        j_table = pin.getFrameJacobian(model, data, robot.table_frame, pin.ReferenceFrame.LOCAL)
        # body velocity of T_table^-1 T_ee in the end-effector frame
        return error, j_ee - relative.inverse().action @ j_table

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
    """``carmkin ik --method analytic``: the closed form over a chunk of poses, the collision check of every
    solution (coal), and for a colliding one the search among the pose's other solutions
    (:meth:`AnalyticIk.alternatives`, ``settings.search_candidates`` seeded candidates, checked in order of
    cost). ``time_us`` per pose: its share of the chunk's vectorised work (closed form, search table)
    plus its own collision checks, so p50 and p99 show the pose without and with a search."""

    def __init__(
        self,
        robot: CarmTable,
        rule: IkRule,
        checker: CollisionChecker | None = None,
        settings: SolverSettings | None = None,
    ):
        self.robot, self.settings = robot, settings or SolverSettings()
        self.ik = AnalyticIk(robot, RedundancyResolver(robot, rule.preferred, rule.weights))
        self.fk = self.ik.fk
        self.checker = checker or CollisionChecker(robot)
        self.candidates = search_table(self.settings.search_candidates, self.settings.seed)

    def solve(
        self, poses: np.ndarray, continuity: bool = False, previous: np.ndarray | None = None
    ) -> IkSolutions:
        """Solve (N, 6) poses (tx ty tz in m, rx ry rz in deg in the robot's pose convention). With
        ``continuity`` the rows are a path: each solution is the collision-free one closest to the previous
        row's, the first row's closest to ``previous`` (the path's last solution so far, (nq,) SI) or,
        without one, the rule's."""
        n = len(poses)
        time_us = np.zeros(n)
        start = time.perf_counter()
        rotations = rotation_matrices(
            pd.DataFrame(poses, columns=list(POSE_COMPONENTS)), self.robot.pose_convention
        )
        solved = self.ik.solve(poses[:, :3], rotations)
        time_us += (time.perf_counter() - start) * 1e6 / max(n, 1)
        found = solved.status == "ok"
        collides = np.zeros(n, dtype=bool)
        if continuity:
            self._follow(solved.q, found, collides, time_us, previous)
        else:
            self._check_and_search(solved.q, found, collides, time_us)
        translation, rotation = self.fk.placements_in_table(np.nan_to_num(solved.q))
        pos_err = np.linalg.norm(translation - poses[:, :3], axis=1) * 1000.0
        # geodesic angle from the chord, ||R - R'||_F = 2 sqrt(2) sin(angle / 2): exact near 0, unlike arccos
        chord = np.linalg.norm(rotation - rotations, axis=(1, 2)) / (2.0 * np.sqrt(2.0))
        rot_err = np.rad2deg(2.0 * np.arcsin(np.clip(chord, 0.0, 1.0)))
        return IkSolutions(
            solved.q,
            np.where(found, pos_err, np.nan),
            np.where(found, rot_err, np.nan),
            found,
            found,
            collides,
            np.zeros(len(poses), np.int64),
            time_us,
            unreachable=~found,
        )

    def _check_and_search(self, q: np.ndarray, found, collides, time_us) -> None:
        """Collision check of every found solution, the search for each one that collides (in place)."""
        for i in np.flatnonzero(found):
            start = time.perf_counter()
            collides[i] = self.checker.collides(q[i])
            time_us[i] += (time.perf_counter() - start) * 1e6
        searched = np.flatnonzero(collides)
        start = time.perf_counter()
        alternatives = self.ik.alternatives(q[searched], self.candidates)
        time_us[searched] += (time.perf_counter() - start) * 1e6 / max(len(searched), 1)
        for i, candidates in zip(searched, alternatives):
            start = time.perf_counter()
            alternative = first_accepted(candidates, self.checker.collides)
            if alternative is not None:
                q[i], collides[i] = alternative, False
            time_us[i] += (time.perf_counter() - start) * 1e6

    def _follow(self, q: np.ndarray, found, collides, time_us, previous: np.ndarray | None) -> None:
        """Row by row: the solution closest to the previous one (the rule's QP with the previous joints
        as the preferred posture), and where it collides the free candidate closest to them (in place)."""
        for i in np.flatnonzero(found):
            start = time.perf_counter()
            if previous is not None:
                closest = self.ik.closest(q[i], previous)
                if closest is not None:
                    q[i] = closest
            collides[i] = self.checker.collides(q[i])
            if collides[i]:
                goal = None if previous is None else previous[None, self.ik.prismatic]
                candidates = self.ik.alternatives(q[i][None], self.candidates, goal)[0]
                alternative = first_accepted(candidates, self.checker.collides)
                if alternative is not None:
                    q[i], collides[i] = alternative, False
            previous = q[i].copy()
            time_us[i] += (time.perf_counter() - start) * 1e6
