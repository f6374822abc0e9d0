"""The paper's booster (scikit-learn's exact-split ``GradientBoostingRegressor``) against the one a boosting
family fits: the same components, hyperparameters and rows, several seeds; is the difference within the seed
spread?"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
import pandas as pd

from carmkin.learning.encoding import Task
from carmkin.learning.families import BOOSTER_HYPERPARAMETERS, make_estimator
from carmkin.learning.models import at_once, fit_estimator, predict
from carmkin.learning.settings import FamilySettings

Frames = tuple[pd.DataFrame, pd.DataFrame]


def booster_errors(
    task: Task,
    family: FamilySettings,
    hyperparameters: Mapping[str, Mapping],
    boosters: Mapping[str, Mapping],
    frames_of: Callable[[int], tuple[Frames, Frames]],
    seeds: list[int],
    threads: int = 1,
) -> pd.DataFrame:
    """Test MAE (mm or deg) and fit seconds of every component of ``task`` per booster and seed: ``family``'s
    estimator with the component's ``hyperparameters`` and the booster's overrides (``boosters``: name ->
    values; a hyperparameter the booster does not read is left out), fit with random_state ``seed`` on the
    training frames of ``frames_of(seed)`` and scored on its test frames; ``threads`` fits at once
    (:func:`at_once`: the same models)."""
    jobs = []
    for seed in seeds:
        (train_in, train_out), (test_in, test_out) = frames_of(seed)
        x, x_test = task.features(train_in), task.features(test_in)
        for component in task.components:
            y, true = task.targets(component, train_out), test_out[component.name].to_numpy(dtype=float)
            for name, overrides in boosters.items():
                jobs.append((seed, component, name, overrides, x, y, x_test, true))

    def score(job) -> dict:
        seed, component, booster, overrides, x, y, x_test, true = job
        values = {**hyperparameters[component.name], **overrides}
        read = BOOSTER_HYPERPARAMETERS[values["booster"]]
        values = {k: v for k, v in values.items() if k == "booster" or k in read}
        estimator = make_estimator(family, values, y.shape[1], seed)
        seconds = fit_estimator(estimator, x, y)
        error = task.error(component, task.decode(component, predict(estimator, x_test)), true)
        return {
            "direction": task.direction,
            "component": component.name,
            "booster": booster,
            "seed": seed,
            "test_mae": float(np.mean(np.abs(error))),
            "fit_s": seconds,
        }

    return pd.DataFrame(at_once(score, jobs, threads))


def within_seed_spread(errors: pd.DataFrame) -> pd.DataFrame:
    """Per direction and component (of :func:`booster_errors` with two boosters): each booster's mean and std
    over the seeds, |difference of the means|, the larger std, and ``within_spread``: difference <= std."""
    stats = errors.groupby(["direction", "component", "booster"], sort=False)["test_mae"].agg(["mean", "std"])
    rows = []
    for (direction, component), group in stats.groupby(level=[0, 1], sort=False):
        means, stds = group["mean"].to_numpy(), group["std"].fillna(0.0).to_numpy()
        boosters = list(group.index.get_level_values(2))
        difference, spread = float(abs(means[0] - means[1])), float(stds.max())
        rows.append(
            {
                "direction": direction,
                "component": component,
                **{f"{b}_mean": float(m) for b, m in zip(boosters, means)},
                **{f"{b}_std": float(s) for b, s in zip(boosters, stds)},
                "mean_difference": difference,
                "seed_std": spread,
                "within_spread": difference <= spread,
            }
        )
    return pd.DataFrame(rows)
