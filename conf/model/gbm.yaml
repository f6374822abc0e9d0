# @package model.gbm
# Gradient boosting: scikit-learn's HistGradientBoostingRegressor (histogram-based), one
# booster per encoded target column.
fixed: {}
search:
  learning_rate: {type: float, low: 0.03, high: 0.3, log: true}
  max_iter: {type: int, low: 100, high: 500, step: 50}
  max_leaf_nodes: {type: int, low: 15, high: 63}
  l2_regularization: {type: float, low: 1.0e-6, high: 1.0, log: true}
