"""End to end: the real DVC pipeline on the smoke profile in a sandbox copy, and `dvc exp run -S`."""

from __future__ import annotations

import json

import pandas as pd
import pytest
import yaml

from carmkin.config import compose
from carmkin.dataset import sample_columns
from carmkin.files import sha256_file
from carmkin.sandbox import make_sandbox
from tests.conftest import ROOT, run_tool

pytestmark = pytest.mark.e2e
DOFS = (5, 6, 7, 8, 9)


def smoke_params() -> dict:
    return compose(["profile=smoke"], conf_dir=ROOT / "conf")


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
        withheld = set(index.loc[index["domain_split"] == "test", "domain_cluster"])
        assert withheld.isdisjoint(index.loc[index["domain_split"] != "test", "domain_cluster"])


def test_mlflow_holds_every_stage_run(smoke_project):
    from mlflow import MlflowClient

    client = MlflowClient(f"sqlite:///{smoke_project / 'mlflow.db'}")
    experiment = client.get_experiment_by_name("carmkin")
    every_run = client.search_runs([experiment.experiment_id], max_results=50000)
    runs = [r for r in every_run if r.data.tags["stage"] in ("generate", "split")]
    seen = {(r.data.tags["stage"], int(r.data.tags["dof"])) for r in runs}
    assert seen == {(stage, dof) for stage in ("generate", "split") for dof in DOFS} and len(runs) == 10
    assert {r.info.status for r in every_run} == {"FINISHED"}
    top_level = [r for r in every_run if "mlflow.parentRunId" not in r.data.tags]
    assert len({r.data.tags["pipeline_id"] for r in top_level}) == 1
    for run in runs:
        assert run.data.tags["profile"] == "smoke" and len(run.data.tags["git_commit"]) >= 40
        artifacts = {a.path for a in client.list_artifacts(run.info.run_id)}
        assert f"dof{run.data.tags['dof']}.json" in artifacts and any(a.endswith(".png") for a in artifacts)
        if run.data.tags["stage"] == "generate":
            assert run.data.metrics["counts.free"] == smoke_params()["generate"]["n_free"][f"dof{run.data.tags['dof']}"]
            assert run.data.metrics["samples_per_s"] > 0 and run.data.params["generate.seed"] == "2026"


def test_metrics_are_visible_to_dvc_and_a_second_repro_does_nothing(smoke_project):
    shown = json.loads(run_tool(["dvc", "metrics", "show", "--json"], cwd=smoke_project).stdout)
    files = next(iter(shown.values()))["data"]
    assert "reports/metrics/generate/dof9.json" in files and "reports/metrics/split/dof5.json" in files
    before = sha256_file(smoke_project / "dvc.lock")
    again = run_tool(["dvc", "repro"], cwd=smoke_project)
    assert "Running stage" not in again.stdout
    assert sha256_file(smoke_project / "dvc.lock") == before


def test_exp_run_set_param_reaches_the_stage(tmp_path):
    project = make_sandbox(tmp_path / "exp", ["profile=smoke", "dofs=[5]"], root=ROOT)
    overrides = ["profile=smoke", "dofs=[5]", "generate.seed=7", "generate.n_free.dof5=123"]
    run_tool(["dvc", "exp", "run", *[arg for o in overrides for arg in ("-S", o)], "generate@5"], cwd=project)
    params = yaml.safe_load((project / "params.yaml").read_text())
    assert params == compose(overrides, conf_dir=project / "conf")  # DVC composed conf/ with the overrides
    summary = json.loads((project / "reports/metrics/generate/dof5.json").read_text())
    assert summary["seed"] == 7 and summary["target_free"] == 123 and summary["counts"]["free"] == 123
    samples = pd.read_parquet(project / "data/raw/dof5/samples.parquet")
    assert (samples["label"] == "free").sum() == 123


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
        cells |= {("task", s, m) for s in ("train", "val", "test") for m in ("within_1mm_1deg", "within_limits")}
    return cells | {("runtime", "test", m) for m in ("fit_s", "latency_p50_ms", "latency_p99_ms", "throughput_per_s")}


def test_results_table_is_complete_and_finite(smoke_project):
    from carmkin.robot import DOF_CONFIGURATIONS

    results = pd.read_csv(smoke_project / "reports/results.csv")
    assert list(results.columns) == ["profile", "dof", "direction", "family", "component", "split", "metric", "value"]
    assert results["value"].notna().all() and (results["value"].abs() < float("inf")).all()
    assert set(results["profile"]) == {"smoke"}
    families = set(smoke_params()["model"])
    assert families == {"ridge", "knn", "rf", "gbm", "mlp", "mlp_pca", "ridge_kin"}
    for dof in DOFS:
        for direction in ("fk", "ik"):
            part = results[(results["dof"] == dof) & (results["direction"] == direction)]
            assert set(part["family"]) == families
            for family, rows in part.groupby("family"):
                cells = set(zip(rows["component"], rows["split"], rows["metric"]))
                assert cells == expected_cells(direction, list(DOF_CONFIGURATIONS[dof])), (dof, direction, family)
                assert not rows.duplicated(["component", "split", "metric"]).any()
    evaluate = json.loads((smoke_project / "reports/metrics/evaluate/dof9.json").read_text())
    assert evaluate["test"]["fk/ridge/overall/mae"] == pytest.approx(
        results.query("dof == 9 and direction == 'fk' and family == 'ridge' and component == 'overall' "
                      "and split == 'test' and metric == 'mae'")["value"].item())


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
    assert len(studies) == n_components * 7 and len(trials) >= len(studies)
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
    assert list(predicted.columns) == ["tx", "ty", "tz", "rx", "ry", "rz"] and predicted.notna().all().all()
    signature = model.metadata.get_input_schema().input_names()
    assert signature == ["CL", "CV", "CW", "CH", "CT", "CO", "TV", "TL", "TT"]


def test_comparison_report_lists_every_paper_cell(smoke_project):
    from carmkin.paper import PAPER_CELLS

    text = (smoke_project / "reports/results.md").read_text()
    for cell in PAPER_CELLS:
        row = next(line for line in text.splitlines() if line.startswith(f"| {cell.dof}-DoF {cell.what} |"))
        assert "n/a" not in row and row.count("|") == 6
    for dof in DOFS:
        assert f"| carmkin-ik-{dof}dof |" in text and f"| {dof} | ridge_kin |" in text
