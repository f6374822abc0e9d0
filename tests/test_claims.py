"""The verdicts that decide results.md's claims table and hypotheses (and the README's headline), each
branch on inputs made here by hand, the expected verdict worked out from the paper's numbers and the row's
stated rule."""

from __future__ import annotations

import pandas as pd
import pytest

from carmkin.reporting import claims, hypotheses
from carmkin.reporting.claims import BY_CONSTRUCTION, NOT, REPRODUCED, UNDECIDED, UNTESTABLE, Evidence
from carmkin.reporting.hypotheses import CANNOT, FAILED, HELD
from carmkin.reporting.paper import PAPER_CELLS


def results(*cells) -> pd.DataFrame:
    """A results table of (dof, direction, family, component, metric, value) cells on the test split."""
    rows = [
        {
            "profile": "test",
            "dof": dof,
            "direction": direction,
            "family": family,
            "component": component,
            "split": "test",
            "metric": metric,
            "value": value,
        }
        for dof, direction, family, component, metric, value in cells
    ]
    return pd.DataFrame(rows)


EMPTY = results()


def one(rows):
    assert len(rows) == 1, rows
    return rows[0]


@pytest.mark.parametrize(("ours", "verdict"), [(7209, BY_CONSTRUCTION), (7208, NOT)])
def test_sizes_are_by_construction_only_when_every_dof_holds_the_papers_count(ours, verdict):
    row = one(claims.data_rows(Evidence(EMPTY, sizes={5: ours}, paper_sizes={5: 7209})))
    assert row.verdict == verdict and row.paper == "5: 7,209" and row.carmkin == f"5: {ours:,}"


def test_no_sizes_no_row():
    assert claims.data_rows(Evidence(EMPTY)) == []


@pytest.mark.parametrize(
    ("share", "verdict"),
    # Table 7: 9-DoF 100% for every family; rule: within 0.5 percentage points
    [(1.0, REPRODUCED), (0.996, REPRODUCED), (0.994, NOT)],
)
def test_collision_free_share_within_half_a_point_of_table_7(share, verdict):
    table = results((9, "ik", "gbm", "revalidate", "collision_free", share))
    row = one(claims.collision_rows(Evidence(table)))
    assert row.verdict == verdict and row.paper == "100%"


@pytest.mark.parametrize(
    ("rz", "verdict"),
    # section 4.4: rz "about 0.70"; rule: within 0.05
    [(0.74, REPRODUCED), (0.66, REPRODUCED), (0.76, NOT), (0.60, NOT)],
)
def test_noise_r2_about_means_within_five_hundredths(rz, verdict):
    table = results((9, "fk", "gbm", "rz", "r2_noise0.1", rz))
    row = one(claims.noise_rows(Evidence(table)))
    assert row.claim.endswith("rz: test R2 at noise sigma 0.1") and row.verdict == verdict


@pytest.mark.parametrize(
    ("rz", "std", "verdict"),
    # 0.74 is 0.01 inside "about 0.70 +- 0.05": a draw SD of 0.01 or more makes it undecided
    [(0.74, 0.009, REPRODUCED), (0.74, 0.01, UNDECIDED), (0.76, 0.02, UNDECIDED), (0.76, 0.005, NOT)],
)
def test_a_noise_verdict_within_the_draws_spread_is_undecided(rz, std, verdict):
    table = results((9, "fk", "gbm", "rz", "r2_noise0.1", rz), (9, "fk", "gbm", "rz", "r2_noise0.1_std", std))
    assert one(claims.noise_rows(Evidence(table))).verdict == verdict


@pytest.mark.parametrize(("rx", "verdict"), [(0.9, REPRODUCED), (0.896, REPRODUCED), (0.894, NOT)])
def test_noise_r2_above_allows_the_papers_rounding_only(rx, verdict):
    table = results((9, "fk", "gbm", "rx", "r2_noise0.1", rx))
    assert one(claims.noise_rows(Evidence(table))).verdict == verdict


def interpret_table(values: dict[str, float]) -> pd.DataFrame:
    return pd.DataFrame(
        [
            {"kind": "impurity", "family": "gbm", "component": "tz", "joint": j, "value": v}
            for j, v in values.items()
        ]
        # tx's panel matches the paper exactly: the verdict must not take it (the named panel is tz)
        + [
            {"kind": "impurity", "family": "gbm", "component": "tx", "joint": j, "value": v}
            for j, v in {"CL": 0.566, "TL": 0.280, "CW": 0.153}.items()
        ]
    )


@pytest.mark.parametrize(
    ("values", "verdict"),
    [
        # the paper: CL 0.566, TL 0.280, CW 0.153; rule: same top three in order, within 0.05 in sum
        ({"CL": 0.56, "TL": 0.28, "CW": 0.16, "CV": 0.0}, REPRODUCED),  # distance 0.006 + 0 + 0.007
        ({"CL": 0.54, "TL": 0.26, "CW": 0.14, "CV": 0.06}, NOT),  # distance 0.026 + 0.02 + 0.013 = 0.059
        ({"TL": 0.566, "CL": 0.280, "CW": 0.153}, NOT),  # another order
    ],
)
def test_impurity_importance_needs_the_same_order_and_values(values, verdict):
    row = one(claims.importance_rows(Evidence(EMPTY, interpret=interpret_table(values))))
    assert row.verdict == verdict


@pytest.mark.parametrize(
    ("maes", "verdict"),
    [({"gbm": 1.0, "mlp_pca": 2.0, "rf": 3.0}, REPRODUCED), ({"gbm": 1.0, "rf": 2.0, "mlp_pca": 3.0}, NOT)],
)
def test_the_fk_ranking_needs_gbm_then_mlp_pca(maes, verdict):
    maes = {**maes, "mlp_multi": 0.5}  # carmkin's own family: listed apart, never ranked
    table = results(*[(9, "fk", f, c, "mae", v) for f, v in maes.items() for c in ("tx", "ty", "tz")])
    row = one(claims.ranking_rows(Evidence(table)))
    assert row.verdict == verdict and row.carmkin.endswith("carmkin's own, apart: mlp_multi 0.5")


@pytest.mark.parametrize(("p99", "verdict"), [(0.99, REPRODUCED), (1.0, NOT)])
def test_inference_latency_must_stay_below_one_ms_for_gbm_and_mlp_pca(p99, verdict):
    table = results(
        (9, "fk", "gbm", "runtime", "latency_p99_ms", 0.2),
        (9, "ik", "mlp_pca", "runtime", "latency_p99_ms", p99),
        (9, "ik", "rf", "runtime", "latency_p99_ms", 50.0),  # not a family the paper timed
    )
    assert one(claims.runtime_rows(Evidence(table))).verdict == verdict


@pytest.mark.parametrize(("throughput", "verdict"), [(1001.0, REPRODUCED), (1000.0, NOT)])
def test_batched_latency_is_one_second_over_the_throughput(throughput, verdict):
    table = results((9, "fk", "gbm", "runtime", "throughput_per_s", throughput))
    row = one(claims.runtime_rows(Evidence(table)))
    assert row.claim.endswith("(batched, per sample)") and row.verdict == verdict


@pytest.mark.parametrize(("learned_ms", "verdict"), [(0.0013, REPRODUCED), (0.0014, NOT)])
def test_learned_fk_latency_against_the_analytic_fk(learned_ms, verdict):
    table = results((9, "fk", "gbm", "runtime", "latency_p50_ms", learned_ms))
    baseline = {9: {"fk": {"analytic": {"latency_p50_us": 1.35}}}}
    rows = [r for r in claims.runtime_rows(Evidence(table, baseline=baseline)) if r.where == "abstract"]
    assert one(rows).verdict == verdict


def test_the_gpu_training_time_is_not_testable_on_this_cpu():
    table = results(
        (9, "fk", "gbm", "runtime", "fit_s", 60.0), (9, "fk", "mlp_pca", "runtime", "fit_s", 30.0)
    )
    row = one(claims.runtime_rows(Evidence(table)))
    assert row.verdict == UNTESTABLE and row.carmkin.startswith("gbm 60 s, mlp_pca 30 s")


def pca_evidence(kept: int, with_pca: float, without: float) -> Evidence:
    table = results(
        *[(9, "fk", "mlp_pca", c, "r2", with_pca) for c in ("rx", "ry", "rz")],
        *[(9, "fk", "mlp", c, "r2", without) for c in ("rx", "ry", "rz")],
    )
    pca = pd.DataFrame([{"dof": 9, "direction": "fk", "inputs": 12, "kept_uniform": kept, "kept_lattice": 9}])
    return Evidence(table, pca=pca)


@pytest.mark.parametrize(
    ("kept", "with_pca", "without", "verdict"),
    [(12, 0.9, 0.1, UNTESTABLE), (10, 0.3, 0.2, REPRODUCED), (10, 0.2, 0.3, NOT)],
)
def test_pca_is_untestable_where_it_keeps_every_input(kept, with_pca, without, verdict):
    assert one(claims.pca_rows(pca_evidence(kept, with_pca, without))).verdict == verdict


def test_the_paper_cells_are_reproduced_within_the_stated_slack():
    cell = next(c for c in PAPER_CELLS if c.metric == "mae" and c.low != c.high)
    slack = max(0.005, 0.25 * (cell.high - cell.low))
    for value, verdict in ((cell.high + 0.9 * slack, REPRODUCED), (cell.high + 1.1 * slack, NOT)):
        table = results(
            *[(cell.dof, cell.direction, cell.family, c, cell.metric, value) for c in cell.components]
        )
        rows = [r for r in claims.accuracy_rows(Evidence(table)) if r.claim == f"{cell.what}: test MAE"]
        assert one(rows).verdict == verdict


def test_the_closed_form_claim_is_not_reproduced_when_the_analytic_ik_solves_everything():
    baseline = {9: {"ik": {"analytic": {"success": 1.0, "time_us_p50": 25.0}}}}
    row = one(claims.closed_form_rows(Evidence(EMPTY, baseline=baseline)))
    assert row.verdict == NOT and "100.00% of test poses, p50 25 us" in row.carmkin


def test_the_clinical_assessment_reports_the_best_family_and_the_exact_ik():
    ik = {
        "gbm": {"isocentre_mm_median": 3.0, "within_1mm": 0.1},
        "rf": {"isocentre_mm_median": 2.0, "within_1mm": 0.25},
        "exact_ik": {"isocentre_mm_median": 0.0, "isocentre_mm_p95": 0.0, "within_1mm": 1.0},
    }
    row = one(claims.clinical_rows(Evidence(EMPTY, assess={9: {"ik": ik}})))
    assert (
        row.verdict == UNTESTABLE
        and "best family (rf)" in row.carmkin
        and "25.0% of test poses" in row.carmkin
    )


def units_table(fk_t: float, fk_r: float, ik_rev: float, ik_pri: float) -> pd.DataFrame:
    rows = []
    for direction, components, value in (
        ("fk", ("tx", "ty", "tz"), fk_t),
        ("fk", ("rx", "ry", "rz"), fk_r),
        ("ik", hypotheses.REVOLUTE_9DOF, ik_rev),
        ("ik", hypotheses.PRISMATIC_9DOF, ik_pri),
    ):
        rows += [
            {"dof": 9, "direction": direction, "family": "gbm", "component": c, "mae_per_sd": value}
            for c in components
        ]
    return pd.DataFrame(rows)


@pytest.mark.parametrize(
    ("values", "outcome"), [((0.07, 0.005, 0.005, 0.005), HELD), ((0.08, 0.0, 0.0, 0.0), FAILED)]
)
def test_the_standardized_units_hypothesis(values, outcome):
    assert hypotheses.units_row(units_table(*values))[2].startswith(outcome)


@pytest.mark.parametrize(("carmkin_low", "outcome"), [(10.0, HELD), (20.0, FAILED)])
def test_the_implied_sd_hypothesis_fails_where_the_intervals_do_not_overlap(carmkin_low, outcome):
    implied = pd.DataFrame(
        [
            {
                "cell": "c",
                "unit": "mm",
                "paper_sd_low": 5.0,
                "paper_sd_high": 15.0,
                "carmkin_sd_low": carmkin_low,
                "carmkin_sd_high": 30.0,
            }
        ]
    )
    assert hypotheses.implied_row(implied)[2].startswith(outcome)


def cells(dataset: str, direction: str, family: str, maes: dict, split: str = "stratified", **columns):
    """Rows of the explain stage's datasets table: one per component, its test MAE (and other columns)."""
    return [
        {
            "dataset": dataset,
            "split": split,
            "direction": direction,
            "family": family,
            "component": c,
            "mae": mae,
            **{k: (v[c] if isinstance(v, dict) else v) for k, v in columns.items()},
        }
        for c, mae in maes.items()
    ]


def lattice_table(gbm_ratio: float, knn_ratio: float) -> pd.DataFrame:
    rows = []
    for family, ratio in (("gbm", gbm_ratio), ("knn", knn_ratio)):
        rows += cells("uniform", "fk", family, {"tx": 1.0, "ty": 1.0})
        rows += cells("lattice", "fk", family, {"tx": ratio, "ty": ratio})
    return pd.DataFrame(rows)


NEAREST = {"nearest_train_test_stratified": {"median": 0.0, "duplicates": 3}}


@pytest.mark.parametrize(
    ("gbm", "knn", "outcome"), [(0.05, 0.5, HELD), (0.2, 0.5, FAILED), (0.05, 0.05, FAILED)]
)
def test_the_lattice_hypothesis_needs_gbm_ten_times_lower_and_the_others_not(gbm, knn, outcome):
    summary = {"lattice": NEAREST, "uniform": NEAREST}
    assert hypotheses.lattice_row(lattice_table(gbm, knn), summary)[2].startswith(outcome)


@pytest.mark.parametrize(
    ("angle", "translation", "outcome"),
    # rule: angles print 0.00 deg (below 0.005) and translations within the paper's 0.07 mm
    [(0.0049, 0.07, HELD), (0.005, 0.01, FAILED), (0.0, 0.071, FAILED)],
)
def test_the_clinical_views_hypothesis_needs_both_fk_cells_at_the_papers_values(angle, translation, outcome):
    rows = cells("clinical", "fk", "gbm", {"rx": angle, "ry": 0.0, "rz": 0.0, "tx": translation, "ty": 0.0})
    rows += cells("uniform", "fk", "gbm", {"rx": 0.1, "tx": 1.0}) + cells(
        "clinical", "ik", "gbm", {"CT": 0.0}
    )
    row = hypotheses.clinical_row(pd.DataFrame(rows))
    assert row[2].startswith(outcome) and "gbm clinical: FK" in row[1]


@pytest.mark.parametrize(("centred_rz", "outcome"), [(0.6, HELD), (0.61, FAILED)])
def test_the_gimbal_hypothesis_needs_rx_and_rz_ten_times_lower_off_the_lock(centred_rz, outcome):
    rows = cells("lattice", "fk", "gbm", {"rx": 6.0, "ry": 0.1, "rz": 6.0, "tx": 1e-5})
    rows += cells("lattice_centred", "fk", "gbm", {"rx": 0.6, "ry": 0.1, "rz": centred_rz, "tx": 0.5})
    summary = {"lattice": {"gimbal_share": 0.6}, "lattice_centred": {"gimbal_share": 0.0}}
    row = hypotheses.gimbal_row(pd.DataFrame(rows), summary)
    assert row[2].startswith(outcome) and "tx 1e-05 (lattice)" in row[1] and "lattice 60%" in row[1]


@pytest.mark.parametrize(
    ("mae", "r2", "outcome"),
    # rule: MAE within 2.63-4.67 mm +- a quarter of the range (0.51), R2 within 0.61-0.88 +- 0.005
    [(5.18, 0.88, HELD), (5.19, 0.7, FAILED), (3.0, 0.89, FAILED)],
)
def test_the_narrow_ranges_hypothesis_needs_the_papers_ik_mae_and_r2(mae, r2, outcome):
    joints = {c: mae for c in ("CV", "CH", "TV", "TL", "TT")}
    rows = cells("narrow", "ik", "gbm", {**joints, "CL": 99.0}, r2=r2, sd=10.0)
    rows += cells("uniform", "ik", "gbm", joints, r2=0.99, sd=100.0)
    assert hypotheses.narrow_row(pd.DataFrame(rows))[2].startswith(outcome)


@pytest.mark.parametrize(("random", "outcome"), [(0.07, HELD), (1.55, FAILED)])
def test_the_trajectories_hypothesis_and_the_random_splits_optimism(random, outcome):
    rows = cells("trajectories", "fk", "gbm", {"tx": random, "ty": random, "tz": random})
    rows += cells(
        "trajectories", "fk", "gbm", {"tx": 3 * random, "ty": 3 * random, "tz": 3 * random}, "segments"
    )
    rows += cells("uniform", "fk", "gbm", {"tx": 1.7, "ty": 1.7, "tz": 3.5})
    near = {f"nearest_train_test_{s}": {"median": m} for s, m in (("stratified", 0.1), ("segments", 0.4))}
    row = hypotheses.trajectories_row(pd.DataFrame(rows), {"trajectories": near})
    assert row[2].startswith(outcome) and "(3.0x the random split's)" in row[1]


def repeats_table(shares: dict) -> pd.DataFrame:
    rows = [
        {"dataset": d, "split": "stratified", "component": c, "joints": "CV TV", "test_repeats": v}
        for (d, c), v in shares.items()
    ]
    return pd.DataFrame(
        rows
        + [
            {
                "dataset": "clinical",
                "split": "stratified",
                "component": "all",
                "joints": "all",
                "test_repeats": 0.0,
            }
        ]
    )


@pytest.mark.parametrize(
    ("tx_share", "ry_share", "outcome"),
    # rule: exact (MAE <= 0.01) where >= 90% repeat, not exact where < 10% do; 10-90%: no verdict either way
    [(0.95, 0.05, HELD), (0.5, 0.05, HELD), (0.95, 0.95, FAILED), (0.05, 0.05, FAILED)],
)
def test_the_repeats_hypothesis_matches_exact_cells_to_repeated_joints(tx_share, ry_share, outcome):
    datasets = pd.DataFrame(cells("clinical", "fk", "gbm", {"tx": 0.001, "ry": 0.3}))
    # narrow has no FK refit: its (repeated) tx is listed, never judged
    table = repeats_table({("clinical", "tx"): tx_share, ("clinical", "ry"): ry_share, ("narrow", "tx"): 1.0})
    assert hypotheses.repeats_row(table, datasets)[2].startswith(outcome)


def printed_units(column: str, values: dict) -> pd.DataFrame:
    return pd.DataFrame(
        [
            {"dof": 9, "direction": d, "family": "gbm", "component": c, column: v}
            for (d, c), v in values.items()
        ]
    )


@pytest.mark.parametrize(
    ("column", "tx", "outcome"),
    # FK translations 0-0.07 (mm) and angles 0: 4.9e-3 m prints 0.00, 0.075 prints 0.08 (outside 0-0.07)
    [("mae_si", 0.0049, HELD), ("mae_si", 0.075, FAILED), ("mae_per_range", 0.07, HELD)],
)
def test_the_printed_units_hypotheses_compare_at_two_decimals(column, tx, outcome):
    units = printed_units(column, {("fk", "tx"): tx, ("fk", "rx"): 0.004})
    row = hypotheses.printed_row(units, column)
    assert row[2].startswith(outcome) and "of 2 cells" in row[1]


WIDE, LOW = {"tx": 0.75, "ty": 0.85}, {"tx": 0.01, "ty": 0.4}


@pytest.mark.parametrize(
    ("mae", "bias", "outcome"),
    # the paper's MAE / RMSE: 0.76-0.83 (RMSE 1 here: the ratios are the values)
    [(WIDE, LOW, FAILED), (LOW, WIDE, HELD), (WIDE, WIDE, CANNOT)],
)
def test_the_signed_residual_hypothesis_reads_the_mae_to_rmse_ratio(mae, bias, outcome):
    rows = cells("uniform", "fk", "gbm", mae, rmse=1.0, bias=bias)
    assert hypotheses.signed_row(pd.DataFrame(rows))[2].startswith(outcome)


@pytest.mark.parametrize(("kept", "outcome"), [(12, CANNOT), (10, HELD)])
def test_the_pca_hypothesis(kept, outcome):
    pca = pd.DataFrame(
        [{"dof": 9, "direction": "fk", "inputs": 12, "kept_uniform": kept, "kept_lattice": kept}]
    )
    assert hypotheses.pca_row(pca)[2] == outcome


@pytest.mark.parametrize(("test_mae", "outcome"), [(0.07, HELD), (0.071, FAILED)])
def test_the_trees_hypothesis_holds_within_the_papers_07_mm(test_mae, outcome):
    trees = pd.DataFrame(
        [{"component": c, "subset": "test", "trees": 500, "mae": test_mae} for c in ("tx", "ty", "tz")]
        + [{"component": c, "subset": "train", "trees": 500, "mae": 0.01} for c in ("tx", "ty", "tz")]
        + [{"component": "tx", "subset": "test", "trees": 100, "mae": 9.0}]
    )
    assert hypotheses.trees_row(trees)[2].startswith(outcome)


@pytest.mark.parametrize(("within", "outcome"), [([True, True], HELD), ([True, False], FAILED)])
def test_the_booster_hypothesis_needs_every_component_within_the_spread(within, outcome):
    boosters = pd.DataFrame(
        {
            "direction": ["fk", "fk"],
            "component": ["tx", "ty"],
            "exact_mean": [1.0, 2.0],
            "lightgbm_mean": [1.01, 2.2],
            "mean_difference": [0.01, 0.2],
            "within_spread": within,
        }
    )
    row = hypotheses.boosters_row(boosters, {"booster_rows": 100, "booster_seeds": 3})
    assert row[0] == "lightgbm stands in for the paper's booster" and row[2].startswith(outcome)
    assert "largest difference 10.0%" in row[1]


def fk_cells(dof: int, family: str, translation: float, angle: float, split: str = "test") -> list[tuple]:
    return [(dof, "fk", family, c, "mae", translation) for c in ("tx", "ty", "tz")] + [
        (dof, "fk", family, c, "mae", angle) for c in ("rx", "ry", "rz")
    ]


@pytest.mark.parametrize(
    ("translation", "angle", "verdict"), [(0.99, 0.99, REPRODUCED), (1.0, 0.5, NOT), (0.5, 1.0, NOT)]
)
def test_sub_millimetre_and_sub_degree_for_the_best_paper_family_at_every_dof(translation, angle, verdict):
    table = pd.DataFrame(
        [
            *results(*fk_cells(5, "gbm", 0.1, 0.1)).to_dict("records"),
            *results(*fk_cells(9, "gbm", translation, angle), *fk_cells(9, "mlp_multi", 0.0, 0.0)).to_dict(
                "records"
            ),
        ]
    )
    row = one(claims.abstract_rows(Evidence(table)))
    assert row.verdict == verdict and row.carmkin.startswith("FK test MAE of the best family per DoF: 5: gbm")


@pytest.mark.parametrize(
    ("small_train", "order", "verdict"),
    # rule: the small network's training MAE at least twice the larger one's; test MAE mlp_pca <= mlp <= small
    [(2.0, (1.0, 2.0, 3.0), REPRODUCED), (1.9, (1.0, 2.0, 3.0), NOT), (2.0, (2.5, 2.0, 3.0), NOT)],
)
def test_the_network_variants_claim(small_train, order, verdict):
    pca, mlp, small = order
    cells = []
    for family, train, test in (("mlp_small", small_train, small), ("mlp", 1.0, mlp), ("mlp_pca", 0.5, pca)):
        cells += [(9, "fk", family, c, "mae", test) for c in ("tx", "ty", "tz")]
        table_train = [(9, "fk", family, c, "mae", train) for c in ("tx", "ty", "tz")]
        cells += table_train
    frame = results(*cells)
    frame.loc[frame.index % 6 >= 3, "split"] = "train"  # each family's second three cells are its training
    assert one(claims.variant_rows(Evidence(frame))).verdict == verdict


@pytest.mark.parametrize(("domain", "verdict"), [(2.0, REPRODUCED), (2.01, NOT)])
def test_domain_validation_allows_twice_the_random_splits_error(domain, verdict):
    frame = results(*fk_cells(9, "gbm", 1.0, 1.0), *fk_cells(9, "gbm", domain, 1.0))
    frame.loc[6:, "split"] = "domain_test"
    assert one(claims.domain_rows(Evidence(frame))).verdict == verdict


@pytest.mark.parametrize(
    ("parameters", "best", "verdicts"),
    [(100_001, 121, (REPRODUCED, REPRODUCED)), (43_777, 120, (NOT, NOT))],
)
def test_the_parameter_count_and_the_epoch_120_claims(parameters, best, verdicts):
    training = pd.DataFrame(
        [
            {
                "dof": 9,
                "direction": "fk",
                "family": "mlp_pca_multi",
                "component": c,
                "parameters": parameters,
                "best_epoch": best,
                "epochs": 300,
            }
            for c in ("tx", "rz")
        ]
    )
    # the capped per-component networks are shown apart, never judged: give them the opposite numbers
    capped = training.assign(
        family="mlp_pca", parameters=150_000 - parameters, best_epoch=241 - best, epochs=40
    )
    rows = claims.network_rows(Evidence(EMPTY, training=pd.concat([training, capped])))
    assert tuple(r.verdict for r in rows) == verdicts and "the per-component mlp_pca" in rows[0].carmkin


@pytest.mark.parametrize(
    ("maes", "r2s", "verdicts"),
    [
        (
            {"TT": 1.0, "CV": 2.0, "TV": 2.0, "TL": 2.0, "CH": 3.0},
            {"CH": 0.5, "TT": 0.9},
            (REPRODUCED, REPRODUCED),
        ),
        ({"TT": 1.0, "CV": 4.0, "TV": 2.0, "TL": 2.0, "CH": 3.0}, {"CH": 0.9, "TT": 0.5}, (NOT, NOT)),
    ],
)
def test_the_ik_joint_identities(maes, r2s, verdicts):
    cells = [(9, "ik", "gbm", j, "mae", v) for j, v in maes.items()]
    cells += [(9, "ik", "gbm", "CL", "mae", 99.0)]  # not among the paper's five: never the worst
    frame = results(*cells)
    for split in ("train", "val", "test"):
        extra = results(*[(9, "ik", "gbm", j, "r2", v) for j, v in r2s.items()]).assign(split=split)
        frame = pd.concat([frame, extra], ignore_index=True)
    assert tuple(r.verdict for r in claims.identity_rows(Evidence(frame))) == verdicts


def noise_table(r2_loss: dict, mae: dict) -> pd.DataFrame:
    """GBM 9-DoF FK noise curves: R2 falls by r2_loss, MAE (and RMSE) grows by mae[c], linear in sigma."""
    cells = []
    for c in ("tx", "ty", "tz", "rx", "ry", "rz"):
        for sigma in (0, 0.01, 0.05, 0.1):
            cells += [
                (9, "fk", "gbm", c, f"r2_noise{sigma:g}", 1.0 - r2_loss.get(c, 0.01) * sigma / 0.1),
                (9, "fk", "gbm", c, f"mae_noise{sigma:g}", 0.1 + mae.get(c, 0.01) * sigma / 0.1),
                (9, "fk", "gbm", c, f"rmse_noise{sigma:g}", 0.1 + mae.get(c, 0.01) * sigma / 0.1),
            ]
    return results(*cells)


def test_noise_shape_claims_on_curves_made_by_hand():
    rows = claims.noise_shape_rows(Evidence(noise_table({"rz": 0.3}, {"rz": 1.0, "rx": 0.1, "ry": 0.05})))
    assert [r.verdict for r in rows] == [REPRODUCED, REPRODUCED, REPRODUCED]
    rows = claims.noise_shape_rows(Evidence(noise_table({"tz": 0.3}, {"rz": 1.0, "rx": 0.11})))
    assert [r.verdict for r in rows[:2]] == [NOT, NOT]
    bent = noise_table({"rz": 0.3}, {"rz": 1.0})
    bent.loc[(bent["component"] == "tx") & (bent["metric"] == "mae_noise0.1"), "value"] = (
        5.0  # an abrupt jump
    )
    assert claims.noise_shape_rows(Evidence(bent))[2].verdict == NOT


@pytest.mark.parametrize(
    ("shares", "verdict"),
    # rule: the lowest DoF's mean share at most the highest's, and every DoF's at least 99%
    [({5: 0.995, 9: 1.0}, REPRODUCED), ({5: 1.0, 9: 0.995}, NOT), ({5: 0.98, 9: 1.0}, NOT)],
)
def test_the_collision_share_degrades_slightly_with_fewer_joints(shares, verdict):
    table = results(*[(d, "ik", "knn", "revalidate", "collision_free", v) for d, v in shares.items()])
    rows = [r for r in claims.collision_rows(Evidence(table)) if r.claim.startswith("IK: slight")]
    assert one(rows).verdict == verdict


@pytest.mark.parametrize(("within_limits", "verdict"), [(0.995, REPRODUCED), (0.994, NOT)])
def test_kinematic_feasibility_is_within_the_joint_limits(within_limits, verdict):
    table = results(
        (9, "ik", "gbm", "task", "within_limits", within_limits),
        (5, "ik", "knn", "task", "within_limits", 1.0),
    )
    rows = [r for r in claims.collision_rows(Evidence(table)) if "feasible" in r.claim]
    assert one(rows).verdict == verdict


def test_the_qualitative_claims_are_untestable_with_what_carmkin_measured():
    plan = {9: {"tour": {"planned": 0.25, "direct": 0.5, "segments": 8}}}
    rows = claims.qualitative_rows(Evidence(EMPTY, plan=plan))
    assert [r.verdict for r in rows] == [UNTESTABLE, UNTESTABLE] and "9: 75% of 8 segments" in rows[1].carmkin


def test_every_tolerance_a_rule_names_is_stated_once_with_its_reason():
    import re

    from carmkin.reporting.evidence import TOLERANCES

    evidence = Evidence(results(*fk_cells(9, "gbm", 0.5, 0.5), (9, "fk", "gbm", "rz", "r2_noise0.1", 0.7)))
    lines = claims.claims_lines(evidence)
    header = lines.index("| tolerance | value | why |")
    stated = [line.split(" | ")[0].strip("| ") for line in lines[header + 2 :]]
    assert stated == list(TOLERANCES)
    named = {
        name
        for row in claims.claim_rows(evidence)
        for group in re.findall(r"tolerances? ([a-z, ]+)\)", row.reason)
        for name in group.split(", ")
    }
    assert named and named <= set(TOLERANCES), named


@pytest.mark.parametrize(
    ("splits", "verdict"), [({"CW": 1, "TL": 2, "CL": 4}, REPRODUCED), ({"CL": 5, "TL": 2, "CW": 0}, NOT)]
)
def test_the_first_tree_claim_needs_cw_and_tl_among_the_splits(splits, verdict):
    interpret = pd.DataFrame(
        [
            {"kind": "first_tree", "family": family, "component": component, "joint": j, "value": n}
            for family in ("gbm", "rf")
            for component, counts in (("tz", splits), ("tx", {"CW": 3, "TL": 3}))  # tx: not the named panel
            for j, n in counts.items()
        ]
    )
    rows = claims.first_tree_rows(Evidence(EMPTY, interpret=interpret))
    assert [r.verdict for r in rows] == [verdict, verdict]


def test_first_tree_splits_count_the_first_levels_of_each_ensembles_first_tree():
    """A target of x0 alone, then x1: the first split of every first tree is on x0; depth 1 counts one."""
    import lightgbm
    import numpy as np
    from sklearn.ensemble import RandomForestRegressor

    from carmkin.learning.importance import first_tree_splits

    x = np.random.default_rng(0).uniform(size=(400, 3))
    y = 10 * (x[:, 0] > 0.5) + (x[:, 1] > 0.5)
    booster = lightgbm.LGBMRegressor(n_estimators=2, max_depth=2, num_leaves=4, verbose=-1).fit(x, y)
    forest = RandomForestRegressor(n_estimators=2, max_depth=2, max_features=None, random_state=0).fit(x, y)
    for model in (booster, forest):
        assert first_tree_splits(model, 1).tolist() == [1, 0, 0]
        assert first_tree_splits(model, 2).tolist() == [1, 2, 0]
