"""DVC stage `baseline`: ml, numeric and hybrid IK side by side; analytic against learned FK latency."""

from carmkin.stages import baseline
from carmkin.stages.runner import stage_main

if __name__ == "__main__":
    stage_main(__doc__, baseline.configure, baseline.run)
