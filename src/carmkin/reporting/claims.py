"""The paper's quantitative claims, each beside carmkin's measurement of the same thing, with a verdict and
the measured reason (the first table of ``reports/results.md``).

A verdict (:data:`carmkin.reporting.evidence.VERDICTS`) is ``reproduced`` (carmkin's value agrees by the
rule the row states), ``not reproduced``, ``undecided`` (within the spread of carmkin's own draws),
``not testable here`` (the paper's setting cannot be measured on this machine or data, or it gives no
measure) or ``by construction`` (carmkin set it so: not a finding). Each rule names its tolerance, stated
once with its reason under the table. The rows: :mod:`carmkin.reporting.claims_accuracy` and
:mod:`carmkin.reporting.claims_safety`, from the ``evaluate``, ``robustness``, ``revalidate``,
``interpret``, ``baseline``, ``plan``, ``assess``, ``explain`` and ``headline`` stages.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from carmkin.reporting.claims_accuracy import (
    abstract_rows,
    accuracy_rows,
    closed_form_rows,
    domain_rows,
    identity_rows,
    network_rows,
    pca_rows,
    ranking_rows,
    variant_rows,
)
from carmkin.reporting.claims_safety import (
    clinical_rows,
    collision_rows,
    data_rows,
    first_tree_rows,
    importance_rows,
    noise_rows,
    noise_shape_rows,
    qualitative_rows,
    runtime_rows,
)
from carmkin.reporting.evidence import (
    BY_CONSTRUCTION,
    NOT,
    REPRODUCED,
    UNDECIDED,
    UNTESTABLE,
    VERDICTS,
    Evidence,
    Row,
    tolerance_lines,
)

__all__ = ["BY_CONSTRUCTION", "NOT", "REPRODUCED", "UNDECIDED", "UNTESTABLE", "Evidence", "Row"]

#: In the paper's order: the abstract, Table 3, sections 3.5.5-4.8.
CHECKS = (
    abstract_rows,
    qualitative_rows,
    clinical_rows,
    data_rows,
    variant_rows,
    domain_rows,
    network_rows,
    accuracy_rows,
    ranking_rows,
    identity_rows,
    pca_rows,
    closed_form_rows,
    noise_rows,
    noise_shape_rows,
    importance_rows,
    first_tree_rows,
    collision_rows,
    runtime_rows,
)


def claim_rows(evidence: Evidence) -> list[Row]:
    """Every claim carmkin can place, in the paper's order of sections."""
    return [row for check in CHECKS for row in check(evidence)]


def claims_lines(evidence: Evidence) -> list[str]:
    rows = claim_rows(evidence)
    counts = {v: sum(r.verdict == v for r in rows) for v in VERDICTS}
    return [
        f"{len(rows)} claims: " + ", ".join(f"{n} {v}" for v, n in counts.items()) + ".",
        "",
        "| claim | where | paper | carmkin | verdict | why (measured) |",
        "|---|---|---|---|---|---|",
        *[
            f"| {r.claim} | {r.where} | {r.paper} | {r.carmkin} | **{r.verdict}** | {r.reason} |"
            for r in rows
        ],
        "",
        "The tolerances the rules name, each with its reason:",
        "",
        *tolerance_lines(),
    ]


def implied_sd_lines(implied: pd.DataFrame) -> list[str]:
    """The paper's RMSE and R2 of one cell imply its test target's SD: beside carmkin's."""
    if implied.empty:
        return []
    lines = [
        "| cell | paper (where) | SD the paper's RMSE and R2 imply | carmkin's test target SD |",
        "|---|---|---|---|",
    ]
    for r in implied.itertuples():
        theirs = f"{r.paper_sd_low:.3g} - {r.paper_sd_high:.3g} {r.unit}"
        ours = (
            "n/a"
            if np.isnan(r.carmkin_sd_low)
            else f"{r.carmkin_sd_low:.3g} - {r.carmkin_sd_high:.3g} {r.unit}"
        )
        lines.append(f"| {r.cell} | {r.paper_where} | {theirs} | {ours} |")
    return lines
