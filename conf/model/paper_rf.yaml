# @package model.rf
# The paper's protocol (conf/protocol/paper.yaml) for this family: `paper` entries are the values and
# ranges the paper reports (with where), the search the grid over what it leaves open.
defaults: [/family/base@_here_, _self_]
label: Random Forest
estimator: {_target_: carmkin.learning.families.rf}
staged: n_estimators
sampler: grid
# scikit-learn's defaults otherwise (max_features 1.0, min_samples_leaf 1), with trees capped at
# 1024 leaves on half-sample bootstraps: full trees on 92,000 rows are about 8 MB each (docs/pipeline.md).
fixed: {n_jobs: 2, max_leaf_nodes: 1024, max_samples: 0.5, max_features: 1.0, min_samples_leaf: 1}
sources:
  n_jobs: "carmkin: two threads (the machine's two cores); the fit does not depend on it"
  max_leaf_nodes: "carmkin: the paper names none; trees capped at 1024 leaves to keep each model a few MB"
  max_samples: "carmkin: the paper names none; half-sample bootstraps, with the leaf cap"
  max_features: "carmkin: the paper names none; scikit-learn's default (every feature at every split)"
  min_samples_leaf: "carmkin: the paper names none; scikit-learn's default"
paper:   # in order: a later entry wins
  trees: {search: {n_estimators: {type: categorical, choices: [100, 150, 200]}}, source: "section 3.6: 100-200 trees otherwise"}
  translations_8_9: {directions: [fk], dofs: [8, 9], components: [tx, ty, tz], values: {n_estimators: 300}, source: "section 3.6: 300 trees for translations at 8-9 DoF"}
