generate:
  seed: 2026
  batch_size: 4096
  workers: 2
  n_free:
    dof5: 7209
    dof6: 20000
    dof7: 41173
    dof8: 96257
    dof9: 131229
split:
  seed: 2026
  fractions:
    train: 0.7
    val: 0.15
    test: 0.15
  n_strata: 12
  domain:
    n_clusters: 10
    test_fraction: 0.15
    val_fraction: 0.15
tracking:
  uri: sqlite:///mlflow.db
  experiment: carmkin
robot:
  name: carm_table
  near_margin_mm: 20.0
  ik:
    preferred:
      CL: 0.0
      CV: 0.23
      CH: 0.075
      TV: 0.18
      TL: 0.35
      TT: 0.0
    weights:
      CL: 1.0
      CV: 1.0
      CH: 1.0
      TV: 10.0
      TL: 10.0
      TT: 10.0
profile:
  name: paper
dofs:
- 5
- 6
- 7
- 8
- 9
