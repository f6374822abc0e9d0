"""DVC stage `baseline`: ml, numeric and hybrid IK side by side; analytic against learned FK latency."""

from carmkin.cli import stage_main
from carmkin.review import run_baseline

if __name__ == "__main__":
    stage_main(__doc__, run_baseline)
