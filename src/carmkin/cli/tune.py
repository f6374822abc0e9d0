"""``carmkin tune``: an Optuna worker adding trials to one of the train stage's studies
(carmkin.stages.tune)."""

from __future__ import annotations

import argparse

from carmkin.choices import check_dof
from carmkin.config import load_params
from carmkin.errors import CarmkinError
from carmkin.settings import Params
from carmkin.stages.tune import StudyTarget, configure, tune_command


def tune_main(args: argparse.Namespace) -> dict:
    """The study from --study or from --dof/--direction/--family/--component; run its trials."""
    stage = configure(Params(load_params(args.params)))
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
