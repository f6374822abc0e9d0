"""DVC stage `evaluate`: metrics in physical units of every trained model of one DoF."""

from carmkin.stages import evaluate
from carmkin.stages.runner import stage_main

if __name__ == "__main__":
    stage_main(__doc__, evaluate.configure, evaluate.run)
