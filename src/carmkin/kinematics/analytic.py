"""Closed-form inverse kinematics of every DoF configuration, vectorised over a chunk of poses.

In the table-top frame the C-arm's rotation is exactly ``R = Rx(CW) Ry(CT) Rz(CO)`` (no prismatic
or table joint rotates it), so the revolute joints follow from the pose's rotation:

- ``CT = atan2(R02, s |(R00, R01)|)``, ``CW = atan2(-s R12, s R22)``, ``CO = atan2(-s R01, s R00)``
  with ``s = sign(cos CT)``; CW's +-10 deg range leaves one branch: s is the sign for which CW is
  within its limits. CT is reported in [-90, 270) deg (its range), so CT = -90 rather than 270.
- At the gimbal (``|cos CT| < GIMBAL_TOL``, CT = +-90 deg) only ``CW + CO`` (CT = 90) or
  ``CO - CW`` (CT = -90) is fixed. The rule there: CW as close to 0 as CO's limits allow.

The URDF holds that structure to about 1e-11, so Newton steps on the chain's own rotation make the
revolute joints exact for the model (:meth:`AnalyticIk.refine_revolute`). With them fixed the
translation is affine in the prismatic joints, ``t = c + M x`` (``c`` and ``M`` from one vectorised
forward pass at x = 0: a column of ``M`` is the prismatic joint's axis in the table-top frame,
negated for the table's joints). Then: 5 DoF, two prismatic joints for three equations: least
squares, the pose unreachable where the residual exceeds ``residual_tol_m``;
6 DoF: the 3 x 3 system; 7-9 DoF: the redundancy rule's QP (:mod:`carmkin.kinematics.redundancy`,
the same code that labels the dataset). Values within ``SNAP_TOL`` outside a limit are put on it
(standard views sit exactly on limits: CV = 0, CT = 270 deg). A pose without a solution within
the limits is ``unreachable``, never an exception.

Where the rule's solution collides, :meth:`AnalyticIk.alternatives` lists the pose's other
solutions: with the revolute joints fixed they are the ``x`` within the limits with ``M x = t - c``,
a polytope of dimension n_prismatic - 3 (1 at 7 DoF, 2 at 8, 3 at 9). n_prismatic - 3 of the
prismatic joints take the points of a fixed, seeded table of ``ik_solver.search_candidates``
points, uniform within their limits, and the other three follow from the equations (for this
robot's pairs CL/TL, CV/TV, CH/TT most candidates are feasible; uniform draws in the polytope's
bounding box in the null space of ``M`` were 0.2% feasible near the table). Those within the limits
are checked for collision in order of the rule's cost and the first free one is taken
(:func:`first_accepted`): deterministic, bounded, and the lowest-cost free solution among them.
At the gimbal the search keeps the rule's CW (the CW/CO freedom is not searched).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from itertools import combinations

import numpy as np

from carmkin.kinematics.redundancy import RedundancyResolver
from carmkin.kinematics.robot import CarmTable

#: |cos CT| below which the pose is at the gimbal (only CW + CO or CO - CW is defined).
GIMBAL_TOL = 1e-7
#: A joint value this far (rad or m) outside a limit is put on the limit instead of refused.
SNAP_TOL = 1e-9
#: Newton steps on the revolute joints after the closed form (see :meth:`AnalyticIk.refine_revolute`).
REFINE_STEPS = 1


class ChainFk:
    """Forward kinematics of a :class:`CarmTable`'s reduced Pinocchio model in numpy, vectorised over N
    configurations: the C-arm end-effector's placement in the table-top frame."""

    def __init__(self, robot: CarmTable):
        model = robot.model
        self.parents = [model.parents[i] for i in range(1, model.njoints)]
        self.placements = [model.jointPlacements[i].homogeneous for i in range(1, model.njoints)]
        self.motions = []
        for i in range(1, model.njoints):
            name = model.joints[i].shortname()  # e.g. JointModelPZ, JointModelRZ
            kind, axis = name[-2], name[-1]
            if name[:-2] != "JointModel" or kind not in "PR" or axis not in "XYZ":
                raise ValueError(f"{robot.urdf}: joint {model.names[i]} ({name}) is not a one-axis joint")
            self.motions.append((kind, "XYZ".index(axis), model.joints[i].idx_q))
        frames = [model.frames[robot.ee_frame], model.frames[robot.table_frame]]
        self.frames = [(f.parentJoint, f.placement.homogeneous) for f in frames]
        # a joint's axis in the table-top frame is d(translation)/dq (prismatic) or the angular velocity per
        # dq (revolute): + where the end-effector hangs below the joint, - where the table does, both: 0
        below = [self._ancestors(model, f.parentJoint) for f in frames]
        self.signs = [float((joint in below[0]) - (joint in below[1])) for joint in range(1, model.njoints)]
        self.q_order = np.argsort([idx for _, _, idx in self.motions])  # joints in the order of q

    @staticmethod
    def _ancestors(model, joint: int) -> set[int]:
        """The joint and its ancestors (the joints whose motion moves ``joint``'s frame)."""
        chain = set()
        while joint > 0:
            chain.add(joint)
            joint = model.parents[joint]
        return chain

    def _motion(self, kind: str, axis: int, values: np.ndarray) -> np.ndarray:
        n = len(values)
        motion = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
        if kind == "P":
            motion[:, axis, 3] = values
            return motion
        cos, sin = np.cos(values), np.sin(values)
        j, k = [(1, 2), (2, 0), (0, 1)][axis]
        motion[:, j, j], motion[:, j, k], motion[:, k, j], motion[:, k, k] = cos, -sin, sin, cos
        return motion

    def _world(self, q: np.ndarray) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, np.ndarray]:
        """Every joint's (N, 4, 4) world placement, the table-relative translation and rotation, and
        the transpose of the table's world rotation."""
        q = np.atleast_2d(q)
        world = [np.broadcast_to(np.eye(4), (len(q), 4, 4))]
        for parent, placement, (kind, axis, idx) in zip(self.parents, self.placements, self.motions):
            world.append(world[parent] @ placement @ self._motion(kind, axis, q[:, idx]))
        ee, table = (world[joint] @ placement for joint, placement in self.frames)
        rotation_t = np.swapaxes(table[:, :3, :3], 1, 2)
        translation = np.einsum("nij,nj->ni", rotation_t, ee[:, :3, 3] - table[:, :3, 3])
        return world, translation, rotation_t @ ee[:, :3, :3], rotation_t

    def placements_in_table(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """((N, 3) translation, (N, 3, 3) rotation) of the end-effector in the table-top frame (q in SI)."""
        _, translation, rotation, _ = self._world(q)
        return translation, rotation

    def placements_and_axes(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """As :meth:`placements_in_table`, plus the (N, 3, nq) joint axes in the table-top frame, signed
        (columns in the order of q): for a prismatic joint the derivative of the translation (exact, the
        translation being affine in them), for a revolute one the rotation's angular velocity per rad."""
        world, translation, rotation, rotation_t = self._world(q)
        axes = np.stack(
            [self.signs[j] * world[j + 1][:, :3, self.motions[j][1]] for j in self.q_order], axis=2
        )
        return translation, rotation, rotation_t @ axes


@dataclass
class AnalyticSolutions:
    """Joints (N, nq; SI, NaN where unreachable) and per-row status: ``ok`` or ``unreachable`` (the
    collision check that may turn ``ok`` into ``collides`` is the caller's)."""

    q: np.ndarray
    status: np.ndarray


def search_table(n_candidates: int, seed: int) -> np.ndarray:
    """The seeded (n_candidates, 3) table of uniform points in [0, 1] that :meth:`AnalyticIk.alternatives`
    scales to the free prismatic joints' limits (3 columns: at most 3 free joints, at 9 DoF)."""
    return np.random.default_rng(seed).uniform(0.0, 1.0, (n_candidates, 3))


def first_accepted(candidates: np.ndarray, rejects: Callable[[np.ndarray], bool]) -> np.ndarray | None:
    """The first row of ``candidates`` that ``rejects`` does not reject, or None."""
    for candidate in candidates:
        if not rejects(candidate):
            return candidate
    return None


class AnalyticIk:
    """Closed-form IK of one :class:`CarmTable` with the redundancy rule of ``resolver``."""

    def __init__(self, robot: CarmTable, resolver: RedundancyResolver, residual_tol_m: float = 1e-7):
        self.robot, self.resolver, self.residual_tol_m = robot, resolver, residual_tol_m
        self.fk = ChainFk(robot)
        self.cw, self.ct, self.co = (robot.codes.index(c) for c in ("CW", "CT", "CO"))
        self.prismatic = resolver.prismatic

    def revolute(self, rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) CW, CT, CO (rad) from (N, 3, 3) table-relative rotations, and where they exist."""
        lo, hi = self.robot.lower, self.robot.upper
        r = rotation
        k = np.hypot(r[:, 0, 0], r[:, 0, 1])
        cw = np.arctan2(-r[:, 1, 2], r[:, 2, 2])  # the branch cos CT > 0
        flip = np.abs(cw) > max(abs(lo[self.cw]), abs(hi[self.cw])) + SNAP_TOL
        cw = np.where(flip, np.angle(np.exp(1j * (cw + np.pi))), cw)
        s = np.where(flip, -1.0, 1.0)
        ct = np.arctan2(r[:, 0, 2], s * k)
        co = np.arctan2(-s * r[:, 0, 1], s * r[:, 0, 0])
        # the gimbal: only CW + CO (CT = 90 deg) or CO - CW (CT = -90 deg) is defined
        gimbal = k < GIMBAL_TOL
        up = r[:, 0, 2] > 0
        phi = np.arctan2(r[:, 1, 0], r[:, 1, 1])
        # CW within its limits and with CO within its own: up: CO = phi - CW; down: CO = phi + CW
        cw_lo = np.maximum(lo[self.cw], np.where(up, phi - hi[self.co], lo[self.co] - phi))
        cw_hi = np.minimum(hi[self.cw], np.where(up, phi - lo[self.co], hi[self.co] - phi))
        cw_g = np.clip(0.0, cw_lo, cw_hi)
        cw = np.where(gimbal, cw_g, cw)
        ct = np.where(gimbal, np.where(up, np.pi / 2, -np.pi / 2), ct)
        co = np.where(gimbal, np.where(up, phi - cw_g, phi + cw_g), co)
        ct = np.where(ct < lo[self.ct] - SNAP_TOL, ct + 2 * np.pi, ct)  # CT in [-90, 270) deg
        angles = np.column_stack([cw, ct, co])
        return angles, ~gimbal | (cw_lo <= cw_hi)

    def solve(self, translation: np.ndarray, rotation: np.ndarray) -> AnalyticSolutions:
        """Joints for (N, 3) translations (m) and (N, 3, 3) rotations of the end-effector in the table-top
        frame."""
        translation, rotation = np.atleast_2d(translation), np.asarray(rotation).reshape(-1, 3, 3)
        n, nq = len(translation), self.robot.nq
        q = np.zeros((n, nq))
        angles, ok = self.revolute(rotation)
        q[:, [self.cw, self.ct, self.co]] = angles
        q = self.refine_revolute(q, rotation, ok)
        base, jac = self.prismatic_jacobians(q)  # t = base + jac x, prismatic joints at 0 in q
        target = translation - base
        if len(self.prismatic) > 3:
            x, feasible = self.resolver.minimise(jac, target)
        else:
            gram = np.einsum("nki,nkj->nij", jac, jac)
            regular = np.abs(np.linalg.det(gram)) > 1e-12
            gram[~regular] = np.eye(len(self.prismatic))
            x = np.linalg.solve(gram, np.einsum("nki,nk->ni", jac, target)[..., None])[..., 0]
            residual = np.linalg.norm(np.einsum("nij,nj->ni", jac, x) - target, axis=1)
            feasible = regular & (residual <= self.residual_tol_m)
        q[:, self.prismatic] = x
        q = self._snap(q)
        ok &= feasible & self.robot.within_limits(q, tol=0.0)
        q[~ok] = np.nan
        return AnalyticSolutions(q, np.where(ok, "ok", "unreachable"))

    def closest(self, q: np.ndarray, previous: np.ndarray) -> np.ndarray | None:
        """The solution of q's pose (q: a solution, (nq,)) whose prismatic joints are closest to those of
        ``previous`` (weighted as the rule), within the limits; None if the QP finds none."""
        if len(self.prismatic) <= 3:
            return q
        jac = self.prismatic_jacobians(q[None])[1]
        x, ok = self.resolver.minimise(
            jac, np.einsum("nij,j->ni", jac, q[self.prismatic]), previous[None, self.prismatic]
        )
        if not ok[0]:
            return None
        closest = q.copy()
        closest[self.prismatic] = x[0]
        return self._snap(closest[None])[0]

    def prismatic_jacobians(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For (N, nq) configurations: their (N, 3) translations and the (N, 3, n_prismatic) translation
        Jacobians of the prismatic joints (one vectorised forward pass)."""
        translation, _, axes = self.fk.placements_and_axes(q)
        return translation, axes[:, :, self.prismatic]

    def refine_revolute(self, q: np.ndarray, rotation: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """q with CW, CT, CO moved by Newton steps on the chain's own rotation towards ``rotation`` at
        ``rows`` (N bools): the closed form assumes ``Rx Ry Rz`` exactly, the URDF's placements hold it
        to about 1e-11, worth 1e-8 rad near the gimbal; the steps make the joints exact for the model."""
        revolute = [self.cw, self.ct, self.co]
        for _ in range(REFINE_STEPS):
            _, current, axes = self.fk.placements_and_axes(q)
            error = rotation @ np.swapaxes(current, 1, 2)  # = exp([w]) for the small angular error w
            w = 0.5 * np.stack(
                [
                    error[:, 2, 1] - error[:, 1, 2],
                    error[:, 0, 2] - error[:, 2, 0],
                    error[:, 1, 0] - error[:, 0, 1],
                ],
                axis=1,
            )
            jac = axes[:, :, revolute]
            regular = rows & (np.abs(np.linalg.det(jac)) > GIMBAL_TOL)
            jac[~regular] = np.eye(3)
            step = np.linalg.solve(jac, w[..., None])[..., 0]
            q[:, revolute] += np.where(regular[:, None], step, 0.0)
        return q

    def alternatives(
        self, q: np.ndarray, table: np.ndarray, preferred: np.ndarray | None = None
    ) -> list[np.ndarray]:
        """For (M, nq) solutions, each pose's other solutions within the limits, in order of the rule's cost
        (or of the weighted distance to ``preferred``, (M, n_prismatic)); vectorised over the M poses; empty
        where the pose fixes every joint.

        The solutions of a pose are ``M x = M x0``: n_prismatic - 3 of the prismatic joints are free, the
        other three (those whose columns of ``M`` are best conditioned, per pose) follow. The free ones
        take the rows of ``table`` (n_candidates, >= n_prismatic - 3; uniform in [0, 1]) scaled to their
        limits; a candidate is kept where the three that follow are within theirs."""
        q = np.atleast_2d(q)
        n = len(self.prismatic)
        k = n - 3
        if k <= 0 or not len(q):
            return [np.empty((0, self.robot.nq)) for _ in q]
        jac = self.prismatic_jacobians(q)[1]  # (M, 3, n)
        x0, lo, hi = q[:, self.prismatic], self.robot.lower[self.prismatic], self.robot.upper[self.prismatic]
        triples = np.array(list(combinations(range(n), 3)))
        conditioning = np.abs(np.linalg.det(np.moveaxis(jac[:, :, triples], 2, 1)))  # (M, n_triples)
        dependent = triples[np.argmax(conditioning, axis=1)]  # (M, 3)
        free = np.array([[i for i in range(n) if i not in row] for row in dependent])  # (M, k)
        take = np.take_along_axis
        jac_dep, jac_free = take(jac, dependent[:, None], axis=2), take(jac, free[:, None], axis=2)
        x_free = lo[free][:, None] + table[None, :, :k] * (hi[free] - lo[free])[:, None]  # (M, C, k)
        rhs = np.einsum("mij,mj->mi", jac, x0)[:, None] - np.einsum("mij,mcj->mci", jac_free, x_free)
        x_dep = np.linalg.solve(jac_dep[:, None], rhs[..., None])[..., 0]  # (M, C, 3)
        x = np.empty(x_free.shape[:2] + (n,))
        np.put_along_axis(x, np.repeat(free[:, None], x.shape[1], axis=1), x_free, axis=2)
        np.put_along_axis(x, np.repeat(dependent[:, None], x.shape[1], axis=1), x_dep, axis=2)
        within = np.all((x >= lo) & (x <= hi), axis=2)
        goal = None if preferred is None else np.asarray(preferred)[:, None]
        cost = np.where(within, self.resolver.distance(x, goal), np.inf)
        order = np.argsort(cost, axis=1, kind="stable")
        out = []
        for qi, xi, ranked, n_within in zip(q, x, order, within.sum(axis=1)):
            candidates = np.repeat(qi[None], n_within, axis=0)
            candidates[:, self.prismatic] = xi[ranked[:n_within]]
            out.append(candidates)
        return out

    def _snap(self, q: np.ndarray) -> np.ndarray:
        lo, hi = self.robot.lower, self.robot.upper
        q = np.where((q < lo) & (q >= lo - SNAP_TOL), lo, q)
        return np.where((q > hi) & (q <= hi + SNAP_TOL), hi, q)
