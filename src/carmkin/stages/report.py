"""Stage ``report``: ``reports/report.md`` and its figures (the figure folder is emptied first; the
Markdown file is written atomically once every figure exists)."""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import mlflow
import pandas as pd

from carmkin import settings
from carmkin.data.samples import learning_data, learning_frames, subsample
from carmkin.files import write_atomic
from carmkin.learning import settings as learning
from carmkin.learning.models import load_model
from carmkin.paths import PATHS
from carmkin.provenance import git_commit
from carmkin.reporting import plots
from carmkin.reporting.study import REPORT_FIGURES, StudyScope, study_markdown
from carmkin.tracking.runs import stage_run, stage_times

PREDICTED_ROWS = 100  # test samples in each predicted-against-true figure


@dataclass(frozen=True)
class ReportStage:
    tracking: settings.TrackingSettings
    scope: StudyScope
    seed: int


def configure(params: settings.Params) -> ReportStage:
    pipeline_dofs = settings.dofs(params)
    scope = StudyScope(
        settings.profile(params),
        tuple(pipeline_dofs),
        learning.directions(params),
        settings.sigmas(params),
        params.integer("robustness.repeats"),
        params.integer("robustness.max_rows"),
        params.integer("domain.max_train_rows"),
        settings.interpret_dofs(params, pipeline_dofs),
    )
    return ReportStage(settings.tracking(params), scope, learning.seed(params))


def predicted_figure(seed: int, plot=plots.predicted_vs_true):
    """The report's ``(dof, direction, family, path) -> path``: a model's predictions on ``PREDICTED_ROWS``
    seeded test samples against the truth, drawn by ``plot`` (scatter, or lines in row order)."""

    def draw(dof: int, direction: str, family: str, path: Path) -> Path:
        samples, index = learning_data(PATHS, dof)
        inputs, outputs = subsample(learning_frames(samples, index, direction, "test"), PREDICTED_ROWS, seed)
        model = load_model(PATHS.model(dof, direction, family))
        units = {c.name: ("deg" if c.is_angle else "m") for c in model.task.components}
        title = f"{dof}-DoF {direction.upper()}, {family}: {PREDICTED_ROWS} test samples"
        return plot(outputs, model.predict(inputs), units, title, path)

    return draw


def run(stage: ReportStage) -> str:
    results = pd.read_csv(PATHS.results)
    registered = json.loads(PATHS.registry_summary.read_text())["registered"]
    shutil.rmtree(REPORT_FIGURES, ignore_errors=True)
    with stage_run(stage.tracking, "report") as run:
        text = study_markdown(
            stage.scope,
            results,
            registered,
            git_commit(),
            predicted_figure(stage.seed),
            stage_times(run),
            predicted_figure(stage.seed, plots.predicted_and_true_lines),
        )
        write_atomic(PATHS.report_markdown, lambda tmp: tmp.write_text(text))
        mlflow.log_artifact(str(PATHS.report_markdown))
        for folder in ("report", "robustness", "interpret"):
            if PATHS.stage_figures(folder).is_dir():
                mlflow.log_artifacts(str(PATHS.stage_figures(folder)), artifact_path=f"figures/{folder}")
    return text
