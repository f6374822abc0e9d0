"""What the paper's claims are checked against, the verdicts a claim can get, and the tolerances its rules
use (each stated once, with its reason, under results.md's claims table)."""

from __future__ import annotations

from dataclasses import dataclass, field

import pandas as pd

from carmkin.reporting.markdown import cell_values

REPRODUCED, NOT, UNTESTABLE = "reproduced", "not reproduced", "not testable here"
UNDECIDED = "undecided"  # carmkin's value lies within the spread of its own draws around the paper's bound
BY_CONSTRUCTION = "by construction"  # carmkin made it so (a profile's setting): not counted as reproduced
VERDICTS = (REPRODUCED, NOT, UNDECIDED, UNTESTABLE, BY_CONSTRUCTION)

#: The paper's seven families (section 3.5: five models, the network in three variants); carmkin's
#: multi-output networks are its own and are ranked apart.
PAPER_FAMILIES = ("ridge", "knn", "rf", "gbm", "mlp_small", "mlp", "mlp_pca")

#: Every tolerance a claim's rule uses: (value, reason). A row names the one it uses.
TOLERANCES = {
    "printed": ("0.005", "the paper prints two decimals: any value that rounds to its number agrees"),
    "range": (
        "a quarter of the paper's range, at least 0.005",
        "a range over components and splits moves with the test draw; a quarter of its width allows that, "
        "not a different result",
    ),
    "share": (
        "0.5 percentage points",
        "Table 7 prints two decimals of percent on test sets of a few thousand rows, where one configuration "
        "is 0.02-0.07 points",
    ),
    "about": ("0.05 of R2", "the paper's 'about': the nearest tenth it would round to"),
    "draws": (
        "one standard deviation of the noise draws",
        "a value within the spread of carmkin's own repeated draws cannot be told apart from the bound",
    ),
    "bound": ("none", "a stated bound (below 1 ms, above 0.90, 100%) is checked as written"),
    "factor": (
        "2x",
        "the paper gives no number for 'consistency' or 'underfitting': a factor of two is the loosest "
        "reading that still separates the families",
    ),
    "linear": (
        "R2 of a straight line through the four noise levels at least 0.95",
        "'linear, bounded growth' with four points: a line explains nearly all of their variation",
    ),
}


@dataclass(frozen=True)
class Evidence:
    """What the claims are checked against: the pipeline's tables (empty where a stage did not run)."""

    results: pd.DataFrame
    units: pd.DataFrame = field(default_factory=pd.DataFrame)
    trees: pd.DataFrame = field(default_factory=pd.DataFrame)
    pca: pd.DataFrame = field(default_factory=pd.DataFrame)
    interpret: pd.DataFrame = field(default_factory=pd.DataFrame)
    training: pd.DataFrame = field(default_factory=pd.DataFrame)  # reports/tuning/training.csv
    baseline: dict = field(default_factory=dict)  # DoF -> reports/metrics/baseline/dof<N>.json
    assess: dict = field(default_factory=dict)  # DoF -> reports/metrics/assess/dof<N>.json
    plan: dict = field(default_factory=dict)  # DoF -> reports/metrics/plan/dof<N>.json
    sizes: dict = field(default_factory=dict)  # DoF -> collision-free samples generated
    paper_sizes: dict = field(default_factory=dict)  # DoF -> the paper's (Table 3; conf/profile/paper.yaml)


@dataclass(frozen=True)
class Row:
    claim: str
    where: str
    paper: str
    carmkin: str
    verdict: str
    reason: str


def cells_of(e: Evidence, dof, direction, family, components, metric, split="test") -> pd.Series:
    return cell_values(e.results, dof, direction, family, components, metric, split)


def within(values: pd.Series, low: float, high: float, slack: float) -> bool:
    """Every value within [low - slack, high + slack] (and at least one value)."""
    return bool(len(values)) and bool(((values >= low - slack) & (values <= high + slack)).all())


def tolerance_lines() -> list[str]:
    """results.md's table of the tolerances the claims' rules name."""
    return [
        "| tolerance | value | why |",
        "|---|---|---|",
        *[f"| {name} | {value} | {why} |" for name, (value, why) in TOLERANCES.items()],
    ]
