"""Stage ``interpret``: which joints each FK pose component depends on. Permutation importance for every
family, impurity importance where the estimator publishes it, and the first tree of those ensembles drawn
and its splits counted per joint."""

from __future__ import annotations

from dataclasses import dataclass

import mlflow
import pandas as pd

from carmkin import settings
from carmkin.data.samples import learning_data, learning_frames, subsample
from carmkin.errors import ConfigError
from carmkin.files import write_csv
from carmkin.learning import settings as learning
from carmkin.learning.importance import first_tree_splits, impurity_importance, permutation_importances
from carmkin.learning.models import KinematicsModel, load_model, trained_families
from carmkin.paths import PATHS
from carmkin.reporting import plots
from carmkin.tracking.runs import stage_run

COLUMNS = ["family", "component", "joint", "kind", "value", "std"]


@dataclass(frozen=True)
class InterpretStage:
    tracking: settings.TrackingSettings
    interpret: settings.InterpretSettings
    seed: int


def configure(params: settings.Params, dof: int) -> InterpretStage:
    interpret = settings.interpret(params)
    if dof not in interpret.dofs:
        raise ConfigError(
            "interpret.dofs", list(interpret.dofs), f"a list that includes the requested DoF {dof}"
        )
    return InterpretStage(
        settings.tracking(params), interpret, learning.seed(params)
    )


def importances(model: KinematicsModel, test_in, test_out, interpret: settings.InterpretSettings, seed: int):
    """One FK model's permutation importances per joint and component, its trees' impurity importances
    summed per joint (where it has trees) and, of ``interpret.tree_component``, the splits per joint of its
    first tree within ``interpret.tree_depth`` levels (kind ``first_tree``)."""
    task, family = model.task, model.family
    parts = [
        permutation_importances(model, test_in, test_out, interpret.repeats, seed).assign(
            family=family, kind="permutation"
        )
    ]
    codes = list(task.robot.codes)
    for component in task.output_columns:
        found = {"impurity": impurity_importance(model.estimators[component])}
        if component == interpret.tree_component:
            found["first_tree"] = first_tree_splits(model.estimators[component], interpret.tree_depth)
        for kind, values in found.items():
            if values is None:
                continue
            per_joint = pd.Series(values, index=task.feature_joints()).groupby(level=0).sum()
            table = {"family": family, "component": component, "joint": codes, "kind": kind}
            parts.append(pd.DataFrame({**table, "value": per_joint[codes].to_numpy(), "std": 0.0}))
    return parts


def draw_first_tree(model: KinematicsModel, interpret: settings.InterpretSettings, dof: int) -> None:
    """The first tree of the model of ``tree_component`` (of a tree family), logged to MLflow."""
    pipeline = model.estimators[interpret.tree_component]
    tree = plots.first_tree(pipeline)
    if tree is not None:
        title = f"{dof}-DoF FK {interpret.tree_component}: first tree of {model.family} "
        title += f"(depth <= {interpret.tree_depth})"
        figure = PATHS.stage_figure("interpret", dof, f"tree_{model.family}")
        path = plots.draw_tree(
            pipeline, tree, model.task.feature_names(), interpret.tree_depth, title, figure
        )
        mlflow.log_artifact(str(path))


def run(stage: InterpretStage, dof: int) -> pd.DataFrame:
    interpret, seed = stage.interpret, stage.seed
    samples, index = learning_data(PATHS, dof)
    test_in, test_out = subsample(learning_frames(samples, index, "fk", "test"), interpret.max_rows, seed)
    parts = []
    with stage_run(stage.tracking, "interpret", dof):
        for family in trained_families(PATHS.training_summary(dof)):
            model = load_model(PATHS.model(dof, "fk", family))
            parts += importances(model, test_in, test_out, interpret, seed)
            draw_first_tree(model, interpret, dof)
        table = pd.concat(parts, ignore_index=True)[COLUMNS]
        write_csv(PATHS.table("interpret", dof), table)
        for kind, part in table[table["kind"] != "first_tree"].groupby("kind"):
            path = plots.importance_bars(
                part,
                f"{dof}-DoF FK: {kind} importance of each joint per pose component",
                PATHS.stage_figure("interpret", dof, f"importance_{kind}"),
            )
            mlflow.log_artifact(str(path))
        mlflow.log_artifact(str(PATHS.table("interpret", dof)))
    return table
