"""Redundancy resolution: one joint vector per pose, so that inverse kinematics is a function.

In the table-relative pose, CL/TL, CV/TV and CH/TT translate along (nearly) shared
directions, so from 7 DoF up many joint vectors reach the same pose. The rule:

    q_ik = argmin  sum_i w_i (q_i - p_i)^2   over prismatic joints i
           subject to  FK(q_ik) = pose,  lower <= q_ik <= upper

with a preferred posture p and weights w from the config (table joints weighted higher:
moving the patient is less welcome than moving the C-arm).

Why this is exact and cheap here: the rotation of the pose depends only on the revolute
joints CW, CT, CO, a Z-Y-X sequence whose only other Euler branch needs CW + 180 deg,
outside the CW limits; so the revolute joints are fixed by the pose (away from the
measure-zero gimbal lock at CT = +-90 deg). With them fixed, the translation is affine in
the prismatic joints x: t = c + M x, with M the (3, n) translation Jacobian from
Pinocchio. The problem is then a strictly convex quadratic program with a unique
minimiser, found exactly among the faces of the joint-limit box on which it can lie (at most
n - 3 bounds active): the face optimum that is within the limits and satisfies the KKT
conditions (see :meth:`RedundancyResolver.minimise`).
With 3 or fewer prismatic joints (5 and 6 DoF) the pose fixes every joint and q_ik = q.
The closed-form IK (:mod:`carmkin.kinematics.analytic`) builds ``M`` and calls :meth:`minimise`: it is the
one implementation of the rule, for ``carmkin ik`` and the dataset's labels alike.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from itertools import combinations, product

import numpy as np

from carmkin.choices import JOINT_CODES
from carmkin.errors import ConfigError, UnknownChoiceError
from carmkin.kinematics.robot import CarmTable
from carmkin.settings import IkRule

#: Tolerance (m) for a face optimum to count as within the joint limits.
FEASIBILITY_TOL = 1e-9
#: Tolerance of the KKT sign test on a held bound's multiplier (weight x m).
KKT_TOL = 1e-12
#: Batches of at most this many poses solve every face at once (:meth:`RedundancyResolver.minimise`).
SMALL_BATCH = 8


def check_ik_rule(rule: IkRule, robot: CarmTable) -> None:
    """An entry for every prismatic joint of ``robot`` (and no other), the preferred posture within the
    limits."""
    prismatic = {j.code: j for j in robot.joints if not j.is_revolute}
    for table, values in (("preferred", rule.preferred), ("weights", rule.weights)):
        key = f"robot.ik.{table}"
        for code in values:
            if code not in prismatic:
                choices = [c for c in JOINT_CODES if c in prismatic]
                raise UnknownChoiceError(f"prismatic joint code in {key}", code, choices)
        missing = [c for c in prismatic if c not in values]
        if missing:
            raise ConfigError(key, dict(values), f"an entry for every prismatic joint; missing {missing}")
    for code, value in rule.preferred.items():
        joint = prismatic[code]
        if not joint.lower <= value <= joint.upper:
            raise ConfigError(f"robot.ik.preferred.{code}", value, f"a value within {joint.describe_range()}")


def _faces(n: int, max_active: int) -> Iterator[tuple[tuple[int, ...], tuple[int, ...]]]:
    """(joint indices held at a bound, which bound: 0 lower / 1 upper) for every face up to max_active."""
    for k in range(max_active + 1):
        for held in combinations(range(n), k):
            for side in product((0, 1), repeat=k):
                yield held, side


class RedundancyResolver:
    """The redundancy rule of one :class:`CarmTable`: its cost and its exact minimiser (all SI)."""

    def __init__(self, robot: CarmTable, preferred: Mapping[str, float], weights: Mapping[str, float]):
        self.robot = robot
        self.prismatic = [i for i, j in enumerate(robot.joints) if not j.is_revolute]
        codes = [robot.joints[i].code for i in self.prismatic]
        for name, table in (("ik.preferred", preferred), ("ik.weights", weights)):
            missing = [c for c in codes if c not in table]
            if missing:
                raise UnknownChoiceError(f"{name} entry for joint", missing[0], codes)
        self.preferred = np.array([float(preferred[c]) for c in codes])
        self.weights = np.array([float(weights[c]) for c in codes])
        if np.any(self.weights <= 0):
            raise ValueError(f"ik.weights must be positive, got {dict(zip(codes, self.weights))}")
        self.lower = robot.lower[self.prismatic]
        self.upper = robot.upper[self.prismatic]
        self.redundancy = len(self.prismatic) - 3
        self.faces = list(_faces(len(self.prismatic), self.redundancy)) if self.redundancy > 0 else []
        n = len(self.prismatic)
        self._held = np.zeros((len(self.faces), n), dtype=bool)  # the faces as masks, for small batches
        self._held_value = np.zeros((len(self.faces), n))
        self._pushes_up = np.zeros((len(self.faces), n), dtype=bool)
        for f, (held, side) in enumerate(self.faces):
            for joint, bound in zip(held, side):
                self._held[f, joint] = True
                self._held_value[f, joint] = (self.lower, self.upper)[bound][joint]
                self._pushes_up[f, joint] = bound == 0

    def cost(self, q: np.ndarray) -> np.ndarray:
        """(N,) weighted squared displacement of the prismatic joints from the preferred posture."""
        return self.distance(np.atleast_2d(q)[:, self.prismatic])

    def distance(self, x: np.ndarray, preferred: np.ndarray | None = None) -> np.ndarray:
        """The rule's weighted squared distance of prismatic joint values x (..., n_prismatic) from the
        preferred posture, or from ``preferred`` (broadcast against x)."""
        goal = self.preferred if preferred is None else preferred
        return np.sum(self.weights * (x - goal) ** 2, axis=-1)

    def _preferred(self, preferred: np.ndarray | None, n: int) -> np.ndarray:
        return np.broadcast_to(self.preferred if preferred is None else preferred, (n, len(self.prismatic)))

    def minimise(
        self, jac: np.ndarray, target: np.ndarray, preferred: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The rule's x for (N, 3, n) translation Jacobians of the prismatic joints and (N, 3) targets
        ``jac @ x``: (x clipped to the limits, NaN where infeasible; where a solution exists). With
        ``preferred`` ((n,) or (N, n)) the weighted distance to it is minimised instead of the rule's.

        Faces of the limit box are tried from the interior outwards (no bound held, then one, ...);
        a pose is settled by the first face whose optimum is within the limits and satisfies the KKT
        conditions (every held bound's multiplier pushes into the box): for this strictly convex QP
        that point is the unique minimiser, so later faces are only solved for unsettled poses."""
        n_samples, n = len(jac), len(self.prismatic)
        preferred = self._preferred(preferred, n_samples)
        if n_samples <= SMALL_BATCH:
            return self._minimise_all_faces(jac, target, preferred)
        best = np.full((n_samples, n), np.nan)
        bounds = np.stack([self.lower, self.upper])
        todo = np.arange(n_samples)
        for held, side in self.faces:
            if not len(todo):
                break
            m_all, goal = jac[todo], target[todo]
            free = [i for i in range(n) if i not in held]
            x = preferred[todo].copy()
            if held:
                x[:, held] = bounds[list(side), list(held)]
            m_free = m_all[:, :, free]
            w_inv = 1.0 / self.weights[free]
            residual = goal - np.einsum("nij,nj->ni", m_all, x)
            gram = np.einsum("nik,k,njk->nij", m_free, w_inv, m_free)
            regular = np.abs(np.linalg.det(gram)) > 1e-12
            gram[~regular] = np.eye(3)
            lam = np.linalg.solve(gram, residual[..., None])[..., 0]
            x[:, free] += w_inv * np.einsum("nik,ni->nk", m_free, lam)
            settled = regular & np.all(
                (x >= self.lower - FEASIBILITY_TOL) & (x <= self.upper + FEASIBILITY_TOL), axis=1
            )
            if held:  # d cost / d x_h - (M^T lam)_h >= 0 at a lower bound, <= 0 at an upper one
                push = self.weights[list(held)] * (x[:, held] - preferred[todo][:, list(held)])
                push -= np.einsum("nik,ni->nk", m_all[:, :, held], lam)
                settled &= np.all(push * np.where(np.array(side) == 0, 1.0, -1.0) >= -KKT_TOL, axis=1)
            best[todo[settled]] = x[settled]
            todo = todo[~settled]
        ok = np.all(np.isfinite(best), axis=1)
        return np.clip(best, self.lower, self.upper), ok

    def _minimise_all_faces(
        self, jac: np.ndarray, target: np.ndarray, preferred: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`minimise` for a few poses: every face's optimum at once (faces as masks), then per pose the
        first face in the same order that is settled; the same answer without a Python loop over faces."""
        held, free = self._held[None], ~self._held[None]  # (1, F, n)
        x = np.where(held, self._held_value[None], preferred[:, None])  # (N, F, n)
        w_inv = np.where(free, 1.0 / self.weights, 0.0)
        residual = target[:, None] - np.einsum("nij,nfj->nfi", jac, x)
        gram = np.einsum("nik,fk,njk->nfij", jac, w_inv[0], jac)
        regular = np.abs(np.linalg.det(gram)) > 1e-12
        gram[~regular] = np.eye(3)
        lam = np.linalg.solve(gram, residual[..., None])[..., 0]  # (N, F, 3)
        pull = np.einsum("nik,nfi->nfk", jac, lam)  # M^T lam
        x = x + w_inv * pull
        settled = regular & np.all(
            (x >= self.lower - FEASIBILITY_TOL) & (x <= self.upper + FEASIBILITY_TOL), axis=2
        )
        push = self.weights * (x - preferred[:, None]) - pull  # >= 0 at a lower bound, <= 0 at an upper one
        sign = np.where(self._pushes_up[None], 1.0, -1.0)
        settled &= np.all(~held | (push * sign >= -KKT_TOL), axis=2)
        first = np.argmax(settled, axis=1)
        ok = settled[np.arange(len(jac)), first]
        best = np.where(ok[:, None], x[np.arange(len(jac)), first], np.nan)
        return np.clip(best, self.lower, self.upper), ok
