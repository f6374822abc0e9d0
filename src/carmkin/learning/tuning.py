"""Optuna tuning: one study per (DoF, direction, family, component), 5-fold CV MSE on training rows.

Studies live in an Optuna storage (``tuning.storage``: an SQLite file by default, any
SQLAlchemy URL); a rerun loads the study and only runs the trials still missing. A study's
name carries a hash of everything that defines it (search space, fixed settings, encoding,
CV settings, training data), so a changed setting starts a new study instead of resuming a
stale one. Each study is an MLflow run with one nested run per trial.
"""

from __future__ import annotations

import dataclasses
import datetime
import functools
import hashlib
import json
import os
import re
import socket
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import optuna
from sklearn.model_selection import KFold

from carmkin.errors import CarmkinError, UnknownChoiceError
from carmkin.learning.families import make_estimator
from carmkin.learning.models import at_once, fit_estimator, predict, staged_predictions
from carmkin.learning.settings import FamilySettings, Heartbeat, TrainSettings, TuningSettings, epoch_cap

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


def grid_values(space: Mapping[str, Mapping]) -> dict[str, list]:
    """The values of each entry of a discrete search space: its ``choices``, or ``low`` to ``high`` by
    ``step`` (default 1) for an int."""
    return {
        name: list(spec["choices"])
        if spec["type"] == "categorical"
        else list(range(int(spec["low"]), int(spec["high"]) + 1, int(spec.get("step", 1))))
        for name, spec in space.items()
    }


def study_space(family: FamilySettings, dof: int, direction: str, component: str) -> tuple[dict, dict, dict]:
    """(fixed, search, sources) of one component's study: the family's settings with the matching
    ``paper`` entries applied in order (their values fixed and taken out of the search; their search
    ranges replacing the family's); ``sources`` says where each hyperparameter comes from:
    ``{value | search, source}`` with source ``paper: <where>`` (a value the paper reports), ``tuned``
    (searched; ``tuned: in the paper's range, <where>`` for a range it reports) or the family's source of
    a fixed value (``paper: ...`` or ``carmkin: <why>``)."""
    fixed, search = dict(family.fixed), dict(family.search)
    sources = {name: {"value": v, "source": family.sources[name]} for name, v in fixed.items()}
    sources |= {name: {"search": dict(spec), "source": "tuned"} for name, spec in search.items()}
    for entry in family.paper:
        if entry.matches(dof, direction, component):
            for name, value in entry.values.items():
                fixed[name] = value
                search.pop(name, None)
                sources[name] = {"value": value, "source": f"paper: {entry.source}"}
            for name, spec in entry.search.items():
                search[name] = spec
                fixed.pop(name, None)
                within = f"tuned: in the paper's range, {entry.source}"
                sources[name] = {"search": dict(spec), "source": within}
    return fixed, search, sources


def fold_losses(fit_and_score, x: np.ndarray, folds: int, seed: int, threads: int) -> list:
    """``fit_and_score(fit_rows, held_rows)`` for each KFold split, in fold order, ``threads`` folds at once
    (:func:`carmkin.learning.models.at_once`)."""
    splits = KFold(folds, shuffle=True, random_state=seed).split(x)
    return at_once(lambda split: fit_and_score(*split), splits, threads)


def cv_mse(
    family: FamilySettings,
    hyperparameters: Mapping,
    x: np.ndarray,
    y: np.ndarray,
    folds: int,
    seed: int,
    trial: optuna.Trial | None = None,
    threads: int = 1,
) -> float:
    """Mean over ``folds`` KFold splits of the validation MSE (encoded targets), ``threads`` folds at once.
    MLP trials are pruned per fold (one fold at a time)."""
    if family.network:
        losses = []
        for k, (fit_rows, held_rows) in enumerate(KFold(folds, shuffle=True, random_state=seed).split(x)):
            losses.append(_fold_mse(family, hyperparameters, x, y, seed, fit_rows, held_rows))
            if trial is not None:
                trial.report(float(np.mean(losses)), k)
                if trial.should_prune():
                    raise optuna.TrialPruned()
        return float(np.mean(losses))
    fold = functools.partial(_fold_mse, family, hyperparameters, x, y, seed)
    return float(np.mean(fold_losses(fold, x, folds, seed, threads)))


def _fold_mse(family, hyperparameters, x, y, seed, fit_rows, held_rows) -> float:
    estimator = make_estimator(family, hyperparameters, y.shape[1], seed)
    fit_estimator(estimator, x[fit_rows], y[fit_rows])
    return float(np.mean((predict(estimator, x[held_rows]) - y[held_rows]) ** 2))


def staged_cv_mse(
    family: FamilySettings,
    hyperparameters: Mapping,
    name: str,
    counts,
    x: np.ndarray,
    y: np.ndarray,
    folds: int,
    seed: int,
    threads: int = 1,
) -> dict[int, float]:
    """{k: :func:`cv_mse` with ``name`` (a tree count) = k} for every k of ``counts``, from one fit per fold
    with the largest count (:func:`carmkin.learning.models.staged_predictions`), ``threads`` folds at once."""

    def fold(fit_rows, held_rows) -> dict[int, float]:
        estimator = make_estimator(family, {**hyperparameters, name: max(counts)}, y.shape[1], seed)
        fit_estimator(estimator, x[fit_rows], y[fit_rows])
        predicted = staged_predictions(estimator, x[held_rows], counts)
        return {k: float(np.mean((p - y[held_rows]) ** 2)) for k, p in predicted.items()}

    per_fold = fold_losses(fold, x, folds, seed, threads)
    return {k: float(np.mean([losses[k] for losses in per_fold])) for k in counts}


@dataclass
class StudySpec:
    """What one study tunes, and on which rows; ``sources``: where each hyperparameter comes from
    (:func:`study_space`), ``source``: ``paper`` (nothing left to tune, values the paper gave), ``tuned``
    or ``fixed`` (no search space)."""

    name_prefix: str
    family: FamilySettings
    model_config: Mapping
    n_trials: int
    timeout_s: float | None
    folds: int
    seed: int
    sources: Mapping = dataclasses.field(default_factory=dict)
    source: str = "tuned"
    threads: int = 1

    @property
    def tunes(self) -> bool:
        """Whether anything is left to tune (else the fixed values are the model's, without a study)."""
        return bool(self.model_config.get("search"))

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
    declared = families[family]
    fixed, search, sources = study_space(declared, dof, direction, component)
    cap = epoch_cap(declared, tuning, dof, "cv")
    if cap is not None and search:  # the CV folds' epochs
        fixed["max_epochs"] = cap["value"]
        sources["max_epochs"] = cap
    config: dict = {"fixed": fixed, "search": search}
    budget = declared.n_trials if tuning.max_trials is None else min(declared.n_trials, tuning.max_trials)
    n_trials = budget if search else 0
    if (
        declared.sampler == "grid" and search
    ):  # the budget is the grid (a profile may cap it: its first points)
        config["sampler"] = "grid"
        n_trials = int(np.prod([len(v) for v in grid_values(search).values()]))
        n_trials = n_trials if tuning.max_grid_points is None else min(n_trials, tuning.max_grid_points)
    from_paper = any(s["source"].startswith("paper: ") for s in sources.values())
    source = "tuned" if search else ("paper" if from_paper else "fixed")
    return StudySpec(
        f"{profile}-dof{dof}-{direction}-{family}-{component}",
        declared,
        config,
        n_trials,
        tuning.timeout_s,
        train.cv_folds,
        train.seed,
        sources,
        source,
        train.fit_threads,
    )


def cv_row_index(n: int, rows: int, seed: int) -> np.ndarray:
    """The seeded training rows used for cross-validation (``train.cv_rows`` of ``n``), sorted."""
    return np.sort(np.random.default_rng(seed).permutation(n)[:rows])


JOURNAL_PREFIX = "journal:"
#: Trial states that count towards a study's budget.
FINISHED = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)


def masked_url(url: str) -> str:
    """``url`` with its password shown as ``***`` (for messages and logs)."""
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError

    try:
        return make_url(url).render_as_string(hide_password=True)
    except ArgumentError:  # not a URL SQLAlchemy can parse: hide whatever stands between ':' and '@'
        return re.sub(r"(//[^:/@]*:)[^@]*@", r"\1***@", url)


@functools.cache
def optuna_storage(url: str, heartbeat: Heartbeat | None = None):
    """An Optuna storage from ``tuning.storage``: an SQLAlchemy URL (``sqlite:///optuna.db``,
    ``postgresql://...``), or ``journal:PATH`` for Optuna's journal file (one machine, many
    processes). One object per URL and process: building an RDB storage checks its schema, which
    cost about 40 ms for every study when the URL was handed to Optuna each time.

    With ``heartbeat`` (``tuning.heartbeat``), an RDB storage records a heartbeat of every running
    trial; a trial whose process died (no heartbeat for ``grace_period_s``) is marked FAIL by the next
    worker that asks for a trial and queued again (WAITING, same parameters) up to ``retries`` times.
    Optuna's journal storage has no heartbeat.

    Raises CarmkinError, naming the URL with its password masked, when the storage cannot be
    opened: a malformed URL, an unknown dialect, a driver that is not installed, a server that
    cannot be reached or refuses the credentials."""
    if url.startswith(JOURNAL_PREFIX):
        from optuna.storages import JournalStorage
        from optuna.storages.journal import JournalFileBackend

        return JournalStorage(JournalFileBackend(url[len(JOURNAL_PREFIX) :]))
    from sqlalchemy.exc import ArgumentError, NoSuchModuleError, OperationalError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)  # the heartbeat's
            if heartbeat is None:
                return optuna.storages.RDBStorage(url)
            return optuna.storages.RDBStorage(
                url,
                heartbeat_interval=heartbeat.interval_s,
                grace_period=heartbeat.grace_period_s,
                heartbeat_stale_trial_callback=optuna.storages.RetryHeartbeatStaleTrialCallback(
                    max_retry=heartbeat.retries
                ),
            )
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


class SurplusTrial(Exception):
    """A trial that workers racing for a study's last trials started beyond its budget."""


def _live(trial: optuna.trial.FrozenTrial, grace_s: float | None) -> bool:
    """Whether a RUNNING trial may still finish: under a heartbeat, one started by a carmkin worker
    (user attribute ``worker``: if that worker died, the heartbeat fails it), or one asked for within
    the grace period. Without a heartbeat (``grace_s`` None) it might belong to a dead process that
    nothing would ever end, so it is not counted on."""
    if trial.state != optuna.trial.TrialState.RUNNING or grace_s is None:
        return False
    now = datetime.datetime.now()
    return "worker" in trial.user_attrs or (now - (trial.datetime_start or now)).total_seconds() < grace_s


def run_trials(
    study: optuna.Study,
    objective,
    storage,
    until: int | None = None,
    more: int | None = None,
    timeout_s: float | None = None,
    poll_s: float = 1.0,
) -> None:
    """Run trials of ``study`` (in ``storage``, an :func:`optuna_storage`) one at a time: ``more`` of
    them, or until it holds ``until`` finished (COMPLETE or PRUNED) trials, whichever worker ran them.

    With a budget, a worker runs a trial while WAITING ones are queued (retries of trials whose worker
    died) or finished + running trials (see :func:`_live`) are below it, and waits while running ones
    may still fill it: another worker's, or one whose worker died, which the heartbeat marks FAIL and
    queues again. A trial that two workers racing for the last place started beyond the budget
    (``until`` finished, running or waiting trials below its number) ends FAIL with user attribute
    ``surplus`` before any work. So the study ends with exactly ``until`` finished trials; without a
    heartbeat (journal storage) racing workers may overshoot.
    """
    interval = storage.get_heartbeat_interval() if isinstance(storage, optuna.storages.RDBStorage) else None
    grace_s = None if interval is None else (storage.grace_period or 2 * interval)
    deadline = None if timeout_s is None else time.monotonic() + timeout_s

    def counted(trials) -> tuple[int, int, int]:
        """(finished, running, waiting) trials that count towards the budget."""
        waiting = sum(t.state == optuna.trial.TrialState.WAITING for t in trials)
        return sum(t.state in FINISHED for t in trials), sum(_live(t, grace_s) for t in trials), waiting

    def start(trial: optuna.Trial):
        trial.set_user_attr("worker", f"{socket.gethostname()}:{os.getpid()}")  # which process ran it
        if until is not None:
            below = [t for t in study.get_trials(deepcopy=False) if t.number < trial.number]
            if sum(counted(below)) >= until:
                trial.set_user_attr("surplus", True)
                raise SurplusTrial(f"trial {trial.number} is beyond the budget of {until}")
        return objective(trial)

    ran = 0
    while (more is None or ran < more) and (deadline is None or time.monotonic() < deadline):
        if until is not None:
            if grace_s is not None:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                    optuna.storages.fail_stale_trials(study)
            finished, running, waiting = counted(study.get_trials(deepcopy=False))
            if finished >= until:
                return
            if not waiting and finished + running >= until:
                time.sleep(poll_s)
                continue
        study.optimize(start, n_trials=1, catch=(SurplusTrial,))
        ran += 1


def study_counts(spec: StudySpec, x: np.ndarray, y: np.ndarray, storage) -> dict[str, int]:
    """Trials of the study of ``spec`` on (x, y) by state: complete, pruned, failed (lower-case names)."""
    study = optuna.load_study(study_name=spec.study_name(x, y), storage=storage)
    states = [t.state.name.lower() for t in study.trials]
    return {state: states.count(state) for state in ("complete", "pruned", "fail")}


def _sampler(spec: StudySpec, space: dict) -> optuna.samplers.BaseSampler:
    """The study's seeded sampler: its grid, or TPE."""
    if spec.model_config.get("sampler") == "grid":
        return optuna.samplers.GridSampler(grid_values(space), seed=spec.seed)
    return optuna.samplers.TPESampler(seed=spec.seed)


def run_study(
    spec: StudySpec,
    x: np.ndarray,
    y: np.ndarray,
    storage,
    tags: Mapping[str, str],
    add_trials: int | None = None,
    until: int | None = None,
) -> tuple[dict, float, int]:
    """Tune (resuming an existing study in ``storage``, an :func:`optuna_storage`), logging each trial as
    a nested MLflow run.

    Runs trials until the study holds ``until`` finished trials (default ``spec.n_trials``), counting
    every worker's, or exactly ``add_trials`` more. Returns (best hyperparameters including the fixed
    ones, best CV MSE, number of trials in the study). A tree count of the Random Forest or the
    ``exact``/``lightgbm`` booster in a discrete space is staged: the CV MSE of every count comes from
    one fit with the largest (:func:`staged_cv_mse`, cached per setting of the other hyperparameters in
    this process), the same values separate fits give. Raises CarmkinError when nothing is left to tune.
    """
    import mlflow

    fixed = dict(spec.model_config.get("fixed", {}))
    space = dict(spec.model_config.get("search", {}))
    name = spec.study_name(x, y)
    if not space:
        given = sorted(n for n, s in spec.sources.items() if s["source"].startswith("paper: "))
        raise CarmkinError(
            f"study {name}: nothing to tune, every hyperparameter is fixed "
            f"({json.dumps(fixed, sort_keys=True, default=str)}; from the paper: {given})"
        )
    staged = spec.family.staged
    discrete = staged is not None and staged in space and space[staged]["type"] != "float"
    counts = grid_values({staged: space[staged]})[staged] if discrete else None
    staged_cache: dict[str, dict[int, float]] = {}
    study = optuna.create_study(
        study_name=name,
        storage=storage,
        direction="minimize",
        load_if_exists=True,
        sampler=_sampler(spec, space),
        pruner=optuna.pruners.MedianPruner(n_startup_trials=1, n_warmup_steps=0),
    )
    if add_trials is None and until is None:
        until = spec.n_trials

    def objective(trial: optuna.Trial) -> float:
        params = {**fixed, **suggest(trial, space)}
        with mlflow.start_run(
            run_name=f"{name}-trial{trial.number}",
            nested=True,
            tags={**tags, "optuna_study": name, "optuna_trial": str(trial.number)},
        ):
            mlflow.log_params({k: v for k, v in params.items() if k in space})
            try:
                if counts:
                    others = json.dumps({k: v for k, v in params.items() if k != staged}, sort_keys=True)
                    if others not in staged_cache:
                        staged_cache[others] = staged_cv_mse(
                            spec.family, params, staged, counts, x, y, spec.folds, spec.seed, spec.threads
                        )
                    value = staged_cache[others][int(params[staged])]
                else:
                    value = cv_mse(spec.family, params, x, y, spec.folds, spec.seed, trial, spec.threads)
            except optuna.TrialPruned:
                mlflow.set_tag("optuna_state", "PRUNED")
                raise
            mlflow.log_metric("cv_mse", value)
            mlflow.set_tag("optuna_state", "COMPLETE")
        return value

    with mlflow.start_run(run_name=name, nested=True, tags={**tags, "optuna_study": name}):
        run_trials(study, objective, storage, until=until, more=add_trials, timeout_s=spec.timeout_s)
        complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
        if not complete:
            raise RuntimeError(f"study {name}: no trial completed (all pruned or failed)")
        best = min(complete, key=lambda t: t.value)
        mlflow.log_params({f"best.{k}": v for k, v in best.params.items()})
        mlflow.log_metrics({"best_cv_mse": best.value, "n_trials": len(study.trials)})
    return {**fixed, **best.params}, float(best.value), len(study.trials)
