"""Does a dataset whose joints repeat give the paper's near-zero errors? A dataset of the profile's size at
``explain.dof`` whose joints lie on a regular lattice (each point at most once, the same generation, labels
and stratified split), the families of ``explain.lattice_families`` refit on it with their chosen
hyperparameters: test MAE per component beside the uniform data's, and the nearest training row of each test
row on both."""

from __future__ import annotations

import dataclasses
from functools import partial

import pandas as pd

from carmkin.choices import DOF_CONFIGURATIONS
from carmkin.data import splits
from carmkin.data.generation import generate
from carmkin.data.samples import learning_data, learning_frames, subsample
from carmkin.data.splits import resplit
from carmkin.explain.inputs import ExplainStage
from carmkin.learning.metrics import evaluate_split
from carmkin.learning.models import load_model
from carmkin.learning.refit import Refits
from carmkin.paths import PATHS


def lattice_cells(stage: ExplainStage, refits: Refits) -> tuple[pd.DataFrame, dict]:
    """The lattice dataset's refits against the uniform models, per family, direction and component (test
    MAE), and the nearest-training-row distances of both datasets' test rows (FK inputs)."""
    dof, seed, threads = stage.explain.dof, stage.train.seed, stage.train.fit_threads  # fits, predictions
    generation = dataclasses.replace(stage.generation, lattice_levels=stage.explain.lattice_levels)
    lattice = generate(generation, progress=True).frame
    free = lattice[lattice["label"] == "free"].reset_index(drop=True)
    datasets = {
        "lattice": (lattice, resplit(free, stage.split, stage.split.seed)),
        "uniform": learning_data(PATHS, dof),
    }
    rows, nearest = [], {}
    for sampling, (samples, index) in datasets.items():
        joints = samples.set_index("sample").loc[index["sample"], list(DOF_CONFIGURATIONS[dof])].to_numpy()
        nearest[sampling] = splits.nearest_train_distances(joints, index["split"].to_numpy())["test"]
        for direction in stage.train.directions:
            frames = {s: learning_frames(samples, index, direction, s) for s in ("train", "val", "test")}
            frames["test"] = subsample(frames["test"], stage.max_rows, seed)
            for name in stage.explain.lattice_families:
                model = load_model(PATHS.model(dof, direction, name))
                if sampling == "lattice":
                    model = refits.retrain(model, stage.families[name], frames, seed).result()
                metrics = evaluate_split(model.task, partial(model.predict, threads=threads), *frames["test"])
                keys = {"sampling": sampling, "direction": direction, "family": name}
                rows += [
                    {**keys, "component": c.name, "mae": metrics[c.name]["mae"]}
                    for c in model.task.components
                ]
    return pd.DataFrame(rows).assign(dof=dof), {"nearest_train_test": nearest, "lattice_free": len(free)}
