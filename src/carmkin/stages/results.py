"""Stage ``results``: one tidy table (evaluate, robustness, domain, revalidate) for every DoF, and the
best family per (DoF, direction) registered in the MLflow model registry as ``carmkin-<dir>-<N>dof@best``."""

from __future__ import annotations

import json
from dataclasses import dataclass

import mlflow
import numpy as np
import pandas as pd
from mlflow import MlflowClient

from carmkin import settings
from carmkin.choices import HEADLINE_COMPONENTS
from carmkin.errors import InputDataError
from carmkin.files import write_csv, write_json
from carmkin.paths import PATHS
from carmkin.tracking.runs import stage_run

#: The per-family tables of the review stages gathered beside evaluate's.
GATHERED_TABLES = ("robustness", "domain", "revalidate")
#: How the best family of a (DoF, direction) is chosen, from its test metrics.
BEST_FAMILY_SCORE = {
    "fk": [("overall", "mae")],  # mean of the per-component MAE (mm and deg)
    "ik": [("task_position", "mean_mm"), ("task_rotation", "mean_deg")],  # FK(predicted joints) vs pose
}


@dataclass(frozen=True)
class ResultsStage:
    tracking: settings.TrackingSettings
    dofs: tuple[int, ...]


def configure(params: settings.Params) -> ResultsStage:
    return ResultsStage(settings.tracking(params), tuple(settings.dofs(params)))


def check_results_complete(results: pd.DataFrame) -> None:
    """Every (DoF, direction) has the same (component, split, metric) cells for every family, all finite."""
    if not np.all(np.isfinite(results["value"].to_numpy(dtype=float))):
        bad = results[~np.isfinite(results["value"].to_numpy(dtype=float))].iloc[0]
        raise InputDataError(str(PATHS.results), f"non-finite value in {bad.to_dict()}")
    for (dof, direction), group in results.groupby(["dof", "direction"]):
        cells = {f: set(zip(g["component"], g["split"], g["metric"])) for f, g in group.groupby("family")}
        reference = set.union(*cells.values())
        for family, have in cells.items():
            if have != reference:
                missing = sorted(reference - have)[:3]
                raise InputDataError(str(PATHS.results), f"{dof}-DoF {direction} {family} lacks {missing}")


def gathered_tables(dofs: tuple[int, ...]) -> list[pd.DataFrame]:
    """Every per-DoF table the results table is made of: evaluate's, then the review stages'."""
    paths = [PATHS.table("results", dof) for dof in dofs]
    paths += [PATHS.table(stage, dof) for stage in GATHERED_TABLES for dof in dofs]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise InputDataError(missing[0], f"file not found (run the stages that write {missing})")
    return [pd.read_csv(p) for p in paths]


def tuning_records(dofs: tuple[int, ...]) -> None:
    """``reports/tuning/optima.csv`` and ``training.csv``: the train stages' rows of every DoF."""
    for name in ("optima", "training"):
        paths = [PATHS.train_table(name, dof) for dof in dofs]
        missing = [str(p) for p in paths if not p.is_file()]
        if missing:
            raise InputDataError(missing[0], "file not found (run the train stages first)")
        write_csv(PATHS.tuning_table(name), pd.concat([pd.read_csv(p) for p in paths], ignore_index=True))


def register_best(client: MlflowClient, dof: int, direction: str, test: pd.DataFrame) -> dict:
    """Register the best family of (DoF, direction) by :data:`BEST_FAMILY_SCORE` on its ``test`` rows as
    ``carmkin-<direction>-<dof>dof@best``, tagged with its headline metrics; return its entry (no registry
    version: the summary stays the same when no metric changes)."""
    scores = {}
    for family, rows in test.groupby("family"):
        value = rows.set_index(["component", "metric"])["value"]
        scores[family] = float(sum(value[key] for key in BEST_FAMILY_SCORE[direction]))
    best = min(scores, key=scores.get)
    uri = json.loads(PATHS.metrics("evaluate", dof).read_text())["model_uri"][f"{direction}/{best}"]
    name = f"carmkin-{direction}-{dof}dof"
    cells = test[test["family"] == best].set_index(["component", "metric"])["value"]
    tags = {
        f"test.{component}.{metric}": f"{value:.6g}"
        for (component, metric), value in cells.items()
        if component in HEADLINE_COMPONENTS
    }
    version = mlflow.register_model(uri, name, tags={**tags, "family": best})
    client.set_registered_model_alias(name, "best", version.version)
    mlflow.log_metric(f"best_score.{direction}.{dof}dof", scores[best])
    return {"family": best, "score": scores[best], "scores": scores}


def run(stage: ResultsStage) -> dict:
    results = pd.concat(gathered_tables(stage.dofs), ignore_index=True)
    check_results_complete(results)
    write_csv(PATHS.results, results)
    tuning_records(stage.dofs)
    with stage_run(stage.tracking, "results"):
        client = MlflowClient()
        test = results[results["split"] == "test"]
        registered = {
            f"carmkin-{direction}-{dof}dof": register_best(client, int(dof), direction, group)
            for (dof, direction), group in test.groupby(["dof", "direction"])
        }
        summary = {"score": {d: [list(k) for k in keys] for d, keys in BEST_FAMILY_SCORE.items()}}
        write_json(PATHS.registry_summary, {"registered": registered, **summary})
    return registered
