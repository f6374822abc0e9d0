"""``carmkin tune``, Optuna workers: several processes (or machines) share one study through its storage.

``carmkin tune --study NAME --storage URL`` rebuilds exactly the cross-validation rows the
``train`` stage tunes on (from the project's data and ``params.yaml``), checks that they give the
study's name (the name carries a hash of settings and data), and runs trials until the study
holds its budget (the family's ``n_trials``, or ``--until N``) of finished trials, counting
every worker's; ``--n-trials K`` instead adds exactly K. Optuna hands each worker its own trials
through the storage, none lost or run twice; on a server database a worker that dies mid-trial
is noticed by the heartbeat (``tuning.heartbeat``) and its trial is run again by another.
``train`` later finds the study complete and only refits.

Create the study once before starting workers (``carmkin tune --dof 9 --direction fk
--family gbm --component tx --n-trials 0`` prints its name), so that parallel processes do
not race to create it.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass

import mlflow
import numpy as np
import optuna

from carmkin import settings
from carmkin.choices import check_dof
from carmkin.cli.arguments import params_argument
from carmkin.config import load_params
from carmkin.data.samples import learning_data, learning_frames
from carmkin.errors import CarmkinError, ConfigError, UnknownChoiceError
from carmkin.kinematics.robot import CarmTable
from carmkin.learning import settings as learning
from carmkin.learning.encoding import Task
from carmkin.learning.tuning import StudySpec, cv_row_index, optuna_storage, run_study, study_spec
from carmkin.paths import PATHS
from carmkin.tracking.runs import stage_run


@dataclass(frozen=True)
class TuneStage:
    """What a worker needs of params.yaml: the pipeline's DoFs and the train stage's study definitions."""

    tracking: settings.TrackingSettings
    dofs: tuple[int, ...]
    train: learning.TrainSettings
    tuning: learning.TuningSettings
    families: dict[str, learning.FamilySettings]


def configure(params: settings.Params) -> TuneStage:
    families = learning.families(params)
    return TuneStage(
        settings.tracking(params),
        tuple(settings.dofs(params)),
        learning.training(params),
        learning.tuning(params),
        families,
    )


@dataclass(frozen=True)
class StudyTarget:
    """What a study name encodes: ``<profile>-dof<N>-<direction>-<family>-<component>-<hash>``."""

    profile: str
    dof: int
    direction: str
    family: str
    component: str

    @classmethod
    def parse(cls, name: str) -> StudyTarget:
        parts = name.split("-")
        if len(parts) < 6 or not parts[-5].startswith("dof"):
            raise CarmkinError(
                f"study name {name!r} is not a carmkin study name "
                "(<profile>-dof<N>-<direction>-<family>-<component>-<hash>)"
            )
        return cls("-".join(parts[:-5]), check_dof(parts[-5][3:]), parts[-4], parts[-3], parts[-2])


def study_data(stage: TuneStage, target: StudyTarget) -> tuple[StudySpec, np.ndarray, np.ndarray]:
    """The spec and the (x, y) cross-validation rows of a study, rebuilt from the project's data."""
    if target.dof not in stage.dofs:
        raise ConfigError("dofs", list(stage.dofs), f"a list that includes the requested DoF {target.dof}")
    if target.profile != stage.tracking.profile:
        raise CarmkinError(
            f"study profile {target.profile!r} differs from params.yaml's profile {stage.tracking.profile!r}"
        )
    task = Task(
        CarmTable(target.dof, pose_convention=stage.train.pose_convention),
        target.direction,
        stage.train.encoding,
    )
    components = {c.name: c for c in task.components}
    if target.component not in components:
        raise UnknownChoiceError(f"{target.direction} component", target.component, components)
    samples, index = learning_data(PATHS, target.dof)
    train_in, train_out = learning_frames(samples, index, target.direction, "train")
    x = task.features(train_in)
    rows = cv_row_index(len(x), stage.train.cv_rows, stage.train.seed)
    spec = study_spec(
        target.profile,
        target.dof,
        target.direction,
        target.family,
        target.component,
        stage.families,
        stage.tuning,
        stage.train,
    )
    return spec, x[rows], task.targets(components[target.component], train_out)[rows]


def tune_command(
    stage: TuneStage,
    storage: str,
    n_trials: int | None = None,
    until: int | None = None,
    study: str | None = None,
    target: StudyTarget | None = None,
) -> dict:
    """Run trials of one study (named, or given by its target) until it holds ``until`` finished trials
    (default: its budget in params.yaml), or exactly ``n_trials`` more (0: only create it); return a
    summary."""
    if n_trials is not None and n_trials < 0:
        raise CarmkinError(f"--n-trials {n_trials} is not allowed: an integer >= 0")
    if until is not None and until < 1:
        raise CarmkinError(f"--until {until} is not allowed: an integer >= 1")
    if n_trials is not None and until is not None:
        raise CarmkinError(
            "give --n-trials (trials this worker adds) or --until (the study's total), not both"
        )
    target = target or StudyTarget.parse(study or "")
    store = optuna_storage(storage, stage.tuning.heartbeat)  # one that cannot be opened stops here
    spec, x, y = study_data(stage, target)
    name = spec.study_name(x, y)
    if study is not None and study != name:
        raise CarmkinError(
            f"study {study!r} was created from other settings or data than params.yaml and "
            f"data/ now give ({name!r}); run the matching commit, or tune {name!r}"
        )
    existing = (
        optuna.load_study(study_name=name, storage=store)
        if name in optuna.get_all_study_names(store)
        else None
    )
    tags = {
        "stage": "tune",
        "dof": str(target.dof),
        "direction": target.direction,
        "family": target.family,
        "component": target.component,
        "profile": target.profile,
    }
    with stage_run(stage.tracking, "tune", target.dof):
        mlflow.set_tags({k: v for k, v in tags.items() if k != "stage"})
        if n_trials == 0 and existing is None:
            optuna.create_study(study_name=name, storage=store, direction="minimize")
            return {"study": name, "created": True, "trials": 0}
        if n_trials == 0:
            return {"study": name, "created": False, "trials": len(existing.trials)}
        best, best_mse, total = run_study(spec, x, y, store, tags, add_trials=n_trials, until=until)
    return {"study": name, "best_cv_mse": best_mse, "trials": total}


def tune_main(args: argparse.Namespace) -> dict:
    """The study from --study or from --dof/--direction/--family/--component; run its trials."""
    stage = configure(settings.Params(load_params(args.params)))
    by_parts = [args.dof, args.direction, args.family, args.component]
    if (args.study is None) == all(v is None for v in by_parts) or (args.study is None and None in by_parts):
        raise CarmkinError(
            "name the study with --study NAME, or give all of --dof --direction --family --component"
        )
    target = (
        None
        if args.study
        else StudyTarget(
            stage.tracking.profile, check_dof(args.dof), args.direction, args.family, args.component
        )
    )
    return tune_command(
        stage, args.storage or stage.tuning.storage, args.n_trials, args.until, args.study, target
    )


DESCRIPTION = (
    "Run trials of one of the train stage's studies in the Optuna storage "
    "--storage (default: params.yaml tuning.storage) until the study holds its budget "
    "(the family's model.NAME.n_trials in params.yaml, or --until N) of finished trials, "
    "counting every worker's; or exactly --n-trials K more. Start the same command on "
    "several processes or machines to share the study. On a server database (postgresql://) "
    "a worker that dies mid-trial is noticed by its missing heartbeat (tuning.heartbeat) and "
    "the trial is run again by another worker. Name the study (--study, as in `optuna "
    "studies` or MLflow's optuna_study tag) or give --dof --direction --family --component; "
    "--n-trials 0 only creates it and prints its name."
)


def arguments(verb: argparse.ArgumentParser) -> None:
    verb.add_argument(
        "--study", default=None, help="study name <profile>-dof<N>-<direction>-<family>-<component>-<hash>"
    )
    verb.add_argument(
        "--dof", default=None, help="with --direction, --family, --component instead of --study"
    )
    verb.add_argument("--direction", default=None, help="fk or ik")
    verb.add_argument("--family", default=None, help="model family, e.g. gbm")
    verb.add_argument("--component", default=None, help="pose component (fk) or joint code (ik)")
    verb.add_argument(
        "--n-trials", type=int, default=None, help="trials this worker adds (0: create the study only)"
    )
    verb.add_argument(
        "--until", type=int, default=None, help="finished trials the study must hold (default: its budget)"
    )
    verb.add_argument("--storage", default=None, help="Optuna storage URL (sqlite:///..., postgresql://...)")
    params_argument(verb)


def run(args: argparse.Namespace) -> int:
    print(json.dumps(tune_main(args), sort_keys=True))
    return 0
