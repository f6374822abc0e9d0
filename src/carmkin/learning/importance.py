"""Which joints each FK pose component depends on: permutation importance (every family) and impurity
importance (tree ensembles that publish it), both through scikit-learn's public API."""

from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.frozen import FrozenEstimator
from sklearn.inspection import permutation_importance

from carmkin.learning.metrics import evaluate_split
from carmkin.learning.models import KinematicsModel


def permutation_importances(
    model: KinematicsModel, inputs: pd.DataFrame, outputs: pd.DataFrame, repeats: int, seed: int
) -> pd.DataFrame:
    """Increase of each output component's test MAE (mm / deg) when one input column (a joint, in file units)
    is permuted: ``sklearn.inspection.permutation_importance`` with one MAE scorer per component.

    Rows: ``component``, ``joint``, ``value`` (mean over ``repeats``), ``std``.
    """
    task = model.task

    def negative_mae(estimator, x: pd.DataFrame, y: pd.DataFrame) -> dict[str, float]:
        metrics = evaluate_split(task, estimator.predict, x, y)
        return {c: -metrics[c]["mae"] for c in task.output_columns}

    scores = permutation_importance(
        FrozenEstimator(model), inputs, outputs, scoring=negative_mae, n_repeats=repeats, random_state=seed
    )
    return pd.DataFrame(
        [
            {
                "component": c,
                "joint": joint,
                "value": float(scores[c].importances_mean[k]),
                "std": float(scores[c].importances_std[k]),
            }
            for c in task.output_columns
            for k, joint in enumerate(inputs.columns)
        ]
    )


def impurity_importance(estimator) -> np.ndarray | None:
    """Normalised impurity decrease per feature of a fitted pipeline whose last step publishes
    ``feature_importances_`` (Random Forest, ``GradientBoostingRegressor``) or is LightGBM (its total
    split gain, the same decrease of squared error); None for the others (``HistGradientBoostingRegressor``
    publishes none)."""
    final = estimator[-1] if hasattr(estimator, "steps") else estimator
    if hasattr(final, "booster_"):  # LightGBM: feature_importances_ counts splits; the gain is the MDI
        gain = np.asarray(final.booster_.feature_importance(importance_type="gain"), dtype=float)
        return gain / gain.sum() if gain.sum() > 0 else gain
    importances = getattr(final, "feature_importances_", None)
    return None if importances is None else np.asarray(importances, dtype=float)


def first_tree_splits(estimator, depth: int) -> np.ndarray | None:
    """Per feature: how many splits of the ensemble's first tree within ``depth`` levels use it (a Random
    Forest's first tree, LightGBM's first boosting stage, scikit-learn's; papers draw these); None for an
    estimator without trees."""
    final = estimator[-1] if hasattr(estimator, "steps") else estimator
    n_features = getattr(final, "n_features_in_", None)
    if hasattr(final, "booster_"):
        counts = np.zeros(n_features, dtype=int)
        nodes = [(final.booster_.dump_model()["tree_info"][0]["tree_structure"], 1)]
        while nodes:
            node, level = nodes.pop()
            if "split_feature" in node and level <= depth:
                counts[node["split_feature"]] += 1
                nodes += [(node["left_child"], level + 1), (node["right_child"], level + 1)]
        return counts
    trees = getattr(final, "estimators_", None)
    if trees is None or not hasattr(final, "feature_importances_"):
        return None
    first = trees[0][0] if isinstance(trees[0], np.ndarray) else trees[0]
    tree, counts = first.tree_, np.zeros(n_features, dtype=int)
    nodes = [(0, 1)]
    while nodes:
        node, level = nodes.pop()
        if tree.children_left[node] != -1 and level <= depth:
            counts[tree.feature[node]] += 1
            nodes += [(tree.children_left[node], level + 1), (tree.children_right[node], level + 1)]
    return counts
