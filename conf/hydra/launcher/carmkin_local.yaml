# @package hydra.launcher
# Every job of a sweep as its own local process, all at once, through submitit (Hydra's
# hydra-submitit-launcher): `python pipelines/sweep.py -m hydra/launcher=carmkin_local ...`.
# Parallel jobs must share a server-backed Optuna storage and MLflow tracking server (one SQLite
# file races when several processes create it): docs/scaleout.md.
defaults:
  - submitit_local
timeout_min: 240        # a job still running after this is killed
cpus_per_task: 1
submitit_folder: ${hydra.sweep.dir}/.submitit/%j   # each job's stdout, stderr and pickled result
