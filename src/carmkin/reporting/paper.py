"""The headline numbers of Jaheen et al. 2026 (Front. Robot. AI 12:1691576), restated as data.

Each cell: the paper's reported range over a group of components, for one DoF, direction,
family, metric and split (test). Units: mm for translations and prismatic joints, degrees
for angles. Source: the paper's sections 4.1-4.4 and its Figures 7-30.
"""

from __future__ import annotations

from dataclasses import dataclass

TRANSLATIONS = ("tx", "ty", "tz")
ROTATIONS = ("rx", "ry", "rz")
REVOLUTE_9DOF = ("CW", "CT", "CO")
PRISMATIC_9DOF = ("CL", "CV", "CH", "TV", "TL", "TT")


@dataclass(frozen=True)
class PaperCell:
    dof: int
    direction: str
    family: str
    components: tuple[str, ...]
    metric: str
    low: float
    high: float
    unit: str
    what: str

    def row_start(self) -> tuple[str, str]:
        """(the row's first cells up to the paper's value with its unit, `` unit`` for carmkin's)."""
        paper = f"{self.low:g}" if self.low == self.high else f"{self.low:g} - {self.high:g}"
        unit = f" {self.unit}" if self.unit else ""
        return f"| {self.dof}-DoF {self.what} | {self.metric.upper()} | {paper}{unit} |", unit


PAPER_CELLS = (
    PaperCell(9, "fk", "gbm", TRANSLATIONS, "mae", 0.0, 0.07, "mm", "FK, GBM, translations"),
    PaperCell(9, "fk", "gbm", ROTATIONS, "mae", 0.0, 0.0, "deg", "FK, GBM, Euler angles"),
    PaperCell(9, "fk", "gbm", TRANSLATIONS + ROTATIONS, "r2", 1.0, 1.0, "", "FK, GBM, R2"),
    PaperCell(9, "fk", "mlp_pca", TRANSLATIONS, "mae", 0.19, 0.52, "mm", "FK, MLP + PCA, translations"),
    PaperCell(9, "fk", "mlp_pca", ROTATIONS, "mae", 0.0, 0.07, "deg", "FK, MLP + PCA, Euler angles"),
    PaperCell(9, "fk", "mlp_pca", ROTATIONS, "r2", 0.23, 0.37, "", "FK, MLP + PCA, rotation R2"),
    PaperCell(9, "fk", "mlp", TRANSLATIONS, "mae", 10.0, 83.0, "mm", "FK, MLP without PCA, translations"),
    PaperCell(9, "fk", "mlp", ROTATIONS, "mae", 1.4, 22.8, "deg", "FK, MLP without PCA, Euler angles"),
    PaperCell(9, "ik", "gbm", REVOLUTE_9DOF, "mae", 0.0, 0.0, "deg", "IK, GBM, revolute joints"),
    PaperCell(9, "ik", "gbm", PRISMATIC_9DOF, "mae", 2.63, 4.67, "mm", "IK, GBM, prismatic joints"),
    PaperCell(9, "ik", "gbm", PRISMATIC_9DOF, "rmse", 3.44, 6.18, "mm", "IK, GBM, prismatic joints RMSE"),
    PaperCell(9, "ik", "gbm", REVOLUTE_9DOF + PRISMATIC_9DOF, "r2", 0.61, 0.88, "", "IK, GBM, R2"),
)
