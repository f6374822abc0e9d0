"""DVC stage `revalidate`: predicted IK configurations checked with python-fcl and numpy FK, and a
cross-check."""

from carmkin.stages import revalidate
from carmkin.stages.runner import stage_main

if __name__ == "__main__":
    stage_main(__doc__, revalidate.configure, revalidate.run)
