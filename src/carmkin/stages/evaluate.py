"""Stage ``evaluate``: metrics of every trained model on train/val/test; each model logged to MLflow."""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import partial

import mlflow
import numpy as np
import pandas as pd

from carmkin import settings
from carmkin.choices import HEADLINE_COMPONENTS
from carmkin.data.samples import learning_data, learning_frames, subsample
from carmkin.data.splits import SUBSETS
from carmkin.files import write_csv, write_json
from carmkin.learning import settings as learning
from carmkin.learning.metrics import evaluate_split, runtime, tidy
from carmkin.learning.models import ComponentRecord, load_model, trained_families
from carmkin.paths import PATHS
from carmkin.tracking.pyfunc import log_kinematics_model
from carmkin.tracking.runs import stage_run


@dataclass(frozen=True)
class EvaluateStage:
    tracking: settings.TrackingSettings
    evaluate: settings.EvaluateSettings
    directions: tuple[str, ...]
    seed: int


def model_params(family: str, details: dict[str, ComponentRecord]) -> dict[str, str]:
    """MLflow params of one model's evaluate run: its family and chosen hyperparameters, ``hp.<name>``
    where every component chose the same value, else ``hp.<name>.<component>`` (so the UI compares
    families by their settings)."""
    params = {"family": family}
    names = sorted({k for record in details.values() for k in record.hyperparameters})
    for name in names:
        values = {c: record.hyperparameters.get(name) for c, record in details.items()}
        if len({json.dumps(v, sort_keys=True) for v in values.values()}) == 1:
            params[f"hp.{name}"] = str(next(iter(values.values())))
        else:
            params.update({f"hp.{name}.{c}": str(v) for c, v in values.items()})
    sources = {record.source for record in details.values()}
    params["hp.source"] = sources.pop() if len(sources) == 1 else "mixed"
    return params


def configure(params: settings.Params, dof: int) -> EvaluateStage:
    return EvaluateStage(
        settings.tracking(params),
        settings.evaluate(params),
        learning.directions(params),
        learning.seed(params),
    )


def evaluate_family(stage: EvaluateStage, dof: int, direction: str, family: str, frames: dict) -> tuple:
    """One trained model's metrics on every subset and its test runtimes, logged as a nested MLflow run with
    the model itself: (tidy table, logged model URI)."""
    path, profile = PATHS.model(dof, direction, family), stage.tracking.profile
    model = load_model(path)
    batch = partial(model.predict, threads=stage.evaluate.threads)
    metrics = {s: evaluate_split(model.task, batch, *frames[s]) for s in SUBSETS}
    fit_s = sum(record.fit.fit_s for record in model.details.values())
    metrics["test"]["runtime"] = runtime(
        model.predict, frames["test"][0], fit_s, stage.evaluate.latency_samples
    )
    table = tidy(metrics, profile=profile, dof=dof, direction=direction, family=family)
    tags = {"stage": "evaluate", "dof": str(dof), "direction": direction, "family": family}
    tags |= {"component": "all", "profile": profile}
    with mlflow.start_run(run_name=f"evaluate-{dof}dof-{direction}-{family}", nested=True, tags=tags):
        mlflow.log_params(model_params(family, model.details))
        mlflow.log_metrics(
            {
                f"{r.split}.{r.component}.{r.metric}": float(r.value)
                for r in table.itertuples()
                if np.isfinite(r.value)
            }
        )
        example = frames["test"][0].head(5)
        return table, log_kinematics_model(path, example, model.predict(example))


def run(stage: EvaluateStage, dof: int) -> pd.DataFrame:
    samples, index = learning_data(PATHS, dof)
    tables, logged = [], {}
    with stage_run(stage.tracking, "evaluate", dof):
        for direction in stage.directions:
            frames = {
                s: subsample(
                    learning_frames(samples, index, direction, s), stage.evaluate.max_rows, stage.seed
                )
                for s in SUBSETS
            }
            for family in trained_families(PATHS.training_summary(dof)):
                table, logged[f"{direction}/{family}"] = evaluate_family(
                    stage, dof, direction, family, frames
                )
                tables.append(table)
        results = pd.concat(tables, ignore_index=True)
        write_csv(PATHS.table("results", dof), results)
        test = results[(results["split"] == "test") & (results["component"] != "runtime")]
        headline = {
            f"{r.direction}/{r.family}/{r.component}/{r.metric}": float(r.value)
            for r in test.itertuples()
            if r.component in HEADLINE_COMPONENTS
        }
        write_json(PATHS.metrics("evaluate", dof), {"dof": dof, "model_uri": logged, "test": headline})
        mlflow.log_artifact(str(PATHS.table("results", dof)))
    return results
