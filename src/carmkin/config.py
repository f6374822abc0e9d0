"""The composed configuration: Hydra composes ``conf/`` into ``params.yaml``; stages read and check it.

There is one source of truth: ``conf/``. ``params.yaml`` is its composition with the
default choices (``carmkin params`` writes it; DVC rewrites it on ``dvc exp run -S``), and
every stage reads ``params.yaml`` through :func:`load_params`, never Hydra defaults.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import yaml

from carmkin.errors import ConfigError, UnknownChoiceError
from carmkin.robot import DOF_CONFIGURATIONS, JOINT_CODES, CarmTable

PARAMS_FILE = "params.yaml"
CONF_DIR = "conf"
SPLIT_NAMES = ("train", "val", "test")


def project_root(start: Path | None = None) -> Path:
    """The nearest folder at or above ``start`` (default: cwd) holding ``conf/config.yaml``."""
    here = (start or Path.cwd()).resolve()
    for folder in (here, *here.parents):
        if (folder / CONF_DIR / "config.yaml").is_file():
            return folder
    raise ConfigError("conf", str(here), "run inside a carmkin project (a folder with conf/config.yaml)")


def compose(overrides: Sequence[str] = (), conf_dir: Path | None = None) -> dict:
    """Compose ``conf/config.yaml`` with Hydra's compose API and optional overrides; return a plain dict."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from omegaconf import OmegaConf

    conf_dir = (conf_dir or project_root() / CONF_DIR).resolve()
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir)):
        cfg = hydra_compose("config", overrides=list(overrides))
    return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]


def dump(params: dict) -> str:
    """params as YAML text, in the key order of the composition."""
    return yaml.safe_dump(params, sort_keys=False, default_flow_style=False)


def load_params(path: str | Path = PARAMS_FILE) -> dict:
    """Read the composed ``params.yaml`` and check it; raise ConfigError naming the first bad key."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(str(path), None, "file not found; compose it from conf/ with `carmkin params`")
    params = yaml.safe_load(path.read_text())
    validate(params)
    return params


def get(params: dict, key: str) -> object:
    """Value at a dotted key, or ConfigError if it is absent."""
    node: object = params
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise ConfigError(key, None, "this key is required")
        node = node[part]
    return node


def _positive_int(params: dict, key: str, minimum: int = 1) -> int:
    value = get(params, key)
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(key, value, f"an integer >= {minimum}")
    return value


def _fraction(params: dict, key: str) -> float:
    value = get(params, key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 < value < 1.0:
        raise ConfigError(key, value, "a number strictly between 0 and 1")
    return float(value)


def validate(params: object) -> None:
    """Check every key the stages use; raise ConfigError (key, value, what is allowed) on the first problem."""
    if not isinstance(params, dict):
        raise ConfigError("params", params, "a mapping composed from conf/")
    dofs = get(params, "dofs")
    if not isinstance(dofs, list) or not dofs or len(set(map(str, dofs))) != len(dofs):
        raise ConfigError("dofs", dofs, f"a non-empty list without repeats, drawn from {list(DOF_CONFIGURATIONS)}")
    for dof in dofs:
        if dof not in DOF_CONFIGURATIONS:
            raise ConfigError("dofs", dof, f"each DoF one of {list(DOF_CONFIGURATIONS)}")
        _positive_int(params, f"generate.n_free.dof{dof}")
    _positive_int(params, "generate.seed", minimum=0)
    _positive_int(params, "generate.batch_size")
    _positive_int(params, "generate.workers")
    margin = get(params, "robot.near_margin_mm")
    if isinstance(margin, bool) or not isinstance(margin, (int, float)) or margin < 0:
        raise ConfigError("robot.near_margin_mm", margin, "a number >= 0 (millimetres)")
    _validate_ik(params)
    fractions = get(params, "split.fractions")
    if not isinstance(fractions, dict) or sorted(fractions) != sorted(SPLIT_NAMES):
        raise ConfigError("split.fractions", fractions, f"a mapping with exactly the keys {list(SPLIT_NAMES)}")
    for name in SPLIT_NAMES:
        _fraction(params, f"split.fractions.{name}")
    if not math.isclose(sum(fractions.values()), 1.0, abs_tol=1e-9):
        raise ConfigError("split.fractions", fractions, "fractions that sum to 1")
    _positive_int(params, "split.seed", minimum=0)
    _positive_int(params, "split.n_strata")
    _positive_int(params, "split.domain.n_clusters", minimum=2)
    _fraction(params, "split.domain.test_fraction")
    _fraction(params, "split.domain.val_fraction")
    _validate_models(params)
    _validate_review(params, dofs)
    for key in ("tracking.uri", "tracking.experiment", "profile.name"):
        value = get(params, key)
        if not isinstance(value, str) or not value.strip():
            raise ConfigError(key, value, "a non-empty string")


def _positive_number(params: dict, key: str, allow_zero: bool = False) -> float:
    value = get(params, key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0 or (value == 0 and not allow_zero):
        raise ConfigError(key, value, "a number >= 0" if allow_zero else "a number > 0")
    return float(value)


def _validate_review(params: dict, dofs: list) -> None:
    """The keys of the stages beyond the paper: robustness, domain, interpret, revalidate, baseline, ik_solver."""
    from dataclasses import fields

    from carmkin.ik import SolverSettings
    from carmkin.robot import POSE_COMPONENTS

    solver = get(params, "ik_solver")
    allowed = [f.name for f in fields(SolverSettings)]
    if not isinstance(solver, dict) or sorted(solver) != sorted(allowed):
        raise ConfigError("ik_solver", solver, f"a mapping with exactly the keys {allowed}")
    sigmas = get(params, "robustness.sigmas")
    if not isinstance(sigmas, list) or not sigmas or any(
            isinstance(v, bool) or not isinstance(v, (int, float)) or v <= 0 for v in sigmas):
        raise ConfigError("robustness.sigmas", sigmas, "a non-empty list of numbers > 0 (feature standard deviations)")
    for key in ("robustness.repeats", "robustness.max_rows", "domain.max_train_rows", "domain.max_rows",
                "interpret.max_rows", "interpret.repeats", "interpret.tree_depth", "revalidate.crosscheck_samples",
                "baseline.max_poses", "baseline.fk_latency_samples", "ik_solver.max_iterations",
                "ik_solver.max_seeds"):
        _positive_int(params, key)
    for key in ("robustness.seed", "revalidate.seed", "ik_solver.seed"):
        _positive_int(params, key, minimum=0)
    interpret_dofs = get(params, "interpret.dofs")
    if not isinstance(interpret_dofs, list) or not interpret_dofs or any(d not in dofs for d in interpret_dofs):
        raise ConfigError("interpret.dofs", interpret_dofs, f"a non-empty list drawn from dofs = {dofs}")
    if get(params, "interpret.tree_component") not in POSE_COMPONENTS:
        raise ConfigError("interpret.tree_component", get(params, "interpret.tree_component"),
                          f"one of {', '.join(POSE_COMPONENTS)}")
    for key in ("tolerance_mm", "tolerance_deg"):
        _positive_number(params, f"ik_solver.{key}")
    _positive_number(params, "ik_solver.damping", allow_zero=True)


def _validate_ik(params: dict) -> None:
    robot = CarmTable(max(DOF_CONFIGURATIONS))
    prismatic = {j.code: j for j in robot.joints if not j.is_revolute}
    for table in ("preferred", "weights"):
        key = f"robot.ik.{table}"
        values = get(params, key)
        if not isinstance(values, dict):
            raise ConfigError(key, values, f"a mapping from joint code to number for {sorted(prismatic)}")
        for code, value in values.items():
            if code not in prismatic:
                choices = [c for c in JOINT_CODES if c in prismatic]
                raise UnknownChoiceError(f"prismatic joint code in {key}", code, choices)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"{key}.{code}", value, "a number")
        missing = [c for c in prismatic if c not in values]
        if missing:
            raise ConfigError(key, values, f"an entry for every prismatic joint; missing {missing}")
    for code, weight in get(params, "robot.ik.weights").items():  # type: ignore[union-attr]
        if weight <= 0:
            raise ConfigError(f"robot.ik.weights.{code}", weight, "a number > 0")
    for code, value in get(params, "robot.ik.preferred").items():  # type: ignore[union-attr]
        joint = prismatic[code]
        if not joint.lower <= value <= joint.upper:
            raise ConfigError(f"robot.ik.preferred.{code}", value, f"a value within {joint.describe_range()}")


def _validate_models(params: dict) -> None:
    """Known families, a trial budget for each, well-formed search spaces, known encodings."""
    from carmkin.encoding import DIRECTIONS, Encoding
    from carmkin.models import FAMILY_LABELS
    from carmkin.tuning import check_search_space

    models = get(params, "model")
    if not isinstance(models, dict) or not models:
        raise ConfigError("model", models, f"a mapping of one or more families from {list(FAMILY_LABELS)}")
    budgets = get(params, "tuning.n_trials")
    for family, spec in models.items():
        if family not in FAMILY_LABELS:
            raise UnknownChoiceError("model family (config group model/)", family, FAMILY_LABELS)
        if not isinstance(budgets, dict) or family not in budgets:
            raise ConfigError(f"tuning.n_trials.{family}", None, "a trial budget for every trained family")
        _positive_int(params, f"tuning.n_trials.{family}")
        check_search_space(family, dict((spec or {}).get("search", {})))
    directions = get(params, "train.directions")
    if not isinstance(directions, list) or not directions or any(d not in DIRECTIONS for d in directions):
        raise ConfigError("train.directions", directions, f"a non-empty list drawn from {list(DIRECTIONS)}")
    Encoding(**dict(get(params, "train.encoding")))  # type: ignore[arg-type]
    _positive_int(params, "train.cv_folds", minimum=2)
    _positive_int(params, "train.cv_rows", minimum=10)
