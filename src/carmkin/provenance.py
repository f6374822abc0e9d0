"""Which code produced an output: the git commit of the working tree, `-dirty` when tracked files
other than the pipeline's own outputs changed."""

from __future__ import annotations

import subprocess
from pathlib import Path

#: Tracked paths the pipeline itself rewrites (DVC removes a stage's outs before running it, and
#: updates its lock file after): changes there do not make the code that runs differ from HEAD.
PIPELINE_OUTPUTS = ("dvc.lock", "reports")


def git_commit(cwd: Path | None = None) -> str:
    """HEAD's commit hash with ``-dirty`` when tracked files outside :data:`PIPELINE_OUTPUTS`
    changed; ``unknown`` outside git."""
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            [
                "git",
                "status",
                "--porcelain",
                "--untracked-files=no",
                "--",
                ":/",
                *(f":(top,exclude){path}" for path in PIPELINE_OUTPUTS),
            ],
            cwd=cwd,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + ("-dirty" if dirty else "")
