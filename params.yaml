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
train:
  directions:
  - fk
  - ik
  seed: 2026
  encoding:
    revolute: sincos
    rotation: matrix
  cv_folds: 5
  cv_rows: 3000
  torch_threads: 2
tuning:
  storage: sqlite:///optuna.db
  heartbeat:
    interval_s: 30
    grace_period_s: 120
    retries: 3
  timeout_s: 300
  n_trials:
    ridge: 6
    ridge_kin: 3
    knn: 5
    rf: 3
    gbm: 4
    mlp: 2
    mlp_pca: 2
  mlp_max_epochs:
    cv: 15
    refit: 40
evaluate:
  max_rows: 20000
  latency_samples: 100
tracking:
  uri: sqlite:///mlflow.db
  experiment: carmkin
robustness:
  sigmas:
  - 0.01
  - 0.05
  - 0.1
  repeats: 3
  seed: 2026
  max_rows: 2000
domain:
  max_train_rows: 5000
  max_rows: 3000
interpret:
  dofs:
  - 9
  max_rows: 1000
  repeats: 3
  tree_component: tz
  tree_depth: 3
revalidate:
  crosscheck_samples: 10000
  seed: 2026
ik_solver:
  max_iterations: 40
  tolerance_mm: 0.0001
  tolerance_deg: 0.0001
  damping: 1.0e-06
  max_seeds: 8
  seed: 2026
  search_candidates: 512
baseline:
  max_poses: 2000
  fk_latency_samples: 1000
robot:
  name: carm_table
  pose_convention: zyx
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
model:
  ridge:
    fixed: {}
    search:
      alpha:
        type: float
        low: 1.0e-06
        high: 10.0
        log: true
  knn:
    fixed: {}
    search:
      n_neighbors:
        type: int
        low: 2
        high: 15
      p:
        type: categorical
        choices:
        - 1
        - 2
  rf:
    fixed:
      n_jobs: 2
      max_leaf_nodes: 1024
      max_samples: 0.5
    search:
      n_estimators:
        type: int
        low: 20
        high: 60
        step: 10
      max_features:
        type: float
        low: 0.4
        high: 1.0
      min_samples_leaf:
        type: int
        low: 1
        high: 4
  gbm:
    fixed:
      booster: hist
    search:
      learning_rate:
        type: float
        low: 0.03
        high: 0.3
        log: true
      max_iter:
        type: int
        low: 100
        high: 500
        step: 50
      max_leaf_nodes:
        type: int
        low: 15
        high: 63
      l2_regularization:
        type: float
        low: 1.0e-06
        high: 1.0
        log: true
  mlp:
    fixed:
      hidden:
      - 256
      - 128
      - 64
      dropout:
      - 0.3
      - 0.2
      patience: 30
      lr_patience: 20
      lr_factor: 0.9
    search:
      lr:
        type: float
        low: 0.0003
        high: 0.003
        log: true
      batch_size:
        type: categorical
        choices:
        - 128
        - 256
  mlp_pca:
    fixed:
      hidden:
      - 256
      - 128
      - 64
      dropout:
      - 0.3
      - 0.2
      patience: 30
      lr_patience: 20
      lr_factor: 0.9
    search:
      lr:
        type: float
        low: 0.0003
        high: 0.003
        log: true
      batch_size:
        type: categorical
        choices:
        - 128
        - 256
      pca_variance:
        type: float
        low: 0.95
        high: 0.9999
  ridge_kin:
    fixed:
      degree: 3
    search:
      alpha:
        type: float
        low: 1.0e-12
        high: 0.001
        log: true
profile:
  name: paper
dofs:
- 5
- 6
- 7
- 8
- 9
