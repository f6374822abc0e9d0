"""End to end: the real DVC pipeline on the smoke profile in one sandbox copy (``smoke_project``)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from sklearn.preprocessing import StandardScaler

from carmkin.choices import DOF_CONFIGURATIONS
from carmkin.config import compose
from carmkin.data.samples import sample_columns
from carmkin.files import sha256_file
from carmkin.kinematics.robot import CarmTable
from tests.conftest import ADDED_FAMILY, ROOT, SECOND_RUN_FAMILIES, SMOKE_OVERRIDES, SMOKE_TIMEOUT_S, run_tool

# every test here shares the one smoke sandbox; `make test` (--dist loadfile) runs a module on one worker
# the first test builds the smoke pipeline (SMOKE_TIMEOUT_S); the second run's wait stays below the rest
pytestmark = [pytest.mark.e2e, pytest.mark.timeout(SMOKE_TIMEOUT_S + 1200)]


def smoke_params() -> dict:
    return compose(SMOKE_OVERRIDES, conf_dir=ROOT / "conf")


DOFS = tuple(smoke_params()["dofs"])


def test_generate_outputs(smoke_project):
    params = smoke_params()
    for dof in DOFS:
        samples_file = smoke_project / f"data/raw/dof{dof}/samples.parquet"
        summary = json.loads((smoke_project / f"reports/metrics/generate/dof{dof}.json").read_text())
        samples = pd.read_parquet(samples_file)
        assert list(samples.columns) == sample_columns(dof)
        target = params["generate"]["n_free"][f"dof{dof}"]
        assert (samples["label"] == "free").sum() == target == summary["counts"]["free"]
        assert summary["n_drawn"] == len(samples) and summary["seed"] == params["generate"]["seed"]
        assert summary["sha256"] == sha256_file(samples_file)
        assert sum(summary["counts"].values()) == len(samples)
        assert (smoke_project / f"reports/figures/workspace_dof{dof}.png").stat().st_size > 10_000


def test_split_outputs(smoke_project):
    for dof in DOFS:
        samples = pd.read_parquet(smoke_project / f"data/raw/dof{dof}/samples.parquet")
        index_file = smoke_project / f"data/splits/dof{dof}/index.parquet"
        index = pd.read_parquet(index_file)
        summary = json.loads((smoke_project / f"reports/metrics/split/dof{dof}.json").read_text())
        assert sorted(index["sample"]) == sorted(samples.loc[samples["label"] == "free", "sample"])
        assert index["sample"].is_unique
        for name, share in {"train": 0.70, "val": 0.15, "test": 0.15}.items():
            assert abs((index["split"] == name).mean() - share) <= 0.005
        assert summary["sha256"] == sha256_file(index_file)
        for space in ("joints", "pose"):  # the leakage check: no test row is a copy of a training row
            nearest = summary["nearest_train"][space]
            assert nearest["test"]["duplicates"] == nearest["val"]["duplicates"] == 0
            assert 0 < nearest["test"]["median"] < 10 * nearest["val"]["median"]
        withheld = set(index.loc[index["domain_split"] == "test", "domain_cluster"])
        assert withheld.isdisjoint(index.loc[index["domain_split"] != "test", "domain_cluster"])


def test_mlflow_holds_every_stage_run(smoke_project):
    from mlflow import MlflowClient

    client = MlflowClient(f"sqlite:///{smoke_project / 'mlflow.db'}")
    experiment = client.get_experiment_by_name("carmkin")
    every_run = client.search_runs([experiment.experiment_id], max_results=50000)
    runs = [r for r in every_run if r.data.tags["stage"] in ("generate", "split")]
    seen = {(r.data.tags["stage"], int(r.data.tags["dof"])) for r in runs}
    assert seen == {(stage, dof) for stage in ("generate", "split") for dof in DOFS} and len(runs) == 2 * len(
        DOFS
    )
    assert {r.info.status for r in every_run} == {"FINISHED"}
    top_level = [r for r in every_run if "mlflow.parentRunId" not in r.data.tags]
    assert len({r.data.tags["pipeline_id"] for r in top_level}) == 1
    for run in runs:
        assert run.data.tags["profile"] == "smoke" and len(run.data.tags["git_commit"]) >= 40
        artifacts = {a.path for a in client.list_artifacts(run.info.run_id)}
        assert f"dof{run.data.tags['dof']}.json" in artifacts and any(a.endswith(".png") for a in artifacts)
        if run.data.tags["stage"] == "generate":
            assert (
                run.data.metrics["counts.free"]
                == smoke_params()["generate"]["n_free"][f"dof{run.data.tags['dof']}"]
            )
            metrics = smoke_project / f"reports/metrics/generate/dof{run.data.tags['dof']}.json"
            written = json.loads(metrics.read_text())
            assert run.data.metrics["samples_per_s"] == pytest.approx(written["samples_per_s"])  # as written
            assert written["samples_per_s"] == pytest.approx(written["n_drawn"] / written["duration_s"])
            assert run.data.params["generate.seed"] == "2026"


def test_metrics_are_visible_to_dvc_and_a_second_repro_does_nothing(smoke_project):
    shown = json.loads(run_tool(["dvc", "metrics", "show", "--json"], cwd=smoke_project).stdout)
    files = next(iter(shown.values()))["data"]
    assert {f"reports/metrics/{stage}/dof{DOFS[0]}.json" for stage in ("generate", "split")} <= set(files)
    # the sandbox left out the project's own lock (another profile's run): it records this run's stages only
    locked = yaml.safe_load((smoke_project / "dvc.lock").read_text())["stages"]
    assert {name.partition("@")[2] for name in locked if "@" in name} == {str(dof) for dof in DOFS}
    before = sha256_file(smoke_project / "dvc.lock")
    again = run_tool(["dvc", "repro"], cwd=smoke_project)
    assert "Running stage" not in again.stdout
    assert sha256_file(smoke_project / "dvc.lock") == before


def test_rerunning_results_without_a_changed_metric_reruns_nothing_downstream(smoke_project):
    """results.json names the best family and its score, not the registry version that each run of the
    stage increments: a forced rerun of `results` registers new versions and leaves every stage after it
    (headline, compare, baseline, report) up to date."""
    before = json.loads((smoke_project / "reports/metrics/results.json").read_text())
    run_tool(["dvc", "repro", "--force", "--single-item", "results"], cwd=smoke_project)
    assert json.loads((smoke_project / "reports/metrics/results.json").read_text()) == before
    status = run_tool(["dvc", "status", "--json"], cwd=smoke_project).stdout
    assert json.loads(status) == {}


def expected_cells(direction: str, codes: list[str]) -> set[tuple[str, str, str]]:
    """(component, split, metric) cells every family must have in results.csv."""
    basic = ["mae", "mse", "rmse", "r2"]
    spread = lambda unit: [f"{s}_{unit}" for s in ("mean", "median", "p95", "max")]  # noqa: E731
    components = (["tx", "ty", "tz", "rx", "ry", "rz"] if direction == "fk" else codes) + ["overall"]
    cells = {(c, s, m) for c in components for s in ("train", "val", "test") for m in basic}
    if direction == "fk":
        cells |= {("rotation_geodesic", s, m) for s in ("train", "val", "test") for m in spread("deg")}
    else:
        cells |= {("task_position", s, m) for s in ("train", "val", "test") for m in spread("mm")}
        cells |= {("task_rotation", s, m) for s in ("train", "val", "test") for m in spread("deg")}
        cells |= {
            ("task", s, m) for s in ("train", "val", "test") for m in ("within_1mm_1deg", "within_limits")
        }
    test_cells = {(c, m) for c, s, m in cells if s == "test"}
    sigmas = [0.0, *smoke_params()["robustness"]["sigmas"]]
    cells |= {
        (c, "test", f"{m}_noise{sigma:g}{suffix}")
        for c, m in test_cells
        for sigma in sigmas
        for suffix in ("", "_std")
    }
    cells |= {(c, s, m) for c, m in test_cells for s in ("domain_val", "domain_test")}
    if direction == "ik":
        cells |= {
            ("revalidate", "test", m)
            for m in (
                "within_limits",
                "collision_free",
                "fk_consistent",
                "valid",
                "position_median_mm",
                "rotation_median_deg",
            )
        }
    return cells | {
        ("runtime", "test", m) for m in ("fit_s", "latency_p50_ms", "latency_p99_ms", "throughput_per_s")
    }


def test_results_table_is_complete_and_finite(smoke_project):

    results = pd.read_csv(smoke_project / "reports/results.csv")
    assert list(results.columns) == [
        "profile",
        "dof",
        "direction",
        "family",
        "component",
        "split",
        "metric",
        "value",
    ]
    assert results["value"].notna().all() and (results["value"].abs() < float("inf")).all()
    assert set(results["profile"]) == {"smoke"}
    families = set(smoke_params()["model"])
    paper = {"ridge", "knn", "rf", "gbm", "mlp_small", "mlp", "mlp_pca"}  # the paper's protocol, and its
    assert families == paper | {f"{f}_multi" for f in ("mlp_small", "mlp", "mlp_pca")}  # multi-output reading
    for dof in DOFS:
        for direction in ("fk", "ik"):
            part = results[(results["dof"] == dof) & (results["direction"] == direction)]
            assert set(part["family"]) == families
            for family, rows in part.groupby("family"):
                cells = set(zip(rows["component"], rows["split"], rows["metric"]))
                assert cells == expected_cells(direction, list(DOF_CONFIGURATIONS[dof])), (
                    dof,
                    direction,
                    family,
                )
                assert not rows.duplicated(["component", "split", "metric"]).any()
    evaluate = json.loads((smoke_project / "reports/metrics/evaluate/dof9.json").read_text())
    assert evaluate["test"]["fk/ridge/overall/mae"] == pytest.approx(
        results.query(
            "dof == 9 and direction == 'fk' and family == 'ridge' and component == 'overall' "
            "and split == 'test' and metric == 'mae'"
        )["value"].item()
    )


def test_mlflow_holds_studies_trials_and_registered_models(smoke_project):
    import mlflow.pyfunc
    from mlflow import MlflowClient

    uri = f"sqlite:///{smoke_project / 'mlflow.db'}"
    client = MlflowClient(uri)
    experiment = client.get_experiment_by_name("carmkin")
    runs = client.search_runs([experiment.experiment_id], "tags.stage = 'train'", max_results=50000)
    studies = [r for r in runs if "optuna_study" in r.data.tags and "optuna_trial" not in r.data.tags]
    trials = [r for r in runs if "optuna_trial" in r.data.tags]
    n_components = sum(6 + dof for dof in DOFS)  # FK: six pose components; IK: one per joint
    optima = pd.read_csv(smoke_project / "reports/tuning/optima.csv")
    assert len(studies) == (optima["source"] == "tuned").sum() and len(trials) >= len(studies)
    assert len(studies) >= n_components * 3  # knn, rf and gbm tune every component (the paper: MLPs none)
    for run in studies[:20]:
        assert {"dof", "direction", "family", "component", "profile"} <= set(run.data.tags)
        assert "best_cv_mse" in run.data.metrics
    registered = json.loads((smoke_project / "reports/metrics/results.json").read_text())["registered"]
    mlflow.set_tracking_uri(uri)
    for dof in DOFS:
        for direction in ("fk", "ik"):
            name = f"carmkin-{direction}-{dof}dof"
            version = client.get_model_version_by_alias(name, "best")
            assert version.tags["family"] == registered[name]["family"]
            assert any(key.startswith("test.") for key in version.tags)
    model = mlflow.pyfunc.load_model("models:/carmkin-fk-9dof@best")
    samples = pd.read_parquet(smoke_project / "data/raw/dof9/samples.parquet").head(5)
    predicted = model.predict(samples[["CL", "CV", "CW", "CH", "CT", "CO", "TV", "TL", "TT"]])
    assert list(predicted.columns) == ["tx", "ty", "tz", "rx", "ry", "rz"]
    # the registry's model (MLflow's artifact) is the train stage's bundle (DVC's output), exactly
    from carmkin.learning.models import load_model

    family = registered["carmkin-fk-9dof"]["family"]
    bundle = load_model(smoke_project / f"models/dof9/fk-{family}.joblib")
    expected = bundle.predict(samples[list(bundle.task.robot.codes)])
    assert np.array_equal(predicted.to_numpy(), expected.to_numpy())
    signature = model.metadata.get_input_schema().input_names()
    assert signature == ["CL", "CV", "CW", "CH", "CT", "CO", "TV", "TL", "TT"]
    evaluated = client.search_runs([experiment.experiment_id], "tags.stage = 'evaluate'", max_results=50000)
    per_model = [r for r in evaluated if r.data.tags.get("family")]
    assert len(per_model) == 2 * len(smoke_params()["model"]) * len(DOFS)
    for run in per_model:  # the chosen hyperparameters are the evaluate run's params (the UI compares them)
        assert run.data.params["family"] == run.data.tags["family"] and "hp.source" in run.data.params
        assert any(key.startswith("hp.") and key != "hp.source" for key in run.data.params)


def test_tuning_records_every_models_optimum_and_training(smoke_project):
    optima = pd.read_csv(smoke_project / "reports/tuning/optima.csv")
    training = pd.read_csv(smoke_project / "reports/tuning/training.csv")
    n_models = sum(6 + dof for dof in DOFS) * len(smoke_params()["model"])
    keys = ["dof", "direction", "family", "component"]
    assert len(optima) == len(training) == n_models and not optima.duplicated(keys).any()
    assert set(optima["source"]) == {"tuned", "paper"}
    tuned = optima[optima["source"] == "tuned"]
    assert (tuned["trials_complete"] >= 1).all() and optima.loc[
        optima["source"] == "paper", "cv_mse"
    ].isna().all()
    assert set(optima.loc[optima["source"] == "paper", "family"]) >= {"mlp_small", "mlp", "mlp_pca"}
    for row in optima.itertuples():  # every value has a source; a value the paper gave is the one used
        chosen, sources = json.loads(row.hyperparameters), json.loads(row.sources)
        assert set(sources) == set(chosen), row
        for name, entry in sources.items():
            kind, _, why = entry["source"].partition(": ")
            assert kind in ("paper", "tuned", "carmkin") and (why or kind == "tuned"), entry
            assert "value" not in entry or chosen[name] == entry["value"], (row, name)
    summary = json.loads((smoke_project / "models/dof9/training.json").read_text())["studies"]
    for row in optima[optima["dof"] == 9].itertuples():
        chosen = summary[f"{row.direction}/{row.family}"][row.component]
        assert json.loads(row.hyperparameters) == chosen["hyperparameters"]
        if row.source == "tuned":
            assert row.cv_mse == pytest.approx(chosen["cv_mse"], rel=1e-9)  # the CSV keeps 10 digits
    mlps = training[training["family"].str.startswith("mlp")]
    assert (mlps["epochs"] >= mlps["best_epoch"]).all() and (mlps["ensemble"] >= 1).all()
    chosen = optima.set_index(["dof", "direction", "family", "component"])["hyperparameters"].map(json.loads)
    for row in mlps.itertuples():  # the learning rate only ever shrinks, by lr_factor per reduction
        hp = chosen[row.dof, row.direction, row.family, row.component]
        reductions = np.log(row.final_lr / hp["lr"]) / np.log(hp["lr_factor"])
        assert reductions > -1e-6 and abs(reductions - round(reductions)) < 1e-6, (row, hp)
    results = pd.read_csv(smoke_project / "reports/results.csv")
    runtime = results[(results["component"] == "runtime") & (results["metric"] == "fit_s")]
    summed = training.groupby(["dof", "direction", "family"])["fit_s"].sum()  # the report's fit time: the sum
    reported = runtime.set_index(["dof", "direction", "family"])["value"]
    assert np.allclose(summed.loc[reported.index], reported, rtol=1e-6)


def test_headline_cells_cover_the_seeds_the_own_encodings_and_the_epoch_cap(smoke_project):
    params = smoke_params()
    cells = pd.read_csv(smoke_project / "reports/headline/cells.csv")
    h = params["headline"]
    epoch_cap = cells["variant"].str.startswith("epochs") | (cells["variant"] == "uncapped")
    main = cells[(cells["dof"] == h["dof"]) & ~epoch_cap]
    seeds = {params["train"]["seed"], *h["seeds"]}
    for (direction, family), part in main.groupby(["direction", "family"]):
        assert set(part.loc[part["variant"] == "seed", "seed"]) == seeds, (direction, family)
        assert (part["variant"] == "own_encoding").any()
    assert set(main["family"]) == set(h["families"]) and set(main["direction"]) == {"fk", "ik"}
    results = pd.read_csv(smoke_project / "reports/results.csv")
    trained = main[(main["variant"] == "seed") & (main["seed"] == params["train"]["seed"])]
    merged = trained.merge(results, on=["dof", "direction", "family", "component", "split", "metric"])
    assert len(merged) == len(trained) and np.allclose(merged["value_x"], merged["value_y"], rtol=1e-9)
    others = main[(main["variant"] == "seed") & (main["seed"] != params["train"]["seed"])]
    assert not np.allclose(  # another split and seed: other models, other errors
        others[others["metric"] == "mae"].groupby("seed")["value"].sum().to_numpy(),
        trained.loc[trained["metric"] == "mae", "value"].sum(),
    )
    capped = cells[(cells["dof"] == h["epoch_cap_dof"]) & epoch_cap]
    assert set(capped["family"]) == {"mlp_small", "mlp", "mlp_pca"} and "uncapped" in set(capped["variant"])
    trees = pd.read_csv(smoke_project / "reports/headline/gbm_trees.csv")
    tuned = pd.read_csv(smoke_project / "reports/tuning/optima.csv")
    tuned = tuned[(tuned["dof"] == h["dof"]) & (tuned["family"] == "gbm")]
    for (direction, component), part in trees.groupby(["direction", "component"]):
        # the curve's tree counts: conf's headline.trees below the model's own tree count, then that count
        row = tuned[(tuned["direction"] == direction) & (tuned["component"] == component)].iloc[0]
        most = json.loads(row["hyperparameters"])["n_estimators"]
        assert list(part["trees"]) == [k for k in h["trees"] if k < most] + [most]
        assert part["mae"].iloc[-1] < part["mae"].iloc[0]


def test_comparison_report_lists_every_paper_cell(smoke_project):
    """results.md: deviations with their costs, the headline cells, the MAE-against-DoF figure, Table 5 with a
    column per DoF; report.md: every paper cell, the registered models and IK in task space per family."""
    from carmkin.reporting.paper import PAPER_CELLS

    report = (smoke_project / "reports/report.md").read_text()
    for cell in PAPER_CELLS:
        row = next(line for line in report.splitlines() if line.startswith(f"| {cell.dof}-DoF {cell.what} |"))
        assert "n/a" not in row and row.count("|") == 6
    for dof in DOFS:
        assert f"| carmkin-ik-{dof}dof |" in report and f"| {dof} | mlp_small |" in report
    text = (smoke_project / "reports/results.md").read_text()
    assert "## The headline cells three ways" in text and "**Leakage check**" in text
    assert "**The MLP epoch cap**" in text
    assert "| family | direction | components | " + " | ".join(f"{d} DoF" for d in DOFS) + " |" in text
    assert any(line.startswith("| gbm | fk | rotations | ") for line in text.splitlines())
    deviations = text.split("## Where carmkin deviates from the paper")[1].split("\n## ")[0]
    booster = next(line for line in deviations.splitlines() if line.startswith("| booster |"))
    assert "within the seed spread on" in booster and "(stage explain)" in booster
    assert "![test MAE against DoF](figures/results_mae_dof.png)" in text
    assert "](figures/explain_trees_dof9.png)" in text
    assert (smoke_project / "reports/figures/results_mae_dof.png").stat().st_size > 5_000


def test_results_open_with_every_claim_checked_against_a_measurement(smoke_project):
    """results.md starts with the claims table: one row per claim the data can place, each with the paper's
    number, carmkin's, one of the verdicts and its reason; the counts line adds up; the tolerances follow."""
    from carmkin.reporting.evidence import TOLERANCES, VERDICTS

    text = (smoke_project / "reports/results.md").read_text()
    section = text.split("## The paper's claims, checked")[1].split("\n## ")[0]
    rows = [line for line in section.splitlines() if line.startswith("| ") and line.count("|") == 7]
    rows = rows[1:]  # the header
    verdicts = [line.split("|")[5].strip().strip("*") for line in rows]
    assert len(rows) >= 60 and set(verdicts) <= set(VERDICTS)
    counted = {v: verdicts.count(v) for v in VERDICTS}
    assert f"{len(rows)} claims: " + ", ".join(f"{n} {v}" for v, n in counted.items()) in section
    assert all(line.split("|")[6].strip() for line in rows)  # every verdict says why
    claims = [line.split("|")[1].strip() for line in rows]
    for expected in (
        "FK, GBM, translations: test MAE",
        "FK, GBM, translations: train MAE",
        "GBM: impurity importance (MDI) of the joints",
        "sub-millimetric positional accuracy and sub-degree angular precision",
        "FK, GBM, rx: test R2 at noise sigma 0.05",
    ):
        assert expected in claims
    assert all(f"| {name} | {value} |" in section for name, (value, _) in TOLERANCES.items())
    assert "## The headline gap's hypotheses, measured" in text
    hypotheses = text.split("## The headline gap's hypotheses, measured")[1].split("\n## ")[0]
    table = hypotheses.strip().split("\n\n")[0].splitlines()[2:]  # the first table's rows
    outcomes = [line.split("|")[3].strip() for line in table]
    assert len(outcomes) == 15 and all(o.startswith(("held", "failed", "cannot show here")) for o in outcomes)
    numbers = [line.split("|")[1].strip().split(".")[0] for line in table]
    assert numbers[:12] == ["1", "2", "2", "3", "3", "4", "5", "6", "6", "6", "6", "7"]


def test_explain_stage_measures_standardized_errors_pca_and_trees(smoke_project):
    """units.csv's SD is the test target's standard deviation, the one R2 divides by (RMSE / sqrt(1 - R2)
    where R2 leaves digits to tell), the tree
    curve comes from one fit per component at every requested count on train and test, PCA counts are
    within the inputs' width."""
    from carmkin.data.samples import learning_data, learning_frames
    from carmkin.paths import Paths

    explain = smoke_params()["explain"]
    units = pd.read_csv(smoke_project / "reports/explain/units.csv")
    samples, index = learning_data(Paths(smoke_project), DOFS[0])
    _, outputs = learning_frames(samples, index, "fk", "test")
    for component, scale in (("tx", 1000.0), ("rz", 1.0)):  # mm and deg
        recorded = units[
            (units["dof"] == DOFS[0]) & (units["direction"] == "fk") & (units["component"] == component)
        ]
        assert len(recorded) == len(smoke_params()["model"])
        assert np.allclose(recorded["sd"], scale * outputs[component].std(ddof=0), rtol=1e-9)
        assert np.allclose(recorded["mae_per_sd"], recorded["mae"] / recorded["sd"])
        loose = recorded[recorded["r2"] < 0.999]
        assert np.allclose(loose["rmse"] / np.sqrt(1 - loose["r2"]), loose["sd"], rtol=1e-4)
    trees = pd.read_csv(smoke_project / "reports/explain/trees.csv")
    assert sorted(set(trees["trees"])) == explain["trees"] and set(trees["subset"]) == {"train", "test"}
    assert set(trees["component"]) == set(explain["tree_components"]) == {"tx", "ty", "tz"}
    pca = pd.read_csv(smoke_project / "reports/explain/pca.csv")
    assert ((pca["kept_uniform"] >= 1) & (pca["kept_uniform"] <= pca["inputs"])).all()
    assert len(pca) == len(DOFS) * 2
    drawn = pd.read_csv(smoke_project / "reports/explain/datasets.csv")
    names = ["uniform", *explain["datasets"]]
    directions = {"uniform": ["fk", "ik"], **{n: d["directions"] for n, d in explain["datasets"].items()}}
    expected = {
        (name, split, direction, family)
        for name in names
        for split in (("stratified", "segments") if name == "trajectories" else ("stratified",))
        for direction in directions[name]
        for family in explain["families"]
    }
    assert set(map(tuple, drawn[["dataset", "split", "direction", "family"]].to_numpy())) == expected
    components = {"fk": 6, "ik": 9}
    assert len(drawn) == sum(components[direction] for _, _, direction, _ in expected)
    summary = json.loads((smoke_project / "reports/metrics/explain.json").read_text())["datasets"]
    n_free = smoke_params()["generate"]["n_free"]["dof9"]
    assert {name: summary[name]["free"] for name in names} == dict.fromkeys(names, n_free)
    assert summary["lattice"]["nearest_train_test_stratified"]["duplicates"] == 0  # each point drawn once
    assert summary["lattice"]["gimbal_share"] > 0.5 and summary["lattice_centred"]["gimbal_share"] == 0.0
    repeats = pd.read_csv(smoke_project / "reports/explain/repeats.csv").set_index(["dataset", "component"])
    assert (repeats.loc["uniform", "test_repeats"] == 0).all()  # continuous joints never repeat
    # the isocentre's tx moves with the two vertical joints alone; 5^3 lattice angles: most test angles recur
    assert repeats.loc[("lattice", "tx"), "joints"] == "CV TV"
    assert (repeats.loc["lattice"].loc[["rx", "ry", "rz"], "test_repeats"] > 0.5).all()
    assert repeats.loc[("lattice", "all"), "test_repeats"] == 0
    for component, convert in (("tx", lambda mm: mm / 1000.0), ("rz", np.deg2rad)):
        cells = units[units["component"] == component]
        assert np.allclose(cells["mae_si"], convert(cells["mae"]), rtol=1e-12)
    seeds = pd.read_csv(smoke_project / "reports/explain/booster_seeds.csv")
    assert len(seeds) == 2 * explain["booster_seeds"] * (6 + 9) and set(seeds["booster"]) == {
        "exact",
        "lightgbm",
    }
    boosters = pd.read_csv(smoke_project / "reports/explain/boosters.csv").set_index(
        ["direction", "component"]
    )
    stats = seeds.groupby(["direction", "component", "booster"])["test_mae"].agg(["mean", "std"]).unstack()
    difference = (stats["mean"]["exact"] - stats["mean"]["lightgbm"]).abs()
    assert np.allclose(boosters["mean_difference"], difference.loc[boosters.index])
    spread = stats["std"].max(axis=1).loc[boosters.index]
    assert (boosters["within_spread"] == (boosters["mean_difference"] <= spread)).all()
    # one exact cell refit independently: scikit-learn's booster on the seeded training draw
    from sklearn.ensemble import GradientBoostingRegressor

    from carmkin.data.samples import subsample
    from carmkin.learning.models import load_model

    tuned = load_model(smoke_project / "models/dof9/fk-gbm.joblib")
    samples, index = learning_data(Paths(smoke_project), 9)
    seed = explain["seed"]
    train_in, train_out = subsample(
        learning_frames(samples, index, "fk", "train"), explain["booster_rows"], seed
    )
    test_in, test_out = learning_frames(samples, index, "fk", "test")
    hp = tuned.details["ty"].hyperparameters
    scaler = StandardScaler().fit(tuned.task.features(train_in))
    exact = GradientBoostingRegressor(
        learning_rate=hp["learning_rate"],
        n_estimators=hp["n_estimators"],
        max_depth=hp["max_depth"],
        random_state=seed,
    ).fit(scaler.transform(tuned.task.features(train_in)), train_out["ty"].to_numpy())
    error = 1000 * np.abs(
        exact.predict(scaler.transform(tuned.task.features(test_in))) - test_out["ty"].to_numpy()
    )
    recorded = seeds.query("direction == 'fk' and component == 'ty' and booster == 'exact' and seed == @seed")
    assert float(recorded["test_mae"].item()) == pytest.approx(float(error.mean()), rel=1e-9)


def cell(results: pd.DataFrame, **keys) -> float:
    query = " and ".join(f"{k} == {v!r}" for k, v in keys.items())
    return float(results.query(query)["value"].item())


def test_robustness_noise_free_matches_evaluate_and_noise_hurts(smoke_project):
    """Without noise, robustness is the evaluation of the same models on the same rows (its own subsample)."""
    from carmkin.data.samples import learning_data, learning_frames, subsample
    from carmkin.learning.metrics import evaluate_split
    from carmkin.learning.models import load_model
    from carmkin.paths import Paths

    results = pd.read_csv(smoke_project / "reports/results.csv")
    paths, noise = Paths(smoke_project), smoke_params()["robustness"]
    for dof in DOFS:
        samples, index = learning_data(paths, dof)
        for direction in ("fk", "ik"):
            rows = subsample(
                learning_frames(samples, index, direction, "test"), noise["max_rows"], noise["seed"]
            )
            for family in smoke_params()["model"]:
                model = load_model(paths.model(dof, direction, family))
                expected = evaluate_split(model.task, model.predict, *rows)["overall"]["mae"]
                keys = dict(dof=dof, direction=direction, family=family, component="overall", split="test")
                assert cell(results, **keys, metric="mae_noise0") == pytest.approx(expected, rel=1e-9)
            for family in ("ridge", "mlp"):  # smooth models: strong noise must hurt
                keys = dict(dof=dof, direction=direction, family=family, component="overall", split="test")
                assert cell(results, **keys, metric="mae_noise0.1") > cell(
                    results, **keys, metric="mae_noise0"
                )
                assert cell(results, **keys, metric="mae_noise0.1_std") > 0
        curves = pd.read_csv(smoke_project / f"reports/plots/robustness/dof{dof}.csv")
        assert curves["sigma"].tolist() == [0, 0.01, 0.05, 0.1] and "ik_gbm" in curves.columns
        for direction in ("fk", "ik"):
            assert (
                smoke_project / f"reports/figures/robustness/dof{dof}/{direction}.png"
            ).stat().st_size > 20_000


def test_revalidation_agrees_with_the_generator_and_with_pinocchio_fk(smoke_project):
    results = pd.read_csv(smoke_project / "reports/results.csv")
    for dof in DOFS:
        check = json.loads((smoke_project / f"reports/metrics/revalidate/dof{dof}.json").read_text())
        assert check["n"] >= 10_000 and check["agreement"] == 1.0 and check["disagreements"] == 0
        assert len(pd.read_csv(smoke_project / f"reports/revalidate/crosscheck_dof{dof}.csv")) == 0
        for family in smoke_params()["model"]:
            keys = dict(dof=dof, direction="ik", family=family, split="test")
            free = cell(results, **keys, component="revalidate", metric="collision_free")
            assert 0.0 <= cell(results, **keys, component="revalidate", metric="valid") <= free <= 1.0
            # numpy FK (revalidate) and Pinocchio FK (evaluate) of the same clipped predictions
            assert cell(
                results, **keys, component="revalidate", metric="position_median_mm"
            ) == pytest.approx(
                cell(results, **keys, component="task_position", metric="median_mm"), rel=1e-6, abs=1e-9
            )


def test_the_clinical_assessment_judges_every_model_by_its_image(smoke_project):
    """Every family of both directions judged by its landmarks (worst of the isocentre and a 100 mm cube's
    corners) at the isocentre and at the detector; the exact IK at 0; the DRRs of the aimed views compared."""
    families = set(smoke_params()["model"])
    for dof in DOFS:
        summary = json.loads((smoke_project / f"reports/metrics/assess/dof{dof}.json").read_text())
        exact = summary["ik"]["exact_ik"]
        assert exact["isocentre_mm_p95"] < 1e-6 and exact["within_1mm"] == 1.0 and exact["answered"] == 1.0
        table = pd.read_csv(smoke_project / f"reports/assess/dof{dof}.csv")
        assert set(table.loc[table["direction"] == "ik", "family"]) == families | {"exact_ik"}
        assert set(table.loc[table["direction"] == "fk", "family"]) == families
        for direction in ("fk", "ik"):
            for family in families:
                numbers = summary[direction][family]
                assert numbers["within_1mm"] <= numbers["within_5mm"]
                assert numbers["centre_mm_median"] <= numbers["isocentre_mm_median"]
        drr = pd.read_csv(smoke_project / f"reports/assess/drr_dof{dof}.csv")
        learned = drr[drr["family"] != "exact_ik"]
        assert set(learned["family"]) == families and learned["ncc"].between(-1.0, 1.0).all()
        assert (smoke_project / f"reports/figures/assess_dof{dof}.png").stat().st_size > 5_000


def test_interpretability_tables_and_trees(smoke_project):
    table = pd.read_csv(smoke_project / "reports/interpret/dof9.csv")
    joints = ["CL", "CV", "CW", "CH", "CT", "CO", "TV", "TL", "TT"]
    permutation = table[table["kind"] == "permutation"]
    assert set(permutation["family"]) == set(smoke_params()["model"])
    assert len(permutation) == len(smoke_params()["model"]) * 6 * 9 and set(permutation["joint"]) == set(
        joints
    )
    impurity = table[table["kind"] == "impurity"]
    # through public API only: RF publishes feature_importances_ and its trees, LightGBM its split gains
    assert set(impurity["family"]) == {"rf", "gbm"}
    # the forest's values are scikit-learn's own feature_importances_, summed over a joint's sin and cos
    # (feature names from the encoding: "sin CW", "cos CW", "CL")
    from carmkin.learning.models import load_model

    forest = load_model(smoke_project / "models/dof9/fk-rf.joblib")
    for component, estimator in forest.estimators.items():
        final = estimator[-1] if hasattr(estimator, "steps") else estimator
        names = forest.task.feature_names()
        expected = pd.Series(final.feature_importances_, index=[n.split()[-1] for n in names])
        expected = expected.groupby(level=0).sum()
        ours = impurity[(impurity["family"] == "rf") & (impurity["component"] == component)]
        assert np.allclose(ours.set_index("joint")["value"].loc[expected.index], expected, rtol=1e-8, atol=0)
    figures = {p.stem for p in (smoke_project / "reports/figures/interpret/dof9").glob("*.png")}
    assert figures == {"tree_rf", "importance_permutation", "importance_impurity"}
    for name in figures:
        assert (smoke_project / f"reports/figures/interpret/dof9/{name}.png").stat().st_size > 20_000


def test_domain_validation_for_every_family(smoke_project):
    results = pd.read_csv(smoke_project / "reports/results.csv")
    domain = results[results["split"].isin(["domain_val", "domain_test"])]
    params = smoke_params()
    for dof in DOFS:  # every family, both subsets, both directions, at every DoF
        cells = domain[domain["dof"] == dof].groupby(["family", "split", "direction"]).size()
        assert len(cells) == len(params["model"]) * 2 * len(params["train"]["directions"])
        index = pd.read_parquet(smoke_project / f"data/splits/dof{dof}/index.parquet")
        free = index[index["domain_split"].notna()]
        # whole workspace clusters are withheld: no cluster has samples both withheld and trained on
        withheld = free.groupby("domain_cluster")["domain_split"].agg(lambda s: set(s) == {"test"})
        split = free["domain_cluster"].map(withheld)
        assert ((free["domain_split"] == "test") == split).all()
        assert (free["domain_split"] == "test").mean() >= params["split"]["domain"]["test_fraction"]


def test_ik_baseline_and_hybrid_cli_on_held_back_poses(smoke_project, tmp_path):
    for dof in DOFS:
        summary = json.loads((smoke_project / f"reports/metrics/baseline/dof{dof}.json").read_text())
        assert set(summary["ik"]) == {"analytic", "ml", "numeric", "hybrid"}
        assert summary["ik"]["hybrid"]["success"] >= 0.97 and summary["ik"]["numeric"]["success"] >= 0.97
        analytic = summary["ik"]["analytic"]  # test poses of free samples: all reached within the limits
        assert analytic["within_limits"] == 1.0 and analytic["position_median_mm"] < 1e-6
        assert (
            analytic["success"] + analytic["collides"] == pytest.approx(1.0)
            and analytic["iterations_mean"] == 0
        )
        fk = summary["fk"]  # every learned FK family timed beside the analytic FK
        assert set(fk) == {"analytic", *(f"learned.{f}" for f in smoke_params()["model"])}
        near = summary["near"]["analytic"]  # poses next to the table: exact, free solutions exist (sampled)
        assert near["n"] > 0 and near["success"] >= 0.99 and near["position_median_mm"] < 1e-6
        seeds = summary["hybrid_seeds"]
        assert set(seeds) == set(smoke_params()["model"]) and summary["hybrid_seed"] in seeds
        assert summary["ik"]["hybrid"]["model_family"] == summary["hybrid_seed"]
        passing = {f: r["time_us_p50"] for f, r in seeds.items() if r["success"] >= 0.999}
        if passing:  # the rule: the fastest seed among those solving 99.9% of the test poses ...
            assert summary["hybrid_seed"] == min(passing, key=passing.get)
        else:  # ... else the most successful
            assert seeds[summary["hybrid_seed"]]["success"] == max(r["success"] for r in seeds.values())
        joints = pd.read_csv(smoke_project / f"reports/baseline/joints_dof{dof}.csv")
        assert set(joints["joint"]) == set(DOF_CONFIGURATIONS[dof])
        ranges = CarmTable(dof).joints  # clipped to the limits, no joint can be off by more than its range
        span = {j.code: j.limits_in_file_units[1] - j.limits_in_file_units[0] for j in ranges}
        assert all(0 <= r.mae <= span[r.joint] for r in joints.itertuples())
        assert (smoke_project / f"reports/figures/baseline_dof{dof}.png").stat().st_size > 10_000
    samples = pd.read_parquet(smoke_project / "data/raw/dof9/samples.parquet")
    index = pd.read_parquet(smoke_project / "data/splits/dof9/index.parquet")
    held_back = samples[samples["sample"].isin(index.loc[index["split"] == "test", "sample"])]
    poses = tmp_path / "poses.csv"
    held_back[["tx", "ty", "tz", "rx", "ry", "rz"]].to_csv(poses, index=False)
    out = tmp_path / "joints.csv"
    run_tool(
        [
            "carmkin",
            "ik",
            "--dof",
            "9",
            "--input",
            str(poses),
            "--output",
            str(out),
            "--method",
            "hybrid",
            "--patient",
            "none",  # the held-back poses are the table-only dataset's
            "--no-progress",
        ],
        cwd=smoke_project,
    )
    joints = pd.read_csv(out)
    assert len(joints) == len(held_back) >= 50
    assert (joints["pos_err_mm"] < 0.01).all() and (joints["rot_err_deg"] < 0.01).all()
    assert joints["within_limits"].all() and not joints["collides"].any()


def test_the_plan_stage_measures_every_segment_of_both_sets(smoke_project):
    """Per DoF: every segment of the seeded test sequences and of the tour of the named views, the summary
    recomputed from the table, and at 9 DoF the direct interpolation of some test pair touching the table
    while the planner reaches it around the table."""
    params = smoke_params()["planning"]
    for dof in DOFS:
        table = pd.read_csv(smoke_project / f"reports/plan/dof{dof}.csv")
        stage = params["stage"]
        tour = (len(params["views"]) * len(stage["positions"])) - 1
        assert (table["set"] == "sequences").sum() == stage["sequences"] * (stage["length"] - 1)
        assert (table["set"] == "tour").sum() == tour
        assert set(table["status"]) <= {"direct", "planned", "failed"}
        touching = table[table["direct_touches"] == True]  # noqa: E712 (NaN where a waypoint failed)
        assert (touching["status"] != "direct").all()  # a direct segment is certified free
        reached = table[table["status"] != "failed"]
        assert (reached["min_clearance_mm"] > 0).all()
        assert (reached["duration_s"] >= reached["time_optimal_s"]).all()
        summary = json.loads((smoke_project / f"reports/metrics/plan/dof{dof}.json").read_text())
        for kind, rows in table.groupby("set"):
            assert summary[kind]["segments"] == len(rows)
            assert summary[kind]["planned"] == pytest.approx((rows["status"] == "planned").mean())
        if dof == 9:
            sequences = table[table["set"] == "sequences"]
            assert len(touching) > 0 and (touching["status"] == "planned").any()
            assert (sequences["status"] != "failed").all()


def test_study_report_links_every_figure(smoke_project):
    import re

    text = (smoke_project / "reports/report.md").read_text()
    for heading in (
        "## Paper against carmkin",
        "## Noise robustness",
        "## Domain-level validation",
        "## Revalidation of predicted IK",
        "## Interpretability",
        "## Runtime",
        "## IK baseline",
        "## Motion between configurations",
        "## Clinical assessment",
        "## Stage times",
    ):
        assert heading in text
    # the stage times, from the MLflow records of this pipeline run
    timed = re.findall(r"^\| (\w+) \| (\d|-) \| [\d.]+ \|$", text, flags=re.MULTILINE)
    expected = {
        (s, str(d)) for s in ("generate", "split", "train", "evaluate", "plan", "assess") for d in DOFS
    }
    assert expected <= set(timed) and ("results", "-") in timed and not any(s == "report" for s, _ in timed)
    links = re.findall(r"!\[[^]]*\]\(([^)]+)\)", text)
    # five per DoF and direction, the three interpretability figures of 9-DoF (tree_rf, two importances), the
    # planning figure and the assessment's DRR figure per DoF, the supplementary figure of each paper family
    from carmkin.reporting.evidence import PAPER_FAMILIES

    supplementary = [f"figures/report/supplementary_ik_{f}_dof{max(DOFS)}.png" for f in PAPER_FAMILIES]
    assert len(links) == len(DOFS) * 2 * 5 + 3 + 2 * len(DOFS) + len(supplementary)
    assert [link for link in links if "supplementary" in link] == supplementary
    for link in links:
        assert (smoke_project / "reports" / link).stat().st_size > 5_000, link
    assert len(list((smoke_project / "reports/figures/report").glob("heatmap_*.png"))) == len(DOFS) * 2 * 3


def test_every_review_stage_is_an_mlflow_run_with_artifacts(smoke_project):
    from mlflow import MlflowClient

    client = MlflowClient(f"sqlite:///{smoke_project / 'mlflow.db'}")
    experiment = client.get_experiment_by_name("carmkin")
    runs = client.search_runs([experiment.experiment_id], "attributes.status = 'FINISHED'", max_results=50000)
    seen = {(r.data.tags["stage"], r.data.tags.get("dof")) for r in runs}
    for stage in ("robustness", "domain", "revalidate", "baseline", "plan"):
        assert {(stage, str(dof)) for dof in DOFS} <= seen
    assert ("interpret", "9") in seen and ("report", None) in seen
    report = next(r for r in runs if r.data.tags["stage"] == "report")
    artifacts = {a.path for a in client.list_artifacts(report.info.run_id)}
    assert "report.md" in artifacts and "figures" in artifacts


def test_mlflow_server_serves_runs_tags_metrics_and_registered_models(smoke_project):
    import urllib.request

    from carmkin.reporting.screenshot import free_port, wait_for_server
    from tests.conftest import tool_env

    port = free_port()
    server = subprocess.Popen(
        [
            "mlflow",
            "server",
            "--backend-store-uri",
            f"sqlite:///{smoke_project / 'mlflow.db'}",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--workers",
            "1",
        ],
        cwd=smoke_project,
        env=tool_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    base = f"http://127.0.0.1:{port}"

    def call(path: str, body: dict | None = None) -> dict:
        data = json.dumps(body).encode() if body is not None else None
        request = urllib.request.Request(base + path, data=data, headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(request, timeout=30) as response:
            return json.loads(response.read() or b"{}")

    try:
        try:
            wait_for_server(base, server)
        except RuntimeError as exc:
            pytest.fail(f"{exc}:\n{server.stderr.read().decode()[-2000:]}")
        experiment = call("/api/2.0/mlflow/experiments/get-by-name?experiment_name=carmkin")["experiment"]
        found = call(
            "/api/2.0/mlflow/runs/search",
            {
                "experiment_ids": [experiment["experiment_id"]],
                "filter": "tags.stage = 'train' and tags.family = 'gbm' "
                "and tags.direction = 'ik' and tags.dof = '9'",
                "max_results": 1000,
            },
        )["runs"]
        studies = [
            r
            for r in found
            if not any(t["key"] == "optuna_trial" for t in r["data"].get("tags", []))
            and any(t["key"] == "optuna_study" for t in r["data"].get("tags", []))
        ]
        assert {next(t["value"] for t in r["data"]["tags"] if t["key"] == "component") for r in studies} == {
            "CL",
            "CV",
            "CW",
            "CH",
            "CT",
            "CO",
            "TV",
            "TL",
            "TT",
        }
        assert all(any(m["key"] == "best_cv_mse" for m in r["data"]["metrics"]) for r in studies)
        evaluated = call(
            "/api/2.0/mlflow/runs/search",
            {
                "experiment_ids": [experiment["experiment_id"]],
                "filter": "tags.stage = 'evaluate' and tags.family = 'ridge'",
                "max_results": 100,
            },
        )["runs"]
        metrics = {m["key"] for r in evaluated for m in r["data"].get("metrics", [])}
        assert {"test.overall.mae", "test.task_position.median_mm"} <= metrics
        models = call("/api/2.0/mlflow/registered-models/search?max_results=100")["registered_models"]
        assert {m["name"] for m in models} == {f"carmkin-{d}-{n}dof" for d in ("fk", "ik") for n in DOFS}
        best = call("/api/2.0/mlflow/registered-models/alias?name=carmkin-ik-9dof&alias=best")[
            "model_version"
        ]
        assert any(t["key"] == "family" for t in best["tags"])
    finally:
        server.terminate()
        server.wait(timeout=30)


def test_dvc_plots_show_renders_the_plot_data(smoke_project):
    shown = json.loads(run_tool(["dvc", "plots", "show", "--json"], cwd=smoke_project).stdout)["data"]
    assert {
        "robustness_fk_dof9",
        "robustness_ik_dof9",
        "reports/figures/report/heatmap_fk_mae_dof9.png",
    } <= set(shown)
    curve = shown["robustness_fk_dof9"][0]["content"]
    assert "sigma" in json.dumps(curve) and "fk_mlp_small" in json.dumps(curve)


def test_no_pose_is_shared_between_subsets(smoke_project):
    for dof in DOFS:
        samples = pd.read_parquet(smoke_project / f"data/raw/dof{dof}/samples.parquet")
        index = pd.read_parquet(smoke_project / f"data/splits/dof{dof}/index.parquet")
        poses = samples.set_index("sample")[["tx", "ty", "tz", "rx", "ry", "rz"]].round(9)
        subsets = {
            name: set(map(tuple, poses.loc[index.loc[index["split"] == name, "sample"]].to_numpy()))
            for name in ("train", "val", "test")
        }
        assert sum(map(len, subsets.values())) == len(index)  # no pose twice, even within a subset
        assert not subsets["train"] & subsets["val"] and not subsets["train"] & subsets["test"]
        assert not subsets["val"] & subsets["test"]


def test_scalers_and_pca_saw_only_the_training_rows(smoke_project, monkeypatch):
    import joblib

    from carmkin.data.samples import learning_frames

    monkeypatch.chdir(smoke_project)
    samples = pd.read_parquet("data/raw/dof9/samples.parquet")
    index = pd.read_parquet("data/splits/dof9/index.parquet")
    for direction in ("fk", "ik"):
        for family in smoke_params()["model"]:
            model = joblib.load(f"models/dof9/{direction}-{family}.joblib")
            train = model.task.features(learning_frames(samples, index, direction, "train")[0])
            every = np.vstack(
                [
                    train,
                    *(
                        model.task.features(learning_frames(samples, index, direction, s)[0])
                        for s in ("val", "test")
                    ),
                ]
            )
            for estimator in model.estimators.values():
                estimator = getattr(
                    estimator, "estimator", estimator
                )  # a multi-output family's shared network
                scaler = (
                    estimator.scaler_
                    if hasattr(estimator, "scaler_")
                    else estimator[1 if family == "ridge_kin" else 0]
                )
                seen = estimator[0].transform(train) if family == "ridge_kin" else train
                assert np.allclose(scaler.mean_, seen.mean(axis=0), rtol=0, atol=1e-12), (direction, family)
                if family != "ridge_kin":
                    assert not np.allclose(scaler.mean_, every.mean(axis=0), rtol=0, atol=1e-9)
                with_pca = family.startswith("mlp_pca")  # mlp_pca and mlp_pca_multi
                assert (getattr(estimator, "pca_", None) is not None) == with_pca, family
                if with_pca:
                    assert np.allclose(estimator.pca_.mean_, scaler.transform(train).mean(axis=0), atol=1e-9)


def finished(second_run: dict) -> Path:
    """The second run's project, once its `dvc repro` has ended well."""
    process = second_run["process"]
    try:
        process.wait(timeout=SMOKE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        log = second_run["log"].read_text()[-4000:]
        pytest.fail(f"the second run did not finish in {SMOKE_TIMEOUT_S} s:\n{log}")
    assert process.returncode == 0, second_run["log"].read_text()[-4000:]
    return second_run["project"]


def test_a_second_run_from_scratch_gives_the_same_data_and_metrics(smoke_project, second_run):
    """A second fresh sandbox with the same smoke params but fewer families (its `dvc repro evaluate@9` ran
    beside ``smoke_project``'s, itself from scratch): the same bytes for data and splits, and the same metrics
    for every family both trained."""
    second = finished(second_run)
    for dof in DOFS:
        for stage, name in (
            ("generate", "data/raw/dof{}/samples.parquet"),
            ("split", "data/splits/dof{}/index.parquet"),
        ):
            hashes = [sha256_file(p / name.format(dof)) for p in (smoke_project, second)]
            recorded = [
                json.loads((p / f"reports/metrics/{stage}/dof{dof}.json").read_text())["sha256"]
                for p in (smoke_project, second)
            ]
            assert hashes[0] == hashes[1] and recorded == hashes
    results = [pd.read_csv(p / f"reports/results/dof{DOFS[0]}.csv") for p in (smoke_project, second)]
    keys = ["direction", "family", "component", "split", "metric"]
    shared = results[1][results[1]["family"] != ADDED_FAMILY]
    merged = results[0].merge(shared, on=keys, suffixes=("_first", "_second"))
    assert len(merged) == len(shared) > 0 and set(merged["family"]) == set(SECOND_RUN_FAMILIES)
    accuracy = merged[merged["component"] != "runtime"]  # runtimes are measured, not computed
    # stated tolerance: 1e-9 relative (same seeds, same single-threaded fits; torch on CPU is
    # deterministic here)
    assert np.allclose(accuracy["value_first"], accuracy["value_second"], rtol=1e-9, atol=1e-12)


def test_a_family_added_by_one_conf_file_is_tuned_refit_and_evaluated(second_run):
    """``conf/model/tree.yaml`` and no code (tests.conftest.ADDED_FAMILY_CONF: a scikit-learn decision tree
    named in the conf): the second run tuned its grid for every component, refit it and scored it with every
    metric the paper's families get; on FK translations it beats predicting the mean."""
    from carmkin.learning.models import load_model

    project = finished(second_run)
    dof = DOFS[0]
    optima = pd.read_csv(project / f"reports/train/optima_dof{dof}.csv")
    added = optima[optima["family"] == ADDED_FAMILY]
    assert set(added["direction"]) == {"fk", "ik"} and len(added) == 6 + dof
    grid = smoke_params()["tuning"]["max_grid_points"]  # of its 2 x 2 grid, the points the profile allows
    assert (added["source"] == "tuned").all() and (added["trials_complete"] == min(grid, 4)).all()
    for chosen in added["hyperparameters"].map(json.loads):
        assert chosen["max_depth"] in (4, 8) and chosen["min_samples_leaf"] in (1, 4)
    model = load_model(project / f"models/dof{dof}/fk-{ADDED_FAMILY}.joblib")
    assert model.family == ADDED_FAMILY
    assert type(model.estimators["tx"][-1]).__name__ == "DecisionTreeRegressor"
    results = pd.read_csv(project / f"reports/results/dof{dof}.csv")
    scored = results[results["family"] == ADDED_FAMILY]
    reference = results[results["family"] == SECOND_RUN_FAMILIES[0]]
    for direction in ("fk", "ik"):
        cells = lambda table: set(  # noqa: E731
            map(tuple, table[table["direction"] == direction][["component", "split", "metric"]].to_numpy())
        )
        assert cells(scored) == cells(reference)
    r2 = scored[(scored["split"] == "test") & (scored["metric"] == "r2")].set_index(
        ["direction", "component"]
    )
    assert all(r2.loc[("fk", c), "value"] > 0 for c in ("tx", "ty", "tz"))


def test_the_booster_comparison_runs_on_the_projects_data(smoke_project):
    out = run_tool(
        [sys.executable, "-m", "carmkin.bench.gbm", "--dof", str(DOFS[0]), "--trees", "10", "--seeds", "2"],
        cwd=smoke_project,
    ).stdout
    rows = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    verdicts = {r["component"]: r for r in rows if "within_spread" in r}
    assert set(verdicts) == {"tx", "ty", "tz", "rx", "ry", "rz"}
    scored = {(r["component"], r["booster"]): r for r in rows if "booster" in r}
    assert {booster for _, booster in scored} == {"exact", "lightgbm"}
    for component, verdict in verdicts.items():  # the verdict follows from the scores it prints ...
        exact, fine = scored[component, "exact"], scored[component, "lightgbm"]
        difference = abs(exact["test_mae_mean"] - fine["test_mae_mean"])
        assert verdict["mean_difference"] == pytest.approx(difference)
        assert verdict["seed_std"] == pytest.approx(max(exact["test_mae_std"], fine["test_mae_std"]))
        assert verdict["within_spread"]  # ... and LightGBM on fine bins matches the exact one within seeds


def test_trees_boosting_and_neighbours_predict_the_same_bits_under_another_cpus_kernels(smoke_project):
    """`carmkin.bench.machines`: refit under the BLAS, MKL and torch kernels of CPUs without AVX-512 or AVX2,
    the forest (predicting in tree order), LightGBM and KNN give the same bits."""
    families = ["knn", "rf", "gbm"]
    bench = [sys.executable, "-m", "carmkin.bench.machines", "--dof", str(DOFS[0]), "--seeds", "1"]
    out = run_tool([*bench, "--families", ",".join(families)], cwd=smoke_project).stdout
    rows = {r["model"]: r for r in (json.loads(line) for line in out.splitlines() if line.startswith("{"))}
    assert set(rows) == {f"{d}/{f}" for d in ("fk", "ik") for f in families}
    for row in rows.values():
        assert row["kernels"] == ["native", "avx2", "avx"], row
        assert row["same_bits"] and row["kernel_rel"] == 0, row
