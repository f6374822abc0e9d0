"""``reports/results.md`` sections from the ``headline`` stage and the tuning record: the paper's headline
cells three ways (the paper; carmkin under the paper's protocol, mean +- std over seeds; carmkin's own
encodings), the values hyperparameters beside the paper's reported ones, and measured explanations."""

from __future__ import annotations

import json

import pandas as pd

from carmkin.reporting.markdown import value_range
from carmkin.reporting.paper import PAPER_CELLS


def _mean_std(values: pd.DataFrame) -> str:
    """'mean +- std' over seeds of the cell's range ends (the per-seed min and max over components)."""
    per_seed = values.groupby("seed")["value"].agg(["min", "max"])
    if per_seed.empty:
        return "n/a"
    parts = []
    for end in ("min", "max"):
        v = per_seed[end]
        parts.append(f"{v.mean():.3g} +- {v.std(ddof=1):.2g}" if len(v) > 1 else f"{v.mean():.3g}")
    return parts[0] if parts[0] == parts[1] else f"{parts[0]} to {parts[1]}"


def headline_lines(cells: pd.DataFrame) -> list[str]:
    """The paper's cells of the headline families beside carmkin's (paper protocol over seeds; own
    encodings on the same data, split and hyperparameters)."""
    seeds = sorted(cells.loc[cells["variant"] == "seed", "seed"].unique())
    over = (
        f"over {len(seeds)} split and model seeds ({', '.join(map(str, seeds))}): the mean +- std over seeds "
        "of each seed's lowest and of its highest component"
        if len(seeds) > 1
        else f"with one split and model seed ({seeds[0]}): its lowest and its highest component"
    )
    lines = [
        f"Test split; carmkin with the paper's protocol {over}; carmkin's own encodings (sin/cos joints, "
        "rotation matrices) on the first seed's data, split and hyperparameters.",
        "",
        "| cell | metric | paper | carmkin, paper protocol | carmkin, own encodings |",
        "|---|---|---|---|---|",
    ]
    for cell in PAPER_CELLS:
        part = cells[(cells["dof"] == cell.dof) & (cells["direction"] == cell.direction)]
        part = part[(part["family"] == cell.family) & (part["metric"] == cell.metric)]
        part = part[part["component"].isin(cell.components)]
        if part.empty:
            continue
        own = part[part["variant"] == "own_encoding"]["value"]
        start, unit = cell.row_start()
        lines.append(
            f"{start} {_mean_std(part[part['variant'] == 'seed'])}{unit} | {value_range(own)}{unit} |"
        )
    return lines


def _group(direction: str, component: str) -> str:
    if direction == "fk":
        return "translations" if component.startswith("t") else "rotations"
    return "revolute" if component in ("CW", "CT", "CO") else "prismatic"


def optima_lines(optima: pd.DataFrame, paper: dict[str, str]) -> list[str]:
    """Table 5, compact: one row per family, direction and component group, one column per DoF, each cell the
    values that differ between the family's models (with how many components chose each, and the kinds of
    their sources: ``paper``, ``tuned``, ``carmkin``); then, per family, the values every one of its models
    shares (with their sources) and what the paper reports (``paper``: family -> the sources of its
    ``paper:`` entries in conf/model/)."""
    optima = optima.assign(
        group=[_group(d, c) for d, c in zip(optima["direction"], optima["component"])],
        values=optima["hyperparameters"].map(json.loads),
        given=optima["sources"].map(json.loads),
    )
    dofs = sorted(optima["dof"].unique())
    lines = [
        "| family | direction | components | " + " | ".join(f"{d} DoF" for d in dofs) + " |",
        "|---|---|---|" + "---|" * len(dofs),
    ]
    shared = {}
    for family, models in optima.groupby("family", sort=False):
        values = {
            k: {json.dumps(c.get(k), sort_keys=True) for c in models["values"]}
            for k in models["values"].iloc[0]
        }
        varying = {k for k, seen in values.items() if len(seen) > 1 or len(models) == 1}
        shared[family] = {k: models["given"].iloc[0][k] for k in sorted(set(values) - varying)}
        if not varying:
            continue
        for (direction, group), rows in models.groupby(["direction", "group"], sort=False):
            cells = []
            for dof in dofs:
                part = rows[rows["dof"] == dof]
                shown: dict[str, int] = {}
                kinds = set()
                for values, given in zip(part["values"], part["given"]):
                    key = ", ".join(f"{k} {values[k]}" for k in sorted(values) if k in varying)
                    shown[key] = shown.get(key, 0) + 1
                    kinds |= {given[k]["source"].split(":")[0] for k in values if k in varying}
                text = "; ".join(f"{key} (x{n})" for key, n in shown.items())
                cells.append(f"{text} [{', '.join(sorted(kinds))}]" if shown else "")
            lines.append(f"| {family} | {direction} | {group} | " + " | ".join(cells) + " |")
    lines.append("")
    for family, values in shared.items():
        by_source: dict[str, list[str]] = {}
        for k, v in values.items():
            by_source.setdefault(v["source"], []).append(f"{k} {v.get('value', v.get('search'))}")
        same = "; ".join(f"{', '.join(keys)} ({source})" for source, keys in by_source.items())
        reported = paper.get(family)
        parts = [f"every model: {same}" if same else "", f"the paper: {reported}" if reported else ""]
        if any(parts):
            lines.append(f"- `{family}`: " + "; ".join(p for p in parts if p))
    return lines


def explanation_lines(cells: pd.DataFrame, trees: pd.DataFrame, split_summary: dict | None) -> list[str]:
    """Measured reasons behind the cells: error against trees, the leakage check, encodings, epoch cap."""
    lines: list[str] = []
    if len(trees):
        lines += [
            "**Gradient boosting's error against its number of trees** (stage `headline`, test MAE of the "
            "trained models' first k trees; figure `reports/figures/headline_gbm_trees_dof9.png`):",
            "",
            "| direction | component | trees: MAE |",
            "|---|---|---|",
        ]
        for (direction, component), part in trees.groupby(["direction", "component"], sort=False):
            unit = part["unit"].iloc[0]
            points = ", ".join(f"{int(k)}: {v:.3g}" for k, v in zip(part["trees"], part["mae"]))
            lines.append(f"| {direction} | {component} ({unit}) | {points} |")
        lines.append("")
    if split_summary:
        near = split_summary["nearest_train"]
        lines += [
            f"**Leakage check** (stage `split`, {split_summary['dof']}-DoF): distance from each row to its "
            "nearest training row, standardized on train; a test set leaking training rows would sit "
            "closer than the validation set does.",
            "",
            "| features | subset | exact duplicates | p5 | median | p95 |",
            "|---|---|---|---|---|---|",
        ]
        for features, subsets in near.items():
            for subset, d in subsets.items():
                lines.append(
                    f"| {features} | {subset} | {d['duplicates']} | {d['p5']:.3g} | {d['median']:.3g} | "
                    f"{d['p95']:.3g} |"
                )
        lines.append("")
    overall = cells[(cells["component"] == "overall") & (cells["metric"] == "mae")]
    capped = overall[overall["variant"].str.startswith("epochs") | (overall["variant"] == "uncapped")]
    if len(capped):
        lines += [
            "**The MLP epoch cap** (stage `headline`): the larger DoFs' cap applied at "
            f"{int(capped['dof'].iloc[0])}-DoF, beside the uncapped recipe (test overall MAE; epochs run, "
            "the most over components).",
            "",
            "| direction | family | uncapped | capped |",
            "|---|---|---|---|",
        ]
        for (direction, family), part in capped.groupby(["direction", "family"], sort=False):
            row = {v: (r["value"], r["epochs_max"]) for v, r in part.set_index("variant").iterrows()}
            cap = next(v for v in row if v.startswith("epochs"))
            lines.append(
                f"| {direction} | {family} | {row['uncapped'][0]:.3g} ({int(row['uncapped'][1])} epochs) | "
                f"{row[cap][0]:.3g} ({int(row[cap][1])} epochs) |"
            )
        lines.append("")
    return lines
