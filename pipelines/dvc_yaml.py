"""Write dvc.yaml from pipelines/stages.yaml: `python pipelines/dvc_yaml.py` (`make dvc.yaml`; `--check`
exits 1 where dvc.yaml is not its output, as tests/test_architecture.py checks).

pipelines/stages.yaml holds the data flow (each stage's command, data deps, params, outs, metrics, plots);
this script adds to each stage's deps exactly the project files its command can run: its entry script and
every carmkin module reached through imports (at module level or inside functions), with the robot
description where a module that loads it is reached. A plot's column ``<direction>_*`` becomes one column per
family that params.yaml trains.
"""

from __future__ import annotations

import argparse
import ast
import re
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
SOURCE, TARGET = ROOT / "pipelines/stages.yaml", ROOT / "dvc.yaml"
#: The robot description: the URDF and its sidecar of shapes URDF cannot describe.
ROBOT_FILES = {"src/carmkin/data/carm_table.urdf", "src/carmkin/data/carm_table.shapes.yaml"}
#: Modules that load the robot description: a stage importing one depends on its files.
URDF_READERS = {"src/carmkin/kinematics/robot.py", "src/carmkin/crosscheck/fcl_engine.py"}
HEADER = """\
# GENERATED from pipelines/stages.yaml by `python pipelines/dvc_yaml.py` (make dvc.yaml): edit that file.
# Each stage's deps are its data, then every project file its command runs (tests/test_architecture.py).
"""


def module_file(module: str) -> Path | None:
    """The source file of a carmkin module (``pkg/__init__.py`` for a package), None if it is not one."""
    base = SRC.joinpath(*module.split("."))
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def imported_modules(path: Path) -> set[str]:
    """carmkin modules a file imports anywhere (module level and inside functions), with their packages."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        for name in names:
            if name.split(".")[0] != "carmkin":
                continue
            parts = name.split(".")
            found |= {
                ".".join(parts[:k]) for k in range(1, len(parts) + 1) if module_file(".".join(parts[:k]))
            }
    return found


def closure(entry: Path) -> set[str]:
    """Every project file that running ``entry`` can execute, relative to the project root (the robot
    description included where a module that loads it is reached)."""
    files, pending = {entry}, [entry]
    while pending:
        for module in imported_modules(pending.pop()):
            path = module_file(module)
            if path is not None and path not in files:
                files.add(path)
                pending.append(path)
    code = {p.relative_to(ROOT).as_posix() for p in files}
    return code | ROBOT_FILES if code & URDF_READERS else code


def entry_script(cmd: str) -> Path:
    """The entry script of a stage command ``python pipelines/NAME.py ...``."""
    words = cmd.split()
    if words[:1] != ["python"] or len(words) < 2 or not words[1].startswith("pipelines/"):
        raise ValueError(f"stage command {cmd!r}: expected `python pipelines/NAME.py ...`")
    return ROOT / words[1]


def interpolated(text: str, params: dict, item: object = None) -> str:
    """``text`` with DVC's ``${item}`` and ``${dotted.key}`` (from the composed params) filled in."""

    def value(match: re.Match) -> str:
        key = match.group(1)
        if key == "item":
            return str(item)
        node = params
        for part in key.split("."):
            node = node[part]
        return str(node)

    return re.sub(r"\$\{([^}]+)\}", value, text)


def families(params_file: Path) -> list[str]:
    """The families params.yaml trains (``model``), in its order."""
    return list(yaml.safe_load(params_file.read_text())["model"])


def generated(source: Path = SOURCE, params_file: Path = ROOT / "params.yaml") -> str:
    """dvc.yaml's text from ``source``."""
    spec = yaml.safe_load(source.read_text())
    for stage in spec["stages"].values():
        body = stage.get("do", stage)
        data = list(body.get("deps") or [])
        body["deps"] = data + sorted(closure(entry_script(body["cmd"])))
    trained = families(params_file)
    for plot in spec.get("plots", []):
        for props in plot.values() if isinstance(plot, dict) else []:
            for file, column in (props.get("y") or {}).items():
                if isinstance(column, str) and column.endswith("_*"):
                    props["y"][file] = [f"{column[:-1]}{family}" for family in trained]
    text = yaml.safe_dump(spec, sort_keys=False, default_flow_style=False, width=110)
    return HEADER + text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 where dvc.yaml is not the output")
    args = parser.parse_args(argv)
    text = generated()
    if args.check:
        if TARGET.read_text() != text:
            print(
                "dvc.yaml differs from pipelines/stages.yaml's output: run `make dvc.yaml`", file=sys.stderr
            )
            return 1
        print("dvc.yaml is pipelines/stages.yaml's output")
        return 0
    TARGET.write_text(text)
    print(f"wrote {TARGET.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
