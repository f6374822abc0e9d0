"""DVC stage `split`: stratified train/val/test and domain-level split of one DoF's free samples."""

from carmkin.cli import stage_main
from carmkin.stages import run_split

if __name__ == "__main__":
    stage_main(__doc__, run_split)
