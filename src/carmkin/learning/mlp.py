"""The MLP families' estimator: a torch network with the paper's early stopping and learning-rate schedule,
and the trainer that fits several such networks at once as one vectorised ensemble.

:func:`fit_ensemble` trains K independent networks of one architecture (the per-component models of
one DoF, direction and family) in one batched model: every layer's weights are a (K, in, out)
tensor, each member draws its own mini-batch order and dropout masks from its own generators,
and has its own Adam state, learning rate, plateau schedule and early stopping. Nothing couples
the members, so each follows exactly the trajectory it would alone (``fit`` of one estimator is
the same trainer with K = 1; ``tests/test_models.py`` checks a member against a network trained
alone to float tolerance). What is shared is the per-operation overhead that dominates small
networks at batch 32 on a CPU; to keep it small, all parameters of the members are one tensor (Adam is a
few operations on it) and the backward pass is written out (``tests/test_models.py`` checks it against
autograd, and a trained network against torch.optim.Adam).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.decomposition import PCA
from sklearn.preprocessing import StandardScaler

#: Adam's constants (torch's defaults).
BETAS, EPS = (0.9, 0.999), 1e-8
#: ReduceLROnPlateau's default relative threshold: an epoch improves below best * (1 - 1e-4).
PLATEAU_THRESHOLD = 1e-4
#: Dropout masks are drawn for this many steps' rows at a time (per member and layer).
MASK_CHUNK_STEPS = 64
#: Hyperparameters that must be equal for networks to train in one ensemble (the rest may differ; members with
#: different ``pca_variance`` each read their own inputs, which must then be as wide).
SHARED = ("hidden", "dropout", "batch_size", "max_epochs")


def torch_device() -> torch.device:
    """CUDA when present, CPU otherwise."""
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


class TorchMLPRegressor(BaseEstimator, RegressorMixin):
    """Fully connected ReLU network trained with Adam on MSE, scikit-learn style.

    Inputs (and PCA when ``pca_variance`` < 1) and targets are standardized on the fit rows.
    With a validation set, training stops after ``patience`` epochs without improvement of the
    validation loss and keeps the best weights; the learning rate is multiplied by
    ``lr_factor`` after ``lr_patience`` stagnant epochs (the paper's schedule). Without one,
    10% of the fit rows (seeded) serve as the validation set. After ``fit``: ``epochs_`` run,
    ``best_epoch_`` (1-based), ``final_lr_``, ``best_val_loss_``.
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

    def network(self, n_in: int, n_out: int) -> torch.nn.Sequential:
        """A freshly initialised network (torch's default initialisation, seeded by ``seed``)."""
        torch.manual_seed(self.seed)
        layers: list[torch.nn.Module] = []
        for width, rate in zip(self.hidden, self.dropout_rates):
            layers += [torch.nn.Linear(n_in, width), torch.nn.ReLU()]
            if rate > 0:
                layers.append(torch.nn.Dropout(rate))
            n_in = width
        layers.append(torch.nn.Linear(n_in, n_out))
        return torch.nn.Sequential(*layers)

    @property
    def dropout_rates(self) -> list[float]:
        """One rate per hidden layer (missing ones 0)."""
        return [float(r) for r in (list(self.dropout) + [0.0] * len(self.hidden))[: len(self.hidden)]]

    def adopt(self, fit: MemberFit) -> TorchMLPRegressor:
        """Take one trained member's state (:func:`fit_ensemble`'s result for this estimator) as this
        estimator's fitted attributes. Returns self."""
        self.scaler_, self.pca_, self.device_ = fit.scaler, fit.pca, fit.device
        self.y_mean_, self.y_std_, self.net_ = fit.y_mean, fit.y_std, fit.net
        self.epochs_, self.best_epoch_ = fit.epochs, fit.best_epoch
        self.final_lr_, self.best_val_loss_ = fit.final_lr, fit.best_val_loss
        return self

    def fit(self, x, y, x_val=None, y_val=None, on_epoch: Callable[[int, float], None] | None = None):
        if x_val is None:
            x = np.asarray(x, dtype=float)
            order = np.random.default_rng(self.seed).permutation(len(x))
            n_val = max(1, len(x) // 10)
            y = np.asarray(y, dtype=float).reshape(len(x), -1)
            x, y, x_val, y_val = x[order[n_val:]], y[order[n_val:]], x[order[:n_val]], y[order[:n_val]]
        callback = None if on_epoch is None else (lambda member, epoch, loss: on_epoch(epoch, loss))
        fit_ensemble([self], x, [y], x_val, [y_val], on_epoch=callback)
        return self

    def predict(self, x):
        x = np.asarray(x, dtype=float)
        self.net_.eval()
        with torch.no_grad():
            z = (
                self.net_(prepare_inputs(self.scaler_, self.pca_, x, self.device_))
                .cpu()
                .numpy()
                .astype(float)
            )
        out = z * self.y_std_ + self.y_mean_
        return out[:, 0] if out.shape[1] == 1 else out

    def __getstate__(self):
        state = self.__dict__.copy()
        if "net_" in state:  # keep models loadable on CPU-only machines
            state["net_"] = state["net_"].to("cpu")
            state["device_"] = torch.device("cpu")
        return state


def can_share_ensemble(estimators: Sequence[TorchMLPRegressor]) -> bool:
    """Whether the estimators agree on every :data:`SHARED` hyperparameter."""
    first = estimators[0].get_params()
    return all(all(np.array_equal(e.get_params()[key], first[key]) for key in SHARED) for e in estimators[1:])


class _Members:
    """The active members' parameters in one (K, P) tensor, each layer's (K, in, out) weight and (K, out)
    bias a view of it, and their Adam state of the same shape; sliced when members stop. One tensor keeps
    the per-step overhead (which dominates small networks at batch 32 on a CPU) to a few operations."""

    def __init__(self, weights: list[torch.Tensor], biases: list[torch.Tensor]):
        self.shapes = [tuple(w.shape[1:]) for w in weights]
        self.flat = torch.cat([t.reshape(len(t), -1) for pair in zip(weights, biases) for t in pair], 1)
        self.first = torch.zeros_like(self.flat)
        self.second = torch.zeros_like(self.flat)

    def layers(self, flat: torch.Tensor | None = None) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """(weight (K, in, out), bias (K, out)) views per layer (of ``flat``, default: the members')."""
        flat = self.flat if flat is None else flat
        out, offset = [], 0
        for n_in, n_out in self.shapes:
            w = flat[:, offset : offset + n_in * n_out].view(len(flat), n_in, n_out)
            offset += n_in * n_out
            out.append((w, flat[:, offset : offset + n_out]))
            offset += n_out
        return out

    def keep(self, rows: torch.Tensor) -> None:
        self.flat, self.first, self.second = self.flat[rows], self.first[rows], self.second[rows]

    def adam(self, grad: torch.Tensor, lr: torch.Tensor, step: int) -> None:
        """One Adam step (torch's update rule, no weight decay) with a learning rate per member."""
        b1, b2 = BETAS
        self.first.mul_(b1).add_(grad, alpha=1 - b1)
        self.second.mul_(b2).addcmul_(grad, grad, value=1 - b2)
        denom = self.second.sqrt().div_((1 - b2**step) ** 0.5).add_(EPS)
        self.flat.addcdiv_(self.first * lr.unsqueeze(1), denom, value=-1.0 / (1 - b1**step))


def _forward(members: _Members, x: torch.Tensor, masks: list[torch.Tensor | None]) -> list[torch.Tensor]:
    """Every layer's output for (K, B, n_in) inputs, the last one the (K, B, n_out) prediction: hidden layers
    ReLU, then times their ``masks`` (scaled keep masks; None: no dropout)."""
    h, outputs = x, []
    layers = members.layers()
    for layer, (w, b) in enumerate(layers):
        h = torch.baddbmm(b.unsqueeze(1), h, w)
        if layer < len(layers) - 1:
            h = torch.relu(h)
            if masks[layer] is not None:
                h = h * masks[layer]
        outputs.append(h)
    return outputs


def _gradient(
    members: _Members, x: torch.Tensor, outputs: list[torch.Tensor], masks: list, target: torch.Tensor
) -> torch.Tensor:
    """(K, P) gradient of the sum over members of each member's mean squared error (no coupling), by
    backpropagation through :func:`_forward`'s ``outputs`` written out (what autograd computes)."""
    layers = members.layers()
    inputs = [x, *outputs[:-1]]
    g = (outputs[-1] - target) * (2.0 / (target.shape[1] * target.shape[2]))
    parts: list[torch.Tensor] = []
    for layer in range(len(layers) - 1, -1, -1):
        parts += [g.sum(1), torch.bmm(inputs[layer].transpose(1, 2), g).flatten(1)]
        if layer > 0:
            g = torch.bmm(g, layers[layer][0].transpose(1, 2))
            if masks[layer - 1] is not None:
                g = g * masks[layer - 1]
            g = g * (inputs[layer] > 0)  # the ReLU's gradient (a kept unit's output is positive)
    return torch.cat(parts[::-1], 1)


def _keep_masks(rate: float, rows: int, width: int, generators: list[torch.Generator]) -> torch.Tensor:
    """(K, rows, width) dropout keep-masks, one draw per member from its own generator."""
    return torch.stack([torch.rand(rows, width, generator=g, device=g.device) >= rate for g in generators])


class _Progress:
    """One member's epochs: early stopping on the validation loss (``patience`` epochs without an
    improvement) and torch's ``ReduceLROnPlateau`` rule (mode min, relative threshold, no cooldown)."""

    def __init__(self, patience: int, lr_patience: int):
        self.patience, self.lr_patience = patience, lr_patience
        self.best, self.schedule_best = np.inf, np.inf
        self.stale = self.bad = self.epochs = self.best_epoch = 0

    def end_epoch(self, loss: float) -> tuple[bool, bool, bool]:
        """(improved: keep these weights, reduce the learning rate, stop) after an epoch's loss."""
        self.epochs += 1
        reduce = False
        if loss < self.schedule_best * (1 - PLATEAU_THRESHOLD):
            self.schedule_best, self.bad = loss, 0
        else:
            self.bad += 1
            if self.bad > self.lr_patience:
                reduce, self.bad = True, 0
        improved = loss < self.best - 1e-12
        if improved:
            self.best, self.stale, self.best_epoch = loss, 0, self.epochs
        else:
            self.stale += 1
        return improved, reduce, not improved and self.stale >= self.patience


def prepare_inputs(scaler: StandardScaler, pca: PCA | None, x: np.ndarray, device) -> torch.Tensor:
    """``x`` standardized (then projected by ``pca``) as a float32 tensor on ``device``."""
    z = scaler.transform(x)
    if pca is not None:
        z = pca.transform(z)
    return torch.as_tensor(z, dtype=torch.float32, device=device)


@dataclass(frozen=True)
class MemberFit:
    """What training leaves of one network (:meth:`TorchMLPRegressor.adopt` takes it): the input scaler and
    PCA (None: none), the target's mean and SD, the network with its best weights, the epochs run, the
    1-based best epoch, the final learning rate and the best validation loss."""

    scaler: StandardScaler
    pca: PCA | None
    device: torch.device
    y_mean: np.ndarray
    y_std: np.ndarray
    net: torch.nn.Sequential
    epochs: int
    best_epoch: int
    final_lr: float
    best_val_loss: float


class _Ensemble:
    """K networks of one architecture trained as one batched model (the module's docstring): the setup in
    ``__init__``, then :meth:`train` epoch by epoch, then :meth:`fits`."""

    def __init__(self, estimators, x, ys, x_val, ys_val):
        if not can_share_ensemble(estimators):
            raise ValueError(f"networks of one ensemble must agree on {SHARED}")
        self.estimators, first = list(estimators), estimators[0]
        x, x_val = np.asarray(x, dtype=float), np.asarray(x_val, dtype=float)
        self.device = device = torch_device()
        self.scaler = StandardScaler().fit(x)
        self.pcas = {
            share: PCA(n_components=share, svd_solver="full").fit(self.scaler.transform(x))
            if share < 1.0
            else None
            for share in dict.fromkeys(float(e.pca_variance) for e in estimators)
        }
        self.y_mean, self.y_std, targets, val_targets = [], [], [], []
        for y, y_val in zip(ys, ys_val):
            y = np.asarray(y, dtype=float).reshape(len(x), -1)
            mean, std = y.mean(axis=0), y.std(axis=0) + 1e-12
            self.y_mean.append(mean)
            self.y_std.append(std)
            targets.append((y - mean) / std)
            val_targets.append((np.asarray(y_val, dtype=float).reshape(len(x_val), -1) - mean) / std)
        self.xt, self.xv = self._inputs(x, x_val)
        self.yt = torch.as_tensor(np.stack(targets), dtype=torch.float32, device=device)  # (K, N, n_out)
        self.yv = torch.as_tensor(np.stack(val_targets), dtype=torch.float32, device=device)
        self.nets = [e.network(self.xt.shape[-1], self.yt.shape[2]).to(device) for e in estimators]
        self.linear = [[m for m in net if isinstance(m, torch.nn.Linear)] for net in self.nets]
        depth = len(self.linear[0])
        self.members = _Members(
            [torch.stack([layers[i].weight.detach().T for layers in self.linear]) for i in range(depth)],
            [torch.stack([layers[i].bias.detach() for layers in self.linear]) for i in range(depth)],
        )
        self.order_rng = [torch.Generator(device="cpu").manual_seed(e.seed) for e in estimators]
        self.dropout_rng = [torch.Generator(device=device).manual_seed(e.seed) for e in estimators]
        self.rates, self.batch = first.dropout_rates, int(first.batch_size)
        self.lr = torch.tensor([float(e.lr) for e in estimators], device=device)
        self.progress = [_Progress(e.patience, e.lr_patience) for e in estimators]
        self.best_state: list[torch.Tensor | None] = [None] * len(estimators)
        self.active = list(range(len(estimators)))
        self.y_active, self.y_val_active = self.yt, self.yv
        self.x_active, self.x_val_active = self.xt, (self.xv if self.xv.dim() == 3 else None)
        self.step = 0

    def _inputs(self, x: np.ndarray, x_val: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        """One (N, in) input for every member, or (K, N, in) when their PCAs differ."""
        prepared = {
            share: tuple(prepare_inputs(self.scaler, pca, rows, self.device) for rows in (x, x_val))
            for share, pca in self.pcas.items()
        }
        if len({inputs.shape[1] for inputs, _ in prepared.values()}) > 1:
            raise ValueError(f"networks of one ensemble must read inputs of one width; PCA keeps {prepared}")
        if len(prepared) == 1:
            return next(iter(prepared.values()))
        shares = [float(e.pca_variance) for e in self.estimators]
        return tuple(torch.stack([prepared[share][i] for share in shares]) for i in (0, 1))

    def train(self, on_epoch: Callable[[int, int, float], None] | None) -> None:
        """Every epoch until each member stops (early stopping) or ``max_epochs``."""
        for epoch in range(int(self.estimators[0].max_epochs)):
            self._epoch()
            if not self._validate(epoch, on_epoch):
                break

    def _epoch(self) -> None:
        """One pass of every active member over its own order of the training rows."""
        members, batch, rates, active = self.members, self.batch, self.rates, self.active
        n_rows = self.yt.shape[1]
        orders = torch.stack([torch.randperm(n_rows, generator=self.order_rng[m]) for m in active])
        orders = orders.to(self.device)
        for chunk in range(0, n_rows, MASK_CHUNK_STEPS * batch):
            chunk_rows = min(MASK_CHUNK_STEPS * batch, n_rows - chunk)
            # dropout keep-masks for the chunk's rows, one draw per member and layer
            chunk_masks = [
                None
                if rate == 0
                else _keep_masks(rate, chunk_rows, w.shape[2], [self.dropout_rng[m] for m in active])
                for rate, (w, _) in zip(rates, members.layers()[:-1])
            ]
            for start in range(chunk, chunk + chunk_rows, batch):
                rows = orders[:, start : start + batch]  # (K, B)
                part = slice(start - chunk, start - chunk + rows.shape[1])
                masks = [
                    None if mask is None else mask[:, part] / (1 - rate)
                    for mask, rate in zip(chunk_masks, rates)
                ]
                x_active = self.x_active
                inputs = (
                    self.xt[rows]
                    if x_active.dim() == 2
                    else torch.gather(x_active, 1, rows.unsqueeze(2).expand(-1, -1, x_active.shape[2]))
                )
                outputs = _forward(members, inputs, masks)
                target = torch.gather(self.y_active, 1, rows.unsqueeze(2).expand(-1, -1, self.yt.shape[2]))
                self.step += 1
                members.adam(_gradient(members, inputs, outputs, masks, target), self.lr[active], self.step)

    def _validate(self, epoch: int, on_epoch) -> bool:
        """The active members' validation losses after ``epoch``: keep improved weights, reduce learning
        rates, drop the members that stop. Whether any member is still active."""
        active = self.active
        with torch.no_grad():
            val_inputs = (
                self.xv.expand(len(active), -1, -1) if self.x_val_active is None else self.x_val_active
            )
            val_out = _forward(self.members, val_inputs, [None] * len(self.rates))[-1]
            val_loss = ((val_out - self.y_val_active) ** 2).mean(dim=(1, 2)).cpu().numpy()
        stopped = []
        for slot, m in enumerate(active):
            loss_m = float(val_loss[slot])
            if on_epoch is not None:
                on_epoch(m, epoch, loss_m)
            improved, reduce, stop = self.progress[m].end_epoch(loss_m)
            if reduce:
                self.lr[m] *= float(self.estimators[m].lr_factor)
            if improved:
                self.best_state[m] = self.members.flat[slot : slot + 1].clone()
            if stop:
                stopped.append(slot)
        if stopped:
            keep = [slot for slot in range(len(active)) if slot not in stopped]
            self.active = [active[slot] for slot in keep]
            if not self.active:
                return False
            kept = torch.tensor(keep, device=self.device)
            self.members.keep(kept)
            self.y_active, self.y_val_active = self.y_active[kept], self.y_val_active[kept]
            if self.x_active.dim() == 3:
                self.x_active, self.x_val_active = self.x_active[kept], self.x_val_active[kept]
        return True

    def fits(self) -> list[MemberFit]:
        """Each member's :class:`MemberFit`, its network holding its best weights."""
        out = []
        for m, estimator in enumerate(self.estimators):
            if self.best_state[m] is not None:
                with torch.no_grad():
                    for layer, (w, b) in zip(self.linear[m], self.members.layers(self.best_state[m])):
                        layer.weight.copy_(w[0].T)
                        layer.bias.copy_(b[0])
            progress = self.progress[m]
            out.append(
                MemberFit(
                    self.scaler,
                    self.pcas[float(estimator.pca_variance)],
                    self.device,
                    self.y_mean[m],
                    self.y_std[m],
                    self.nets[m],
                    progress.epochs,
                    progress.best_epoch,
                    float(self.lr[m]),
                    progress.best,
                )
            )
        return out


def fit_ensemble(
    estimators: Sequence[TorchMLPRegressor],
    x: np.ndarray,
    ys: Sequence[np.ndarray],
    x_val: np.ndarray,
    ys_val: Sequence[np.ndarray],
    on_epoch: Callable[[int, int, float], None] | None = None,
) -> list[TorchMLPRegressor]:
    """Fit ``estimators`` (one per target of ``ys``, all on the inputs ``x``) as one vectorised ensemble;
    each adopts its own result (:meth:`TorchMLPRegressor.adopt`) and ends as if fitted alone (its ``net_``
    holds its best weights). ``on_epoch(member, epoch, val)`` is called for each member's epochs. Returns
    the estimators."""
    ensemble = _Ensemble(estimators, x, ys, x_val, ys_val)
    ensemble.train(on_epoch)
    return [estimator.adopt(fit) for estimator, fit in zip(estimators, ensemble.fits())]
