"""DVC stage `generate`: collision-annotated samples with poses and IK labels for one DoF."""

from carmkin.cli import stage_main
from carmkin.stages import run_generate

if __name__ == "__main__":
    stage_main(__doc__, run_generate)
