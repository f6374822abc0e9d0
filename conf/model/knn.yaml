# @package model.knn
# k-nearest neighbours, distance-weighted, on standardized features.
defaults: [/family/base@_here_, _self_]
label: k-nearest neighbours (distance-weighted)
estimator: {_target_: carmkin.learning.families.knn}
n_trials: 5
search:
  n_neighbors: {type: int, low: 2, high: 15}
  p: {type: categorical, choices: [1, 2]}
