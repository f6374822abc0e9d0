# @package _global_
# A few hundred samples per DoF: the whole pipeline in seconds (CI, `make smoke`).
profile:
  name: smoke
dofs: [5, 6, 7, 8, 9]
generate:
  batch_size: 512
  n_free: {dof5: 300, dof6: 300, dof7: 300, dof8: 300, dof9: 400}
split:
  n_strata: 6
  domain:
    n_clusters: 6
