"""Stage ``train``: per direction, family and component, an Optuna study on CV rows, then a refit on train."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import joblib
import mlflow
import torch
from tqdm import tqdm

from carmkin import settings
from carmkin.data.samples import learning_data, learning_frames
from carmkin.files import write_atomic, write_json
from carmkin.kinematics.robot import CarmTable
from carmkin.learning.encoding import Task
from carmkin.learning.models import KinematicsModel, fit_estimator, make_estimator
from carmkin.learning.tuning import cv_row_index, optuna_storage, run_study, study_spec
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
    return TrainStage(
        settings.tracking(params), settings.training(params), settings.tuning(params, families), families
    )


def run(stage: TrainStage, dof: int, progress: bool = True) -> dict:
    train, tuning, families = stage.train, stage.tuning, stage.families
    profile = stage.tracking.profile
    storage = optuna_storage(tuning.storage, tuning.heartbeat)  # one that cannot be opened stops here
    torch.set_num_threads(train.torch_threads)
    samples, index = learning_data(PATHS, dof)
    robot = CarmTable(dof)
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
                estimators, details = {}, {}
                for component in task.components:
                    bar.set_postfix_str(f"{task.direction} {family} {component.name}")
                    y, y_val = task.targets(component, train_out), task.targets(component, val_out)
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
                    best, best_mse, n_trials = run_study(spec, x[cv_rows], y[cv_rows], storage, tags)
                    if family.startswith("mlp"):
                        best["max_epochs"] = tuning.refit_epochs
                    estimator = make_estimator(family, best, y.shape[1], train.seed)
                    fit_s = fit_estimator(estimator, x, y, x_val, y_val)
                    estimators[component.name] = estimator
                    details[component.name] = {
                        "hyperparameters": best,
                        "cv_mse": best_mse,
                        "n_trials": n_trials,
                        "fit_s": fit_s,
                        "n_train": len(x),
                    }
                    bar.update()
                bundle = KinematicsModel(dof, task.direction, train.encoding, family, estimators, details)
                write_atomic(
                    PATHS.model(dof, task.direction, family), lambda tmp, b=bundle: joblib.dump(b, tmp)
                )
                summary["studies"][f"{task.direction}/{family}"] = details
        bar.close()
        summary["duration_s"] = time.perf_counter() - start
        mlflow.log_metric("duration_s", summary["duration_s"])
        write_json(PATHS.training_summary(dof), summary)
    return summary
