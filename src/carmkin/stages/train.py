"""Stage ``train``: per direction, family and component, an Optuna study on CV rows, then a refit on train."""

from __future__ import annotations

import json
import time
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
from carmkin.learning.models import ComponentRecord, KinematicsModel
from carmkin.learning.refit import RefitJob, Refits, Rows, network_first, trained_together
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
    rows: Rows
    cv_rows: np.ndarray


def task_rows(
    task: Task, samples: pd.DataFrame, index: pd.DataFrame, train: learning.TrainSettings
) -> TaskRows:
    frames = {s: learning_frames(samples, index, task.direction, s) for s in ("train", "val")}
    rows = Rows.of(task, frames["train"], frames["val"])
    return TaskRows(task, rows, cv_row_index(len(rows.x), train.cv_rows, train.seed))


def choose(
    stage: TrainStage,
    dof: int,
    rows: TaskRows,
    family: learning.FamilySettings,
    component: Component,
    storage,
) -> ComponentRecord:
    """One component's hyperparameters (a study where anything is left to tune) and where they come from."""
    direction, profile = rows.task.direction, stage.tracking.profile
    spec = study_spec(
        profile, dof, direction, family.name, component.name, stage.families, stage.tuning, stage.train
    )
    x = rows.rows.x[rows.cv_rows]
    y = rows.task.targets(component, rows.rows.train_out)[rows.cv_rows]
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
    cap = learning.epoch_cap(family, stage.tuning, dof, "refit")
    if cap is not None:
        best["max_epochs"] = cap["value"]
        sources["max_epochs"] = cap
    return ComponentRecord(
        best, sources, best_mse, n_trials, counts["complete"], counts["pruned"], spec.source, len(rows.rows.x)
    )


def choose_family(
    stage: TrainStage, dof: int, rows: TaskRows, family: learning.FamilySettings, storage, bar
) -> dict[str, ComponentRecord]:
    """Every component's hyperparameters of one family (its studies) and where they come from."""
    records = {}
    for component in rows.task.components:
        bar.set_postfix_str(f"{rows.task.direction} {family.name} {component.name}")
        records[component.name] = choose(stage, dof, rows, family, component, storage)
        bar.update()
    return records


def refit_job(
    stage: TrainStage, rows: TaskRows, group: list[learning.FamilySettings], records: dict
) -> RefitJob:
    """The refit of ``group`` (one family, or ``outputs: multi`` networks trained together) on the training
    rows with the records' hyperparameters."""
    task, train = rows.task, stage.train
    return RefitJob(
        task.robot.dof,
        task.direction,
        train.encoding,
        train.pose_convention,
        tuple(group),
        {f.name: records[f.name] for f in group},
        rows.rows,
        train.seed,
        train.fit_threads,
    )


def train_direction(stage: TrainStage, dof: int, rows: TaskRows, storage, bar, refits: Refits) -> dict:
    """Tune and refit every family of one direction, the networks first (their refits, the longest, start
    on the workers while the stage fits the others); return per family the future of its model."""
    ordered = network_first(list(stage.families.values()))
    networks, others = [f for f in ordered if f.network], [f for f in ordered if not f.network]
    records = {f.name: choose_family(stage, dof, rows, f, storage, bar) for f in networks}
    hyperparameters = {name: {c: r.hyperparameters for c, r in per.items()} for name, per in records.items()}
    futures = {}
    for group in trained_together(networks, hyperparameters):
        futures |= refits.submit(refit_job(stage, rows, group, records))
    for family in others:
        records[family.name] = choose_family(stage, dof, rows, family, storage, bar)
        bar.set_postfix_str(f"{rows.task.direction} {family.name} refit")
        futures |= refits.submit(refit_job(stage, rows, [family], records))
    return futures


OPTIMA_COLUMNS = ("source", "trials_complete", "trials_pruned", "cv_mse", "sources", "hyperparameters")
TRAINING_COLUMNS = ("n_train", "fit_s", "epochs", "best_epoch", "final_lr", "ensemble", "parameters")


def record_tables(profile: str, dof: int, studies: dict) -> dict[str, pd.DataFrame]:
    """``optima`` (per model: where its hyperparameters come from, its study's trials, the best CV MSE
    (empty without a study), what the paper gave and the chosen values, as JSON) and ``training`` (per
    fitted model: rows, fit seconds and, for MLPs, epochs run, best epoch, final learning rate, ensemble
    size and trainable parameters) rows of one DoF."""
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


def write_model(model: KinematicsModel) -> dict[str, dict]:
    """Write a refit model's bundle; its records per component, as the summary holds them."""
    path = PATHS.model(model.dof, model.direction, model.family)
    write_atomic(path, lambda tmp: joblib.dump(model, tmp))
    return {component: record.as_dict() for component, record in model.details.items()}


def run(stage: TrainStage, dof: int, progress: bool = True) -> dict:
    train = stage.train
    storage = optuna_storage(stage.tuning.storage, stage.tuning.heartbeat)  # one that cannot open stops here
    torch.set_num_threads(train.torch_threads)
    samples, index = learning_data(PATHS, dof)
    tasks = [
        Task(CarmTable(dof, pose_convention=train.pose_convention), d, train.encoding)
        for d in train.directions
    ]
    summary: dict = {"dof": dof, "families": list(stage.families), "studies": {}}
    start = time.perf_counter()
    with stage_run(stage.tracking, "train", dof):
        mlflow.log_params(
            {"dof": dof, **flatten({"train": {**asdict(train), "directions": list(train.directions)}})}
        )
        total = sum(len(t.components) for t in tasks) * len(stage.families)
        bar = tqdm(total=total, desc=f"train {dof}-DoF", unit="study", disable=not progress)
        with Refits(train) as refits:
            futures = {}
            for task in tasks:
                rows = task_rows(task, samples, index, train)
                for name, future in train_direction(stage, dof, rows, storage, bar, refits).items():
                    futures[f"{task.direction}/{name}"] = future
            bar.set_postfix_str("network refits")
            for key in (f"{t.direction}/{name}" for t in tasks for name in stage.families):
                summary["studies"][key] = write_model(futures[key].result())
        bar.close()
        summary["duration_s"] = time.perf_counter() - start
        mlflow.log_metric("duration_s", summary["duration_s"])
        write_json(PATHS.training_summary(dof), summary)
        for name, table in record_tables(stage.tracking.profile, dof, summary["studies"]).items():
            write_csv(PATHS.train_table(name, dof), table)
    return summary
