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
    revolute: degrees
    rotation: euler
  cv_folds: 5
  cv_rows: 10000
  fit_threads: 2
  torch_threads: 1
  network_workers: 2
tuning:
  storage: sqlite:///optuna.db
  heartbeat:
    interval_s: 30
    grace_period_s: 120
    retries: 3
  timeout_s: 300
  max_trials: null
  max_grid_points: null
  mlp_max_epochs:
    cv: 10
    refit:
      dof5: 300
      dof6: 40
      dof7: 20
      dof8: 10
      dof9: 8
evaluate:
  max_rows: 20000
  latency_samples: 100
  threads: 2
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
assess:
  cube_mm: 100.0
  drr_views: 4
  drr_pixels: 128
  views:
  - AP
  - LAO30
  - lateral
  - cranial20
  targets:
  - vertebrae_T8
  - heart
  - aorta
  - vertebrae_L1
  seed: 2026
ik_solver:
  max_iterations: 40
  tolerance_mm: 0.0001
  tolerance_deg: 0.0001
  damping: 1.0e-06
  max_seeds: 8
  seed: 2026
  search_candidates: 512
  search_evaluations: 200
  clearance_floor_mm: 0.5
  tol_mm: 0.001
  tol_deg: 0.001
headline:
  dof: 9
  families:
  - gbm
  - mlp_pca
  seeds: []
  own_encoding:
    revolute: sincos
    rotation: matrix
  epoch_cap_dof: 5
  trees:
  - 10
  - 25
  - 50
  - 100
  - 150
  - 200
  - 250
  - 300
  - 400
  - 500
explain:
  dof: 9
  family: gbm
  trees:
  - 100
  - 200
  - 300
  - 500
  - 1000
  - 2000
  tree_components:
  - tx
  - ty
  - tz
  families:
  - gbm
  - knn
  - ridge
  datasets:
    lattice:
      sampling: lattice
      lattice_levels: 5
      centred: false
      n_free: 30000
      directions:
      - fk
    lattice_centred:
      sampling: lattice
      lattice_levels: 6
      centred: true
      n_free: 30000
      directions:
      - fk
    clinical:
      sampling: levels
      values:
        CT:
        - -20
        - 0
        - 20
        - 180
        CO:
        - -90
        - -45
        - 0
        - 45
        - 90
      steps:
        CW: 1
        CL: 0.01
        CV: 0.01
        CH: 0.01
        TV: 0.01
        TL: 0.01
        TT: 0.01
      n_free: profile
      directions:
      - fk
    narrow:
      sampling: subranges
      sd_mm: 10
      n_free: 30000
      directions:
      - ik
    trajectories:
      sampling: trajectories
      segment_samples: 600
      n_free: 30000
      directions:
      - fk
  lattice_levels: 5
  lattice_rows: 20000
  pca_variance: 0.99
  seed: 2026
  booster_rows: 2500
  booster_seeds: 3
baseline:
  max_poses: 2000
  fk_latency_samples: 1000
  hybrid_min_success: 0.999
planning:
  velocity:
    CL: 0.05
    CV: 0.03
    CW: 5.0
    CH: 0.05
    CT: 10.0
    CO: 15.0
    TV: 0.02
    TL: 0.1
    TT: 0.05
  acceleration:
    CL: 0.1
    CV: 0.06
    CW: 10.0
    CH: 0.1
    CT: 20.0
    CO: 30.0
    TV: 0.04
    TL: 0.2
    TT: 0.1
  jerk:
    CL: 0.4
    CV: 0.24
    CW: 40.0
    CH: 0.4
    CT: 80.0
    CO: 120.0
    TV: 0.16
    TL: 0.8
    TT: 0.4
  profile: jerk_limited
  near_margin_mm: 10.0
  planner: rrt_connect
  planning_time_s: 5.0
  alternatives: 4
  sample_period_s: 0.05
  seed: 2026
  view_position:
    CL: -0.3
    CV: 0.0
  free_positions: 2000
  views:
    AP:
      CT: 0
      CO: 0
    LAO30:
      CO: 30
    LAO45:
      CO: 45
    RAO30:
      CO: -30
    RAO45:
      CO: -45
    lateral:
      CO: -90
    cranial20:
      CT: 20
    caudal20:
      CT: -20
  stage:
    sequences: 40
    length: 5
    positions:
    - CV: 0.0
      CL: -0.3
    - CV: 0.0
      CL: -0.3
      TV: 0.25
      TL: 0.55
    - CV: 0.03
      CL: -0.2
      TV: 0.1
      TL: 0.15
      TT: 0.05
robot:
  pose_convention: xyz
  patient: example
  configurations:
    dof5:
    - CV
    - CW
    - CH
    - CT
    - CO
    dof6:
    - CL
    - CV
    - CW
    - CH
    - CT
    - CO
    dof7:
    - CL
    - CV
    - CW
    - CH
    - CT
    - CO
    - TT
    dof8:
    - CL
    - CV
    - CW
    - CH
    - CT
    - CO
    - TV
    - TT
    dof9:
    - CL
    - CV
    - CW
    - CH
    - CT
    - CO
    - TV
    - TL
    - TT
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
imaging:
  source_x_m: 0.5
  detector_x_m: -0.425
  detector_mm: 200.0
  pixels: 256
  mu_water_per_mm: 0.02059
  drr:
    renderer: trilinear
    voxel_mm: 2.0
    step_voxels: 1.0
    batch: 8
  max_ct_mib: 2048
  patient:
    position: supine
    head: +z
    lift_m: 0.0
    lateral_m: 0.0
    longitudinal_m: 0.35
    body_hu: -350
    surface_mm: 6.0
    slabs: 6
model:
  ridge:
    network: false
    epoch_cap: true
    outputs: per_component
    staged: null
    n_trials: 10
    sampler: grid
    fixed: {}
    sources: {}
    search:
      alpha:
        type: categorical
        choices:
        - 0.0001
        - 0.001
        - 0.01
        - 0.1
        - 1.0
        - 10.0
    paper:
      translations:
        directions:
        - fk
        components:
        - tx
        - ty
        - tz
        values:
          alpha: 0.01
        source: 'section 3.6: 0.01 for translations'
      rotations_8_9:
        directions:
        - fk
        dofs:
        - 8
        - 9
        components:
        - rx
        - ry
        - rz
        values:
          alpha: 1.0
        source: 'section 3.6: 1.0 for rotations at 8-9 DoF'
    label: Ridge
    estimator:
      _target_: carmkin.learning.families.ridge
  knn:
    network: false
    epoch_cap: true
    outputs: per_component
    staged: null
    n_trials: 10
    sampler: grid
    fixed: {}
    sources: {}
    search:
      n_neighbors:
        type: int
        low: 1
        high: 15
        step: 2
      p:
        type: categorical
        choices:
        - 1
        - 2
    paper:
      translations:
        directions:
        - fk
        components:
        - tx
        - ty
        - tz
        values:
          n_neighbors: 9
        source: 'section 3.6: k = 9 for translations'
      rotations:
        directions:
        - fk
        components:
        - rx
        - ry
        - rz
        search:
          n_neighbors:
            type: int
            low: 3
            high: 5
        source: 'section 3.6: k = 3-5 for rotations'
    label: k-nearest neighbours (distance-weighted)
    estimator:
      _target_: carmkin.learning.families.knn
  rf:
    network: false
    epoch_cap: true
    outputs: per_component
    staged: n_estimators
    n_trials: 10
    sampler: grid
    fixed:
      n_jobs: 2
      max_leaf_nodes: 1024
      max_samples: 0.5
      max_features: 1.0
      min_samples_leaf: 1
    sources:
      n_jobs: 'carmkin: two threads (the machine''s two cores); the fit does not depend
        on it'
      max_leaf_nodes: 'carmkin: the paper names none; trees capped at 1024 leaves
        to keep each model a few MB'
      max_samples: 'carmkin: the paper names none; half-sample bootstraps, with the
        leaf cap'
      max_features: 'carmkin: the paper names none; scikit-learn''s default (every
        feature at every split)'
      min_samples_leaf: 'carmkin: the paper names none; scikit-learn''s default'
    search: {}
    paper:
      trees:
        search:
          n_estimators:
            type: categorical
            choices:
            - 100
            - 150
            - 200
        source: 'section 3.6: 100-200 trees otherwise'
      translations_8_9:
        directions:
        - fk
        dofs:
        - 8
        - 9
        components:
        - tx
        - ty
        - tz
        values:
          n_estimators: 300
        source: 'section 3.6: 300 trees for translations at 8-9 DoF'
    label: Random Forest
    estimator:
      _target_: carmkin.learning.families.rf
  gbm:
    network: false
    epoch_cap: true
    outputs: per_component
    staged: n_estimators
    n_trials: 10
    sampler: grid
    fixed:
      booster: lightgbm
      max_bin: 65535
      n_jobs: 1
    sources:
      booster: 'carmkin: LightGBM grown as the paper''s GradientBoostingRegressor
        (exact splits), faster (docs/benchmarks.md)'
      max_bin: 'carmkin: 65,535 bins per feature, so that splits are as fine as exact
        ones'
      n_jobs: 'carmkin: one thread, the same trees as two (tested), faster beside
        the network workers (docs/benchmarks.md)'
    search:
      learning_rate:
        type: categorical
        choices:
        - 0.1
        - 0.2
      n_estimators:
        type: categorical
        choices:
        - 100
        - 200
        - 300
      max_depth:
        type: categorical
        choices:
        - 3
        - 5
    paper:
      fk_5_8:
        directions:
        - fk
        dofs:
        - 5
        - 6
        - 7
        - 8
        values:
          learning_rate: 0.2
        source: 'section 3.6: learning rate 0.2'
      fk_9_translations:
        directions:
        - fk
        dofs:
        - 9
        components:
        - tx
        - ty
        - tz
        values:
          learning_rate: 0.2
        source: 'section 3.6: learning rate 0.2'
      fk_9_rotations:
        directions:
        - fk
        dofs:
        - 9
        components:
        - rx
        - ry
        - rz
        values:
          learning_rate: 0.1
        source: 'section 3.6: 0.1 for rotations at 9 DoF'
    label: Gradient boosting (HistGradientBoostingRegressor, GradientBoostingRegressor,
      or LightGBM)
    estimator:
      _target_: carmkin.learning.families.gbm
  mlp_small:
    network: true
    epoch_cap: true
    outputs: per_component
    staged: null
    n_trials: 10
    sampler: tpe
    fixed: {}
    sources: {}
    search: {}
    paper:
      recipe:
        values:
          patience: 30
          lr_patience: 20
          lr_factor: 0.9
          lr: 0.001
          batch_size: 32
          max_epochs: 300
        source: 'sections 3.5.5 and 3.6: Adam lr 1e-3, MSE, batch 32, <= 300 epochs,
          patience 30, lr x0.9 after 20'
      architecture:
        values:
          hidden:
          - 128
          - 64
          - 32
          dropout: []
        source: 'section 3.5.5: the 128/64/32 variant'
    estimator:
      _target_: carmkin.learning.families.mlp
    label: MLP 128/64/32 (torch)
  mlp:
    network: true
    epoch_cap: true
    outputs: per_component
    staged: null
    n_trials: 10
    sampler: tpe
    fixed: {}
    sources: {}
    search: {}
    paper:
      recipe:
        values:
          patience: 30
          lr_patience: 20
          lr_factor: 0.9
          lr: 0.001
          batch_size: 32
          max_epochs: 300
        source: 'sections 3.5.5 and 3.6: Adam lr 1e-3, MSE, batch 32, <= 300 epochs,
          patience 30, lr x0.9 after 20'
      architecture:
        values:
          hidden:
          - 256
          - 128
          - 64
          dropout:
          - 0.3
          - 0.2
        source: 'section 3.6: 256/128/64, dropout 0.3/0.2'
    estimator:
      _target_: carmkin.learning.families.mlp
    label: MLP 256/128/64 with dropout (torch)
  mlp_pca:
    network: true
    epoch_cap: true
    outputs: per_component
    staged: null
    n_trials: 10
    sampler: tpe
    fixed:
      pca_variance: 0.99
    sources:
      pca_variance: 'carmkin: the paper names no variance share; 0.99'
    search: {}
    paper:
      recipe:
        values:
          patience: 30
          lr_patience: 20
          lr_factor: 0.9
          lr: 0.001
          batch_size: 32
          max_epochs: 300
        source: 'sections 3.5.5 and 3.6: Adam lr 1e-3, MSE, batch 32, <= 300 epochs,
          patience 30, lr x0.9 after 20'
      architecture:
        values:
          hidden:
          - 256
          - 128
          - 64
          dropout:
          - 0.3
          - 0.2
        source: 'section 3.6: 256/128/64, dropout 0.3/0.2, with PCA'
    estimator:
      _target_: carmkin.learning.families.mlp
    label: MLP with PCA on the inputs (torch)
  mlp_small_multi:
    network: true
    epoch_cap: false
    outputs: multi
    staged: null
    n_trials: 10
    sampler: tpe
    fixed: {}
    sources: {}
    search: {}
    paper:
      recipe:
        values:
          patience: 30
          lr_patience: 20
          lr_factor: 0.9
          lr: 0.001
          batch_size: 32
          max_epochs: 300
        source: 'sections 3.5.5 and 3.6: Adam lr 1e-3, MSE, batch 32, <= 300 epochs,
          patience 30, lr x0.9 after 20'
      architecture:
        values:
          hidden:
          - 128
          - 64
          - 32
          dropout: []
        source: 'section 3.5.5: the 128/64/32 variant'
    estimator:
      _target_: carmkin.learning.families.mlp
    label: MLP 128/64/32, one network for every component (torch)
  mlp_multi:
    network: true
    epoch_cap: false
    outputs: multi
    staged: null
    n_trials: 10
    sampler: tpe
    fixed: {}
    sources: {}
    search: {}
    paper:
      recipe:
        values:
          patience: 30
          lr_patience: 20
          lr_factor: 0.9
          lr: 0.001
          batch_size: 32
          max_epochs: 300
        source: 'sections 3.5.5 and 3.6: Adam lr 1e-3, MSE, batch 32, <= 300 epochs,
          patience 30, lr x0.9 after 20'
      architecture:
        values:
          hidden:
          - 256
          - 128
          - 64
          dropout:
          - 0.3
          - 0.2
        source: 'section 3.6: 256/128/64, dropout 0.3/0.2'
    estimator:
      _target_: carmkin.learning.families.mlp
    label: MLP 256/128/64 with dropout, one network for every component (torch)
  mlp_pca_multi:
    network: true
    epoch_cap: false
    outputs: multi
    staged: null
    n_trials: 10
    sampler: tpe
    fixed:
      pca_variance: 0.99
    sources:
      pca_variance: 'carmkin: the paper names no variance share; 0.99'
    search: {}
    paper:
      recipe:
        values:
          patience: 30
          lr_patience: 20
          lr_factor: 0.9
          lr: 0.001
          batch_size: 32
          max_epochs: 300
        source: 'sections 3.5.5 and 3.6: Adam lr 1e-3, MSE, batch 32, <= 300 epochs,
          patience 30, lr x0.9 after 20'
      architecture:
        values:
          hidden:
          - 256
          - 128
          - 64
          dropout:
          - 0.3
          - 0.2
        source: 'section 3.6: 256/128/64, dropout 0.3/0.2, with PCA'
    estimator:
      _target_: carmkin.learning.families.mlp
    label: MLP 256/128/64 with dropout and PCA on the inputs, one network for every
      component (torch)
profile:
  name: paper
dofs:
- 5
- 6
- 7
- 8
- 9
