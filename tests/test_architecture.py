"""The layout is enforced, not just drawn: DVC deps complete and exact, params lists exact, no raw
params below the stages, entry points that do not import the CLI. (Layers and lint: `make lint`.)"""

from __future__ import annotations

import ast
import copy
import functools
import importlib

import pytest
import yaml
from pipelines.dvc_yaml import closure, entry_script, generated, interpolated

from carmkin.settings import OUTPUT_NEUTRAL_KEYS, Params
from tests.conftest import ROOT, configured

SRC = ROOT / "src"
#: Layers below the stages: none of them may take the raw params dict.
LOWER_PACKAGES = ("kinematics", "crosscheck", "data", "imaging", "learning", "tracking", "reporting")


def dvc_stages() -> dict[str, dict]:
    stages = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    return {name: stage.get("do", stage) for name, stage in stages.items()}


@pytest.mark.parametrize("name", list(dvc_stages()))
def test_stage_deps_are_exactly_the_code_it_runs(name):
    stage = dvc_stages()[name]
    code = closure(entry_script(stage["cmd"]))
    listed = {d for d in stage["deps"] if d.startswith(("src/", "pipelines/"))}
    assert sorted(code - listed) == [], f"{name}: deps miss code the stage runs"
    assert sorted(listed - code) == [], f"{name}: deps list code the stage never runs"


def test_a_report_formatter_or_ik_change_reruns_only_its_stages():
    users = {name: closure(entry_script(stage["cmd"])) for name, stage in dvc_stages().items()}
    assert {n for n, code in users.items() if "src/carmkin/reporting/comparison.py" in code} == {
        "compare",
        "report",
    }
    assert {n for n, code in users.items() if "src/carmkin/reporting/study.py" in code} == {"report"}
    exact_ik = {"baseline", "plan", "assess"}
    assert {n for n, code in users.items() if "src/carmkin/kinematics/ik.py" in code} == exact_ik
    assert not any("src/carmkin/cli/main.py" in code for code in users.values())  # entry points skip the CLI


def leaves(raw: dict, key: str) -> set[str]:
    """The dotted leaf keys at or below ``key``."""
    node = Params(raw).get(key)
    if not isinstance(node, dict) or not node:
        return {key}
    return set().union(*(leaves(raw, f"{key}.{k}") for k in node))


@functools.cache
def profile_params(profile: str) -> dict:
    """conf/ composed on ``profile`` (once per profile: a Hydra composition is a fraction of a second)."""
    return configured(f"profile={profile}").raw


@pytest.mark.parametrize("profile", ["paper", "smoke"])
@pytest.mark.parametrize("name", list(dvc_stages()))
def test_stage_params_are_exactly_the_keys_its_settings_read(name, profile):
    raw = copy.deepcopy(profile_params(profile))  # each stage's settings read a fresh copy
    stage = dvc_stages()[name]
    module = importlib.import_module(f"carmkin.stages.{name}")
    per_dof = "--dof" in stage["cmd"]
    for dof in (raw["interpret"]["dofs"] if name == "interpret" else raw["dofs"]) if per_dof else [None]:
        params = Params(raw)
        module.configure(params, dof) if per_dof else module.configure(params)
        read = set().union(*(leaves(raw, k) for k in params.read)) if params.read else set()
        read -= set().union(*(leaves(raw, k) for k in OUTPUT_NEUTRAL_KEYS))
        entries = [interpolated(p, raw, dof) for p in stage.get("params", [])]
        listed = set().union(*(leaves(raw, k) for k in entries)) if entries else set()
        assert sorted(read - listed) == [], f"{name}: settings read keys that dvc.yaml does not list"
        assert sorted(listed - read) == [], f"{name}: dvc.yaml lists keys its settings never read"


def test_dvc_yaml_is_generated_from_the_pipeline_spec():
    """dvc.yaml is pipelines/stages.yaml with every stage's code deps and the plots' family columns added
    (`make dvc.yaml`): the data flow is read and edited in one short file."""
    assert (ROOT / "dvc.yaml").read_text() == generated()
    spec = yaml.safe_load((ROOT / "pipelines/stages.yaml").read_text())["stages"]
    assert not [
        (name, dep)
        for name, stage in spec.items()
        for dep in stage.get("do", stage)["deps"]
        if dep.startswith(("src/", "pipelines/"))
    ]  # code deps are the generator's, never hand-listed


def test_dvc_foreach_matches_the_per_dof_stages():
    raw = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    for name, stage in raw.items():
        assert ("foreach" in stage) == ("--dof" in dvc_stages()[name]["cmd"]), name


def test_no_module_below_the_stages_takes_the_raw_params():
    """Only a layer's ``settings`` module (its sections' schema) reads the raw params; the rest of the layer
    takes the typed settings it builds."""
    offenders = []
    for package in LOWER_PACKAGES:
        for path in (SRC / "carmkin" / package).rglob("*.py"):
            if path.name == "settings.py":
                continue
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
