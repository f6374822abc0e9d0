"""DVC stage `train`: Optuna-tuned models of every family, per direction and component, for one DoF."""

from carmkin.stages import train
from carmkin.stages.runner import stage_main

if __name__ == "__main__":
    stage_main(__doc__, train.configure, train.run)
