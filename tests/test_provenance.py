"""The provenance stamp: a pipeline's rewritten outputs leave it clean, any other change makes it dirty."""

from __future__ import annotations

import subprocess

from carmkin.provenance import git_commit


def git(repo, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=repo, check=True, capture_output=True, text=True).stdout.strip()


def test_stamp_ignores_the_pipelines_outputs_only(tmp_path):
    repo = tmp_path / "project"
    (repo / "reports" / "metrics").mkdir(parents=True)
    (repo / "src").mkdir()
    for name in ("dvc.lock", "reports/metrics/a.json", "src/stage.py", "reports.txt"):
        (repo / name).write_text("0\n")
    git(repo, "init", "-q")
    git(repo, "add", "-A")
    git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "init")
    head = git(repo, "rev-parse", "HEAD")
    assert git_commit(repo) == head

    (repo / "dvc.lock").write_text("1\n")
    (repo / "reports/metrics/a.json").unlink()  # DVC removes a stage's outs before running it
    assert git_commit(repo) == head
    assert git_commit(repo / "src") == head  # the same answer from a subfolder

    (repo / "reports.txt").write_text("1\n")  # not an output: its name only starts like one
    assert git_commit(repo) == head + "-dirty"
    git(repo, "checkout", "-q", "--", "reports.txt")
    (repo / "src/stage.py").write_text("1\n")
    assert git_commit(repo) == head + "-dirty"


def test_stamp_outside_git_is_unknown(tmp_path):
    assert git_commit(tmp_path) == "unknown"
