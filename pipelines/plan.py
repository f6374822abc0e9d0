"""DVC stage `plan`: collision-free motion between test configurations and through a tour of the named
views."""

from carmkin.stages import plan
from carmkin.stages.runner import stage_main

if __name__ == "__main__":
    stage_main(__doc__, plan.configure, plan.run)
