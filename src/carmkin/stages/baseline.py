"""Stage ``baseline``: analytic, ml, numeric and hybrid IK side by side on test poses; analytic against
learned FK."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass

import mlflow
import numpy as np
import pandas as pd

from carmkin import settings
from carmkin.choices import POSE_COMPONENTS
from carmkin.data.samples import learning_data, learning_frames, subsample
from carmkin.files import write_csv, write_json
from carmkin.kinematics.ik import AnalyticSolver, IkSolutions, NumericIk
from carmkin.kinematics.robot import CarmTable
from carmkin.learning.models import load_model
from carmkin.paths import PATHS
from carmkin.tracking.runs import stage_run


@dataclass(frozen=True)
class BaselineStage:
    tracking: settings.TrackingSettings
    baseline: settings.BaselineSettings
    solver: settings.SolverSettings
    rule: settings.IkRule
    seed: int


def configure(params: settings.Params, dof: int) -> BaselineStage:
    return BaselineStage(
        settings.tracking(params),
        settings.baseline(params),
        settings.solver(params),
        settings.ik_rule(params),
        settings.seed(params),
    )


def best_family(direction: str, dof: int) -> str:
    """The family registered as best for (direction, DoF) by the ``results`` stage."""
    registered = json.loads(PATHS.registry_summary.read_text())["registered"]
    return registered[f"carmkin-{direction}-{dof}dof"]["family"]


def _percentiles(values: np.ndarray, name: str) -> dict[str, float]:
    return {f"{name}_p50": float(np.percentile(values, 50)), f"{name}_p99": float(np.percentile(values, 99))}


def method_row(dof: int, method: str, family: str, s: IkSolutions) -> dict:
    """One row of the baseline table: success, flags, errors, time and iterations of one method."""
    return {
        "dof": dof,
        "method": method,
        "model_family": family if method in ("ml", "hybrid") else "",
        "n": len(s.q),
        "success": float(s.success.mean()),
        "converged": float(s.converged.mean()),
        "collides": float(s.collides.mean()),
        "within_limits": float(s.within_limits.mean()),
        "position_median_mm": float(np.nanmedian(s.pos_err_mm))
        if np.isfinite(s.pos_err_mm).any()
        else np.nan,
        "rotation_median_deg": float(np.nanmedian(s.rot_err_deg))
        if np.isfinite(s.rot_err_deg).any()
        else np.nan,
        **_percentiles(s.time_us, "time_us"),
        "iterations_mean": float(s.iterations.mean()),
        "iterations_p99": float(np.percentile(s.iterations, 99)),
    }


def fk_latency(robot: CarmTable, samples: pd.DataFrame, n: int, seed: int) -> dict[str, dict[str, float]]:
    """Analytic (Pinocchio) FK: single-configuration latency p50/p99 in us and batch throughput."""
    free = samples[samples["label"] == "free"]
    rows = np.random.default_rng(seed).choice(len(free), min(n, len(free)), replace=False)
    q = robot.to_si(free.iloc[rows][list(robot.codes)].to_numpy())
    latencies = []
    for qi in q:
        start = time.perf_counter()
        robot.relative_placement(qi)
        latencies.append((time.perf_counter() - start) * 1e6)
    start = time.perf_counter()
    robot.fk(q)
    return {
        "analytic": {
            "latency_p50_us": float(np.percentile(latencies, 50)),
            "latency_p99_us": float(np.percentile(latencies, 99)),
            "throughput_per_s": len(q) / (time.perf_counter() - start),
        }
    }


def learned_fk(dof: int) -> dict[str, dict[str, float]]:
    """Latency, throughput and test MAE of every learned FK family, from the evaluate stage's table."""
    learned = pd.read_csv(PATHS.table("results", dof))
    learned = learned[(learned["direction"] == "fk") & (learned["split"] == "test")]
    out = {}
    for family, part in learned.groupby("family"):
        values = part.set_index(["component", "metric"])["value"]
        out[f"learned.{family}"] = {
            "latency_p50_us": float(values[("runtime", "latency_p50_ms")] * 1000),
            "latency_p99_us": float(values[("runtime", "latency_p99_ms")] * 1000),
            "throughput_per_s": float(values[("runtime", "throughput_per_s")]),
            "mae_overall": float(values[("overall", "mae")]),
        }
    return out


def run(stage: BaselineStage, dof: int) -> pd.DataFrame:
    seed = stage.seed
    samples, index = learning_data(PATHS, dof)
    poses_in, _ = subsample(learning_frames(samples, index, "ik", "test"), stage.baseline.max_poses, seed)
    family = best_family("ik", dof)
    model = load_model(PATHS.model(dof, "ik", family))
    robot = model.task.robot
    solver = NumericIk(robot, stage.solver)
    poses = poses_in[list(POSE_COMPONENTS)].to_numpy()
    with stage_run(stage.tracking, "baseline", dof):
        start = time.perf_counter()
        predicted = model.predict(poses_in)
        ml_us = np.full(len(poses), (time.perf_counter() - start) * 1e6 / len(poses))
        q_ml = robot.to_si(predicted[list(robot.codes)].to_numpy())
        solutions = {
            "analytic": AnalyticSolver(robot, stage.rule, solver.checker, stage.solver).solve(poses),
            "ml": solver.assess(poses, q_ml, ml_us),
            "numeric": solver.solve(poses),
            "hybrid": solver.solve(poses, q_ml, seed_time_us=ml_us),
        }
        rows = [method_row(dof, method, family, s) for method, s in solutions.items()]
        table = pd.DataFrame(rows)
        write_csv(PATHS.table("baseline", dof), table)
        fk = {**fk_latency(robot, samples, stage.baseline.fk_latency_samples, seed), **learned_fk(dof)}
        summary = {
            "dof": dof,
            "ik": {r["method"]: {k: v for k, v in r.items() if k not in ("dof", "method")} for r in rows},
            "fk": fk,
            "hybrid_speedup_p50": float(
                np.median(solutions["numeric"].time_us) / np.median(solutions["hybrid"].time_us)
            ),
            "analytic_speedup_p50": float(
                np.median(solutions["numeric"].time_us) / np.median(solutions["analytic"].time_us)
            ),
        }
        write_json(PATHS.metrics("baseline", dof), summary)
        for r in rows:
            mlflow.log_metrics({f"{r['method']}.{k}": float(v) for k, v in r.items() if isinstance(v, float)})
        mlflow.log_artifact(str(PATHS.table("baseline", dof)))
    return table
