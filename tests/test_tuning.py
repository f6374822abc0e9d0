"""Optuna studies: search spaces checked, trials logged as nested MLflow runs, studies resumed."""

from __future__ import annotations

import dataclasses

import mlflow
import numpy as np
import optuna
import pytest

from carmkin.errors import ConfigError
from carmkin.learning.settings import (
    Encoding,
    Heartbeat,
    TrainSettings,
    TuningSettings,
    check_search_space,
)
from carmkin.learning.tuning import StudySpec, optuna_storage, run_study, study_spec
from carmkin.reporting.screenshot import free_port  # a localhost port nothing listens on
from tests.conftest import ROOT, declared_families

HEARTBEAT = Heartbeat(interval_s=1, grace_period_s=2, retries=1)
RIDGE_FAMILY = declared_families()["ridge"]
RIDGE = {"fixed": {}, "search": {"alpha": {"type": "float", "low": 1e-6, "high": 1.0, "log": True}}}


@pytest.mark.parametrize(
    "space, message",
    [
        ({"alpha": {"type": "float", "low": 2.0, "high": 1.0}}, "low <= high"),
        ({"alpha": {"type": "float", "low": 0.0, "high": 1.0, "log": True}}, "> 0 for a log-scale"),
        ({"alpha": {"type": "normal", "low": 0.0, "high": 1.0}}, "one of"),
        ({"k": {"type": "categorical", "choices": []}}, "non-empty list"),
    ],
)
def test_malformed_search_space_is_refused_naming_the_key(space, message):
    with pytest.raises(ConfigError, match=message) as info:
        check_search_space("ridge", space)
    assert "model.ridge.search." in str(info.value)


@pytest.mark.parametrize("kind", ["sqlite", "journal"])
def test_study_logs_nested_trials_and_resumes(tmp_path, kind):
    rng = np.random.default_rng(0)
    x = rng.normal(size=(200, 3))
    y = (x @ np.array([1.0, -2.0, 0.5]))[:, None] + rng.normal(scale=0.01, size=(200, 1))
    storage = optuna_storage(
        f"sqlite:///{tmp_path / 'optuna.db'}" if kind == "sqlite" else f"journal:{tmp_path / 'optuna.log'}",
        HEARTBEAT,
    )
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    mlflow.set_experiment("tuning-test")
    tags = {"stage": "train", "family": "ridge", "component": "tx"}
    with mlflow.start_run(run_name="stage") as parent:
        best, mse, n = run_study(
            StudySpec("t-ridge", RIDGE_FAMILY, RIDGE, 3, None, 5, 0), x, y, storage, tags
        )
        assert n == 3 and mse < 1e-3 and best["alpha"] > 0
        best_again, mse_again, n_again = run_study(
            StudySpec("t-ridge", RIDGE_FAMILY, RIDGE, 5, None, 5, 0), x, y, storage, tags
        )
    assert n_again == 5 and mse_again <= mse  # two more trials, not five new ones
    studies = optuna.get_all_study_summaries(storage)
    assert len(studies) == 1 and studies[0].n_trials == 5
    runs = mlflow.search_runs(experiment_names=["tuning-test"], output_format="list")
    trials = [r for r in runs if "optuna_trial" in r.data.tags]
    assert len(trials) == 5 and all(r.data.tags["family"] == "ridge" for r in trials)
    assert sorted(r.data.metrics["cv_mse"] for r in trials)[0] == pytest.approx(mse_again)
    study_runs = [r for r in runs if "optuna_study" in r.data.tags and "optuna_trial" not in r.data.tags]
    assert all(r.data.tags["mlflow.parentRunId"] == parent.info.run_id for r in study_runs)


def test_changed_data_starts_a_new_study():
    spec = StudySpec("t", RIDGE_FAMILY, RIDGE, 1, None, 5, 0)
    x, y = np.ones((10, 2)), np.ones((10, 1))
    assert spec.study_name(x, y) != spec.study_name(x * 2, y)
    assert spec.study_name(x, y) == StudySpec("t", RIDGE_FAMILY, RIDGE, 9, None, 5, 0).study_name(x, y)


def test_add_trials_runs_exactly_that_many_more(tmp_path):
    rng = np.random.default_rng(1)
    x = rng.normal(size=(100, 2))
    y = x[:, :1] * 3.0
    storage = optuna_storage(f"journal:{tmp_path / 'optuna.log'}")
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    mlflow.set_experiment("tuning-add")
    spec = StudySpec("t-add", RIDGE_FAMILY, RIDGE, 2, None, 3, 0)
    assert run_study(spec, x, y, storage, {})[2] == 2
    assert run_study(spec, x, y, storage, {}, add_trials=3)[2] == 5  # a worker adds its own, budget or not

    assert run_study(spec, x, y, storage, {}, until=6)[2] == 6  # or runs up to a total


DEAD_WORKER = """
import os, sqlite3, sys, time, optuna
from carmkin.learning.tuning import optuna_storage
from carmkin.learning.settings import Heartbeat
study = optuna.load_study(study_name=sys.argv[1], storage=optuna_storage(sys.argv[2], Heartbeat(1, 2, 1)))

def beating(trial_id):
    with sqlite3.connect(sys.argv[2].removeprefix("sqlite:///"), timeout=5) as db:
        query = "SELECT COUNT(*) FROM trial_heartbeats WHERE trial_id = ?"
        return db.execute(query, (trial_id,)).fetchone()[0] > 0

def die(trial):
    trial.suggest_float("alpha", 1e-6, 1.0, log=True)
    trial.set_user_attr("worker", "dead")
    deadline = time.monotonic() + 60
    while not beating(trial._trial_id):  # wait for the heartbeat record, not for a guessed time
        if time.monotonic() > deadline:
            sys.exit("no heartbeat of the running trial recorded within 60 s")
        time.sleep(0.05)
    os._exit(9)  # as if SIGKILLed mid-trial

study.optimize(die, n_trials=1)
"""


def test_a_trial_whose_worker_died_is_failed_run_again_and_the_study_reaches_its_budget(tmp_path):
    import subprocess
    import sys

    rng = np.random.default_rng(2)
    x = rng.normal(size=(100, 2))
    y = x[:, :1] * 3.0
    url = f"sqlite:///{tmp_path / 'optuna.db'}"
    storage = optuna_storage(url, HEARTBEAT)
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    mlflow.set_experiment("tuning-dead")
    spec = StudySpec("t-dead", RIDGE_FAMILY, RIDGE, 3, None, 3, 0)
    name = spec.study_name(x, y)
    optuna.create_study(study_name=name, storage=storage)
    dead = subprocess.run(
        [sys.executable, "-c", DEAD_WORKER, name, url], capture_output=True, text=True, timeout=120
    )
    assert dead.returncode == 9, dead.stderr
    assert [t.state for t in optuna.load_study(study_name=name, storage=storage).trials] == [
        optuna.trial.TrialState.RUNNING
    ]
    _, _, total = run_study(spec, x, y, storage, {})  # waits out the grace period for the dead trial
    trials = optuna.load_study(study_name=name, storage=storage).trials
    states = [t.state for t in trials]
    assert total == 4 and states[0] == optuna.trial.TrialState.FAIL
    assert states.count(optuna.trial.TrialState.COMPLETE) == 3
    retried = [
        t for t in trials if optuna.storages.RetryHeartbeatStaleTrialCallback.retried_trial_number(t) == 0
    ]
    assert len(retried) == 1 and retried[0].state == optuna.trial.TrialState.COMPLETE
    assert retried[0].params == trials[0].params  # the dead worker's trial, run again


@pytest.mark.parametrize(
    "url, problem",
    [
        ("postgresql//optuna:secret@db", "not a storage URL"),
        ("nosuchdialect://optuna:secret@db/carmkin", "not a storage URL"),
        ("mysql://optuna:secret@127.0.0.1/carmkin", "driver 'MySQLdb' is not installed"),
        ("postgresql://optuna:secret@127.0.0.1:{port}/carmkin", "cannot be opened"),
        ("postgresql+psycopg://optuna:secret@127.0.0.1:{port}/carmkin", "cannot be opened"),
    ],
)
def test_a_storage_that_cannot_be_opened_is_named_with_its_password_masked(url, problem):
    from carmkin.errors import CarmkinError

    url = url.format(port=free_port())
    with pytest.raises(CarmkinError, match=problem) as info:
        optuna_storage(url)
    assert "optuna:***@" in str(info.value) and "secret" not in str(info.value)


def test_tune_refuses_an_unreachable_storage_before_any_work(tmp_path, monkeypatch, capsys):
    from carmkin.cli.main import main

    monkeypatch.chdir(tmp_path)  # the MLflow store and any SQLite file would be created here
    storage = f"postgresql://optuna:secret@127.0.0.1:{free_port()}/carmkin"
    args = ["tune", "--dof", "5", "--direction", "fk", "--family", "ridge", "--component", "tx"]
    with pytest.raises(SystemExit) as exit_info:
        main([*args, "--n-trials", "1", "--storage", storage, "--params", str(ROOT / "params.yaml")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "optuna:***@127.0.0.1" in err and "secret" not in err
    assert list(tmp_path.iterdir()) == []  # nothing created: no MLflow store, no study


def test_a_grid_study_evaluates_every_point_exactly_once(tmp_path):
    """sampler: grid runs each combination of a discrete space once: the budget is the grid's size,
    whatever the family's n_trials says, and a resumed study adds nothing."""
    rng = np.random.default_rng(1)
    x = rng.normal(size=(120, 3))
    y = (x @ np.array([1.0, 0.5, -1.0]))[:, None]
    space = {
        "n_neighbors": {"type": "int", "low": 2, "high": 6, "step": 2},
        "p": {"type": "categorical", "choices": [1, 2]},
    }
    families = {
        "knn": dataclasses.replace(
            declared_families()["knn"], fixed={}, search=space, sampler="grid", n_trials=50
        )
    }
    tuning = TuningSettings("", HEARTBEAT, None, None, None, 1, {5: 1})
    train = TrainSettings(("fk",), 0, Encoding("sincos", "matrix"), 3, 100, 2, 1, 0, "zyx")
    spec = study_spec("t", 5, "fk", "knn", "tx", families, tuning, train)
    assert spec.n_trials == 6
    storage = optuna_storage(f"sqlite:///{tmp_path / 'optuna.db'}", HEARTBEAT)
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    mlflow.set_experiment("grid-test")
    assert run_study(spec, x, y, storage, {})[2] == 6
    assert run_study(spec, x, y, storage, {})[2] == 6  # resumed: the grid is done
    study = optuna.load_study(study_name=spec.study_name(x, y), storage=storage)
    points = sorted((t.params["n_neighbors"], t.params["p"]) for t in study.trials)
    assert points == [(k, p) for k in (2, 4, 6) for p in (1, 2)]


@pytest.mark.parametrize("family", ["paper_gbm", "paper_rf", "paper_knn"])
def test_cross_validation_does_not_depend_on_how_many_folds_run_at_once(family):
    """train.fit_threads schedules folds only: the same MSE, bit for bit, serially and two folds at a time."""
    from carmkin.learning.tuning import cv_mse, staged_cv_mse

    chosen = declared_families("paper")[family.removeprefix("paper_")]
    rng = np.random.default_rng(0)
    x = rng.uniform(size=(600, 5))
    y = np.sin(x @ rng.normal(size=(5, 1)))
    hyper = {**chosen.fixed, **{"gbm": {"learning_rate": 0.2, "max_depth": 3}, "rf": {},
                                "knn": {"n_neighbors": 5, "p": 2}}[chosen.name]}
    if chosen.staged:
        runs = [staged_cv_mse(chosen, hyper, chosen.staged, [10, 20], x, y, 3, 0, n) for n in (1, 2)]
    else:
        runs = [cv_mse(chosen, hyper, x, y, 3, 0, threads=n) for n in (1, 2)]
    assert runs[0] == runs[1]
