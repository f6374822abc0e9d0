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
    PaperCell(9, "fk", "mlp_pca", TRANSLATIONS, "r2", 0.92, 0.99, "", "FK, MLP + PCA, translation R2"),
    PaperCell(9, "fk", "mlp", TRANSLATIONS, "mae", 10.0, 83.0, "mm", "FK, MLP without PCA, translations"),
    PaperCell(9, "fk", "mlp", ROTATIONS, "mae", 1.4, 22.8, "deg", "FK, MLP without PCA, Euler angles"),
    PaperCell(9, "ik", "gbm", REVOLUTE_9DOF, "mae", 0.0, 0.0, "deg", "IK, GBM, revolute joints"),
    PaperCell(9, "ik", "gbm", PRISMATIC_9DOF, "mae", 2.63, 4.67, "mm", "IK, GBM, prismatic joints"),
    PaperCell(9, "ik", "gbm", PRISMATIC_9DOF, "rmse", 3.44, 6.18, "mm", "IK, GBM, prismatic joints RMSE"),
    PaperCell(9, "ik", "gbm", REVOLUTE_9DOF + PRISMATIC_9DOF, "r2", 0.61, 0.88, "", "IK, GBM, R2"),
)


@dataclass(frozen=True)
class PaperSpread:
    """A cell for which the paper gives both test RMSE and test R2 over the same components: since R2 = 1 -
    MSE / Var, the two imply the test target's standard deviation, RMSE / sqrt(1 - R2)."""

    dof: int
    direction: str
    family: str
    components: tuple[str, ...]
    rmse: tuple[float, float]
    r2: tuple[float, float]
    unit: str
    what: str
    where: str

    def implied_sd(self) -> tuple[float, float]:
        """(smallest, largest) standard deviation over the pairings of the RMSE and R2 range ends."""
        values = [r / (1.0 - q) ** 0.5 for r in self.rmse for q in self.r2 if q < 1.0]
        return min(values), max(values)


PAPER_SPREADS = (
    PaperSpread(
        9,
        "fk",
        "mlp_pca",
        TRANSLATIONS,
        (0.23, 0.64),
        (0.92, 0.99),
        "mm",
        "FK, MLP + PCA, translations",
        "section 4.1: RMSE 0.23-0.64 mm, R2 0.92-0.99",
    ),
    PaperSpread(
        9,
        "fk",
        "mlp_pca",
        ROTATIONS,
        (0.05, 0.16),
        (0.23, 0.37),
        "deg",
        "FK, MLP + PCA, Euler angles",
        "section 4.1: test RMSE 0.05-0.16 deg, R2 0.23-0.37",
    ),
    PaperSpread(
        9,
        "fk",
        "mlp",
        TRANSLATIONS,
        (12.69, 104.83),
        (0.96, 0.99),
        "mm",
        "FK, MLP without PCA, translations",
        "section 4.1: test RMSE 12.69-104.83 mm, R2 0.96-0.99",
    ),
    PaperSpread(
        9,
        "fk",
        "mlp",
        ROTATIONS,
        (1.92, 56.96),
        (0.25, 0.35),
        "deg",
        "FK, MLP without PCA, Euler angles",
        "section 4.1: test RMSE 1.92-56.96 deg, R2 0.25-0.35",
    ),
    PaperSpread(
        9,
        "ik",
        "gbm",
        PRISMATIC_9DOF,
        (3.44, 6.18),
        (0.61, 0.88),
        "mm",
        "IK, GBM, prismatic joints",
        "section 4.2: test RMSE 3.44-6.18 mm, R2 0.61-0.88",
    ),
)
