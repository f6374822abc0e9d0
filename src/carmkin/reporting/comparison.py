"""``reports/results.md`` (stage ``compare``): the paper's numbers beside carmkin's for the same cells,
carmkin's 9-DoF targets, and what the paper did not measure."""

from __future__ import annotations

import pandas as pd

from carmkin.choices import PAPER_FAMILIES
from carmkin.reporting.claims import Evidence, claims_lines, implied_sd_lines
from carmkin.reporting.deviations import deviation_lines
from carmkin.reporting.headline import explanation_lines, headline_lines, optima_lines
from carmkin.reporting.hypotheses import hypothesis_lines
from carmkin.reporting.markdown import cell_values, table_rows, value_range, worst
from carmkin.reporting.paper import PAPER_CELLS, PRISMATIC_9DOF, REVOLUTE_9DOF, ROTATIONS, TRANSLATIONS


def _targets(results: pd.DataFrame) -> list[str]:
    """carmkin's own 9-DoF targets (issue: training), worst component against the target."""
    if not (results["dof"] == 9).any():
        return []
    paper = [f for f in PAPER_FAMILIES if (results["family"] == f).any()]
    fk = {
        f: (worst(results, 9, "fk", f, TRANSLATIONS, "mae"), worst(results, 9, "fk", f, ROTATIONS, "mae"))
        for f in paper
    }
    best_fk = min(fk, key=lambda f: fk[f][0] + fk[f][1])
    ik = {
        f: (
            worst(results, 9, "ik", f, PRISMATIC_9DOF, "mae"),
            worst(results, 9, "ik", f, REVOLUTE_9DOF, "mae"),
            worst(results, 9, "ik", f, "task_position", "median_mm"),
        )
        for f in results["family"].unique()
    }
    best_ik = min(ik, key=lambda f: ik[f][2])
    rows = [
        (
            "FK, best of the paper's families, translation MAE",
            "<= 0.02 mm",
            f"{fk[best_fk][0]:.3g} mm ({best_fk})",
        ),
        (
            "FK, best of the paper's families, rotation MAE",
            "<= 0.005 deg",
            f"{fk[best_fk][1]:.3g} deg ({best_fk})",
        ),
        *(
            [
                (
                    "FK, informed Ridge, translation MAE",
                    "<= 0.001 mm",
                    f"{worst(results, 9, 'fk', 'ridge_kin', TRANSLATIONS, 'mae'):.3g} mm",
                )
            ]
            if (results["family"] == "ridge_kin").any()
            else []
        ),
        ("IK, prismatic joint MAE", "<= 1 mm", f"{ik[best_ik][0]:.3g} mm ({best_ik})"),
        ("IK, revolute joint MAE", "<= 0.05 deg", f"{ik[best_ik][1]:.3g} deg ({best_ik})"),
        ("IK, task-space position error, median", "<= 1 mm", f"{ik[best_ik][2]:.3g} mm ({best_ik})"),
    ]
    return [
        "",
        "## carmkin's 9-DoF targets (worst component, test)",
        "",
        "| target | goal | reached |",
        "|---|---|---|",
        *[f"| {a} | {b} | {c} |" for a, b, c in rows],
    ]


#: The figure's panels: (title with unit, direction, components).
MAE_PANELS = (
    ("FK translations (mm)", "fk", TRANSLATIONS),
    ("FK rotations (deg)", "fk", ROTATIONS),
    ("IK prismatic joints (mm)", "ik", PRISMATIC_9DOF),
    ("IK revolute joints (deg)", "ik", REVOLUTE_9DOF),
)


def mae_by_dof(results: pd.DataFrame) -> pd.DataFrame:
    """Test MAE per panel of :data:`MAE_PANELS`, family and DoF: the mean over the panel's components the DoF
    has (columns panel, family, dof, mae)."""
    test = results[(results["split"] == "test") & (results["metric"] == "mae")]
    tables = []
    for panel, direction, components in MAE_PANELS:
        part = test[(test["direction"] == direction) & test["component"].isin(components)]
        means = part.groupby(["family", "dof"], sort=False)["value"].mean().reset_index(name="mae")
        tables.append(means.assign(panel=panel))
    return pd.concat(tables, ignore_index=True)[["panel", "family", "dof", "mae"]]


def paper_cell_lines(results: pd.DataFrame) -> list[str]:
    """Markdown table: each of the paper's cells beside carmkin's same family and best family."""
    lines = [
        "| cell | metric | paper | carmkin (same family) | carmkin, best family |",
        "|---|---|---|---|---|",
    ]
    for cell in PAPER_CELLS:
        ours = cell_values(results, cell.dof, cell.direction, cell.family, cell.components, cell.metric)
        families = results[(results["dof"] == cell.dof) & (results["direction"] == cell.direction)][
            "family"
        ].unique()
        per_family = {
            f: cell_values(results, cell.dof, cell.direction, f, cell.components, cell.metric)
            for f in families
        }
        pick = (max if cell.metric == "r2" else min)(per_family, key=lambda f: per_family[f].mean())
        start, unit = cell.row_start()
        lines.append(f"{start} {value_range(ours)}{unit} | {value_range(per_family[pick])}{unit} ({pick}) |")
    return lines


def task_space_lines(results: pd.DataFrame) -> list[str]:
    """IK in task space per DoF and family (test): FK of the predicted joints against the requested pose."""
    test = results[(results["split"] == "test") & (results["direction"] == "ik")]
    return [
        "FK of the predicted joints, clipped to the limits, against the requested pose (test split).",
        "",
        "| DoF | family | position median (mm) | position p95 (mm) | rotation median (deg) | within "
        "1 mm and 1 deg | raw prediction within limits |",
        "|---|---|---|---|---|---|---|",
        *table_rows(
            test,
            ["dof", "family"],
            lambda v: [
                f"{v['task_position', 'median_mm']:.3g}",
                f"{v['task_position', 'p95_mm']:.3g}",
                f"{v['task_rotation', 'median_deg']:.3g}",
                f"{100 * v['task', 'within_1mm_1deg']:.1f}%",
                f"{100 * v['task', 'within_limits']:.1f}%",
            ],
        ),
    ]


def _hypothesis_section(explained: dict[str, pd.DataFrame], explain_summary: dict | None) -> list[str]:
    """The headline gap's hypotheses (with the explain stage's tree figure) and the paper's implied SDs."""
    figure = []
    if explain_summary:
        figure = [
            f"![one boosting fit: train and test MAE of its first k trees](figures/explain_trees_dof"
            f"{explain_summary['dof']}.png)",
            "",
        ]
    return [
        "## The headline gap's hypotheses, measured",
        "",
        *hypothesis_lines(explained, explain_summary or {}),
        "",
        *figure,
        "Where the paper gives a cell's test RMSE and R2, the two fix its test target's standard "
        "deviation (R2 = 1 - MSE / Var, stage explain):",
        "",
        *implied_sd_lines(explained["implied_sd"]),
        "",
    ]


def comparison_markdown(
    results: pd.DataFrame,
    labels: dict[str, str],
    command: str,
    commit: str,
    figure: str,
    headline: dict[str, pd.DataFrame] | None = None,
    split_summary: dict | None = None,
    evidence: Evidence | None = None,
    explained: dict[str, pd.DataFrame] | None = None,
    explain_summary: dict | None = None,
) -> str:
    """The comparison report as Markdown text: the claims checked, the deviations from the paper with their
    measured costs, the hypotheses, and with ``headline`` (``cells``, ``gbm_trees`` and ``optima`` tables and
    ``paper_optima``, what the paper reports per family) the
    headline cells three ways, the test MAE against DoF (``figure``, relative to reports/), Table 5 compact
    and the measured explanations; the per-model tables are in report.md."""
    profile = ", ".join(sorted(set(results["profile"])))
    lines = [
        "# carmkin results beside Jaheen et al. 2026",
        "",
        f"Profile `{profile}`, commit `{commit}`, produced by `{command}` (stage `compare`, from "
        "`reports/results.csv`). Test split; mm for translations and prismatic joints, degrees for angles "
        "(angle errors wrapped). Every family, DoF, split and component, IK in task space, runtimes and the "
        "registered models: [report.md](report.md).",
        "",
    ]
    if evidence is not None:
        lines += ["## The paper's claims, checked", "", *claims_lines(evidence), ""]
        if headline is not None and explained is not None:
            lines += [
                "## Where carmkin deviates from the paper, and what it costs",
                "",
                *deviation_lines(headline["optima"], headline["cells"], explained),
                "",
            ]
    if explained is not None:
        lines += _hypothesis_section(explained, explain_summary)
    if headline is not None:
        lines += [
            "## The headline cells three ways: the paper, carmkin with its protocol, carmkin's encodings",
            "",
            *headline_lines(headline["cells"]),
            "",
        ]
    lines += [
        "## Test MAE against DoF, every family",
        "",
        f"![test MAE against DoF]({figure})",
        "",
    ]
    if headline is not None:
        lines += [
            "## Hyperparameters: chosen by the grid, or reported by the paper (Table 5)",
            "",
            "`reports/tuning/optima.csv` has every model's values, CV score and trials, and where each value "
            "comes from (column `sources`): `paper` (with where it says so), `tuned` (an exhaustive grid, "
            "5-fold CV, over what the paper leaves open) or `carmkin` (with the reason).",
            "",
            *optima_lines(headline["optima"], headline["paper_optima"]),
            "",
            "## Why the cells differ: measured",
            "",
            *explanation_lines(headline["cells"], headline["gbm_trees"], split_summary),
        ]
    lines += _targets(results)
    lines += [
        "",
        "Ranges are over the components of the cell. IK is not compared like for like: the paper's joint",
        "labels came from its own redundancy resolution (closest to the preceding state), carmkin's from",
        "the minimal weighted displacement rule (docs/pipeline.md), so joint-space errors measure different "
        "targets.",
        "",
        "Families: " + "; ".join(f"`{k}` {v}" for k, v in labels.items()) + ".",
        "",
    ]
    return "\n".join(lines)
