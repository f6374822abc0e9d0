"""Stage ``explain``: the hypotheses behind the gap between the paper's headline cells and carmkin's, each
measured by one module of :mod:`carmkin.explain` (results.md reports what held and what did not):

- ``units``, ``implied_sd`` (:mod:`carmkin.explain.units`): errors standardized, scaled and in SI, the spread
  the paper implies;
- ``pca`` (:mod:`carmkin.explain.pca`): the components PCA keeps on uniform and on lattice inputs;
- ``trees`` (:mod:`carmkin.explain.trees`): train and test MAE of the first k trees;
- ``datasets`` (:mod:`carmkin.explain.datasets`): refits on datasets drawn otherwise (a lattice with and
  without the gimbal lock, clinical views, narrow sub-ranges, trajectories split at random and by segment);
- ``repeats`` (:mod:`carmkin.explain.repeats`): test rows repeating a training row in the joints a
  component depends on, per dataset;
- ``boosters`` and ``booster_seeds`` (:mod:`carmkin.explain.boosters`): the paper's exact-split booster
  against the family's own, beside the seed spread.

Writes ``reports/explain/{units,implied_sd,pca,trees,datasets,repeats,boosters,booster_seeds}.csv``,
``reports/metrics/explain.json`` and ``reports/figures/explain_trees_dof<N>.png``.
"""

from __future__ import annotations

import mlflow
import pandas as pd

from carmkin import settings
from carmkin.explain.boosters import booster_comparison
from carmkin.explain.datasets import dataset_cells, drawn_datasets
from carmkin.explain.inputs import ExplainStage
from carmkin.explain.pca import pca_counts
from carmkin.explain.repeats import relevant_repeats
from carmkin.explain.trees import tree_curve
from carmkin.explain.units import implied_sd, standardized, target_spread
from carmkin.files import write_csv, write_json
from carmkin.kinematics.robot import CarmTable
from carmkin.learning import settings as learning
from carmkin.learning.boosters import within_seed_spread
from carmkin.learning.refit import Refits
from carmkin.paths import PATHS
from carmkin.reporting import plots
from carmkin.tracking.runs import stage_run


def configure(params: settings.Params) -> ExplainStage:
    families = learning.families(params)
    explain = learning.explain(params, families)
    return ExplainStage(
        settings.tracking(params),
        explain,
        learning.training(params),
        families[explain.family],
        tuple(settings.dofs(params)),
        params.integer("evaluate.max_rows"),
        settings.generation(params, explain.dof),
        settings.split(params),
        families,
    )


def run(stage: ExplainStage) -> dict:
    with stage_run(stage.tracking, "explain", stage.explain.dof):
        units = standardized(pd.read_csv(PATHS.results), target_spread(stage))
        tables = {
            "units": units,
            "implied_sd": implied_sd(units),
            "pca": pca_counts(stage),
        }
        datasets = drawn_datasets(stage)
        robot = CarmTable(stage.explain.dof, pose_convention=stage.train.pose_convention)
        tables["repeats"] = relevant_repeats(robot, datasets, stage.explain.seed)
        with Refits(stage.train) as refits:
            tables["trees"] = tree_curve(stage, refits)
            tables["datasets"], drawn = dataset_cells(stage, refits, datasets)
        tables["booster_seeds"] = booster_comparison(stage)
        tables["boosters"] = within_seed_spread(tables["booster_seeds"])
        for name, table in tables.items():
            write_csv(PATHS.explain(name), table)
            mlflow.log_artifact(str(PATHS.explain(name)))
        trees = tables["trees"]
        plots.train_test_trees(trees, PATHS.figure("explain_trees", stage.explain.dof))
        last = trees[trees["trees"] == trees["trees"].max()].pivot_table(
            index="component", columns="subset", values="mae"
        )
        summary = {
            "dof": stage.explain.dof,
            "family": stage.family.name,
            "trees": int(trees["trees"].max()),
            "mae_at_most_trees": {c: {s: float(v) for s, v in row.items()} for c, row in last.iterrows()},
            "pca_kept_uniform_min": int(tables["pca"]["kept_uniform"].min()),
            "datasets": drawn,
            "boosters_within_seed_spread": int(tables["boosters"]["within_spread"].sum()),
            "booster_components": len(tables["boosters"]),
            "booster_rows": stage.explain.booster_rows,
            "booster_seeds": stage.explain.booster_seeds,
        }
        write_json(PATHS.explain_summary, summary)
    return summary
