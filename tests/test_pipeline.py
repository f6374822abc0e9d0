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
    runs = client.search_runs([experiment.experiment_id], max_results=100)
    seen = {(r.data.tags["stage"], int(r.data.tags["dof"])) for r in runs}
    assert seen == {(stage, dof) for stage in ("generate", "split") for dof in DOFS}
    assert {r.info.status for r in runs} == {"FINISHED"}
    assert len({r.data.tags["pipeline_id"] for r in runs}) == 1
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
    run_tool(["dvc", "exp", "run", *[arg for o in overrides for arg in ("-S", o)]], cwd=project)
    params = yaml.safe_load((project / "params.yaml").read_text())
    assert params == compose(overrides, conf_dir=project / "conf")  # DVC composed conf/ with the overrides
    summary = json.loads((project / "reports/metrics/generate/dof5.json").read_text())
    assert summary["seed"] == 7 and summary["target_free"] == 123 and summary["counts"]["free"] == 123
    samples = pd.read_parquet(project / "data/raw/dof5/samples.parquet")
    assert (samples["label"] == "free").sum() == 123
