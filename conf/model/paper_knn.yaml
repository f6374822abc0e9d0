# @package model.knn
# The paper's protocol (conf/protocol/paper.yaml) for this family: `paper` entries are the values and
# ranges the paper reports (with where), the search the grid over what it leaves open.
defaults: [/family/base@_here_, _self_]
label: k-nearest neighbours (distance-weighted)
estimator: {_target_: carmkin.learning.families.knn}
sampler: grid
search:
  n_neighbors: {type: int, low: 1, high: 15, step: 2}   # odd k: the paper's 3, 5 and 9 among them
  p: {type: categorical, choices: [1, 2]}
paper:
  translations: {directions: [fk], components: [tx, ty, tz], values: {n_neighbors: 9}, source: "section 3.6: k = 9 for translations"}
  rotations: {directions: [fk], components: [rx, ry, rz], search: {n_neighbors: {type: int, low: 3, high: 5}}, source: "section 3.6: k = 3-5 for rotations"}
