# The Hydra app of `python pipelines/sweep.py`: the pipeline's configuration (config.yaml) plus the
# DoF and direction of one job. Every job generates, splits, trains and evaluates that DoF in its
# own folder (build/sweeps/<time>/<job>) with the same code as `dvc repro`, logging to the
# project's MLflow store and Optuna storage. Example (docs/scaleout.md):
#   python pipelines/sweep.py -m dof=5,9 model=ridge direction=fk,ik profile=smoke
defaults:
  - config
  - _self_

dof: 9
direction: fk

hydra:
  job:
    chdir: true
  run:
    dir: build/sweeps/single/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: build/sweeps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  callbacks:
    shared_stores:
      _target_: carmkin.cli.sweep.SharedStoresCallback
    summary:
      _target_: carmkin.cli.sweep.SummaryCallback
