"""DVC stage `explain`: the headline gap's hypotheses, measured (units, implied SDs, PCA, trees)."""

from carmkin.stages import explain
from carmkin.stages.runner import stage_main

if __name__ == "__main__":
    stage_main(__doc__, explain.configure, explain.run, per_dof=False)
