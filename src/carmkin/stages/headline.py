"""Stage ``headline``: the headline cells (``headline.dof``, ``headline.families``, both directions)
beyond the one trained run, each refit with the hyperparameters the train stage chose:

- ``seed``: re-split (the stratified split with ``split.seed`` = s) and refit (model seed s) for every
  s of ``headline.seeds``, beside the trained models (``train.seed``): the spread over seeds;
- ``own_encoding``: the same families, data, split and hyperparameters with carmkin's own encodings
  (``headline.own_encoding``) instead of the protocol's;
- ``epoch_cap``: every MLP family at ``headline.epoch_cap_dof`` refit with the epoch cap of
  ``headline.dof``, beside its trained (uncapped) model;
- ``gbm_trees``: the trained tree models' (of a family with a ``staged`` tree count: gradient boosting in
  ``headline.families``) test MAE per component against the number of trees.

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
from carmkin.choices import TRANSLATION_COMPONENTS
from carmkin.data.samples import learning_data, learning_frames, subsample
from carmkin.data.splits import stratified_split
from carmkin.files import write_csv, write_json
from carmkin.learning import settings as learning
from carmkin.learning.metrics import evaluate_split, tidy
from carmkin.learning.models import KinematicsModel, load_model, staged_predictions
from carmkin.learning.refit import network_pool, refitted
from carmkin.paths import PATHS
from carmkin.reporting import plots
from carmkin.tracking.runs import log_table, stage_run

TREE_COUNTS = (10, 25, 50, 100, 150, 200, 250, 300, 400, 500)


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
    chosen = learning.headline(params, tuple(families))
    for dof in (chosen.dof, chosen.epoch_cap_dof):
        learning.refit_cap(tuning, dof)
    return HeadlineStage(
        settings.tracking(params),
        learning.training(params),
        settings.split(params),
        tuning,
        chosen,
        families,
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


def tree_curve(
    model: KinematicsModel, tree_count: str, test: tuple[pd.DataFrame, pd.DataFrame]
) -> list[dict]:
    """Test MAE per component (mm or deg) of the model made of its first k trees, for each k of
    :data:`TREE_COUNTS` up to the component's tree count (hyperparameter ``tree_count``)."""
    task, rows = model.task, []
    x = task.features(test[0])
    for component in task.components:
        trees = int(model.details[component.name]["hyperparameters"][tree_count])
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


def seed_cells(stage: HeadlineStage, workers, bar) -> tuple[list[tuple], list[dict]]:
    """The ``seed`` and ``own_encoding`` models of every headline family (each as (variant, what returns
    it, frames, seed, keys)), and the tree curves of the trained models of the families with a staged tree
    count."""
    h, profile = stage.headline, stage.tracking.profile
    samples, main_index = learning_data(PATHS, h.dof)
    trained = {
        (d, f): load_model(PATHS.model(h.dof, d, f)) for d in stage.train.directions for f in h.families
    }
    models, trees, threads = [], [], stage.train.fit_threads
    for seed in (stage.train.seed, *h.seeds):
        index = split_index(samples, main_index, stage.split, seed)
        for direction in stage.train.directions:
            frames = {s: learning_frames(samples, index, direction, s) for s in ("train", "val", "test")}
            frames["test"] = subsample(frames["test"], stage.max_rows, seed)
            for name in h.families:
                tuned, family = trained[direction, name], stage.families[name]
                keys = {"profile": profile, "dof": h.dof, "direction": direction, "family": name}
                bar.set_postfix_str(f"{seed} {direction} {name}")
                if seed != stage.train.seed:
                    refit = refitted(workers, tuned, family, tuned.encoding, frames, seed, threads=threads)
                    variants = {"seed": refit}
                else:
                    own = refitted(workers, tuned, family, h.own_encoding, frames, seed, threads=threads)
                    variants = {"seed": lambda tuned=tuned: tuned, "own_encoding": own}
                    if family.staged in next(iter(tuned.details.values()))["hyperparameters"]:
                        trees += [{**keys, **r} for r in tree_curve(tuned, family.staged, frames["test"])]
                models += [(variant, model, frames, seed, keys) for variant, model in variants.items()]
    return models, trees


def epoch_cap_cells(stage: HeadlineStage, networks: list[str], workers) -> list[tuple]:
    """Each network family at ``headline.epoch_cap_dof``: its trained (uncapped) model and its refit with the
    epoch cap of ``headline.dof`` (as (variant, what returns it, frames, seed, keys))."""
    h, seed = stage.headline, stage.train.seed
    capped_epochs = learning.refit_cap(stage.tuning, h.dof)
    samples, index = learning_data(PATHS, h.epoch_cap_dof)
    models = []
    for direction in stage.train.directions:
        frames = {s: learning_frames(samples, index, direction, s) for s in ("train", "val", "test")}
        frames["test"] = subsample(frames["test"], stage.max_rows, seed)
        for name in networks:
            tuned, family = load_model(PATHS.model(h.epoch_cap_dof, direction, name)), stage.families[name]
            capped = refitted(workers, tuned, family, tuned.encoding, frames, seed, capped_epochs)
            keys = {"profile": stage.tracking.profile, "dof": h.epoch_cap_dof, "direction": direction}
            models.append(("uncapped", lambda tuned=tuned: tuned, frames, seed, {**keys, "family": name}))
            models.append((f"epochs{capped_epochs}", capped, frames, seed, {**keys, "family": name}))
    return models


def cell_rows(models: list[tuple], bar) -> list[pd.DataFrame]:
    """Every model's test rows (waiting for the refits on the workers); a network's with the most epochs any
    of its components ran."""
    tables = []
    for variant, model_of, frames, seed, keys in models:
        model = model_of()
        rows = test_rows(model, frames, variant, seed, **keys)
        epochs = [d.get("epochs") for d in model.details.values() if d.get("epochs") is not None]
        tables.append(rows.assign(epochs_max=max(epochs)) if epochs else rows)
        bar.update()
    return tables


def run(stage: HeadlineStage) -> pd.DataFrame:
    h = stage.headline
    torch.set_num_threads(stage.train.torch_threads)
    networks = [name for name, family in stage.families.items() if family.network and family.epoch_cap]
    fits = len(stage.train.directions) * (len(h.families) * (len(h.seeds) + 2) + 2 * len(networks))
    bar = tqdm(total=fits, desc="headline", unit="model")
    with stage_run(stage.tracking, "headline", h.dof):
        refits_networks = networks or any(stage.families[name].network for name in h.families)
        workers = network_pool(stage.train) if refits_networks else None
        try:
            models, trees = seed_cells(stage, workers, bar)
            models += epoch_cap_cells(stage, networks, workers)
            bar.set_postfix_str("test rows")
            tables = cell_rows(models, bar)
        finally:
            if workers is not None:
                workers.terminate()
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
