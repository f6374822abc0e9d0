# What a family file (conf/model/NAME.yaml) may leave out; it starts with
# `defaults: [/family/base@_here_, _self_]`. The keys (docs/pipeline.md, "Model families"):
#   label      what reports call it
#   estimator  {_target_: a callable's dotted path, other keyword arguments}: Hydra's instantiate calls it with
#              the hyperparameters, n_outputs and seed (carmkin.learning.families)
network: false      # a torch network: CV folds pruned, refit in ensembles ...
epoch_cap: true     # ... its refit's epochs capped by tuning.mlp_max_epochs.refit (false: its own max_epochs)
outputs: per_component   # one estimator per pose component or joint | multi: one for all of them (nothing tuned)
staged: null        # a tree-count hyperparameter whose values one fit evaluates (first k trees), or null
n_trials: 10        # the trial budget of a tpe search (tuning.max_trials caps it; a grid is its own budget)
sampler: tpe        # tpe: seeded TPE for n_trials trials | grid: every point of a discrete space once
fixed: {}           # hyperparameters held fixed ...
sources: {}         # ... each with where it comes from: "paper: <where it says so>" or "carmkin: <why>"
search: {}          # the others: {type: float | int | categorical, low, high, log, step, choices}
paper: {}           # named entries of what the paper reports: {values | search, source, directions, dofs, components}
