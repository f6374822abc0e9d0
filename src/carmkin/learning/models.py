"""Fitting, predicting and bundling the families' estimators (built by :mod:`carmkin.learning.families`):
staged tree predictions, fits and predictions with one OpenMP thread, and :class:`KinematicsModel`, one
estimator per component decoded to file units."""

from __future__ import annotations

import dataclasses
import functools
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator
from sklearn.ensemble import GradientBoostingRegressor, RandomForestRegressor
from sklearn.multioutput import MultiOutputRegressor
from threadpoolctl import ThreadpoolController


def staged_predictions(estimator: BaseEstimator, x: np.ndarray, counts) -> dict[int, np.ndarray]:
    """{k: (N, outputs) predictions of the model made of the first k trees} of a fitted Random Forest or
    ``exact``/``lightgbm`` booster (bare, in a pipeline, or one per output in MultiOutputRegressor).
    Exactly the predictions of that model fitted with ``n_estimators = k`` and the same seed: boosting adds
    one tree at a time, and a forest's first k trees draw the same seeds (tested)."""
    steps = getattr(estimator, "steps", [(None, estimator)])
    *scalers, (_, last) = steps
    for _, step in scalers:
        x = step.transform(x)
    models = getattr(last, "estimators_", None) if isinstance(last, MultiOutputRegressor) else [last]
    with _openmp().limit(limits=1, user_api="openmp"):
        columns = [_staged(model, x, sorted(counts)) for model in models]
    return {k: np.column_stack([c[k] for c in columns]) for k in counts}


def _staged(model, x: np.ndarray, counts: list[int]) -> dict[int, np.ndarray]:
    if isinstance(model, RandomForestRegressor):
        total, out, done = np.zeros(len(x)), {}, 0
        x32 = np.ascontiguousarray(x, dtype=np.float32)  # as the forest predicts
        for k in counts:
            for tree in model.estimators_[done:k]:
                total += tree.predict(x32, check_input=False)
            done = k
            out[k] = total / k
        return out
    if isinstance(model, GradientBoostingRegressor):
        wanted = set(counts)
        return {i + 1: p for i, p in enumerate(model.staged_predict(x)) if i + 1 in wanted}
    return {k: model.predict(x, num_iteration=k) for k in counts}  # LightGBM


@functools.cache
def _openmp() -> ThreadpoolController:
    """One controller per process: ``threadpool_limits()`` rescans the loaded libraries (~1 ms a call)."""
    return ThreadpoolController()


def at_once(function, items, threads: int) -> list:
    """``[function(item) for item in items]``, ``threads`` items at a time in threads (scikit-learn's,
    LightGBM's and torch's fits release the GIL), each thread's OpenMP work on one thread; item k's result
    does not depend on ``threads``."""
    items = list(items)
    if threads <= 1 or len(items) <= 1:
        return [function(item) for item in items]

    def one(item):
        with _openmp().limit(limits=1, user_api="openmp"):  # OpenMP's thread count is per thread
            return function(item)

    with ThreadPoolExecutor(threads) as pool:
        return list(pool.map(one, items))


def fit_estimator(
    estimator: BaseEstimator, x: np.ndarray, y: np.ndarray, x_val=None, y_val=None, on_epoch=None
) -> float:
    """Fit (MLPs early-stop on the validation rows when given); return the fit time in s.

    scikit-learn runs with one OpenMP thread (Random Forest still uses ``n_jobs`` threads):
    its OpenMP runtime and the one Pinocchio loads spin against each other otherwise, which
    made gradient boosting 30x slower on small data here, for a 15% gain on large data.
    """
    start = time.perf_counter()
    y = y[:, 0] if y.shape[1] == 1 else y
    if getattr(estimator, "fits_with_validation", False):  # the torch MLP: early stopping on x_val, y_val
        estimator.fit(x, y, x_val, y_val, on_epoch=on_epoch)
    else:
        with _openmp().limit(limits=1, user_api="openmp"):
            estimator.fit(x, y)
        for forest in _forests(estimator):
            # a forest's threads add their trees' predictions in the order they finish: the sum's last bits
            # then vary from run to run. Its fit does not depend on n_jobs; one job predicts in tree order.
            forest.set_params(n_jobs=1)
    return time.perf_counter() - start


def _forests(estimator: BaseEstimator) -> list[RandomForestRegressor]:
    """The Random Forests in ``estimator`` (bare, the last step of a pipeline, or one per output)."""
    last = getattr(estimator, "steps", [(None, estimator)])[-1][1]
    models = getattr(last, "estimators_", []) if isinstance(last, MultiOutputRegressor) else [last]
    return [model for model in models if isinstance(model, RandomForestRegressor)]


def predict(estimator: BaseEstimator, x: np.ndarray) -> np.ndarray:
    """(N, k) predictions (one OpenMP thread for scikit-learn, as in :func:`fit_estimator`)."""
    with _openmp().limit(limits=1, user_api="openmp"):
        out = np.asarray(estimator.predict(x), dtype=float)
    return out.reshape(len(x), -1)


class OutputSlice:
    """One component's columns ``start:stop`` of an estimator fit on every component's targets at once (a
    family with ``outputs: multi``); the components of one model share the estimator."""

    def __init__(self, estimator: BaseEstimator, start: int, stop: int):
        self.estimator, self.start, self.stop = estimator, start, stop

    def predict(self, x: np.ndarray) -> np.ndarray:
        return predict(self.estimator, x)[:, self.start : self.stop]


@dataclass(frozen=True)
class Fit:
    """One component's refit: its wall time in s (an ensemble's or a shared estimator's shared out) and, for
    networks, the epochs run, the 1-based best epoch, the final learning rate, the ensemble's size and the
    trainable parameters of one member."""

    fit_s: float
    epochs: int | None = None
    best_epoch: int | None = None
    final_lr: float | None = None
    ensemble: int | None = None
    parameters: int | None = None

    def as_dict(self) -> dict:
        """fit_s, and the network fields where there are any."""
        fields = dataclasses.asdict(self)
        return fields if self.epochs is not None else {"fit_s": self.fit_s}


@dataclass(frozen=True)
class ComponentRecord:
    """How one component's model was chosen and fitted: its hyperparameters and the source of each, the best
    CV MSE of its study (None without one), the study's trials, where the values come from (``source``), the
    training rows and its refit (None before it)."""

    hyperparameters: dict
    sources: dict
    cv_mse: float | None
    n_trials: int
    trials_complete: int
    trials_pruned: int
    source: str
    n_train: int
    fit: Fit | None = None

    def as_dict(self) -> dict:
        """The record as the train stage's summary writes it (the fit's fields flat)."""
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "fit"}
        return fields | (self.fit.as_dict() if self.fit is not None else {})


class KinematicsModel:
    """A fitted mapping for one DoF and direction: one estimator per component, decoded to file units.

    ``predict`` takes the input columns (joints for FK, tx..rz for IK) and returns the
    output columns (tx..rz for FK, joint codes for IK) in m and degrees. ``details``: per component, how its
    estimator was chosen and fitted (:class:`ComponentRecord`).
    """

    def __init__(
        self,
        dof: int,
        direction: str,
        encoding,
        family: str,
        estimators: dict[str, BaseEstimator],
        details: dict[str, ComponentRecord],
        pose_convention: str = "zyx",
    ):
        self.dof, self.direction, self.encoding, self.family = dof, direction, encoding, family
        self.estimators, self.details, self.pose_convention = estimators, details, pose_convention
        self._task = None

    @property
    def task(self):
        if self._task is None:
            from carmkin.kinematics.robot import CarmTable
            from carmkin.learning.encoding import Task

            self._task = Task(
                CarmTable(self.dof, pose_convention=self.pose_convention), self.direction, self.encoding
            )
        return self._task

    def __sklearn_is_fitted__(self) -> bool:
        """Built from fitted estimators (for scikit-learn's inspection tools)."""
        return True

    def single_threaded(self) -> KinematicsModel:
        """Predict in one thread (``n_jobs = 1``, e.g. the Random Forest's): one row costs about 10x less
        without the thread pool, batches about the same. Returns self."""
        for estimator in self.estimators.values():
            for _, step in getattr(estimator, "steps", [(None, estimator)]):
                if getattr(step, "n_jobs", None) not in (None, 1):
                    step.n_jobs = 1
        return self

    def predict(self, inputs: pd.DataFrame, threads: int = 1) -> pd.DataFrame:
        return self.predict_features(self.task.features(inputs), inputs.index, threads)

    def predict_features(self, x: np.ndarray, index, threads: int = 1) -> pd.DataFrame:
        """Decoded predictions (file units) from already encoded features, ``threads`` estimators at once
        (:func:`at_once`: the same predictions as one; an estimator shared by several components,
        :class:`OutputSlice`, predicts once)."""
        bases = {}
        for c in self.task.components:
            estimator = self.estimators[c.name]
            base = estimator.estimator if isinstance(estimator, OutputSlice) else estimator
            bases.setdefault(id(base), base)
        outs = dict(zip(bases, at_once(lambda base: predict(base, x), bases.values(), threads)))
        columns = {}
        for c in self.task.components:
            estimator = self.estimators[c.name]
            if isinstance(estimator, OutputSlice):
                out = outs[id(estimator.estimator)][:, estimator.start : estimator.stop]
            else:
                out = outs[id(estimator)]
            columns[c.name] = self.task.decode(c, out)
        return pd.DataFrame(columns, index=index)

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_task"] = None  # rebuilt from the URDF on first use
        return state


def trained_families(summary: Path) -> tuple[str, ...]:
    """The families a ``train`` stage trained, in its conf order, read from its summary (``training.json``):
    the later stages take every family the models folder holds, not the params' list."""
    import json

    return tuple(json.loads(summary.read_text())["families"])


def load_model(path: Path) -> KinematicsModel:
    """A model bundle written by the ``train`` stage, set to predict in one thread."""
    import joblib  # a bundle of an MLP family imports carmkin.learning.mlp (and torch) as it unpickles

    return joblib.load(path).single_threaded()
