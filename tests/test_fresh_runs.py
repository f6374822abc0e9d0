"""End to end on fresh sandboxes of their own: `dvc exp run -S` reaches the stage, and two runs from
scratch give the same bytes and metrics."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import yaml

from carmkin.cli.sandbox import make_sandbox
from carmkin.config import compose
from carmkin.files import sha256_file
from tests.conftest import ROOT, run_tool

pytestmark = pytest.mark.e2e


def test_exp_run_set_param_reaches_the_stage(tmp_path):
    project = make_sandbox(tmp_path / "exp", ["profile=smoke", "dofs=[5]", "interpret.dofs=[5]"], root=ROOT)
    overrides = [
        "profile=smoke",
        "dofs=[5]",
        "interpret.dofs=[5]",
        "generate.seed=7",
        "generate.n_free.dof5=123",
    ]
    run_tool(["dvc", "exp", "run", *[arg for o in overrides for arg in ("-S", o)], "generate@5"], cwd=project)
    params = yaml.safe_load((project / "params.yaml").read_text())
    assert params == compose(overrides, conf_dir=project / "conf")  # DVC composed conf/ with the overrides
    summary = json.loads((project / "reports/metrics/generate/dof5.json").read_text())
    assert summary["seed"] == 7 and summary["target_free"] == 123 and summary["counts"]["free"] == 123
    samples = pd.read_parquet(project / "data/raw/dof5/samples.parquet")
    assert (samples["label"] == "free").sum() == 123


def test_two_runs_from_scratch_give_the_same_data_and_metrics(tmp_path):
    """Two fresh sandboxes, same smoke params: the same bytes for data and splits (5- and 9-DoF), and
    the same 5-DoF metrics. Independent of ``smoke_project`` so that it can run beside it."""
    target = ["evaluate@5", "split@9"]
    first, second = (
        make_sandbox(tmp_path / name, ["profile=smoke"], root=ROOT) for name in ("first", "second")
    )
    for project in (first, second):
        run_tool(["dvc", "repro", *target], cwd=project)
    for dof in (5, 9):
        for stage, name in (
            ("generate", "data/raw/dof{}/samples.parquet"),
            ("split", "data/splits/dof{}/index.parquet"),
        ):
            hashes = [sha256_file(p / name.format(dof)) for p in (first, second)]
            recorded = [
                json.loads((p / f"reports/metrics/{stage}/dof{dof}.json").read_text())["sha256"]
                for p in (first, second)
            ]
            assert hashes[0] == hashes[1] and recorded == hashes
    results = [pd.read_csv(p / "reports/results/dof5.csv") for p in (first, second)]
    keys = ["direction", "family", "component", "split", "metric"]
    merged = results[0].merge(results[1], on=keys, suffixes=("_first", "_second"))
    assert len(merged) == len(results[0]) == len(results[1]) > 0
    accuracy = merged[merged["component"] != "runtime"]  # runtimes are measured, not computed
    # stated tolerance: 1e-9 relative (same seeds, same single-threaded fits; torch on CPU is deterministic
    # here)
    assert np.allclose(accuracy["value_first"], accuracy["value_second"], rtol=1e-9, atol=1e-12)
