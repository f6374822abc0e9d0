"""The pipeline's stages as functions of the composed params: what ``pipelines/*.py`` run for DVC."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from carmkin import dataset, plots, splits
from carmkin.config import get
from carmkin.files import sha256_file, write_json, write_parquet
from carmkin.robot import TRANSLATION_COMPONENTS
from carmkin.tracking import flatten, stage_run


def samples_path(dof: int) -> Path:
    return Path("data/raw") / f"dof{dof}" / "samples.parquet"


def split_index_path(dof: int) -> Path:
    return Path("data/splits") / f"dof{dof}" / "index.parquet"


def metrics_path(stage: str, dof: int) -> Path:
    return Path("reports/metrics") / stage / f"dof{dof}.json"


def figure_path(name: str, dof: int) -> Path:
    return Path("reports/figures") / f"{name}_dof{dof}.png"


def check_dof_selected(params: dict, dof: int) -> None:
    from carmkin.errors import ConfigError

    if dof not in get(params, "dofs"):  # type: ignore[operator]
        raise ConfigError("dofs", get(params, "dofs"), f"a list that includes the requested DoF {dof}")


def _log_numbers(summary: dict) -> None:
    import mlflow

    numbers = {k: float(v) for k, v in flatten(summary).items()
               if isinstance(v, (int, float)) and not isinstance(v, bool) and k not in ("dof", "seed")}
    mlflow.log_metrics(numbers)


def generate_settings(params: dict, dof: int) -> dataset.GenerationSettings:
    """The generation settings of one DoF, read from the composed params."""
    return dataset.GenerationSettings(
        dof=dof,
        n_free=int(get(params, f"generate.n_free.dof{dof}")),  # type: ignore[arg-type]
        seed=int(get(params, "generate.seed")),  # type: ignore[arg-type]
        batch_size=int(get(params, "generate.batch_size")),  # type: ignore[arg-type]
        near_margin_mm=float(get(params, "robot.near_margin_mm")),  # type: ignore[arg-type]
        ik_preferred=dict(get(params, "robot.ik.preferred")),  # type: ignore[arg-type]
        ik_weights=dict(get(params, "robot.ik.weights")),  # type: ignore[arg-type]
        workers=int(get(params, "generate.workers")),  # type: ignore[arg-type]
    )


def run_generate(params: dict, dof: int, progress: bool = True) -> dict:
    """Stage ``generate``: sample, label and IK-label one DoF; write Parquet, summary and figure."""
    import mlflow

    check_dof_selected(params, dof)
    settings = generate_settings(params, dof)
    with stage_run(params, "generate", dof):
        mlflow.log_params({"dof": dof, **flatten({"generate": get(params, "generate"),
                                                  "robot": get(params, "robot")})})
        result = dataset.generate(settings, progress=progress)
        out = write_parquet(samples_path(dof), result.frame)
        summary = dataset.summarise(result, settings)
        summary.update(file=str(out), sha256=sha256_file(out))
        summary_file = write_json(metrics_path("generate", dof), summary)
        figure = plots.scatter_groups(result.frame, result.frame["label"].to_numpy(), plots.LABEL_COLOURS,
                                      f"{dof}-DoF samples by label (table-top frame)", figure_path("workspace", dof))
        _log_numbers(summary)
        mlflow.set_tag("sha256", summary["sha256"])
        mlflow.log_artifact(str(summary_file))
        mlflow.log_artifact(str(figure))
    return summary


def run_split(params: dict, dof: int) -> dict:
    """Stage ``split``: stratified 70/15/15 and domain split of the free samples of one DoF."""
    import mlflow

    check_dof_selected(params, dof)
    start = time.perf_counter()
    with stage_run(params, "split", dof):
        mlflow.log_params({"dof": dof, **flatten({"split": get(params, "split")})})
        samples = dataset.read_samples(samples_path(dof), dof)
        free = samples[samples["label"] == "free"].reset_index(drop=True)
        translation = free[list(TRANSLATION_COMPONENTS)].to_numpy()
        seed = int(get(params, "split.seed"))  # type: ignore[arg-type]
        strata, subset = splits.stratified_split(translation, dict(get(params, "split.fractions")),  # type: ignore[arg-type]
                                                 int(get(params, "split.n_strata")), seed)  # type: ignore[arg-type]
        clusters, domain = splits.domain_split(translation, int(get(params, "split.domain.n_clusters")),  # type: ignore[arg-type]
                                               float(get(params, "split.domain.test_fraction")),  # type: ignore[arg-type]
                                               float(get(params, "split.domain.val_fraction")), seed)  # type: ignore[arg-type]
        index = pd.DataFrame({"sample": free["sample"].to_numpy(), "stratum": strata.astype(np.int64),
                              "split": subset.astype(str), "domain_cluster": clusters.astype(np.int64),
                              "domain_split": domain.astype(str)})
        out = write_parquet(split_index_path(dof), index)
        ik_ok = free["ik_status"].to_numpy() == "ok"
        summary = {
            "dof": dof,
            "n": len(index),
            "counts": {name: int((subset == name).sum()) for name in splits.SUBSETS},
            "fractions": {name: float((subset == name).mean()) for name in splits.SUBSETS},
            "ik_counts": {name: int(((subset == name) & ik_ok).sum()) for name in splits.SUBSETS},
            "max_stratum_deviation_pp": splits.stratum_deviation(strata, subset),
            "domain": {
                "withheld_clusters": sorted(int(c) for c in np.unique(clusters[domain == "test"])),
                "counts": {name: int((domain == name).sum()) for name in splits.SUBSETS},
                "test_share": float((domain == "test").mean()),
            },
            "duration_s": time.perf_counter() - start,
            "file": str(out),
            "sha256": sha256_file(out),
        }
        summary_file = write_json(metrics_path("split", dof), summary)
        figure = plots.scatter_groups(free, subset, plots.SUBSET_COLOURS, f"{dof}-DoF stratified split",
                                      figure_path("split", dof))
        _log_numbers(summary)
        mlflow.set_tag("sha256", summary["sha256"])
        mlflow.log_artifact(str(summary_file))
        mlflow.log_artifact(str(figure))
    return summary
