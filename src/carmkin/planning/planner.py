"""Motion through a sequence of waypoints: each waypoint's configuration from the exact IK, each segment
the direct joint-space motion where it is certified free of the table, else an OMPL plan around it.

- **Waypoints** are configurations, or poses solved by the analytic IK (:class:`AnalyticSolver`, continuity:
  the collision-free solution closest to the current configuration). Where a segment cannot reach the
  closest solution, up to ``planning.alternatives`` other collision-free solutions of the pose are tried, in
  order of their distance to the current configuration (7-9 DoF; at 5 and 6 the pose fixes the joints).
- **A segment** (:meth:`Connector.connect`) is first the straight joint-space motion, accepted where
  :class:`MotionChecker` certifies it stays at least half the floor from the table and measures no
  distance below the floor; the floor is ``planning.near_margin_mm``, or less where an end of the segment is
  itself nearer the table (a view 0.1 mm from the table top can be left). Otherwise OMPL's RRT-Connect plans
  in joint space scaled by each joint's lever (so distances are metres of motion), with the limits as
  bounds, a state valid where its clearance is at least the floor, and the certified check as its motion
  validator; the path is then shortcut (OMPL's ``PathSimplifier``, the same validator). Where no path keeps
  the floor within ``planning.planning_time_s``, a second attempt keeps a tenth of it (:data:`RETRY_SHARE`;
  the segment's ``floor_mm`` says which). Every edge of every returned path is certified.
- OMPL draws from one seeded generator per process (``planning.seed``): the same sequence of segments in the
  same order plans the same paths, unless a planner runs into its time limit.
"""

from __future__ import annotations

import time
import weakref
from dataclasses import dataclass, field

import numpy as np

from carmkin.errors import CarmkinError
from carmkin.kinematics.ik import AnalyticSolver
from carmkin.kinematics.robot import CarmTable
from carmkin.planning.motion import MotionCheck, MotionChecker
from carmkin.planning.settings import PlanningSettings
from carmkin.planning.timing import JointLimits

STATUSES = ("direct", "planned", "failed")
#: The floor never falls below this much of an end's own clearance (the end itself must stay valid).
END_SHARE = 0.99
#: Where no path keeps the floor, a second attempt plans with this share of it (still clear of the table).
RETRY_SHARE = 0.1
_SEEDED: list[int] = []  # OMPL's seed is process-wide and can be set once, before its first generator


def joint_limits(robot: CarmTable, settings: PlanningSettings) -> JointLimits:
    """The settings' velocity, acceleration and jerk limits of the DoF's joints, in SI."""

    def si(table):
        return np.array([joint.to_si(np.array([table[joint.code]]))[0] for joint in robot.joints])

    return JointLimits(si(settings.velocity), si(settings.acceleration), si(settings.jerk))


@dataclass
class Waypoint:
    """One waypoint: its ``label`` (row and view), and either a configuration ``q`` (nq,) SI or a ``pose``
    (6,): tx ty tz (m), rx ry rz (deg, in the robot's pose convention)."""

    label: str
    q: np.ndarray | None = None
    pose: np.ndarray | None = None
    #: Why the waypoint has no configuration (a view no reachable position of which is free), else empty.
    impossible: str = ""


@dataclass
class Segment:
    """The motion into one waypoint: ``status`` (direct, planned, failed) and ``reason`` (why it failed, or
    what it had to do), its path ``vertices`` (M, nq) SI (empty where failed), the direct motion's check,
    the waypoint solutions tried and the planning time (s, IK included)."""

    index: int
    source: str
    target: str
    status: str
    reason: str
    vertices: np.ndarray
    direct: MotionCheck | None
    tried: int
    planning_s: float
    floor_m: float = float("nan")
    details: dict = field(default_factory=dict)


def _certified_motion_validator(ob, info, connector: weakref.ref):
    """OMPL's motion validator, answered by the certified check (held weakly: OMPL's objects hold it)."""

    class CertifiedMotion(ob.MotionValidator):
        def checkMotion(self, first, second, *last_valid):
            owner = connector()
            return owner.motion.check(owner._q(first), owner._q(second), owner.floor_m).certified

    return CertifiedMotion(info)


class Connector:
    """Connects two configurations of one robot: the certified direct motion, else an OMPL plan."""

    def __init__(self, robot: CarmTable, motion: MotionChecker, settings: PlanningSettings):
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou

        ou.setLogLevel(ou.LogLevel.LOG_ERROR)
        if not _SEEDED:
            ou.RNG.setSeed(settings.seed)
            _SEEDED.append(settings.seed)
        self.robot, self.motion, self.settings = robot, motion, settings
        self.margin_m = settings.near_margin_mm / 1000.0
        self.scale = motion.levers
        self.floor_m = self.margin_m
        self._ob, self._og = ob, og
        self.space = ob.RealVectorStateSpace(robot.nq)
        bounds = ob.RealVectorBounds(robot.nq)
        for i in range(robot.nq):
            bounds.setLow(i, float(robot.lower[i] * self.scale[i]))
            bounds.setHigh(i, float(robot.upper[i] * self.scale[i]))
        self.space.setBounds(bounds)
        self.info = ob.SpaceInformation(self.space)
        self.info.setStateValidityChecker(self._valid)
        self.validator = _certified_motion_validator(ob, self.info, weakref.ref(self))
        self.info.setMotionValidator(self.validator)
        self.info.setup()

    def _q(self, state) -> np.ndarray:
        return np.array([state[i] for i in range(self.robot.nq)]) / self.scale

    def _valid(self, state) -> bool:
        q = self._q(state)
        return bool(self.robot.within_limits(q)[0] and self.motion.clearance(q) >= self.floor_m)

    def _state(self, q: np.ndarray):
        state = self.space.allocState()
        for i, value in enumerate(q * self.scale):
            state[i] = float(value)
        return state

    def floor(self, qa: np.ndarray, qb: np.ndarray) -> float:
        """The near margin, or less where an end is nearer the table (its clearance times END_SHARE)."""
        ends = min(self.motion.clearance(qa), self.motion.clearance(qb))
        return min(self.margin_m, END_SHARE * ends)

    def connect(
        self, qa: np.ndarray, qb: np.ndarray
    ) -> tuple[str, np.ndarray, MotionCheck | None, str, float]:
        """(status, vertices, the direct motion's check, reason, floor in m) of the motion qa -> qb (SI)."""
        self.floor_m = floor = self.floor(qa, qb)
        nowhere = np.empty((0, self.robot.nq))
        if not floor > 0:
            why = f"an end of the segment is in contact with the table (clearance {floor * 1000:.3g} mm)"
            return "failed", nowhere, None, why, floor
        direct = self.motion.check(qa, qb, floor)
        if direct.certified:
            return "direct", np.vstack([qa, qb]), direct, "", floor
        blocked = (
            f"the direct motion comes within {direct.min_clearance_m * 1000:.3g} mm of the table "
            f"(floor {floor * 1000:.3g} mm) at s = {direct.blocked_at:.3f}"
            if direct.blocked
            else f"the direct motion could not be certified in {direct.queries} distance queries"
        )
        for attempt in (floor, floor * RETRY_SHARE):
            self.floor_m = attempt
            vertices = self._plan(qa, qb)
            if vertices is not None:
                return "planned", vertices, direct, blocked, attempt
        why = (
            f"{blocked}; no path found in 2 x {self.settings.planning_time_s:g} s (OMPL RRT-Connect, floors "
            f"{floor * 1000:.3g} and {floor * RETRY_SHARE * 1000:.3g} mm)"
        )
        return "failed", nowhere, direct, why, floor

    def _plan(self, qa: np.ndarray, qb: np.ndarray) -> np.ndarray | None:
        ob, og = self._ob, self._og
        problem = ob.ProblemDefinition(self.info)
        problem.setStartAndGoalStates(self._state(qa), self._state(qb))
        planner = og.RRTConnect(self.info)
        planner.setProblemDefinition(problem)
        planner.setup()
        planner.solve(self.settings.planning_time_s)
        if not problem.hasExactSolution():
            return None
        path = problem.getSolutionPath()
        simplifier = og.PathSimplifier(self.info)
        simplifier.reduceVertices(path)
        simplifier.collapseCloseVertices(path)
        vertices = np.array([self._q(path.getState(k)) for k in range(path.getStateCount())])
        vertices[0], vertices[-1] = qa, qb  # exact ends (the scaling round-trips to ~1e-16)
        for a, b in zip(vertices[:-1], vertices[1:]):
            if not self.motion.check(a, b, self.floor_m).certified:
                return None  # a safeguard: every edge passed the same validator
        return vertices


class TourPlanner:
    """Plans a sequence of waypoints for one robot: IK of each waypoint, then :class:`Connector`."""

    def __init__(self, solver: AnalyticSolver, settings: PlanningSettings):
        self.solver, self.settings = solver, settings
        self.robot = solver.robot
        self.motion = MotionChecker(self.robot, solver.checker)
        self.connector = Connector(self.robot, self.motion, settings)

    def solutions(self, waypoint: Waypoint, current: np.ndarray | None) -> tuple[list[np.ndarray], str]:
        """Collision-free configurations of the waypoint, the closest to ``current`` first (at most
        ``planning.alternatives + 1``), or [] and why there is none."""
        checker = self.solver.checker
        if waypoint.impossible:
            return [], waypoint.impossible
        if waypoint.q is not None:
            if checker.collides(waypoint.q):
                return [], "the waypoint's configuration touches the table" + (
                    " or the patient" if checker.obstacle is not None else ""
                )
            return [waypoint.q], ""
        solved = self.solver.solve(waypoint.pose[None], continuity=True, previous=current)
        status = solved.status[0]
        if status == "unreachable":
            return [], (
                f"unreachable: the nearest configuration within the limits is {solved.pos_err_mm[0]:.3g} mm, "
                f"{solved.rot_err_deg[0]:.3g} deg away"
            )
        if status != "ok":
            found = solved.clearance_mm[0]
            missing = f"; the best clearance found {found:.1f} mm" if np.isfinite(found) else ""
            return [], "every solution of the pose the IK tried touches the table" + (
                " or the patient" if checker.obstacle is not None else ""
            ) + missing
        first = solved.q[0]
        ik = self.solver.ik
        preferred = None if current is None else current[ik.prismatic][None]
        others = ik.alternatives(first[None], self.solver.search.table, preferred)[0]
        picked = [first]
        for candidate in others:
            if len(picked) > self.settings.alternatives:
                break
            if not np.allclose(candidate, first, atol=1e-9) and not checker.collides(candidate):
                picked.append(candidate)
        return picked, ""

    def plan(
        self, waypoints: list[Waypoint], start: np.ndarray | None = None, progress: bool = False
    ) -> tuple[np.ndarray, list[Segment]]:
        """The start configuration and the segments into each waypoint, from ``start`` (nq,) SI, or from the
        first waypoint's solution (then one segment fewer). A failed segment leaves the C-arm where it was;
        the next starts there."""
        from tqdm import tqdm

        current, source, segments = start, "start", []
        queue = list(waypoints)
        if current is None:
            first = queue.pop(0)
            solutions, why = self.solutions(first, None)
            if not solutions:
                raise CarmkinError(f"{first.label}: no start configuration: {why}")
            current, source = solutions[0], first.label
        origin = current
        for index, waypoint in enumerate(tqdm(queue, desc="plan", unit="segment", disable=not progress), 1):
            began = time.perf_counter()
            solutions, why = self.solutions(waypoint, current)
            status, vertices, direct, floor = "failed", np.empty((0, self.robot.nq)), None, float("nan")
            for k, q in enumerate(solutions):
                status, vertices, check, why, floor = self.connector.connect(current, q)
                direct = direct or check
                if status != "failed":
                    if k:
                        why = (
                            f"solution {k + 1} of the pose (the closest could not be reached); {why}".rstrip(
                                "; "
                            )
                        )
                    break
            segments.append(
                Segment(
                    index,
                    source,
                    waypoint.label,
                    status,
                    why,
                    vertices,
                    direct,
                    len(solutions),
                    time.perf_counter() - began,
                    floor,
                )
            )
            if status != "failed":
                current, source = vertices[-1], waypoint.label
        return origin, segments
