"""Stage ``train``: Optuna-tuned estimators of every family, per direction and component."""

from __future__ import annotations

import time
from pathlib import Path

import mlflow

from carmkin import dataset
from carmkin.config import get
from carmkin.files import write_atomic, write_json
from carmkin.layout import check_dof_selected, learning_data, model_path
from carmkin.tracking import flatten, stage_run


def run_train(params: dict, dof: int, progress: bool = True) -> dict:
    """Stage ``train``: per direction, family and component, an Optuna study, then a refit on train."""
    import joblib
    import torch
    from tqdm import tqdm

    from carmkin.encoding import Encoding, Task
    from carmkin.models import KinematicsModel, fit_estimator, make_estimator
    from carmkin.robot import CarmTable
    from carmkin.tuning import cv_row_index, run_study, study_spec

    check_dof_selected(params, dof)
    train_cfg, tuning = get(params, "train"), get(params, "tuning")
    families = dict(get(params, "model"))  # type: ignore[arg-type]
    seed, profile = int(train_cfg["seed"]), str(get(params, "profile.name"))
    encoding = Encoding(**train_cfg["encoding"])
    torch.set_num_threads(int(train_cfg["torch_threads"]))
    samples, index = learning_data(dof)
    robot = CarmTable(dof)
    summary: dict = {"dof": dof, "studies": {}}
    start = time.perf_counter()
    with stage_run(params, "train", dof):
        mlflow.log_params({"dof": dof, **flatten({"train": train_cfg})})
        tasks = [Task(robot, d, encoding) for d in train_cfg["directions"]]
        bar = tqdm(total=sum(len(t.components) for t in tasks) * len(families), desc=f"train {dof}-DoF",
                   unit="study", disable=not progress)
        for task in tasks:
            train_in, train_out = dataset.learning_frames(samples, index, task.direction, "train")
            val_in, val_out = dataset.learning_frames(samples, index, task.direction, "val")
            x, x_val = task.features(train_in), task.features(val_in)
            cv_rows = cv_row_index(len(x), params)
            for family in families:
                estimators, details = {}, {}
                epochs = tuning["mlp_max_epochs"]
                for component in task.components:
                    bar.set_postfix_str(f"{task.direction} {family} {component.name}")
                    y, y_val = task.targets(component, train_out), task.targets(component, val_out)
                    spec = study_spec(params, dof, task.direction, family, component.name)
                    tags = {"stage": "train", "dof": str(dof), "direction": task.direction, "family": family,
                            "component": component.name, "profile": profile}
                    best, best_mse, n_trials = run_study(spec, x[cv_rows], y[cv_rows], str(tuning["storage"]), tags)
                    if family.startswith("mlp"):
                        best["max_epochs"] = int(epochs["refit"])
                    estimator = make_estimator(family, best, y.shape[1], seed)
                    fit_s = fit_estimator(estimator, x, y, x_val, y_val)
                    estimators[component.name] = estimator
                    details[component.name] = {"hyperparameters": best, "cv_mse": best_mse, "n_trials": n_trials,
                                               "fit_s": fit_s, "n_train": len(x)}
                    bar.update()
                bundle = KinematicsModel(dof, task.direction, encoding, family, estimators, details)
                write_atomic(model_path(dof, task.direction, family), lambda tmp, b=bundle: joblib.dump(b, tmp))
                summary["studies"][f"{task.direction}/{family}"] = details
        bar.close()
        summary["duration_s"] = time.perf_counter() - start
        mlflow.log_metric("duration_s", summary["duration_s"])
        write_json(Path("models") / f"dof{dof}" / "training.json", summary)
    return summary
