"""Stage ``train``: per direction, family and component, an Optuna study on CV rows, then a refit on train."""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass

import joblib
import mlflow
import pandas as pd
import torch
from tqdm import tqdm

from carmkin import settings
from carmkin.choices import MLP_FAMILIES
from carmkin.data.samples import learning_data, learning_frames
from carmkin.files import write_atomic, write_csv, write_json
from carmkin.kinematics.robot import CarmTable
from carmkin.learning.encoding import Task
from carmkin.learning.mlp import can_share_ensemble, fit_ensemble
from carmkin.learning.models import KinematicsModel, fit_estimator, make_estimator
from carmkin.learning.tuning import cv_row_index, optuna_storage, run_study, study_counts, study_spec
from carmkin.paths import PATHS
from carmkin.tracking.runs import flatten, stage_run


@dataclass(frozen=True)
class TrainStage:
    tracking: settings.TrackingSettings
    train: settings.TrainSettings
    tuning: settings.TuningSettings
    families: dict[str, settings.FamilySettings]


def configure(params: settings.Params, dof: int) -> TrainStage:
    families = settings.families(params)
    tuning = settings.tuning(params, families)
    settings.refit_cap(tuning, dof)  # refused before any work
    return TrainStage(settings.tracking(params), settings.training(params), tuning, families)


def refit(task: Task, family: str, chosen: dict, x, train_out, x_val, val_out, seed: int) -> dict:
    """Each component's estimator refit on the training subset with its chosen hyperparameters:
    {component: (estimator, {fit_s, and for MLPs epochs, best_epoch, final_lr, ensemble})}. The MLP
    components that share an architecture train as one vectorised ensemble
    (:func:`carmkin.learning.mlp.fit_ensemble`; fit_s is then the ensemble's time over its members)."""
    components = {c.name: c for c in task.components}
    ys = {name: task.targets(components[name], train_out) for name in chosen}
    ys_val = {name: task.targets(components[name], val_out) for name in chosen}
    estimators = {
        name: make_estimator(family, best, ys[name].shape[1], seed) for name, best in chosen.items()
    }
    out = {}
    if family in MLP_FAMILIES:
        for group in ensemble_groups(estimators, {name: y.shape[1] for name, y in ys.items()}):
            start = time.perf_counter()
            fit_ensemble(
                [estimators[n] for n in group], x, [ys[n] for n in group], x_val, [ys_val[n] for n in group]
            )
            share = (time.perf_counter() - start) / len(group)
            for name in group:
                e = estimators[name]
                out[name] = (
                    e,
                    {
                        "fit_s": share,
                        "epochs": e.epochs_,
                        "best_epoch": e.best_epoch_,
                        "final_lr": e.final_lr_,
                        "ensemble": len(group),
                    },
                )
        return {name: out[name] for name in chosen}
    for name, estimator in estimators.items():
        out[name] = (estimator, {"fit_s": fit_estimator(estimator, x, ys[name], x_val, ys_val[name])})
    return out


def refit_bundle(
    tuned: KinematicsModel,
    task: Task,
    train: tuple[pd.DataFrame, pd.DataFrame],
    val: tuple[pd.DataFrame, pd.DataFrame],
    seed: int,
    max_epochs: int | None = None,
) -> KinematicsModel:
    """``tuned``'s family with its chosen hyperparameters (MLPs: ``max_epochs`` instead when given) refit
    with :func:`refit` on other rows, for ``task`` (its encoding may differ from ``tuned``'s)."""
    chosen = {}
    for name, d in tuned.details.items():
        chosen[name] = dict(d["hyperparameters"])
        if max_epochs is not None and tuned.family in MLP_FAMILIES:
            chosen[name]["max_epochs"] = max_epochs
    x, x_val = task.features(train[0]), task.features(val[0])
    fitted = refit(task, tuned.family, chosen, x, train[1], x_val, val[1], seed)
    return KinematicsModel(
        tuned.dof,
        task.direction,
        task.encoding,
        tuned.family,
        {name: estimator for name, (estimator, _) in fitted.items()},
        {name: {**tuned.details[name], **fit} for name, (_, fit) in fitted.items()},
        task.robot.pose_convention,
    )


def ensemble_groups(estimators: dict, widths: dict[str, int]) -> list[list[str]]:
    """Component names grouped so that each group can train as one ensemble: the same architecture and
    the same number of target columns (first come, first grouped)."""
    groups: list[list[str]] = []
    for name, estimator in estimators.items():
        for group in groups:
            if widths[group[0]] == widths[name] and can_share_ensemble([estimators[group[0]], estimator]):
                group.append(name)
                break
        else:
            groups.append([name])
    return groups


OPTIMA_COLUMNS = ("source", "trials_complete", "trials_pruned", "cv_mse", "from_paper", "hyperparameters")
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
                    "from_paper": json.dumps(d["from_paper"], sort_keys=True),
                    "hyperparameters": json.dumps(d["hyperparameters"], sort_keys=True),
                }
            )
            tables["training"].append({**ids, **{c: d.get(c) for c in TRAINING_COLUMNS}})
    return {name: pd.DataFrame(rows) for name, rows in tables.items()}


def run(stage: TrainStage, dof: int, progress: bool = True) -> dict:
    train, tuning, families = stage.train, stage.tuning, stage.families
    profile = stage.tracking.profile
    storage = optuna_storage(tuning.storage, tuning.heartbeat)  # one that cannot be opened stops here
    torch.set_num_threads(train.torch_threads)
    samples, index = learning_data(PATHS, dof)
    robot = CarmTable(dof, pose_convention=train.pose_convention)
    summary: dict = {"dof": dof, "studies": {}}
    start = time.perf_counter()
    with stage_run(stage.tracking, "train", dof):
        mlflow.log_params(
            {"dof": dof, **flatten({"train": {**asdict(train), "directions": list(train.directions)}})}
        )
        tasks = [Task(robot, d, train.encoding) for d in train.directions]
        bar = tqdm(
            total=sum(len(t.components) for t in tasks) * len(families),
            desc=f"train {dof}-DoF",
            unit="study",
            disable=not progress,
        )
        for task in tasks:
            train_in, train_out = learning_frames(samples, index, task.direction, "train")
            val_in, val_out = learning_frames(samples, index, task.direction, "val")
            x, x_val = task.features(train_in), task.features(val_in)
            cv_rows = cv_row_index(len(x), train.cv_rows, train.seed)
            for family in families:
                chosen, details = {}, {}
                for component in task.components:
                    bar.set_postfix_str(f"{task.direction} {family} {component.name}")
                    y = task.targets(component, train_out)
                    spec = study_spec(
                        profile, dof, task.direction, family, component.name, families, tuning, train
                    )
                    tags = {
                        "stage": "train",
                        "dof": str(dof),
                        "direction": task.direction,
                        "family": family,
                        "component": component.name,
                        "profile": profile,
                    }
                    if spec.tunes:
                        best, best_mse, n_trials = run_study(spec, x[cv_rows], y[cv_rows], storage, tags)
                        counts = study_counts(spec, x[cv_rows], y[cv_rows], storage)
                    else:  # the paper (or the config) gives every value: no study
                        best, best_mse, n_trials = dict(spec.model_config["fixed"]), None, 0
                        counts = {"complete": 0, "pruned": 0}
                    if family in MLP_FAMILIES:
                        best["max_epochs"] = settings.refit_cap(tuning, dof)
                    chosen[component.name] = best
                    details[component.name] = {
                        "hyperparameters": best,
                        "from_paper": dict(spec.from_paper),
                        "cv_mse": best_mse,
                        "n_trials": n_trials,
                        "trials_complete": counts["complete"],
                        "trials_pruned": counts["pruned"],
                        "source": spec.source,
                        "n_train": len(x),
                    }
                    bar.update()
                bar.set_postfix_str(f"{task.direction} {family} refit")
                fitted = refit(task, family, chosen, x, train_out, x_val, val_out, train.seed)
                for name, (_, fit) in fitted.items():
                    details[name].update(fit)
                estimators = {name: estimator for name, (estimator, _) in fitted.items()}
                bundle = KinematicsModel(
                    dof, task.direction, train.encoding, family, estimators, details, train.pose_convention
                )
                write_atomic(
                    PATHS.model(dof, task.direction, family), lambda tmp, b=bundle: joblib.dump(b, tmp)
                )
                summary["studies"][f"{task.direction}/{family}"] = details
        bar.close()
        summary["duration_s"] = time.perf_counter() - start
        mlflow.log_metric("duration_s", summary["duration_s"])
        write_json(PATHS.training_summary(dof), summary)
        for name, table in record_tables(profile, dof, summary["studies"]).items():
            write_csv(PATHS.train_table(name, dof), table)
    return summary
