"""DVC stage `interpret`: FK joint importances (permutation, impurity) and drawings of the first trees."""

from carmkin.cli import stage_main
from carmkin.review import run_interpret

if __name__ == "__main__":
    stage_main(__doc__, run_interpret)
