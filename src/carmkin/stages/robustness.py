"""Stage ``robustness``: metrics of every model with Gaussian noise on its standardized test features.

Metric names in ``reports/results.csv`` (split ``test``): ``<metric>_noise<sigma>`` is the mean
over the repeats with noise of std ``sigma`` (in training standard deviations) added to every
encoded test feature, ``<metric>_noise<sigma>_std`` its spread; ``<metric>_noise0`` is the same
subsample without noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import mlflow
import numpy as np
import pandas as pd

from carmkin import settings
from carmkin.data.samples import learning_data, learning_frames, subsample
from carmkin.files import write_csv
from carmkin.learning import settings as learning
from carmkin.learning.metrics import evaluate_split, tidy
from carmkin.learning.models import KinematicsModel, load_model, trained_families
from carmkin.paths import PATHS
from carmkin.reporting import plots
from carmkin.tracking.runs import log_table, stage_run

CURVE_METRICS = ("mae", "rmse", "r2")


@dataclass(frozen=True)
class RobustnessStage:
    tracking: settings.TrackingSettings
    robustness: settings.RobustnessSettings
    directions: tuple[str, ...]


def configure(params: settings.Params, dof: int) -> RobustnessStage:
    return RobustnessStage(
        settings.tracking(params),
        settings.robustness(params),
        learning.directions(params),
    )


def noise_metric(metric: str, sigma: float) -> str:
    return f"{metric}_noise{sigma:g}"


def _noisy_metrics(
    model: KinematicsModel,
    x: np.ndarray,
    spread: np.ndarray,
    test: tuple[pd.DataFrame, pd.DataFrame],
    sigma: float,
    repeats: int,
    rng_key: list[int],
) -> dict[str, dict[str, float]]:
    """component -> ``<metric>_noise<sigma>`` (mean over draws) and its ``_std``; one draw without noise."""
    test_in, test_out = test
    draws = []
    for r in range(repeats if sigma > 0 else 1):
        noise = np.random.default_rng([*rng_key, r]).standard_normal(x.shape)
        predicted = model.predict_features(x + sigma * spread * noise, test_in.index)
        draws.append(evaluate_split(model.task, lambda _, p=predicted: p, test_in, test_out))
    cells: dict[str, dict[str, float]] = {}
    for component, metrics in draws[0].items():
        for metric in metrics:
            values = np.array([draw[component][metric] for draw in draws])
            name = noise_metric(metric, sigma)
            cells.setdefault(component, {})[name] = float(values.mean())
            cells[component][name + "_std"] = float(values.std(ddof=1)) if len(values) > 1 else 0.0
    return cells


def noise_cells(
    model: KinematicsModel, train_in, test, robustness, sigmas: list[float], key: list[int]
) -> tuple:
    """One model's test metrics at every noise level (``rng([*key, level])``): (metrics per component, the
    curve rows of every component and ``overall``)."""
    spread, x = model.task.features(train_in).std(axis=0), model.task.features(test[0])
    rows: dict[str, dict[str, float]] = {}
    curves = []
    for s, sigma in enumerate(sigmas):
        for component, values in _noisy_metrics(
            model, x, spread, test, sigma, robustness.repeats, [*key, s]
        ).items():
            rows.setdefault(component, {}).update(values)
        curves += [
            {
                "direction": model.direction,
                "family": model.family,
                "component": c,
                "sigma": sigma,
                **{m: rows[c][noise_metric(m, sigma)] for m in CURVE_METRICS},
                **{f"{m}_std": rows[c][noise_metric(m, sigma) + "_std"] for m in CURVE_METRICS},
            }
            for c in [*model.task.output_columns, "overall"]
        ]
    return rows, curves


def run(stage: RobustnessStage, dof: int) -> pd.DataFrame:
    robustness, profile = stage.robustness, stage.tracking.profile
    samples, index = learning_data(PATHS, dof)
    tables, curves = [], []
    with stage_run(stage.tracking, "robustness", dof):
        for d, direction in enumerate(stage.directions):
            train_in, _ = learning_frames(samples, index, direction, "train")
            test = subsample(
                learning_frames(samples, index, direction, "test"), robustness.max_rows, robustness.seed
            )
            for family in trained_families(PATHS.training_summary(dof)):
                model = load_model(PATHS.model(dof, direction, family))
                rows, curve = noise_cells(
                    model, train_in, test, robustness, [0.0, *robustness.sigmas], [robustness.seed, dof, d]
                )
                curves += curve
                tables.append(
                    tidy({"test": rows}, profile=profile, dof=dof, direction=direction, family=family)
                )
        table = pd.concat(tables, ignore_index=True)
        write_csv(PATHS.table("robustness", dof), table)
        curve = pd.DataFrame(curves)
        overall = curve[curve["component"] == "overall"]
        wide = overall.pivot_table(index="sigma", columns=["direction", "family"], values="mae")
        wide.columns = [f"{d}_{f}" for d, f in wide.columns]
        write_csv(PATHS.robustness_plot(dof), wide.reset_index())
        for direction, part in curve.groupby("direction"):
            path = plots.noise_curves(
                part,
                f"{dof}-DoF {direction.upper()}: test metrics against feature noise",
                PATHS.stage_figure("robustness", dof, direction),
            )
            mlflow.log_artifact(str(path))
        log_table(table[table["component"] == "overall"])
        mlflow.log_artifact(str(PATHS.table("robustness", dof)))
    return table
