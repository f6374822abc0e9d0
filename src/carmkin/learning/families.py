"""The model families' estimators, built from their declarations (``conf/model/NAME.yaml``).

A family's ``estimator`` names a callable (``_target_``) that Hydra's ``instantiate`` calls with the
family's other ``estimator`` keys, its hyperparameters (fixed and tuned) as keyword arguments, ``n_outputs``
(target columns of one component) and ``seed``; it returns a scikit-learn regressor. The callables below
are the paper's five families (Ridge, KNN, Random Forest, gradient boosting, the MLP with and without PCA)
and carmkin's kinematics-informed Ridge; :func:`standardized` builds any scikit-learn-style regressor named
in the conf, so a new family needs no code. One estimator per component; every one scales its inputs
itself (StandardScaler, and PCA for the MLP with ``pca_variance`` < 1), so the scaling is always fit on the
rows the estimator is fit on: the training subset, or a CV fold.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Mapping

from hydra.errors import InstantiationException
from hydra.utils import get_method, instantiate
from sklearn.base import BaseEstimator
from sklearn.ensemble import GradientBoostingRegressor, HistGradientBoostingRegressor, RandomForestRegressor
from sklearn.linear_model import Ridge
from sklearn.multioutput import MultiOutputRegressor
from sklearn.neighbors import KNeighborsRegressor
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import PolynomialFeatures, StandardScaler

from carmkin.choices import GBM_BOOSTERS
from carmkin.errors import CarmkinError, ConfigError, UnknownChoiceError
from carmkin.learning.settings import FamilySettings

#: The arguments every estimator callable takes besides the hyperparameters.
BUILD_ARGUMENTS = ("n_outputs", "seed")


def make_estimator(
    family: FamilySettings, hyperparameters: Mapping[str, object], n_outputs: int, seed: int
) -> BaseEstimator:
    """A fresh estimator of ``family`` with the given hyperparameters (fixed + tuned)."""
    return instantiate(
        dict(family.estimator), **hyperparameters, n_outputs=n_outputs, seed=seed, _convert_="all"
    )


def check_family(family: FamilySettings) -> None:
    """Refuse, before any work, a family whose estimator cannot be built from its declaration: a callable that
    cannot be imported, a hyperparameter (fixed, searched or reported by the paper) it does not take, or a
    value it refuses (one estimator is built with the fixed values, the paper's values and the first point of
    every search range). Raises ConfigError naming the family's key."""
    key = f"model.{family.name}"
    target = str(family.estimator["_target_"])
    module, _, name = target.rpartition(".")
    try:
        build = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError) as exc:
        raise ConfigError(
            f"{key}.estimator._target_", target, f"an importable callable ({first_line(exc)})"
        ) from None
    point = {name: first_value(spec) for name, spec in family.search.items()}
    for entry in family.paper:
        point |= {name: first_value(spec) for name, spec in entry.search.items()} | dict(entry.values)
    point |= dict(family.fixed) | ({"max_epochs": 1} if family.network else {})
    parameters = inspect.signature(build).parameters
    if not any(p.kind is p.VAR_KEYWORD for p in parameters.values()):
        unknown = sorted(set(point) - set(parameters))
        if unknown:
            raise ConfigError(
                key,
                unknown,
                f"hyperparameters that {target} takes: {sorted(set(parameters) - set(BUILD_ARGUMENTS))}",
            )
    try:
        make_estimator(family, point, 1, 0)
    except (InstantiationException, CarmkinError, TypeError, ValueError) as exc:
        raise ConfigError(key, point, f"values that {target} accepts ({first_line(exc)})") from None


def first_value(spec: Mapping) -> object:
    """The first point of a search range: its first choice, or its low end."""
    return spec["choices"][0] if spec["type"] == "categorical" else spec["low"]


def first_line(exc: BaseException) -> str:
    """The first line of the innermost cause of ``exc`` (Hydra wraps the callable's own error)."""
    while exc.__cause__ is not None:
        exc = exc.__cause__
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__


def ridge(*, alpha: float, n_outputs: int, seed: int) -> BaseEstimator:
    """Ridge on standardized features."""
    return make_pipeline(StandardScaler(), Ridge(alpha=float(alpha)))


def ridge_kin(*, alpha: float, degree: int, n_outputs: int, seed: int) -> BaseEstimator:
    """carmkin's kinematics-informed Ridge: polynomial products of the features up to ``degree``."""
    return make_pipeline(
        PolynomialFeatures(degree=int(degree), include_bias=False),
        StandardScaler(),
        Ridge(alpha=float(alpha)),
    )


def knn(*, n_neighbors: int, p: int, n_outputs: int, seed: int) -> BaseEstimator:
    """Distance-weighted k-nearest neighbours on standardized features (Minkowski ``p``)."""
    return make_pipeline(
        StandardScaler(), KNeighborsRegressor(n_neighbors=int(n_neighbors), weights="distance", p=int(p))
    )


def rf(
    *,
    n_estimators: int,
    max_features: float,
    min_samples_leaf: int,
    max_leaf_nodes: int | None,
    max_samples: float | None,
    n_jobs: int,
    n_outputs: int,
    seed: int,
) -> BaseEstimator:
    """A Random Forest on standardized features."""
    return make_pipeline(
        StandardScaler(),
        RandomForestRegressor(
            n_estimators=int(n_estimators),
            max_features=float(max_features),
            min_samples_leaf=int(min_samples_leaf),
            max_leaf_nodes=max_leaf_nodes,
            max_samples=max_samples,
            n_jobs=int(n_jobs),
            random_state=seed,
        ),
    )


#: The hyperparameters each booster of :func:`gradient_booster` reads.
BOOSTER_HYPERPARAMETERS = {
    "hist": ("learning_rate", "max_iter", "max_leaf_nodes", "l2_regularization"),
    "exact": ("learning_rate", "n_estimators", "max_depth", "subsample"),
    "lightgbm": ("learning_rate", "n_estimators", "max_depth", "subsample", "max_bin", "n_jobs"),
}


def gbm(*, booster: str, n_outputs: int, seed: int, **hyperparameters) -> BaseEstimator:
    """Gradient boosting on standardized features, one booster per target column
    (:func:`gradient_booster`); a hyperparameter the booster does not read is refused."""
    unknown = sorted(set(hyperparameters) - set(BOOSTER_HYPERPARAMETERS.get(booster, hyperparameters)))
    if unknown:
        raise TypeError(f"booster {booster!r} reads {list(BOOSTER_HYPERPARAMETERS[booster])}, not {unknown}")
    one = gradient_booster(booster, hyperparameters, seed)
    return make_pipeline(StandardScaler(), MultiOutputRegressor(one) if n_outputs > 1 else one)


def gradient_booster(kind: str, hp: Mapping[str, object], seed: int) -> BaseEstimator:
    """One booster. ``hist`` reads learning_rate, max_iter, max_leaf_nodes, l2_regularization; ``exact``
    reads learning_rate, n_estimators, max_depth and optionally subsample; ``lightgbm`` the same as
    ``exact`` plus max_bin and n_jobs (both required): LightGBM grown as scikit-learn's trees (every node
    split down to max_depth, 2^max_depth leaves, no regularisation, one sample per leaf at least) on up to
    max_bin bins per feature (``bench.gbm`` compares it with ``exact``)."""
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
            max_bin=int(hp["max_bin"]),
            min_child_samples=1,
            min_data_in_bin=1,
            min_child_weight=0.0,
            min_split_gain=0.0,
            reg_lambda=0.0,
            subsample=float(hp.get("subsample", 1.0)),
            subsample_freq=1 if float(hp.get("subsample", 1.0)) < 1 else 0,
            n_jobs=int(hp["n_jobs"]),
            deterministic=True,
            force_row_wise=True,
            random_state=seed,
            verbose=-1,
        )
    raise UnknownChoiceError("gbm booster (model.gbm.fixed.booster)", kind, GBM_BOOSTERS)


def mlp(
    *,
    hidden: list[int],
    dropout: list[float],
    lr: float,
    batch_size: int,
    max_epochs: int,
    patience: int,
    lr_patience: int,
    lr_factor: float,
    n_outputs: int,
    seed: int,
    pca_variance: float = 1.0,
) -> BaseEstimator:
    """The torch MLP (:class:`carmkin.learning.mlp.TorchMLPRegressor`); ``pca_variance`` < 1 puts PCA
    keeping that share of the variance on its standardized inputs (1.0: no PCA)."""
    from carmkin.learning.mlp import TorchMLPRegressor  # torch is imported only where an MLP is built

    return TorchMLPRegressor(
        hidden=tuple(hidden),
        dropout=tuple(dropout),
        lr=float(lr),
        batch_size=int(batch_size),
        max_epochs=int(max_epochs),
        patience=int(patience),
        lr_patience=int(lr_patience),
        lr_factor=float(lr_factor),
        pca_variance=float(pca_variance),
        seed=seed,
    )


def standardized(
    *,
    regressor: str,
    seed_argument: str | None,
    per_output: bool,
    n_outputs: int,
    seed: int,
    **hyperparameters,
) -> BaseEstimator:
    """Any scikit-learn-style regressor named by its dotted path (``regressor``), on standardized features,
    with the hyperparameters as its keyword arguments and the seed as ``seed_argument`` (None: it takes
    none); ``per_output``: one regressor per target column (for one that fits a single output)."""
    cls = get_method(regressor)
    seeded = {seed_argument: seed} if seed_argument else {}
    one = cls(**hyperparameters, **seeded)
    return make_pipeline(StandardScaler(), MultiOutputRegressor(one) if per_output and n_outputs > 1 else one)
