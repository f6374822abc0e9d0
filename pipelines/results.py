"""DVC stage `results`: reports/results.csv over all DoFs, and the best model per DoF and direction registered."""

from carmkin.cli import stage_main
from carmkin.stages import run_results

if __name__ == "__main__":
    stage_main(__doc__, run_results, per_dof=False)
