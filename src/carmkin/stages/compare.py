"""Stage ``compare``: ``reports/results.md``: the paper's claims checked one by one, carmkin's deviations
and what they cost, the hypotheses, the headline cells, test MAE against DoF
(``reports/figures/results_mae_dof.png``) and Table 5, from ``reports/results.csv`` and the explain,
headline, interpret and baseline stages' outputs."""

from __future__ import annotations

import json
from dataclasses import dataclass

import pandas as pd

from carmkin import settings
from carmkin.config import compose
from carmkin.files import write_atomic
from carmkin.learning.settings import families
from carmkin.paths import PATHS
from carmkin.provenance import git_commit
from carmkin.reporting import plots
from carmkin.reporting.claims import Evidence
from carmkin.reporting.comparison import comparison_markdown, mae_by_dof


@dataclass(frozen=True)
class CompareStage:
    """The headline DoF (whose split's leakage check is reported) and the families' labels; everything else
    is in its input files."""

    headline_dof: int
    labels: dict[str, str]
    dofs: tuple[int, ...]
    interpret_dofs: tuple[int, ...]
    paper_optima: dict[
        str, str
    ]  # family -> what the paper reports of its hyperparameters (its `paper:` entries)
    paper_sizes: dict[int, int]  # DoF -> the paper's collision-free samples (conf/profile/paper.yaml)


def configure(params: settings.Params) -> CompareStage:
    declared = families(params)
    labels = {name: family.label for name, family in declared.items()}
    optima = {
        name: "; ".join(dict.fromkeys(entry.source for entry in family.paper))
        for name, family in declared.items()
        if family.paper
    }
    pipeline = settings.dofs(params)
    paper = compose(["profile=paper"])["generate"]["n_free"]
    return CompareStage(
        params.integer("headline.dof"),
        labels,
        tuple(pipeline),
        settings.interpret_dofs(params, pipeline),
        optima,
        {int(key[3:]): int(n) for key, n in paper.items()},
    )


#: results.md's figure of test MAE against DoF (reports/figures/).
MAE_FIGURE = "results_mae_dof.png"
#: The explain stage's tables results.md reports.
EXPLAIN_TABLES = ("units", "implied_sd", "datasets", "repeats", "pca", "trees", "boosters")


def evidence(stage: CompareStage, results: pd.DataFrame) -> Evidence:
    """The tables the claims are checked against."""
    metrics = {d: json.loads(PATHS.metrics("generate", d).read_text()) for d in stage.dofs}
    return Evidence(
        results,
        units=pd.read_csv(PATHS.explain("units")),
        trees=pd.read_csv(PATHS.explain("trees")),
        pca=pd.read_csv(PATHS.explain("pca")),
        interpret=pd.concat([pd.read_csv(PATHS.table("interpret", d)) for d in stage.interpret_dofs]),
        training=pd.read_csv(PATHS.tuning_table("training")),
        baseline={d: json.loads(PATHS.metrics("baseline", d).read_text()) for d in stage.dofs},
        assess={d: json.loads(PATHS.metrics("assess", d).read_text()) for d in stage.dofs},
        plan={d: json.loads(PATHS.metrics("plan", d).read_text()) for d in stage.dofs},
        sizes={d: int(m["counts"]["free"]) for d, m in metrics.items()},
        paper_sizes=stage.paper_sizes,
    )


def run(stage: CompareStage) -> str:
    results = pd.read_csv(PATHS.results)
    headline = {
        "cells": pd.read_csv(PATHS.headline("cells")),
        "gbm_trees": pd.read_csv(PATHS.headline("gbm_trees")),
        "optima": pd.read_csv(PATHS.tuning_table("optima")),
        "paper_optima": stage.paper_optima,
    }
    split_summary = json.loads(PATHS.metrics("split", stage.headline_dof).read_text())
    plots.mae_against_dof(mae_by_dof(results), PATHS.figures / MAE_FIGURE)
    text = comparison_markdown(
        results,
        stage.labels,
        "make repro",
        git_commit(),
        f"figures/{MAE_FIGURE}",
        headline,
        {**split_summary, "dof": stage.headline_dof},
        evidence(stage, results),
        {name: pd.read_csv(PATHS.explain(name)) for name in EXPLAIN_TABLES},
        json.loads(PATHS.explain_summary.read_text()),
    )
    write_atomic(PATHS.results_markdown, lambda tmp: tmp.write_text(text))
    return text
