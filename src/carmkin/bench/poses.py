"""Test sets of poses that look like the ones users bring, not like carmkin's own FK output.

Exported, measured or independently computed poses differ from carmkin's FK by 1e-8 or more; clinical
views put joints exactly on standard angles and on their limits; many views sit millimetres from the
table. Each set is seeded and built from configurations, so the configuration a pose came from is known
(a solution exists within the limits and, for the collision-free sets, free of the table):

- :func:`standard_views`: CT in {-90, 0, 90, 180, 270} deg, CO in {-90, -45, 0, 45, 90}, CW in {-10, 0,
  10}, every prismatic joint at its lower limit, mid-range or upper limit (the full product, or a seeded
  subset of it), collision-free ones kept;
- :func:`near_table`: uniform configurations whose clearance is within a band (default 0.1-20 mm);
- :func:`near_gimbal`: uniform configurations with CT within a few degrees of +-90 deg (the gimbal);

and :func:`perturbed_poses` turns configurations into pose rows (tx ty tz m, rx ry rz deg in the robot's
convention) with Gaussian noise of a given size on each translation (m) and each axis of a rotation
vector (rad) applied to the exact rotation. :func:`assess` solves them and re-checks every answer
independently (Pinocchio's FK against the pose, the limits exactly, a fresh collision checker).
"""

from __future__ import annotations

from itertools import product

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from carmkin.choices import POSE_COMPONENTS
from carmkin.kinematics.analytic import rotation_angle
from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.ik import AnalyticSolver
from carmkin.kinematics.robot import CarmTable, euler_deg, rotation_matrices

STANDARD_CT_DEG = (-90.0, 0.0, 90.0, 180.0, 270.0)
STANDARD_CO_DEG = (-90.0, -45.0, 0.0, 45.0, 90.0)
STANDARD_CW_DEG = (-10.0, 0.0, 10.0)


def standard_views(
    robot: CarmTable, max_configurations: int | None = None, seed: int = 0, min_clearance_mm: float = 0.1
) -> np.ndarray:
    """(M, nq) standard views (SI) at least ``min_clearance_mm`` from the table: the product of the standard
    angles and, per prismatic joint, {lower, middle, upper}; at most ``max_configurations`` of the product (a
    seeded subset) are checked."""
    values = []
    for joint in robot.joints:
        if joint.code == "CT":
            values.append(np.deg2rad(STANDARD_CT_DEG))
        elif joint.code == "CO":
            values.append(np.deg2rad(STANDARD_CO_DEG))
        elif joint.code == "CW":
            values.append(np.deg2rad(STANDARD_CW_DEG))
        else:
            values.append(np.array([joint.lower, (joint.lower + joint.upper) / 2.0, joint.upper]))
    q = np.array(list(product(*values)))
    if max_configurations is not None and len(q) > max_configurations:
        rows = np.random.default_rng([seed, robot.dof]).choice(len(q), max_configurations, replace=False)
        q = q[np.sort(rows)]
    report = CollisionChecker(robot).check(q)
    return q[~report.collides & (report.clearance_m * 1000.0 >= min_clearance_mm)]


def near_table(
    robot: CarmTable, n: int, seed: int, band_mm: tuple[float, float] = (0.1, 20.0)
) -> tuple[np.ndarray, np.ndarray]:
    """(n, nq) seeded uniform configurations (SI) whose clearance lies in ``band_mm``, and their clearances
    (mm)."""
    checker, rng = CollisionChecker(robot), np.random.default_rng([seed, robot.dof])
    found, clearances = [], []
    while sum(map(len, found)) < n:
        q = robot.sample_uniform(rng, 20 * n)
        report = checker.check(q)
        mm = report.clearance_m * 1000.0
        keep = ~report.collides & (mm >= band_mm[0]) & (mm <= band_mm[1])
        found.append(q[keep])
        clearances.append(mm[keep])
    return np.vstack(found)[:n], np.concatenate(clearances)[:n]


def near_gimbal(robot: CarmTable, n: int, seed: int, within_deg: float = 5.0) -> np.ndarray:
    """(n, nq) seeded uniform collision-free configurations (SI) with CT within ``within_deg`` of +90 or
    -90 deg."""
    checker, rng = CollisionChecker(robot), np.random.default_rng([seed, robot.dof])
    ct = robot.codes.index("CT")
    found = []
    while sum(map(len, found)) < n:
        q = robot.sample_uniform(rng, 2 * n)
        side = np.where(rng.uniform(size=len(q)) < 0.5, -90.0, 90.0)
        q[:, ct] = np.deg2rad(side + rng.uniform(-within_deg, within_deg, len(q)))
        found.append(q[~checker.check(q).collides])
    return np.vstack(found)[:n]


def perturbed_poses(robot: CarmTable, q: np.ndarray, noise: float, seed: int) -> np.ndarray:
    """(M, 6) pose rows of configurations q (SI) with Gaussian noise of standard deviation ``noise`` on each
    translation (m) and each component of a rotation vector (rad) that multiplies the exact rotation."""
    pose = robot.fk(q)
    rng = np.random.default_rng(seed)
    translation = pose.translation + rng.normal(0.0, noise, pose.translation.shape)
    rotation = pose.rotation @ Rotation.from_rotvec(rng.normal(0.0, noise, (len(q), 3))).as_matrix()
    return np.hstack([translation, euler_deg(rotation, robot.pose_convention)])


def _errors(robot: CarmTable, q: np.ndarray, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N,) position (mm) and rotation (deg) errors of Pinocchio's FK of q against the pose rows."""
    reached = robot.fk(np.nan_to_num(q))
    wanted = rotation_matrices(pd.DataFrame(poses, columns=list(POSE_COMPONENTS)), robot.pose_convention)
    rot = np.rad2deg(rotation_angle(reached.rotation, wanted))
    return np.linalg.norm(reached.translation - poses[:, :3], axis=1) * 1000.0, rot


def assess(solver: AnalyticSolver, source: np.ndarray, poses: np.ndarray) -> dict:
    """Solve ``poses`` (made from the configurations ``source``) and re-check each answer: ``solved`` where
    the status is ``ok``, FK (Pinocchio) is within the solver's tolerance of the pose, every joint within its
    limits and a fresh collision checker finds no contact; ``refused_reachable`` where the status is
    ``unreachable`` although the source configuration reaches the pose within the tolerance; ``distance``
    where an ``unreachable`` row reports no finite distance. Counts, shares and time per pose (p50, p99)."""
    robot, settings = solver.robot, solver.settings
    out = solver.solve(poses)
    pos, rot = _errors(robot, out.q, poses)
    ok = out.status == "ok"
    free = np.zeros(len(poses), dtype=bool)
    free[ok] = ~CollisionChecker(robot).check(out.q[ok]).collides
    solved = (
        ok & (pos <= settings.tol_mm) & (rot <= settings.tol_deg) & robot.within_limits(out.q, tol=0.0) & free
    )
    source_pos, source_rot = _errors(robot, source, poses)
    unreachable = out.status == "unreachable"
    reachable = (source_pos <= settings.tol_mm) & (source_rot <= settings.tol_deg)
    no_distance = unreachable & ~(np.isfinite(out.pos_err_mm) & np.isfinite(out.rot_err_deg))
    distance = float(np.median(out.pos_err_mm[unreachable])) if unreachable.any() else None
    return {
        "poses": len(poses),
        "solved": int(solved.sum()),
        "solved_share": float(solved.mean()) if len(poses) else float("nan"),
        "status": {status: int((out.status == status).sum()) for status in ("ok", "collides", "unreachable")},
        "refused_reachable": int((unreachable & reachable).sum()),
        "unreachable_without_distance": int(no_distance.sum()),
        "unreachable_distance_mm_p50": distance,
        "time_us_p50": float(np.median(out.time_us)),
        "time_us_p99": float(np.percentile(out.time_us, 99)),
    }
