"""The model families: the paper's five (Ridge, KNN, Random Forest, gradient boosting, MLP,
the MLP also with PCA, in :mod:`carmkin.learning.mlp`) plus carmkin's kinematics-informed Ridge.
One estimator per component.

Every estimator scales its inputs itself (StandardScaler, and PCA for ``mlp_pca``), so the
scaling is always fit on the rows the estimator is fit on: the training subset, or a CV fold.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator
from sklearn.ensemble import GradientBoostingRegressor, HistGradientBoostingRegressor, RandomForestRegressor
from sklearn.linear_model import Ridge
from sklearn.multioutput import MultiOutputRegressor
from sklearn.neighbors import KNeighborsRegressor
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import PolynomialFeatures, StandardScaler
from threadpoolctl import ThreadpoolController

from carmkin.choices import FAMILY_LABELS, GBM_BOOSTERS, MLP_FAMILIES
from carmkin.errors import UnknownChoiceError


def make_estimator(
    family: str, hyperparameters: Mapping[str, object], n_outputs: int, seed: int
) -> BaseEstimator:
    """A fresh estimator of ``family`` with the given hyperparameters (fixed + tuned)."""
    hp = dict(hyperparameters)
    if family == "ridge":
        return make_pipeline(StandardScaler(), Ridge(alpha=float(hp["alpha"])))
    if family == "ridge_kin":
        return make_pipeline(
            PolynomialFeatures(degree=int(hp["degree"]), include_bias=False),
            StandardScaler(),
            Ridge(alpha=float(hp["alpha"])),
        )
    if family == "knn":
        return make_pipeline(
            StandardScaler(),
            KNeighborsRegressor(
                n_neighbors=int(hp["n_neighbors"]), weights="distance", p=int(hp.get("p", 2))
            ),
        )
    if family == "rf":
        return make_pipeline(
            StandardScaler(),
            RandomForestRegressor(
                n_estimators=int(hp["n_estimators"]),
                max_features=float(hp["max_features"]),
                min_samples_leaf=int(hp["min_samples_leaf"]),
                max_leaf_nodes=hp.get("max_leaf_nodes"),
                max_samples=hp.get("max_samples"),
                n_jobs=int(hp.get("n_jobs", 1)),
                random_state=seed,
            ),
        )
    if family == "gbm":
        booster = gradient_booster(hp, seed)
        return make_pipeline(StandardScaler(), MultiOutputRegressor(booster) if n_outputs > 1 else booster)
    if family in MLP_FAMILIES:
        from carmkin.learning.mlp import TorchMLPRegressor  # torch is imported only where an MLP is built

        return TorchMLPRegressor(
            hidden=tuple(hp["hidden"]),
            dropout=tuple(hp["dropout"]),
            lr=float(hp["lr"]),
            batch_size=int(hp["batch_size"]),
            max_epochs=int(hp["max_epochs"]),
            patience=int(hp["patience"]),
            lr_patience=int(hp["lr_patience"]),
            lr_factor=float(hp["lr_factor"]),
            pca_variance=float(hp.get("pca_variance", 1.0)),
            seed=seed,
        )
    raise UnknownChoiceError("model family", family, FAMILY_LABELS)


def gradient_booster(hp: Mapping[str, object], seed: int) -> BaseEstimator:
    """One booster of the gbm family. ``hist`` (default) reads learning_rate, max_iter, max_leaf_nodes,
    l2_regularization; ``exact`` reads learning_rate, n_estimators, max_depth and optionally subsample;
    ``lightgbm`` the same as ``exact`` plus max_bin and n_jobs: LightGBM grown as scikit-learn's trees
    (every node split down to max_depth, 2^max_depth leaves, no regularisation, one sample per leaf at
    least) on up to max_bin bins per feature (``bench.gbm`` compares it with ``exact``)."""
    kind = str(hp.get("booster", "hist"))
    if kind == "hist":
        return HistGradientBoostingRegressor(
            learning_rate=float(hp["learning_rate"]),
            max_iter=int(hp["max_iter"]),
            max_leaf_nodes=int(hp["max_leaf_nodes"]),
            l2_regularization=float(hp["l2_regularization"]),
            early_stopping=False,
            random_state=seed,
        )
    if kind == "exact":
        return GradientBoostingRegressor(
            learning_rate=float(hp["learning_rate"]),
            n_estimators=int(hp["n_estimators"]),
            max_depth=int(hp["max_depth"]),
            subsample=float(hp.get("subsample", 1.0)),
            random_state=seed,
        )
    if kind == "lightgbm":
        from lightgbm import LGBMRegressor

        depth = int(hp["max_depth"])
        return LGBMRegressor(
            n_estimators=int(hp["n_estimators"]),
            learning_rate=float(hp["learning_rate"]),
            max_depth=depth,
            num_leaves=2**depth,
            max_bin=int(hp.get("max_bin", 65535)),
            min_child_samples=1,
            min_data_in_bin=1,
            min_child_weight=0.0,
            min_split_gain=0.0,
            reg_lambda=0.0,
            subsample=float(hp.get("subsample", 1.0)),
            subsample_freq=1 if float(hp.get("subsample", 1.0)) < 1 else 0,
            n_jobs=int(hp.get("n_jobs", 1)),
            deterministic=True,
            force_row_wise=True,
            random_state=seed,
            verbose=-1,
        )
    raise UnknownChoiceError("gbm booster", kind, GBM_BOOSTERS)


#: The hyperparameter whose values a study of these families evaluates from one fit (first k trees).
STAGED = {"gbm": "n_estimators", "rf": "n_estimators"}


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
    return time.perf_counter() - start


def predict(estimator: BaseEstimator, x: np.ndarray) -> np.ndarray:
    """(N, k) predictions (one OpenMP thread for scikit-learn, as in :func:`fit_estimator`)."""
    with _openmp().limit(limits=1, user_api="openmp"):
        out = np.asarray(estimator.predict(x), dtype=float)
    return out.reshape(len(x), -1)


class KinematicsModel:
    """A fitted mapping for one DoF and direction: one estimator per component, decoded to file units.

    ``predict`` takes the input columns (joints for FK, tx..rz for IK) and returns the
    output columns (tx..rz for FK, joint codes for IK) in m and degrees.
    """

    def __init__(
        self,
        dof: int,
        direction: str,
        encoding,
        family: str,
        estimators: dict[str, BaseEstimator],
        details: dict[str, dict],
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

    def predict(self, inputs: pd.DataFrame) -> pd.DataFrame:
        return self.predict_features(self.task.features(inputs), inputs.index)

    def predict_features(self, x: np.ndarray, index) -> pd.DataFrame:
        """Decoded predictions (file units) from already encoded features."""
        return pd.DataFrame(
            {c.name: self.task.decode(c, predict(self.estimators[c.name], x)) for c in self.task.components},
            index=index,
        )

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_task"] = None  # rebuilt from the URDF on first use
        return state


def load_model(path: Path) -> KinematicsModel:
    """A model bundle written by the ``train`` stage, set to predict in one thread."""
    import joblib  # a bundle of an MLP family imports carmkin.learning.mlp (and torch) as it unpickles

    return joblib.load(path).single_threaded()
