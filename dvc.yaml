# GENERATED from pipelines/stages.yaml by `python pipelines/dvc_yaml.py` (make dvc.yaml): edit that file.
# Each stage's deps are its data, then every project file its command runs (tests/test_architecture.py).
stages:
  generate:
    foreach: ${dofs}
    do:
      cmd: python pipelines/generate.py --dof ${item}
      deps:
      - pipelines/generate.py
      - src/carmkin/__init__.py
      - src/carmkin/choices.py
      - src/carmkin/config.py
      - src/carmkin/data/__init__.py
      - src/carmkin/data/carm_table.shapes.yaml
      - src/carmkin/data/carm_table.urdf
      - src/carmkin/data/generation.py
      - src/carmkin/data/samples.py
      - src/carmkin/data/sampling.py
      - src/carmkin/errors.py
      - src/carmkin/files.py
      - src/carmkin/kinematics/__init__.py
      - src/carmkin/kinematics/analytic.py
      - src/carmkin/kinematics/collision.py
      - src/carmkin/kinematics/redundancy.py
      - src/carmkin/kinematics/robot.py
      - src/carmkin/kinematics/search.py
      - src/carmkin/learning/__init__.py
      - src/carmkin/learning/settings.py
      - src/carmkin/paths.py
      - src/carmkin/planning/__init__.py
      - src/carmkin/planning/settings.py
      - src/carmkin/planning/timing.py
      - src/carmkin/process.py
      - src/carmkin/provenance.py
      - src/carmkin/reporting/__init__.py
      - src/carmkin/reporting/plots.py
      - src/carmkin/settings.py
      - src/carmkin/stages/__init__.py
      - src/carmkin/stages/generate.py
      - src/carmkin/stages/runner.py
      - src/carmkin/tracking/__init__.py
      - src/carmkin/tracking/runs.py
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
      - pipelines/split.py
      - src/carmkin/__init__.py
      - src/carmkin/choices.py
      - src/carmkin/config.py
      - src/carmkin/data/__init__.py
      - src/carmkin/data/samples.py
      - src/carmkin/data/splits.py
      - src/carmkin/errors.py
      - src/carmkin/files.py
      - src/carmkin/learning/__init__.py
      - src/carmkin/learning/settings.py
      - src/carmkin/paths.py
      - src/carmkin/planning/__init__.py
      - src/carmkin/planning/settings.py
      - src/carmkin/planning/timing.py
      - src/carmkin/process.py
      - src/carmkin/provenance.py
      - src/carmkin/reporting/__init__.py
      - src/carmkin/reporting/plots.py
      - src/carmkin/settings.py
      - src/carmkin/stages/__init__.py
      - src/carmkin/stages/runner.py
      - src/carmkin/stages/split.py
      - src/carmkin/tracking/__init__.py
      - src/carmkin/tracking/runs.py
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
      - pipelines/train.py
      - src/carmkin/__init__.py
      - src/carmkin/choices.py
      - src/carmkin/config.py
      - src/carmkin/data/__init__.py
      - src/carmkin/data/carm_table.shapes.yaml
      - src/carmkin/data/carm_table.urdf
      - src/carmkin/data/samples.py
      - src/carmkin/errors.py
      - src/carmkin/files.py
      - src/carmkin/kinematics/__init__.py
      - src/carmkin/kinematics/robot.py
      - src/carmkin/learning/__init__.py
      - src/carmkin/learning/encoding.py
      - src/carmkin/learning/families.py
      - src/carmkin/learning/mlp.py
      - src/carmkin/learning/models.py
      - src/carmkin/learning/refit.py
      - src/carmkin/learning/settings.py
      - src/carmkin/learning/tuning.py
      - src/carmkin/paths.py
      - src/carmkin/planning/__init__.py
      - src/carmkin/planning/settings.py
      - src/carmkin/planning/timing.py
      - src/carmkin/process.py
      - src/carmkin/provenance.py
      - src/carmkin/settings.py
      - src/carmkin/stages/__init__.py
      - src/carmkin/stages/runner.py
      - src/carmkin/stages/train.py
      - src/carmkin/tracking/__init__.py
      - src/carmkin/tracking/runs.py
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
      - pipelines/evaluate.py
      - src/carmkin/__init__.py
      - src/carmkin/choices.py
      - src/carmkin/config.py
      - src/carmkin/data/__init__.py
      - src/carmkin/data/carm_table.shapes.yaml
      - src/carmkin/data/carm_table.urdf
      - src/carmkin/data/samples.py
      - src/carmkin/data/splits.py
      - src/carmkin/errors.py
      - src/carmkin/files.py
      - src/carmkin/kinematics/__init__.py
      - src/carmkin/kinematics/robot.py
      - src/carmkin/learning/__init__.py
      - src/carmkin/learning/encoding.py
      - src/carmkin/learning/metrics.py
      - src/carmkin/learning/models.py
      - src/carmkin/learning/settings.py
      - src/carmkin/paths.py
      - src/carmkin/planning/__init__.py
      - src/carmkin/planning/settings.py
      - src/carmkin/planning/timing.py
      - src/carmkin/process.py
      - src/carmkin/provenance.py
      - src/carmkin/settings.py
      - src/carmkin/stages/__init__.py
      - src/carmkin/stages/evaluate.py
      - src/carmkin/stages/runner.py
      - src/carmkin/tracking/__init__.py
      - src/carmkin/tracking/pyfunc.py
      - src/carmkin/tracking/runs.py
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
      - pipelines/robustness.py
      - src/carmkin/__init__.py
      - src/carmkin/choices.py
      - src/carmkin/config.py
      - src/carmkin/data/__init__.py
      - src/carmkin/data/carm_table.shapes.yaml
      - src/carmkin/data/carm_table.urdf
      - src/carmkin/data/samples.py
      - src/carmkin/errors.py
      - src/carmkin/files.py
      - src/carmkin/kinematics/__init__.py
      - src/carmkin/kinematics/robot.py
      - src/carmkin/learning/__init__.py
      - src/carmkin/learning/encoding.py
      - src/carmkin/learning/metrics.py
      - src/carmkin/learning/models.py
      - src/carmkin/learning/settings.py
      - src/carmkin/paths.py
      - src/carmkin/planning/__init__.py
      - src/carmkin/planning/settings.py
      - src/carmkin/planning/timing.py
      - src/carmkin/process.py
      - src/carmkin/provenance.py
      - src/carmkin/reporting/__init__.py
      - src/carmkin/reporting/plots.py
      - src/carmkin/settings.py
      - src/carmkin/stages/__init__.py
      - src/carmkin/stages/robustness.py
      - src/carmkin/stages/runner.py
      - src/carmkin/tracking/__init__.py
      - src/carmkin/tracking/runs.py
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
      - pipelines/domain.py
      - src/carmkin/__init__.py
      - src/carmkin/choices.py
      - src/carmkin/config.py
      - src/carmkin/data/__init__.py
      - src/carmkin/data/carm_table.shapes.yaml
      - src/carmkin/data/carm_table.urdf
      - src/carmkin/data/samples.py
      - src/carmkin/errors.py
      - src/carmkin/files.py
      - src/carmkin/kinematics/__init__.py
      - src/carmkin/kinematics/robot.py
      - src/carmkin/learning/__init__.py
      - src/carmkin/learning/encoding.py
      - src/carmkin/learning/families.py
      - src/carmkin/learning/metrics.py
      - src/carmkin/learning/mlp.py
      - src/carmkin/learning/models.py
      - src/carmkin/learning/refit.py
      - src/carmkin/learning/settings.py
      - src/carmkin/paths.py
      - src/carmkin/planning/__init__.py
      - src/carmkin/planning/settings.py
      - src/carmkin/planning/timing.py
      - src/carmkin/process.py
      - src/carmkin/provenance.py
      - src/carmkin/settings.py
      - src/carmkin/stages/__init__.py
      - src/carmkin/stages/domain.py
      - src/carmkin/stages/runner.py
      - src/carmkin/tracking/__init__.py
      - src/carmkin/tracking/runs.py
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
      - pipelines/revalidate.py
      - src/carmkin/__init__.py
      - src/carmkin/choices.py
      - src/carmkin/config.py
      - src/carmkin/crosscheck/__init__.py
      - src/carmkin/crosscheck/fcl_engine.py
      - src/carmkin/data/__init__.py
      - src/carmkin/data/carm_table.shapes.yaml
      - src/carmkin/data/carm_table.urdf
      - src/carmkin/data/samples.py
      - src/carmkin/errors.py
      - src/carmkin/files.py
      - src/carmkin/kinematics/__init__.py
      - src/carmkin/kinematics/collision.py
      - src/carmkin/kinematics/robot.py
      - src/carmkin/learning/__init__.py
      - src/carmkin/learning/encoding.py
      - src/carmkin/learning/metrics.py
      - src/carmkin/learning/models.py
      - src/carmkin/learning/settings.py
      - src/carmkin/paths.py
      - src/carmkin/planning/__init__.py
      - src/carmkin/planning/settings.py
      - src/carmkin/planning/timing.py
      - src/carmkin/process.py
      - src/carmkin/provenance.py
      - src/carmkin/settings.py
      - src/carmkin/stages/__init__.py
      - src/carmkin/stages/revalidate.py
      - src/carmkin/stages/runner.py
      - src/carmkin/tracking/__init__.py
      - src/carmkin/tracking/runs.py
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
      - pipelines/plan.py
      - src/carmkin/__init__.py
      - src/carmkin/choices.py
      - src/carmkin/config.py
      - src/carmkin/data/__init__.py
      - src/carmkin/data/carm_table.shapes.yaml
      - src/carmkin/data/carm_table.urdf
      - src/carmkin/data/samples.py
      - src/carmkin/errors.py
      - src/carmkin/files.py
      - src/carmkin/kinematics/__init__.py
      - src/carmkin/kinematics/analytic.py
      - src/carmkin/kinematics/collision.py
      - src/carmkin/kinematics/ik.py
      - src/carmkin/kinematics/redundancy.py
      - src/carmkin/kinematics/robot.py
      - src/carmkin/kinematics/search.py
      - src/carmkin/learning/__init__.py
      - src/carmkin/learning/settings.py
      - src/carmkin/paths.py
      - src/carmkin/planning/__init__.py
      - src/carmkin/planning/motion.py
      - src/carmkin/planning/planner.py
      - src/carmkin/planning/settings.py
      - src/carmkin/planning/timing.py
      - src/carmkin/planning/trajectory.py
      - src/carmkin/planning/views.py
      - src/carmkin/process.py
      - src/carmkin/provenance.py
      - src/carmkin/reporting/__init__.py
      - src/carmkin/reporting/plots.py
      - src/carmkin/settings.py
      - src/carmkin/stages/__init__.py
      - src/carmkin/stages/plan.py
      - src/carmkin/stages/runner.py
      - src/carmkin/tracking/__init__.py
      - src/carmkin/tracking/runs.py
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
  assess:
    foreach: ${dofs}
    do:
      cmd: python pipelines/assess.py --dof ${item}
      deps:
      - data/raw/dof${item}
      - data/splits/dof${item}
      - models/dof${item}
      - pipelines/assess.py
      - src/carmkin/__init__.py
      - src/carmkin/choices.py
      - src/carmkin/config.py
      - src/carmkin/data/__init__.py
      - src/carmkin/data/carm_table.shapes.yaml
      - src/carmkin/data/carm_table.urdf
      - src/carmkin/data/samples.py
      - src/carmkin/errors.py
      - src/carmkin/files.py
      - src/carmkin/imaging/__init__.py
      - src/carmkin/imaging/drr.py
      - src/carmkin/imaging/geometry.py
      - src/carmkin/imaging/patient.py
      - src/carmkin/imaging/settings.py
      - src/carmkin/imaging/volume.py
      - src/carmkin/kinematics/__init__.py
      - src/carmkin/kinematics/analytic.py
      - src/carmkin/kinematics/collision.py
      - src/carmkin/kinematics/ik.py
      - src/carmkin/kinematics/redundancy.py
      - src/carmkin/kinematics/robot.py
      - src/carmkin/kinematics/search.py
      - src/carmkin/learning/__init__.py
      - src/carmkin/learning/encoding.py
      - src/carmkin/learning/models.py
      - src/carmkin/learning/settings.py
      - src/carmkin/paths.py
      - src/carmkin/planning/__init__.py
      - src/carmkin/planning/settings.py
      - src/carmkin/planning/timing.py
      - src/carmkin/process.py
      - src/carmkin/provenance.py
      - src/carmkin/reporting/__init__.py
      - src/carmkin/reporting/radiograph.py
      - src/carmkin/settings.py
      - src/carmkin/stages/__init__.py
      - src/carmkin/stages/assess.py
      - src/carmkin/stages/runner.py
      - src/carmkin/tracking/__init__.py
      - src/carmkin/tracking/runs.py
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
      - pipelines/interpret.py
      - src/carmkin/__init__.py
      - src/carmkin/choices.py
      - src/carmkin/config.py
      - src/carmkin/data/__init__.py
      - src/carmkin/data/carm_table.shapes.yaml
      - src/carmkin/data/carm_table.urdf
      - src/carmkin/data/samples.py
      - src/carmkin/errors.py
      - src/carmkin/files.py
      - src/carmkin/kinematics/__init__.py
      - src/carmkin/kinematics/robot.py
      - src/carmkin/learning/__init__.py
      - src/carmkin/learning/encoding.py
      - src/carmkin/learning/importance.py
      - src/carmkin/learning/metrics.py
      - src/carmkin/learning/models.py
      - src/carmkin/learning/settings.py
      - src/carmkin/paths.py
      - src/carmkin/planning/__init__.py
      - src/carmkin/planning/settings.py
      - src/carmkin/planning/timing.py
      - src/carmkin/process.py
      - src/carmkin/provenance.py
      - src/carmkin/reporting/__init__.py
      - src/carmkin/reporting/plots.py
      - src/carmkin/settings.py
      - src/carmkin/stages/__init__.py
      - src/carmkin/stages/interpret.py
      - src/carmkin/stages/runner.py
      - src/carmkin/tracking/__init__.py
      - src/carmkin/tracking/runs.py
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
    - reports/metrics/evaluate
    - reports/robustness
    - reports/domain
    - reports/revalidate
    - reports/train
    - pipelines/results.py
    - src/carmkin/__init__.py
    - src/carmkin/choices.py
    - src/carmkin/config.py
    - src/carmkin/errors.py
    - src/carmkin/files.py
    - src/carmkin/learning/__init__.py
    - src/carmkin/learning/settings.py
    - src/carmkin/paths.py
    - src/carmkin/planning/__init__.py
    - src/carmkin/planning/settings.py
    - src/carmkin/planning/timing.py
    - src/carmkin/process.py
    - src/carmkin/provenance.py
    - src/carmkin/settings.py
    - src/carmkin/stages/__init__.py
    - src/carmkin/stages/results.py
    - src/carmkin/stages/runner.py
    - src/carmkin/tracking/__init__.py
    - src/carmkin/tracking/runs.py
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
    - pipelines/headline.py
    - src/carmkin/__init__.py
    - src/carmkin/choices.py
    - src/carmkin/config.py
    - src/carmkin/data/__init__.py
    - src/carmkin/data/carm_table.shapes.yaml
    - src/carmkin/data/carm_table.urdf
    - src/carmkin/data/samples.py
    - src/carmkin/data/splits.py
    - src/carmkin/errors.py
    - src/carmkin/files.py
    - src/carmkin/kinematics/__init__.py
    - src/carmkin/kinematics/robot.py
    - src/carmkin/learning/__init__.py
    - src/carmkin/learning/encoding.py
    - src/carmkin/learning/families.py
    - src/carmkin/learning/metrics.py
    - src/carmkin/learning/mlp.py
    - src/carmkin/learning/models.py
    - src/carmkin/learning/refit.py
    - src/carmkin/learning/settings.py
    - src/carmkin/paths.py
    - src/carmkin/planning/__init__.py
    - src/carmkin/planning/settings.py
    - src/carmkin/planning/timing.py
    - src/carmkin/process.py
    - src/carmkin/provenance.py
    - src/carmkin/reporting/__init__.py
    - src/carmkin/reporting/plots.py
    - src/carmkin/settings.py
    - src/carmkin/stages/__init__.py
    - src/carmkin/stages/headline.py
    - src/carmkin/stages/runner.py
    - src/carmkin/tracking/__init__.py
    - src/carmkin/tracking/runs.py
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
    - pipelines/explain.py
    - src/carmkin/__init__.py
    - src/carmkin/choices.py
    - src/carmkin/config.py
    - src/carmkin/data/__init__.py
    - src/carmkin/data/carm_table.shapes.yaml
    - src/carmkin/data/carm_table.urdf
    - src/carmkin/data/generation.py
    - src/carmkin/data/samples.py
    - src/carmkin/data/sampling.py
    - src/carmkin/data/splits.py
    - src/carmkin/errors.py
    - src/carmkin/explain/__init__.py
    - src/carmkin/explain/boosters.py
    - src/carmkin/explain/datasets.py
    - src/carmkin/explain/inputs.py
    - src/carmkin/explain/pca.py
    - src/carmkin/explain/repeats.py
    - src/carmkin/explain/trees.py
    - src/carmkin/explain/units.py
    - src/carmkin/files.py
    - src/carmkin/kinematics/__init__.py
    - src/carmkin/kinematics/analytic.py
    - src/carmkin/kinematics/collision.py
    - src/carmkin/kinematics/redundancy.py
    - src/carmkin/kinematics/robot.py
    - src/carmkin/kinematics/search.py
    - src/carmkin/learning/__init__.py
    - src/carmkin/learning/boosters.py
    - src/carmkin/learning/encoding.py
    - src/carmkin/learning/families.py
    - src/carmkin/learning/mlp.py
    - src/carmkin/learning/models.py
    - src/carmkin/learning/refit.py
    - src/carmkin/learning/settings.py
    - src/carmkin/paths.py
    - src/carmkin/planning/__init__.py
    - src/carmkin/planning/settings.py
    - src/carmkin/planning/timing.py
    - src/carmkin/process.py
    - src/carmkin/provenance.py
    - src/carmkin/reporting/__init__.py
    - src/carmkin/reporting/paper.py
    - src/carmkin/reporting/plots.py
    - src/carmkin/settings.py
    - src/carmkin/stages/__init__.py
    - src/carmkin/stages/explain.py
    - src/carmkin/stages/runner.py
    - src/carmkin/tracking/__init__.py
    - src/carmkin/tracking/runs.py
    params:
    - dofs
    - explain
    - model
    - train
    - evaluate.max_rows
    - generate.seed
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
    - reports/tuning/training.csv
    - reports/metrics/split/dof${headline.dof}.json
    - reports/explain
    - reports/interpret
    - reports/metrics/baseline
    - reports/metrics/generate
    - reports/metrics/assess
    - reports/metrics/plan
    - conf/profile/paper.yaml
    - pipelines/compare.py
    - src/carmkin/__init__.py
    - src/carmkin/choices.py
    - src/carmkin/config.py
    - src/carmkin/errors.py
    - src/carmkin/files.py
    - src/carmkin/learning/__init__.py
    - src/carmkin/learning/settings.py
    - src/carmkin/paths.py
    - src/carmkin/planning/__init__.py
    - src/carmkin/planning/settings.py
    - src/carmkin/planning/timing.py
    - src/carmkin/process.py
    - src/carmkin/provenance.py
    - src/carmkin/reporting/__init__.py
    - src/carmkin/reporting/claims.py
    - src/carmkin/reporting/claims_accuracy.py
    - src/carmkin/reporting/claims_safety.py
    - src/carmkin/reporting/comparison.py
    - src/carmkin/reporting/deviations.py
    - src/carmkin/reporting/evidence.py
    - src/carmkin/reporting/headline.py
    - src/carmkin/reporting/hypotheses.py
    - src/carmkin/reporting/markdown.py
    - src/carmkin/reporting/paper.py
    - src/carmkin/reporting/plots.py
    - src/carmkin/settings.py
    - src/carmkin/stages/__init__.py
    - src/carmkin/stages/compare.py
    - src/carmkin/stages/runner.py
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
      - pipelines/baseline.py
      - src/carmkin/__init__.py
      - src/carmkin/choices.py
      - src/carmkin/config.py
      - src/carmkin/data/__init__.py
      - src/carmkin/data/carm_table.shapes.yaml
      - src/carmkin/data/carm_table.urdf
      - src/carmkin/data/samples.py
      - src/carmkin/errors.py
      - src/carmkin/files.py
      - src/carmkin/kinematics/__init__.py
      - src/carmkin/kinematics/analytic.py
      - src/carmkin/kinematics/collision.py
      - src/carmkin/kinematics/ik.py
      - src/carmkin/kinematics/redundancy.py
      - src/carmkin/kinematics/robot.py
      - src/carmkin/kinematics/search.py
      - src/carmkin/learning/__init__.py
      - src/carmkin/learning/encoding.py
      - src/carmkin/learning/models.py
      - src/carmkin/learning/settings.py
      - src/carmkin/paths.py
      - src/carmkin/planning/__init__.py
      - src/carmkin/planning/settings.py
      - src/carmkin/planning/timing.py
      - src/carmkin/process.py
      - src/carmkin/provenance.py
      - src/carmkin/reporting/__init__.py
      - src/carmkin/reporting/plots.py
      - src/carmkin/settings.py
      - src/carmkin/stages/__init__.py
      - src/carmkin/stages/baseline.py
      - src/carmkin/stages/runner.py
      - src/carmkin/tracking/__init__.py
      - src/carmkin/tracking/runs.py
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
    - pipelines/report.py
    - src/carmkin/__init__.py
    - src/carmkin/choices.py
    - src/carmkin/config.py
    - src/carmkin/data/__init__.py
    - src/carmkin/data/carm_table.shapes.yaml
    - src/carmkin/data/carm_table.urdf
    - src/carmkin/data/samples.py
    - src/carmkin/errors.py
    - src/carmkin/files.py
    - src/carmkin/kinematics/__init__.py
    - src/carmkin/kinematics/robot.py
    - src/carmkin/learning/__init__.py
    - src/carmkin/learning/encoding.py
    - src/carmkin/learning/models.py
    - src/carmkin/learning/settings.py
    - src/carmkin/paths.py
    - src/carmkin/planning/__init__.py
    - src/carmkin/planning/settings.py
    - src/carmkin/planning/timing.py
    - src/carmkin/process.py
    - src/carmkin/provenance.py
    - src/carmkin/reporting/__init__.py
    - src/carmkin/reporting/claims.py
    - src/carmkin/reporting/claims_accuracy.py
    - src/carmkin/reporting/claims_safety.py
    - src/carmkin/reporting/comparison.py
    - src/carmkin/reporting/deviations.py
    - src/carmkin/reporting/evidence.py
    - src/carmkin/reporting/headline.py
    - src/carmkin/reporting/hypotheses.py
    - src/carmkin/reporting/markdown.py
    - src/carmkin/reporting/paper.py
    - src/carmkin/reporting/plots.py
    - src/carmkin/reporting/study.py
    - src/carmkin/settings.py
    - src/carmkin/stages/__init__.py
    - src/carmkin/stages/report.py
    - src/carmkin/stages/runner.py
    - src/carmkin/tracking/__init__.py
    - src/carmkin/tracking/runs.py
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
- reports/figures
- robustness_fk_dof9:
    template: linear
    x: sigma
    y:
      reports/plots/robustness/dof9.csv:
      - fk_ridge
      - fk_knn
      - fk_rf
      - fk_gbm
      - fk_mlp_small
      - fk_mlp
      - fk_mlp_pca
      - fk_mlp_small_multi
      - fk_mlp_multi
      - fk_mlp_pca_multi
- robustness_ik_dof9:
    template: linear
    x: sigma
    y:
      reports/plots/robustness/dof9.csv:
      - ik_ridge
      - ik_knn
      - ik_rf
      - ik_gbm
      - ik_mlp_small
      - ik_mlp
      - ik_mlp_pca
      - ik_mlp_small_multi
      - ik_mlp_multi
      - ik_mlp_pca_multi
