"""DVC stage `interpret`: FK joint importances (permutation, impurity) and drawings of the first trees."""

from carmkin.stages import interpret
from carmkin.stages.runner import stage_main

if __name__ == "__main__":
    stage_main(__doc__, interpret.configure, interpret.run)
