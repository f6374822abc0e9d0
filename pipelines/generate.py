"""DVC stage `generate`: collision-annotated samples with poses and IK labels for one DoF."""

from carmkin.stages import generate
from carmkin.stages.runner import stage_main

if __name__ == "__main__":
    stage_main(__doc__, generate.configure, generate.run)
