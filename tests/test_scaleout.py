"""Scale-out on real engines: Optuna workers and MLflow on a throw-away PostgreSQL cluster
(tests/postgres.py), a worker killed mid-trial, four workers racing on one study, a Hydra sweep through the
submitit launcher, and bad storage URLs. The README's "Scaling out" section runs the same commands."""

from __future__ import annotations

import json
import signal
import socket
import sys

import numpy as np
import optuna
import pandas as pd
import pytest
from mlflow import MlflowClient

from carmkin.cli.sandbox import make_sandbox
from carmkin.learning.tuning import optuna_storage
from tests.conftest import ROOT, TOOL_TIMEOUT_S, output, run_tool, start, wait_for

#: The module's deadline per test: at least its fixture's pipeline (TOOL_TIMEOUT_S) and its longest test's
#: own waits (two sweeps of 900 s), so that the deadlines inside can fire first.
pytestmark = [
    pytest.mark.filterwarnings("ignore::optuna.exceptions.ExperimentalWarning"),
    pytest.mark.timeout(TOOL_TIMEOUT_S + 2 * 900 + 300),
]
ONE_DOF = ["profile=smoke", "dofs=[5]", "interpret.dofs=[5]"]
#: Heartbeats every second, a trial without one for 20 s is stale: a dead worker is noticed in 20 s, and a
#: live one on oversubscribed cores (a heartbeat late by seconds) is not taken for dead.
FAST_HEARTBEAT = ["tuning.heartbeat.interval_s=1", "tuning.heartbeat.grace_period_s=20"]
#: The first sweep of docs/scaleout.md at one direction (both DoFs: a job per DoF, each its own process)
SWEEP = ["dof=5,9", "model=ridge", "direction=fk", "profile=smoke"]


@pytest.fixture(scope="module")
def cluster_project(tmp_path_factory, postgres, mlflow_server):
    """A one-DoF, two-family smoke sandbox whose whole pipeline (`dvc repro results`) kept its studies in
    PostgreSQL and logged to the MLflow server on PostgreSQL."""
    storage = postgres.url(postgres.createdb("optuna"))
    # two families (ridge: the load test's, gbm: the killed worker's): the pipeline's cost is not the point
    overrides = [*ONE_DOF, "model=[ridge,gbm]", *FAST_HEARTBEAT, f"tuning.storage='{storage}'"]
    project = make_sandbox(tmp_path_factory.mktemp("cluster") / "project", overrides, root=ROOT)
    run_tool(["dvc", "repro", "results"], cwd=project, env={"MLFLOW_TRACKING_URI": mlflow_server.url})
    return project


def create_study(project, storage: str, family: str, component: str, server) -> str:
    """`carmkin tune ... --n-trials 0`: create the study before the workers start; return its name."""
    created = run_tool(
        ["carmkin", "tune", "--dof", "5", "--direction", "fk", "--family", family, "--component", component]
        + ["--n-trials", "0", "--storage", storage],
        cwd=project,
        env={"MLFLOW_TRACKING_URI": server.url},
    )
    return json.loads(created.stdout.strip().splitlines()[-1])["study"]


def trial_runs(server, study: str) -> list:
    """The study's COMPLETE trials as MLflow logged them (nested runs tagged by the worker)."""
    client = MlflowClient(server.url)
    experiment = client.get_experiment_by_name("carmkin")
    query = f"tags.optuna_study = '{study}' and tags.optuna_state = 'COMPLETE' and tags.stage = 'tune'"
    return client.search_runs([experiment.experiment_id], query, max_results=1000)


def finish(workers, timeout: float = 600) -> None:
    for worker in workers:
        worker.wait(timeout=timeout)
        assert worker.returncode == 0, output(worker)[-3000:]


@pytest.mark.e2e
def test_the_pipeline_logs_to_an_mlflow_server_on_postgresql(cluster_project, mlflow_server):
    import urllib.request

    import mlflow.pyfunc

    def call(path: str, body: dict | None = None) -> dict:
        data = json.dumps(body).encode() if body is not None else None
        request = urllib.request.Request(
            mlflow_server.url + path, data=data, headers={"Content-Type": "application/json"}
        )
        with urllib.request.urlopen(request, timeout=30) as response:
            return json.loads(response.read() or b"{}")

    experiment = call("/api/2.0/mlflow/experiments/get-by-name?experiment_name=carmkin")["experiment"]
    found = call(
        "/api/2.0/mlflow/runs/search",
        {"experiment_ids": [experiment["experiment_id"]], "max_results": 5000},
    )["runs"]
    tags = [{t["key"]: t["value"] for t in r["data"].get("tags", [])} for r in found]
    stages = {t["stage"] for t in tags if "mlflow.parentRunId" not in t}
    assert {
        "generate",
        "split",
        "train",
        "evaluate",
        "robustness",
        "domain",
        "revalidate",
        "results",
    } <= stages
    assert all(r["info"]["status"] == "FINISHED" for r in found)
    evaluate = [(r, t) for r, t in zip(found, tags) if t.get("stage") == "evaluate"]
    ik_model = next(r for r, t in evaluate if t.get("family") == "gbm" and t.get("direction") == "ik")
    metrics = {m["key"] for m in ik_model["data"]["metrics"]}
    assert {"test.overall.mae", "test.task_position.median_mm"} <= metrics
    stage_run = next(r for r, t in evaluate if "mlflow.parentRunId" not in t)
    listed = call(f"/api/2.0/mlflow/artifacts/list?run_id={stage_run['info']['run_id']}")
    assert "dof5.csv" in {f["path"] for f in listed.get("files", [])}  # the results table, via the server
    models = call("/api/2.0/mlflow/registered-models/search?max_results=100")["registered_models"]
    assert {m["name"] for m in models} == {"carmkin-fk-5dof", "carmkin-ik-5dof"}
    best = call("/api/2.0/mlflow/registered-models/alias?name=carmkin-ik-5dof&alias=best")["model_version"]
    assert any(t["key"] == "family" for t in best["tags"])
    studies = [
        t for t in tags if t.get("stage") == "train" and "optuna_study" in t and "optuna_trial" not in t
    ]
    assert len(studies) == (6 + 5) * 2  # every (direction, component, family) of the 5-DoF train stage
    before = mlflow.get_tracking_uri()
    mlflow.set_tracking_uri(mlflow_server.url)  # the model's files come through the server's artifact proxy
    try:
        model = mlflow.pyfunc.load_model("models:/carmkin-fk-5dof@best")
    finally:
        mlflow.set_tracking_uri(before)
    samples = pd.read_parquet(cluster_project / "data/raw/dof5/samples.parquet").head(5)
    predicted = model.predict(samples[["CV", "CW", "CH", "CT", "CO"]])
    assert list(predicted.columns) == ["tx", "ty", "tz", "rx", "ry", "rz"]
    # through the server's artifact proxy: the train stage's own bundle, prediction for prediction
    from carmkin.learning.models import load_model

    fk_best = call("/api/2.0/mlflow/registered-models/alias?name=carmkin-fk-5dof&alias=best")["model_version"]
    family = next(t["value"] for t in fk_best["tags"] if t["key"] == "family")
    bundle = load_model(cluster_project / f"models/dof5/fk-{family}.joblib")
    assert np.array_equal(
        predicted.to_numpy(), bundle.predict(samples[["CV", "CW", "CH", "CT", "CO"]]).to_numpy()
    )


@pytest.mark.e2e
def test_three_workers_one_killed_mid_trial_the_study_still_reaches_its_budget(
    cluster_project, postgres, mlflow_server
):
    storage = postgres.url(postgres.createdb("optuna_kill"))  # the dialect Optuna maps to psycopg2
    name = create_study(cluster_project, storage, "gbm", "tz", mlflow_server)
    budget = 9
    env = {"MLFLOW_TRACKING_URI": mlflow_server.url}
    workers = [
        start(
            ["carmkin", "tune", "--study", name, "--until", str(budget), "--storage", storage],
            cluster_project,
            env,
            cluster_project / f"worker{i}.log",
        )
        for i in range(3)
    ]
    victim = f"{socket.gethostname()}:{workers[0].pid}"
    study = optuna.load_study(study_name=name, storage=optuna_storage(storage))

    def victim_cross_validating() -> bool:
        """The first worker runs a trial whose parameters are drawn: it is fitting the CV folds (1-3 s)."""
        return any(
            t.user_attrs.get("worker") == victim and len(t.params) == 4
            for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,))
        )

    # frozen (SIGSTOP) as soon as it is seen in a trial, then the trial checked still RUNNING while nothing
    # can move it on: the kill lands mid-trial whatever the machine's speed
    while True:
        wait_for(victim_cross_validating, 300, "the first worker to be in the middle of a trial", workers[0])
        workers[0].send_signal(signal.SIGSTOP)
        if victim_cross_validating():
            break
        workers[0].send_signal(signal.SIGCONT)  # the trial ended in between: wait for its next one
    workers[0].kill()
    workers[0].wait(timeout=30)
    finish(workers[1:])

    trials = study.get_trials()
    states = [t.state for t in trials]
    assert sorted(t.number for t in trials) == list(range(len(trials)))  # unique, none lost
    assert states.count(optuna.trial.TrialState.COMPLETE) == budget
    assert not {optuna.trial.TrialState.RUNNING, optuna.trial.TrialState.WAITING} & set(states)
    killed = [t for t in trials if t.user_attrs.get("worker") == victim and t.state.name == "FAIL"]
    assert len(killed) == 1 and "surplus" not in killed[0].user_attrs
    retried_from = optuna.storages.RetryHeartbeatStaleTrialCallback.retried_trial_number
    again = [t for t in trials if retried_from(t) == killed[0].number]
    assert len(again) == 1 and again[0].state == optuna.trial.TrialState.COMPLETE
    assert again[0].params == killed[0].params and again[0].user_attrs["worker"] != victim
    others = [t for t in trials if t.state == optuna.trial.TrialState.FAIL and t is not killed[0]]
    assert all(t.user_attrs.get("surplus") for t in others)  # only racing workers' surplus trials
    logged = trial_runs(mlflow_server, name)
    assert len(logged) == budget
    assert min(r.data.metrics["cv_mse"] for r in logged) == pytest.approx(study.best_value, rel=1e-12)


@pytest.mark.e2e
def test_four_workers_ten_trials_each_none_lost_or_repeated(cluster_project, postgres, mlflow_server):
    """Four workers racing for 40 trials of one study on two cores (each start-up is seconds of imports:
    more processes would add start-ups, not racing)."""
    storage = postgres.url(postgres.createdb("optuna_load"), dialect="postgresql+psycopg")  # psycopg 3
    name = create_study(cluster_project, storage, "ridge", "tx", mlflow_server)
    env = {"MLFLOW_TRACKING_URI": mlflow_server.url}
    workers, per_worker = 4, 10
    started = [
        start(
            ["carmkin", "tune", "--study", name, "--n-trials", str(per_worker), "--storage", storage],
            cluster_project,
            env,
            cluster_project / f"load{i}.log",
        )
        for i in range(workers)
    ]
    finish(started)
    total = workers * per_worker
    trials = optuna.load_study(study_name=name, storage=optuna_storage(storage)).trials
    assert sorted(t.number for t in trials) == list(range(total))
    assert all(t.state == optuna.trial.TrialState.COMPLETE for t in trials)
    assert len({t.user_attrs["worker"] for t in trials}) == workers
    logged = trial_runs(mlflow_server, name)
    assert sorted(int(r.data.tags["optuna_trial"]) for r in logged) == list(range(total))


@pytest.mark.e2e
def test_a_sweep_through_submitit_gives_the_basic_launchers_summary(cluster_project, postgres, mlflow_server):
    sweeps = cluster_project / "build/sweeps"
    basic = run_tool(
        [sys.executable, "pipelines/sweep.py", "-m", *SWEEP, f"hydra.sweep.dir={sweeps / 'basic'}"],
        cwd=cluster_project,
        timeout=900,
    )
    assert "sweep summary" in basic.stdout
    storage = postgres.url(postgres.createdb("optuna_sweep"))
    parallel = run_tool(
        [sys.executable, "pipelines/sweep.py", "-m", *SWEEP, "hydra/launcher=carmkin_local"]
        + [f"hydra.sweep.dir={sweeps / 'submitit'}", f"tuning.storage='{storage}'"]
        + [f"tracking.uri='{mlflow_server.url}'", "tracking.experiment=sweep"],
        cwd=cluster_project,
        timeout=900,
    )
    assert "sweep summary" in parallel.stdout
    tables = [pd.read_csv(sweeps / kind / "summary.csv") for kind in ("basic", "submitit")]
    jobs = 2 * 1 * 1  # dof x model x direction
    assert len(tables[0]) == jobs and set(tables[0]["dof"]) == {5, 9}
    assert tables[0]["overall.mae"].notna().all()
    pd.testing.assert_frame_equal(tables[0], tables[1], check_exact=True)
    client = MlflowClient(mlflow_server.url)
    experiment = client.get_experiment_by_name("sweep")
    evaluated = client.search_runs([experiment.experiment_id], "tags.stage = 'evaluate'", max_results=100)
    evaluated = [r for r in evaluated if "mlflow.parentRunId" not in r.data.tags]
    assert len(evaluated) == jobs and len({r.data.tags["pid"] for r in evaluated}) == jobs  # one per job
    assert len(list((sweeps / "submitit/.submitit").glob("*/*_log.out"))) == jobs


def test_a_wrong_password_stops_tune_before_any_work(postgres, tmp_path, monkeypatch, capsys):
    from carmkin.cli.main import main

    monkeypatch.chdir(tmp_path)  # the MLflow store and any SQLite file would be created here
    storage = postgres.url(postgres.createdb("optuna_refused"), password="not-the-password")
    args = ["tune", "--dof", "5", "--direction", "fk", "--family", "ridge", "--component", "tx"]
    with pytest.raises(SystemExit) as exit_info:
        main([*args, "--n-trials", "1", "--storage", storage, "--params", str(ROOT / "params.yaml")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "password authentication failed" in err
    assert "carmkin:***@127.0.0.1" in err and "not-the-password" not in err
    assert list(tmp_path.iterdir()) == []
    tables = postgres.sql("SELECT count(*) FROM pg_tables WHERE schemaname = 'public'", "optuna_refused")
    assert tables.strip() == "0"  # no Optuna schema either
