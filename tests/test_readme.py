"""The README is a front door: at most 200 lines, every link leads somewhere, and the command blocks marked
for it run as written in an empty folder."""

from __future__ import annotations

import re
import subprocess

from tests.conftest import ROOT, tool_env

README = ROOT / "README.md"
MARKER = "<!-- tested: tests/test_readme.py"


def marked_blocks(text: str) -> list[str]:
    """The ```bash blocks right after a line that starts with MARKER."""
    return re.findall(re.escape(MARKER) + r"[^\n]*\n```bash\n(.*?)```", text, flags=re.DOTALL)


def test_the_readme_is_short_and_its_links_lead_somewhere():
    text = README.read_text()
    assert len(text.splitlines()) <= 200
    links = re.findall(r"\]\(([^)#]+)\)", text)
    assert links, "the README links into docs/ and reports/"
    missing = [link for link in links if not link.startswith("http") and not (ROOT / link).exists()]
    assert missing == []


def test_the_readmes_marked_command_blocks_run_as_written(tmp_path):
    blocks = marked_blocks(README.read_text())
    assert blocks, f"no block marked {MARKER!r}"
    for block in blocks:
        run = subprocess.run(
            ["bash", "-euo", "pipefail", "-c", block],
            cwd=tmp_path,
            env=tool_env(),
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert run.returncode == 0, f"{block}\n{run.stdout[-2000:]}\n{run.stderr[-3000:]}"
    made = {p.name for p in tmp_path.iterdir()}
    assert {"scene.html", "scene.png", "trajectory.csv", "trajectory.segments.csv", "trajectory.png"} <= made
