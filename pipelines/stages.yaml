# The carmkin pipeline's data flow: what each stage runs, reads (data and params) and writes. dvc.yaml is
# generated from this file (`python pipelines/dvc_yaml.py`, run by `make dvc.yaml`): it adds to each stage's deps
# every project file the stage runs (its entry script's imports, followed through the package) and lists
# a column per trained family where a plot says <direction>_*. Edit this file, not dvc.yaml.
# Every stage reads the composed params.yaml (conf/, docs/pipeline.md); `make repro` runs the pipeline.
stages:
  generate:
    foreach: ${dofs}
    do:
      cmd: python pipelines/generate.py --dof ${item}
      deps: []   # code only
      params:
      - generate.seed
      - generate.batch_size
      - generate.n_free.dof${item}
      - robot.configurations.dof${item}
      - robot.near_margin_mm
      - robot.ik
      - robot.pose_convention
      - ik_solver.search_candidates
      - ik_solver.seed
      - ik_solver.search_evaluations
      - ik_solver.tol_mm
      - ik_solver.tol_deg
      - profile.name
      outs:
      - data/raw/dof${item}
      - reports/metrics/generate/dof${item}.json:
          cache: false
      - reports/figures/workspace_dof${item}.png:
          cache: false

  split:
    foreach: ${dofs}
    do:
      cmd: python pipelines/split.py --dof ${item}
      deps:
      - data/raw/dof${item}
      params:
      - split
      - profile.name
      outs:
      - data/splits/dof${item}
      - reports/metrics/split/dof${item}.json:
          cache: false
      - reports/figures/split_dof${item}.png:
          cache: false

  train:
    foreach: ${dofs}
    do:
      cmd: python pipelines/train.py --dof ${item}
      deps:
      - data/raw/dof${item}
      - data/splits/dof${item}
      params:
      - model
      - train
      - tuning.max_trials
      - tuning.max_grid_points
      - tuning.mlp_max_epochs
      - tuning.timeout_s
      - robot.pose_convention
      - profile.name
      outs:
      - models/dof${item}
      - reports/train/optima_dof${item}.csv:
          cache: false
      - reports/train/training_dof${item}.csv:
          cache: false

  evaluate:
    foreach: ${dofs}
    do:
      cmd: python pipelines/evaluate.py --dof ${item}
      deps:
      - data/raw/dof${item}
      - data/splits/dof${item}
      - models/dof${item}
      params:
      - evaluate
      - train.directions
      - train.seed
      - profile.name
      outs:
      - reports/results/dof${item}.csv:
          cache: false
      - reports/metrics/evaluate/dof${item}.json:
          cache: false

  robustness:
    foreach: ${dofs}
    do:
      cmd: python pipelines/robustness.py --dof ${item}
      deps:
      - data/raw/dof${item}
      - data/splits/dof${item}
      - models/dof${item}
      params:
      - robustness
      - train.directions
      - profile.name
      outs:
      - reports/robustness/dof${item}.csv:
          cache: false
      - reports/plots/robustness/dof${item}.csv:
          cache: false
      - reports/figures/robustness/dof${item}:
          cache: false

  domain:
    foreach: ${dofs}
    do:
      cmd: python pipelines/domain.py --dof ${item}
      deps:
      - data/raw/dof${item}
      - data/splits/dof${item}
      - models/dof${item}
      params:
      - domain
      - model
      - train
      - robot.pose_convention
      - profile.name
      outs:
      - reports/domain/dof${item}.csv:
          cache: false

  revalidate:
    foreach: ${dofs}
    do:
      cmd: python pipelines/revalidate.py --dof ${item}
      deps:
      - data/raw/dof${item}
      - data/splits/dof${item}
      - models/dof${item}
      params:
      - revalidate
      - profile.name
      outs:
      - reports/revalidate/dof${item}.csv:
          cache: false
      - reports/revalidate/crosscheck_dof${item}.csv:
          cache: false
      - reports/metrics/revalidate/dof${item}.json:
          cache: false

  plan:
    foreach: ${dofs}
    do:
      cmd: python pipelines/plan.py --dof ${item}
      deps:
      - data/raw/dof${item}
      - data/splits/dof${item}
      params:
      - planning
      - robot.ik
      - ik_solver
      - profile.name
      outs:
      - reports/plan/dof${item}.csv:
          cache: false
      - reports/metrics/plan/dof${item}.json:
          cache: false
      - reports/figures/plan_dof${item}.png:
          cache: false

  assess:   # every learned model judged by the image it would give (docs/imaging.md)
    foreach: ${dofs}
    do:
      cmd: python pipelines/assess.py --dof ${item}
      deps:
      - data/raw/dof${item}
      - data/splits/dof${item}
      - models/dof${item}
      params:
      - assess
      - train.directions
      - evaluate.threads
      - imaging
      - planning.views
      - robot.ik
      - robot.pose_convention
      - ik_solver
      - profile.name
      outs:
      - reports/assess/dof${item}.csv:
          cache: false
      - reports/assess/drr_dof${item}.csv:
          cache: false
      - reports/metrics/assess/dof${item}.json:
          cache: false
      - reports/figures/assess_dof${item}.png:
          cache: false

  interpret:
    foreach: ${interpret.dofs}
    do:
      cmd: python pipelines/interpret.py --dof ${item}
      deps:
      - data/raw/dof${item}
      - data/splits/dof${item}
      - models/dof${item}
      params:
      - dofs
      - interpret
      - train.seed
      - profile.name
      outs:
      - reports/interpret/dof${item}.csv:
          cache: false
      - reports/figures/interpret/dof${item}:
          cache: false

  results:
    cmd: python pipelines/results.py
    deps:
    - reports/results
    - reports/metrics/evaluate   # the logged models' URIs
    - reports/robustness
    - reports/domain
    - reports/revalidate
    - reports/train
    params:
    - dofs
    - profile.name
    outs:
    - reports/results.csv:
        cache: false
    - reports/metrics/results.json:
        cache: false
    - reports/tuning/optima.csv:
        cache: false
    - reports/tuning/training.csv:
        cache: false

  headline:
    cmd: python pipelines/headline.py
    deps:
    - data/raw/dof${headline.dof}
    - data/splits/dof${headline.dof}
    - models/dof${headline.dof}
    - data/raw/dof${headline.epoch_cap_dof}
    - data/splits/dof${headline.epoch_cap_dof}
    - models/dof${headline.epoch_cap_dof}
    params:
    - headline
    - dofs
    - model
    - train
    - robot.pose_convention
    - split.seed
    - split.fractions
    - split.n_strata
    - split.domain
    - tuning.timeout_s
    - tuning.max_trials
    - tuning.max_grid_points
    - tuning.mlp_max_epochs
    - evaluate.max_rows
    - profile.name
    outs:
    - reports/headline:
        cache: false
    - reports/figures/headline_gbm_trees_dof${headline.dof}.png:
        cache: false
    metrics:
    - reports/metrics/headline/dof${headline.dof}.json:
        cache: false

  explain:
    cmd: python pipelines/explain.py
    deps:
    - data/raw
    - data/splits
    - models/dof${explain.dof}
    - reports/results.csv
    params:
    - dofs
    - explain
    - model
    - train
    - evaluate.max_rows
    - generate.seed             # the lattice dataset: generated, labelled and split as the pipeline's
    - generate.batch_size
    - generate.n_free.dof${explain.dof}
    - robot.configurations.dof${explain.dof}
    - robot.near_margin_mm
    - robot.ik
    - ik_solver.search_candidates
    - ik_solver.seed
    - ik_solver.search_evaluations
    - ik_solver.tol_mm
    - ik_solver.tol_deg
    - split
    - robot.pose_convention
    - profile.name
    outs:
    - reports/explain:
        cache: false
    - reports/figures/explain_trees_dof${explain.dof}.png:
        cache: false
    metrics:
    - reports/metrics/explain.json:
        cache: false

  compare:
    cmd: python pipelines/compare.py
    deps:
    - reports/results.csv
    - reports/headline
    - reports/tuning/optima.csv
    - reports/tuning/training.csv   # the networks' trainable parameters and best epochs (claims)
    - reports/metrics/split/dof${headline.dof}.json
    - reports/explain
    - reports/interpret
    - reports/metrics/baseline
    - reports/metrics/generate
    - reports/metrics/assess
    - reports/metrics/plan          # the named-view tours (claims)
    - conf/profile/paper.yaml        # the paper's collision-free samples per DoF (Table 3)
    params:
    - headline.dof
    - model
    - dofs
    - interpret.dofs
    outs:
    - reports/results.md:
        cache: false
    - reports/figures/results_mae_dof.png:
        cache: false

  baseline:
    foreach: ${dofs}
    do:
      cmd: python pipelines/baseline.py --dof ${item}
      deps:
      - data/raw/dof${item}
      - data/splits/dof${item}
      - models/dof${item}
      - reports/results/dof${item}.csv
      - reports/metrics/results.json
      params:
      - baseline
      - ik_solver
      - robot.ik
      - train.seed
      - profile.name
      outs:
      - reports/baseline/dof${item}.csv:
          cache: false
      - reports/baseline/joints_dof${item}.csv:
          cache: false
      - reports/figures/baseline_dof${item}.png:
          cache: false
      - reports/metrics/baseline/dof${item}.json:
          cache: false

  report:
    cmd: python pipelines/report.py
    deps:
    - data/raw
    - data/splits
    - models
    - reports/results.csv
    - reports/metrics/results.json
    - reports/robustness
    - reports/revalidate
    - reports/interpret
    - reports/baseline
    - reports/domain
    - reports/metrics/plan
    - reports/assess
    params:
    - dofs
    - train.directions
    - train.seed
    - robustness.sigmas
    - robustness.repeats
    - robustness.max_rows
    - domain.max_train_rows
    - interpret.dofs
    - profile.name
    outs:
    - reports/report.md:
        cache: false
    - reports/figures/report:
        cache: false

metrics:
- reports/metrics/generate
- reports/metrics/split
- reports/metrics/evaluate
- reports/metrics/revalidate
- reports/metrics/baseline
- reports/metrics/plan
- reports/metrics/assess
- reports/metrics/headline
- reports/metrics/results.json

plots:
- reports/figures  # every PNG the stages write (rendered by `dvc plots show`)
- robustness_fk_dof9:  # test overall MAE against feature noise, one line per family
    template: linear
    x: sigma
    y:
      reports/plots/robustness/dof9.csv: fk_*   # fk_<family> for every family params.yaml trains
- robustness_ik_dof9:
    template: linear
    x: sigma
    y:
      reports/plots/robustness/dof9.csv: ik_*
