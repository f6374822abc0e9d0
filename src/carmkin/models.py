"""The model families: the paper's five (Ridge, KNN, Random Forest, gradient boosting, MLP,
the MLP also with PCA) plus carmkin's kinematics-informed Ridge. One estimator per component.

Every estimator scales its inputs itself (StandardScaler, and PCA for ``mlp_pca``), so the
scaling is always fit on the rows the estimator is fit on: the training subset, or a CV fold.
"""

from __future__ import annotations

import copy
import functools
import time
from collections.abc import Callable, Mapping

import numpy as np
import torch
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.decomposition import PCA
from sklearn.ensemble import HistGradientBoostingRegressor, RandomForestRegressor
from sklearn.linear_model import Ridge
from sklearn.multioutput import MultiOutputRegressor
from sklearn.neighbors import KNeighborsRegressor
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import PolynomialFeatures, StandardScaler
from threadpoolctl import ThreadpoolController

from carmkin.errors import UnknownChoiceError

FAMILY_LABELS = {
    "ridge": "Ridge",
    "knn": "k-nearest neighbours (distance-weighted)",
    "rf": "Random Forest",
    "gbm": "Gradient boosting (scikit-learn HistGradientBoostingRegressor)",
    "mlp": "MLP (torch)",
    "mlp_pca": "MLP with PCA on the inputs (torch)",
    "ridge_kin": "kinematics-informed Ridge (carmkin: sin/cos features, polynomial degree 3)",
}
PAPER_FAMILIES = ("ridge", "knn", "rf", "gbm", "mlp", "mlp_pca")


def torch_device() -> torch.device:
    """CUDA when present, CPU otherwise."""
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


class TorchMLPRegressor(BaseEstimator, RegressorMixin):
    """Fully connected ReLU network trained with Adam on MSE, scikit-learn style.

    Inputs (and PCA when ``pca_variance`` < 1) and targets are standardized on the fit rows.
    With a validation set, training stops after ``patience`` epochs without improvement of the
    validation loss and keeps the best weights; the learning rate is multiplied by
    ``lr_factor`` after ``lr_patience`` stagnant epochs (the paper's schedule). Without one,
    10% of the fit rows (seeded) serve as the validation set.
    """

    def __init__(self, hidden=(256, 128, 64), dropout=(0.3, 0.2, 0.0), lr=1e-3, batch_size=32, max_epochs=300,
                 patience=30, lr_patience=20, lr_factor=0.9, pca_variance=1.0, seed=0):
        self.hidden, self.dropout, self.lr, self.batch_size = hidden, dropout, lr, batch_size
        self.max_epochs, self.patience, self.lr_patience, self.lr_factor = max_epochs, patience, lr_patience, lr_factor
        self.pca_variance, self.seed = pca_variance, seed

    def _network(self, n_in: int, n_out: int) -> torch.nn.Sequential:
        layers: list[torch.nn.Module] = []
        dropout = list(self.dropout) + [0.0] * len(self.hidden)
        for width, rate in zip(self.hidden, dropout):
            layers += [torch.nn.Linear(n_in, width), torch.nn.ReLU()]
            if rate > 0:
                layers.append(torch.nn.Dropout(rate))
            n_in = width
        layers.append(torch.nn.Linear(n_in, n_out))
        return torch.nn.Sequential(*layers)

    def _prepare(self, x: np.ndarray) -> torch.Tensor:
        z = self.scaler_.transform(x)
        if self.pca_ is not None:
            z = self.pca_.transform(z)
        return torch.as_tensor(z, dtype=torch.float32, device=self.device_)

    def fit(self, x, y, x_val=None, y_val=None, on_epoch: Callable[[int, float], None] | None = None):
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float).reshape(len(x), -1)
        if x_val is None:
            order = np.random.default_rng(self.seed).permutation(len(x))
            n_val = max(1, len(x) // 10)
            x, y, x_val, y_val = x[order[n_val:]], y[order[n_val:]], x[order[:n_val]], y[order[:n_val]]
        x_val = np.asarray(x_val, dtype=float)
        y_val = np.asarray(y_val, dtype=float).reshape(len(x_val), -1)
        torch.manual_seed(self.seed)
        self.device_ = torch_device()
        self.scaler_ = StandardScaler().fit(x)
        self.pca_ = PCA(n_components=self.pca_variance, svd_solver="full").fit(self.scaler_.transform(x)) \
            if self.pca_variance < 1.0 else None
        self.y_mean_, self.y_std_ = y.mean(axis=0), y.std(axis=0) + 1e-12
        xt, xv = self._prepare(x), self._prepare(x_val)
        yt = torch.as_tensor((y - self.y_mean_) / self.y_std_, dtype=torch.float32, device=self.device_)
        yv = torch.as_tensor((y_val - self.y_mean_) / self.y_std_, dtype=torch.float32, device=self.device_)
        self.net_ = self._network(xt.shape[1], yt.shape[1]).to(self.device_)
        optimiser = torch.optim.Adam(self.net_.parameters(), lr=self.lr)
        schedule = torch.optim.lr_scheduler.ReduceLROnPlateau(optimiser, factor=self.lr_factor,
                                                              patience=self.lr_patience)
        generator = torch.Generator(device="cpu").manual_seed(self.seed)
        best, best_state, stale = np.inf, None, 0
        self.epochs_ = 0
        for epoch in range(self.max_epochs):
            self.net_.train()
            for batch in torch.randperm(len(xt), generator=generator).split(int(self.batch_size)):
                optimiser.zero_grad()
                loss = torch.nn.functional.mse_loss(self.net_(xt[batch]), yt[batch])
                loss.backward()
                optimiser.step()
            val_loss = self._loss(xv, yv)
            schedule.step(val_loss)
            self.epochs_ = epoch + 1
            if on_epoch is not None:
                on_epoch(epoch, val_loss)
            if val_loss < best - 1e-12:
                best, best_state, stale = val_loss, copy.deepcopy(self.net_.state_dict()), 0
            else:
                stale += 1
                if stale >= self.patience:
                    break
        if best_state is not None:
            self.net_.load_state_dict(best_state)
        self.best_val_loss_ = best
        return self

    def _loss(self, x: torch.Tensor, y: torch.Tensor) -> float:
        self.net_.eval()
        with torch.no_grad():
            return float(torch.nn.functional.mse_loss(self.net_(x), y))

    def predict(self, x):
        x = np.asarray(x, dtype=float)
        self.net_.eval()
        with torch.no_grad():
            z = self.net_(self._prepare(x)).cpu().numpy().astype(float)
        out = z * self.y_std_ + self.y_mean_
        return out[:, 0] if out.shape[1] == 1 else out

    def __getstate__(self):
        state = self.__dict__.copy()
        if "net_" in state:  # keep models loadable on CPU-only machines
            state["net_"] = state["net_"].to("cpu")
            state["device_"] = torch.device("cpu")
        return state


def make_estimator(family: str, hyperparameters: Mapping[str, object], n_outputs: int, seed: int) -> BaseEstimator:
    """A fresh estimator of ``family`` with the given hyperparameters (fixed + tuned)."""
    hp = dict(hyperparameters)
    if family == "ridge":
        return make_pipeline(StandardScaler(), Ridge(alpha=float(hp["alpha"])))
    if family == "ridge_kin":
        return make_pipeline(PolynomialFeatures(degree=int(hp["degree"]), include_bias=False), StandardScaler(),
                             Ridge(alpha=float(hp["alpha"])))
    if family == "knn":
        return make_pipeline(StandardScaler(), KNeighborsRegressor(n_neighbors=int(hp["n_neighbors"]),
                                                                   weights="distance", p=int(hp.get("p", 2))))
    if family == "rf":
        return make_pipeline(StandardScaler(), RandomForestRegressor(
            n_estimators=int(hp["n_estimators"]), max_features=float(hp["max_features"]),
            min_samples_leaf=int(hp["min_samples_leaf"]), max_leaf_nodes=hp.get("max_leaf_nodes"),
            max_samples=hp.get("max_samples"), n_jobs=int(hp.get("n_jobs", 1)), random_state=seed))
    if family == "gbm":
        booster = HistGradientBoostingRegressor(
            learning_rate=float(hp["learning_rate"]), max_iter=int(hp["max_iter"]),
            max_leaf_nodes=int(hp["max_leaf_nodes"]), l2_regularization=float(hp["l2_regularization"]),
            early_stopping=False, random_state=seed)
        return make_pipeline(StandardScaler(), MultiOutputRegressor(booster) if n_outputs > 1 else booster)
    if family in ("mlp", "mlp_pca"):
        return TorchMLPRegressor(hidden=tuple(hp["hidden"]), dropout=tuple(hp["dropout"]), lr=float(hp["lr"]),
                                 batch_size=int(hp["batch_size"]), max_epochs=int(hp["max_epochs"]),
                                 patience=int(hp["patience"]), lr_patience=int(hp["lr_patience"]),
                                 lr_factor=float(hp["lr_factor"]), pca_variance=float(hp.get("pca_variance", 1.0)),
                                 seed=seed)
    raise UnknownChoiceError("model family", family, FAMILY_LABELS)


@functools.cache
def _openmp() -> ThreadpoolController:
    """One controller per process: ``threadpool_limits()`` rescans the loaded libraries (~1 ms a call)."""
    return ThreadpoolController()


def fit_estimator(estimator: BaseEstimator, x: np.ndarray, y: np.ndarray, x_val=None, y_val=None,
                  on_epoch=None) -> float:
    """Fit (MLPs early-stop on the validation rows when given); return the fit time in s.

    scikit-learn runs with one OpenMP thread (Random Forest still uses ``n_jobs`` threads):
    its OpenMP runtime and the one Pinocchio loads spin against each other otherwise, which
    made gradient boosting 30x slower on small data here, for a 15% gain on large data.
    """
    start = time.perf_counter()
    y = y[:, 0] if y.shape[1] == 1 else y
    if isinstance(estimator, TorchMLPRegressor):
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

    def __init__(self, dof: int, direction: str, encoding, family: str, estimators: dict[str, BaseEstimator],
                 details: dict[str, dict]):
        self.dof, self.direction, self.encoding, self.family = dof, direction, encoding, family
        self.estimators, self.details = estimators, details
        self._task = None

    @property
    def task(self):
        if self._task is None:
            from carmkin.encoding import Task
            from carmkin.robot import CarmTable

            self._task = Task(CarmTable(self.dof), self.direction, self.encoding)
        return self._task

    def single_threaded(self) -> KinematicsModel:
        """Predict in one thread (``n_jobs = 1``, e.g. the Random Forest's): one row costs about 10x less
        without the thread pool, batches about the same. Returns self."""
        for estimator in self.estimators.values():
            for _, step in getattr(estimator, "steps", [(None, estimator)]):
                if getattr(step, "n_jobs", None) not in (None, 1):
                    step.n_jobs = 1
        return self

    def predict(self, inputs):
        import pandas as pd

        x = self.task.features(inputs)
        return pd.DataFrame({c.name: self.task.decode(c, predict(self.estimators[c.name], x))
                             for c in self.task.components}, index=inputs.index)

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_task"] = None  # rebuilt from the URDF on first use
        return state
