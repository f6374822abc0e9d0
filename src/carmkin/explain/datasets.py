"""Hypotheses 1-4 of results.md: does a dataset drawn otherwise give the paper's near-zero errors? Each of
``explain.datasets`` at ``explain.dof`` (a lattice with and without the gimbal lock, joints on clinical
views, narrow sub-ranges, trajectories; :class:`~carmkin.settings.Sampling`) is generated,
collision-filtered, labelled and split as the pipeline's, and ``explain.families`` are refit on it with
their chosen hyperparameters in the dataset's ``directions``. Per family, direction and component: test
MAE, RMSE, R2 and mean signed error beside the uniform data's models, the test targets' SD, and the nearest
training row of each test row (joints). The trajectories are split twice: at random (stratified, as every
dataset) and by segment."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pandas as pd

from carmkin.choices import DOF_CONFIGURATIONS
from carmkin.data import splits
from carmkin.data.generation import generate
from carmkin.data.samples import learning_data, learning_frames, subsample
from carmkin.explain.inputs import ExplainStage
from carmkin.learning.models import KinematicsModel, load_model
from carmkin.learning.refit import Refits
from carmkin.paths import PATHS
from carmkin.settings import UNIFORM, Sampling

#: Split name -> the index column holding it.
SPLIT_COLUMNS = {"stratified": "split", "segments": "segment_split"}


@dataclass(frozen=True)
class Dataset:
    """One dataset of the comparison: every drawn sample, and the split index of its free ones."""

    name: str
    sampling: Sampling
    samples: pd.DataFrame
    index: pd.DataFrame  # sample, stratum, split (and segment_split for trajectories)
    directions: tuple[str, ...]  # those the families are refit (or, uniform, evaluated) in

    @property
    def splits(self) -> tuple[str, ...]:
        return tuple(name for name, column in SPLIT_COLUMNS.items() if column in self.index)

    def joints(self, dof: int) -> np.ndarray:
        """The free samples' joints (file units), in the index's order."""
        rows = self.samples.set_index("sample").loc[self.index["sample"]]
        return rows[list(DOF_CONFIGURATIONS[dof])].to_numpy()


def drawn_datasets(stage: ExplainStage) -> list[Dataset]:
    """The pipeline's uniform dataset at ``explain.dof``, then each of ``explain.datasets``."""
    dof = stage.explain.dof
    datasets = [Dataset("uniform", UNIFORM, *learning_data(PATHS, dof), tuple(stage.train.directions))]
    for chosen in stage.explain.datasets:
        settings = dataclasses.replace(stage.generation, sampling=chosen.sampling, n_free=chosen.n_free)
        samples = generate(settings, progress=True, label=chosen.name).frame
        free = samples[samples["label"] == "free"].reset_index(drop=True)
        index = splits.resplit(free, stage.split, stage.split.seed)
        if chosen.sampling.kind == "trajectories":
            segment = free["sample"].to_numpy() // chosen.sampling.segment_samples
            index["segment_split"] = splits.group_split(
                segment, dict(stage.split.fractions), stage.split.seed
            )
        directions = tuple(d for d in chosen.directions if d in stage.train.directions)
        datasets.append(Dataset(chosen.name, chosen.sampling, samples, index, directions))
    return datasets


def component_errors(model: KinematicsModel, inputs: pd.DataFrame, outputs: pd.DataFrame, threads: int):
    """Per component of ``model``: MAE, RMSE, R2, mean signed error and the true values' SD (mm or deg)."""
    predicted = model.predict(inputs, threads=threads)
    rows = []
    for component in model.task.components:
        true = outputs[component.name].to_numpy(dtype=float)
        error = model.task.error(component, predicted[component.name].to_numpy(), true)  # mm or deg
        sd = float(np.std(true * (1.0 if component.is_angle else 1000.0)))
        rmse = float(np.sqrt(np.mean(error**2)))
        rows.append(
            {
                "component": component.name,
                "mae": float(np.mean(np.abs(error))),
                "rmse": rmse,
                "r2": 1.0 - rmse**2 / sd**2 if sd > 0 else float("nan"),
                "bias": float(np.mean(error)),
                "sd": sd,
            }
        )
    return rows


def dataset_cells(stage: ExplainStage, refits: Refits, datasets: list[Dataset]) -> tuple[pd.DataFrame, dict]:
    """Test errors of ``explain.families`` per dataset, split, direction and component (the uniform data's
    own models, the others' refits), and per dataset and split: free samples, the share of them at the xyz
    gimbal lock (CT at +-90 deg), the nearest-training-row distances of the test rows."""
    dof, seed, threads = stage.explain.dof, stage.train.seed, stage.train.fit_threads
    rows, summary = [], {}
    for data in datasets:
        joints = data.joints(dof)
        tilt = joints[:, list(DOF_CONFIGURATIONS[dof]).index("CT")]
        summary[data.name] = {
            "sampling": data.sampling.kind,
            "free": len(data.index),
            "gimbal_share": float(np.mean(np.abs(np.cos(np.deg2rad(tilt))) < 1e-9)),
        }
        for split in data.splits:
            column = SPLIT_COLUMNS[split]
            nearest = splits.nearest_train_distances(joints, data.index[column].to_numpy())["test"]
            summary[data.name][f"nearest_train_test_{split}"] = nearest
            for direction in data.directions:
                frames = {
                    s: learning_frames(data.samples, data.index, direction, s, column)
                    for s in ("train", "val", "test")
                }
                test = subsample(frames["test"], stage.max_rows, seed)
                for name in stage.explain.families:
                    model = load_model(PATHS.model(dof, direction, name))
                    if data.name != "uniform":
                        model = refits.retrain(model, stage.families[name], frames, seed).result()
                    keys = {"dataset": data.name, "split": split, "direction": direction, "family": name}
                    rows += [{**keys, **cell} for cell in component_errors(model, *test, threads)]
    return pd.DataFrame(rows).assign(dof=dof), summary
