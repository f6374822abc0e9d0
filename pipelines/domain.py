"""DVC stage `domain`: every family refit on the domain split, evaluated on held-in and withheld clusters."""

from carmkin.stages import domain
from carmkin.stages.runner import stage_main

if __name__ == "__main__":
    stage_main(__doc__, domain.configure, domain.run)
