"""DVC stage `robustness`: every model's test metrics with Gaussian noise on the standardized features."""

from carmkin.stages import robustness
from carmkin.stages.runner import stage_main

if __name__ == "__main__":
    stage_main(__doc__, robustness.configure, robustness.run)
