"""Stage ``compare``: ``reports/results.md`` from ``reports/results.csv`` and the registry summary."""

from __future__ import annotations

import json
from dataclasses import dataclass

import pandas as pd

from carmkin import settings
from carmkin.files import write_atomic
from carmkin.paths import PATHS
from carmkin.provenance import git_commit
from carmkin.reporting.comparison import comparison_markdown


@dataclass(frozen=True)
class CompareStage:
    """Reads no settings: everything it reports is in its input files."""


def configure(params: settings.Params) -> CompareStage:
    return CompareStage()


def run(stage: CompareStage) -> str:
    results = pd.read_csv(PATHS.results)
    registered = json.loads(PATHS.registry_summary.read_text())["registered"]
    text = comparison_markdown(results, registered, "make repro", git_commit())
    write_atomic(PATHS.results_markdown, lambda tmp: tmp.write_text(text))
    return text
