"""Hydra sweeps over conf/: `python pipelines/sweep.py -m dof=5,9 model=ridge,knn direction=fk,ik
profile=smoke`.

Each job generates, splits, trains and evaluates one DoF and direction in build/sweeps/<time>/<job>
with the same code as `dvc repro`, logs to the project's MLflow store, and a summary table of
every job is printed at the end (also written to summary.csv in the sweep folder).
"""

from pathlib import Path

import hydra
from omegaconf import DictConfig

from carmkin.process import run_guarded

CONF_DIR = str(Path(__file__).resolve().parents[1] / "conf")


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="sweep")
def main(cfg: DictConfig) -> None:
    from hydra.utils import get_original_cwd

    from carmkin.cli.sweep import run_job

    run_guarded(lambda: run_job(cfg, Path(get_original_cwd())))


if __name__ == "__main__":
    main()
