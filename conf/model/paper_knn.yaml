# @package model.knn
# The paper's protocol (conf/protocol/paper.yaml) for this family: `paper` entries are the values and
# ranges the paper reports (with where), the search the grid over what it leaves open.
sampler: grid
search:
  n_neighbors: {type: int, low: 1, high: 15, step: 2}   # odd k: the paper's 3, 5 and 9 among them
  p: {type: categorical, choices: [1, 2]}
paper:
  - {directions: [fk], components: [tx, ty, tz], values: {n_neighbors: 9}, source: "section 3.6: k = 9 for translations"}
  - {directions: [fk], components: [rx, ry, rz], search: {n_neighbors: {type: int, low: 3, high: 5}}, source: "section 3.6: k = 3-5 for rotations"}
