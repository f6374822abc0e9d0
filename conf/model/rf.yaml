# @package model.rf
# Random Forest. Trees are capped (max_leaf_nodes, max_samples) to keep models a few MB.
defaults: [/family/base@_here_, _self_]
label: Random Forest
estimator: {_target_: carmkin.learning.families.rf}
staged: n_estimators
n_trials: 3
fixed: {n_jobs: 2, max_leaf_nodes: 1024, max_samples: 0.5}
sources:
  n_jobs: "carmkin: two threads (the machine's two cores); the fit does not depend on it"
  max_leaf_nodes: "carmkin: trees capped at 1024 leaves to keep each model a few MB"
  max_samples: "carmkin: half-sample bootstraps, with the leaf cap"
search:
  n_estimators: {type: int, low: 20, high: 60, step: 10}
  max_features: {type: float, low: 0.4, high: 1.0}
  min_samples_leaf: {type: int, low: 1, high: 4}
