"""A planned tour in time: each segment's edges timed in the chosen profile (rests at every vertex), sampled
every ``planning.sample_period_s`` and at every rest."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from carmkin.planning.planner import Segment
from carmkin.planning.timing import JointLimits, TimedEdge, time_edge, time_optimal_bound


@dataclass
class Trajectory:
    """R rows: ``segment`` (R,) its 1-based index, ``t`` (R,) s from the start, ``q``, ``qd``, ``qdd`` (R, nq)
    SI; per segment (in the order given): ``durations`` (s; 0 where failed) and ``bounds`` (the time-optimal
    duration of the same path under the velocity and acceleration limits)."""

    segment: np.ndarray
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    durations: np.ndarray
    bounds: np.ndarray


def timed(segments: list[Segment], limits: JointLimits, profile: str) -> list[list[TimedEdge]]:
    """Each segment's edges timed in ``profile`` (no edges where it failed)."""
    return [
        [time_edge(a, b, limits, profile) for a, b in zip(s.vertices[:-1], s.vertices[1:])] for s in segments
    ]


def sample(
    segments: list[Segment],
    edges: list[list[TimedEdge]],
    limits: JointLimits,
    period_s: float,
    start: np.ndarray,
) -> Trajectory:
    """Rows every ``period_s`` along each edge and at its end; the first row: ``start`` (nq,) SI at t = 0."""
    index, times, q, qd, qdd = [0], [0.0], [start], [np.zeros_like(start)], [np.zeros_like(start)]
    clock = 0.0
    durations, bounds = [], []
    for segment, timed_edges in zip(segments, edges):
        for edge in timed_edges:
            local = np.append(np.arange(1, int(np.ceil(edge.duration / period_s))) * period_s, edge.duration)
            local = local[local > 0] if edge.duration > 0 else local[:0]
            positions, velocities, accelerations = edge.sample(local)
            index += [segment.index] * len(local)
            times.extend(clock + local)
            q.extend(positions)
            qd.extend(velocities)
            qdd.extend(accelerations)
            clock += edge.duration
        durations.append(sum(edge.duration for edge in timed_edges))
        bounds.append(time_optimal_bound(segment.vertices, limits) if len(segment.vertices) else 0.0)
    return Trajectory(
        np.array(index),
        np.array(times),
        np.array(q),
        np.array(qd),
        np.array(qdd),
        np.array(durations),
        np.array(bounds),
    )
