"""DVC stage `report`: reports/report.md with every table and figure of the study."""

from carmkin.cli import stage_main
from carmkin.report import run_report

if __name__ == "__main__":
    stage_main(__doc__, run_report, per_dof=False)
