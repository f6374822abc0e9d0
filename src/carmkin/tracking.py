"""MLflow tracking: one run per stage and DoF, tagged so that the UI lines runs up.

Tags on every run: ``stage``, ``dof``, ``profile``, ``git_commit`` and ``pipeline_id``.
``pipeline_id`` groups the runs of one pipeline execution: it is a hash of the composed
params and the git commit, so every stage of one ``dvc repro`` carries the same value.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

import mlflow
import mlflow.pyfunc

from carmkin.config import get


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


@contextmanager
def stage_run(params: dict, stage: str, dof: int | None = None) -> Iterator[object]:
    """Open an MLflow run for one stage (and DoF) with the standard tags; FAILED if the body raises."""
    mlflow.set_tracking_uri(tracking_uri(params))
    mlflow.set_experiment(str(get(params, "tracking.experiment")))
    commit = git_commit()
    tags = {
        "stage": stage,
        "profile": str(get(params, "profile.name")),
        "git_commit": commit,
        "pipeline_id": pipeline_id(params, commit),
    }
    if dof is not None:
        tags["dof"] = str(dof)
    name = f"{stage}-{dof}dof" if dof is not None else stage
    with mlflow.start_run(run_name=name, tags=tags) as run:
        yield run


class CarmkinPyfunc(mlflow.pyfunc.PythonModel):
    """MLflow wrapper of a :class:`carmkin.models.KinematicsModel` (input and output columns in m/deg).

    MLflow warns once at import that ``predict`` has no type hints: the signature is given
    explicitly when logging instead.
    """

    def load_context(self, context):
        import joblib

        self.model = joblib.load(context.artifacts["bundle"])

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
