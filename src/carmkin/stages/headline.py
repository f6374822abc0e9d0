"""Stage ``headline``: the headline cells (``headline.dof``, ``headline.families``, both directions)
beyond the one trained run, each refit with the hyperparameters the train stage chose:

- ``seed``: re-split (the stratified split with ``split.seed`` = s) and refit (model seed s) for every
  s of ``headline.seeds``, beside the trained models (``train.seed``): the spread over seeds;
- ``own_encoding``: the same families, data, split and hyperparameters with carmkin's own encodings
  (``headline.own_encoding``) instead of the protocol's;
- ``epoch_cap``: every MLP family at ``headline.epoch_cap_dof`` refit with the epoch cap of
  ``headline.dof``, beside its trained (uncapped) model;
- ``gbm_trees``: the trained tree models' (of a family with a ``staged`` tree count: gradient boosting in
  ``headline.families``) test MAE per component against the number of trees (``headline.trees``).

Writes ``reports/headline/cells.csv`` (test metrics with columns ``variant`` and ``seed``),
``reports/headline/gbm_trees.csv``, ``reports/metrics/headline/dof<N>.json`` and a figure of the trees.
"""

from __future__ import annotations

from concurrent.futures import Future
from dataclasses import dataclass

import mlflow
import numpy as np
import pandas as pd
import torch
from tqdm import tqdm

from carmkin import settings
from carmkin.data.samples import learning_data, learning_frames, subsample
from carmkin.data.splits import resplit
from carmkin.files import write_csv, write_json
from carmkin.learning import settings as learning
from carmkin.learning.metrics import evaluate_split, tidy
from carmkin.learning.models import KinematicsModel, load_model, staged_predictions
from carmkin.learning.refit import Refits, done
from carmkin.paths import PATHS
from carmkin.reporting import plots
from carmkin.tracking.runs import log_table, stage_run


@dataclass(frozen=True)
class HeadlineStage:
    tracking: settings.TrackingSettings
    train: learning.TrainSettings
    split: settings.SplitSettings
    tuning: learning.TuningSettings
    headline: learning.HeadlineSettings
    families: dict[str, learning.FamilySettings]
    max_rows: int


def configure(params: settings.Params) -> HeadlineStage:
    families = learning.families(params)
    tuning = learning.tuning(params)
    headline = learning.headline(params, tuple(families))
    for dof in (headline.dof, headline.epoch_cap_dof):
        learning.refit_cap(tuning, dof)
    return HeadlineStage(
        settings.tracking(params),
        learning.training(params),
        settings.split(params),
        tuning,
        headline,
        families,
        params.integer("evaluate.max_rows"),
    )


@dataclass(frozen=True)
class Cell:
    """One headline cell: its variant, the future of its model, its frames (train, val, test), its seed and
    its keys (profile, dof, direction, family)."""

    variant: str
    model: Future
    frames: dict
    seed: int
    keys: dict


def split_index(samples: pd.DataFrame, index: pd.DataFrame, split: settings.SplitSettings, seed: int):
    """The split stage's stratified split of the free samples with ``split.seed`` = ``seed`` (the
    committed index itself for the configured seed)."""
    if seed == split.seed:
        return index
    return resplit(samples[samples["label"] == "free"].reset_index(drop=True), split, seed)


def test_rows(cell: Cell, model: KinematicsModel) -> pd.DataFrame:
    """Test metrics of the cell's ``model``, as result rows with its keys and the columns ``variant`` and
    ``seed``; a network's with the most epochs any of its components ran."""
    rows = tidy({"test": evaluate_split(model.task, model.predict, *cell.frames["test"])}, **cell.keys)
    rows = rows.assign(variant=cell.variant, seed=cell.seed)
    epochs = [r.fit.epochs for r in model.details.values() if r.fit is not None and r.fit.epochs is not None]
    return rows.assign(epochs_max=max(epochs)) if epochs else rows


def tree_curve(
    model: KinematicsModel, tree_count: str, test: tuple[pd.DataFrame, pd.DataFrame], trees: tuple[int, ...]
) -> list[dict]:
    """Test MAE per component (mm or deg) of the model made of its first k trees, for each k of ``trees``
    up to the component's tree count (hyperparameter ``tree_count``)."""
    task, rows = model.task, []
    x = task.features(test[0])
    for component in task.components:
        most = int(model.details[component.name].hyperparameters[tree_count])
        counts = [k for k in trees if k < most] + [most]
        staged = staged_predictions(model.estimators[component.name], x, counts)
        true = test[1][component.name].to_numpy(dtype=float)
        unit = "deg" if component.is_angle else "mm"
        for k, predicted in staged.items():
            error = task.error(component, task.decode(component, predicted), true)
            rows.append(
                {"component": component.name, "trees": k, "mae": float(np.mean(np.abs(error))), "unit": unit}
            )
    return rows


def frames_of(stage: HeadlineStage, samples, index, direction: str, seed: int) -> dict:
    """A direction's train, val and test frames of ``index``, the test rows subsampled (``max_rows``)."""
    frames = {s: learning_frames(samples, index, direction, s) for s in ("train", "val", "test")}
    frames["test"] = subsample(frames["test"], stage.max_rows, seed)
    return frames


def seed_cells(stage: HeadlineStage, refits: Refits, bar) -> tuple[list[Cell], list[dict]]:
    """The ``seed`` and ``own_encoding`` cells of every headline family, and the tree curves of the trained
    models of the families with a staged tree count."""
    h, profile = stage.headline, stage.tracking.profile
    samples, main_index = learning_data(PATHS, h.dof)
    trained = {
        (d, f): load_model(PATHS.model(h.dof, d, f)) for d in stage.train.directions for f in h.families
    }
    cells, trees = [], []
    for seed in (stage.train.seed, *h.seeds):
        index = split_index(samples, main_index, stage.split, seed)
        for direction in stage.train.directions:
            frames = frames_of(stage, samples, index, direction, seed)
            for name in h.families:
                tuned, family = trained[direction, name], stage.families[name]
                keys = {"profile": profile, "dof": h.dof, "direction": direction, "family": name}
                bar.set_postfix_str(f"{seed} {direction} {name}")
                if seed != stage.train.seed:
                    variants = {"seed": refits.retrain(tuned, family, frames, seed)}
                else:
                    own = refits.retrain(tuned, family, frames, seed, encoding=h.own_encoding)
                    variants = {"seed": done(tuned), "own_encoding": own}
                    if family.staged in next(iter(tuned.details.values())).hyperparameters:
                        curve = tree_curve(tuned, family.staged, frames["test"], h.trees)
                        trees += [{**keys, **r} for r in curve]
                cells += [Cell(variant, model, frames, seed, keys) for variant, model in variants.items()]
    return cells, trees


def epoch_cap_cells(stage: HeadlineStage, networks: list[str], refits: Refits) -> list[Cell]:
    """Each network family at ``headline.epoch_cap_dof``: its trained (uncapped) model and its refit with the
    epoch cap of ``headline.dof``."""
    h, seed = stage.headline, stage.train.seed
    samples, index = learning_data(PATHS, h.epoch_cap_dof)
    cells = []
    for direction in stage.train.directions:
        frames = frames_of(stage, samples, index, direction, seed)
        for name in networks:
            tuned, family = load_model(PATHS.model(h.epoch_cap_dof, direction, name)), stage.families[name]
            cap = learning.epoch_cap(family, stage.tuning, h.dof, "refit")["value"]
            capped = refits.retrain(tuned, family, frames, seed, overrides={"max_epochs": cap})
            keys = {"profile": stage.tracking.profile, "dof": h.epoch_cap_dof, "direction": direction}
            cells.append(Cell("uncapped", done(tuned), frames, seed, {**keys, "family": name}))
            cells.append(Cell(f"epochs{cap}", capped, frames, seed, {**keys, "family": name}))
    return cells


def run(stage: HeadlineStage) -> pd.DataFrame:
    h = stage.headline
    torch.set_num_threads(stage.train.torch_threads)
    networks = [name for name, family in stage.families.items() if family.network and family.epoch_cap]
    fits = len(stage.train.directions) * (len(h.families) * (len(h.seeds) + 2) + 2 * len(networks))
    bar = tqdm(total=fits, desc="headline", unit="model")
    with stage_run(stage.tracking, "headline", h.dof):
        with Refits(stage.train) as refits:
            cells, trees = seed_cells(stage, refits, bar)
            cells += epoch_cap_cells(stage, networks, refits)
            bar.set_postfix_str("test rows")
            tables = []
            for cell in cells:
                tables.append(test_rows(cell, cell.model.result()))
                bar.update()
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
