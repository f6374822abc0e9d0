# @package hydra.launcher
# Every job of a sweep as one task of a SLURM job array, through submitit (Hydra's
# hydra-submitit-launcher). Override what your cluster needs on the command line, e.g.
#   python pipelines/sweep.py -m hydra/launcher=carmkin_slurm hydra.launcher.partition=cpu \
#     hydra.launcher.timeout_min=600 hydra.launcher.array_parallelism=16 dof=5,6,7,8,9 ...
# Jobs share the Optuna storage and MLflow server given on the command line (docs/scaleout.md).
defaults:
  - submitit_slurm
partition: null         # the cluster's default partition
cpus_per_task: 2        # train uses two (rf and gbm n_jobs; train.network_workers processes)
mem_gb: 8
timeout_min: 240        # per job; 9-DoF jobs of the paper profile need the most
array_parallelism: 16   # jobs of the array running at once
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
