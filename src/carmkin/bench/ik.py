"""IK benchmark: the closed form (``analytic``) against cold-start Levenberg-Marquardt (``numeric``), one run,
then the analytic IK on test sets that look like poses users bring (:mod:`carmkin.bench.poses`).

    python -m carmkin.bench.ik                      # 2,000 free poses per DoF, all five DoFs, every set
    python -m carmkin.bench.ik --dofs 9 --poses 500 --views 500 --near 200

Poses are FK of seeded uniform collision-free configurations (rng([seed, dof])), with the
redundancy rule of the project's params.yaml (``robot.ik``; conf/'s defaults if absent). The
analytic solver runs over all poses at once, as ``carmkin ik`` does over a chunk; a pose's time is
its share of the vectorised closed form plus its own collision checks (and search, where the rule's
solution collides): p50, p99 and mean, and the closed form alone. Numeric solves one pose at a time
(per-pose times, p50 and p99). Success: within 0.01 mm and 0.01 deg, within
the limits, collision-free. Prints one JSON line per DoF.

The sets (one JSON line each, ``"set"`` naming it; success re-checked independently by
:func:`carmkin.bench.poses.assess`): ``views`` (standard views, a seeded subset of ``--views``
configurations of the product, collision-free ones kept) with noise 0, 1e-9, 1e-7 and 1e-5 (m and rad);
``near_table`` (``--near`` configurations 0.1-20 mm from the table, 7-9 DoF) and ``gimbal`` (``--gimbal``
configurations within 5 deg of CT = +-90 deg, 5 DoF), both with noise 1e-8.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd

from carmkin.bench.poses import assess, near_gimbal, near_table, perturbed_poses, standard_views
from carmkin.choices import DOF_CONFIGURATIONS, POSE_COMPONENTS, check_dof
from carmkin.config import compose, load_params
from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.ik import AnalyticSolver, NumericIk
from carmkin.kinematics.robot import CarmTable, rotation_matrices
from carmkin.settings import Params, ik_rule
from carmkin.settings import solver as solver_settings


def free_poses(robot: CarmTable, n: int, seed: int) -> np.ndarray:
    """(n, 6) poses of seeded uniform configurations that do not collide."""
    checker, rng, found = CollisionChecker(robot), np.random.default_rng([seed, robot.dof]), []
    while sum(map(len, found)) < n:
        q = robot.sample_uniform(rng, 2 * n)
        found.append(q[~checker.check(q).collides])
    return robot.fk(np.vstack(found)[:n]).as_components()


def bench(dof: int, n: int, numeric_n: int, seed: int, params: Params) -> dict:
    robot = CarmTable(dof)
    poses = free_poses(robot, n, seed)
    analytic = AnalyticSolver(robot, ik_rule(params), None, solver_settings(params))
    analytic.solve(poses[:10])  # warm-up
    start = time.perf_counter()  # the closed form alone, rotations from the pose columns included
    closed = analytic.ik.solve(
        poses[:, :3], rotation_matrices(pd.DataFrame(poses, columns=list(POSE_COMPONENTS)))
    )
    closed_us = (time.perf_counter() - start) * 1e6 / n
    solved = analytic.solve(poses)
    numeric = NumericIk(robot, analytic.settings, analytic.checker).solve(poses[:numeric_n])
    p50 = float(np.median(numeric.time_us))
    return {
        "dof": dof,
        "poses": n,
        "analytic_p50_us": float(np.median(solved.time_us)),
        "analytic_p99_us": float(np.percentile(solved.time_us, 99)),
        "analytic_mean_us": float(solved.time_us.mean()),
        "analytic_closed_form_us_per_pose": closed_us,
        "analytic_success": float(solved.success.mean()),
        "analytic_status": {s: int((solved.status == s).sum()) for s in ("ok", "collides", "unreachable")},
        "analytic_max_pos_err_mm": float(np.nanmax(solved.pos_err_mm)),
        "numeric_poses": numeric_n,
        "numeric_p50_us": p50,
        "numeric_p99_us": float(np.percentile(numeric.time_us, 99)),
        "numeric_success": float(numeric.success.mean()),
        "speedup_vs_numeric_p50": p50 / float(np.median(solved.time_us)),
        "closed_form_ok": int((closed.status == "ok").sum()),
    }


VIEW_NOISE = (0.0, 1e-9, 1e-7, 1e-5)
#: Noise (m and rad) on the poses of the near-table and gimbal sets: like an exported or independent pose.
SET_NOISE = 1e-8


def bench_sets(dof: int, views: int, near: int, gimbal: int, seed: int, params: Params) -> list[dict]:
    """One row per test set (and noise level) of one DoF: :func:`carmkin.bench.poses.assess`'s figures."""
    robot = CarmTable(dof)  # zyx, as the uniform poses above
    solver = AnalyticSolver(robot, ik_rule(params), None, solver_settings(params))
    rows = []
    source = standard_views(robot, views, seed)
    for noise in VIEW_NOISE:
        poses = perturbed_poses(robot, source, noise, seed)
        rows.append({"dof": dof, "set": "views", "noise": noise, **assess(solver, source, poses)})
    if dof >= 7 and near:
        source = near_table(robot, near, seed)[0]
        poses = perturbed_poses(robot, source, SET_NOISE, seed)
        rows.append({"dof": dof, "set": "near_table", "noise": SET_NOISE, **assess(solver, source, poses)})
    if dof == 5 and gimbal:
        source = near_gimbal(robot, gimbal, seed)
        poses = perturbed_poses(robot, source, SET_NOISE, seed)
        rows.append({"dof": dof, "set": "gimbal", "noise": SET_NOISE, **assess(solver, source, poses)})
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--dofs", default=",".join(map(str, DOF_CONFIGURATIONS)), help="e.g. 5,9")
    parser.add_argument("--poses", type=int, default=2000, help="free poses per DoF (analytic)")
    parser.add_argument("--numeric-poses", type=int, default=500, help="of those, solved by numeric too")
    parser.add_argument("--views", type=int, default=3000, help="standard views checked per DoF (0: no sets)")
    parser.add_argument("--near", type=int, default=1000, help="near-table configurations per DoF (7-9)")
    parser.add_argument("--gimbal", type=int, default=1000, help="near-gimbal configurations (5 DoF)")
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--params", type=Path, default=Path("params.yaml"))
    args = parser.parse_args(argv)
    params = Params(load_params(args.params) if args.params.is_file() else compose([]))
    for dof in [check_dof(d) for d in args.dofs.split(",")]:
        print(
            json.dumps(bench(dof, args.poses, min(args.numeric_poses, args.poses), args.seed, params)),
            flush=True,
        )
        if args.views:
            for row in bench_sets(dof, args.views, args.near, args.gimbal, args.seed, params):
                print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
