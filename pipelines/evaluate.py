"""DVC stage `evaluate`: metrics in physical units of every trained model of one DoF."""

from carmkin.cli import stage_main
from carmkin.stages import run_evaluate

if __name__ == "__main__":
    stage_main(__doc__, run_evaluate)
