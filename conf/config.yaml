# carmkin configuration, composed by Hydra. `params.yaml` is this file composed with the
# default choices below; DVC regenerates it on `dvc exp run` (see README). Do not edit
# params.yaml by hand: edit conf/ and run `carmkin params`.
defaults:
  - _self_
  - robot: carm_table
  - profile: paper

generate:
  seed: 2026
  batch_size: 4096       # configurations drawn per batch (batch b uses rng([seed, dof, b]))
  workers: 2             # processes; does not change the bytes of the output

split:
  seed: 2026
  fractions: {train: 0.70, val: 0.15, test: 0.15}
  n_strata: 12           # k-means clusters of the standardized translation (tx, ty, tz)
  domain:
    n_clusters: 10       # workspace clusters for domain-level validation
    test_fraction: 0.15  # share of samples in the withheld clusters (at least)
    val_fraction: 0.15   # share of the remaining samples used for validation

tracking:
  uri: sqlite:///mlflow.db   # MLFLOW_TRACKING_URI in the environment takes precedence
  experiment: carmkin
