"""Closed-form inverse kinematics of every DoF configuration, vectorised over a chunk of poses.

In the table-top frame the C-arm's rotation is exactly ``R = Rx(CW) Ry(CT) Rz(CO)`` (no prismatic
or table joint rotates it), so the revolute joints follow from the pose's rotation. Every DoF configuration
(``robot.configurations``) is checked for what this assumes, CW, CT and CO active and at least one prismatic
joint, by :func:`carmkin.choices.configurations`:

- ``CT = atan2(R02, s |(R00, R01)|)``, ``CW = atan2(-s R12, s R22)``, ``CO = atan2(-s R01, s R00)``
  with ``s = sign(cos CT)``; CW's +-10 deg range leaves one branch: the one whose CW is nearer its
  range. CT is reported in [-90, 270) deg (its range), so CT = -90 rather than 270. The angles are
  clipped to their limits (a rotation out of reach then shows in the residual).
- At the gimbal (``|cos CT| < GIMBAL_TOL``, CT = +-90 deg) only ``CW + CO`` (CT = 90) or
  ``CO - CW`` (CT = -90) is fixed. The rule there: CW as close to 0 as CO's limits allow.

The URDF holds that structure to about 1e-11, so Newton steps on the chain's own rotation make the
revolute joints exact for the model (:meth:`AnalyticIk.refine_revolute`). With them fixed the
translation is affine in the prismatic joints, ``t = c + M x`` (``c`` and ``M`` from one vectorised
forward pass at x = 0: a column of ``M`` is the prismatic joint's axis in the table-top frame,
negated for the table's joints). Then (:meth:`AnalyticIk.with_prismatic`): 5 DoF, two prismatic
joints for three equations: least squares; 6 DoF: the 3 x 3 system; 7-9 DoF: the redundancy rule's
QP (:mod:`carmkin.kinematics.redundancy`, the same code that labels the dataset). Where no point
within the limits reaches the translation: the nearest point within them (bounded least squares,
active bounds exact) and at 7-9 DoF the rule's solution among those that reach it.

**Tolerance, not knife edges.** A pose is ``ok`` where FK of the result is within the
:class:`Tolerance` (``ik_solver.tol_mm``, ``tol_deg``). Rows beyond it get the nonlinear fallback
(:meth:`AnalyticIk.nearest`: bounded least squares over every joint from the closed form and, near
the gimbal, from a scan of CW); a row still beyond it is ``unreachable`` and reports the residual of
the nearest configuration found within the limits: its distance from the reachable set. Never an
exception.

Where the rule's solution collides, :meth:`AnalyticIk.alternatives` lists the pose's other
solutions: with the revolute joints fixed they are the ``x`` within the limits with ``M x = t - c``,
a polytope of dimension n_prismatic - 3 (1 at 7 DoF, 2 at 8, 3 at 9). n_prismatic - 3 of the
prismatic joints take the lattice {0, 1/2, 1} of their ranges and then the points of a fixed,
seeded table of ``ik_solver.search_candidates`` points, uniform within their limits, and the other
three follow from the equations (uniform draws in the polytope's bounding box in the null space of
``M`` were 0.2% feasible near the table). :mod:`carmkin.kinematics.search` checks them in order of
cost and, where none is free, climbs the clearance over the polytope. At the gimbal the search keeps
the solution's CW (the CW/CO freedom is not searched).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from itertools import combinations, product

import numpy as np
import pinocchio as pin

from carmkin.kinematics.redundancy import RedundancyResolver
from carmkin.kinematics.robot import CarmTable

#: |cos CT| below which the pose is at the gimbal (only CW + CO or CO - CW is defined).
GIMBAL_TOL = 1e-7
#: A prismatic value the closed form puts this far (m) outside a limit is put on the limit; further out, the
#: bounded least squares (:func:`bounded_lstsq`) finds the nearest point within the limits.
SNAP_TOL = 1e-9
#: A search candidate whose joints follow up to this fraction of the position tolerance outside their limits
#: is moved onto the nearest solution within them (the rule's QP with the candidate as the preferred posture).
CANDIDATE_SLACK = 1.0
#: After the nonlinear fallback, a joint this close to a limit (m or rad) is put on it where that keeps the
#: residual within the tolerance (least squares' iterates stay strictly inside the bounds).
LIMIT_SNAP = 1e-7
#: Newton steps on the revolute joints after the closed form (see :meth:`AnalyticIk.refine_revolute`).
REFINE_STEPS = 1
#: Evaluations per start of the nonlinear fallback (scipy's dogbox): near a solution it converges in a few.
FALLBACK_STEPS = 20
#: |cos CT| below which the nonlinear fallback also starts from a scan of CW (the closed form's CW/CO split is
#: ill-conditioned there: a rotation error e moves CW by about e / |cos CT|).
NEAR_GIMBAL = np.sin(np.deg2rad(10.0))
#: CW values of that scan (over its range, 1 deg apart).
GIMBAL_SCAN = 21
#: The least squares starts this fraction of each range inside the limits (from a bound, scipy's dogbox can
#: hold a joint there that has to move).
START_MARGIN = 1e-3


@dataclass(frozen=True)
class Tolerance:
    """The ceiling on a solved pose's residual: position (m) and rotation (rad) of FK(q) against the pose
    (``ik_solver.tol_mm`` and ``tol_deg``)."""

    position_m: float
    rotation_rad: float

    @classmethod
    def from_file_units(cls, tol_mm: float, tol_deg: float) -> Tolerance:
        return cls(tol_mm / 1000.0, float(np.deg2rad(tol_deg)))

    def within(self, pos_err_m: np.ndarray, rot_err_rad: np.ndarray) -> np.ndarray:
        return (pos_err_m <= self.position_m) & (rot_err_rad <= self.rotation_rad)


def rotation_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) geodesic angle (rad) between (N, 3, 3) rotations, from the chord ``||A - B||_F = 2 sqrt(2)
    sin(angle / 2)``: exact near 0, unlike arccos of the trace."""
    chord = np.linalg.norm(a - b, axis=(-2, -1)) / (2.0 * np.sqrt(2.0))
    return 2.0 * np.arcsin(np.clip(chord, 0.0, 1.0))


def bounded_lstsq(jac: np.ndarray, target: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(n,) x within [lower, upper] minimising ``||jac x - target||`` (scipy's bounded-variable least squares:
    active bounds hold exactly)."""
    from scipy.optimize import lsq_linear

    return np.clip(lsq_linear(jac, target, bounds=(lower, upper), method="bvls").x, lower, upper)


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
    """Joints (N, nq; SI, NaN where unreachable), per-row status ``ok`` or ``unreachable``, and the residual
    of FK against the pose, ``pos_err_m`` (m) and ``rot_err_rad`` (rad): the solution's where ``ok``, the
    nearest configuration's found within the limits where ``unreachable`` (how far the pose is out of
    reach). The collision check that may turn ``ok`` into ``collides`` is the caller's."""

    q: np.ndarray
    status: np.ndarray
    pos_err_m: np.ndarray
    rot_err_rad: np.ndarray


def search_table(n_candidates: int, seed: int) -> np.ndarray:
    """The seeded (n_candidates, 3) table of uniform points in [0, 1] that :meth:`AnalyticIk.alternatives`
    scales to the free prismatic joints' limits (3 columns: at most 3 free joints, at 9 DoF)."""
    return np.random.default_rng(seed).uniform(0.0, 1.0, (n_candidates, 3))


class AnalyticIk:
    """Closed-form IK of one :class:`CarmTable` with the redundancy rule of ``resolver``: a pose is solved
    where a configuration within the limits reaches it within ``tolerance``."""

    def __init__(self, robot: CarmTable, resolver: RedundancyResolver, tolerance: Tolerance):
        self.robot, self.resolver, self.tolerance = robot, resolver, tolerance
        self.fk = ChainFk(robot)
        self.cw, self.ct, self.co = (robot.codes.index(c) for c in ("CW", "CT", "CO"))
        self.revolute_joints = [self.cw, self.ct, self.co]
        self.prismatic = resolver.prismatic

    def revolute(self, rotation: np.ndarray) -> np.ndarray:
        """(N, 3) CW, CT, CO (rad) within their limits from (N, 3, 3) table-relative rotations: the closed
        form, on the branch whose CW is nearer its range, clipped to the limits (a rotation out of reach then
        shows in the residual)."""
        lo, hi = self.robot.lower, self.robot.upper
        r = rotation
        k = np.hypot(r[:, 0, 0], r[:, 0, 1])
        cw = np.arctan2(-r[:, 1, 2], r[:, 2, 2])  # the branch cos CT > 0
        cw_max = max(abs(lo[self.cw]), abs(hi[self.cw]))
        flipped = np.angle(np.exp(1j * (cw + np.pi)))
        outside = np.abs(cw) - cw_max
        flip = (outside > SNAP_TOL) & (np.abs(flipped) - cw_max < outside)
        cw = np.where(flip, flipped, cw)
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
        return self._clip_revolute(np.column_stack([cw, ct, co]))

    def _clip_revolute(self, angles: np.ndarray) -> np.ndarray:
        rev = self.revolute_joints
        return np.clip(angles, self.robot.lower[rev], self.robot.upper[rev])

    def solve(
        self, translation: np.ndarray, rotation: np.ndarray, time_us: np.ndarray | None = None
    ) -> AnalyticSolutions:
        """Joints for (N, 3) translations (m) and (N, 3, 3) rotations of the end-effector in the table-top
        frame: the closed form, vectorised; where its residual exceeds the tolerance (the gimbal, a pose a
        little outside the reachable set), the nonlinear fallback (:meth:`nearest`) for that row. ``time_us``
        (N,), if given, gets each row's share of the vectorised work plus its own fallback."""
        start = time.perf_counter()
        translation, rotation = np.atleast_2d(translation), np.asarray(rotation).reshape(-1, 3, 3)
        q = np.zeros((len(translation), self.robot.nq))
        q[:, self.revolute_joints] = self.revolute(rotation)
        q = self.refine_revolute(q, rotation)
        q[:, self.revolute_joints] = self._clip_revolute(q[:, self.revolute_joints])
        q = self.with_prismatic(q, translation)
        pos_err, rot_err = self.residual(q, translation, rotation)
        if time_us is not None:
            time_us += (time.perf_counter() - start) * 1e6 / max(len(q), 1)
        for i in np.flatnonzero(~self.tolerance.within(pos_err, rot_err)):
            start = time.perf_counter()
            q[i], pos_err[i], rot_err[i] = self.nearest(q[i], translation[i], rotation[i])
            if time_us is not None:
                time_us[i] += (time.perf_counter() - start) * 1e6
        ok = self.tolerance.within(pos_err, rot_err)
        q[~ok] = np.nan
        return AnalyticSolutions(q, np.where(ok, "ok", "unreachable"), pos_err, rot_err)

    def residual(
        self, q: np.ndarray, translation: np.ndarray, rotation: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(N,) position (m) and rotation (rad) errors of FK(q) against the poses."""
        reached_t, reached_r = self.fk.placements_in_table(q)
        return np.linalg.norm(reached_t - translation, axis=1), rotation_angle(reached_r, rotation)

    def with_prismatic(self, q: np.ndarray, translation: np.ndarray) -> np.ndarray:
        """q (N, nq) with its prismatic joints set for the translations, the revolute joints as given: the
        redundancy rule's QP (7-9 DoF) or the linear solve (5, 6 DoF); where no point within the limits
        reaches the translation, the nearest point within them (:func:`bounded_lstsq`), and at 7-9 DoF the
        rule's solution among those that reach it."""
        q = q.copy()
        q[:, self.prismatic] = 0.0
        base, jac = self.prismatic_jacobians(q)  # t = base + jac x
        target = translation - base
        lo, hi = self.resolver.lower, self.resolver.upper
        if len(self.prismatic) > 3:
            x, feasible = self.resolver.minimise(jac, target)
            out = np.flatnonzero(~feasible)
            if len(out):
                x[out] = [bounded_lstsq(jac[i], target[i], lo, hi) for i in out]
                reached = np.einsum("nij,nj->ni", jac[out], x[out])
                near = out[np.linalg.norm(reached - target[out], axis=1) <= self.tolerance.position_m]
                x_rule, ok = self.resolver.minimise(jac[near], np.einsum("nij,nj->ni", jac[near], x[near]))
                x[near] = np.where(ok[:, None], x_rule, x[near])  # the rule among the points that reach
        else:
            gram = np.einsum("nki,nkj->nij", jac, jac)
            regular = np.abs(np.linalg.det(gram)) > 1e-12
            gram[~regular] = np.eye(len(self.prismatic))
            x = np.linalg.solve(gram, np.einsum("nki,nk->ni", jac, target)[..., None])[..., 0]
            outside = ~regular | np.any((x < lo - SNAP_TOL) | (x > hi + SNAP_TOL), axis=1)
            for i in np.flatnonzero(outside):
                x[i] = bounded_lstsq(jac[i], target[i], lo, hi)
            x = np.clip(x, lo, hi)
        q[:, self.prismatic] = x
        return q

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
        return closest

    def prismatic_jacobians(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For (N, nq) configurations: their (N, 3) translations and the (N, 3, n_prismatic) translation
        Jacobians of the prismatic joints (one vectorised forward pass)."""
        translation, _, axes = self.fk.placements_and_axes(q)
        return translation, axes[:, :, self.prismatic]

    def refine_revolute(self, q: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """q with CW, CT, CO moved by Newton steps on the chain's own rotation towards ``rotation`` (away from
        the gimbal, where the step is singular): the closed form assumes ``Rx Ry Rz`` exactly, the URDF's
        placements hold it to about 1e-11, worth 1e-8 rad near the gimbal; the steps make the joints exact for
        the model."""
        revolute = self.revolute_joints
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
            regular = np.abs(np.linalg.det(jac)) > GIMBAL_TOL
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
        take the lattice {0, 1/2, 1} of their ranges (corners and edges of the polytope, where clinical
        views put their joints), then the rows of ``table`` (n_candidates, >= n_prismatic - 3; uniform in
        [0, 1]) scaled to their limits; a candidate is kept where the three that follow are within theirs
        (to :data:`SNAP_TOL`; up to :data:`CANDIDATE_SLACK` of the position tolerance outside, the nearest
        solution within them: a pose given to 1e-7 moves a vertex of the polytope, where views put their
        joints, that far)."""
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
        points = np.vstack([np.array(list(product((0.0, 0.5, 1.0), repeat=k))), table[:, :k]])
        x_free = lo[free][:, None] + points[None] * (hi[free] - lo[free])[:, None]  # (M, C, k)
        rhs = np.einsum("mij,mj->mi", jac, x0)[:, None] - np.einsum("mij,mcj->mci", jac_free, x_free)
        x_dep = np.linalg.solve(jac_dep[:, None], rhs[..., None])[..., 0]  # (M, C, 3)
        x = np.empty(x_free.shape[:2] + (n,))
        np.put_along_axis(x, np.repeat(free[:, None], x.shape[1], axis=1), x_free, axis=2)
        np.put_along_axis(x, np.repeat(dependent[:, None], x.shape[1], axis=1), x_dep, axis=2)
        within = np.all((x >= lo - SNAP_TOL) & (x <= hi + SNAP_TOL), axis=2)
        slack = CANDIDATE_SLACK * self.tolerance.position_m
        rows, cols = np.nonzero(~within & np.all((x >= lo - slack) & (x <= hi + slack), axis=2))
        if len(rows):  # the nearest solution within the limits: the QP, the candidate its preferred posture
            reach = np.einsum("mij,mj->mi", jac, x0)
            moved, ok = self.resolver.minimise(jac[rows], reach[rows], x[rows, cols])
            x[rows[ok], cols[ok]] = moved[ok]
            within[rows[ok], cols[ok]] = True
        x = np.clip(x, lo, hi)
        goal = None if preferred is None else np.asarray(preferred)[:, None]
        cost = np.where(within, self.resolver.distance(x, goal), np.inf)
        order = np.argsort(cost, axis=1, kind="stable")
        out = []
        for qi, xi, ranked, n_within in zip(q, x, order, within.sum(axis=1)):
            candidates = np.repeat(qi[None], n_within, axis=0)
            candidates[:, self.prismatic] = xi[ranked[:n_within]]
            out.append(candidates)
        return out

    def nearest(
        self, q0: np.ndarray, translation: np.ndarray, rotation: np.ndarray
    ) -> tuple[np.ndarray, float, float]:
        """The configuration within the limits nearest to one pose (q, position error m, rotation error rad).
        Starts: q0 (the closed form's, within the limits) and, near the gimbal, the best points of a scan of
        CW over its range (:meth:`_gimbal_scan`); a start within the tolerance is the answer, else bounded
        nonlinear least squares over every joint (scipy's dogbox, the residual in units of the tolerance,
        started a little inside the limits), joints within :data:`LIMIT_SNAP` of a limit put on it, and the
        prismatic joints set by :meth:`with_prismatic` (the rule at 7-9 DoF)."""
        best = (q0, np.inf, np.inf)
        for start in [q0, *self._gimbal_scan(q0, translation, rotation)]:
            for q in self._from_start(start, translation, rotation):
                errors = self.residual(q[None], translation[None], rotation[None])
                pos_err, rot_err = float(errors[0][0]), float(errors[1][0])
                if self._scaled(pos_err, rot_err) < self._scaled(best[1], best[2]):
                    best = (q, pos_err, rot_err)
                if self.tolerance.within(pos_err, rot_err):
                    return best
        return best

    def _from_start(self, start: np.ndarray, translation: np.ndarray, rotation: np.ndarray):
        """Configurations to try from one start, lazily: the start itself, then the least squares' fit with
        joints near a limit put on it, then the fit as it is (both with :meth:`with_prismatic`)."""
        from scipy.optimize import least_squares

        yield start
        lo, hi = self.robot.lower, self.robot.upper
        fitted = least_squares(
            self._scaled_error,
            np.clip(start, lo + START_MARGIN * (hi - lo), hi - START_MARGIN * (hi - lo)),
            self._scaled_jacobian,
            bounds=(lo, hi),
            method="dogbox",
            max_nfev=FALLBACK_STEPS,
            args=(translation, rotation),
        ).x
        for q in (self._snap(fitted), fitted):
            yield self.with_prismatic(q[None], translation[None])[0]

    def _snap(self, q: np.ndarray) -> np.ndarray:
        lo, hi = self.robot.lower, self.robot.upper
        return np.where(q - lo < LIMIT_SNAP, lo, np.where(hi - q < LIMIT_SNAP, hi, q))

    def _scaled(self, pos_err: float, rot_err: float) -> float:
        return float(np.hypot(pos_err / self.tolerance.position_m, rot_err / self.tolerance.rotation_rad))

    def _gimbal_scan(self, q0: np.ndarray, translation: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """Where |cos CT| < :data:`NEAR_GIMBAL`: the rotation fixes only one angle, CW + CO at CT = 90 deg
        or CO - CW at -90 deg, so CW takes :data:`GIMBAL_SCAN` values over its range, CO follows (within its
        limits), CT is q0's and the prismatic joints are set by :meth:`with_prismatic`, all at once; the
        best three by residual (within the tolerance: CW nearest 0 first, the gimbal rule), (<= 3, nq).
        Elsewhere none."""
        if np.hypot(rotation[0, 0], rotation[0, 1]) >= NEAR_GIMBAL:
            return np.empty((0, self.robot.nq))
        up = rotation[0, 2] > 0
        phi = np.arctan2(rotation[1, 0], rotation[1, 1])
        n_scan = GIMBAL_SCAN if len(self.prismatic) <= 3 else 3  # 7-9 DoF (a QP each): CW at 0 and its limits
        cw = np.linspace(self.robot.lower[self.cw], self.robot.upper[self.cw], n_scan)
        scan = np.repeat(q0[None], n_scan, axis=0)
        scan[:, self.cw] = cw
        scan[:, self.co] = np.angle(np.exp(1j * (phi - cw if up else phi + cw)))
        scan[:, self.revolute_joints] = self._clip_revolute(scan[:, self.revolute_joints])
        scan = self.with_prismatic(scan, np.repeat(translation[None], n_scan, axis=0))
        pos_err, rot_err = self.residual(scan, translation[None], rotation[None])
        within = self.tolerance.within(pos_err, rot_err)
        scaled = np.hypot(pos_err / self.tolerance.position_m, rot_err / self.tolerance.rotation_rad)
        order = np.lexsort((np.where(within, np.abs(cw), scaled), ~within))
        return scan[order[:3]]

    def _scaled_error(self, q: np.ndarray, translation: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """The 6D error of FK(q) (Pinocchio) against the pose: position (m) and the rotation vector
        ``log3(R_target^T R(q))`` (rad), each over its tolerance."""
        placement = self.robot.relative_placement(q)
        return np.concatenate(
            [
                (placement.translation - translation) / self.tolerance.position_m,
                pin.log3(rotation.T @ placement.rotation) / self.tolerance.rotation_rad,
            ]
        )

    def _scaled_jacobian(self, q: np.ndarray, translation: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """(6, nq) derivative of :meth:`_scaled_error`, from the body Jacobian: dt = R v, d log3 = Jlog3 w."""
        placement, body = self.robot.relative_placement_and_jacobian(q)
        return np.vstack(
            [
                placement.rotation @ body[:3] / self.tolerance.position_m,
                pin.Jlog3(rotation.T @ placement.rotation) @ body[3:] / self.tolerance.rotation_rad,
            ]
        )
