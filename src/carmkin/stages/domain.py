"""Stage ``domain``: refit every family (its chosen hyperparameters; MLPs as ensembles, see
:func:`carmkin.learning.refit.refit`) on the domain split's training
clusters; metrics on held-in validation rows (split ``domain_val``) and on the withheld workspace
clusters (split ``domain_test``)."""

from __future__ import annotations

from dataclasses import dataclass

import mlflow
import pandas as pd

from carmkin import settings
from carmkin.data.samples import learning_data, learning_frames, subsample
from carmkin.files import write_csv
from carmkin.learning import settings as learning
from carmkin.learning.metrics import evaluate_split, tidy
from carmkin.learning.models import load_model
from carmkin.learning.refit import refit_bundle
from carmkin.paths import PATHS
from carmkin.tracking.runs import log_table, stage_run


@dataclass(frozen=True)
class DomainStage:
    tracking: settings.TrackingSettings
    domain: settings.DomainSettings
    directions: tuple[str, ...]
    seed: int
    families: dict[str, learning.FamilySettings]


def configure(params: settings.Params, dof: int) -> DomainStage:
    return DomainStage(
        settings.tracking(params),
        settings.domain(params),
        learning.directions(params),
        learning.seed(params),
        learning.families(params),
    )


def run(stage: DomainStage, dof: int) -> pd.DataFrame:
    chosen, seed = stage.domain, stage.seed
    samples, index = learning_data(PATHS, dof)
    tables = []
    with stage_run(stage.tracking, "domain", dof):
        for direction in stage.directions:
            frames = {
                s: learning_frames(samples, index, direction, s, column="domain_split")
                for s in ("train", "val", "test")
            }
            train = subsample(frames["train"], chosen.max_train_rows, seed)
            evaluated = {f"domain_{s}": subsample(frames[s], chosen.max_rows, seed) for s in ("val", "test")}
            for family, spec in stage.families.items():
                tuned = load_model(PATHS.model(dof, direction, family))
                model = refit_bundle(tuned, spec, tuned.task, train, evaluated["domain_val"], seed)
                metrics = {s: evaluate_split(tuned.task, model.predict, *f) for s, f in evaluated.items()}
                tables.append(
                    tidy(metrics, profile=stage.tracking.profile, dof=dof, direction=direction, family=family)
                )
        table = pd.concat(tables, ignore_index=True)
        write_csv(PATHS.table("domain", dof), table)
        log_table(table[table["component"] == "overall"])
        mlflow.log_artifact(str(PATHS.table("domain", dof)))
    return table
