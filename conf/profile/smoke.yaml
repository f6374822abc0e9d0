# @package _global_
# A few hundred samples per DoF: every stage, family and direction in minutes (CI, `make smoke`).
# Two DoFs, the extremes: 5 (no redundancy, the pose over-determines the prismatic joints) and 9
# (every joint, three redundant). Every DoF: `carmkin sandbox build/all profile=smoke 'dofs=[5,6,7,8,9]'`.
profile:
  name: smoke
dofs: [5, 9]
generate:
  batch_size: 512
  n_free: {dof5: 300, dof6: 300, dof7: 300, dof8: 300, dof9: 400}
split:
  n_strata: 6
  domain:
    n_clusters: 6
train:
  cv_rows: 300
  cv_folds: 3            # the paper profile uses 5
  network_workers: 0     # CI runs two test workers on two cores (the pool: tests/test_models.py)
tuning:
  timeout_s: 60
  max_trials: 1          # every TPE study one trial
  max_grid_points: 2     # every grid study its first 2 points (GridSampler's seeded order; the paper profile: all)
  mlp_max_epochs: {cv: 3, refit: 6}
evaluate:
  latency_samples: 10
assess:
  drr_views: 2
  drr_pixels: 48
robustness:
  repeats: 2
  max_rows: 200
domain:
  max_train_rows: 300
  max_rows: 200
interpret:
  max_rows: 100
  repeats: 1
headline:
  seeds: [2027]          # a second split and model seed: the headline's spread over seeds is tested here
explain:
  trees: [50, 100, 200]
  families: [gbm]
  datasets:
    lattice: {n_free: profile}
    lattice_centred: {n_free: profile}
    narrow: {n_free: profile}
    trajectories: {segment_samples: 50, n_free: profile}
  lattice_rows: 500
  booster_rows: 200
  booster_seeds: 2
baseline:
  max_poses: 100
  fk_latency_samples: 100
planning:
  free_positions: 500    # a view without a free start position searches this many (the paper profile: 2,000)
  stage:
    sequences: 2
    length: 3
    positions:
      - {CV: 0.0, CL: -0.3}
