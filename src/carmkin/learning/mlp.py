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

    def _prepare(self, x: np.ndarray) -> torch.Tensor:
        z = self.scaler_.transform(x)
        if self.pca_ is not None:
            z = self.pca_.transform(z)
        return torch.as_tensor(z, dtype=torch.float32, device=self.device_)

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
            z = self.net_(self._prepare(x)).cpu().numpy().astype(float)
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


def fit_ensemble(
    estimators: Sequence[TorchMLPRegressor],
    x: np.ndarray,
    ys: Sequence[np.ndarray],
    x_val: np.ndarray,
    ys_val: Sequence[np.ndarray],
    on_epoch: Callable[[int, int, float], None] | None = None,
) -> list[TorchMLPRegressor]:
    """Fit ``estimators`` (one per target of ``ys``, all on the inputs ``x``) as one vectorised ensemble;
    each ends as if fitted alone (its ``net_`` holds its best weights). ``on_epoch(member, epoch, val)``
    is called for each member's epochs. Returns the estimators."""
    if not can_share_ensemble(estimators):
        raise ValueError(f"networks of one ensemble must agree on {SHARED}")
    first = estimators[0]
    x, x_val = np.asarray(x, dtype=float), np.asarray(x_val, dtype=float)
    device = torch_device()
    scaler = StandardScaler().fit(x)
    pcas = {
        share: PCA(n_components=share, svd_solver="full").fit(scaler.transform(x)) if share < 1.0 else None
        for share in dict.fromkeys(float(e.pca_variance) for e in estimators)
    }
    targets, val_targets = [], []
    for estimator, y, y_val in zip(estimators, ys, ys_val):
        y = np.asarray(y, dtype=float).reshape(len(x), -1)
        estimator.scaler_, estimator.pca_ = scaler, pcas[float(estimator.pca_variance)]
        estimator.device_ = device
        estimator.y_mean_, estimator.y_std_ = y.mean(axis=0), y.std(axis=0) + 1e-12
        targets.append((y - estimator.y_mean_) / estimator.y_std_)
        val_targets.append(
            (np.asarray(y_val, dtype=float).reshape(len(x_val), -1) - estimator.y_mean_) / estimator.y_std_
        )
    # one (N, in) input for every member, or (K, N, in) when their PCAs differ
    own = {share: next(e for e in estimators if float(e.pca_variance) == share) for share in pcas}
    prepared = {share: (e._prepare(x), e._prepare(x_val)) for share, e in own.items()}
    if len({inputs.shape[1] for inputs, _ in prepared.values()}) > 1:
        raise ValueError(f"networks of one ensemble must read inputs of one width; PCA keeps {prepared}")
    if len(prepared) == 1:
        xt, xv = next(iter(prepared.values()))
    else:
        xt = torch.stack([prepared[float(e.pca_variance)][0] for e in estimators])
        xv = torch.stack([prepared[float(e.pca_variance)][1] for e in estimators])
    yt = torch.as_tensor(np.stack(targets), dtype=torch.float32, device=device)  # (K, N, n_out)
    yv = torch.as_tensor(np.stack(val_targets), dtype=torch.float32, device=device)
    nets = [e.network(xt.shape[-1], yt.shape[2]).to(device) for e in estimators]
    linear = [[m for m in net if isinstance(m, torch.nn.Linear)] for net in nets]
    members = _Members(
        [torch.stack([layers[i].weight.detach().T for layers in linear]) for i in range(len(linear[0]))],
        [torch.stack([layers[i].bias.detach() for layers in linear]) for i in range(len(linear[0]))],
    )
    k_all = len(estimators)
    order_rng = [torch.Generator(device="cpu").manual_seed(e.seed) for e in estimators]
    dropout_rng = [torch.Generator(device=device).manual_seed(e.seed) for e in estimators]
    rates = first.dropout_rates
    lr = torch.tensor([float(e.lr) for e in estimators], device=device)
    progress = [_Progress(e.patience, e.lr_patience) for e in estimators]
    best_state: list[torch.Tensor | None] = [None] * k_all
    active = list(range(k_all))
    y_active, y_val_active = yt, yv
    x_active, x_val_active = xt, (xv if xv.dim() == 3 else None)
    step = 0
    batch = int(first.batch_size)
    for epoch in range(int(first.max_epochs)):
        n_rows = yt.shape[1]
        orders = torch.stack([torch.randperm(n_rows, generator=order_rng[m]) for m in active]).to(device)
        for chunk in range(0, n_rows, MASK_CHUNK_STEPS * batch):
            chunk_rows = min(MASK_CHUNK_STEPS * batch, n_rows - chunk)
            # dropout keep-masks for the chunk's rows, one draw per member and layer
            chunk_masks = [
                None
                if rate == 0
                else _keep_masks(rate, chunk_rows, w.shape[2], [dropout_rng[m] for m in active])
                for rate, (w, _) in zip(rates, members.layers()[:-1])
            ]
            for start in range(chunk, chunk + chunk_rows, batch):
                rows = orders[:, start : start + batch]  # (K, B)
                part = slice(start - chunk, start - chunk + rows.shape[1])
                masks = [
                    None if mask is None else mask[:, part] / (1 - rate)
                    for mask, rate in zip(chunk_masks, rates)
                ]
                inputs = (
                    xt[rows]
                    if x_active.dim() == 2
                    else torch.gather(x_active, 1, rows.unsqueeze(2).expand(-1, -1, x_active.shape[2]))
                )
                outputs = _forward(members, inputs, masks)
                target = torch.gather(y_active, 1, rows.unsqueeze(2).expand(-1, -1, yt.shape[2]))
                step += 1
                members.adam(_gradient(members, inputs, outputs, masks, target), lr[active], step)
        with torch.no_grad():
            val_inputs = xv.expand(len(active), -1, -1) if x_val_active is None else x_val_active
            val_out = _forward(members, val_inputs, [None] * len(rates))[-1]
            val_loss = ((val_out - y_val_active) ** 2).mean(dim=(1, 2)).cpu().numpy()
        stopped = []
        for slot, m in enumerate(active):
            loss_m = float(val_loss[slot])
            if on_epoch is not None:
                on_epoch(m, epoch, loss_m)
            improved, reduce, stop = progress[m].end_epoch(loss_m)
            if reduce:
                lr[m] *= float(estimators[m].lr_factor)
            if improved:
                best_state[m] = members.flat[slot : slot + 1].clone()
            if stop:
                stopped.append(slot)
        if stopped:
            keep = [slot for slot in range(len(active)) if slot not in stopped]
            active = [active[slot] for slot in keep]
            if not active:
                break
            kept = torch.tensor(keep, device=device)
            members.keep(kept)
            y_active, y_val_active = y_active[kept], y_val_active[kept]
            if x_active.dim() == 3:
                x_active, x_val_active = x_active[kept], x_val_active[kept]
    for m, estimator in enumerate(estimators):
        if best_state[m] is not None:
            with torch.no_grad():
                for layer, (w, b) in zip(linear[m], members.layers(best_state[m])):
                    layer.weight.copy_(w[0].T)
                    layer.bias.copy_(b[0])
        estimator.net_ = nets[m]
        estimator.epochs_, estimator.best_epoch_ = progress[m].epochs, progress[m].best_epoch
        estimator.final_lr_, estimator.best_val_loss_ = float(lr[m]), progress[m].best
    return list(estimators)
