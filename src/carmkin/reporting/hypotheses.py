"""``reports/results.md``'s hypotheses for the headline gap, each with its measurement (stage ``explain``)
and its outcome by a stated rule: ``held``, ``failed`` or ``cannot show here``. Only what was measured is
stated. A row's number is its family of hypotheses: 1 clinical views, 2 lattices, 3 narrow targets, 4
trajectories, 5 partial repeats, 6 units and scaling, 7 the robot (stated, not measured here); the rest
(PCA, trees, booster) the first round's."""

from __future__ import annotations

import pandas as pd

from carmkin.reporting.evidence import within
from carmkin.reporting.markdown import value_range
from carmkin.reporting.paper import (
    PAPER_CELLS,
    PAPER_IK_PRISMATIC,
    PAPER_IK_PRISMATIC_MAE,
    PAPER_IK_R2,
    PRISMATIC_9DOF,
    REVOLUTE_9DOF,
    ROTATIONS,
    TRANSLATIONS,
    paper_mae_rmse_ratios,
)

HELD, FAILED, CANNOT = "held", "failed", "cannot show here"
JOINTS_9DOF = REVOLUTE_9DOF + PRISMATIC_9DOF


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
        "6. the paper's GBM errors are standardized (MAE / SD of the test target), not mm and deg",
        f"carmkin's 9-DoF GBM test MAE / SD: {measured}",
        f"{outcome} (rule: every component at or below the paper's number at its two decimals; fits: {which};"
        " the prismatic IK cells, in mm up to 4.67, cannot be standardized errors)",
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
        "3. the paper's test targets spread as carmkin's (same robot, same ranges)",
        "; ".join(overlaps),
        f"{FAILED if apart else HELD} (rule: the SD interval the paper's RMSE and R2 imply overlaps "
        "carmkin's; "
        f"{len(apart)} of {len(implied)} cells do not, so those cells' numbers cannot all be errors on the "
        "same targets)",
    ]


def _cells(datasets: pd.DataFrame, dataset: str, direction: str, family: str, components, split="stratified"):
    """Test MAE (and the other columns) of one dataset's cells, indexed by component."""
    if datasets.empty:
        return datasets
    part = datasets[
        (datasets["dataset"] == dataset)
        & (datasets["split"] == split)
        & (datasets["direction"] == direction)
        & (datasets["family"] == family)
        & datasets["component"].isin(components)
    ]
    return part.set_index("component")


def lattice_row(datasets: pd.DataFrame, summary: dict) -> list[str] | None:
    """On lattice joints boosting represents the mapping exactly where the other refit families (neighbours,
    bagging) cannot."""
    families = list(dict.fromkeys(datasets["family"])) if len(datasets) else []
    if "gbm" not in families or "lattice" not in set(datasets["dataset"]):
        return None
    ratio = {}
    for family in families:
        components = TRANSLATIONS + ROTATIONS
        lattice, uniform = (
            _cells(datasets, d, "fk", family, components)["mae"] for d in ("lattice", "uniform")
        )
        ratio[family] = lattice / uniform
    others = [f for f in ratio if f != "gbm"]
    held = bool((ratio["gbm"] < 0.1).all() and all((ratio[f] > 0.1).all() for f in others))
    distances = ", ".join(
        f"{name} median {summary[name]['nearest_train_test_stratified']['median']:.3g} "
        f"({summary[name]['nearest_train_test_stratified']['duplicates']} duplicates)"
        for name in ("lattice", "uniform")
        if name in summary
    )
    measured = "FK test MAE, lattice / uniform: " + ", ".join(
        f"{f} {value_range(r, 2)}" for f, r in ratio.items()
    )
    measured += f"; nearest training row of a test row (joints): {distances}"
    rule = "rule: gbm's error at least 10x lower on the lattice in every component"
    rule += ", the other refit families' not" if others else ""
    return [
        "2. joints on a regular lattice: boosting's axis-aligned splits fit the mapping exactly, others' not",
        measured,
        f"{HELD if held else FAILED} ({rule})",
    ]


def _listing(cells: pd.DataFrame, digits: int = 2) -> str:
    return ", ".join(f"{c} {v:.{digits}g}" for c, v in cells["mae"].items())


def clinical_row(datasets: pd.DataFrame) -> list[str] | None:
    """Hypothesis 1: joints on clinical views (a few standard angles, whole degrees, 1 cm steps) give the
    paper's exact GBM cells."""
    angles, translations = (_cells(datasets, "clinical", "fk", "gbm", c) for c in (ROTATIONS, TRANSLATIONS))
    if angles.empty or translations.empty:
        return None
    held = bool((angles["mae"] < 0.005).all() and (translations["mae"] <= 0.07).all())
    parts = []
    directions = set(datasets[datasets["dataset"] == "clinical"]["direction"])
    for family in dict.fromkeys(datasets["family"]):
        for dataset in ("clinical", "uniform"):
            cells = {
                d: _cells(datasets, dataset, d, family, TRANSLATIONS + ROTATIONS + JOINTS_9DOF)
                for d in ("fk", "ik")
                if d in directions
            }
            listed = [f"{d.upper()} {_listing(c)}" for d, c in cells.items() if len(c)]
            parts.append(f"{family} {dataset}: " + "; ".join(listed))
    return [
        "1. joints on clinical views (CT 4 values, CO 5, CW whole degrees, prismatic 1 cm steps) give the "
        "paper's exact GBM cells",
        "test MAE (mm, deg), the paper's size and split: " + "; ".join(parts),
        f"{HELD if held else FAILED} (rule: gbm's FK angles print 0.00 deg and its translations are within "
        "the paper's 0.07 mm on the clinical-view data)",
    ]


def gimbal_row(datasets: pd.DataFrame, summary: dict) -> list[str] | None:
    """Hypothesis 2: the lattice's angle errors come from its tilts at the xyz gimbal lock."""
    corner, centred = (_cells(datasets, d, "fk", "gbm", ROTATIONS) for d in ("lattice", "lattice_centred"))
    if corner.empty or centred.empty:
        return None
    lowered = centred["mae"].loc[["rx", "rz"]] / corner["mae"].loc[["rx", "rz"]]
    exact = []
    for name in ("lattice", "lattice_centred"):
        fk = _cells(datasets, name, "fk", "gbm", TRANSLATIONS + ROTATIONS)
        exact += [f"{c} {v:.2g} ({name})" for c, v in fk["mae"].items() if v < 0.01]
    shares = ", ".join(f"{n} {100 * summary[n]['gimbal_share']:.0f}%" for n in ("lattice", "lattice_centred"))
    measured = (
        f"gbm FK test MAE (deg), lattice with the limits: {_listing(corner)}; centred: {_listing(centred)}"
    )
    measured += f"; free samples with CT at +-90 deg: {shares}; exact (below 0.01 mm or deg): "
    measured += ", ".join(exact) or "none"
    return [
        "2. the lattice's rx and rz errors are its tilts at the xyz gimbal lock",
        measured,
        f"{HELD if (lowered <= 0.1).all() else FAILED} (rule: the centred lattice lowers gbm's rx and rz MAE "
        "at least 10x)",
    ]


def narrow_row(datasets: pd.DataFrame) -> list[str] | None:
    """Hypothesis 3: joints in sub-ranges of the spread the paper implies give its IK prismatic cells."""
    narrow, uniform = (_cells(datasets, d, "ik", "gbm", PAPER_IK_PRISMATIC) for d in ("narrow", "uniform"))
    if narrow.empty:
        return None
    mae_ok = within(
        narrow["mae"], *PAPER_IK_PRISMATIC_MAE, 0.25 * (PAPER_IK_PRISMATIC_MAE[1] - PAPER_IK_PRISMATIC_MAE[0])
    )
    r2_ok = within(narrow["r2"], *PAPER_IK_R2, 0.005)
    measured = (
        f"gbm IK, {' '.join(PAPER_IK_PRISMATIC)}: narrow MAE {value_range(narrow['mae'])} mm, R2 "
        f"{value_range(narrow['r2'], 2)}, target SD {value_range(narrow['sd'])} mm; uniform MAE "
        f"{value_range(uniform['mae'])} mm, R2 {value_range(uniform['r2'], 2)}, SD "
        f"{value_range(uniform['sd'])} mm"
    )
    return [
        "3. narrow joint sub-ranges (target SD 10 mm, within the 5.5-17.8 mm the paper implies) give its IK "
        "prismatic cells",
        measured,
        f"{HELD if mae_ok and r2_ok else FAILED} (rule: MAE within the paper's 2.63-4.67 mm +- 0.51 and R2 "
        "within its 0.61-0.88 on every joint)",
    ]


def trajectories_row(datasets: pd.DataFrame, summary: dict) -> list[str] | None:
    """Hypothesis 4: trajectory rows split at random give the paper's near-zero FK errors."""
    random, segments = (
        _cells(datasets, "trajectories", "fk", "gbm", TRANSLATIONS, split)
        for split in ("stratified", "segments")
    )
    if random.empty or segments.empty:
        return None
    uniform = _cells(datasets, "uniform", "fk", "gbm", TRANSLATIONS)
    near = {
        s: summary["trajectories"][f"nearest_train_test_{s}"]["median"] for s in ("stratified", "segments")
    }
    optimism = float((segments["mae"] / random["mae"]).mean())
    measured = (
        f"gbm FK test MAE (mm), random split: {_listing(random, 3)}; split by segment: "
        f"{_listing(segments, 3)} "
        f"({optimism:.1f}x the random split's); uniform data: {_listing(uniform, 3)}; nearest training row "
        f"of a test row (joints, median): random {near['stratified']:.3g}, by segment {near['segments']:.3g}"
    )
    return [
        "4. trajectory rows (minimum-jerk motions, sequentially indexed) split at random give the paper's "
        "near-zero errors",
        measured,
        f"{HELD if (random['mae'] <= 0.07).all() else FAILED} (rule: the random split's translations within "
        "the paper's 0.07 mm; the split by segment measures how optimistic the random one is)",
    ]


def repeats_row(repeats: pd.DataFrame, datasets: pd.DataFrame) -> list[str] | None:
    """Hypothesis 5: test rows that repeat a training row in the joints a component depends on explain the
    exact cells (which the full-row duplicate check cannot see)."""
    if repeats.empty or datasets.empty:
        return None
    part = repeats[(repeats["split"] == "stratified") & (repeats["component"] != "all")]
    exceptions, listed = [], []
    for name, rows in part.groupby("dataset", sort=False):
        fk = _cells(datasets, name, "fk", "gbm", TRANSLATIONS + ROTATIONS)["mae"]
        shares = rows.set_index("component")["test_repeats"]
        listed.append(f"{name}: " + ", ".join(f"{c} {100 * v:.0f}%" for c, v in shares.items()))
        for component, share in shares.items():
            if component not in fk:  # no FK refit on this dataset: its shares are listed, not judged
                continue
            exact = bool(fk[component] <= 0.01)
            if (share >= 0.9) != exact and (share >= 0.9 or share < 0.1):
                exceptions.append(f"{name} {component}")
    whole = repeats[(repeats["split"] == "stratified") & (repeats["component"] == "all")]
    measured = "test rows repeating a training row in the joints a pose component depends on: " + "; ".join(
        listed
    )
    measured += "; in every joint: " + ", ".join(
        f"{r.dataset} {100 * r.test_repeats:.0f}%" for r in whole.itertuples()
    )
    return [
        "5. repeats of the joints a component depends on (not of the whole row) give exact cells",
        measured,
        f"{FAILED if exceptions else HELD} (rule: gbm's FK MAE is below 0.01 mm or deg exactly where 90% or "
        "more of the test rows repeat, not where fewer than 10% do; exceptions: "
        f"{', '.join(exceptions) or 'none'})",
    ]


def printed_row(units: pd.DataFrame, column: str) -> list[str] | None:
    """Hypothesis 6: the paper printed SI errors (m, rad) or errors of targets scaled to [0, 1] as mm and
    deg: carmkin's cells so converted, at two decimals, against the paper's printed numbers."""
    if units.empty:
        return None
    fits, misses = [], []
    for cell in PAPER_CELLS:
        if cell.metric != "mae":
            continue
        ours = units[
            (units["dof"] == cell.dof)
            & (units["direction"] == cell.direction)
            & (units["family"] == cell.family)
            & units["component"].isin(cell.components)
        ][column].round(2)
        if ours.empty:
            continue
        (fits if within(ours, cell.low, cell.high, 0.005) else misses).append(
            f"{cell.what} ({value_range(ours, 2)})"
        )
    what = {"mae_si": "in SI (m, rad)", "mae_per_range": "scaled to [0, 1] (MAE / range of the test target)"}
    return [
        f"6. the paper's errors are {what[column]}, printed as mm and deg",
        f"carmkin's test MAE so converted, at two decimals: fits {len(fits)} of {len(fits) + len(misses)} "
        f"cells: {', '.join(fits) or 'none'}; cannot fit {', '.join(misses) or 'none'}",
        f"{HELD if not misses else FAILED} (rule: every MAE cell within the paper's printed range at two "
        "decimals)",
    ]


def signed_row(datasets: pd.DataFrame) -> list[str] | None:
    """Hypothesis 6: the paper's "MAE" is a mean signed residual. Its MAE / RMSE ratios say not."""
    uniform = datasets[(datasets["dataset"] == "uniform") & (datasets["split"] == "stratified")]
    if uniform.empty:
        return None
    paper = pd.Series(paper_mae_rmse_ratios())
    absolute, signed = uniform["mae"] / uniform["rmse"], uniform["bias"].abs() / uniform["rmse"]
    is_absolute = within(paper, absolute.min(), absolute.max(), 0.0)
    is_signed = within(paper, signed.min(), signed.max(), 0.0)
    outcome = HELD if is_signed and not is_absolute else FAILED if is_absolute and not is_signed else CANNOT
    return [
        "6. the paper's MAE is a mean signed residual",
        f"MAE / RMSE: paper {value_range(paper, 2)} (its mm cells with both); carmkin's uniform test cells "
        f"{value_range(absolute, 2)} (the Gaussian's sqrt(2/pi) = 0.80), abs(mean signed error) / RMSE "
        f"{value_range(signed, 2)}",
        f"{outcome} (rule: the paper's ratios lie in carmkin's abs(mean signed error) / RMSE range and not "
        "in its MAE / RMSE range; the reverse fails it)",
    ]


def robot_row() -> list[str]:
    """Hypothesis 7, stated: carmkin's robot is the paper's."""
    return [
        "7. carmkin models a different robot from the paper's",
        "carmkin's FK equals an independent build of the authors' public 9-DoF URDF within 1e-5 mm (measured "
        "outside the project; not re-measured by this run)",
        f"{FAILED} (stated from that measurement, not a measurement of this run)",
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
    drawn = summary.get("datasets", {})
    datasets = tables["datasets"]
    rows = [
        clinical_row(datasets),
        lattice_row(datasets, drawn),
        gimbal_row(datasets, drawn),
        implied_row(tables["implied_sd"]),
        narrow_row(datasets),
        trajectories_row(datasets, drawn),
        repeats_row(tables["repeats"], datasets),
        units_row(tables["units"]),
        printed_row(tables["units"], "mae_si"),
        printed_row(tables["units"], "mae_per_range"),
        signed_row(datasets),
        robot_row(),
        pca_row(tables["pca"]),
        trees_row(tables["trees"]),
        boosters_row(tables["boosters"], summary),
    ]
    return [
        "| hypothesis | measured (stage explain) | outcome |",
        "|---|---|---|",
        *[f"| {a} | {b} | {c} |" for a, b, c in (r for r in rows if r)],
    ]
