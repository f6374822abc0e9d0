"""Refits: each component's estimator fit on the training subset with its chosen hyperparameters, the
torch networks of one family as vectorised ensembles, and a fitted bundle refit on other rows."""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from carmkin.kinematics.robot import CarmTable
from carmkin.learning.encoding import Task
from carmkin.learning.families import make_estimator
from carmkin.learning.mlp import can_share_ensemble, fit_ensemble
from carmkin.learning.models import KinematicsModel, OutputSlice, fit_estimator
from carmkin.learning.settings import Encoding, FamilySettings


def refit(task: Task, family: FamilySettings, chosen: dict, x, train_out, x_val, val_out, seed: int) -> dict:
    """Each component's estimator refit on the training subset with its chosen hyperparameters:
    {component: (estimator, {fit_s, and for networks epochs, best_epoch, final_lr, ensemble})}. The network
    components that share an architecture train as one vectorised ensemble
    (:func:`carmkin.learning.mlp.fit_ensemble`; fit_s is then the ensemble's time over its members)."""
    components = {c.name: c for c in task.components}
    ys = {name: task.targets(components[name], train_out) for name in chosen}
    ys_val = {name: task.targets(components[name], val_out) for name in chosen}
    if family.outputs == "multi":
        return refit_multi(family, chosen, x, ys, x_val, ys_val, seed)
    estimators = {
        name: make_estimator(family, best, ys[name].shape[1], seed) for name, best in chosen.items()
    }
    if not family.network:
        return {
            name: (estimator, {"fit_s": fit_estimator(estimator, x, ys[name], x_val, ys_val[name])})
            for name, estimator in estimators.items()
        }
    out = {}
    for group in ensemble_groups(estimators, {name: y.shape[1] for name, y in ys.items()}):
        start = time.perf_counter()
        fit_ensemble(
            [estimators[n] for n in group], x, [ys[n] for n in group], x_val, [ys_val[n] for n in group]
        )
        share = (time.perf_counter() - start) / len(group)
        for name in group:
            e = estimators[name]
            fit = {"fit_s": share, "epochs": e.epochs_, "best_epoch": e.best_epoch_, "final_lr": e.final_lr_}
            out[name] = (e, {**fit, "ensemble": len(group)})
    return {name: out[name] for name in chosen}


def refit_job(
    dof: int,
    direction: str,
    encoding: Encoding,
    pose_convention: str,
    family: FamilySettings,
    chosen: dict,
    x,
    train_out,
    x_val,
    val_out,
    seed: int,
) -> dict:
    """:func:`refit` from picklable arguments (the task is rebuilt from its DoF, direction, encoding and pose
    convention), for a worker process."""
    task = Task(CarmTable(dof, pose_convention=pose_convention), direction, encoding)
    return refit(task, family, chosen, x, train_out, x_val, val_out, seed)


def refit_multi(family: FamilySettings, chosen: dict, x, ys: dict, x_val, ys_val: dict, seed: int) -> dict:
    """One estimator fit on every component's targets side by side (``outputs: multi``; the components share
    one set of hyperparameters), each component answered by its columns (:class:`OutputSlice`); fit_s and the
    network's epochs are the one fit's (fit_s shared out over the components)."""
    names = list(chosen)
    if any(chosen[n] != chosen[names[0]] for n in names):
        raise ValueError(
            f"{family.name}: outputs: multi needs one set of hyperparameters for every component"
        )
    widths = [ys[n].shape[1] for n in names]
    estimator = make_estimator(family, chosen[names[0]], sum(widths), seed)
    y, y_val = np.hstack([ys[n] for n in names]), np.hstack([ys_val[n] for n in names])
    if family.network:
        start = time.perf_counter()
        fit_ensemble([estimator], x, [y], x_val, [y_val])
        seconds = time.perf_counter() - start
        fit = {
            "epochs": estimator.epochs_,
            "best_epoch": estimator.best_epoch_,
            "final_lr": estimator.final_lr_,
        }
        fit |= {"ensemble": 1}
    else:
        seconds, fit = fit_estimator(estimator, x, y, x_val, y_val), {}
    edges = np.concatenate([[0], np.cumsum(widths)])
    return {
        n: (OutputSlice(estimator, int(edges[i]), int(edges[i + 1])), {"fit_s": seconds / len(names), **fit})
        for i, n in enumerate(names)
    }


def refit_bundle(
    tuned: KinematicsModel,
    family: FamilySettings,
    task: Task,
    train: tuple[pd.DataFrame, pd.DataFrame],
    val: tuple[pd.DataFrame, pd.DataFrame],
    seed: int,
    max_epochs: int | None = None,
) -> KinematicsModel:
    """``tuned`` (a bundle of ``family``) with its chosen hyperparameters (networks: ``max_epochs`` instead
    when given) refit with :func:`refit` on other rows, for ``task`` (its encoding may differ from
    ``tuned``'s)."""
    chosen = {}
    for name, d in tuned.details.items():
        chosen[name] = dict(d["hyperparameters"])
        if max_epochs is not None and family.network:
            chosen[name]["max_epochs"] = max_epochs
    x, x_val = task.features(train[0]), task.features(val[0])
    fitted = refit(task, family, chosen, x, train[1], x_val, val[1], seed)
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
