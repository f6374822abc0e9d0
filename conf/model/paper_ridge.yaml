# @package model.ridge
# The paper's protocol (conf/protocol/paper.yaml) for this family: `paper` entries are the values and
# ranges the paper reports (with where), the search the grid over what it leaves open.
defaults: [/family/base@_here_, _self_]
label: Ridge
estimator: {_target_: carmkin.learning.families.ridge}
sampler: grid
search:
  alpha: {type: categorical, choices: [0.0001, 0.001, 0.01, 0.1, 1.0, 10.0]}
paper:
  translations: {directions: [fk], components: [tx, ty, tz], values: {alpha: 0.01}, source: "section 3.6: 0.01 for translations"}
  rotations_8_9: {directions: [fk], dofs: [8, 9], components: [rx, ry, rz], values: {alpha: 1.0}, source: "section 3.6: 1.0 for rotations at 8-9 DoF"}
