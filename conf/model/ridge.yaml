# @package model.ridge
# Ridge regression on standardized features (the paper's linear baseline).
defaults: [/family/base@_here_, _self_]
label: Ridge
estimator: {_target_: carmkin.learning.families.ridge}
n_trials: 6
search:
  alpha: {type: float, low: 1.0e-6, high: 10.0, log: true}
