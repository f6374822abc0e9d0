"""The explain stage's analyses: each module answers one question about the gap between the paper's headline
cells and carmkin's (``units``, ``pca``, ``trees``, ``lattice``, ``boosters``), from the settings in
:mod:`carmkin.explain.inputs`; :mod:`carmkin.stages.explain` runs them and writes what they found."""
