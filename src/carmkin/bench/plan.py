"""Planning benchmark (9 DoF by default): time per segment, separately for segments whose direct motion is
certified free and for those that need a detour, and the throughput of the certified motion check.

    python -m carmkin.bench.plan                       # 300 segments between free configurations, 9 DoF
    python -m carmkin.bench.plan --dofs 7,9 --segments 100

Segments join pairs of seeded uniform collision-free configurations (rng([seed, dof]); at least
``planning.near_margin_mm`` from the table), with the project's params.yaml (conf/'s defaults if absent).
A direct segment's time is its certified check plus its time parametrisation in ``planning.profile``; a
detour's is the check, OMPL's RRT-Connect, shortcutting and the parametrisation. Success among detours:
planned within ``planning.planning_time_s``. Checks per second: pair distance queries (coal) per second of
the certified check, and whole motion checks per second. Prints one JSON line per DoF.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from carmkin.choices import check_dof
from carmkin.config import user_params
from carmkin.kinematics.ik import AnalyticSolver
from carmkin.kinematics.robot import CarmTable
from carmkin.planning.planner import TourPlanner, joint_limits
from carmkin.planning.settings import planning
from carmkin.planning.timing import time_edge
from carmkin.settings import Params, ik_rule, solver


def free_configurations(planner: TourPlanner, n: int, seed: int, dof: int) -> np.ndarray:
    """(n, nq) seeded uniform configurations at least the near margin from the table."""
    robot, margin = planner.robot, planner.connector.margin_m
    rng, kept = np.random.default_rng([seed, dof]), []
    while len(kept) < n:
        for q in robot.sample_uniform(rng, 4 * n):
            if len(kept) < n and planner.motion.clearance(q) >= margin:
                kept.append(q)
    return np.array(kept)


def percentiles(values: list[float]) -> dict[str, float]:
    if not values:
        return {"n": 0}
    return {
        "n": len(values),
        "p50_ms": float(np.percentile(values, 50)),
        "p99_ms": float(np.percentile(values, 99)),
    }


def bench(dof: int, segments: int, seed: int, params: Params) -> dict:
    settings = planning(params)
    robot = CarmTable(dof)
    planner = TourPlanner(AnalyticSolver(robot, ik_rule(params), None, solver(params)), settings)
    limits = joint_limits(robot, settings)
    q = free_configurations(planner, 2 * segments, seed, dof)
    times: dict[str, list[float]] = {"direct": [], "planned": [], "failed": []}
    checks, check_s, queries = 0, 0.0, 0
    for qa, qb in zip(q[0::2], q[1::2]):
        start = time.perf_counter()
        status, vertices, _, _, _ = planner.connector.connect(qa, qb)
        for a, b in zip(vertices[:-1], vertices[1:]):
            time_edge(a, b, limits, settings.profile)
        times[status].append((time.perf_counter() - start) * 1000.0)
        start = time.perf_counter()
        queries -= planner.motion.queries
        planner.motion.check(qa, qb, planner.connector.floor(qa, qb))
        queries += planner.motion.queries
        check_s += time.perf_counter() - start
        checks += 1
    detours = len(times["planned"]) + len(times["failed"])
    return {
        "dof": dof,
        "segments": segments,
        "profile": settings.profile,
        "direct": percentiles(times["direct"]),
        "planned": percentiles(times["planned"]),
        "failed": len(times["failed"]),
        "detour_success": len(times["planned"]) / detours if detours else float("nan"),
        "motion_checks_per_s": checks / check_s,
        "distance_queries_per_s_in_checks": queries / check_s,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--dofs", default="9", help="e.g. 7,9")
    parser.add_argument("--segments", type=int, default=300, help="segments per DoF")
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--params", type=Path, default=Path("params.yaml"))
    args = parser.parse_args(argv)
    params = Params(user_params(args.params)[0])
    for dof in [check_dof(d) for d in args.dofs.split(",")]:
        print(json.dumps(bench(dof, args.segments, args.seed, params)), flush=True)


if __name__ == "__main__":
    main()
