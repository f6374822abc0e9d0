"""What every analysis of the explain stage reads: its settings, those of the training and generation they
refit and redraw with, and the families."""

from __future__ import annotations

from dataclasses import dataclass

from carmkin import settings
from carmkin.learning import settings as learning


@dataclass(frozen=True)
class ExplainStage:
    tracking: settings.TrackingSettings
    explain: learning.ExplainSettings
    train: learning.TrainSettings
    family: learning.FamilySettings
    dofs: tuple[int, ...]
    max_rows: int  # of the evaluate stage's subsample of each split
    generation: settings.GenerationSettings  # of explain.dof: the lattice dataset's, but for its sampling
    split: settings.SplitSettings
    families: dict[str, learning.FamilySettings]
