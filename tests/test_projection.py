"""`python -m carmkin.bench.projection`: the cost table from real MLflow stage runs, and its verdict."""

from __future__ import annotations

import mlflow
import pytest
import yaml

from carmkin.bench.projection import main
from carmkin.reporting.study import stage_time_table

EPOCH = 1.8e9  # s: MLflow takes a start time of 0 as "now"
DVC_YAML = {"stages": {"train": {"foreach": "${dofs}", "do": {"cmd": "t"}}, "report": {"cmd": "r"}}}


def project(tmp_path, runs: list[tuple[str, str | None, float, float]], nested: bool = False) -> str:
    """A dvc.yaml (train per DoF of [5, 9], then report), its params, and a sqlite MLflow store holding
    ``runs`` (stage, DoF, start s, end s after an epoch in 2026) as FINISHED top-level stage runs."""
    (tmp_path / "dvc.yaml").write_text(yaml.safe_dump(DVC_YAML, sort_keys=False))
    (tmp_path / "params.yaml").write_text(yaml.safe_dump({"dofs": [5, 9], "tracking": {"experiment": "x"}}))
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    client = mlflow.MlflowClient(tracking_uri=uri)
    experiment = client.create_experiment("x")
    for stage, dof, start, end in runs:
        start, end = start + EPOCH, end + EPOCH
        tags = {"stage": stage, **({"dof": dof} if dof else {}), "git_commit": "abcdef0123"}
        run = client.create_run(experiment, start_time=int(start * 1000), tags=tags)
        client.set_terminated(run.info.run_id, "FINISHED", end_time=int(end * 1000))
        if nested:  # a nested run inside it, never priced
            child = client.create_run(
                experiment,
                start_time=int(start * 1000),
                tags={**tags, "mlflow.parentRunId": run.info.run_id},
            )
            client.set_terminated(child.info.run_id, "FINISHED", end_time=int(start * 1000 + 5e6))
    return uri


def project_args(tmp_path, uri: str, budget: float) -> list[str]:
    return [
        "--store", uri,
        "--params", str(tmp_path / "params.yaml"),
        "--dvc-yaml", str(tmp_path / "dvc.yaml"),
        "--budget", str(budget),
    ]  # fmt: skip


def test_every_stage_priced_by_its_latest_run_plus_the_start_ups(tmp_path, capsys):
    # train@5 ran twice (the later run, 60 s, counts); gaps of 10 s between runs: 3 stages x 10 s start-up
    runs = [("train", "5", 0, 500), ("train", "5", 600, 660), ("train", "9", 670, 790)]
    runs.append(("report", "9", 800, 860))  # a stage run once that tags its DoF (headline, explain)
    uri = project(tmp_path, runs, nested=True)
    with pytest.raises(SystemExit) as within:
        main(project_args(tmp_path, uri, budget=4.5))
    assert within.value.code == 0
    out = capsys.readouterr().out
    assert out.index("train@5") < out.index("train@9") < out.index("report")  # dvc.yaml's order
    assert "stage runs 4.0 min + 3 start-ups x 10.0 s = 4.5 min" in out and "within the 4.5-minute" in out
    assert "train@9" in out and "abcdef0" in out
    with pytest.raises(SystemExit) as over:
        main(project_args(tmp_path, uri, budget=4.4))
    assert over.value.code == 1 and "OVER the 4.4-minute" in capsys.readouterr().out


def test_an_unmeasured_stage_makes_the_total_a_lower_bound_and_fails(tmp_path, capsys):
    uri = project(tmp_path, [("train", "5", 0, 60), ("report", None, 70, 130)])
    with pytest.raises(SystemExit) as lower:
        main(project_args(tmp_path, uri, budget=150))
    out = capsys.readouterr().out
    assert lower.value.code == 1
    assert "not measured, priced at 0 (the total is a lower bound): train@9" in out
    assert "not shown within the 150-minute budget" in out


def test_a_store_without_the_experiment_is_named(tmp_path):
    uri = project(tmp_path, [])
    (tmp_path / "params.yaml").write_text(yaml.safe_dump({"dofs": [5], "tracking": {"experiment": "other"}}))
    with pytest.raises(SystemExit, match="has no experiment 'other'"):
        main(project_args(tmp_path, uri, budget=150))


def test_a_stage_without_an_mlflow_run_can_be_priced_by_hand(tmp_path, capsys):
    uri = project(tmp_path, [("train", "5", 0, 60), ("train", "9", 70, 130)])
    with pytest.raises(SystemExit) as assumed:
        main([*project_args(tmp_path, uri, budget=150), "--assume", "report=0.5"])
    out = capsys.readouterr().out
    assert assumed.value.code == 0 and "report                0.5  assumed" in out
    assert "stage runs 2.5 min" in out
    with pytest.raises(SystemExit, match="names no stage .*: reprot .stages: .*report"):
        main([*project_args(tmp_path, uri, budget=150), "--assume", "reprot=0.5"])
    assert "stage runs" not in capsys.readouterr().out  # refused before any work
    with pytest.raises(SystemExit, match="expected STAGE=MINUTES"):
        main([*project_args(tmp_path, uri, budget=150), "--assume", "report"])


def stage_times_report(tmp_path, times: list[tuple[str, str, float]]) -> str:
    """A report.md whose "Stage times" section is the report stage's own table of ``times``."""
    lines = ["# carmkin study report", "", "## Stage times (this pipeline run's MLflow records)", ""]
    lines += [*stage_time_table(times), "", "## After it", "| train | 5 | 999.0 |"]
    path = tmp_path / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return str(path)


def test_a_reports_stage_times_price_what_no_store_measured(tmp_path, capsys):
    # train@9 comes from the store (120 s), train@5 and report from the report: report tags its DoF there
    uri = project(tmp_path, [("train", "9", 0, 120)])
    times = [("train", "5", 60.0), ("train", "9", 600.0), ("report", "9", 30.0)]
    report = stage_times_report(tmp_path, times)
    with pytest.raises(SystemExit) as priced:
        main([*project_args(tmp_path, uri, budget=150), "--report", report])
    out = capsys.readouterr().out
    assert priced.value.code == 0
    assert f"{'train@5':<16} {1.0:8.1f}  report" in out and f"{'report':<16} {0.5:8.1f}  report" in out
    assert "stage runs 3.5 min" in out  # 60 + 120 + 30 s: the store's train@9, not the report's 600 s
    without = tmp_path / "empty.md"
    without.write_text("# carmkin study report\n", encoding="utf-8")
    with pytest.raises(SystemExit, match="has no 'Stage times' table"):
        main([*project_args(tmp_path, uri, budget=150), "--report", str(without)])
    with pytest.raises(SystemExit, match="nothing prices the stages"):
        main(["--params", str(tmp_path / "params.yaml"), "--dvc-yaml", str(tmp_path / "dvc.yaml")])


def test_a_running_store_gives_this_machines_pace_and_the_runs_end(tmp_path, capsys):
    # priced: train@5 100 s, train@9 600 s, report 50 s (12.5 min + 3 start-ups x 13.8 s); the running
    # machine took 200 s for train@5: pace 2.00, the end at 200 s + 2 x 650 s + 2 start-ups of its own (a
    # store of one run measured none: 0 s)
    times = [("train", "5", 100.0), ("train", "9", 600.0), ("report", "", 50.0)]
    report = stage_times_report(tmp_path, times)
    running = project(tmp_path, [("train", "5", 0, 200)])  # with the dvc.yaml and params it is run on
    args = ["--params", str(tmp_path / "params.yaml"), "--dvc-yaml", str(tmp_path / "dvc.yaml")]
    with pytest.raises(SystemExit) as over:
        main([*args, "--report", report, "--running", running, "--budget", "25"])
    out = capsys.readouterr().out
    assert "1 finished stages took 3.3 min against 1.7 priced: this machine's pace is 2.00x" in out
    assert "ends after about 25.0 min (3.3 to the last finished stage + 2 stages 21.7)" in out
    assert "projected 13.2 min: within" in out  # the priced total is within 24.9 below: the pace is not
    assert over.value.code == 0  # 25.0 <= 25
    with pytest.raises(SystemExit) as late:
        main([*args, "--report", report, "--running", running, "--budget", "24.9"])
    assert late.value.code == 1 and "OVER the 24.9-minute budget" in capsys.readouterr().out
