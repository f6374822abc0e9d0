"""``reports/results.md``'s list of where carmkin deviates from the paper's protocol: every hyperparameter
value whose source is ``carmkin`` in ``reports/tuning/optima.csv`` (with its reason), each with the cost the
pipeline measured (the epoch cap: stage headline; the booster: stage explain) or saying that none is
measured."""

from __future__ import annotations

import json
import re

import pandas as pd

NOT_MEASURED = "not measured"


def _epoch_cap_cost(cells: pd.DataFrame) -> str:
    """The headline stage's capped refits against the uncapped recipe: overall test MAE ratio range."""
    overall = cells[(cells["component"] == "overall") & (cells["metric"] == "mae")]
    capped = overall[overall["variant"].str.startswith("epochs")]
    if capped.empty:
        return NOT_MEASURED
    keys = ["dof", "direction", "family"]
    uncapped = overall[overall["variant"] == "uncapped"].set_index(keys)["value"]
    ratio = capped.set_index(keys)["value"] / uncapped.loc[capped.set_index(keys).index]
    dof, epochs = int(capped["dof"].iloc[0]), int(capped["variant"].iloc[0][len("epochs") :])
    return (
        f"at {dof} DoF, {epochs} epochs instead of the recipe multiply the test overall MAE by "
        f"{ratio.min():.2f}-{ratio.max():.2f} (stage headline, {len(ratio)} models)"
    )


def _booster_cost(boosters: pd.DataFrame) -> str:
    if boosters.empty:
        return NOT_MEASURED
    within = int(boosters["within_spread"].sum())
    relative = (boosters["mean_difference"] / boosters["exact_mean"]).max()
    return (
        f"against the exact booster: within the seed spread on {within} of {len(boosters)} components, "
        f"the mean test MAE {relative:.1%} apart at most (stage explain)"
    )


def _pca_cost(pca: pd.DataFrame) -> str:
    if pca.empty:
        return NOT_MEASURED
    kept = int((pca["kept_uniform"] == pca["inputs"]).sum())
    return f"keeps every input in {kept} of {len(pca)} cells (DoF, direction) of carmkin's data (explain)"


def deviation_lines(
    optima: pd.DataFrame, cells: pd.DataFrame, explained: dict[str, pd.DataFrame]
) -> list[str]:
    """One row per (hyperparameter, reason) with a ``carmkin`` source: the families, the values, the reason
    and the measured cost."""
    found: dict[tuple[str, str], dict] = {}
    for family, sources in zip(optima["family"], optima["sources"]):
        for key, given in json.loads(sources).items():
            if not given["source"].startswith("carmkin"):
                continue
            reason = re.sub(r"\.dof\d+", ".dofN", given["source"][len("carmkin:") :].strip())
            entry = found.setdefault((key, reason), {"families": [], "values": []})
            value = json.dumps(given.get("value", given.get("search")))
            entry["families"] += [family] if family not in entry["families"] else []
            entry["values"] += [value] if value not in entry["values"] else []
    booster = _booster_cost(explained["boosters"])
    costs = {
        "max_epochs": _epoch_cap_cost(cells),
        "booster": booster,
        "max_bin": booster,
        "n_jobs": "none: the models do not depend on it",
        "pca_variance": _pca_cost(explained["pca"]),
    }
    lines = [
        "| hyperparameter | families | carmkin's values | why | measured cost |",
        "|---|---|---|---|---|",
    ]
    for (key, reason), entry in found.items():
        families = ", ".join(f"`{f}`" for f in entry["families"])
        values = ", ".join(entry["values"])
        lines.append(f"| {key} | {families} | {values} | {reason} | {costs.get(key, NOT_MEASURED)} |")
    return lines
