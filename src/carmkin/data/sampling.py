"""The configurations of one generation batch under a :class:`~carmkin.settings.Sampling` (SI).

Batch ``b`` of DoF ``d`` holds the samples ``b * batch_size`` to ``(b + 1) * batch_size - 1``. Uniform and
level draws come from ``numpy.random.default_rng([seed, d, b])``; a lattice's batch is the ``b``-th slice of
one seeded permutation of its points (each point at most once); a trajectory's sample ``i`` lies on segment
``i // segment_samples``, whose two waypoints are drawn from ``default_rng([seed, d, TRAJECTORY_TAG, k])``.
The bytes therefore depend on the seed, the batch size and the sample's index, never on the number of worker
processes.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from carmkin.errors import CarmkinError
from carmkin.kinematics.robot import CarmTable
from carmkin.settings import Sampling

TRAJECTORY_TAG = 7  # keeps the waypoints' streams apart from the batches' ([seed, dof, batch])


@lru_cache(maxsize=2)
def _lattice_order(seed: int, dof: int, levels: int, points: int) -> np.ndarray:
    return np.random.default_rng([seed, dof, levels]).permutation(points)


def joint_levels(robot: CarmTable, sampling: Sampling) -> list[np.ndarray | None]:
    """Per joint of ``robot``: the values a ``levels`` sampling draws from (SI), or None (uniform)."""
    levels: list[np.ndarray | None] = []
    for joint in robot.joints:
        if joint.code in sampling.values:
            values = np.asarray(sampling.values[joint.code], dtype=float)
        elif joint.code in sampling.steps:
            low, high = joint.limits_in_file_units
            step = sampling.steps[joint.code]
            values = np.round(low + step * np.arange(math.floor((high - low) / step + 1e-9) + 1), 9)
        else:
            levels.append(None)
            continue
        levels.append(joint.to_si(values))
    return levels


def subrange_bounds(robot: CarmTable, sampling: Sampling) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) of a ``subranges`` sampling (SI): each prismatic joint's interval of width
    sqrt(12) ``sd_mm`` about its centre, shifted to lie within its limits; the revolute joints' limits."""
    lower, upper = robot.lower.copy(), robot.upper.copy()
    width = math.sqrt(12.0) * sampling.sd_mm / 1000.0
    for k, joint in enumerate(robot.joints):
        if joint.is_revolute:
            continue
        span = min(width, joint.upper - joint.lower)
        low = min(max(sampling.centres[joint.code] - span / 2, joint.lower), joint.upper - span)
        lower[k], upper[k] = low, low + span
    return lower, upper


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """The minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 of a rest-to-rest motion at phase s in [0, 1]."""
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def waypoint(robot: CarmTable, seed: int, k: int) -> np.ndarray:
    return robot.sample_uniform(np.random.default_rng([seed, robot.dof, TRAJECTORY_TAG, k]), 1)[0]


def trajectory_points(robot: CarmTable, sampling: Sampling, seed: int, samples: np.ndarray) -> np.ndarray:
    """Configurations (SI) of the sample indices ``samples`` on the chain of minimum-jerk segments."""
    n = sampling.segment_samples
    segments, phase = samples // n, (samples % n) / n
    q = np.empty((len(samples), robot.nq))
    for k in np.unique(segments):
        rows = segments == k
        start, end = waypoint(robot, seed, int(k)), waypoint(robot, seed, int(k) + 1)
        q[rows] = start + np.outer(minimum_jerk(phase[rows]), end - start)
    return q


def batch_configurations(
    robot: CarmTable, sampling: Sampling, seed: int, index: int, batch_size: int, n_free: int
) -> np.ndarray:
    """Batch ``index``'s configurations (SI) under ``sampling``."""
    rng = np.random.default_rng([seed, robot.dof, index])
    kind = sampling.kind
    if kind == "uniform":
        return robot.sample_uniform(rng, batch_size)
    if kind == "levels":
        q = robot.sample_uniform(rng, batch_size)
        for k, values in enumerate(joint_levels(robot, sampling)):
            if values is not None:
                q[:, k] = values[rng.integers(0, len(values), size=batch_size)]
        return q
    if kind == "subranges":
        lower, upper = subrange_bounds(robot, sampling)
        return rng.uniform(lower, upper, size=(batch_size, robot.nq))
    if kind == "trajectories":
        return trajectory_points(
            robot, sampling, seed, np.arange(index * batch_size, (index + 1) * batch_size)
        )
    levels = sampling.lattice_levels
    order = _lattice_order(seed, robot.dof, levels, levels**robot.nq)
    points = order[index * batch_size : (index + 1) * batch_size]
    if not len(points):
        raise CarmkinError(
            f"the {robot.dof}-DoF lattice of {levels} values per joint ({len(order):,} points) holds fewer "
            f"than {n_free:,} free samples: raise the lattice's levels"
        )
    return robot.lattice_points(points, levels, sampling.centred)
