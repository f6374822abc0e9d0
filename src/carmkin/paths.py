"""Every file the pipeline reads or writes under ``data/``, ``models/`` and ``reports/``, in one place.

Paths are relative to the project root (stages run there, as DVC runs them), so that the
paths written into summaries and MLflow artifacts are the same on every machine.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Paths:
    """The project's file layout below ``root`` (default: the current folder)."""

    root: Path = Path()

    # data/ and models/
    def samples(self, dof: int) -> Path:
        return self.root / "data/raw" / f"dof{dof}" / "samples.parquet"

    def split_index(self, dof: int) -> Path:
        return self.root / "data/splits" / f"dof{dof}" / "index.parquet"

    def model(self, dof: int, direction: str, family: str) -> Path:
        return self.root / "models" / f"dof{dof}" / f"{direction}-{family}.joblib"

    def training_summary(self, dof: int) -> Path:
        return self.root / "models" / f"dof{dof}" / "training.json"

    # reports/
    @property
    def reports(self) -> Path:
        """``reports/``: the folder the Markdown reports link from."""
        return self.root / "reports"

    @property
    def mlflow_screenshot(self) -> Path:
        return self.root / "reports/mlflow_compare.png"

    def metrics(self, stage: str, dof: int) -> Path:
        """``reports/metrics/<stage>/dof<N>.json``: a stage's DVC metrics file."""
        return self.root / "reports/metrics" / stage / f"dof{dof}.json"

    @property
    def registry_summary(self) -> Path:
        """``reports/metrics/results.json``: the registered best family per DoF and direction."""
        return self.root / "reports/metrics/results.json"

    def table(self, stage: str, dof: int) -> Path:
        """``reports/<stage>/dof<N>.csv``: a stage's tidy table (``results`` for the evaluate stage)."""
        return self.root / "reports" / stage / f"dof{dof}.csv"

    def train_table(self, name: str, dof: int) -> Path:
        """``reports/train/<name>_dof<N>.csv``: the train stage's ``optima`` or ``training`` rows of a DoF."""
        return self.root / "reports/train" / f"{name}_dof{dof}.csv"

    def headline(self, name: str) -> Path:
        """``reports/headline/<name>.csv`` (stage ``headline``): ``cells`` or ``gbm_trees``."""
        return self.root / "reports/headline" / f"{name}.csv"

    def explain(self, name: str) -> Path:
        """``reports/explain/<name>.csv`` (stage ``explain``): units, implied_sd, pca or trees."""
        return self.root / "reports/explain" / f"{name}.csv"

    @property
    def explain_summary(self) -> Path:
        """``reports/metrics/explain.json``: the explain stage's headline numbers."""
        return self.root / "reports/metrics/explain.json"

    def tuning_table(self, name: str) -> Path:
        """``reports/tuning/<name>.csv``: every DoF's ``optima`` or ``training`` rows (results stage)."""
        return self.root / "reports/tuning" / f"{name}.csv"

    def baseline_joints(self, dof: int) -> Path:
        """``reports/baseline/joints_dof<N>.csv``: learned IK against the analytic solution, per joint."""
        return self.root / "reports/baseline" / f"joints_dof{dof}.csv"

    def assess_drr(self, dof: int) -> Path:
        """``reports/assess/drr_dof<N>.csv``: the assess stage's DRR comparison of the aimed views."""
        return self.root / "reports/assess" / f"drr_dof{dof}.csv"

    def crosscheck(self, dof: int) -> Path:
        return self.root / "reports/revalidate" / f"crosscheck_dof{dof}.csv"

    def robustness_plot(self, dof: int) -> Path:
        """Wide table of overall MAE against sigma, the data of the DVC plot."""
        return self.root / "reports/plots/robustness" / f"dof{dof}.csv"

    @property
    def results(self) -> Path:
        return self.root / "reports/results.csv"

    @property
    def results_markdown(self) -> Path:
        return self.root / "reports/results.md"

    @property
    def report_markdown(self) -> Path:
        return self.root / "reports/report.md"

    @property
    def figures(self) -> Path:
        return self.root / "reports/figures"

    def figure(self, name: str, dof: int) -> Path:
        """``reports/figures/<name>_dof<N>.png`` (generate, split)."""
        return self.figures / f"{name}_dof{dof}.png"

    def stage_figures(self, stage: str, dof: int | None = None) -> Path:
        """``reports/figures/<stage>[/dof<N>]``: one figure folder per stage (and DoF)."""
        folder = self.figures / stage
        return folder / f"dof{dof}" if dof is not None else folder

    def stage_figure(self, stage: str, dof: int, name: str) -> Path:
        return self.stage_figures(stage, dof) / f"{name}.png"


PATHS = Paths()
