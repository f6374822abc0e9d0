"""A collision-free solution of a pose whose redundancy-rule solution touches the table (7-9 DoF).

With the revolute joints fixed by the rotation, a pose's solutions are the prismatic joint vectors x
within the limits with ``M x = M x0``: a polytope of dimension k = n_prismatic - 3 (1 at 7 DoF, 2 at
8, 3 at 9). Next to the table its free part can be a thin sliver, so the search has two phases:

1. **Candidates.** :meth:`AnalyticIk.alternatives` (the polytope's lattice of corners and edges, then
   ``ik_solver.search_candidates`` seeded points) in order of the rule's cost, or of the distance to the
   previous configuration; the first one ``rejects`` does not reject is the answer: the lowest-cost
   accepted candidate.
2. **Clearance ascent**, where no candidate is accepted: the signed C-arm/table distance (coal; negative
   is penetration depth) is maximised over the polytope by a compass search in an orthonormal basis of
   ``M``'s null space (steps along each basis vector and each pair's diagonals, halved when none
   improves; a step that leaves the limits is projected back onto the polytope, the rule's QP with the
   step's point as the preferred posture, so it slides along them), started from the best of the rule's
   solution and a spread of candidates, until the clearance reaches ``target_m`` or
   ``ik_solver.search_evaluations`` distance queries are spent. Its best point is the answer where
   ``rejects`` accepts it.

The pairs of shapes that are rigid relative to the end-effector or to the table top (the C-arm links
beyond the last prismatic joint, the table top) keep their distance over the whole polytope: their
smallest distance bounds every solution's clearance. Where it is <= 0 no solution is collision-free
(proved, no ascent); elsewhere the ascent stops at it.

Deterministic (no random draws beyond the seeded table) and bounded (the candidates' collision checks
plus at most ``evaluations`` distance queries per pose).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from itertools import combinations

import numpy as np

from carmkin.kinematics.analytic import SNAP_TOL, AnalyticIk
from carmkin.kinematics.collision import CollisionChecker

#: Seeds of the clearance ascent: the rule's solution plus this many candidates spread over the cost order.
ASCENT_SEEDS = 8
#: The compass search stops refining a seed when its step falls below this (m).
MIN_STEP_M = 1e-4


@dataclass
class SearchResult:
    """The accepted solution (nq,) SI, or None; the clearance (m) of the best configuration the search
    measured (NaN where the first phase answered without measuring; negative: penetration depth); the
    distance queries it spent."""

    q: np.ndarray | None
    clearance_m: float
    evaluations: int


def fixed_pairs(checker: CollisionChecker) -> list[int]:
    """Indices of the checker's collision pairs whose two shapes are each rigid relative to the end-effector
    or to the table top (no prismatic joint on the tree path between them): their distance is the same for
    every solution of a pose."""
    robot = checker.robot
    model = robot.model

    def chain(joint: int) -> set[int]:
        joints = set()
        while joint > 0:
            joints.add(joint)
            joint = model.parents[joint]
        return joints

    prismatic = {i for i in range(1, model.njoints) if model.joints[i].shortname()[-2] == "P"}
    frames = [chain(model.frames[f].parentJoint) for f in (robot.ee_frame, robot.table_frame)]
    objects = checker.geometry.geometryObjects

    def rigid(index: int) -> bool:
        path = chain(objects[index].parentJoint)
        return any(not ((path ^ frame) & prismatic) for frame in frames)

    pairs = checker.geometry.collisionPairs
    return [k for k, pair in enumerate(pairs) if rigid(pair.first) and rigid(pair.second)]


class FreeSolutionSearch:
    """The two-phase search of one robot's analytic IK, collision checker and candidate table."""

    def __init__(self, ik: AnalyticIk, checker: CollisionChecker, table: np.ndarray, evaluations: int):
        self.ik, self.checker, self.table, self.evaluations = ik, checker, table, evaluations
        self.fixed_pairs = fixed_pairs(checker)


    def find(
        self,
        q: np.ndarray,
        rejects: Callable[[np.ndarray], bool],
        target_m: float,
        preferred: np.ndarray | None = None,
    ) -> SearchResult:
        """A solution of q's pose (q: a solution, (nq,) SI) that ``rejects`` accepts; ``target_m``: the
        clearance at which the ascent stops; ``preferred`` (n_prismatic,): order the candidates by distance
        to it instead of by the rule's cost."""
        goal = None if preferred is None else np.asarray(preferred)[None]
        candidates = self.ik.alternatives(q[None], self.table, goal)[0]
        for candidate in candidates:
            if not rejects(candidate):
                return SearchResult(candidate, float("nan"), 0)
        if not len(candidates):
            return SearchResult(None, float("nan"), 0)
        bound = self.checker.pair_distances(q)[self.fixed_pairs].min(initial=np.inf)
        if bound <= 0.0:  # a pair that no solution of the pose moves is in contact: proved
            return SearchResult(None, float(bound), 1)
        best_q, best_clearance, spent = self._ascend(q, candidates, min(target_m, bound * (1 - 1e-9)))
        return SearchResult(None if rejects(best_q) else best_q, best_clearance, spent + 1)

    def _on_polytope(self, x: np.ndarray, jac: np.ndarray, reach: np.ndarray) -> np.ndarray | None:
        """x where it is within the limits, else the polytope's point nearest to it (the rule's QP with x as
        the preferred posture: a step along the null space that leaves the limits slides along them)."""
        lo, hi = self.ik.resolver.lower, self.ik.resolver.upper
        if np.all(x >= lo - SNAP_TOL) and np.all(x <= hi + SNAP_TOL):
            return np.clip(x, lo, hi)
        projected, ok = self.ik.resolver.minimise(jac[None], reach[None], np.clip(x, lo, hi)[None])
        return projected[0] if ok[0] else None

    def _clearance(self, q: np.ndarray) -> float:
        return self.checker.closest_pair(q)[1]

    def _ascend(
        self, q: np.ndarray, candidates: np.ndarray, target_m: float
    ) -> tuple[np.ndarray, float, int]:
        """Compass search of the signed clearance over q's solution polytope (see the module)."""
        prismatic = self.ik.prismatic
        jac = self.ik.prismatic_jacobians(q[None])[1][0]  # (3, n)
        reach = jac @ q[prismatic]  # M x for every solution x of the pose
        k = len(prismatic) - 3
        basis = np.linalg.svd(jac)[2][3:].T  # (n, k): orthonormal, M basis = 0
        directions = [basis[:, i] for i in range(k)]
        pairs = combinations(range(k), 2)
        directions += [(basis[:, i] + s * basis[:, j]) / np.sqrt(2) for i, j in pairs for s in (1, -1)]
        directions += [-d for d in directions]
        extent = np.ptp((candidates[:, prismatic] - q[prismatic]) @ basis, axis=0).max()
        picks = np.linspace(0, len(candidates) - 1, min(ASCENT_SEEDS, len(candidates))).astype(int)
        spread = candidates[picks]
        seeds = [(self._clearance(s), i, s) for i, s in enumerate([q, *spread])]
        spent = len(seeds)
        seeds.sort(key=lambda item: -item[0])
        best_clearance, _, best_q = seeds[0]
        for clearance, _, start in seeds:
            if best_clearance >= target_m or spent >= self.evaluations:
                break
            current, step = start.copy(), max(extent / 4.0, MIN_STEP_M)
            while clearance < target_m and step >= MIN_STEP_M and spent < self.evaluations:
                for direction in directions:
                    x = self._on_polytope(current[prismatic] + step * direction, jac, reach)
                    if x is None or np.abs(x - current[prismatic]).max() < MIN_STEP_M / 10:
                        continue  # projected back onto where it started: nothing new to measure
                    trial = current.copy()
                    trial[prismatic] = x
                    value = self._clearance(trial)
                    spent += 1
                    if value > clearance:
                        current, clearance = trial, value
                        break
                    if spent >= self.evaluations:
                        break
                else:
                    step /= 2.0
            if clearance > best_clearance:
                best_clearance, best_q = clearance, current
        return best_q, float(best_clearance), spent
