"""DVC stage `compare`: reports/results.md, the paper's numbers beside carmkin's."""

from carmkin.cli import stage_main
from carmkin.report import run_compare

if __name__ == "__main__":
    stage_main(__doc__, run_compare, per_dof=False)
