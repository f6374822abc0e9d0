"""End to end on a fresh sandbox of its own: `dvc exp run -S` reaches the stage."""

from __future__ import annotations

import json

import pandas as pd
import pytest
import yaml

from carmkin.cli.sandbox import make_sandbox
from carmkin.config import compose
from tests.conftest import ROOT, TOOL_TIMEOUT_S, run_tool

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(TOOL_TIMEOUT_S + 300)]  # above its one command's deadline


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
