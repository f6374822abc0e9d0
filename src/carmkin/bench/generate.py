"""Benchmark of dataset generation: throughput of each step and the wall time of whole datasets.

    python -m carmkin.bench.generate                  # paper profile: all five datasets
    python -m carmkin.bench.generate --profile smoke  # seconds

Prints FK, collision (contact test and clearance) and IK-labelling throughput on
9-DoF configurations, then generates every dataset of the profile in memory (nothing
is written) exactly as the `generate` stage does, and prints the wall time.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np

from carmkin import settings
from carmkin.config import compose, validate
from carmkin.data.generation import Labeller, generate


def _rate(n: int, fn) -> float:
    start = time.perf_counter()
    fn()
    return n / (time.perf_counter() - start)


def step_rates(generation: settings.GenerationSettings, n: int, seed: int = 0) -> dict[str, float]:
    """Samples per second of FK, contact test, clearance and IK labelling (closed form, label check and
    search where the rule's solution is not free; one process, the DoF of ``generation``)."""
    labeller = Labeller(generation)
    robot, checker = labeller.robot, labeller.checker
    q = robot.sample_uniform(np.random.default_rng(seed), n)
    free = q[~np.array([checker.collides(qi) for qi in q])]
    labelled = free[labeller.label(free)[0] == "free"]  # generation labels the samples with clearance only
    return {
        "fk": _rate(n, lambda: robot.fk(q)),
        "collision test": _rate(n, lambda: [checker.collides(qi) for qi in q]),
        "clearance (free samples)": _rate(len(free), lambda: [checker.closest_pair(qi) for qi in free]),
        "IK labelling (free samples)": _rate(len(labelled), lambda: labeller.ik_labels(labelled)),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--profile", default="paper", help="profile of conf/profile to time (default: paper)")
    parser.add_argument("--steps", type=int, default=20000, help="configurations for the per-step rates")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: generate.workers)")
    args = parser.parse_args(argv)
    params = settings.Params(compose([f"profile={args.profile}"]))
    print(f"machine: {os.cpu_count()} CPUs; profile {args.profile}")
    for step, rate in step_rates(settings.generation(params, 9), args.steps).items():
        print(f"  {step:<30} {rate:>12,.0f} samples/s  ({1e6 / rate:7.1f} us each, one process)")
    total_start = time.perf_counter()
    validate(params.raw)
    for dof in settings.dofs(params):
        generation = settings.generation(params, dof)
        if args.workers:
            generation = dataclasses.replace(generation, workers=args.workers)
        result = generate(generation)
        n = len(result.frame)
        print(
            f"  {dof}-DoF: {generation.n_free:>7,} free of {n:>7,} drawn in {result.duration_s:6.1f} s "
            f"({n / result.duration_s:,.0f} samples/s, {generation.workers} workers)"
        )
    print(f"all datasets of profile {args.profile}: {time.perf_counter() - total_start:.1f} s wall time")


if __name__ == "__main__":
    main()
