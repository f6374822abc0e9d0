"""The paper's quantitative claims, each beside carmkin's measurement of the same thing, with a verdict and
the measured reason (the first table of ``reports/results.md``).

A verdict is ``reproduced`` (carmkin's value agrees by the rule the row states), ``not reproduced`` or
``not testable here`` (the paper's setting cannot be measured on this machine or data). The reason names
the measurement behind it, from the ``explain``, ``headline``, ``revalidate``, ``interpret`` and
``baseline`` stages.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from carmkin.reporting.markdown import cell_values, value_range
from carmkin.reporting.paper import PAPER_CELLS, ROTATIONS, TRANSLATIONS

#: Table 7 (section 4.6): collision-free predicted IK configurations per (DoF, family) where it states them.
PAPER_COLLISION_FREE = {(9, None): 100.0, (5, "ridge"): 99.48, (5, "rf"): 99.82, (5, "gbm"): 99.82}
#: Section 4.5: MDI of the GBM's joints (the rest near 0).
PAPER_MDI = {"CL": 0.566, "TL": 0.280, "CW": 0.153}
#: Section 4.4: GBM test R2 at sigma 0.10 (9-DoF).
PAPER_NOISE_R2 = {"rz": (0.70, "about"), "rx": (0.90, "above"), "ry": (0.90, "above"), "tx": (0.98, "above")}


@dataclass(frozen=True)
class Evidence:
    """What the claims are checked against: the pipeline's tables (empty where a stage did not run)."""

    results: pd.DataFrame
    units: pd.DataFrame = field(default_factory=pd.DataFrame)
    trees: pd.DataFrame = field(default_factory=pd.DataFrame)
    pca: pd.DataFrame = field(default_factory=pd.DataFrame)
    interpret: pd.DataFrame = field(default_factory=pd.DataFrame)
    baseline: dict = field(default_factory=dict)  # DoF -> reports/metrics/baseline/dof<N>.json
    assess: dict = field(default_factory=dict)  # DoF -> reports/metrics/assess/dof<N>.json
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


REPRODUCED, NOT, UNTESTABLE = "reproduced", "not reproduced", "not testable here"


def _test(e: Evidence, dof, direction, family, components, metric) -> pd.Series:
    return cell_values(e.results, dof, direction, family, components, metric)


def _within(values: pd.Series, low: float, high: float, slack: float) -> bool:
    """Every value within [low - slack, high + slack]."""
    return bool(len(values)) and bool(((values >= low - slack) & (values <= high + slack)).all())


def _standardized(e: Evidence, dof, direction, family, components) -> str:
    part = (
        e.units[
            (e.units["dof"] == dof)
            & (e.units["direction"] == direction)
            & (e.units["family"] == family)
            & e.units["component"].isin(components)
        ]["mae_per_sd"]
        if len(e.units)
        else pd.Series(dtype=float)
    )
    return value_range(part, 2) if len(part) else "n/a"


def _trees(e: Evidence, components) -> str | None:
    """Test and train MAE at the most trees of the explain stage's refit, over ``components`` (None where
    the refit has none of them: ``explain.tree_components``)."""
    if e.trees.empty:
        return None
    last = e.trees[(e.trees["trees"] == e.trees["trees"].max()) & e.trees["component"].isin(components)]
    if last.empty:
        return None
    test, train = (last[last["subset"] == s]["mae"] for s in ("test", "train"))
    return f"{int(e.trees['trees'].max())} trees: test {value_range(test)}, train {value_range(train)}"


def accuracy_rows(e: Evidence) -> list[Row]:
    """The paper's 9-DoF cells (sections 4.1 and 4.2, :data:`PAPER_CELLS`): test MAE, RMSE and R2 per family
    and component group."""
    rows = []
    for cell in PAPER_CELLS:
        ours = _test(e, cell.dof, cell.direction, cell.family, cell.components, cell.metric)
        if ours.empty:
            continue
        paper = f"{cell.low:g}" if cell.low == cell.high else f"{cell.low:g} - {cell.high:g}"
        unit = f" {cell.unit}" if cell.unit else ""
        if cell.metric == "r2":
            slack, reason = 0.005, "rule: within the paper's range at its two decimals"
        else:  # agreement at the paper's printed precision (two decimals), or within 25% of its range
            slack = max(0.005, 0.25 * (cell.high - cell.low))
            standardized = _standardized(e, cell.dof, cell.direction, cell.family, cell.components)
            reason = (
                f"rule: within the paper's range +- {slack:.3g}{unit}. In standardized units (MAE / SD of "
            )
            reason += f"the test target, stage explain) carmkin's MAE is {standardized}"
            trees = _trees(e, cell.components) if cell.family == "gbm" and cell.direction == "fk" else None
            if trees is not None:
                reason += f"; boosting flattens with trees ({trees}{unit})"
        verdict = REPRODUCED if _within(ours, cell.low, cell.high, slack) else NOT
        section = "section 4.1" if cell.direction == "fk" else "section 4.2"
        what = f"{cell.what}: test {cell.metric.upper()}"
        rows.append(Row(what, section, f"{paper}{unit}", f"{value_range(ours)}{unit}", verdict, reason))
    return rows


def data_rows(e: Evidence) -> list[Row]:
    if not e.sizes:
        return []
    ours = ", ".join(f"{d}: {n:,}" for d, n in sorted(e.sizes.items()))
    paper = ", ".join(f"{d}: {e.paper_sizes[d]:,}" for d in sorted(e.sizes))
    same = all(e.paper_sizes[d] == n for d, n in e.sizes.items())
    return [
        Row(
            "collision-free samples per DoF",
            "Table 3",
            paper,
            ours,
            REPRODUCED if same else NOT,
            "by design: generation draws until each DoF holds the paper's count (a profile sets it)",
        )
    ]


def collision_rows(e: Evidence) -> list[Row]:
    """Table 7: the share of predicted IK configurations that are collision-free."""
    free = e.results[(e.results["component"] == "revalidate") & (e.results["metric"] == "collision_free")]
    rows = []
    for (dof, family), paper in PAPER_COLLISION_FREE.items():
        part = free[free["dof"] == dof]
        part = part if family is None else part[part["family"] == family]
        if part.empty:
            continue
        ours = 100 * part["value"]
        verdict = REPRODUCED if _within(ours, paper, paper, 0.5) else NOT
        who = "every family" if family is None else family
        rows.append(
            Row(
                f"IK, {dof}-DoF, {who}: collision-free predictions",
                "Table 7",
                f"{paper:g}%",
                f"{value_range(ours, 4)}%",
                verdict,
                "rule: within 0.5 percentage points; independent python-fcl check of every predicted test "
                "configuration (stage revalidate) instead of Blender",
            )
        )
    return rows


def noise_rows(e: Evidence) -> list[Row]:
    """Section 4.4: GBM test R2 at sigma 0.10 per component."""
    rows = []
    for component, (value, how) in PAPER_NOISE_R2.items():
        group = TRANSLATIONS if component == "tx" else (component,)
        ours = _test(e, 9, "fk", "gbm", group, "r2_noise0.1")
        if ours.empty:
            continue
        agrees = (ours > value - 0.005).all() if how == "above" else bool((abs(ours - value) <= 0.05).all())
        name = "translations" if component == "tx" else component
        rows.append(
            Row(
                f"FK, GBM, {name}: test R2 at noise sigma 0.10",
                "section 4.4",
                f"{how} {value:g}",
                value_range(ours),
                REPRODUCED if agrees else NOT,
                "rule: above the bound, or within 0.05 of 'about'; Gaussian noise of 0.10 training SDs on "
                "every encoded feature, mean of the draws, on a seeded subsample of the test rows "
                "(robustness.max_rows; stage robustness)",
            )
        )
    return rows


def importance_rows(e: Evidence) -> list[Row]:
    """Section 4.5: the GBM's MDI ranking of the joints."""
    if e.interpret.empty:
        return []
    mdi = e.interpret[(e.interpret["kind"] == "impurity") & (e.interpret["family"] == "gbm")]
    if mdi.empty:
        return []
    best = None
    for component, part in mdi.groupby("component"):
        values = part.set_index("joint")["value"]
        distance = float(sum(abs(values.get(j, 0.0) - v) for j, v in PAPER_MDI.items()))
        if best is None or distance < best[0]:
            best = (distance, component, values)
    distance, component, values = best
    top = values.sort_values(ascending=False).head(3)
    same_order = list(top.index) == list(PAPER_MDI)
    return [
        Row(
            "GBM: impurity importance (MDI) of the joints",
            "section 4.5",
            ", ".join(f"{j} {v:.3f}" for j, v in PAPER_MDI.items()),
            f"{component}: " + ", ".join(f"{j} {v:.3f}" for j, v in top.items()),
            REPRODUCED if same_order and distance < 0.05 else NOT,
            "rule: the same three joints in the same order, within 0.05 in sum; the paper names no pose "
            f"component, so the closest of carmkin's per-component panels ({component}) is shown",
        )
    ]


def ranking_rows(e: Evidence) -> list[Row]:
    """Section 4.1: GBM the most accurate FK family at 9-DoF, MLP + PCA next."""
    fk = e.results[
        (e.results["dof"] == 9) & (e.results["direction"] == "fk") & (e.results["split"] == "test")
    ]
    fk = fk[fk["component"].isin(TRANSLATIONS) & (fk["metric"] == "mae")]
    if fk.empty:
        return []
    order = fk.groupby("family")["value"].mean().sort_values()
    shown = ", ".join(f"{f} {v:.3g}" for f, v in order.items())
    return [
        Row(
            "FK, 9-DoF: family ranking by translation MAE",
            "section 4.1",
            "gbm first, mlp_pca second",
            shown + " mm",
            REPRODUCED if list(order.index[:2]) == ["gbm", "mlp_pca"] else NOT,
            "rule: the same first two families (mean test MAE over tx, ty, tz)",
        )
    ]


def runtime_rows(e: Evidence) -> list[Row]:
    """Section 4.7: training time of MLP + PCA against GBM, and single-sample latency."""
    rows = []
    fit = {f: _test(e, 9, "fk", f, ("runtime",), "fit_s").sum() for f in ("gbm", "mlp_pca")}
    if all(fit.values()):
        rows.append(
            Row(
                "9-DoF FK: MLP + PCA trains about 6x faster than GBM",
                "section 4.7, Table 8",
                "about 6x (GPU)",
                f"gbm {fit['gbm']:.0f} s, mlp_pca {fit['mlp_pca']:.0f} s (CPU, 2 cores, epochs capped)",
                UNTESTABLE,
                "the paper timed the MLP on a GPU and gives no epoch count; carmkin's CPU run caps them",
            )
        )
    latency = e.results[(e.results["metric"] == "latency_p99_ms") & (e.results["dof"] == 9)]
    if len(latency):
        worst = float(latency["value"].max())
        rows.append(
            Row(
                "inference below 1 ms per sample",
                "section 4.7",
                "< 1 ms",
                f"p99 over families and directions: {value_range(latency['value'])} ms",
                REPRODUCED if worst < 1.0 else NOT,
                "rule: every family's single-sample p99 below 1 ms (stage evaluate, one thread)",
            )
        )
    return rows


def closed_form_rows(e: Evidence) -> list[Row]:
    """Section 4.3: closed-form solvers 'computationally prohibitive' in redundant workspaces."""
    summary = e.baseline.get(9)
    if not summary:
        return []
    analytic = summary["ik"]["analytic"]
    return [
        Row(
            "closed-form IK is computationally prohibitive at high DoF",
            "section 4.3",
            "(qualitative: ML extends the analytic baseline where closed forms become prohibitive)",
            f"analytic IK at 9-DoF: {100 * analytic['success']:.2f}% of test poses, p50 "
            f"{analytic['time_us_p50']:.0f} us",
            NOT,
            "carmkin's closed-form IK with its redundancy rule (stage baseline) solves the 9-DoF test poses "
            "exactly, faster than any learned family predicts them",
        )
    ]


def pca_rows(e: Evidence) -> list[Row]:
    """Section 4.1: PCA improves the MLP's angular variance modelling."""
    if e.pca.empty:
        return []
    fk9 = e.pca[(e.pca["dof"] == 9) & (e.pca["direction"] == "fk")]
    with_pca, without = (_test(e, 9, "fk", f, ROTATIONS, "r2") for f in ("mlp_pca", "mlp"))
    if fk9.empty or with_pca.empty or without.empty:
        return []
    row = fk9.iloc[0]
    keeps_all = int(row["kept_uniform"]) == int(row["inputs"])
    return [
        Row(
            "PCA improves the MLP's rotation R2",
            "section 4.1",
            "0.23-0.37 with PCA, 0.25-0.35 without",
            f"{value_range(with_pca)} with PCA, {value_range(without)} without",
            UNTESTABLE if keeps_all else (REPRODUCED if with_pca.mean() > without.mean() else NOT),
            f"PCA at the configured share keeps {int(row['kept_uniform'])} of {int(row['inputs'])} "
            "standardized "
            f"9-DoF FK inputs on carmkin's uniform joints ({int(row['kept_lattice'])} on a lattice): "
            + (
                "with every component kept it is a rotation of the inputs, so it cannot help here"
                if keeps_all
                else "it reduces the inputs"
            ),
        )
    ]


def clinical_rows(e: Evidence) -> list[Row]:
    """The abstract: 'clinical assessment through simulated X-ray generation' (stage assess)."""
    if not e.assess:
        return []
    dof = max(e.assess)
    summary = e.assess[dof]

    def best(direction: str) -> tuple[str, dict]:
        learned = {f: n for f, n in summary.get(direction, {}).items() if f != "exact_ik"}
        family = min(learned, key=lambda f: learned[f]["isocentre_mm_median"])
        return family, learned[family]

    parts = []
    if "ik" in summary:
        family, n = best("ik")
        exact = summary["ik"]["exact_ik"]
        parts.append(
            f"{dof}-DoF IK: the best family ({family}) images the worst landmark "
            f"{n['isocentre_mm_median']:.3g} mm from the requested view at the isocentre (median; "
            f"{100 * n['within_1mm']:.1f}% of test poses within 1 mm), the exact IK "
            f"{exact['isocentre_mm_p95']:.1g} mm (p95)"
        )
    if "fk" in summary:
        family, n = best("fk")
        parts.append(f"FK as a pose prior: {family} {n['isocentre_mm_median']:.3g} mm")
    return [
        Row(
            "clinical assessment through simulated X-ray generation",
            "abstract",
            "(qualitative: no measure given)",
            "; ".join(parts),
            UNTESTABLE,
            "the paper reports no measure of its assessment; carmkin's (stage assess): landmarks (the "
            "isocentre and a 100 mm cube's corners) through each model's projection matrix against the "
            "requested view's, and DRRs of views aimed at the example patient's structures (report.md)",
        )
    ]


CHECKS = (
    data_rows,
    accuracy_rows,
    ranking_rows,
    noise_rows,
    importance_rows,
    collision_rows,
    runtime_rows,
    closed_form_rows,
    pca_rows,
    clinical_rows,
)


def claim_rows(evidence: Evidence) -> list[Row]:
    """Every claim carmkin can place, in the paper's order of sections."""
    return [row for check in CHECKS for row in check(evidence)]


def claims_lines(evidence: Evidence) -> list[str]:
    rows = claim_rows(evidence)
    counts = {v: sum(r.verdict == v for r in rows) for v in (REPRODUCED, NOT, UNTESTABLE)}
    return [
        f"{len(rows)} claims: " + ", ".join(f"{n} {v}" for v, n in counts.items()) + ".",
        "",
        "| claim | where | paper | carmkin | verdict | why (measured) |",
        "|---|---|---|---|---|---|",
        *[
            f"| {r.claim} | {r.where} | {r.paper} | {r.carmkin} | **{r.verdict}** | {r.reason} |"
            for r in rows
        ],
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
