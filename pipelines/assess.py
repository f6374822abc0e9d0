"""DVC stage `assess`: every learned model judged by the image it would give (landmark reprojection through
the projection matrices, DRRs of views aimed at the example patient's structures)."""

from carmkin.stages import assess
from carmkin.stages.runner import stage_main

if __name__ == "__main__":
    stage_main(__doc__, assess.configure, assess.run)
