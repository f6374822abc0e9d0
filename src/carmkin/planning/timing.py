"""Time parametrisation of a piecewise-straight joint path under per-joint limits.

The path's vertices are rests: each straight edge is a rest-to-rest motion (the geometric path, which the
certified check and the planner made collision-free, is kept exactly; a spline through the vertices would
leave it). On an edge ``q(t) = qa + sigma(t) (qb - qa)``, per joint limits on velocity, acceleration and jerk
become limits on sigma's derivatives: ``min_j v_j / |dq_j|`` and so on. Profiles (``planning.profile``):

- ``time_optimal``: TOPP-RA (``toppra``) under the velocity and acceleration limits, the time-optimal
  parametrisation of the edge;
- ``jerk_limited``: Ruckig (``ruckig``), phase-synchronised so that every joint follows the same profile and
  the motion stays on the edge, under velocity, acceleration and jerk limits;
- ``trapezoidal``: the closed-form trapezoidal (or triangular) velocity profile, the authors' and the
  time-optimal bound for velocity and acceleration limits;
- ``minimum_jerk``: the authors' quintic ``10 tau^3 - 15 tau^4 + 6 tau^5``, slowed until every limit holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from carmkin.errors import UnknownChoiceError

PROFILES = ("time_optimal", "jerk_limited", "trapezoidal", "minimum_jerk")
#: Minimum-jerk peaks per unit displacement: velocity 15/8 / T, acceleration 10/sqrt(3) / T^2, jerk 60 / T^3.
MIN_JERK_PEAKS = (15.0 / 8.0, 10.0 / np.sqrt(3.0), 60.0)


def check_profile(profile: str) -> str:
    if profile not in PROFILES:
        raise UnknownChoiceError("time profile (planning.profile)", profile, PROFILES)
    return profile


@dataclass(frozen=True)
class JointLimits:
    """(nq,) velocity, acceleration and jerk limits (SI: m or rad per s, s^2, s^3), all > 0."""

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray


class TimedEdge:
    """A rest-to-rest motion along one straight edge: ``duration`` (s) and :meth:`sample`."""

    def __init__(self, qa: np.ndarray, qb: np.ndarray, duration: float):
        self.qa, self.qb, self.duration = qa, qb, float(duration)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(len(t), nq) positions, velocities and accelerations at times t (s, from the edge's start)."""
        sigma, rate, accel = self._scalar(np.clip(np.asarray(t, dtype=float), 0.0, self.duration))
        delta = self.qb - self.qa
        return self.qa + sigma[:, None] * delta, rate[:, None] * delta, accel[:, None] * delta

    def _scalar(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError


class _Still(TimedEdge):
    def _scalar(self, t):
        zero = np.zeros(len(t))
        return zero, zero, zero


class _Trapezoid(TimedEdge):
    """sigma with |sigma'| <= v and |sigma''| <= a: accelerate, cruise (if any), decelerate."""

    def __init__(self, qa, qb, v: float, a: float):
        self.t_ramp = min(v / a, np.sqrt(1.0 / a))
        self.peak = a * self.t_ramp
        cruise = (1.0 - self.peak * self.t_ramp) / self.peak
        self.a = a
        super().__init__(qa, qb, 2 * self.t_ramp + cruise)

    def _scalar(self, t):
        a, ramp, peak, total = self.a, self.t_ramp, self.peak, self.duration
        down = total - t
        sigma = np.where(
            t < ramp,
            0.5 * a * t**2,
            np.where(down < ramp, 1.0 - 0.5 * a * down**2, 0.5 * peak * ramp + peak * (t - ramp)),
        )
        rate = np.where(t < ramp, a * t, np.where(down < ramp, a * down, peak))
        accel = np.where(t < ramp, a, np.where(down < ramp, -a, 0.0))
        return sigma, rate, accel


class _MinimumJerk(TimedEdge):
    def __init__(self, qa, qb, v: float, a: float, j: float):
        v_peak, a_peak, j_peak = MIN_JERK_PEAKS
        super().__init__(qa, qb, max(v_peak / v, np.sqrt(a_peak / a), np.cbrt(j_peak / j)))

    def _scalar(self, t):
        total = self.duration
        tau = t / total
        sigma = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        rate = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / total
        accel = (60 * tau - 180 * tau**2 + 120 * tau**3) / total**2
        return sigma, rate, accel


class _Library(TimedEdge):
    """An edge timed by a library: positions, velocities and accelerations from its trajectory object."""

    def __init__(self, qa, qb, duration: float, evaluate):
        super().__init__(qa, qb, duration)
        self.evaluate = evaluate

    def sample(self, t):
        return self.evaluate(np.clip(np.asarray(t, dtype=float), 0.0, self.duration))


def _toppra(qa, qb, limits: JointLimits) -> TimedEdge:
    import toppra
    import toppra.algorithm
    import toppra.constraint

    toppra.setup_logging("WARNING")
    path = toppra.SplineInterpolator([0.0, 1.0], np.vstack([qa, qb]))  # clamped: a straight line in q
    constraints = [
        toppra.constraint.JointVelocityConstraint(np.column_stack([-limits.velocity, limits.velocity])),
        toppra.constraint.JointAccelerationConstraint(
            np.column_stack([-limits.acceleration, limits.acceleration])
        ),
    ]
    algorithm = toppra.algorithm.TOPPRA(constraints, path, parametrizer="ParametrizeConstAccel")
    trajectory = algorithm.compute_trajectory(0.0, 0.0)
    if trajectory is None:
        raise RuntimeError(f"TOPP-RA found no parametrisation of the edge {qa} -> {qb}")
    return _Library(
        qa, qb, trajectory.duration, lambda t: (trajectory(t), trajectory(t, 1), trajectory(t, 2))
    )


def _ruckig(qa, qb, limits: JointLimits) -> TimedEdge:
    import ruckig

    n = len(qa)
    parameters = ruckig.InputParameter(n)
    parameters.current_position, parameters.target_position = list(qa), list(qb)
    parameters.max_velocity = list(limits.velocity)
    parameters.max_acceleration = list(limits.acceleration)
    parameters.max_jerk = list(limits.jerk)
    parameters.synchronization = ruckig.Synchronization.Phase
    trajectory = ruckig.Trajectory(n)
    result = ruckig.Ruckig(n).calculate(parameters, trajectory)
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise RuntimeError(f"Ruckig found no trajectory for the edge {qa} -> {qb}: {result}")

    def evaluate(t):
        states = [trajectory.at_time(float(ti)) for ti in t]
        return tuple(np.array([state[k] for state in states]).reshape(len(t), n) for k in range(3))

    return _Library(qa, qb, trajectory.duration, evaluate)


def time_edge(qa: np.ndarray, qb: np.ndarray, limits: JointLimits, profile: str) -> TimedEdge:
    """The rest-to-rest motion from qa to qb (SI) in ``profile`` (one of :data:`PROFILES`)."""
    delta = np.abs(qb - qa)
    if not delta.any():
        return _Still(qa, qb, 0.0)
    moving = delta > 0
    v, a, j = (
        float(np.min(limit[moving] / delta[moving]))
        for limit in (limits.velocity, limits.acceleration, limits.jerk)
    )
    check_profile(profile)
    if profile == "trapezoidal":
        return _Trapezoid(qa, qb, v, a)
    if profile == "minimum_jerk":
        return _MinimumJerk(qa, qb, v, a, j)
    if profile == "time_optimal":
        return _toppra(qa, qb, limits)
    return _ruckig(qa, qb, limits)


def time_optimal_bound(vertices: np.ndarray, limits: JointLimits) -> float:
    """The shortest duration (s) of a rest-to-rest motion through ``vertices`` (M, nq) under the velocity and
    acceleration limits: the sum of the edges' trapezoids."""
    return float(
        sum(time_edge(a, b, limits, "trapezoidal").duration for a, b in zip(vertices[:-1], vertices[1:]))
    )
