"""DVC stage `results`: reports/results.csv over all DoFs, and the best model per DoF and direction
registered."""

from carmkin.stages import results
from carmkin.stages.runner import stage_main

if __name__ == "__main__":
    stage_main(__doc__, results.configure, results.run, per_dof=False)
