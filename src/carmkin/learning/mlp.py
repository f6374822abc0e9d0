"""The MLP families' estimator: a torch network with the paper's early stopping and learning-rate schedule."""

from __future__ import annotations

import copy
from collections.abc import Callable

import numpy as np
import torch
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.decomposition import PCA
from sklearn.preprocessing import StandardScaler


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

    fits_with_validation = True  # :func:`carmkin.learning.models.fit_estimator` passes the validation rows

    def __init__(
        self,
        hidden=(256, 128, 64),
        dropout=(0.3, 0.2, 0.0),
        lr=1e-3,
        batch_size=32,
        max_epochs=300,
        patience=30,
        lr_patience=20,
        lr_factor=0.9,
        pca_variance=1.0,
        seed=0,
    ):
        self.hidden, self.dropout, self.lr, self.batch_size = hidden, dropout, lr, batch_size
        self.max_epochs, self.patience, self.lr_patience, self.lr_factor = (
            max_epochs,
            patience,
            lr_patience,
            lr_factor,
        )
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
        self.pca_ = (
            PCA(n_components=self.pca_variance, svd_solver="full").fit(self.scaler_.transform(x))
            if self.pca_variance < 1.0
            else None
        )
        self.y_mean_, self.y_std_ = y.mean(axis=0), y.std(axis=0) + 1e-12
        xt, xv = self._prepare(x), self._prepare(x_val)
        yt = torch.as_tensor((y - self.y_mean_) / self.y_std_, dtype=torch.float32, device=self.device_)
        yv = torch.as_tensor((y_val - self.y_mean_) / self.y_std_, dtype=torch.float32, device=self.device_)
        self.net_ = self._network(xt.shape[1], yt.shape[1]).to(self.device_)
        optimiser = torch.optim.Adam(self.net_.parameters(), lr=self.lr)
        schedule = torch.optim.lr_scheduler.ReduceLROnPlateau(
            optimiser, factor=self.lr_factor, patience=self.lr_patience
        )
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
