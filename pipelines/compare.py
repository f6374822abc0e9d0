"""DVC stage `compare`: reports/results.md, the paper's numbers beside carmkin's."""

from carmkin.stages import compare
from carmkin.stages.runner import stage_main

if __name__ == "__main__":
    stage_main(__doc__, compare.configure, compare.run, per_dof=False)
