"""``reports/results.md``'s hypotheses for the headline gap, each with its measurement (stage ``explain``)
and its outcome by a stated rule: ``held``, ``failed`` or ``cannot show here``. Only what was measured is
stated."""

from __future__ import annotations

import pandas as pd

from carmkin.reporting.markdown import value_range
from carmkin.reporting.paper import PRISMATIC_9DOF, REVOLUTE_9DOF, ROTATIONS, TRANSLATIONS

HELD, FAILED, CANNOT = "held", "failed", "cannot show here"


def _units(units: pd.DataFrame, direction: str, components) -> pd.Series:
    part = units[(units["dof"] == 9) & (units["direction"] == direction) & (units["family"] == "gbm")]
    return part[part["component"].isin(components)]["mae_per_sd"]


def units_row(units: pd.DataFrame) -> list[str] | None:
    """The paper's GBM errors are standardized (MAE / SD), not mm and degrees."""
    groups = {
        "FK translations (paper 0-0.07)": (_units(units, "fk", TRANSLATIONS), 0.07),
        "FK angles (paper 0)": (_units(units, "fk", ROTATIONS), 0.005),
        "IK revolute (paper 0.00)": (_units(units, "ik", REVOLUTE_9DOF), 0.005),
        "IK prismatic (paper 2.63-4.67 mm)": (_units(units, "ik", PRISMATIC_9DOF), 0.005),
    }
    if any(values.empty for values, _ in groups.values()):
        return None
    fits = {name: bool((values <= bound).all()) for name, (values, bound) in groups.items()}
    measured = "; ".join(f"{name}: {value_range(values, 2)}" for name, (values, _) in groups.items())
    outcome = HELD if all(fits.values()) else FAILED
    which = ", ".join(name.split(" (")[0] for name, ok in fits.items() if ok) or "none"
    return [
        "the paper's GBM errors are standardized (MAE / SD of the test target), not mm and deg",
        f"carmkin's 9-DoF GBM test MAE / SD: {measured}",
        f"{outcome} (rule: every component at or below the paper's number at its two decimals; fits: {which};"
        " "
        "the prismatic IK cells, in mm up to 4.67, cannot be standardized errors)",
    ]


def implied_row(implied: pd.DataFrame) -> list[str] | None:
    """The paper's test targets spread as carmkin's (checked through the SD its RMSE and R2 imply)."""
    if implied.empty:
        return None
    overlaps = [
        f"{r.cell}: paper {r.paper_sd_low:.3g}-{r.paper_sd_high:.3g}, carmkin {r.carmkin_sd_low:.3g}-"
        f"{r.carmkin_sd_high:.3g} {r.unit}"
        for r in implied.itertuples()
    ]
    apart = [
        r
        for r in implied.itertuples()
        if r.paper_sd_high < r.carmkin_sd_low or r.paper_sd_low > r.carmkin_sd_high
    ]
    return [
        "the paper's test targets spread as carmkin's (same robot, same ranges)",
        "; ".join(overlaps),
        f"{FAILED if apart else HELD} (rule: the SD interval the paper's RMSE and R2 imply overlaps "
        "carmkin's; "
        f"{len(apart)} of {len(implied)} cells do not, so those cells' numbers cannot all be errors on the "
        "same "
        "targets)",
    ]


def lattice_row(lattice: pd.DataFrame, summary: dict) -> list[str] | None:
    """On lattice joints boosting represents the mapping exactly where the other refit families (neighbours,
    bagging) cannot."""
    fk = lattice[lattice["direction"] == "fk"] if len(lattice) else lattice
    if fk.empty or "gbm" not in set(fk["family"]):
        return None
    ratio = {}
    for family, rows in fk.groupby("family", sort=False):
        part = rows.pivot_table(index="component", columns="sampling", values="mae")
        ratio[family] = part["lattice"] / part["uniform"]
    others = [f for f in ratio if f != "gbm"]
    held = bool((ratio["gbm"] < 0.1).all() and all((ratio[f] > 0.1).all() for f in others))
    nearest = summary.get("nearest_train_test", {})
    distances = ", ".join(
        f"{k} median {v['median']:.3g} ({v['duplicates']} duplicates)" for k, v in nearest.items()
    )
    measured = "FK test MAE, lattice / uniform: " + ", ".join(
        f"{f} {value_range(r, 2)}" for f, r in ratio.items()
    )
    measured += f"; nearest training row of a test row (joints): {distances}"
    rule = "rule: gbm's error at least 10x lower on the lattice in every component"
    rule += ", the other refit families' not" if others else ""
    return [
        "joints on a regular lattice: boosting's axis-aligned splits fit the mapping exactly, others' not",
        measured,
        f"{HELD if held else FAILED} ({rule})",
    ]


def pca_row(pca: pd.DataFrame) -> list[str] | None:
    """PCA at the paper protocol's share can reduce the inputs."""
    if pca.empty:
        return None
    reduced = pca[pca["kept_uniform"] < pca["inputs"]]
    on_lattice = pca[pca["kept_lattice"] < pca["inputs"]]
    measured = f"cells (DoF, direction) whose inputs PCA reduces: {len(reduced)} of {len(pca)} on carmkin's "
    measured += f"uniform data, {len(on_lattice)} on lattice joints"
    return ["PCA helps the MLP by reducing its inputs", measured, CANNOT if reduced.empty else HELD]


def trees_row(trees: pd.DataFrame) -> list[str] | None:
    """More trees close the gap to the paper's 0-0.07 mm."""
    if trees.empty:
        return None
    most = trees[(trees["trees"] == trees["trees"].max()) & trees["component"].isin(TRANSLATIONS)]
    test, train = (most[most["subset"] == s]["mae"] for s in ("test", "train"))
    return [
        "GBM's gap is too few trees",
        f"{int(trees['trees'].max())} trees, FK translations: test {value_range(test)} mm, train "
        f"{value_range(train)} mm",
        f"{FAILED if (test > 0.07).any() else HELD} (rule: test MAE within the paper's 0.07 mm, most trees)",
    ]


def boosters_row(boosters: pd.DataFrame, summary: dict) -> list[str] | None:
    """carmkin's booster is the paper's exact-split GradientBoostingRegressor, within the seed spread."""
    if boosters.empty:
        return None
    within = int(boosters["within_spread"].sum())
    own = next(c[: -len("_mean")] for c in boosters.columns if c.endswith("_mean") and c != "exact_mean")
    relative = (boosters["mean_difference"] / boosters["exact_mean"]).max()
    measured = f"{own} against the exact booster, FK and IK, every component: the mean test MAEs differ by"
    measured += f" at most the seed std on {within} of {len(boosters)} (largest difference {relative:.1%} of"
    measured += f" the exact booster's MAE; {summary['booster_rows']} training rows,"
    measured += f" {summary['booster_seeds']} seeds)"
    outcome = HELD if within == len(boosters) else FAILED
    return [f"{own} stands in for the paper's booster", measured, f"{outcome} (rule: every component within)"]


def hypothesis_lines(tables: dict[str, pd.DataFrame], summary: dict) -> list[str]:
    rows = [
        units_row(tables["units"]),
        implied_row(tables["implied_sd"]),
        lattice_row(tables["lattice"], summary.get("lattice", {})),
        pca_row(tables["pca"]),
        trees_row(tables["trees"]),
        boosters_row(tables["boosters"], summary),
    ]
    return [
        "| hypothesis | measured (stage explain) | outcome |",
        "|---|---|---|",
        *[f"| {a} | {b} | {c} |" for a, b, c in (r for r in rows if r)],
    ]
