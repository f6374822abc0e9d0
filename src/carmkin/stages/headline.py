"""Stage ``headline``: the headline cells (``headline.dof``, ``headline.families``, both directions)
beyond the one trained run, each refit with the hyperparameters the train stage chose:

- ``seed``: re-split (the stratified split with ``split.seed`` = s) and refit (model seed s) for every
  s of ``headline.seeds``, beside the trained models (``train.seed``): the spread over seeds;
- ``own_encoding``: the same families, data, split and hyperparameters with carmkin's own encodings
  (``headline.own_encoding``) instead of the protocol's;
- ``epoch_cap``: every MLP family at ``headline.epoch_cap_dof`` refit with the epoch cap of
  ``headline.dof``, beside its trained (uncapped) model;
- ``gbm_trees``: the trained gradient-boosting models' test MAE per component against the number of trees.

Writes ``reports/headline/cells.csv`` (test metrics with columns ``variant`` and ``seed``),
``reports/headline/gbm_trees.csv``, ``reports/metrics/headline/dof<N>.json`` and a figure of the trees.
"""

from __future__ import annotations

from dataclasses import dataclass

import mlflow
import numpy as np
import pandas as pd
import torch
from tqdm import tqdm

from carmkin import settings
from carmkin.choices import MLP_FAMILIES, TRANSLATION_COMPONENTS
from carmkin.data.samples import learning_data, learning_frames, subsample
from carmkin.data.splits import stratified_split
from carmkin.files import write_csv, write_json
from carmkin.learning.encoding import Task
from carmkin.learning.metrics import evaluate_split, tidy
from carmkin.learning.models import KinematicsModel, load_model, staged_predictions
from carmkin.paths import PATHS
from carmkin.reporting import plots
from carmkin.stages.train import refit_bundle
from carmkin.tracking.runs import log_table, stage_run

TREE_COUNTS = (10, 25, 50, 100, 150, 200, 250, 300, 400, 500)


@dataclass(frozen=True)
class HeadlineStage:
    tracking: settings.TrackingSettings
    train: settings.TrainSettings
    split: settings.SplitSettings
    tuning: settings.TuningSettings
    headline: settings.HeadlineSettings
    families: tuple[str, ...]
    max_rows: int


def configure(params: settings.Params) -> HeadlineStage:
    families = settings.families(params)
    tuning = settings.tuning(params, families)
    chosen = settings.headline(params, tuple(families))
    for dof in (chosen.dof, chosen.epoch_cap_dof):
        settings.refit_cap(tuning, dof)
    return HeadlineStage(
        settings.tracking(params),
        settings.training(params),
        settings.split(params),
        tuning,
        chosen,
        tuple(families),
        params.integer("evaluate.max_rows"),
    )


def split_index(samples: pd.DataFrame, index: pd.DataFrame, chosen: settings.SplitSettings, seed: int):
    """The split stage's stratified split of the free samples with ``split.seed`` = ``seed`` (the
    committed index itself for the configured seed)."""
    if seed == chosen.seed:
        return index
    free = samples[samples["label"] == "free"].reset_index(drop=True)
    _, subset = stratified_split(
        free[list(TRANSLATION_COMPONENTS)].to_numpy(), dict(chosen.fractions), chosen.n_strata, seed
    )
    return pd.DataFrame({"sample": free["sample"].to_numpy(), "split": subset.astype(str)})


def test_rows(model: KinematicsModel, frames, variant: str, seed: int, **keys) -> pd.DataFrame:
    """Test metrics of ``model``, as result rows with ``keys`` and the columns ``variant`` and ``seed``."""
    rows = tidy({"test": evaluate_split(model.task, model.predict, *frames["test"])}, **keys)
    return rows.assign(variant=variant, seed=seed)


def tree_curve(model: KinematicsModel, test: tuple[pd.DataFrame, pd.DataFrame]) -> list[dict]:
    """Test MAE per component (mm or deg) of the model made of its first k trees, for each k of
    :data:`TREE_COUNTS` up to the component's tree count."""
    task, rows = model.task, []
    x = task.features(test[0])
    for component in task.components:
        trees = int(model.details[component.name]["hyperparameters"]["n_estimators"])
        counts = [k for k in TREE_COUNTS if k < trees] + [trees]
        staged = staged_predictions(model.estimators[component.name], x, counts)
        true = test[1][component.name].to_numpy(dtype=float)
        unit = "deg" if component.is_angle else "mm"
        for k, predicted in staged.items():
            error = task.error(component, task.decode(component, predicted), true)
            rows.append(
                {"component": component.name, "trees": k, "mae": float(np.mean(np.abs(error))), "unit": unit}
            )
    return rows


def run(stage: HeadlineStage) -> pd.DataFrame:
    h, profile = stage.headline, stage.tracking.profile
    torch.set_num_threads(stage.train.torch_threads)
    seeds = (stage.train.seed, *h.seeds)
    mlps = [f for f in stage.families if f in MLP_FAMILIES]
    directions = stage.train.directions
    fits = len(directions) * (len(h.families) * (len(seeds) + 1) + 2 * len(mlps))
    bar = tqdm(total=fits, desc="headline", unit="fit")
    tables, trees = [], []
    with stage_run(stage.tracking, "headline", h.dof):
        samples, main_index = learning_data(PATHS, h.dof)
        trained = {(d, f): load_model(PATHS.model(h.dof, d, f)) for d in directions for f in h.families}
        for seed in seeds:
            index = split_index(samples, main_index, stage.split, seed)
            for direction in directions:
                frames = {s: learning_frames(samples, index, direction, s) for s in ("train", "val", "test")}
                frames["test"] = subsample(frames["test"], stage.max_rows, seed)
                for family in h.families:
                    tuned = trained[direction, family]
                    keys = {"profile": profile, "dof": h.dof, "direction": direction, "family": family}
                    if seed == stage.train.seed:
                        own = Task(tuned.task.robot, direction, h.own_encoding)
                        variants = {
                            "seed": tuned,
                            "own_encoding": refit_bundle(tuned, own, frames["train"], frames["val"], seed),
                        }
                        if (
                            family == "gbm"
                            and "n_estimators" in next(iter(tuned.details.values()))["hyperparameters"]
                        ):
                            trees += [{**keys, **r} for r in tree_curve(tuned, frames["test"])]
                    else:
                        variants = {
                            "seed": refit_bundle(tuned, tuned.task, frames["train"], frames["val"], seed)
                        }
                    for variant, model in variants.items():
                        bar.set_postfix_str(f"{variant} {seed} {direction} {family}")
                        tables.append(test_rows(model, frames, variant, seed, **keys))
                        bar.update()
        capped_epochs = settings.refit_cap(stage.tuning, h.dof)
        samples, index = learning_data(PATHS, h.epoch_cap_dof)
        for direction in directions:
            frames = {s: learning_frames(samples, index, direction, s) for s in ("train", "val", "test")}
            frames["test"] = subsample(frames["test"], stage.max_rows, stage.train.seed)
            for family in mlps:
                tuned = load_model(PATHS.model(h.epoch_cap_dof, direction, family))
                capped = refit_bundle(
                    tuned, tuned.task, frames["train"], frames["val"], stage.train.seed, capped_epochs
                )
                keys = {"profile": profile, "dof": h.epoch_cap_dof, "direction": direction, "family": family}
                for variant, model in (("uncapped", tuned), (f"epochs{capped_epochs}", capped)):
                    rows = test_rows(model, frames, variant, stage.train.seed, **keys)
                    epochs = [d.get("epochs") for d in model.details.values()]
                    tables.append(rows.assign(epochs_max=max(e for e in epochs if e is not None)))
                bar.update(2)
        bar.close()
        cells = pd.concat(tables, ignore_index=True)
        write_csv(PATHS.headline("cells"), cells)
        curve = pd.DataFrame(
            trees, columns=["profile", "dof", "direction", "family", "component", "trees", "mae", "unit"]
        )
        write_csv(PATHS.headline("gbm_trees"), curve)
        if len(curve):
            plots.tree_curve(curve, PATHS.figure("headline_gbm_trees", h.dof))
        summary = spread_summary(cells)
        write_json(PATHS.metrics("headline", h.dof), summary)
        log_table(cells[cells["component"] == "overall"])
        mlflow.log_metrics({k.replace("/", "."): v for k, v in summary["overall_mae"].items()})
    return cells


def spread_summary(cells: pd.DataFrame) -> dict:
    """Test ``overall`` MAE per (direction, family, variant): mean and std over the seeds (seed variant),
    the value otherwise."""
    overall = cells[(cells["component"] == "overall") & (cells["metric"] == "mae")]
    out: dict[str, float] = {}
    for (dof, direction, family, variant), group in overall.groupby(
        ["dof", "direction", "family", "variant"]
    ):
        key = f"dof{dof}/{direction}/{family}/{variant}"
        out[f"{key}/mean"] = float(group["value"].mean())
        if variant == "seed":
            out[f"{key}/std"] = float(group["value"].std(ddof=1)) if len(group) > 1 else 0.0
    return {"overall_mae": out}
