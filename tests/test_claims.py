"""The verdicts that decide results.md's claims table and hypotheses (and the README's headline), each
branch on inputs made here by hand, the expected verdict worked out from the paper's numbers and the row's
stated rule."""

from __future__ import annotations

import pandas as pd
import pytest

from carmkin.reporting import claims, hypotheses
from carmkin.reporting.claims import NOT, REPRODUCED, UNTESTABLE, Evidence
from carmkin.reporting.hypotheses import CANNOT, FAILED, HELD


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


@pytest.mark.parametrize(("ours", "verdict"), [(7209, REPRODUCED), (7208, NOT)])
def test_sizes_are_reproduced_only_when_every_dof_holds_the_papers_count(ours, verdict):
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
    assert row.claim.endswith("rz: test R2 at noise sigma 0.10") and row.verdict == verdict


@pytest.mark.parametrize(("rx", "verdict"), [(0.9, REPRODUCED), (0.896, REPRODUCED), (0.894, NOT)])
def test_noise_r2_above_allows_the_papers_rounding_only(rx, verdict):
    table = results((9, "fk", "gbm", "rx", "r2_noise0.1", rx))
    assert one(claims.noise_rows(Evidence(table))).verdict == verdict


def interpret_table(values: dict[str, float]) -> pd.DataFrame:
    return pd.DataFrame(
        [
            {"kind": "impurity", "family": "gbm", "component": "tx", "joint": j, "value": v}
            for j, v in values.items()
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
    table = results(*[(9, "fk", f, c, "mae", v) for f, v in maes.items() for c in ("tx", "ty", "tz")])
    assert one(claims.ranking_rows(Evidence(table))).verdict == verdict


@pytest.mark.parametrize(("p99", "verdict"), [(0.99, REPRODUCED), (1.0, NOT)])
def test_inference_latency_must_stay_below_one_ms(p99, verdict):
    table = results(
        (9, "fk", "gbm", "runtime", "latency_p99_ms", 0.2), (9, "ik", "rf", "runtime", "latency_p99_ms", p99)
    )
    assert one(claims.runtime_rows(Evidence(table))).verdict == verdict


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
    cell = next(c for c in claims.PAPER_CELLS if c.metric == "mae" and c.low != c.high)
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


def lattice_table(gbm_ratio: float, knn_ratio: float) -> pd.DataFrame:
    rows = []
    for family, ratio in (("gbm", gbm_ratio), ("knn", knn_ratio)):
        for c in ("tx", "ty"):
            rows.append(
                {"direction": "fk", "family": family, "component": c, "sampling": "uniform", "mae": 1.0}
            )
            rows.append(
                {"direction": "fk", "family": family, "component": c, "sampling": "lattice", "mae": ratio}
            )
    return pd.DataFrame(rows)


@pytest.mark.parametrize(
    ("gbm", "knn", "outcome"), [(0.05, 0.5, HELD), (0.2, 0.5, FAILED), (0.05, 0.05, FAILED)]
)
def test_the_lattice_hypothesis_needs_gbm_ten_times_lower_and_the_others_not(gbm, knn, outcome):
    summary = {"nearest_train_test": {"lattice": {"median": 0.0, "duplicates": 3}}}
    assert hypotheses.lattice_row(lattice_table(gbm, knn), summary)[2].startswith(outcome)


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
