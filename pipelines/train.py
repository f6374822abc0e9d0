"""DVC stage `train`: Optuna-tuned models of every family, per direction and component, for one DoF."""

from carmkin.cli import stage_main
from carmkin.training import run_train

if __name__ == "__main__":
    stage_main(__doc__, run_train)
