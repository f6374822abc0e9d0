"""Stage ``baseline``: analytic, ml, numeric and hybrid IK side by side on test poses and on poses next to
the table; every IK family as ml and as hybrid seed (the seed chosen per DoF); learned IK against the
analytic solution in joint space; analytic against learned FK."""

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
from carmkin.learning import settings as learning
from carmkin.learning.models import load_model, trained_families
from carmkin.paths import PATHS
from carmkin.reporting import plots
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
        learning.seed(params),
    )


def best_family(direction: str, dof: int) -> str:
    """The family registered as best for (direction, DoF) by the ``results`` stage."""
    registered = json.loads(PATHS.registry_summary.read_text())["registered"]
    return registered[f"carmkin-{direction}-{dof}dof"]["family"]


def _percentiles(values: np.ndarray, name: str) -> dict[str, float]:
    return {f"{name}_p50": float(np.percentile(values, 50)), f"{name}_p99": float(np.percentile(values, 99))}


def method_row(dof: int, poses: str, method: str, family: str, s: IkSolutions) -> dict:
    """One row of the baseline table: success, flags, errors, time and iterations of one method on one
    pose set (``test``: the test split's poses; ``near``: poses of near samples, next to the table)."""
    return {
        "dof": dof,
        "poses": poses,
        "method": method,
        "model_family": family,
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


def near_poses(samples: pd.DataFrame, n: int, seed: int) -> np.ndarray:
    """Poses of at most ``n`` ``near`` samples (collision-free, within the near margin of the table)."""
    near = samples[samples["label"] == "near"]
    rows = np.sort(np.random.default_rng(seed).choice(len(near), min(n, len(near)), replace=False))
    return near.iloc[rows][list(POSE_COMPONENTS)].to_numpy()


def choose_seed(rows: list[dict], min_success: float) -> str:
    """The hybrid seed family: the fastest (p50) of those solving ``min_success`` of the test poses
    (``baseline.hybrid_min_success``), else the most successful (then the fastest)."""
    passing = [r for r in rows if r["success"] >= min_success]
    if passing:
        return min(passing, key=lambda r: r["time_us_p50"])["model_family"]
    return min(rows, key=lambda r: (-r["success"], r["time_us_p50"]))["model_family"]


def joint_errors(robot: CarmTable, family: str, q_ml: np.ndarray, analytic: IkSolutions) -> list[dict]:
    """Learned IK against the analytic solution in joint space: MAE per joint (m, deg) on the test poses
    the analytic method solved."""
    ok = analytic.success
    diff = np.abs(robot.from_si(q_ml[ok]) - robot.from_si(analytic.q[ok]))
    return [
        {"model_family": family, "joint": code, "unit": robot.joints[i].unit, "mae": float(diff[:, i].mean())}
        for i, code in enumerate(robot.codes)
    ]


def learned_rows(robot, models: dict, poses_in: pd.DataFrame, solver: NumericIk, analytic) -> tuple:
    """Per family: the ML prediction as a solution (``ml``) and as the numeric solver's seed (``hybrid``) on
    the test poses, and its joint errors against the analytic solutions: (ml rows, hybrid rows, errors)."""
    poses = poses_in[list(POSE_COMPONENTS)].to_numpy()
    ml, hybrid, errors = [], [], []
    for family, model in models.items():
        start = time.perf_counter()
        predicted = model.predict(poses_in)
        seed_us = np.full(len(poses), (time.perf_counter() - start) * 1e6 / len(poses))
        joints = robot.to_si(predicted[list(robot.codes)].to_numpy())
        ml.append(method_row(robot.dof, "test", "ml", family, solver.assess(poses, joints, seed_us)))
        solved = solver.solve(poses, joints, seed_time_us=seed_us)
        hybrid.append(
            method_row(robot.dof, "test", "hybrid", family, solved) | {"seed_us": float(seed_us[0])}
        )
        errors += joint_errors(robot, family, joints, analytic)
    return ml, hybrid, errors


def summary_of(
    dof: int,
    rows: list[dict],
    seed_rows: list[dict],
    errors: list[dict],
    best: str,
    fk: dict,
    min_success: float,
) -> dict:
    """``reports/metrics/baseline/dof<N>.json``: the headline methods (ML: the registered family; hybrid:
    the chosen seed family), the near-table poses, every hybrid seed, ML joint errors, FK latencies."""
    hybrid_seed = choose_seed(seed_rows, min_success)
    by_key = {(r["poses"], r["method"], r["model_family"]): r for r in rows}
    headline = {
        "analytic": by_key[("test", "analytic", "")],
        "ml": by_key[("test", "ml", best)],
        "numeric": by_key[("test", "numeric", "")],
        "hybrid": by_key[("test", "hybrid", hybrid_seed)],
    }
    drop = ("dof", "method", "poses")
    numeric_p50 = headline["numeric"]["time_us_p50"]
    return {
        "dof": dof,
        "ik": {m: {k: v for k, v in r.items() if k not in drop} for m, r in headline.items()},
        "near": {
            r["method"]: {k: v for k, v in r.items() if k not in drop} for r in rows if r["poses"] == "near"
        },
        "hybrid_seed": hybrid_seed,
        "hybrid_seeds": {
            r["model_family"]: {k: r[k] for k in ("seed_us", "success", "time_us_p50", "iterations_mean")}
            for r in seed_rows
        },
        "ml_vs_analytic_joint_mae": {
            r["model_family"]: {
                e["joint"]: e["mae"] for e in errors if e["model_family"] == r["model_family"]
            }
            for r in seed_rows
        },
        "fk": fk,
        "hybrid_speedup_p50": numeric_p50 / headline["hybrid"]["time_us_p50"],
        "analytic_speedup_p50": numeric_p50 / headline["analytic"]["time_us_p50"],
    }


def run(stage: BaselineStage, dof: int) -> pd.DataFrame:
    seed = stage.seed
    samples, index = learning_data(PATHS, dof)
    poses_in, _ = subsample(learning_frames(samples, index, "ik", "test"), stage.baseline.max_poses, seed)
    best = best_family("ik", dof)
    families = sorted(trained_families(PATHS.training_summary(dof)))  # in name order
    models = {family: load_model(PATHS.model(dof, "ik", family)) for family in families}
    robot = models[best].task.robot
    solver = NumericIk(robot, stage.solver)
    analytic = AnalyticSolver(robot, stage.rule, solver.checker, stage.solver)
    poses = poses_in[list(POSE_COMPONENTS)].to_numpy()
    near = near_poses(samples, stage.baseline.max_poses, seed)
    with stage_run(stage.tracking, "baseline", dof):
        test = {"analytic": analytic.solve(poses), "numeric": solver.solve(poses)}
        ml, seed_rows, errors = learned_rows(robot, models, poses_in, solver, test["analytic"])
        near_solutions = {"analytic": analytic.solve(near), "numeric": solver.solve(near)}
        rows = [method_row(dof, "test", method, "", s) for method, s in test.items()] + ml + seed_rows
        rows += [method_row(dof, "near", method, "", s) for method, s in near_solutions.items()]
        table = pd.DataFrame(rows)
        write_csv(PATHS.table("baseline", dof), table)
        write_csv(PATHS.baseline_joints(dof), pd.DataFrame(errors))
        plots.success_against_time(
            table, f"{dof}-DoF IK: success against time per solve", PATHS.figure("baseline", dof)
        )
        fk = {**fk_latency(robot, samples, stage.baseline.fk_latency_samples, seed), **learned_fk(dof)}
        summary = summary_of(dof, rows, seed_rows, errors, best, fk, stage.baseline.hybrid_min_success)
        write_json(PATHS.metrics("baseline", dof), summary)
        for name, r in summary["ik"].items():
            mlflow.log_metrics({f"{name}.{k}": float(v) for k, v in r.items() if isinstance(v, float)})
        mlflow.log_param("hybrid_seed", summary["hybrid_seed"])
        for path in (PATHS.table("baseline", dof), PATHS.baseline_joints(dof), PATHS.figure("baseline", dof)):
            mlflow.log_artifact(str(path))
    return table
