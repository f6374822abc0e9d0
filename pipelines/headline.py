"""DVC stage `headline`: headline cells over more seeds, with carmkin's own encodings; the epoch cap."""

from carmkin.stages import headline
from carmkin.stages.runner import stage_main

if __name__ == "__main__":
    stage_main(__doc__, headline.configure, headline.run, per_dof=False)
