"""Stage ``train``: per direction, family and component, an Optuna study on CV rows, then a refit on train."""

from __future__ import annotations

import functools
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import joblib
import mlflow
import numpy as np
import pandas as pd
import torch
from tqdm import tqdm

from carmkin import settings
from carmkin.data.samples import learning_data, learning_frames
from carmkin.files import write_atomic, write_csv, write_json
from carmkin.kinematics.robot import CarmTable
from carmkin.learning import settings as learning
from carmkin.learning.encoding import Component, Task
from carmkin.learning.families import check_family
from carmkin.learning.models import KinematicsModel
from carmkin.learning.refit import network_pool, refit_groups, refit_job
from carmkin.learning.tuning import cv_row_index, optuna_storage, run_study, study_counts, study_spec
from carmkin.paths import PATHS
from carmkin.tracking.runs import flatten, stage_run


@dataclass(frozen=True)
class TrainStage:
    tracking: settings.TrackingSettings
    train: learning.TrainSettings
    tuning: learning.TuningSettings
    families: dict[str, learning.FamilySettings]


def configure(params: settings.Params, dof: int) -> TrainStage:
    families = learning.families(params)
    for family in families.values():
        check_family(family)  # refused before any work
    tuning = learning.tuning(params)
    learning.refit_cap(tuning, dof)
    return TrainStage(settings.tracking(params), learning.training(params), tuning, families)


@dataclass(frozen=True)
class TaskRows:
    """One direction's encoded training and validation rows, and the seeded rows of its cross-validation."""

    task: Task
    x: np.ndarray
    train_out: pd.DataFrame
    x_val: np.ndarray
    val_out: pd.DataFrame
    cv_rows: np.ndarray


def task_rows(
    task: Task, samples: pd.DataFrame, index: pd.DataFrame, train: learning.TrainSettings
) -> TaskRows:
    train_in, train_out = learning_frames(samples, index, task.direction, "train")
    val_in, val_out = learning_frames(samples, index, task.direction, "val")
    x = task.features(train_in)
    return TaskRows(
        task, x, train_out, task.features(val_in), val_out, cv_row_index(len(x), train.cv_rows, train.seed)
    )


def choose(
    stage: TrainStage,
    dof: int,
    rows: TaskRows,
    family: learning.FamilySettings,
    component: Component,
    storage,
) -> dict:
    """One component's hyperparameters (a study where anything is left to tune) and where they come from."""
    direction, profile = rows.task.direction, stage.tracking.profile
    spec = study_spec(
        profile, dof, direction, family.name, component.name, stage.families, stage.tuning, stage.train
    )
    x, y = rows.x[rows.cv_rows], rows.task.targets(component, rows.train_out)[rows.cv_rows]
    if spec.tunes:
        tags = {"stage": "train", "dof": str(dof), "direction": direction, "family": family.name}
        best, best_mse, n_trials = run_study(
            spec, x, y, storage, {**tags, "component": component.name, "profile": profile}
        )
        counts = study_counts(spec, x, y, storage)
    else:  # the paper (or the config) gives every value: no study
        best, best_mse, n_trials = dict(spec.model_config["fixed"]), None, 0
        counts = {"complete": 0, "pruned": 0}
    sources = dict(spec.sources)
    if family.network and family.epoch_cap:
        best["max_epochs"] = learning.refit_cap(stage.tuning, dof)
        sources["max_epochs"] = {"value": best["max_epochs"], "source": epoch_source(best["max_epochs"], dof)}
    return {
        "hyperparameters": best,
        "sources": sources,
        "cv_mse": best_mse,
        "n_trials": n_trials,
        "trials_complete": counts["complete"],
        "trials_pruned": counts["pruned"],
        "source": spec.source,
        "n_train": len(rows.x),
    }


def choose_family(
    stage: TrainStage, dof: int, rows: TaskRows, family: learning.FamilySettings, storage, bar
) -> dict:
    """Every component's hyperparameters of one family (its studies) and where they come from."""
    details = {}
    for component in rows.task.components:
        bar.set_postfix_str(f"{rows.task.direction} {family.name} {component.name}")
        details[component.name] = choose(stage, dof, rows, family, component, storage)
        bar.update()
    return details


def refit_families(
    stage: TrainStage, dof: int, rows: TaskRows, group: list, details: dict, workers
) -> dict[str, Callable[[], dict]]:
    """Start the refit of ``group`` (one family, or ``outputs: multi`` networks trained together) on the
    training rows, on one of the ``workers`` processes for networks when there are any; return per family what
    completes it: waits for the refit, writes the bundle, returns the details per component."""
    task, train = rows.task, stage.train
    chosen = {f.name: {c: d["hyperparameters"] for c, d in details[f.name].items()} for f in group}
    job = (dof, task.direction, train.encoding, train.pose_convention, group, chosen)
    job += (rows.x, rows.train_out, rows.x_val, rows.val_out, train.seed, train.fit_threads)
    if group[0].network and workers is not None:
        fitted_of = workers.apply_async(refit_job, job).get
    else:
        fitted = refit_job(*job)
        fitted_of = lambda: fitted  # noqa: E731

    def complete(name: str) -> dict:
        fitted = fitted_of()[name]
        for component, (_, fit) in fitted.items():
            details[name][component].update(fit)
        estimators = {component: estimator for component, (estimator, _) in fitted.items()}
        bundle = KinematicsModel(
            dof, task.direction, train.encoding, name, estimators, details[name], train.pose_convention
        )
        write_atomic(PATHS.model(dof, task.direction, name), lambda tmp: joblib.dump(bundle, tmp))
        return details[name]

    return {f.name: functools.partial(complete, f.name) for f in group}


def train_direction(stage: TrainStage, dof: int, rows: TaskRows, storage, bar, workers) -> dict:
    """Tune and refit every family of one direction, the networks first (their refits, the longest, start
    on the workers while the stage fits the others); return per family what completes it."""
    ordered = training_order(stage.families)
    networks, others = [f for f in ordered if f.network], [f for f in ordered if not f.network]
    details = {f.name: choose_family(stage, dof, rows, f, storage, bar) for f in networks}
    chosen = {name: {c: d["hyperparameters"] for c, d in per.items()} for name, per in details.items()}
    completions = {}
    for group in refit_groups(networks, chosen):
        completions |= refit_families(stage, dof, rows, group, details, workers)
    for family in others:
        details[family.name] = choose_family(stage, dof, rows, family, storage, bar)
        bar.set_postfix_str(f"{rows.task.direction} {family.name} refit")
        completions |= refit_families(stage, dof, rows, [family], details, workers)
    return completions


def training_order(families: dict[str, learning.FamilySettings]) -> list[learning.FamilySettings]:
    """The networks first, uncapped ones first among them, so that their refits (the longest) start while the
    stage fits the other families; otherwise in the order of ``model``."""
    return sorted(families.values(), key=lambda family: (not family.network, family.epoch_cap))


#: The paper's epoch budget of the MLP recipe (sections 3.5.5 and 3.6: up to 300 epochs, early stopping).
PAPER_EPOCHS = 300


def epoch_source(epochs: int, dof: int) -> str:
    """Where a network's refit epoch cap comes from: the paper's recipe, or carmkin's cap for the budget."""
    if epochs == PAPER_EPOCHS:
        return "paper: sections 3.5.5 and 3.6: up to 300 epochs, early stopping"
    return f"carmkin: tuning.mlp_max_epochs.refit.dof{dof} caps the paper's 300 epochs (the run's budget)"


OPTIMA_COLUMNS = ("source", "trials_complete", "trials_pruned", "cv_mse", "sources", "hyperparameters")
TRAINING_COLUMNS = ("n_train", "fit_s", "epochs", "best_epoch", "final_lr", "ensemble")


def record_tables(profile: str, dof: int, studies: dict) -> dict[str, pd.DataFrame]:
    """``optima`` (per model: where its hyperparameters come from, its study's trials, the best CV MSE
    (empty without a study), what the paper gave and the chosen values, as JSON) and ``training`` (per
    fitted model: rows, fit seconds and, for MLPs, epochs run, best epoch, final learning rate and
    ensemble size) rows of one DoF."""
    tables: dict[str, list[dict]] = {"optima": [], "training": []}
    for key, components in studies.items():
        direction, family = key.split("/")
        for component, d in components.items():
            ids = {
                "profile": profile,
                "dof": dof,
                "direction": direction,
                "family": family,
                "component": component,
            }
            tables["optima"].append(
                {
                    **ids,
                    **{c: d[c] for c in OPTIMA_COLUMNS[:-2]},
                    "sources": json.dumps(d["sources"], sort_keys=True),
                    "hyperparameters": json.dumps(d["hyperparameters"], sort_keys=True),
                }
            )
            tables["training"].append({**ids, **{c: d.get(c) for c in TRAINING_COLUMNS}})
    return {name: pd.DataFrame(rows) for name, rows in tables.items()}


def run(stage: TrainStage, dof: int, progress: bool = True) -> dict:
    train = stage.train
    storage = optuna_storage(stage.tuning.storage, stage.tuning.heartbeat)  # one that cannot open stops here
    torch.set_num_threads(train.torch_threads)
    samples, index = learning_data(PATHS, dof)
    tasks = [
        Task(CarmTable(dof, pose_convention=train.pose_convention), d, train.encoding)
        for d in train.directions
    ]
    summary: dict = {"dof": dof, "studies": {}}
    start = time.perf_counter()
    with stage_run(stage.tracking, "train", dof):
        mlflow.log_params(
            {"dof": dof, **flatten({"train": {**asdict(train), "directions": list(train.directions)}})}
        )
        total = sum(len(t.components) for t in tasks) * len(stage.families)
        bar = tqdm(total=total, desc=f"train {dof}-DoF", unit="study", disable=not progress)
        networks = any(family.network for family in stage.families.values())
        workers = network_pool(train) if networks else None
        try:
            completions = {}
            for task in tasks:
                rows = task_rows(task, samples, index, train)
                for name, complete in train_direction(stage, dof, rows, storage, bar, workers).items():
                    completions[f"{task.direction}/{name}"] = complete
            bar.set_postfix_str("network refits")
            for key in (f"{t.direction}/{name}" for t in tasks for name in stage.families):
                summary["studies"][key] = completions[key]()
        finally:
            if workers is not None:
                workers.terminate()
        bar.close()
        summary["duration_s"] = time.perf_counter() - start
        mlflow.log_metric("duration_s", summary["duration_s"])
        write_json(PATHS.training_summary(dof), summary)
        for name, table in record_tables(stage.tracking.profile, dof, summary["studies"]).items():
            write_csv(PATHS.train_table(name, dof), table)
    return summary
