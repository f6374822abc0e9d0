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
import subprocess
import threading
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

import mlflow
import mlflow.pyfunc

from carmkin.config import get
from carmkin.errors import Terminated, interruption


def tracking_uri(params: dict) -> str:
    """``MLFLOW_TRACKING_URI`` from the environment if set, else ``tracking.uri`` of the params."""
    return os.environ.get("MLFLOW_TRACKING_URI") or str(get(params, "tracking.uri"))


def git_commit(cwd: Path | None = None) -> str:
    """HEAD's commit hash with ``-dirty`` when tracked files changed; ``unknown`` outside git."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True,
                                text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=cwd,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + ("-dirty" if dirty else "")


def pipeline_id(params: dict, commit: str) -> str:
    """Short hash shared by all runs of one configuration at one commit (the dirty flag is ignored:
    ``dvc repro`` itself rewrites dvc.lock between stages)."""
    blob = json.dumps(params, sort_keys=True) + commit.removesuffix("-dirty")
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


def _terminate_handler(owner: int):
    """SIGTERM handler for the stage process ``owner``; forked children (worker pools) just terminate."""

    def handler(signum, frame):
        if os.getpid() != owner:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        raise Terminated(f"terminated by signal {signum}")

    return handler


def close_orphaned_runs(client, experiment_id: str) -> list[str]:
    """Mark KILLED the RUNNING runs whose stage process (tags ``host``, ``pid``) no longer exists on this
    host, and their nested runs: what a SIGKILL leaves behind. Returns the run ids closed."""
    host = socket.gethostname()
    running = client.search_runs([experiment_id], "attributes.status = 'RUNNING'", max_results=50000)
    dead = {r.info.run_id for r in running if r.data.tags.get("host") == host and "pid" in r.data.tags
            and not _alive(int(r.data.tags["pid"]))}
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
def stage_run(params: dict, stage: str, dof: int | None = None) -> Iterator[object]:
    """Open an MLflow run for one stage (and DoF) with the standard tags.

    The run ends FINISHED, FAILED if the body raises, or KILLED on SIGTERM / Ctrl-C (SIGTERM is
    turned into an exception for the run's duration). Runs left RUNNING by a killed process
    (SIGKILL) are marked KILLED when the next stage run starts.
    """
    mlflow.set_tracking_uri(tracking_uri(params))
    experiment = mlflow.set_experiment(str(get(params, "tracking.experiment")))
    close_orphaned_runs(mlflow.MlflowClient(), experiment.experiment_id)
    commit = git_commit()
    tags = {
        "stage": stage,
        "profile": str(get(params, "profile.name")),
        "git_commit": commit,
        "pipeline_id": pipeline_id(params, commit),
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


def _end_all_runs(status: str) -> None:
    """End the active run and any nested runs still open above it."""
    while mlflow.active_run() is not None:
        mlflow.end_run(status)


class CarmkinPyfunc(mlflow.pyfunc.PythonModel):
    """MLflow wrapper of a :class:`carmkin.models.KinematicsModel` (input and output columns in m/deg).

    MLflow warns once at import that ``predict`` has no type hints: the signature is given
    explicitly when logging instead.
    """

    def load_context(self, context):
        import joblib

        self.model = joblib.load(context.artifacts["bundle"]).single_threaded()

    def predict(self, context, model_input, params=None):
        return self.model.predict(model_input)


def log_kinematics_model(bundle_path: Path, example_inputs, example_outputs, name: str = "model") -> str:
    """Log a fitted model bundle as an MLflow pyfunc model with signature and input example; return its URI."""
    from mlflow.models import infer_signature

    info = mlflow.pyfunc.log_model(
        name=name, python_model=CarmkinPyfunc(), artifacts={"bundle": str(bundle_path)},
        signature=infer_signature(example_inputs, example_outputs), input_example=example_inputs,
        pip_requirements=["carmkin", "mlflow", "scikit-learn", "torch", "pin"])
    return info.model_uri
