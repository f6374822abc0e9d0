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
#: Section 4.2 lists five prismatic joints (C-arm Vertical, Horizontal, Table Vertical, Longitudinal,
#: Transverse): CL is not among them, so its IK cells are compared on these.
PAPER_IK_PRISMATIC = ("CV", "CH", "TV", "TL", "TT")
PAPER_IK_PRISMATIC_MAE = (2.63, 4.67)  # mm, test: TT to CH
PAPER_IK_R2 = (0.61, 0.88)  # test (and validation), the prismatic joints (rotational ones 1.00)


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
    split: str = "test"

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
    PaperCell(
        9, "ik", "gbm", PAPER_IK_PRISMATIC, "mae", *PAPER_IK_PRISMATIC_MAE, "mm", "IK, GBM, prismatic joints"
    ),
    PaperCell(9, "ik", "gbm", PAPER_IK_PRISMATIC, "rmse", 3.44, 6.18, "mm", "IK, GBM, prismatic joints RMSE"),
    PaperCell(9, "ik", "gbm", PAPER_IK_PRISMATIC, "r2", *PAPER_IK_R2, "", "IK, GBM, prismatic joints R2"),
)


def _cells(family: str, direction: str, components, unit: str, what: str, **metrics) -> tuple[PaperCell, ...]:
    """A family's cells over ``components``: ``metric_split=(low, high)`` each (9-DoF)."""
    cells = []
    for key, (low, high) in metrics.items():
        metric, split = key.rsplit("_", 1)
        label = f"{what} {metric.upper()}" if metric != "mae" else what
        cell_unit = "" if metric == "r2" else unit
        cells.append(PaperCell(9, direction, family, components, metric, low, high, cell_unit, label, split))
    return tuple(cells)


#: The paper's other 9-DoF cells: training and validation, and the test RMSE and R2 that
#: :data:`PAPER_CELLS` leaves out (sections 4.1 and 4.2, Figures 7-30).
PAPER_SPLIT_CELLS = (
    *_cells(
        "gbm",
        "fk",
        TRANSLATIONS,
        "mm",
        "FK, GBM, translations",
        mae_train=(0.0, 0.04),
        mae_val=(0.0, 0.07),
        rmse_train=(0.0, 0.06),
        rmse_val=(0.0, 0.09),
        rmse_test=(0.0, 0.09),
    ),
    *_cells(
        "gbm",
        "fk",
        ROTATIONS,
        "deg",
        "FK, GBM, Euler angles",
        mae_train=(0.0, 0.0),
        mae_val=(0.0, 0.0),
        rmse_train=(0.0, 0.0),
        rmse_val=(0.0, 0.0),
        rmse_test=(0.0, 0.0),
    ),
    *_cells("gbm", "fk", TRANSLATIONS + ROTATIONS, "", "FK, GBM", r2_train=(1.0, 1.0), r2_val=(1.0, 1.0)),
    *_cells(
        "mlp_pca",
        "fk",
        TRANSLATIONS,
        "mm",
        "FK, MLP + PCA, translations",
        mae_train=(0.19, 0.51),
        mae_val=(0.19, 0.52),
        rmse_train=(0.23, 0.64),
        rmse_val=(0.23, 0.64),
        rmse_test=(0.23, 0.64),
        r2_train=(0.92, 0.99),
        r2_val=(0.92, 0.99),
    ),
    *_cells(
        "mlp_pca",
        "fk",
        ROTATIONS,
        "deg",
        "FK, MLP + PCA, Euler angles",
        mae_train=(0.0, 0.07),
        mae_val=(0.0, 0.07),
        rmse_train=(0.05, 0.16),
        rmse_val=(0.06, 0.17),
        rmse_test=(0.05, 0.16),
        r2_train=(0.25, 0.36),
        r2_val=(0.23, 0.35),
    ),
    *_cells(
        "mlp",
        "fk",
        TRANSLATIONS,
        "mm",
        "FK, MLP without PCA, translations",
        mae_train=(10.35, 82.74),
        mae_val=(10.39, 82.48),
        rmse_train=(12.66, 104.38),
        rmse_val=(12.71, 104.38),
        rmse_test=(12.69, 104.83),
        r2_train=(0.96, 0.99),
        r2_val=(0.96, 0.99),
        r2_test=(0.96, 0.99),
    ),
    *_cells(
        "mlp",
        "fk",
        ROTATIONS,
        "deg",
        "FK, MLP without PCA, Euler angles",
        mae_train=(1.40, 23.50),
        mae_val=(1.41, 24.10),
        rmse_train=(1.90, 58.38),
        rmse_val=(1.92, 59.70),
        rmse_test=(1.92, 56.96),
        r2_train=(0.25, 0.35),
        r2_val=(0.25, 0.35),
        r2_test=(0.25, 0.35),
    ),
    *_cells(
        "gbm",
        "ik",
        REVOLUTE_9DOF,
        "deg",
        "IK, GBM, revolute joints",
        mae_train=(0.0, 0.0),
        mae_val=(0.0, 0.0),
        rmse_train=(0.0, 0.0),
        rmse_val=(0.0, 0.0),
        rmse_test=(0.0, 0.0),
        r2_train=(1.0, 1.0),
    ),
    *_cells(
        "gbm",
        "ik",
        PAPER_IK_PRISMATIC,
        "mm",
        "IK, GBM, prismatic joints",
        mae_train=(1.69, 3.21),
        mae_val=(2.66, 4.73),
        rmse_train=(2.21, 4.29),
        rmse_val=(3.48, 6.24),
        r2_train=(0.88, 0.99),
        r2_val=(0.61, 0.88),
    ),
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
        PAPER_IK_PRISMATIC,
        (3.44, 6.18),
        (0.61, 0.88),
        "mm",
        "IK, GBM, prismatic joints",
        "section 4.2: test RMSE 3.44-6.18 mm, R2 0.61-0.88",
    ),
)


def paper_mae_rmse_ratios() -> list[float]:
    """The paper's test MAE / RMSE where it gives both over the same mm components (:data:`PAPER_CELLS`
    against :data:`PAPER_SPREADS` or a RMSE cell): the low ends' ratio and the high ends'. The angle cells
    are left out: their MAE ranges start at a printed 0."""
    rmse = {
        (c.dof, c.direction, c.family, c.components): (c.low, c.high)
        for c in PAPER_CELLS
        if c.metric == "rmse"
    }
    rmse.update({(c.dof, c.direction, c.family, c.components): c.rmse for c in PAPER_SPREADS})
    ratios = []
    for cell in PAPER_CELLS:
        key = (cell.dof, cell.direction, cell.family, cell.components)
        if cell.metric == "mae" and cell.unit == "mm" and key in rmse:
            ratios += [cell.low / rmse[key][0], cell.high / rmse[key][1]]
    return ratios
