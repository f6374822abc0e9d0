"""Do more trees close the gap? The boosting family's FK models of ``explain.tree_components`` at
``explain.dof`` refit once with the most trees of ``explain.trees`` (their chosen hyperparameters otherwise):
train and test MAE of the first k trees."""

from __future__ import annotations

import numpy as np
import pandas as pd

from carmkin.data.samples import learning_data, learning_frames
from carmkin.explain.inputs import ExplainStage
from carmkin.learning.models import load_model, staged_predictions
from carmkin.learning.refit import Refits
from carmkin.paths import PATHS


def tree_curve(stage: ExplainStage, refits: Refits) -> pd.DataFrame:
    """Train and test MAE per FK component of ``explain.tree_components`` of the first k trees of one refit
    with the most trees (``train.fit_threads`` components at once)."""
    dof, family, counts = stage.explain.dof, stage.family, list(stage.explain.trees)
    tuned = load_model(PATHS.model(dof, "fk", family.name))
    samples, index = learning_data(PATHS, dof)
    frames = {s: learning_frames(samples, index, "fk", s) for s in ("train", "val", "test")}
    curved, task = stage.explain.tree_components, tuned.task
    overrides = {family.staged: max(counts)}
    model = refits.retrain(tuned, family, frames, stage.train.seed, overrides=overrides, components=curved)
    model = model.result()
    rows = []
    for component in (c for c in task.components if c.name in model.estimators):
        for subset in ("train", "test"):
            inputs, outputs = frames[subset]
            true = outputs[component.name].to_numpy(dtype=float)
            staged = staged_predictions(model.estimators[component.name], task.features(inputs), counts)
            for k, predicted in staged.items():
                error = task.error(component, task.decode(component, predicted), true)
                mae = float(np.mean(np.abs(error)))
                rows.append({"component": component.name, "subset": subset, "trees": k, "mae": mae})
    return pd.DataFrame(rows).assign(dof=dof, family=family.name)
