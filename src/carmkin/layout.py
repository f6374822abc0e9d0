"""Where the pipeline's files live, which DoF a stage may run, and the learning data of one DoF."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from carmkin import dataset
from carmkin.config import get
from carmkin.errors import ConfigError


def samples_path(dof: int) -> Path:
    return Path("data/raw") / f"dof{dof}" / "samples.parquet"


def split_index_path(dof: int) -> Path:
    return Path("data/splits") / f"dof{dof}" / "index.parquet"


def metrics_path(stage: str, dof: int) -> Path:
    return Path("reports/metrics") / stage / f"dof{dof}.json"


def figure_path(name: str, dof: int) -> Path:
    return Path("reports/figures") / f"{name}_dof{dof}.png"


def check_dof_selected(params: dict, dof: int) -> None:
    if dof not in get(params, "dofs"):  # type: ignore[operator]
        raise ConfigError("dofs", get(params, "dofs"), f"a list that includes the requested DoF {dof}")


def model_path(dof: int, direction: str, family: str) -> Path:
    return Path("models") / f"dof{dof}" / f"{direction}-{family}.joblib"


def results_path(dof: int) -> Path:
    return Path("reports/results") / f"dof{dof}.csv"


def subsample(frames: tuple[pd.DataFrame, pd.DataFrame], n: int, seed: int) -> tuple[pd.DataFrame, pd.DataFrame]:
    inputs, outputs = frames
    if len(inputs) <= n:
        return inputs, outputs
    rows = np.sort(np.random.default_rng(seed).choice(len(inputs), n, replace=False))
    return inputs.iloc[rows], outputs.iloc[rows]


def learning_data(dof: int) -> tuple[pd.DataFrame, pd.DataFrame]:
    return dataset.read_samples(samples_path(dof), dof), dataset.split_index(split_index_path(dof))


def load_model(dof: int, direction: str, family: str):
    """The trained :class:`carmkin.models.KinematicsModel` of the ``train`` stage, set to predict in one thread."""
    import joblib

    return joblib.load(model_path(dof, direction, family)).single_threaded()
