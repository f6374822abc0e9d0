# @package model.knn
# k-nearest neighbours, distance-weighted, on standardized features.
fixed: {}
search:
  n_neighbors: {type: int, low: 2, high: 15}
  p: {type: categorical, choices: [1, 2]}
