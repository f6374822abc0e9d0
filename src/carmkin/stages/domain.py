"""Stage ``domain``: refit every family (its chosen hyperparameters; MLPs as ensembles, see
:func:`carmkin.learning.refit.refit`) on the domain split's training clusters; metrics on held-in
validation rows (split ``domain_val``) and on the withheld workspace clusters (split ``domain_test``).
The networks refit on ``train.network_workers`` processes while the other families refit here,
``train.fit_threads`` components at once (the same models either way, tested)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import mlflow
import pandas as pd
import torch

from carmkin import settings
from carmkin.data.samples import learning_data, learning_frames, subsample
from carmkin.files import write_csv
from carmkin.learning import settings as learning
from carmkin.learning.metrics import evaluate_split, tidy
from carmkin.learning.models import load_model
from carmkin.learning.refit import Refits
from carmkin.paths import PATHS
from carmkin.tracking.runs import log_table, stage_run


@dataclass(frozen=True)
class DomainStage:
    tracking: settings.TrackingSettings
    domain: settings.DomainSettings
    train: learning.TrainSettings  # directions, seed, the network workers and the component threads
    families: dict[str, learning.FamilySettings]


def configure(params: settings.Params, dof: int) -> DomainStage:
    return DomainStage(
        settings.tracking(params),
        settings.domain(params),
        learning.training(params),
        learning.families(params),
    )


def run(stage: DomainStage, dof: int) -> pd.DataFrame:
    domain, seed, threads = stage.domain, stage.train.seed, stage.train.fit_threads
    samples, index = learning_data(PATHS, dof)
    torch.set_num_threads(stage.train.torch_threads)
    with stage_run(stage.tracking, "domain", dof), Refits(stage.train) as refits:
        cells, jobs = [], []
        for direction in stage.train.directions:
            frames = {
                s: learning_frames(samples, index, direction, s, column="domain_split")
                for s in ("train", "val", "test")
            }
            evaluated = {f"domain_{s}": subsample(frames[s], domain.max_rows, seed) for s in ("val", "test")}
            rows = {
                "train": subsample(frames["train"], domain.max_train_rows, seed),
                "val": evaluated["domain_val"],
            }
            for family, spec in stage.families.items():
                tuned = load_model(PATHS.model(dof, direction, family))
                jobs.append(refits.job(tuned, spec, rows, seed))
                cells.append(({"direction": direction, "family": family}, tuned.task, evaluated))
        tables = []
        for (keys, task, evaluated), futures in zip(cells, refits.submit_all(jobs), strict=True):
            predict = partial(futures[keys["family"]].result().predict, threads=threads)
            metrics = {s: evaluate_split(task, predict, *f) for s, f in evaluated.items()}
            tables.append(tidy(metrics, profile=stage.tracking.profile, dof=dof, **keys))
        table = pd.concat(tables, ignore_index=True)
        write_csv(PATHS.table("domain", dof), table)
        log_table(table[table["component"] == "overall"])
        mlflow.log_artifact(str(PATHS.table("domain", dof)))
    return table
