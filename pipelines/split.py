"""DVC stage `split`: stratified train/val/test and domain-level split of one DoF's free samples."""

from carmkin.stages import split
from carmkin.stages.runner import stage_main

if __name__ == "__main__":
    stage_main(__doc__, split.configure, split.run)
