"""DVC stage `revalidate`: predicted IK configurations checked with python-fcl and numpy FK, and a cross-check."""

from carmkin.cli import stage_main
from carmkin.review import run_revalidate

if __name__ == "__main__":
    stage_main(__doc__, run_revalidate)
