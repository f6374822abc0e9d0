"""The paper's accuracy claims (abstract, sections 3.5.5, 3.7, 4.1-4.3), each beside carmkin's measurement
with a verdict by the rule it states (tolerances: :data:`carmkin.reporting.evidence.TOLERANCES`)."""

from __future__ import annotations

import pandas as pd

from carmkin.reporting.evidence import (
    NOT,
    PAPER_FAMILIES,
    REPRODUCED,
    UNTESTABLE,
    Evidence,
    Row,
    cells_of,
    within,
)
from carmkin.reporting.markdown import value_range
from carmkin.reporting.paper import (
    PAPER_CELLS,
    PAPER_IK_PRISMATIC,
    PAPER_SPLIT_CELLS,
    REVOLUTE_9DOF,
    ROTATIONS,
    TRANSLATIONS,
)

SECTION = {"fk": "section 4.1", "ik": "section 4.2"}


def _standardized(e: Evidence, dof, direction, family, components) -> str:
    if e.units.empty:
        return "n/a"
    part = e.units[
        (e.units["dof"] == dof)
        & (e.units["direction"] == direction)
        & (e.units["family"] == family)
        & e.units["component"].isin(components)
    ]["mae_per_sd"]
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
    """The paper's 9-DoF cells (sections 4.1 and 4.2, :data:`PAPER_CELLS` and :data:`PAPER_SPLIT_CELLS`): MAE,
    RMSE and R2 per family, component group and split. IK prismatic cells are on the joints section 4.2 lists
    (CV, CH, TV, TL, TT: it leaves out CL)."""
    rows = []
    for cell in (*PAPER_CELLS, *PAPER_SPLIT_CELLS):
        ours = cells_of(e, cell.dof, cell.direction, cell.family, cell.components, cell.metric, cell.split)
        if ours.empty:
            continue
        paper = f"{cell.low:g}" if cell.low == cell.high else f"{cell.low:g} - {cell.high:g}"
        unit = f" {cell.unit}" if cell.unit else ""
        if cell.metric == "r2":
            slack, reason = 0.005, "rule: within the paper's range (tolerance printed)"
        else:
            slack = max(0.005, 0.25 * (cell.high - cell.low))
            reason = f"rule: within the paper's range +- {slack:.3g}{unit} (tolerance range)"
            if cell.metric == "mae" and cell.split == "test":
                standardized = _standardized(e, cell.dof, cell.direction, cell.family, cell.components)
                reason += f". In standardized units (MAE / SD of the test target) carmkin's is {standardized}"
            trees = (
                _trees(e, cell.components)
                if (cell.family, cell.direction, cell.metric) == ("gbm", "fk", "mae")
                else None
            )
            if trees is not None and cell.split == "test":
                reason += f"; boosting flattens with trees ({trees}{unit})"
        if cell.direction == "ik" and set(cell.components) == set(PAPER_IK_PRISMATIC):
            reason += "; the paper's five prismatic joints (section 4.2 leaves out CL)"
        verdict = REPRODUCED if within(ours, cell.low, cell.high, slack) else NOT
        what = f"{cell.what}: {cell.split} {cell.metric.upper()}"
        rows.append(
            Row(
                what, SECTION[cell.direction], f"{paper}{unit}", f"{value_range(ours)}{unit}", verdict, reason
            )
        )
    return rows


def _best(
    e: Evidence, dof: int, direction: str, components, metric: str = "mae"
) -> tuple[str, pd.Series] | None:
    """Among the paper's families: the one with the lowest mean test ``metric`` over ``components``."""
    scores = {}
    for family in PAPER_FAMILIES:
        values = cells_of(e, dof, direction, family, components, metric)
        if len(values):
            scores[family] = values
    if not scores:
        return None
    family = min(scores, key=lambda f: scores[f].mean())
    return family, scores[family]


def abstract_rows(e: Evidence) -> list[Row]:
    """The abstract: 'sub-millimetric positional accuracy and sub-degree angular precision'."""
    dofs = sorted(set(e.results["dof"])) if len(e.results) else []
    parts, agrees = [], True
    for dof in dofs:
        position, angle = _best(e, dof, "fk", TRANSLATIONS), _best(e, dof, "fk", ROTATIONS)
        if position is None or angle is None:
            continue
        agrees &= bool((position[1] < 1.0).all() and (angle[1] < 1.0).all())
        parts.append(
            f"{dof}: {position[0]} {value_range(position[1])} mm, {angle[0]} {value_range(angle[1])} deg"
        )
    if not parts:
        return []
    return [
        Row(
            "sub-millimetric positional accuracy and sub-degree angular precision",
            "abstract",
            "< 1 mm, < 1 deg",
            "FK test MAE of the best family per DoF: " + "; ".join(parts),
            REPRODUCED if agrees else NOT,
            "rule: at every DoF the paper's most accurate family (of its seven) below 1 mm on every "
            "translation"
            " and below 1 deg on every angle (tolerance bound)",
        )
    ]


def _ranking(e: Evidence, dof: int, direction: str, components) -> tuple[pd.Series, pd.Series]:
    """Mean test MAE per family over ``components``: the paper's seven sorted, carmkin's extras apart."""
    part = e.results[
        (e.results["dof"] == dof)
        & (e.results["direction"] == direction)
        & (e.results["split"] == "test")
        & (e.results["metric"] == "mae")
        & e.results["component"].isin(components)
    ]
    means = part.groupby("family")["value"].mean().sort_values()
    return means[means.index.isin(PAPER_FAMILIES)], means[~means.index.isin(PAPER_FAMILIES)]


def ranking_rows(e: Evidence) -> list[Row]:
    """Sections 4.1 and 4.2: GBM the most accurate, MLP + PCA next (FK); GBM superior (IK)."""
    checks = (
        ("FK, 9-DoF: family ranking by translation MAE", "fk", TRANSLATIONS, ["gbm", "mlp_pca"], "mm"),
        ("FK, 9-DoF: family ranking by Euler-angle MAE", "fk", ROTATIONS, ["gbm", "mlp_pca"], "deg"),
        ("IK, 9-DoF: GBM superior (prismatic joints)", "ik", PAPER_IK_PRISMATIC, ["gbm"], "mm"),
        ("IK, 9-DoF: GBM superior (revolute joints)", "ik", REVOLUTE_9DOF, ["gbm"], "deg"),
    )
    rows = []
    for claim, direction, components, expected, unit in checks:
        ranked, extra = _ranking(e, 9, direction, components)
        if ranked.empty:
            continue
        shown = ", ".join(f"{f} {v:.3g}" for f, v in ranked.items()) + f" {unit}"
        if len(extra):
            shown += "; carmkin's own, apart: " + ", ".join(f"{f} {v:.3g}" for f, v in extra.items())
        rows.append(
            Row(
                claim,
                SECTION[direction],
                " first, ".join(expected) + (" second" if len(expected) > 1 else " first"),
                shown,
                REPRODUCED if list(ranked.index[: len(expected)]) == expected else NOT,
                f"rule: the same first {'two families' if len(expected) > 1 else 'family'} among the paper's "
                f"seven (mean test MAE over {', '.join(components)})",
            )
        )
    return rows


def identity_rows(e: Evidence) -> list[Row]:
    """Section 4.2: TT the most accurate prismatic joint and CH the least (test MAE); 'CH consistently yields
    the lowest R2' (train, validation, test)."""
    mae = cells_of(e, 9, "ik", "gbm", PAPER_IK_PRISMATIC, "mae")
    if mae.empty:
        return []
    joints = e.results.loc[mae.index, "component"]
    by_joint = pd.Series(mae.to_numpy(), index=joints.to_numpy()).sort_values()
    lowest_r2 = {}
    for split in ("train", "val", "test"):
        r2 = cells_of(e, 9, "ik", "gbm", PAPER_IK_PRISMATIC, "r2", split)
        if len(r2):
            lowest_r2[split] = e.results.loc[r2.idxmin(), "component"]
    best, worst = by_joint.index[0], by_joint.index[-1]
    ends = f"best {best} {by_joint.iloc[0]:.3g} mm, worst {worst} {by_joint.iloc[-1]:.3g} mm"
    return [
        Row(
            "IK, GBM: TT the most and CH the least accurate prismatic joint (test MAE)",
            "section 4.2",
            "best TT 2.63 mm, worst CH 4.67 mm",
            ends,
            REPRODUCED if (best, worst) == ("TT", "CH") else NOT,
            "rule: the same two joints at the ends (of the paper's five)",
        ),
        Row(
            "IK, GBM: CH consistently yields the lowest R2",
            "section 4.2",
            "CH lowest on train, validation and test",
            ", ".join(f"{s}: {j}" for s, j in lowest_r2.items()),
            REPRODUCED if set(lowest_r2.values()) == {"CH"} and len(lowest_r2) == 3 else NOT,
            "rule: CH the lowest R2 of the paper's five prismatic joints on every split",
        ),
    ]


def variant_rows(e: Evidence) -> list[Row]:
    """Section 3.5.5: the 128/64/32 network underfits; the larger network and its PCA variant do better."""
    means = {}
    for family in ("mlp_small", "mlp", "mlp_pca"):
        for split in ("train", "test"):
            values = cells_of(e, 9, "fk", family, TRANSLATIONS, "mae", split)
            if len(values):
                means[family, split] = float(values.mean())
    if len(means) < 6:
        return []
    underfits = means["mlp_small", "train"] >= 2 * means["mlp", "train"]
    better = means["mlp_pca", "test"] <= means["mlp", "test"] <= means["mlp_small", "test"]
    shown = ", ".join(
        f"{f} train {means[f, 'train']:.3g}, test {means[f, 'test']:.3g}"
        for f in ("mlp_small", "mlp", "mlp_pca")
    )
    return [
        Row(
            "networks: 128/64/32 underfits; 256/128/64 and its PCA variant do better",
            "section 3.5.5",
            "(qualitative: underfitting; significantly improved; superior)",
            f"9-DoF FK mean translation MAE (mm): {shown}",
            REPRODUCED if underfits and better else NOT,
            "rule: the small network's training MAE at least twice the larger one's (underfitting, tolerance "
            "factor), and test MAE ordered mlp_pca <= mlp <= mlp_small",
        )
    ]


def domain_rows(e: Evidence) -> list[Row]:
    """Section 3.7: predictive consistency on withheld workspace clusters (domain-level validation)."""
    rows = []
    for family in ("gbm", "mlp_pca"):
        test = cells_of(e, 9, "fk", family, TRANSLATIONS + ROTATIONS, "mae")
        domain = cells_of(e, 9, "fk", family, TRANSLATIONS + ROTATIONS, "mae", "domain_test")
        if test.empty or domain.empty:
            continue
        ratio = pd.Series(domain.to_numpy() / test.to_numpy())
        rows.append(
            Row(
                f"FK, 9-DoF, {family}: consistent on withheld workspace clusters",
                "section 3.7",
                "(qualitative: predictive consistency extended to spatially distinct regions)",
                f"domain-test MAE / random-test MAE per component: {value_range(ratio)}",
                REPRODUCED if (ratio <= 2.0).all() else NOT,
                "rule: the withheld clusters' MAE at most twice the random split's on every component "
                "(tolerance "
                "factor; stage domain)",
            )
        )
    return rows


#: The paper's DNN with PCA as one network of six outputs (section 3.5.5), its recipe uncapped; the
#: per-component networks run under carmkin's epoch cap (tuning.mlp_max_epochs) and are shown apart.
DNN_FAMILY, CAPPED_FAMILY = "mlp_pca_multi", "mlp_pca"


def network_rows(e: Evidence) -> list[Row]:
    """Sections 4.7 and 3.6: 'over 100,000 trainable parameters'; 'the consistent decline in validation
    error beyond epoch 120'."""
    if e.training.empty or "parameters" not in e.training:
        return []
    at9 = e.training[(e.training["dof"] == 9) & (e.training["direction"] == "fk")]
    nets, capped = (at9[at9["family"] == f] for f in (DNN_FAMILY, CAPPED_FAMILY))
    if nets.empty:
        return []
    parameters, best = nets["parameters"].astype(float), nets["best_epoch"].astype(float)
    run = nets["epochs"].astype(float)
    apart = ""
    if len(capped):
        apart = (
            f"; the per-component {CAPPED_FAMILY}: {value_range(capped['parameters'].astype(float), 6)} "
            f"parameters, best epoch {value_range(capped['best_epoch'].astype(float), 4)} under the cap of "
            f"{value_range(capped['epochs'].astype(float), 4)}"
        )
    return [
        Row(
            "the DNN with PCA has over 100,000 trainable parameters",
            "section 4.7",
            "> 100,000",
            f"9-DoF FK {DNN_FAMILY} (256/128/64, six outputs): {value_range(parameters, 6)}{apart}",
            REPRODUCED if (parameters > 100_000).all() else NOT,
            "rule: as stated (tolerance bound); the paper's own architecture with 5-9 inputs and 6 outputs "
            "has "
            "fewer than 45,000",
        ),
        Row(
            "the validation error still declines beyond epoch 120",
            "section 3.6",
            "best epoch beyond 120",
            f"9-DoF FK {DNN_FAMILY} (uncapped): best validation epoch {value_range(best, 4)} of "
            f"{value_range(run, 4)} run",
            REPRODUCED if (best > 120).all() else NOT,
            "rule: the network's best validation epoch after epoch 120, early stopping with the paper's "
            "patience of 30",
        ),
    ]


def pca_rows(e: Evidence) -> list[Row]:
    """Section 4.1: PCA improves the MLP's angular variance modelling."""
    if e.pca.empty:
        return []
    fk9 = e.pca[(e.pca["dof"] == 9) & (e.pca["direction"] == "fk")]
    with_pca, without = (cells_of(e, 9, "fk", f, ROTATIONS, "r2") for f in ("mlp_pca", "mlp"))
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
            NOT if analytic["success"] >= 0.999 else UNTESTABLE,
            "rule: not reproduced where carmkin's closed-form IK with its redundancy rule (stage baseline) "
            "solves 99.9% of the 9-DoF test poses or more; it times each solve beside the learned families'",
        )
    ]
