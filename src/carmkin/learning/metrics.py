"""Metrics in physical units: mm for translations and prismatic joints, degrees (wrapped) for angles.

Per component: MAE, MSE, RMSE and R2 of the error. ``overall`` is the uniform average of the
per-component values, as scikit-learn's multi-output scores (mm and degrees mixed, as in the
paper). Extras:

- FK ``rotation_geodesic``: the angle of R_pred^T R_true from the three predicted angles
  (mean, median, p95 in degrees);
- IK ``task_position`` / ``task_rotation``: FK of the predicted joints (clipped to the
  limits) against the requested pose (mean, median, p95); ``task`` ``within_1mm_1deg``
  (share of poses reached within both) and ``within_limits`` (share of raw predictions
  inside every joint's range);
- ``runtime``: fit time (sum over components), single-sample latency p50/p99 and batch
  throughput.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from carmkin.kinematics.robot import CarmTable, rotation_matrices
from carmkin.learning.encoding import Task

RESULT_COLUMNS = ["profile", "dof", "direction", "family", "component", "split", "metric", "value"]
BASIC_METRICS = ("mae", "mse", "rmse", "r2")


def error_metrics(error: np.ndarray, true: np.ndarray) -> dict[str, float]:
    """MAE, MSE, RMSE and R2 of signed errors against the true values (same units)."""
    mse = float(np.mean(error**2))
    variance = float(np.var(true))
    return {
        "mae": float(np.mean(np.abs(error))),
        "mse": mse,
        "rmse": float(np.sqrt(mse)),
        "r2": 1.0 - mse / variance if variance > 0 else float("nan"),
    }


def geodesic_deg(r_pred: np.ndarray, r_true: np.ndarray) -> np.ndarray:
    """(N,) rotation angle between predicted and true rotations, degrees."""
    relative = np.einsum("nji,njk->nik", r_pred, r_true)
    return np.rad2deg(Rotation.from_matrix(relative).magnitude())


def spread(values: np.ndarray, unit: str) -> dict[str, float]:
    return {
        f"mean_{unit}": float(np.mean(values)),
        f"median_{unit}": float(np.median(values)),
        f"p95_{unit}": float(np.percentile(values, 95)),
        f"max_{unit}": float(np.max(values)),
    }


def task_space(robot: CarmTable, joints: pd.DataFrame, poses: pd.DataFrame) -> dict[str, dict[str, float]]:
    """Task-space errors of predicted IK joints (file units) against the requested poses."""
    raw = robot.to_si(joints[list(robot.codes)].to_numpy())
    within = robot.within_limits(raw)
    reached = robot.fk(np.clip(raw, robot.lower, robot.upper))
    position_mm = np.linalg.norm(reached.translation - poses[["tx", "ty", "tz"]].to_numpy(), axis=1) * 1000.0
    rotation_deg = geodesic_deg(reached.rotation, rotation_matrices(poses, robot.pose_convention))
    return {
        "task_position": spread(position_mm, "mm"),
        "task_rotation": spread(rotation_deg, "deg"),
        "task": {
            "within_1mm_1deg": float(np.mean((position_mm < 1.0) & (rotation_deg < 1.0))),
            "within_limits": float(np.mean(within)),
        },
    }


def evaluate_split(
    task: Task,
    predict_outputs: Callable[[pd.DataFrame], pd.DataFrame],
    inputs: pd.DataFrame,
    outputs: pd.DataFrame,
) -> dict[str, dict[str, float]]:
    """All metrics of one split: component -> metric -> value."""
    predicted = predict_outputs(inputs)
    results: dict[str, dict[str, float]] = {}
    for component in task.components:
        true = outputs[component.name].to_numpy(dtype=float)
        error = task.error(component, predicted[component.name].to_numpy(), true)
        scale = 1.0 if component.is_angle else 1000.0
        results[component.name] = error_metrics(error, true * scale)
    results["overall"] = {
        m: float(np.mean([results[c.name][m] for c in task.components])) for m in BASIC_METRICS
    }
    if task.direction == "fk":
        results["rotation_geodesic"] = spread(
            geodesic_deg(
                rotation_matrices(predicted, task.robot.pose_convention),
                rotation_matrices(outputs, task.robot.pose_convention),
            ),
            "deg",
        )
    else:
        results.update(task_space(task.robot, predicted, inputs))
    return results


def runtime(
    predict_outputs: Callable[[pd.DataFrame], pd.DataFrame], inputs: pd.DataFrame, fit_s: float, n_single: int
) -> dict[str, float]:
    """Fit time, single-sample latency (p50, p99 in ms) and batch throughput (samples/s)."""
    latencies = []
    for i in range(min(n_single, len(inputs))):
        row = inputs.iloc[i : i + 1]
        start = time.perf_counter()
        predict_outputs(row)
        latencies.append((time.perf_counter() - start) * 1000.0)
    start = time.perf_counter()
    predict_outputs(inputs)
    batch_s = time.perf_counter() - start
    return {
        "fit_s": fit_s,
        "latency_p50_ms": float(np.percentile(latencies, 50)),
        "latency_p99_ms": float(np.percentile(latencies, 99)),
        "throughput_per_s": len(inputs) / batch_s,
    }


def tidy(rows: dict[str, dict[str, dict[str, float]]], **keys: object) -> pd.DataFrame:
    """split -> component -> metric -> value, as rows of RESULT_COLUMNS."""
    records = [
        {**keys, "component": component, "split": split, "metric": metric, "value": value}
        for split, components in rows.items()
        for component, metrics in components.items()
        for metric, value in metrics.items()
    ]
    return pd.DataFrame.from_records(records, columns=RESULT_COLUMNS)
