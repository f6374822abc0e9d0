# @package model.gbm
# The paper's protocol (conf/protocol/paper.yaml) for this family: `paper` entries are the values and
# ranges the paper reports (with where), the search the grid over what it leaves open.
defaults: [/family/base@_here_, _self_]
label: Gradient boosting (HistGradientBoostingRegressor, GradientBoostingRegressor, or LightGBM)
estimator: {_target_: carmkin.learning.families.gbm}
staged: n_estimators
sampler: grid
# LightGBM grown as scikit-learn's GradientBoostingRegressor (the paper's), on 65,535 bins per
# feature: the same test errors within the seed spread, faster (docs/benchmarks.md).
fixed: {booster: lightgbm, max_bin: 65535, n_jobs: 1}
sources:
  booster: "carmkin: LightGBM grown as the paper's GradientBoostingRegressor (exact splits), faster (docs/benchmarks.md)"
  max_bin: "carmkin: 65,535 bins per feature, so that splits are as fine as exact ones"
  n_jobs: "carmkin: one thread, the same trees as two (tested), faster beside the network workers (docs/benchmarks.md)"
search:
  learning_rate: {type: categorical, choices: [0.1, 0.2]}
  n_estimators: {type: categorical, choices: [100, 200, 300]}
  max_depth: {type: categorical, choices: [3, 5]}   # the paper names none: scikit-learn's default and a deeper one
paper:
  fk_5_8: {directions: [fk], dofs: [5, 6, 7, 8], values: {learning_rate: 0.2}, source: "section 3.6: learning rate 0.2"}
  fk_9_translations: {directions: [fk], dofs: [9], components: [tx, ty, tz], values: {learning_rate: 0.2}, source: "section 3.6: learning rate 0.2"}
  fk_9_rotations: {directions: [fk], dofs: [9], components: [rx, ry, rz], values: {learning_rate: 0.1}, source: "section 3.6: 0.1 for rotations at 9 DoF"}
