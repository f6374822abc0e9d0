"""Optuna tuning: one study per (DoF, direction, family, component), 5-fold CV MSE on training rows.

Studies live in an Optuna storage (``tuning.storage``: an SQLite file by default, any
SQLAlchemy URL); a rerun loads the study and only runs the trials still missing. A study's
name carries a hash of everything that defines it (search space, fixed settings, encoding,
CV settings, training data), so a changed setting starts a new study instead of resuming a
stale one. Each study is an MLflow run with one nested run per trial.
"""

from __future__ import annotations

import functools
import hashlib
import json
import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import optuna
from sklearn.model_selection import KFold

from carmkin.errors import CarmkinError, UnknownChoiceError
from carmkin.learning.models import fit_estimator, make_estimator, predict
from carmkin.settings import FamilySettings, TrainSettings, TuningSettings

PRUNED_FAMILIES = ("mlp", "mlp_pca")
optuna.logging.set_verbosity(optuna.logging.WARNING)


def suggest(trial: optuna.Trial, space: Mapping[str, Mapping]) -> dict[str, object]:
    """Draw one value per search-space entry."""
    values: dict[str, object] = {}
    for name, spec in space.items():
        if spec["type"] == "float":
            values[name] = trial.suggest_float(name, spec["low"], spec["high"], log=bool(spec.get("log")))
        elif spec["type"] == "int":
            values[name] = trial.suggest_int(
                name, spec["low"], spec["high"], step=int(spec.get("step", 1)), log=bool(spec.get("log"))
            )
        else:
            values[name] = trial.suggest_categorical(name, list(spec["choices"]))
    return values


def cv_mse(
    family: str,
    hyperparameters: Mapping,
    x: np.ndarray,
    y: np.ndarray,
    folds: int,
    seed: int,
    trial: optuna.Trial | None = None,
) -> float:
    """Mean over ``folds`` KFold splits of the validation MSE (encoded targets). MLP trials are pruned per
    fold."""
    losses = []
    for k, (fit_rows, held_rows) in enumerate(KFold(folds, shuffle=True, random_state=seed).split(x)):
        estimator = make_estimator(family, hyperparameters, y.shape[1], seed)
        fit_estimator(estimator, x[fit_rows], y[fit_rows])
        losses.append(float(np.mean((predict(estimator, x[held_rows]) - y[held_rows]) ** 2)))
        if trial is not None and family in PRUNED_FAMILIES:
            trial.report(float(np.mean(losses)), k)
            if trial.should_prune():
                raise optuna.TrialPruned()
    return float(np.mean(losses))


@dataclass
class StudySpec:
    """What one study tunes, and on which rows."""

    name_prefix: str
    family: str
    model_config: Mapping
    n_trials: int
    timeout_s: float | None
    folds: int
    seed: int

    def study_name(self, x: np.ndarray, y: np.ndarray) -> str:
        blob = json.dumps(
            {"model": self.model_config, "folds": self.folds, "seed": self.seed}, sort_keys=True
        )
        digest = hashlib.sha256(
            blob.encode() + np.ascontiguousarray(x).tobytes() + np.ascontiguousarray(y).tobytes()
        )
        return f"{self.name_prefix}-{digest.hexdigest()[:10]}"


def study_spec(
    profile: str,
    dof: int,
    direction: str,
    family: str,
    component: str,
    families: Mapping[str, FamilySettings],
    tuning: TuningSettings,
    train: TrainSettings,
) -> StudySpec:
    """The study of one (DoF, direction, family, component), as the ``train`` stage and the workers define
    it."""
    if family not in families:
        raise UnknownChoiceError("model family (params.yaml model)", family, families)
    chosen = families[family]
    fixed = dict(chosen.fixed)
    if family.startswith("mlp"):
        fixed["max_epochs"] = tuning.cv_epochs
    return StudySpec(
        f"{profile}-dof{dof}-{direction}-{family}-{component}",
        family,
        {"fixed": fixed, "search": dict(chosen.search)},
        tuning.n_trials[family],
        tuning.timeout_s,
        train.cv_folds,
        train.seed,
    )


def cv_row_index(n: int, rows: int, seed: int) -> np.ndarray:
    """The seeded training rows used for cross-validation (``train.cv_rows`` of ``n``), sorted."""
    return np.sort(np.random.default_rng(seed).permutation(n)[:rows])


JOURNAL_PREFIX = "journal:"


def masked_url(url: str) -> str:
    """``url`` with its password shown as ``***`` (for messages and logs)."""
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError

    try:
        return make_url(url).render_as_string(hide_password=True)
    except ArgumentError:  # not a URL SQLAlchemy can parse: hide whatever stands between ':' and '@'
        return re.sub(r"(//[^:/@]*:)[^@]*@", r"\1***@", url)


@functools.cache
def optuna_storage(url: str):
    """An Optuna storage from ``tuning.storage``: an SQLAlchemy URL (``sqlite:///optuna.db``,
    ``postgresql://...``), or ``journal:PATH`` for Optuna's journal file (one machine, many
    processes). One object per URL and process: building an RDB storage checks its schema, which
    cost about 40 ms for every study when the URL was handed to Optuna each time.

    Raises CarmkinError, naming the URL with its password masked, when the storage cannot be
    opened: a malformed URL, an unknown dialect, a driver that is not installed, a server that
    cannot be reached or refuses the credentials."""
    if url.startswith(JOURNAL_PREFIX):
        from optuna.storages import JournalStorage
        from optuna.storages.journal import JournalFileBackend

        return JournalStorage(JournalFileBackend(url[len(JOURNAL_PREFIX) :]))
    from sqlalchemy.exc import ArgumentError, NoSuchModuleError, OperationalError

    try:
        return optuna.storages.get_storage(url)
    except ImportError as exc:  # Optuna re-raises the driver's ModuleNotFoundError as a plain ImportError
        missing = getattr(exc.__cause__ or exc.__context__, "name", None) or str(exc)
        problem = f"its database driver {missing!r} is not installed"
    except (ArgumentError, NoSuchModuleError) as exc:
        problem = f"not a storage URL ({str(exc).splitlines()[0]})"
    except OperationalError as exc:
        problem = f"the database cannot be opened ({str(exc.orig).strip().splitlines()[0]})"
    raise CarmkinError(
        f"Optuna storage {masked_url(url)!r}: {problem}; give an SQLAlchemy URL such as "
        "sqlite:///optuna.db or postgresql://USER:PASSWORD@HOST:PORT/DB, or journal:PATH"
    ) from None


def run_study(
    spec: StudySpec,
    x: np.ndarray,
    y: np.ndarray,
    storage: str,
    tags: Mapping[str, str],
    add_trials: int | None = None,
) -> tuple[dict, float, int]:
    """Tune (resuming an existing study), logging each trial as a nested MLflow run.

    Runs the trials still missing to reach ``spec.n_trials``, or exactly ``add_trials`` more
    (an Optuna worker sharing the study with others). Returns (best hyperparameters including
    the fixed ones, best CV MSE, number of trials in the study).
    """
    import mlflow

    fixed = dict(spec.model_config.get("fixed", {}))
    space = dict(spec.model_config.get("search", {}))
    name = spec.study_name(x, y)
    study = optuna.create_study(
        study_name=name,
        storage=optuna_storage(storage),
        direction="minimize",
        load_if_exists=True,
        sampler=optuna.samplers.TPESampler(seed=spec.seed),
        pruner=optuna.pruners.MedianPruner(n_startup_trials=1, n_warmup_steps=0),
    )
    finished = [
        t
        for t in study.trials
        if t.state in (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    ]
    remaining = max(0, spec.n_trials - len(finished)) if space else (0 if finished else 1)
    if add_trials is not None:
        remaining = add_trials if space else remaining

    def objective(trial: optuna.Trial) -> float:
        params = {**fixed, **suggest(trial, space)}
        with mlflow.start_run(
            run_name=f"{name}-trial{trial.number}",
            nested=True,
            tags={**tags, "optuna_study": name, "optuna_trial": str(trial.number)},
        ):
            mlflow.log_params({k: v for k, v in params.items() if k in space})
            try:
                value = cv_mse(spec.family, params, x, y, spec.folds, spec.seed, trial)
            except optuna.TrialPruned:
                mlflow.set_tag("optuna_state", "PRUNED")
                raise
            mlflow.log_metric("cv_mse", value)
            mlflow.set_tag("optuna_state", "COMPLETE")
        return value

    with mlflow.start_run(run_name=name, nested=True, tags={**tags, "optuna_study": name}):
        if remaining:
            study.optimize(objective, n_trials=remaining, timeout=spec.timeout_s, catch=())
        complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
        if not complete:
            raise RuntimeError(f"study {name}: no trial completed (all pruned or failed)")
        best = min(complete, key=lambda t: t.value)
        mlflow.log_params({f"best.{k}": v for k, v in best.params.items()})
        mlflow.log_metrics({"best_cv_mse": best.value, "n_trials": len(study.trials)})
    return {**fixed, **best.params}, float(best.value), len(study.trials)
