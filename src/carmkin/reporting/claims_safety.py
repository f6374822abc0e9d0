"""The paper's claims on data, robustness, importances, collisions, run time and its qualitative promises
(abstract, Table 3, sections 4.4-4.8), each beside carmkin's measurement with a verdict by the rule it
states (tolerances: :data:`carmkin.reporting.evidence.TOLERANCES`)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from carmkin.reporting.evidence import (
    BY_CONSTRUCTION,
    NOT,
    PAPER_FAMILIES,
    REPRODUCED,
    UNDECIDED,
    UNTESTABLE,
    Evidence,
    Row,
    cells_of,
    within,
)
from carmkin.reporting.markdown import value_range
from carmkin.reporting.paper import PAPER_IK_PRISMATIC, ROTATIONS, TRANSLATIONS

#: Table 7 (section 4.6): collision-free predicted IK configurations per (DoF, family) where it states them;
#: section 4.6: "the DNN with PCA maintain 100% validity even in underactuated conditions" (5 DoF).
PAPER_COLLISION_FREE = {
    (9, None): 100.0,
    (5, "ridge"): 99.48,
    (5, "rf"): 99.82,
    (5, "gbm"): 99.82,
    (5, "mlp_pca"): 100.0,
}
#: Section 4.5: MDI of the GBM's joints (the rest near 0).
PAPER_MDI = {"CL": 0.566, "TL": 0.280, "CW": 0.153}
#: Section 4.5 names no pose component; tz is the only one that depends on all three of its joints (stage
#: explain's repeats table lists each component's joints), so its panel is the one compared.
MDI_COMPONENT = "tz"
#: Section 4.4: GBM test R2 per component at each sigma ("maintained R2 > 0.98 for all sigma").
PAPER_NOISE_R2 = {
    0.1: {"rz": (0.70, "about"), "rx": (0.90, "above"), "ry": (0.90, "above"), "tx": (0.98, "above")},
    0.05: {"rx": (0.90, "above"), "ry": (0.90, "above"), "tx": (0.98, "above")},
    0.01: {"rx": (0.90, "above"), "ry": (0.90, "above"), "tx": (0.98, "above")},
}
SIGMAS = (0, 0.01, 0.05, 0.1)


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
            BY_CONSTRUCTION if same else NOT,
            "generation draws until each DoF holds the paper's count (a profile sets it): not a finding",
        )
    ]


def _noise_verdict(ours: pd.Series, spread: pd.Series, value: float, how: str) -> str:
    """``above``: every draw mean above the bound (less the paper's rounding); ``about``: within 0.05. A mean
    within one draw SD of the bound's edge is undecided."""
    if how == "above":
        margin = ours - (value - 0.005)
    else:
        margin = 0.05 - (ours - value).abs()
    if (margin.abs() <= spread).any():
        return UNDECIDED
    return REPRODUCED if (margin > 0).all() else NOT


def noise_rows(e: Evidence) -> list[Row]:
    """Section 4.4: GBM test R2 at sigma 0.01, 0.05 and 0.10 per component."""
    rows = []
    for sigma, bounds in PAPER_NOISE_R2.items():
        for component, (value, how) in bounds.items():
            group = TRANSLATIONS if component == "tx" else (component,)
            ours = cells_of(e, 9, "fk", "gbm", group, f"r2_noise{sigma:g}")
            spread = cells_of(e, 9, "fk", "gbm", group, f"r2_noise{sigma:g}_std")
            if ours.empty:
                continue
            spread = spread.reset_index(drop=True).reindex(range(len(ours)), fill_value=0.0)
            name = "translations" if component == "tx" else component
            rows.append(
                Row(
                    f"FK, GBM, {name}: test R2 at noise sigma {sigma:g}",
                    "section 4.4",
                    f"{how} {value:g}",
                    f"{value_range(ours)} (draw SD {value_range(spread, 2)})",
                    _noise_verdict(ours.reset_index(drop=True), spread, value, how),
                    "rule: above the bound less the paper's rounding, or within 0.05 of 'about' (tolerances "
                    "printed, about); undecided within one draw SD of it (tolerance draws). Gaussian noise "
                    "of "
                    "sigma training SDs on every encoded feature, mean of the draws (stage robustness)",
                )
            )
    return rows


def _curves(e: Evidence, metric: str) -> pd.DataFrame:
    """GBM 9-DoF FK test ``metric`` per component (rows) and sigma (columns)."""
    table = {}
    for sigma in SIGMAS:
        for component in TRANSLATIONS + ROTATIONS:
            values = cells_of(e, 9, "fk", "gbm", (component,), f"{metric}_noise{sigma:g}")
            if len(values):
                table.setdefault(sigma, {})[component] = float(values.iloc[0])
    return pd.DataFrame(table)


def noise_shape_rows(e: Evidence) -> list[Row]:
    """Section 4.4: rz the steepest; rx and ry negligible MAE and RMSE growth; linear, bounded growth without
    abrupt degradation."""
    r2, mae, rmse = (_curves(e, m) for m in ("r2", "mae", "rmse"))
    if r2.shape != (6, len(SIGMAS)) or mae.shape != r2.shape or rmse.shape != r2.shape:
        return []
    drop = r2[0] - r2[0.1]
    growth = {m: t[0.1] - t[0] for m, t in (("mae", mae), ("rmse", rmse))}
    negligible = all(growth[m][c] <= 0.1 * growth[m]["rz"] for m in growth for c in ("rx", "ry"))
    sigma = np.array(SIGMAS)
    fits = {}
    for component, row in mae.iterrows():
        slope, intercept = np.polyfit(sigma, row.to_numpy(), 1)
        residual = row.to_numpy() - (slope * sigma + intercept)
        total = np.sum((row.to_numpy() - row.mean()) ** 2)
        fits[component] = 1.0 - np.sum(residual**2) / total if total > 0 else 1.0
    linear = pd.Series(fits)
    return [
        Row(
            "FK, GBM: rz the steepest R2 loss under noise",
            "section 4.4",
            "rz steepest (R2 about 0.70 at sigma 0.10)",
            "R2 loss from sigma 0 to 0.10: " + ", ".join(f"{c} {v:.3g}" for c, v in drop.items()),
            REPRODUCED if drop.idxmax() == "rz" else NOT,
            "rule: rz's loss the largest of the six components",
        ),
        Row(
            "FK, GBM: rx and ry negligible MAE and RMSE growth",
            "section 4.4",
            "(qualitative: negligible)",
            "growth from sigma 0 to 0.10 (deg): "
            + "; ".join(
                f"{m.upper()} rx {g['rx']:.3g}, ry {g['ry']:.3g}, rz {g['rz']:.3g}" for m, g in growth.items()
            ),
            REPRODUCED if negligible else NOT,
            "rule: rx's and ry's growth at most a tenth of rz's, the paper's contrast",
        ),
        Row(
            "FK, GBM: linear, bounded error growth without abrupt degradation",
            "section 4.4",
            "(qualitative: linear and bounded)",
            f"R2 of a line through MAE at sigma {', '.join(f'{s:g}' for s in SIGMAS)}: {value_range(linear)}",
            REPRODUCED if (linear >= 0.95).all() else NOT,
            "rule: every component's MAE on a straight line in sigma (tolerance linear)",
        ),
    ]


def importance_rows(e: Evidence) -> list[Row]:
    """Section 4.5: the GBM's MDI ranking of the joints, on the tz panel (:data:`MDI_COMPONENT`)."""
    if e.interpret.empty:
        return []
    mdi = e.interpret[
        (e.interpret["kind"] == "impurity")
        & (e.interpret["family"] == "gbm")
        & (e.interpret["component"] == MDI_COMPONENT)
    ]
    if mdi.empty:
        return []
    values = mdi.set_index("joint")["value"]
    distance = float(sum(abs(values.get(j, 0.0) - v) for j, v in PAPER_MDI.items()))
    top = values.sort_values(ascending=False).head(3)
    return [
        Row(
            "GBM: impurity importance (MDI) of the joints",
            "section 4.5",
            ", ".join(f"{j} {v:.3f}" for j, v in PAPER_MDI.items()),
            f"{MDI_COMPONENT}: " + ", ".join(f"{j} {v:.3f}" for j, v in top.items()),
            REPRODUCED if list(top.index) == list(PAPER_MDI) and distance < 0.05 else NOT,
            "rule: the same three joints in the same order, within 0.05 in sum. The paper names no pose "
            f"component: {MDI_COMPONENT}'s panel, chosen before the comparison as the only component that "
            "depends on CL, TL and CW",
        )
    ]


def first_tree_rows(e: Evidence) -> list[Row]:
    """Figures 4 and 5: the first trees of GBM and the Random Forest split on joints such as CW and TL."""
    if e.interpret.empty:
        return []
    rows = []
    for family, figure in (("gbm", "Figure 4"), ("rf", "Figure 5")):
        splits = e.interpret[
            (e.interpret["kind"] == "first_tree")
            & (e.interpret["family"] == family)
            & (e.interpret["component"] == MDI_COMPONENT)
        ].set_index("joint")["value"]
        if splits.empty:
            continue
        used = splits[splits > 0].sort_values(ascending=False)
        listed = ", ".join(f"{j} x{int(n)}" for j, n in used.items())
        rows.append(
            Row(
                f"{family}'s first tree splits on joints such as CW and TL",
                f"section 3.5, {figure}",
                "CW, TL among the splits (depth 3)",
                f"{MDI_COMPONENT}'s first tree, depth 3: {listed}",
                REPRODUCED if {"CW", "TL"} <= set(used.index) else NOT,
                f"rule: CW and TL among the first three levels' splits ({MDI_COMPONENT}, as for the MDI; "
                "stage "
                "interpret)",
            )
        )
    return rows


def collision_rows(e: Evidence) -> list[Row]:
    """Table 7 and section 4.6: collision-free predicted IK configurations; 'slight degradation as
    dimensionality is reduced'; 'kinematically feasible' (within the joint limits)."""
    free = e.results[(e.results["component"] == "revalidate") & (e.results["metric"] == "collision_free")]
    rows = []
    for (dof, family), paper in PAPER_COLLISION_FREE.items():
        part = free[free["dof"] == dof]
        part = part[part["family"].isin(PAPER_FAMILIES)] if family is None else part[part["family"] == family]
        if part.empty:
            continue
        ours = 100 * part["value"]
        rows.append(
            Row(
                f"IK, {dof}-DoF, {'every family' if family is None else family}: collision-free predictions",
                "Table 7" if family != "mlp_pca" else "section 4.6",
                f"{paper:g}%",
                f"{value_range(ours, 4)}%",
                REPRODUCED if within(ours, paper, paper, 0.5) else NOT,
                "rule: within 0.5 percentage points (tolerance share); independent python-fcl check of every "
                "predicted test configuration (stage revalidate) instead of Blender",
            )
        )
    paper_free = free[free["family"].isin(PAPER_FAMILIES)]
    if paper_free["dof"].nunique() >= 2:
        mean = paper_free.groupby("dof")["value"].mean() * 100
        slight = mean.iloc[0] <= mean.iloc[-1] and mean.min() >= 99.0
        rows.append(
            Row(
                "IK: slight degradation of the collision-free share as the DoF is reduced",
                "section 4.6",
                "(qualitative: 100% at 9 DoF, down to 99.48% at 5)",
                "mean over the paper's families: " + ", ".join(f"{d}: {v:.2f}%" for d, v in mean.items()),
                REPRODUCED if slight else NOT,
                "rule: the lowest DoF's mean share at most the highest's, every DoF's at least 99%",
            )
        )
    feasible = e.results[(e.results["metric"] == "within_limits") & (e.results["split"] == "test")]
    feasible = feasible[feasible["family"].isin(PAPER_FAMILIES) & (feasible["component"] == "task")]
    if len(feasible):
        rows.append(
            Row(
                "IK: predicted configurations are kinematically feasible (within the joint limits)",
                "sections 4.6, 4.8",
                "(qualitative: kinematic feasibility)",
                f"raw predictions within every joint's limits: {value_range(100 * feasible['value'], 4)}%",
                REPRODUCED if within(100 * feasible["value"], 100.0, 100.0, 0.5) else NOT,
                "rule: every family at every DoF within 0.5 points of 100% (tolerance share; stage evaluate)",
            )
        )
    return rows


def runtime_rows(e: Evidence) -> list[Row]:
    """Section 4.7 and the abstract: training time, latency below 1 ms for GBM and the DNN with PCA (one
    sample and batched), latency against the analytic FK."""
    rows = []
    fit = {f: cells_of(e, 9, "fk", f, ("runtime",), "fit_s").sum() for f in ("gbm", "mlp_pca")}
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
    for kind, metric, per_sample in (
        ("single-sample p99", "latency_p99_ms", lambda v: v),
        ("batched, per sample", "throughput_per_s", lambda v: 1000.0 / v),
    ):
        values = pd.concat(
            [
                per_sample(cells_of(e, 9, d, f, ("runtime",), metric))
                for d in ("fk", "ik")
                for f in ("gbm", "mlp_pca")
            ]
        )
        if values.empty:
            continue
        rows.append(
            Row(
                f"GBM and DNN with PCA: inference below 1 ms per sample ({kind})",
                "section 4.7",
                "< 1 ms",
                f"9-DoF FK and IK: {value_range(values)} ms",
                REPRODUCED if (values < 1.0).all() else NOT,
                "rule: both families, both directions, below 1 ms (tolerance bound; stage evaluate, one "
                "thread)",
            )
        )
    analytic = e.baseline.get(9, {}).get("fk", {}).get("analytic")
    learned = pd.concat([cells_of(e, 9, "fk", f, ("runtime",), "latency_p50_ms") for f in ("gbm", "mlp_pca")])
    if analytic and len(learned):
        analytic_ms = analytic["latency_p50_us"] / 1000.0
        rows.append(
            Row(
                "real-time inference that surpasses conventional methods in computational latency (FK)",
                "abstract",
                "(qualitative: faster than conventional methods)",
                f"9-DoF FK p50: gbm and mlp_pca {value_range(learned)} ms, the analytic FK (Pinocchio) "
                f"{analytic_ms:.3g} ms",
                REPRODUCED if (learned < analytic_ms).all() else NOT,
                "rule: the learned FK faster than the closed form it learns (stages evaluate and baseline)",
            )
        )
    return rows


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


def qualitative_rows(e: Evidence) -> list[Row]:
    """The abstract's 'voxelized collision status' (a deviation) and 'data-driven trajectory planning'; the
    supplementary figures' 'tight tracking'."""
    rows = [
        Row(
            "a dataset annotated with voxelized collision status",
            "abstract",
            "voxelized collision status",
            "exact primitives and meshes (coal, checked against python-fcl): colliding, near (within "
            "robot.near_margin_mm) or free, with the clearance",
            UNTESTABLE,
            "a deviation: carmkin labels with exact distances, which a voxel grid approximates; the paper "
            "gives "
            "no voxel size to reproduce",
        )
    ]
    ik = (
        e.results
        if e.results.empty
        else e.results[
            (e.results["dof"] == 9)
            & (e.results["direction"] == "ik")
            & (e.results["split"] == "test")
            & (e.results["metric"] == "mae")
            & e.results["family"].isin(PAPER_FAMILIES)
            & e.results["component"].isin(PAPER_IK_PRISMATIC)
        ]
    )
    if len(ik):
        means = ik.groupby("family")["value"].mean().sort_values()
        rows.append(
            Row(
                "predicted against true of 100 test samples, every joint at 9 DoF: tight tracking",
                "section 4.1, Supplementary S1-S7",
                "(qualitative: tight tracking)",
                "report.md draws the same figure per family (the same 100 seeded test rows); test MAE over "
                "the prismatic joints: " + ", ".join(f"{f} {v:.3g} mm" for f, v in means.items()),
                UNTESTABLE,
                "a figure's 'tight tracking' has no measure; the errors it shows are the section 4.2 rows",
            )
        )
    tours = {d: p["tour"] for d, p in sorted(e.plan.items()) if "tour" in p}
    if tours:
        shown = ", ".join(
            f"{d}: {100 * (t['planned'] + t['direct']):.0f}% of {t['segments']} segments"
            for d, t in tours.items()
        )
        rows.append(
            Row(
                "data-driven trajectory planning in multi-DoF C-arm systems",
                "abstract",
                "(qualitative: viability demonstrated)",
                f"the named-view tour moved without touching the table (stage plan): {shown}",
                UNTESTABLE,
                "the paper plans no trajectory with its models; carmkin plans with the exact IK and OMPL "
                "(docs/planning.md), so the learned models' planning is not measured",
            )
        )
    return rows
