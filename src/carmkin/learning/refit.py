"""Refitting, the one service every learning stage uses: each component's estimator fit on training rows with
its chosen hyperparameters (networks of one architecture as one vectorised ensemble), assembled into a
:class:`KinematicsModel`.

- :func:`refit`: the pure fit of one family's components (``outputs: multi`` families:
  :func:`refit_together`);
- :class:`Refits`: a stage's refits as futures of models: the networks on ``train.network_workers`` spawned
  processes (the pool it owns), the rest here and now, networks first;
- :func:`first_fit_groups`: the one greedy grouping (ensembles, multi-output networks trained together).
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator
from sklearn.decomposition import PCA
from sklearn.preprocessing import StandardScaler

from carmkin.kinematics.robot import CarmTable
from carmkin.learning.encoding import Task
from carmkin.learning.families import make_estimator
from carmkin.learning.mlp import can_share_ensemble, fit_ensemble
from carmkin.learning.models import ComponentRecord, Fit, KinematicsModel, OutputSlice, at_once, fit_estimator
from carmkin.learning.settings import Encoding, FamilySettings, TrainSettings


@dataclass(frozen=True)
class Rows:
    """A task's encoded training inputs and output frame, and its validation rows (networks stop early on
    them)."""

    x: np.ndarray
    train_out: pd.DataFrame
    x_val: np.ndarray
    val_out: pd.DataFrame

    @classmethod
    def of(cls, task: Task, train: tuple[pd.DataFrame, pd.DataFrame], val: tuple[pd.DataFrame, pd.DataFrame]):
        """The rows of (inputs, outputs) frames ``train`` and ``val``, encoded for ``task``."""
        return cls(task.features(train[0]), train[1], task.features(val[0]), val[1])


class Fitted(NamedTuple):
    """One component's fitted estimator and its :class:`Fit`."""

    estimator: BaseEstimator | OutputSlice
    fit: Fit


def first_fit_groups(items: Sequence, joins: Callable[[object, object], bool]) -> list[list]:
    """``items`` in order, each put in the first group whose first item it ``joins`` (else a new group)."""
    groups: list[list] = []
    for item in items:
        for group in groups:
            if joins(group[0], item):
                group.append(item)
                break
        else:
            groups.append([item])
    return groups


def _network_fit(estimator, fit_s: float, ensemble: int) -> Fit:
    parameters = sum(p.numel() for p in estimator.net_.parameters() if p.requires_grad)
    return Fit(fit_s, estimator.epochs_, estimator.best_epoch_, estimator.final_lr_, ensemble, parameters)


def refit(
    task: Task,
    family: FamilySettings,
    hyperparameters: Mapping[str, dict],
    rows: Rows,
    seed: int,
    threads: int = 1,
) -> dict[str, Fitted]:
    """Each component of ``hyperparameters`` (component -> values) of one family fit on
    ``rows``: network components that share an architecture and a target width train as one vectorised
    ensemble (:func:`carmkin.learning.mlp.fit_ensemble`; fit_s is the ensemble's time over its members), the
    others ``threads`` components at once (:func:`carmkin.learning.models.at_once`; fit_s: each fit's
    wall time). An ``outputs: multi`` family: :func:`refit_together`."""
    if family.outputs == "multi":
        return refit_together(task, [family], {family.name: hyperparameters}, rows, seed)[family.name]
    components = {c.name: c for c in task.components}
    ys = {name: task.targets(components[name], rows.train_out) for name in hyperparameters}
    ys_val = {name: task.targets(components[name], rows.val_out) for name in hyperparameters}
    estimators = {
        name: make_estimator(family, values, ys[name].shape[1], seed)
        for name, values in hyperparameters.items()
    }
    if not family.network:
        fit = lambda n: fit_estimator(estimators[n], rows.x, ys[n], rows.x_val, ys_val[n])  # noqa: E731
        seconds = at_once(fit, estimators, threads)
        return {name: Fitted(estimators[name], Fit(s)) for name, s in zip(estimators, seconds, strict=True)}
    out = {}
    def shareable(a: str, b: str) -> bool:
        return ys[a].shape[1] == ys[b].shape[1] and can_share_ensemble([estimators[a], estimators[b]])

    for group in first_fit_groups(list(estimators), shareable):
        start = time.perf_counter()
        members = [estimators[n] for n in group]
        fit_ensemble(members, rows.x, [ys[n] for n in group], rows.x_val, [ys_val[n] for n in group])
        share = (time.perf_counter() - start) / len(group)
        for name in group:
            out[name] = Fitted(estimators[name], _network_fit(estimators[name], share, len(group)))
    return {name: out[name] for name in hyperparameters}


def refit_together(
    task: Task,
    families: Sequence[FamilySettings],
    hyperparameters: Mapping[str, Mapping[str, dict]],
    rows: Rows,
    seed: int,
) -> dict[str, dict[str, Fitted]]:
    """Per family (``outputs: multi``; its components share one set of hyperparameters; ``hyperparameters``:
    family -> component -> values) one estimator fit on every component's targets side by side, each
    component answered by its columns (:class:`OutputSlice`); networks that can share an ensemble (an
    architecture, inputs of one width) train as one. fit_s and the epochs are the family's one fit's (fit_s
    shared out over the components and the ensemble's members)."""
    names = list(hyperparameters[families[0].name])
    components = {c.name: c for c in task.components}
    ys = [task.targets(components[n], rows.train_out) for n in names]
    widths = [y.shape[1] for y in ys]
    y, y_val = np.hstack(ys), np.hstack([task.targets(components[n], rows.val_out) for n in names])
    estimators = {}
    for family in families:
        values = [hyperparameters[family.name][n] for n in names]
        if any(v != values[0] for v in values):
            raise ValueError(
                f"{family.name}: outputs: multi needs one set of hyperparameters for every component"
            )
        estimators[family.name] = make_estimator(family, values[0], sum(widths), seed)
    fits = {}
    for family in families:
        if not family.network:
            seconds = fit_estimator(estimators[family.name], rows.x, y, rows.x_val, y_val)
            fits[family.name] = Fit(seconds / len(names))
    networks = [f.name for f in families if f.network]
    for group in _same_inputs(networks, estimators, rows.x):
        start = time.perf_counter()
        members = [estimators[n] for n in group]
        fit_ensemble(members, rows.x, [y] * len(group), rows.x_val, [y_val] * len(group))
        seconds = (time.perf_counter() - start) / len(group)
        for name in group:
            fits[name] = _network_fit(estimators[name], seconds / len(names), len(group))
    edges = np.concatenate([[0], np.cumsum(widths)])
    return {
        family.name: {
            n: Fitted(
                OutputSlice(estimators[family.name], int(edges[i]), int(edges[i + 1])), fits[family.name]
            )
            for i, n in enumerate(names)
        }
        for family in families
    }


def _same_inputs(names: list[str], estimators: dict, x) -> list[list[str]]:
    """The networks ``names`` grouped so that each group can train as one ensemble: one architecture
    (:func:`can_share_ensemble`) and, after their PCAs, inputs of one width."""
    scaled = StandardScaler().fit_transform(x)
    width = {}
    for name in names:
        share = float(estimators[name].pca_variance)
        width[name] = PCA(share, svd_solver="full").fit(scaled).n_components_ if share < 1.0 else x.shape[1]
    def joins(a: str, b: str) -> bool:
        return width[a] == width[b] and can_share_ensemble([estimators[a], estimators[b]])

    return first_fit_groups(names, joins)


def trained_together(
    families: Sequence[FamilySettings], hyperparameters: Mapping
) -> list[list[FamilySettings]]:
    """``families`` in order, the ``outputs: multi`` networks whose architectures agree (their first
    component's hyperparameters, :func:`can_share_ensemble`) grouped: each group is one refit job."""

    def first(family: FamilySettings):
        return make_estimator(family, next(iter(hyperparameters[family.name].values())), 1, 0)

    def joins(lead: FamilySettings, family: FamilySettings) -> bool:
        multi = all(f.network and f.outputs == "multi" for f in (lead, family))
        return multi and can_share_ensemble([first(lead), first(family)])

    return first_fit_groups(list(families), joins)


@dataclass(frozen=True)
class RefitJob:
    """One refit, picklable for a worker process: a family (or ``outputs: multi`` networks trained together)
    of one DoF and direction, each component's record (its hyperparameters are fit), the rows, the model
    seed and the components fit at once."""

    dof: int
    direction: str
    encoding: Encoding
    pose_convention: str
    families: tuple[FamilySettings, ...]
    records: Mapping[str, Mapping[str, ComponentRecord]]
    rows: Rows
    seed: int
    threads: int = 1

    @property
    def network(self) -> bool:
        return self.families[0].network


def run_job(job: RefitJob) -> dict[str, KinematicsModel]:
    """{family: its refit model} of ``job`` (the task rebuilt from the DoF, direction, encoding and pose
    convention)."""
    task = Task(CarmTable(job.dof, pose_convention=job.pose_convention), job.direction, job.encoding)
    hyperparameters = {
        name: {c: record.hyperparameters for c, record in per.items()} for name, per in job.records.items()
    }
    if len(job.families) > 1:
        fitted = refit_together(task, job.families, hyperparameters, job.rows, job.seed)
    else:
        family = job.families[0]
        fitted = {
            family.name: refit(task, family, hyperparameters[family.name], job.rows, job.seed, job.threads)
        }
    return {name: assemble(task, name, job.records[name], fits) for name, fits in fitted.items()}


def assemble(
    task: Task, family: str, records: Mapping[str, ComponentRecord], fitted: Mapping[str, Fitted]
) -> KinematicsModel:
    """The model of ``family`` for ``task``: each component's fitted estimator, its record with its fit."""
    return KinematicsModel(
        task.robot.dof,
        task.direction,
        task.encoding,
        family,
        {name: f.estimator for name, f in fitted.items()},
        {name: dataclasses.replace(records[name], fit=f.fit) for name, f in fitted.items()},
        task.robot.pose_convention,
    )


def network_first(families: Sequence[FamilySettings]) -> list[FamilySettings]:
    """The networks first, uncapped ones first among them (their refits, the longest, start on the workers
    while the stage fits the others); otherwise in the given order."""
    return sorted(families, key=_first)


def _first(family: FamilySettings) -> tuple[bool, bool]:
    return not family.network, family.epoch_cap


class Refits:
    """A stage's refits, as futures of :class:`KinematicsModel`: a network's refit runs on one of
    ``train.network_workers`` spawned processes (``train.torch_threads`` torch threads each; the pool starts
    with the first network and ends with the block), every other refit here and now, ``train.fit_threads``
    components at once (the same models either way, tested)::

        with Refits(train) as refits:
            future = refits.retrain(tuned, family, frames, seed)
    """

    def __init__(self, train: TrainSettings):
        self.train = train
        self._pool = None

    def __enter__(self) -> Refits:
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None

    def _workers(self):
        if self._pool is None:
            import torch

            context = multiprocessing.get_context("spawn")  # not fork: the stage's process runs threads
            self._pool = context.Pool(
                self.train.network_workers, torch.set_num_threads, (self.train.torch_threads,)
            )
        return self._pool

    def submit(self, job: RefitJob) -> dict[str, Future]:
        """{family: future of its refit model} of ``job``."""
        whole: Future = Future()
        if job.network and self.train.network_workers > 0:
            self._workers().apply_async(
                run_job, (job,), callback=whole.set_result, error_callback=whole.set_exception
            )
        else:
            whole.set_result(run_job(job))
        return {family.name: _part(whole, family.name) for family in job.families}

    def job(
        self,
        tuned: KinematicsModel,
        family: FamilySettings,
        frames: Mapping[str, tuple[pd.DataFrame, pd.DataFrame]],
        seed: int,
        encoding: Encoding | None = None,
        overrides: Mapping[str, object] | None = None,
        components: Sequence[str] | None = None,
    ) -> RefitJob:
        """The refit of ``tuned`` (a model of ``family``) on ``frames["train"]`` (validation
        ``frames["val"]``) with its hyperparameters (``overrides`` replacing some), with ``encoding``
        (default: its own), of every component or of ``components``."""
        encoding = encoding or tuned.encoding
        task = Task(CarmTable(tuned.dof, pose_convention=tuned.pose_convention), tuned.direction, encoding)
        records = {
            name: dataclasses.replace(record, hyperparameters={**record.hyperparameters, **(overrides or {})})
            for name, record in tuned.details.items()
            if components is None or name in components
        }
        rows = Rows.of(task, frames["train"], frames["val"])
        return RefitJob(
            tuned.dof,
            tuned.direction,
            encoding,
            tuned.pose_convention,
            (family,),
            {family.name: records},
            rows,
            seed,
            self.train.fit_threads,
        )

    def retrain(self, tuned: KinematicsModel, family: FamilySettings, frames, seed: int, **options) -> Future:
        """The future of :meth:`job`'s refit model (``options``: its ``encoding``, ``overrides``,
        ``components``)."""
        return self.submit(self.job(tuned, family, frames, seed, **options))[family.name]

    def submit_all(self, jobs: Sequence[RefitJob]) -> list[dict[str, Future]]:
        """:meth:`submit` of every job, the networks' first (:func:`network_first`); in the order given."""
        futures: dict[int, dict[str, Future]] = {}
        for position in sorted(range(len(jobs)), key=lambda k: _first(jobs[k].families[0])):
            futures[position] = self.submit(jobs[position])
        return [futures[position] for position in range(len(jobs))]


def _part(whole: Future, name: str) -> Future:
    """A future of ``whole``'s result's entry ``name``."""
    part: Future = Future()

    def done(future: Future) -> None:
        if future.exception() is not None:
            part.set_exception(future.exception())
        else:
            part.set_result(future.result()[name])

    whole.add_done_callback(done)
    return part


def done(model: KinematicsModel) -> Future:
    """A future already holding ``model`` (a trained model beside refits)."""
    future: Future = Future()
    future.set_result(model)
    return future
