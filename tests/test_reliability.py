"""Interruption and workers on real sandbox copies: SIGTERM / SIGKILL mid-stage, two Optuna workers on one
study in a journal file, and a grid through DVC's queue (Hydra sweeps: tests/test_scaleout.py)."""

from __future__ import annotations

import json
import signal
import sqlite3
import subprocess
import sys
from contextlib import closing

import optuna
import pandas as pd
import pytest
import yaml

from carmkin.cli.sandbox import make_sandbox
from carmkin.files import sha256_file
from carmkin.learning.tuning import optuna_storage, study_spec
from carmkin.settings import Params
from carmkin.stages.train import configure
from tests.conftest import ROOT, TOOL_TIMEOUT_S, output, run_tool, start, tool_env, wait_for

#: The module's deadline per test: above its longest test's own waits (two commands of TOOL_TIMEOUT_S and the
#: waits between), so that those fire first and say what they waited for.
pytestmark = [pytest.mark.e2e, pytest.mark.timeout(3 * TOOL_TIMEOUT_S)]
SMALL = ["profile=smoke", "dofs=[5]", "interpret.dofs=[5]"]


@pytest.fixture(scope="module")
def small_project(tmp_path_factory):
    """A 5-DoF smoke sandbox with data and splits, training three of the paper's families (the SIGTERM test
    trains twice; the workers' test tunes knn)."""
    families = ["model=[paper_ridge,paper_knn,paper_gbm]"]
    project = make_sandbox(tmp_path_factory.mktemp("small") / "project", [*SMALL, *families], root=ROOT)
    run_tool(["dvc", "repro", "split@5"], cwd=project)
    return project


def runs(project, stage: str):
    from mlflow import MlflowClient

    client = MlflowClient(f"sqlite:///{project / 'mlflow.db'}")
    experiment = client.get_experiment_by_name("carmkin")
    if experiment is None:
        return []
    return [
        r
        for r in client.search_runs([experiment.experiment_id], max_results=50000)
        if r.data.tags.get("stage") == stage and "mlflow.parentRunId" not in r.data.tags
    ]


def finished_trials(project) -> int:
    """Finished Optuna trials in the project's SQLite storage, read-only: opening it through Optuna
    while the stage creates it would race the stage at creating the schema."""
    path = project / "optuna.db"
    if not path.exists():
        return 0
    try:
        with closing(sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5)) as db:
            return db.execute(
                "SELECT COUNT(*) FROM trials WHERE state IN ('COMPLETE', 'PRUNED', 'FAIL')"
            ).fetchone()[0]
    except sqlite3.OperationalError:  # no schema yet, or locked for a moment
        return 0


def running_stage_runs(project, stage: str) -> int:
    """RUNNING MLflow runs tagged ``stage``, read-only from the SQLite store (0 while it is created)."""
    path = project / "mlflow.db"
    if not path.exists():
        return 0
    query = (
        "SELECT COUNT(*) FROM runs JOIN tags ON tags.run_uuid = runs.run_uuid AND tags.key = 'stage' "
        "WHERE runs.status = 'RUNNING' AND tags.value = ?"
    )
    try:
        with closing(sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5)) as db:
            return db.execute(query, (stage,)).fetchone()[0]
    except sqlite3.OperationalError:  # no schema yet, or locked for a moment
        return 0


def experiment_running(project) -> bool:
    """Whether a queued experiment of ``project`` is running: a ``dvc exp exec-run`` process in its folder
    (the queue's workers run each experiment in a temporary copy under .dvc/tmp)."""
    import psutil

    for process in psutil.process_iter(["cmdline", "cwd"]):
        cmdline, cwd = process.info["cmdline"] or [], process.info["cwd"] or ""
        if "exec-run" in cmdline and cwd.startswith(str(project)):
            return True
    return False


def test_sigterm_mid_training_ends_the_run_killed_and_a_rerun_resumes(small_project):
    process = start(["pipelines/train.py", "--dof", "5"], small_project)
    wait_for(lambda: finished_trials(small_project) >= 6, 300, "six finished trials", process)
    process.send_signal(signal.SIGTERM)
    process.wait(timeout=120)
    err = output(process)
    assert process.returncode == 143, err[-2000:]
    assert "stopped (terminated by signal 15)" in err and "Traceback" not in err
    assert [r.info.status for r in runs(small_project, "train")] == ["KILLED"]
    assert not list((small_project / "models").rglob("*.tmp"))
    before = finished_trials(small_project)
    run_tool([sys.executable, "pipelines/train.py", "--dof", "5"], cwd=small_project)
    statuses = sorted(r.info.status for r in runs(small_project, "train"))
    assert statuses == ["FINISHED", "KILLED"]
    storage = f"sqlite:///{small_project / 'optuna.db'}"
    stage = configure(Params(yaml.safe_load((small_project / "params.yaml").read_text())), 5)
    failed = total = expected = 0
    for summary in optuna.get_all_study_summaries(storage):
        trials = optuna.load_study(study_name=summary.study_name, storage=storage).trials
        states = [t.state for t in trials]
        profile, _, direction, family, component = summary.study_name.split("-")[:5]
        budget = study_spec(
            profile, 5, direction, family, component, stage.families, stage.tuning, stage.train
        )
        # every study reaches its budget (a grid: its size); the trial SIGTERM ended is FAIL, not counted
        assert (
            states.count(optuna.trial.TrialState.COMPLETE) + states.count(optuna.trial.TrialState.PRUNED)
            == budget.n_trials
        )
        failed += states.count(optuna.trial.TrialState.FAIL)
        total, expected = total + len(trials), expected + budget.n_trials
    # resumed, not restarted: the trials finished before the signal count towards the budgets (a restart
    # would run whole budgets beside them), and only the one trial the signal ended is extra
    assert before >= 6 and failed <= 1 and total == expected + failed


#: The killed generation's target: millions of free samples, which it cannot reach before the signal whatever
#: the machine's speed (it is stopped once it reports progress); then the reruns' own target.
UNREACHED, RERUN = 5_000_000, 3_000


def test_sigkill_mid_generation_leaves_no_partial_file_and_same_bytes_after_rerun(tmp_path):
    project = make_sandbox(tmp_path / "kill", [*SMALL, f"generate.n_free.dof5={UNREACHED}"], root=ROOT)
    samples = project / "data/raw/dof5/samples.parquet"
    process = start(["pipelines/generate.py", "--dof", "5"], project)
    wait_for(
        lambda: running_stage_runs(project, "generate") == 1, 300, "the generate run to be RUNNING", process
    )
    wait_for(lambda: "generate 5-DoF:" in output(process), 300, "generation to report progress", process)
    process.send_signal(signal.SIGSTOP)  # frozen while it generates: nothing written yet
    assert process.poll() is None and not samples.exists(), "generation ended before it was stopped"
    process.kill()
    process.wait(timeout=60)
    assert not samples.exists() and not list(project.glob("data/raw/dof5/*.tmp"))
    assert [r.info.status for r in runs(project, "generate")] == ["RUNNING"]
    overrides = [*SMALL, f"generate.n_free.dof5={RERUN}"]
    run_tool(["carmkin", "params", "--output", "params.yaml", *overrides], cwd=project)
    run_tool([sys.executable, "pipelines/generate.py", "--dof", "5"], cwd=project)
    assert sorted(r.info.status for r in runs(project, "generate")) == ["FINISHED", "KILLED"]
    first = sha256_file(samples)
    samples.unlink()
    run_tool([sys.executable, "pipelines/generate.py", "--dof", "5"], cwd=project)
    assert sha256_file(samples) == first
    assert (pd.read_parquet(samples)["label"] == "free").sum() == RERUN


def test_two_workers_share_one_study_without_losing_or_repeating_trials(small_project):
    from mlflow import MlflowClient

    # Optuna's journal file: many processes, one machine
    storage = f"journal:{small_project / 'optuna-workers.log'}"
    created = run_tool(
        [
            "carmkin",
            "tune",
            "--dof",
            "5",
            "--direction",
            "fk",
            "--family",
            "knn",
            "--component",
            "tz",
            "--n-trials",
            "0",
            "--storage",
            storage,
        ],
        cwd=small_project,
    )
    name = json.loads(created.stdout.strip().splitlines()[-1])["study"]
    workers = [
        subprocess.Popen(
            ["carmkin", "tune", "--study", name, "--n-trials", "4", "--storage", storage],
            cwd=small_project,
            env=tool_env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(2)
    ]
    for worker in workers:
        _, err = worker.communicate(timeout=600)
        assert worker.returncode == 0, err[-3000:]
    study = optuna.load_study(study_name=name, storage=optuna_storage(storage))
    finished = [t for t in study.trials if t.state.is_finished()]
    assert len(finished) == 8 and sorted(t.number for t in study.trials) == list(range(8))
    client = MlflowClient(f"sqlite:///{small_project / 'mlflow.db'}")
    experiment = client.get_experiment_by_name("carmkin")
    # stage 'tune': the workers' trials (train@5 of the SIGTERM test logs trials of a same-named study
    # in its own SQLite storage)
    trials = client.search_runs(
        [experiment.experiment_id],
        f"tags.optuna_study = '{name}' and tags.optuna_state = 'COMPLETE' and tags.stage = 'tune'",
        max_results=1000,
    )
    assert len(trials) == len([t for t in finished if t.state == optuna.trial.TrialState.COMPLETE])
    assert min(r.data.metrics["cv_mse"] for r in trials) == pytest.approx(study.best_value)
    mismatch = subprocess.run(
        ["carmkin", "tune", "--study", name[:-10] + "0123456789", "--n-trials", "1", "--storage", storage],
        cwd=small_project,
        env=tool_env(),
        capture_output=True,
        text=True,
    )
    assert mismatch.returncode == 2 and "was created from other settings or data" in mismatch.stderr


def test_the_same_grid_through_the_dvc_queue(small_project):
    """Two experiments of one family each through `dvc queue` on the small project: its data and splits
    (the same params) are not made again, each experiment trains and evaluates its family alone."""
    project = small_project
    for family in ("ridge", "knn"):
        run_tool(
            [
                "dvc",
                "exp",
                "run",
                "--queue",
                "-S",
                "profile=smoke",
                "-S",
                "dofs=[5]",
                "-S",
                "interpret.dofs=[5]",
                "-S",
                f"model={family}",
                "-n",
                f"grid-{family}",
                "evaluate@5",
            ],
            cwd=project,
        )
    run_tool(["dvc", "queue", "start", "-j", "2"], cwd=project)
    # `dvc queue status` (a process: 1.5 s of a core) is asked only while no experiment runs
    wait_for(
        lambda: (
            not experiment_running(project)
            and "Running" not in (q := run_tool(["dvc", "queue", "status"], cwd=project).stdout)
            and "Queued" not in q
        ),
        900,
        "the queue to drain",
        interval=5,
    )
    shown = json.loads(run_tool(["dvc", "exp", "show", "--json"], cwd=project).stdout)
    experiments = {e["name"]: e for rev in shown for e in (rev.get("experiments") or [])}
    for family in ("ridge", "knn"):
        run = experiments[f"grid-{family}"]["revs"][0]
        assert run["data"]["params"]["params.yaml"]["data"]["model"].keys() == {family}
        metrics = run["data"]["metrics"]["reports/metrics/evaluate/dof5.json"]["data"]
        assert {key.split("/")[1] for key in metrics["test"]} == {family}
        log = run_tool(["dvc", "queue", "logs", f"grid-{family}"], cwd=project).stdout
        assert "Stage 'split@5' didn't change, skipping" in log and "Running stage 'train@5'" in log, log
