"""MLflow tracking: one run per stage and DoF, tagged so that the UI lines runs up.

Tags on every run: ``stage``, ``dof``, ``profile``, ``git_commit``, ``pipeline_id``, and
``host`` / ``pid`` of the stage process (used to close the runs of a killed process).
``pipeline_id`` groups the runs of one pipeline execution: it is a hash of the composed
params and the git commit, so every stage of one ``dvc repro`` carries the same value.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import socket
import threading
from collections.abc import Iterator, Mapping
from contextlib import contextmanager

import mlflow
import numpy as np

from carmkin.errors import Terminated, interruption
from carmkin.provenance import git_commit
from carmkin.settings import TrackingSettings


def tracking_uri(settings: TrackingSettings) -> str:
    """``MLFLOW_TRACKING_URI`` from the environment if set, else ``tracking.uri`` of the params."""
    return os.environ.get("MLFLOW_TRACKING_URI") or settings.uri


def open_experiment(settings: TrackingSettings):
    """Point MLflow at the store (:func:`tracking_uri`) and return the experiment, created if absent."""
    mlflow.set_tracking_uri(tracking_uri(settings))
    return mlflow.set_experiment(settings.experiment)


def pipeline_id(params_fingerprint: str, commit: str) -> str:
    """Short hash shared by all runs of one configuration at one commit (the dirty flag is ignored:
    ``dvc repro`` itself rewrites dvc.lock between stages)."""
    blob = params_fingerprint + commit.removesuffix("-dirty")
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


def flatten(mapping: Mapping, prefix: str = "") -> dict[str, object]:
    """{"a": {"b": 1}} -> {"a.b": 1}; lists become their JSON text."""
    flat: dict[str, object] = {}
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, f"{name}."))
        else:
            flat[name] = json.dumps(value) if isinstance(value, list) else value
    return flat


#: Modules whose calls a SIGTERM must not break into: an exception raised inside an open database
#: transaction leaves its lock held, and ending the runs KILLED then fails on it ("database is locked").
DATABASE_MODULES = ("sqlalchemy.", "sqlite3", "mlflow.store.", "optuna.storages.")
#: Seconds after which a SIGTERM that arrived inside a database call is delivered again.
SIGTERM_RETRY_S = 0.05


def _in_database_call(frame) -> bool:
    while frame is not None:
        if frame.f_globals.get("__name__", "").startswith(DATABASE_MODULES):
            return True
        frame = frame.f_back
    return False


def _terminate_handler(owner: int):
    """SIGTERM handler for the stage process ``owner``: Terminated, raised outside database calls (inside one,
    the signal is sent again a moment later); forked children (worker pools) just terminate."""

    def handler(signum, frame):
        if os.getpid() != owner:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        if _in_database_call(frame):
            again = threading.Timer(SIGTERM_RETRY_S, os.kill, (owner, signum))
            again.daemon = True
            again.start()
            return
        raise Terminated(f"terminated by signal {signum}")

    return handler


def close_orphaned_runs(client, experiment_id: str) -> list[str]:
    """Mark KILLED the RUNNING runs whose stage process (tags ``host``, ``pid``) no longer exists on this
    host, and their nested runs: what a SIGKILL leaves behind. Returns the run ids closed."""
    host = socket.gethostname()
    running = client.search_runs([experiment_id], "attributes.status = 'RUNNING'", max_results=50000)
    dead = {
        r.info.run_id
        for r in running
        if r.data.tags.get("host") == host and "pid" in r.data.tags and not _alive(int(r.data.tags["pid"]))
    }
    closed: set[str] = set()
    while dead - closed:
        closed |= dead
        dead |= {r.info.run_id for r in running if r.data.tags.get("mlflow.parentRunId") in closed}
    for run_id in closed:
        client.set_terminated(run_id, status="KILLED")
    return sorted(closed)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@contextmanager
def stage_run(settings: TrackingSettings, stage: str, dof: int | None = None) -> Iterator[object]:
    """Open an MLflow run for one stage (and DoF) with the standard tags.

    The run ends FINISHED, FAILED if the body raises, or KILLED on SIGTERM / Ctrl-C (SIGTERM is
    turned into an exception for the run's duration). Runs left RUNNING by a killed process
    (SIGKILL) are marked KILLED when the next stage run starts.
    """
    experiment = open_experiment(settings)
    close_orphaned_runs(mlflow.MlflowClient(), experiment.experiment_id)
    commit = git_commit()
    tags = {
        "stage": stage,
        "profile": settings.profile,
        "git_commit": commit,
        "pipeline_id": pipeline_id(settings.params_fingerprint, commit),
        "host": socket.gethostname(),
        "pid": str(os.getpid()),
    }
    if dof is not None:
        tags["dof"] = str(dof)
    name = f"{stage}-{dof}dof" if dof is not None else stage
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate_handler(os.getpid())) if main_thread else None
    run = mlflow.start_run(run_name=name, tags=tags)
    try:
        yield run
    except BaseException as exc:
        _end_all_runs("KILLED" if interruption(exc) else "FAILED")
        raise
    else:
        mlflow.end_run("FINISHED")
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)


def stage_times(run) -> list[tuple[str, str, float]]:
    """(stage, DoF or "", wall seconds) of the FINISHED top-level stage runs of the pipeline execution ``run``
    belongs to (its ``pipeline_id`` tag) but of its own stage, the latest per stage and DoF, in the order they
    started: read from the store, not typed."""
    client = mlflow.MlflowClient()
    query = f"tags.pipeline_id = '{run.data.tags['pipeline_id']}' and attributes.status = 'FINISHED'"
    latest: dict[tuple[str, str], tuple[int, float]] = {}
    for found in client.search_runs([run.info.experiment_id], query, max_results=50000):
        tags = found.data.tags
        if "mlflow.parentRunId" in tags or tags.get("stage") in (None, run.data.tags["stage"]):
            continue  # nested runs, and the asking stage's own runs
        key = (tags["stage"], tags.get("dof", ""))
        seconds = (found.info.end_time - found.info.start_time) / 1000.0
        if key not in latest or found.info.start_time > latest[key][0]:
            latest[key] = (found.info.start_time, seconds)
    ordered = sorted(latest.items(), key=lambda item: item[1][0])  # in the order they started
    return [(stage, dof, seconds) for (stage, dof), (_, seconds) in ordered]


def _end_all_runs(status: str) -> None:
    """End the active run and any nested runs still open above it."""
    while mlflow.active_run() is not None:
        mlflow.end_run(status)


def log_numbers(summary: Mapping) -> None:
    """Every number of a (nested) summary as an MLflow metric, except the ``dof`` and ``seed`` keys."""
    numbers = {
        k: float(v)
        for k, v in flatten(summary).items()
        if isinstance(v, (int, float)) and not isinstance(v, bool) and k not in ("dof", "seed")
    }
    mlflow.log_metrics(numbers)


def log_table(table, prefix: str = "") -> None:
    """The finite values of a tidy result table as metrics
    ``<direction>.<family>.<split>.<component>.<metric>``."""
    mlflow.log_metrics(
        {
            f"{prefix}{r.direction}.{r.family}.{r.split}.{r.component}.{r.metric}": float(r.value)
            for r in table.itertuples()
            if np.isfinite(r.value)
        }
    )
