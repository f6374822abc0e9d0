# @package model.gbm
# Gradient boosting, one booster per encoded target column. booster: hist is scikit-learn's
# HistGradientBoostingRegressor (every feature binned into at most 255 values; the search below);
# booster: exact is its GradientBoostingRegressor with exact splits, the paper's (scikit-learn
# 1.4.2), which reads learning_rate, n_estimators, max_depth and optionally subsample instead.
defaults: [/family/base@_here_, _self_]
label: Gradient boosting (HistGradientBoostingRegressor, GradientBoostingRegressor, or LightGBM)
estimator: {_target_: carmkin.learning.families.gbm}
staged: n_estimators
n_trials: 4
fixed: {booster: hist}
sources: {booster: "carmkin: scikit-learn's histogram booster, fast on 2 cores (its own protocol)"}
search:
  learning_rate: {type: float, low: 0.03, high: 0.3, log: true}
  max_iter: {type: int, low: 100, high: 500, step: 50}
  max_leaf_nodes: {type: int, low: 15, high: 63}
  l2_regularization: {type: float, low: 1.0e-6, high: 1.0, log: true}
