"""Refits: each component's estimator fit on the training subset with its chosen hyperparameters, the
torch networks of one family as vectorised ensembles, and a fitted bundle refit on other rows."""

from __future__ import annotations

import multiprocessing
import time

import numpy as np
import pandas as pd
from sklearn.decomposition import PCA
from sklearn.preprocessing import StandardScaler

from carmkin.kinematics.robot import CarmTable
from carmkin.learning.encoding import Task
from carmkin.learning.families import make_estimator
from carmkin.learning.mlp import can_share_ensemble, fit_ensemble
from carmkin.learning.models import KinematicsModel, OutputSlice, at_once, fit_estimator
from carmkin.learning.settings import Encoding, FamilySettings, TrainSettings


def refit(
    task: Task,
    family: FamilySettings,
    chosen: dict,
    x,
    train_out,
    x_val,
    val_out,
    seed: int,
    threads: int = 1,
) -> dict:
    """Each component's estimator refit on the training subset with its chosen hyperparameters:
    {component: (estimator, {fit_s, and for networks epochs, best_epoch, final_lr, ensemble})}. The network
    components that share an architecture train as one vectorised ensemble
    (:func:`carmkin.learning.mlp.fit_ensemble`; fit_s is then the ensemble's time over its members); the
    others ``threads`` components at once (:func:`carmkin.learning.models.at_once`; fit_s: each fit's wall
    time)."""
    if family.outputs == "multi":
        return refit_together(task, [family], {family.name: chosen}, x, train_out, x_val, val_out, seed)[
            family.name
        ]
    components = {c.name: c for c in task.components}
    ys = {name: task.targets(components[name], train_out) for name in chosen}
    ys_val = {name: task.targets(components[name], val_out) for name in chosen}
    estimators = {
        name: make_estimator(family, best, ys[name].shape[1], seed) for name, best in chosen.items()
    }
    if not family.network:
        fit = lambda n: fit_estimator(estimators[n], x, ys[n], x_val, ys_val[n])  # noqa: E731
        seconds = at_once(fit, estimators, threads)
        return {name: (estimators[name], {"fit_s": s}) for name, s in zip(estimators, seconds, strict=True)}
    out = {}
    for group in ensemble_groups(estimators, {name: y.shape[1] for name, y in ys.items()}):
        start = time.perf_counter()
        fit_ensemble(
            [estimators[n] for n in group], x, [ys[n] for n in group], x_val, [ys_val[n] for n in group]
        )
        share = (time.perf_counter() - start) / len(group)
        for name in group:
            out[name] = (estimators[name], {"fit_s": share, **_network_fit(estimators[name], len(group))})
    return {name: out[name] for name in chosen}


def _network_fit(estimator, ensemble: int) -> dict:
    return {
        "epochs": estimator.epochs_,
        "best_epoch": estimator.best_epoch_,
        "final_lr": estimator.final_lr_,
        "ensemble": ensemble,
    }


def refit_job(
    dof: int,
    direction: str,
    encoding: Encoding,
    pose_convention: str,
    families: list[FamilySettings],
    chosen: dict[str, dict],
    x,
    train_out,
    x_val,
    val_out,
    seed: int,
    threads: int = 1,
) -> dict[str, dict]:
    """{family: :func:`refit`} of one family, or of several ``outputs: multi`` networks trained together
    (:func:`refit_together`), from picklable arguments (the task is rebuilt from its DoF, direction, encoding
    and pose convention), for a worker process; ``chosen``: family -> component -> hyperparameters."""
    task = Task(CarmTable(dof, pose_convention=pose_convention), direction, encoding)
    if len(families) > 1:
        return refit_together(task, families, chosen, x, train_out, x_val, val_out, seed)
    return {
        families[0].name: refit(
            task, families[0], chosen[families[0].name], x, train_out, x_val, val_out, seed, threads
        )
    }


def refit_together(
    task: Task,
    families: list[FamilySettings],
    chosen: dict[str, dict],
    x,
    train_out,
    x_val,
    val_out,
    seed: int,
) -> dict[str, dict]:
    """Per family (``outputs: multi``; its components share one set of hyperparameters) one estimator fit on
    every component's targets side by side, each component answered by its columns (:class:`OutputSlice`);
    networks that can share an ensemble (an architecture, inputs of one width) train as one. fit_s and the
    epochs are the family's one fit's (fit_s shared out over the components and the ensemble's members)."""
    names = list(chosen[families[0].name])
    components = {c.name: c for c in task.components}
    ys = [task.targets(components[n], train_out) for n in names]
    widths = [y.shape[1] for y in ys]
    y, y_val = np.hstack(ys), np.hstack([task.targets(components[n], val_out) for n in names])
    estimators = {}
    for family in families:
        hyperparameters = [chosen[family.name][n] for n in names]
        if any(h != hyperparameters[0] for h in hyperparameters):
            raise ValueError(
                f"{family.name}: outputs: multi needs one set of hyperparameters for every component"
            )
        estimators[family.name] = make_estimator(family, hyperparameters[0], sum(widths), seed)
    fits = {}
    for family in families:
        if not family.network:
            seconds = fit_estimator(estimators[family.name], x, y, x_val, y_val)
            fits[family.name] = {"fit_s": seconds / len(names)}
    networks = [f.name for f in families if f.network]
    for group in same_inputs(networks, estimators, x):
        start = time.perf_counter()
        fit_ensemble([estimators[n] for n in group], x, [y] * len(group), x_val, [y_val] * len(group))
        seconds = (time.perf_counter() - start) / len(group)
        for name in group:
            fits[name] = {"fit_s": seconds / len(names), **_network_fit(estimators[name], len(group))}
    edges = np.concatenate([[0], np.cumsum(widths)])
    return {
        family.name: {
            n: (OutputSlice(estimators[family.name], int(edges[i]), int(edges[i + 1])), fits[family.name])
            for i, n in enumerate(names)
        }
        for family in families
    }


def same_inputs(names: list[str], estimators: dict, x) -> list[list[str]]:
    """The networks ``names`` grouped (first come, first grouped) so that each group can train as one
    ensemble: one architecture (:func:`can_share_ensemble`) and, after their PCAs, inputs of one width."""
    scaled = StandardScaler().fit_transform(x)
    width = {}
    for name in names:
        share = float(estimators[name].pca_variance)
        width[name] = PCA(share, svd_solver="full").fit(scaled).n_components_ if share < 1.0 else x.shape[1]
    groups: list[list[str]] = []
    for name in names:
        for group in groups:
            lead = group[0]
            if width[lead] == width[name] and can_share_ensemble([estimators[lead], estimators[name]]):
                group.append(name)
                break
        else:
            groups.append([name])
    return groups


def refit_groups(families: list[FamilySettings], chosen: dict[str, dict]) -> list[list[FamilySettings]]:
    """``families`` in order, the ``outputs: multi`` networks whose architectures agree (their first
    component's hyperparameters, :func:`can_share_ensemble`) grouped: each group is one refit job."""
    groups: list[list[FamilySettings]] = []
    for family in families:
        for group in groups:
            lead = group[0]
            if all(f.network and f.outputs == "multi" for f in (lead, family)) and can_share_ensemble(
                [_first(lead, chosen), _first(family, chosen)]
            ):
                group.append(family)
                break
        else:
            groups.append([family])
    return groups


def _first(family: FamilySettings, chosen: dict[str, dict]):
    """An estimator of ``family`` with its first component's chosen hyperparameters."""
    return make_estimator(family, next(iter(chosen[family.name].values())), 1, 0)


def network_pool(train: TrainSettings):
    """``train.network_workers`` spawned processes with ``train.torch_threads`` torch threads each (None for
    0: the networks refit in the stage's process), for :func:`refit_job` and :func:`refit_bundle_job`."""
    if train.network_workers == 0:
        return None
    import torch

    context = multiprocessing.get_context("spawn")  # not fork: the stage's process runs threads
    return context.Pool(train.network_workers, torch.set_num_threads, (train.torch_threads,))


def refit_bundle_job(
    tuned: KinematicsModel,
    family: FamilySettings,
    encoding: Encoding,
    train,
    val,
    seed: int,
    max_epochs=None,
    threads: int = 1,
) -> KinematicsModel:
    """:func:`refit_bundle` for ``tuned``'s DoF and direction with ``encoding``, from picklable arguments
    (the task is rebuilt), for a worker process."""
    task = Task(CarmTable(tuned.dof, pose_convention=tuned.pose_convention), tuned.direction, encoding)
    return refit_bundle(tuned, family, task, train, val, seed, max_epochs, threads)


def refitted(
    workers,
    tuned: KinematicsModel,
    family: FamilySettings,
    encoding: Encoding,
    frames,
    seed: int,
    max_epochs=None,
    threads: int = 1,
):
    """What returns ``tuned`` refit (:func:`refit_bundle_job`) on ``frames["train"]`` (validation
    ``frames["val"]``) with ``encoding`` (and ``max_epochs`` for networks): a network's refit runs on one of
    the ``workers`` processes (:func:`network_pool`) when there are any, the rest here and now (``threads``
    components at once)."""
    job = (tuned, family, encoding, frames["train"], frames["val"], seed, max_epochs, threads)
    if family.network and workers is not None:
        return workers.apply_async(refit_bundle_job, job).get
    model = refit_bundle_job(*job)
    return lambda: model


def refit_bundle(
    tuned: KinematicsModel,
    family: FamilySettings,
    task: Task,
    train: tuple[pd.DataFrame, pd.DataFrame],
    val: tuple[pd.DataFrame, pd.DataFrame],
    seed: int,
    max_epochs: int | None = None,
    threads: int = 1,
) -> KinematicsModel:
    """``tuned`` (a bundle of ``family``) with its chosen hyperparameters (networks: ``max_epochs`` instead
    when given) refit with :func:`refit` on other rows, for ``task`` (its encoding may differ from
    ``tuned``'s), ``threads`` components at once."""
    chosen = {}
    for name, d in tuned.details.items():
        chosen[name] = dict(d["hyperparameters"])
        if max_epochs is not None and family.network:
            chosen[name]["max_epochs"] = max_epochs
    x, x_val = task.features(train[0]), task.features(val[0])
    fitted = refit(task, family, chosen, x, train[1], x_val, val[1], seed, threads)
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
