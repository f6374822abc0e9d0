"""DVC stage `domain`: every family refit on the domain split, evaluated on held-in and withheld clusters."""

from carmkin.cli import stage_main
from carmkin.review import run_domain

if __name__ == "__main__":
    stage_main(__doc__, run_domain)
