"""Hydra multirun sweeps (``pipelines/sweep.py``): each job runs one DoF and direction through the
same generate, split, train and evaluate stages as ``dvc repro``, in its own folder.

The MLflow store and the Optuna storage stay the project's (relative SQLite paths are made
absolute against the directory the sweep was started from; ``MLFLOW_TRACKING_URI`` still
wins). Before the first job :class:`SharedStoresCallback` creates the Optuna schema and the MLflow
experiment once, so that jobs running in parallel (``hydra/launcher=carmkin_local`` or
``carmkin_slurm``) never race at creating them. Each job writes ``summary.json``; at the end of a
multirun :class:`SummaryCallback` prints one table of every job's test metrics and writes it to
``summary.csv`` in the sweep folder.
"""

from __future__ import annotations

import importlib
import json
from pathlib import Path

import pandas as pd
import yaml
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from carmkin.choices import DIRECTIONS, check_dof
from carmkin.config import validate
from carmkin.errors import UnknownChoiceError
from carmkin.files import write_csv, write_json
from carmkin.settings import Params

SUMMARY_METRICS = {
    "fk": [("overall", "mae"), ("overall", "r2"), ("rotation_geodesic", "median_deg")],
    "ik": [("overall", "mae"), ("task_position", "median_mm"), ("task_rotation", "median_deg")],
}


def _absolute_sqlite(uri: str, root: Path) -> str:
    prefix = "sqlite:///"
    if uri.startswith(prefix) and not uri[len(prefix) :].startswith("/"):
        return prefix + str((root / uri[len(prefix) :]).resolve())
    return uri


def job_params(cfg: DictConfig, root: Path) -> tuple[dict, int, str]:
    """The pipeline params of one sweep job (checked like params.yaml), its DoF and direction."""
    params = OmegaConf.to_container(
        OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]), resolve=True
    )
    dof, direction = check_dof(params.pop("dof")), params.pop("direction")
    if direction not in DIRECTIONS:
        raise UnknownChoiceError("direction", direction, DIRECTIONS)
    params["dofs"] = [dof]
    params["interpret"]["dofs"] = [dof]  # must be drawn from dofs; a sweep job does not run interpret
    params["train"]["directions"] = [direction]
    # Generation in this process, not in a pool: dataset.generate forks its workers, and a fork of a
    # sweep process whose earlier jobs started threads (MLflow, torch, SQLAlchemy) can hang on a copied
    # lock. One process gives the same bytes (see generate.workers).
    params["generate"]["workers"] = 1
    params["tracking"]["uri"] = _absolute_sqlite(str(params["tracking"]["uri"]), root)
    params["tuning"]["storage"] = _absolute_sqlite(str(params["tuning"]["storage"]), root)
    validate(params)
    return params, dof, direction


#: The DVC stage whose results a sweep job reports; the job runs it and every stage it needs (:func:`chain`).
JOB_TARGET = "evaluate"


def chain(target: str, dvc_file: Path) -> list[str]:
    """The per-DoF stages of ``dvc_file`` that ``target`` needs (a stage needs another when one of its deps
    lies at or under one of the other's outs), ``target`` last, each after the stages it needs."""
    stages = yaml.safe_load(dvc_file.read_text())["stages"]
    body = {name: stage.get("do", stage) for name, stage in stages.items()}
    outs = {
        name: [next(iter(o)) if isinstance(o, dict) else o for o in b.get("outs", [])]
        for name, b in body.items()
    }

    def needs(name: str) -> list[str]:
        deps = body[name].get("deps", [])
        return [
            o
            for o in body
            if o != name and any(d == p or d.startswith(p + "/") for d in deps for p in outs[o])
        ]

    ordered: list[str] = []

    def visit(name: str) -> None:
        for other in needs(name):
            if other not in ordered:
                visit(other)
        ordered.append(name)

    visit(target)
    return ordered


def run_job(cfg: DictConfig, root: Path) -> dict:
    """Run one (DoF, direction) in the current folder through the code of the DVC stages :data:`JOB_TARGET`
    needs (dvc.yaml's chain: generate, split, train, evaluate); return its summary."""
    params, dof, direction = job_params(cfg, root)
    outputs = {}
    for name in chain(JOB_TARGET, root / "dvc.yaml"):
        stage = importlib.import_module(f"carmkin.stages.{name}")
        outputs[name] = stage.run(stage.configure(Params(params), dof), dof)
    results, training = outputs[JOB_TARGET], outputs["train"]
    test = results[results["split"] == "test"].set_index(["family", "component", "metric"])["value"]
    summary = {
        "profile": params["profile"]["name"],
        "dof": dof,
        "direction": direction,
        "train_s": training["duration_s"],
        "families": {},
    }
    for family in params["model"]:
        summary["families"][family] = {
            f"{c}.{m}": float(test[family, c, m]) for c, m in SUMMARY_METRICS[direction]
        }
    write_json("summary.json", summary)
    return summary


def summary_table(sweep_dir: Path) -> pd.DataFrame:
    """One row per (job, family) from the jobs' summary.json files."""
    rows = []
    for path in sorted(
        sweep_dir.glob("*/summary.json"),
        key=lambda p: int(p.parent.name) if p.parent.name.isdigit() else p.parent.name,
    ):
        job = json.loads(path.read_text())
        for family, metrics in job["families"].items():
            rows.append(
                {
                    "job": path.parent.name,
                    "profile": job["profile"],
                    "dof": job["dof"],
                    "direction": job["direction"],
                    "family": family,
                    **metrics,
                }
            )
    return pd.DataFrame(rows)


class SharedStoresCallback(Callback):
    """Before any job of a multirun: open the Optuna storage (creating its schema) and the MLflow experiment
    the jobs will share, once, from the launching process."""

    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        from carmkin import settings
        from carmkin.learning.settings import tuning as tuning_settings
        from carmkin.learning.tuning import optuna_storage
        from carmkin.tracking.runs import open_experiment

        params = Params(job_params(config, Path.cwd())[0])
        tuning = tuning_settings(params)
        optuna_storage(tuning.storage, tuning.heartbeat)
        open_experiment(settings.tracking(params))


class SummaryCallback(Callback):
    """At the end of a multirun: print every job's test metrics as one table and save it as summary.csv."""

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        table = summary_table(sweep_dir)
        if table.empty:
            print(f"sweep {sweep_dir}: no job wrote a summary")
            return
        write_csv(sweep_dir / "summary.csv", table)
        with pd.option_context("display.width", 200, "display.max_columns", 20):
            print(f"\nsweep summary ({sweep_dir / 'summary.csv'}; test split, mm / deg):")
            print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
