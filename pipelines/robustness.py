"""DVC stage `robustness`: every model's test metrics with Gaussian noise on the standardized features."""

from carmkin.cli import stage_main
from carmkin.review import run_robustness

if __name__ == "__main__":
    stage_main(__doc__, run_robustness)
