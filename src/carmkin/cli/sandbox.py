"""``carmkin sandbox``: a throw-away copy of the project: run another profile without touching the working
copy.

``make smoke`` and the end-to-end tests use it: the project's files (tracked, plus
untracked files git does not ignore) are copied to a fresh folder, made a git repository
of their own (DVC needs one), and ``params.yaml`` there is composed with the overrides.
The copy has its own ``mlflow.db``, DVC cache and outputs, and no ``dvc.lock``: the project's records
another profile's run, and DVC re-reads and rewrites the whole lock file after every stage.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

from carmkin.cli.params import check_params
from carmkin.config import compose, dump, project_root
from carmkin.errors import CarmkinError

#: DVC's record of the project's last run (its profile's params and hashes), left out of a sandbox.
LOCK_FILE = Path("dvc.lock")
GIT_IDENTITY = ["-c", "user.name=carmkin", "-c", "user.email=carmkin@localhost", "-c", "commit.gpgsign=false"]


def project_files(root: Path) -> list[Path]:
    """Files git tracks in ``root`` plus untracked files it does not ignore (that exist)."""
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=root,
        capture_output=True,
        check=True,
    ).stdout.decode()
    return [Path(p) for p in sorted(set(listed.split("\0"))) if p and (root / p).is_file()]


def make_sandbox(
    dest: Path,
    overrides: Sequence[str] = (),
    root: Path | None = None,
    files: Mapping[str, str] | None = None,
    force: bool = False,
) -> Path:
    """Copy the project but its dvc.lock to ``dest``, add ``files`` (path in the project -> text, e.g. a new
    ``conf/model/NAME.yaml``), compose params.yaml with ``overrides``, commit; built beside ``dest`` and moved
    there only when all went well (bad overrides leave nothing). An existing ``dest`` is refused, or with
    ``force`` replaced; a ``dest`` inside the project but its build/ folder is refused."""
    root = (root or project_root()).resolve()
    dest = Path(dest).resolve()
    if dest == root or root in dest.parents and not dest.is_relative_to(root / "build"):
        raise CarmkinError(
            f"sandbox {dest}: inside the project {root}; choose a folder outside it (or under build/)"
        )
    if dest.exists() and not force:
        raise CarmkinError(f"sandbox {dest}: exists; pass --force to replace it (its contents are deleted)")
    if dest.is_file() or dest.is_symlink():
        raise CarmkinError(f"sandbox {dest}: a file, not a folder")
    dest.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", dir=dest.parent))  # dest only once all went well
    try:
        _fill(staging, root, overrides, files)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    if dest.exists():
        shutil.rmtree(dest)
    staging.rename(dest)
    return dest


def _fill(folder: Path, root: Path, overrides: Sequence[str], files: Mapping[str, str] | None) -> None:
    """The project's files in ``folder``, ``files`` added, params.yaml composed there, one commit."""
    for rel in project_files(root):
        if rel == LOCK_FILE:
            continue
        target = folder / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(root / rel, target)
    for rel, text in (files or {}).items():
        (folder / rel).parent.mkdir(parents=True, exist_ok=True)
        (folder / rel).write_text(text)
    params = compose(overrides, conf_dir=folder / "conf")
    check_params(params)
    (folder / "params.yaml").write_text(dump(params))
    for command in (["init", "-q"], ["add", "-A"], ["commit", "-q", "-m", f"sandbox: {' '.join(overrides)}"]):
        subprocess.run(["git", *GIT_IDENTITY, *command], cwd=folder, check=True, capture_output=True)


def sandbox_command(dest: Path, overrides: Sequence[str], force: bool = False) -> Path:
    """Make the sandbox and say where it is and how to run it."""
    made = make_sandbox(dest, overrides, force=force)
    print(
        f"project copied to {made} with params composed from {list(overrides)}; "
        f"run `dvc repro` there (MLflow store: {made / 'mlflow.db'})"
    )
    return made


DESCRIPTION = (
    "Copy the project (git-tracked and unignored files) to DEST as a new "
    "git repository with params.yaml composed from the overrides, e.g. "
    "`carmkin sandbox build/smoke profile=smoke`; then run `dvc repro` in DEST. "
    "The working copy, its outputs and its MLflow store are not touched."
)


def arguments(verb: argparse.ArgumentParser) -> None:
    verb.add_argument("dest", type=Path, help="folder to create (outside the project, or under its build/)")
    verb.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. profile=smoke")
    verb.add_argument(
        "--force", action="store_true", help="replace DEST if it exists (deleting its contents)"
    )


def run(args: argparse.Namespace) -> int:
    sandbox_command(args.dest, args.overrides, args.force)
    return 0
