"""Stage ``compare``: ``reports/results.md`` from ``reports/results.csv`` and the registry summary."""

from __future__ import annotations

import json
from dataclasses import dataclass

import pandas as pd

from carmkin import settings
from carmkin.files import write_atomic
from carmkin.learning.settings import families
from carmkin.paths import PATHS
from carmkin.provenance import git_commit
from carmkin.reporting.comparison import comparison_markdown


@dataclass(frozen=True)
class CompareStage:
    """The headline DoF (whose split's leakage check is reported) and the families' labels; everything else
    is in its input files."""

    headline_dof: int
    labels: dict[str, str]


def configure(params: settings.Params) -> CompareStage:
    labels = {name: family.label for name, family in families(params).items()}
    return CompareStage(params.integer("headline.dof"), labels)


def run(stage: CompareStage) -> str:
    results = pd.read_csv(PATHS.results)
    registered = json.loads(PATHS.registry_summary.read_text())["registered"]
    headline = {
        "cells": pd.read_csv(PATHS.headline("cells")),
        "gbm_trees": pd.read_csv(PATHS.headline("gbm_trees")),
        "optima": pd.read_csv(PATHS.tuning_table("optima")),
    }
    split_summary = json.loads(PATHS.metrics("split", stage.headline_dof).read_text())
    text = comparison_markdown(
        results,
        registered,
        stage.labels,
        "make repro",
        git_commit(),
        headline,
        {**split_summary, "dof": stage.headline_dof},
    )
    write_atomic(PATHS.results_markdown, lambda tmp: tmp.write_text(text))
    return text
