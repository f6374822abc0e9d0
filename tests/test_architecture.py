"""The layout is enforced, not just drawn: DVC deps complete and exact, params lists exact, no raw
params below the stages, entry points that do not import the CLI. (Layers and lint: `make lint`.)"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest
import yaml

from carmkin.config import compose
from carmkin.settings import OUTPUT_NEUTRAL_KEYS, Params
from tests.conftest import ROOT

SRC = ROOT / "src"
#: The robot description: the URDF and its sidecar of shapes URDF cannot describe.
ROBOT_FILES = {"src/carmkin/data/carm_table.urdf", "src/carmkin/data/carm_table.shapes.yaml"}
#: Modules that load the robot description: a stage importing one depends on its files.
URDF_READERS = {"src/carmkin/kinematics/robot.py", "src/carmkin/crosscheck/fcl_engine.py"}
#: Layers below the stages: none of them may take the raw params dict.
LOWER_PACKAGES = ("kinematics", "crosscheck", "data", "learning", "tracking", "reporting")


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
    """Every project file that running ``entry`` can execute, relative to the project root."""
    files, pending = {entry}, [entry]
    while pending:
        for module in imported_modules(pending.pop()):
            path = module_file(module)
            if path not in files:
                files.add(path)
                pending.append(path)
    return {p.relative_to(ROOT).as_posix() for p in files}


def dvc_stages() -> dict[str, dict]:
    stages = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    return {name: stage.get("do", stage) for name, stage in stages.items()}


def entry_script(stage: dict) -> Path:
    cmd = stage["cmd"].split()
    assert cmd[:2] == ["python", cmd[1]] and cmd[1].startswith("pipelines/"), stage["cmd"]
    return ROOT / cmd[1]


@pytest.mark.parametrize("name", list(dvc_stages()))
def test_stage_deps_are_exactly_the_code_it_runs(name):
    stage = dvc_stages()[name]
    code = closure(entry_script(stage))
    if code & URDF_READERS:
        code |= ROBOT_FILES
    listed = {d for d in stage["deps"] if d.startswith(("src/", "pipelines/"))}
    assert sorted(code - listed) == [], f"{name}: deps miss code the stage runs"
    assert sorted(listed - code) == [], f"{name}: deps list code the stage never runs"


def test_a_report_formatter_or_ik_change_reruns_only_its_stages():
    users = {name: closure(entry_script(stage)) for name, stage in dvc_stages().items()}
    assert {n for n, code in users.items() if "src/carmkin/reporting/comparison.py" in code} == {
        "compare",
        "report",
    }
    assert {n for n, code in users.items() if "src/carmkin/reporting/study.py" in code} == {"report"}
    assert {n for n, code in users.items() if "src/carmkin/kinematics/ik.py" in code} == {"baseline", "plan"}
    assert not any("src/carmkin/cli/main.py" in code for code in users.values())  # entry points skip the CLI


def leaves(raw: dict, key: str) -> set[str]:
    """The dotted leaf keys at or below ``key``."""
    node = Params(raw).get(key)
    if not isinstance(node, dict) or not node:
        return {key}
    return set().union(*(leaves(raw, f"{key}.{k}") for k in node))


@pytest.mark.parametrize("profile", ["paper", "smoke"])
@pytest.mark.parametrize("name", list(dvc_stages()))
def test_stage_params_are_exactly_the_keys_its_settings_read(name, profile):
    raw = compose([f"profile={profile}"], conf_dir=ROOT / "conf")
    stage = dvc_stages()[name]
    module = importlib.import_module(f"carmkin.stages.{name}")
    per_dof = "--dof" in stage["cmd"]
    for dof in (raw["interpret"]["dofs"] if name == "interpret" else raw["dofs"]) if per_dof else [None]:
        params = Params(raw)
        module.configure(params, dof) if per_dof else module.configure(params)
        read = set().union(*(leaves(raw, k) for k in params.read)) if params.read else set()
        read -= set().union(*(leaves(raw, k) for k in OUTPUT_NEUTRAL_KEYS))
        entries = [p.replace("${item}", str(dof)) for p in stage.get("params", [])]
        listed = set().union(*(leaves(raw, k) for k in entries)) if entries else set()
        assert sorted(read - listed) == [], f"{name}: settings read keys that dvc.yaml does not list"
        assert sorted(listed - read) == [], f"{name}: dvc.yaml lists keys its settings never read"


def test_dvc_foreach_matches_the_per_dof_stages():
    raw = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    for name, stage in raw.items():
        assert ("foreach" in stage) == ("--dof" in dvc_stages()[name]["cmd"]), name


def test_no_module_below_the_stages_takes_the_raw_params():
    offenders = []
    for package in LOWER_PACKAGES:
        for path in (SRC / "carmkin" / package).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                mlflow_api = (
                    path.name == "pyfunc.py" and getattr(node, "name", "") == "predict"
                )  # inference params
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not mlflow_api:
                    if any(a.arg == "params" for a in node.args.args + node.args.kwonlyargs):
                        offenders.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}(params)")
                if isinstance(node, ast.Name) and node.id == "Params":
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno} uses Params")
    assert offenders == []


def test_no_import_cycle_between_any_two_modules():
    """Module level, across the whole package (the import contracts check layers and sibling packages)."""
    import grimp

    graph = grimp.build_graph("carmkin")
    cycles = [
        (module, imported)
        for module in graph.modules
        for imported in graph.find_modules_directly_imported_by(module)
        if graph.chain_exists(importer=imported, imported=module)
    ]
    assert cycles == []


if __name__ == "__main__":  # `python -m tests.test_architecture`: the code deps each stage must list
    for stage_name, body in dvc_stages().items():
        needed = closure(entry_script(body))
        needed |= ROBOT_FILES if needed & URDF_READERS else set()
        print(f"{stage_name}:", *sorted(needed), sep="\n  - ")
