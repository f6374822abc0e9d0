"""DVC stage `report`: reports/report.md with every table and figure of the study."""

from carmkin.stages import report
from carmkin.stages.runner import stage_main

if __name__ == "__main__":
    stage_main(__doc__, report.configure, report.run, per_dof=False)
