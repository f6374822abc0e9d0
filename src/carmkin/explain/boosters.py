"""Is the paper's exact-split booster the difference? The boosting family's FK and IK models at
``explain.dof`` refit with scikit-learn's GradientBoostingRegressor and with their own booster, on
``explain.booster_rows`` training rows drawn with each of ``explain.booster_seeds`` seeds: per component, the
difference of the mean test MAE against the seed spread."""

from __future__ import annotations

import pandas as pd

from carmkin.data.samples import learning_data, learning_frames, subsample
from carmkin.explain.inputs import ExplainStage
from carmkin.learning.boosters import booster_errors
from carmkin.learning.models import load_model
from carmkin.paths import PATHS


def booster_comparison(stage: ExplainStage) -> pd.DataFrame:
    """The boosting family's FK and IK models at ``explain.dof``, each component with its chosen
    hyperparameters, refit with scikit-learn's exact-split GradientBoostingRegressor (the paper's booster) and
    with the family's own, on ``explain.booster_rows`` training rows drawn with each of
    ``explain.booster_seeds`` seeds (the models' seed too), ``train.fit_threads`` fits at once: test MAE per
    booster and seed on the evaluate stage's test rows."""
    dof, family, explain = stage.explain.dof, stage.family, stage.explain
    threads = stage.train.fit_threads
    samples, index = learning_data(PATHS, dof)
    seeds = [explain.seed + k for k in range(explain.booster_seeds)]
    boosters = {"exact": {"booster": "exact"}, str(family.fixed["booster"]): {}}
    tables = []
    for direction in stage.train.directions:
        tuned = load_model(PATHS.model(dof, direction, family.name))
        train, test = (learning_frames(samples, index, direction, s) for s in ("train", "test"))
        test = subsample(test, stage.max_rows, stage.train.seed)
        hyperparameters = {name: record.hyperparameters for name, record in tuned.details.items()}
        frames_of = lambda seed: (subsample(train, explain.booster_rows, seed), test)  # noqa: B023, E731
        tables.append(
            booster_errors(tuned.task, family, hyperparameters, boosters, frames_of, seeds, threads)
        )
    return pd.concat(tables, ignore_index=True).assign(dof=dof, family=family.name)
