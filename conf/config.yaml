# carmkin configuration, composed by Hydra. `params.yaml` is this file composed with the
# default choices below; DVC regenerates it on `dvc exp run` (see docs/pipeline.md, "Configuration"). Do not edit
# params.yaml by hand: edit conf/ and run `carmkin params`.
defaults:
  - _self_
  - robot: carm_table
  - imaging: oec3d      # the X-ray system and the patient's placement (clinical verbs)
  - model: [ridge, knn, rf, gbm, mlp, mlp_pca, ridge_kin]   # the families trained (model.<family>)
  - protocol: paper      # how models are trained: paper (Jaheen et al. 2026) | carmkin (this file as it is)
  - profile: paper       # how much: paper (its dataset sizes) | smoke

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

train:
  directions: [fk, ik]
  seed: 2026
  encoding:
    revolute: sincos     # FK inputs / IK targets: sincos | degrees (the paper's raw angles)
    rotation: matrix     # FK rotation targets / IK inputs: matrix | sincos | euler (paper)
  cv_folds: 5
  cv_rows: 3000          # training rows (seeded subsample) used for cross-validation in tuning
  fit_threads: 2         # independent fits at once, in threads: a study's CV folds, a forest's or booster's components
                         # (networks: one at a time); no result depends on it (tests/test_tuning.py, test_models.py)
  torch_threads: 1        # per process: a second thread does not speed up one network (python -m carmkin.bench.mlp)
  # processes that refit the torch families (torch_threads each) while the stage tunes and fits the others;
  # 0: in the stage's own process. Every network's fit is seeded: the models do not depend on it (tested).
  network_workers: 2

tuning:
  storage: sqlite:///optuna.db   # any SQLAlchemy URL, or journal:PATH; studies resume from it
  # SQLAlchemy storages: a running trial records a heartbeat every interval_s; one whose worker died
  # (no heartbeat for grace_period_s) is marked FAIL and queued again with its parameters, `retries`
  # times at most, so a study still reaches its budget. Changes how workers run, never what they find.
  heartbeat: {interval_s: 30, grace_period_s: 120, retries: 3}
  timeout_s: 300                 # per study
  # Each family's trial budget is in its conf/model file (n_trials), sized so that the carmkin protocol's whole
  # study fits about an hour on 2 CPU cores; a profile may cap them all (null: no cap).
  max_trials: null
  max_grid_points: null          # a grid study's points (null: every point; a profile may cap it)
  mlp_max_epochs: {cv: 15, refit: 40}

evaluate:
  max_rows: 20000        # rows per split used for the metrics (seeded subsample)
  latency_samples: 100   # single-sample predictions timed
  threads: 2             # a model's estimators (one per component) predicting the metrics' rows at once:
  #   the same predictions (tested; its cost: docs/benchmarks.md). Latency and throughput: one thread

tracking:
  uri: sqlite:///mlflow.db   # MLFLOW_TRACKING_URI in the environment takes precedence
  experiment: carmkin

# --- beyond the paper (stages robustness, domain, interpret, revalidate, baseline, report) ---
robustness:
  sigmas: [0.01, 0.05, 0.10]   # Gaussian noise std, in standard deviations of each training feature
  repeats: 3                   # noise draws per sigma (rng([seed, dof, direction, sigma, repeat]))
  seed: 2026
  max_rows: 2000               # test rows (seeded subsample)

domain:
  max_train_rows: 5000         # refit rows drawn from the domain split's training clusters (same for every family)
  max_rows: 3000               # rows per evaluated subset (domain_val, domain_test)

interpret:
  dofs: [9]                    # FK importances for these DoF configurations
  max_rows: 1000               # test rows for permutation importance
  repeats: 3                   # permutations per joint
  tree_component: tz           # the component whose first RF / GBM tree is drawn
  tree_depth: 3

revalidate:
  crosscheck_samples: 10000    # uniform configurations per DoF checked by both collision engines
  seed: 2026

assess:                        # stage assess: every learned model judged by the image it would give
  cube_mm: 100.0               # landmarks: each test pose's isocentre and the corners of a cube this wide around it
  drr_views: 4                 # DRRs: views aimed at the example patient's structures (each IK family asked for
  drr_pixels: 128              #   their poses), drawn from views x targets (the cost: docs/benchmarks.md)
  views: [AP, LAO30, lateral, cranial20]   # names of planning.views
  targets: [vertebrae_T8, heart, aorta, vertebrae_L1]   # structures of DiffDRR's example (structures.csv)
  seed: 2026

ik_solver:                     # carmkin ik and the baseline stage
  max_iterations: 40           # Levenberg-Marquardt iterations per seed (numeric, hybrid)
  tolerance_mm: 1.0e-4
  tolerance_deg: 1.0e-4
  damping: 1.0e-6
  max_seeds: 8                 # hybrid: ML, mid-range, then uniform draws; numeric: mid-range, then draws
  seed: 2026                   # of those draws and of the analytic search's candidates
  search_candidates: 512       # analytic and the IK labels: the pose's other solutions tried where the rule's one collides
  search_evaluations: 200      # ... then at most this many distance queries of the clearance ascent per pose
  clearance_floor_mm: 0.5      # analytic: the ascent stops at this clearance (the IK labels: at robot.near_margin_mm)
  tol_mm: 1.0e-3               # analytic and the IK labels: a pose is solved when a configuration within the limits
  tol_deg: 1.0e-3              #   reaches it within these; else unreachable, with its distance (docs: Command line)

headline:                      # stage headline: the headline cells beyond one run (results.md)
  dof: 9
  families: [gbm, mlp_pca]
  seeds: []                    # more split and model seeds besides train.seed (none: the run's 150 minutes;
                               #   each costs about 7 at 9 DoF, docs/benchmarks.md)
  own_encoding: {revolute: sincos, rotation: matrix}   # carmkin's encodings, same data, split, hyperparameters
  epoch_cap_dof: 5             # its MLPs refit with the epoch cap of `dof`, beside the uncapped ones
  trees: [10, 25, 50, 100, 150, 200, 250, 300, 400, 500]   # the trained boosters' test MAE of their first k trees

explain:                       # stage explain: the headline gap's hypotheses, measured (results.md)
  dof: 9                       # the DoF of the tree curve
  family: gbm                  # its boosting family, refit once with the most trees below
  trees: [100, 200, 300, 500, 1000, 2000]   # test and train MAE of the first k trees of that one fit
  tree_components: [tx, ty, tz]  # of these FK components (the headline gap is in mm; all six: docs/benchmarks.md);
  #   the rotations' error against trees up to their tuned count: stage headline
  families: [gbm, knn, ridge]  # refit on each dataset below with their chosen hyperparameters: boosting against
  #   the other refit families but the forest (its cost: docs/benchmarks.md)
  # Hypotheses 1-4 of results.md: datasets at explain.dof drawn otherwise, each collision-filtered, labelled and
  # split as the pipeline's (n_free: profile, the profile's size; the trajectories also split by segment), the
  # families refit in `directions`: those its hypothesis reads. Within the run's 150 minutes (docs/benchmarks.md):
  # the two lattices, narrow and trajectories at 30,000 free samples, each direction refit only where its
  # hypothesis needs it; the clinical views at the paper's size.
  datasets:
    lattice:                   # each point at most once of a regular lattice of 5 values per joint, the limits
      sampling: lattice        #   included (5^9 = 1,953,125 points at 9-DoF; CT on -90, 0, 90, 180, 270)
      lattice_levels: 5
      centred: false
      n_free: 30000            # the centred lattice's size: the two compared like for like (at the profile's
      directions: [fk]         #   size about 1.8 min more, as the centred one); its FK cells (IK: 2.6 more min)
    lattice_centred:           # the same without the gimbal lock: 6 cell centres per joint (CT -60, 0, 60, 120,
      sampling: lattice        #   180, 240; no CT at +-90, where the xyz angles lock: the paper excluded
      lattice_levels: 6        #   "singularity-prone configurations")
      centred: true
      n_free: 30000            # its angles against the lattice's, at the same size
      directions: [fk]
    clinical:                  # joints on clinical views. Source: the first author's public 9-DoF waypoints
      sampling: levels         #   (modular-carm-trajectory-control: CT takes 4 values, CO 5, CW whole degrees,
      values:                  #   the prismatic joints 1 cm steps); carmkin: the values are planning.views'
        CT: [-20, 0, 20, 180]  #   angles (caudal20, AP, cranial20) and the C-arm turned over; CO AP, RAO/LAO45,
        CO: [-90, -45, 0, 45, 90]  # both laterals
      steps: {CW: 1, CL: 0.01, CV: 0.01, CH: 0.01, TV: 0.01, TL: 0.01, TT: 0.01}
      n_free: profile          # the paper's size, as the hypothesis asks
      directions: [fk]         # the paper's exact cells are its FK angles (IK as well: 2.6 more minutes)
    narrow:                    # the prismatic joints uniform on sqrt(12) x 10 mm about robot.ik.preferred: a
      sampling: subranges      #   target SD of 10 mm, within the 5.5-17.8 mm the paper's IK RMSE and R2 imply
      sd_mm: 10
      n_free: 30000
      directions: [ik]         # its prismatic joints
    trajectories:              # minimum-jerk joint motions between uniform waypoints, 600 samples per segment
      sampling: trajectories   #   (the paper: "continuous trajectories", "sequentially indexed entries")
      segment_samples: 600
      n_free: 30000
      directions: [fk]         # its translations, split at random and by segment
  lattice_levels: 5            # PCA's kept components on lattice_rows configurations of this lattice (all DoFs)
  lattice_rows: 20000
  pca_variance: 0.99           # the variance share PCA keeps (the paper protocol's mlp_pca)
  seed: 2026
  # the family's FK and IK models at explain.dof refit with the paper's exact-split GradientBoostingRegressor
  # and with its own booster (its chosen hyperparameters), each on this many training rows drawn with each
  # seed: the same model within the seed spread? (every row is beyond the run's budget: docs/benchmarks.md)
  booster_rows: 2500           # (5,000 in the 03ce430 run: 3.6 min of fits, 2.8 of them the exact booster's)
  booster_seeds: 3

baseline:
  max_poses: 2000              # test poses per DoF solved by ml, numeric and hybrid
  fk_latency_samples: 1000     # single-configuration analytic FK calls timed
  hybrid_min_success: 0.999    # carmkin: a hybrid seed family must solve this share of the test poses (the
                               #   fastest such seed is chosen; else the most successful)

planning:                      # carmkin plan and the plan stage (docs/planning.md)
  # Joint motion limits in file units (m/s and deg/s, per s^2, per s^3). Assumed: neither the paper nor the
  # robot description gives any; of the order of motorised C-arm and table axes (docs/planning.md).
  velocity:     {CL: 0.05, CV: 0.03, CW: 5.0,  CH: 0.05, CT: 10.0, CO: 15.0,  TV: 0.02, TL: 0.10, TT: 0.05}
  acceleration: {CL: 0.10, CV: 0.06, CW: 10.0, CH: 0.10, CT: 20.0, CO: 30.0,  TV: 0.04, TL: 0.20, TT: 0.10}
  jerk:         {CL: 0.40, CV: 0.24, CW: 40.0, CH: 0.40, CT: 80.0, CO: 120.0, TV: 0.16, TL: 0.80, TT: 0.40}
  profile: jerk_limited        # time_optimal (TOPP-RA) | jerk_limited (Ruckig) | trapezoidal | minimum_jerk
  near_margin_mm: 10.0         # a motion nearer the table than this (or than its own ends) is planned around
  planner: rrt_connect         # OMPL's RRT-Connect
  planning_time_s: 5.0         # per planning attempt
  alternatives: 4              # other solutions of a pose tried where the closest cannot be reached
  sample_period_s: 0.05        # rows of the trajectory file (plus every rest)
  seed: 2026                   # OMPL's generator, and the stage's sequences
  view_position: {CL: -0.3, CV: 0.0}   # a view row's table position where it gives none (m; other joints: robot.ik)
  free_positions: 2000         # ... where that one is not free: the nearest free of the prismatic joints' lattice
                               #   (about this many points) and as many seeded draws (docs/planning.md)
  views:                       # CW, CT, CO in deg (omitted: 0); docs/planning.md: the mapping
    AP: {CT: 0, CO: 0}
    LAO30: {CO: 30}
    LAO45: {CO: 45}
    RAO30: {CO: -30}
    RAO45: {CO: -45}
    lateral: {CO: -90}
    cranial20: {CT: 20}
    caudal20: {CT: -20}
  stage:
    sequences: 40              # seeded sequences of collision-free test configurations per DoF
    length: 5                  # configurations per sequence (length - 1 segments)
    positions:                 # table positions of the tour of the views (m; omitted: the IK rule's posture)
      - {CV: 0.0, CL: -0.3}
      - {CV: 0.0, CL: -0.3, TV: 0.25, TL: 0.55}
      - {CV: 0.03, CL: -0.2, TV: 0.10, TL: 0.15, TT: 0.05}
