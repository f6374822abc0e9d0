"""Stage ``split``: stratified 70/15/15 and domain split of the free samples of one DoF."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import mlflow
import numpy as np
import pandas as pd

from carmkin import settings
from carmkin.choices import DOF_CONFIGURATIONS, TRANSLATION_COMPONENTS
from carmkin.data import splits
from carmkin.data.samples import IK_LABELLED, read_samples
from carmkin.files import sha256_file, write_json, write_parquet
from carmkin.paths import PATHS
from carmkin.reporting import plots
from carmkin.tracking.runs import flatten, log_numbers, stage_run


@dataclass(frozen=True)
class SplitStage:
    tracking: settings.TrackingSettings
    split: settings.SplitSettings


def configure(params: settings.Params, dof: int) -> SplitStage:
    return SplitStage(settings.tracking(params), settings.split(params))


def pose_features(free: pd.DataFrame) -> np.ndarray:
    """tx ty tz and the sin / cos of rx ry rz: the pose as a continuous point."""
    angles = np.deg2rad(free[["rx", "ry", "rz"]].to_numpy())
    return np.column_stack([free[list(TRANSLATION_COMPONENTS)].to_numpy(), np.sin(angles), np.cos(angles)])


def split_table(free: pd.DataFrame, split: settings.SplitSettings) -> pd.DataFrame:
    """Per free sample: its stratum and subset of the stratified split, its workspace cluster and subset of
    the domain split."""
    clusters, domain = splits.domain_split(
        free[list(TRANSLATION_COMPONENTS)].to_numpy(),
        split.domain_clusters,
        split.domain_test_fraction,
        split.domain_val_fraction,
        split.seed,
    )
    return splits.resplit(free, split, split.seed).assign(
        domain_cluster=clusters.astype(np.int64), domain_split=domain.astype(str)
    )


def split_summary(dof: int, free: pd.DataFrame, index: pd.DataFrame) -> dict:
    """Counts and shares per subset, the strata's deviation, the leakage check (nearest training row of each
    val / test row, in the FK inputs (joints) and the IK inputs (pose; angles as sin/cos, continuous across
    +-180 deg)) and the domain split's withheld clusters."""
    subset, domain = index["split"].to_numpy(), index["domain_split"].to_numpy()
    ik_ok = free["ik_status"].isin(IK_LABELLED).to_numpy()
    return {
        "dof": dof,
        "n": len(index),
        "counts": {name: int((subset == name).sum()) for name in splits.SUBSETS},
        "fractions": {name: float((subset == name).mean()) for name in splits.SUBSETS},
        "ik_counts": {name: int(((subset == name) & ik_ok).sum()) for name in splits.SUBSETS},
        "max_stratum_deviation_pp": splits.stratum_deviation(index["stratum"].to_numpy(), subset),
        "nearest_train": {
            "joints": splits.nearest_train_distances(free[list(DOF_CONFIGURATIONS[dof])].to_numpy(), subset),
            "pose": splits.nearest_train_distances(pose_features(free), subset),
        },
        "domain": {
            "withheld_clusters": sorted(int(c) for c in np.unique(index["domain_cluster"][domain == "test"])),
            "counts": {name: int((domain == name).sum()) for name in splits.SUBSETS},
            "test_share": float((domain == "test").mean()),
        },
    }


def run(stage: SplitStage, dof: int) -> dict:
    start = time.perf_counter()
    with stage_run(stage.tracking, "split", dof):
        mlflow.log_params({"dof": dof, **flatten({"split": asdict(stage.split)})})
        samples = read_samples(PATHS.samples(dof), dof)
        free = samples[samples["label"] == "free"].reset_index(drop=True)
        index = split_table(free, stage.split)
        out = write_parquet(PATHS.split_index(dof), index)
        summary = {
            **split_summary(dof, free, index),
            "duration_s": time.perf_counter() - start,
            "file": str(out),
            "sha256": sha256_file(out),
        }
        summary_file = write_json(PATHS.metrics("split", dof), summary)
        subset = index["split"].to_numpy()
        figure = plots.scatter_groups(
            free, subset, plots.SUBSET_COLOURS, f"{dof}-DoF stratified split", PATHS.figure("split", dof)
        )
        log_numbers(summary)
        mlflow.set_tag("sha256", summary["sha256"])
        mlflow.log_artifact(str(summary_file))
        mlflow.log_artifact(str(figure))
    return summary
