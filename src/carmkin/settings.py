"""Typed, frozen settings: one object per section of the composed ``params.yaml``, checked once.

A stage reads its settings through :class:`Params` at its entry point and hands these objects
down; no module below the stages sees the raw dictionary. :class:`Params` records every key it
is asked for, so a test can compare what each stage reads with its ``params:`` list in
``dvc.yaml``. Errors name the key, its value and what is allowed.

This module sits at the bottom of the package (only :mod:`carmkin.choices` and
:mod:`carmkin.errors` below it), so that every layer can take these types. Checks that need
the robot model (a preferred posture within the joint limits) are made where the robot is
built: :func:`carmkin.kinematics.redundancy.check_ik_rule`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from carmkin.choices import (
    DIRECTIONS,
    DOF_CONFIGURATIONS,
    FAMILY_LABELS,
    GBM_BOOSTERS,
    JOINT_CODES,
    POSE_COMPONENTS,
    POSE_CONVENTIONS,
    REVOLUTE_ENCODINGS,
    ROTATION_ENCODINGS,
)
from carmkin.errors import ConfigError, UnknownChoiceError

SPLIT_NAMES = ("train", "val", "test")
PARAM_TYPES = ("float", "int", "categorical")
#: Keys that change how a stage runs, never what it writes; deliberately in no stage's ``params:``.
OUTPUT_NEUTRAL_KEYS = (
    "generate.workers",
    "tuning.storage",
    "tuning.heartbeat.interval_s",
    "tuning.heartbeat.grace_period_s",
    "tuning.heartbeat.retries",
    "tracking.uri",
    "tracking.experiment",
)


class Params:
    """The composed params as a stage reads them: dotted keys, each read recorded in ``read``."""

    def __init__(self, raw: Mapping):
        if not isinstance(raw, Mapping):
            raise ConfigError("params", raw, "a mapping composed from conf/")
        self.raw = raw
        self.read: set[str] = set()

    def get(self, key: str) -> object:
        """Value at a dotted key, or ConfigError if it is absent."""
        node: object = self.raw
        for part in key.split("."):
            if not isinstance(node, Mapping) or part not in node:
                raise ConfigError(key, None, "this key is required")
            node = node[part]
        self.read.add(key)
        return node

    def integer(self, key: str, minimum: int = 1) -> int:
        value = self.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise ConfigError(key, value, f"an integer >= {minimum}")
        return value

    def number(self, key: str, allow_zero: bool = False) -> float:
        value = self.get(key)
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or value < 0
            or (value == 0 and not allow_zero)
        ):
            raise ConfigError(key, value, "a number >= 0" if allow_zero else "a number > 0")
        return float(value)

    def fraction(self, key: str) -> float:
        value = self.get(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 < value < 1.0:
            raise ConfigError(key, value, "a number strictly between 0 and 1")
        return float(value)

    def text(self, key: str) -> str:
        value = self.get(key)
        if not isinstance(value, str) or not value.strip():
            raise ConfigError(key, value, "a non-empty string")
        return value

    def mapping(self, key: str, allowed: str) -> dict:
        value = self.get(key)
        if not isinstance(value, Mapping):
            raise ConfigError(key, value, allowed)
        return dict(value)


# ---- the pipeline --------------------------------------------------------------------------------


def dofs(params: Params) -> list[int]:
    """``dofs``: the DoF configurations the pipeline runs."""
    values = params.get("dofs")
    if not isinstance(values, list) or not values or len(set(map(str, values))) != len(values):
        raise ConfigError(
            "dofs", values, f"a non-empty list without repeats, drawn from {list(DOF_CONFIGURATIONS)}"
        )
    for dof in values:
        if dof not in DOF_CONFIGURATIONS:
            raise ConfigError("dofs", dof, f"each DoF one of {list(DOF_CONFIGURATIONS)}")
    return list(values)


def profile(params: Params) -> str:
    """``profile.name``: written into every result table and MLflow run."""
    return params.text("profile.name")


@dataclass(frozen=True)
class TrackingSettings:
    """Where a stage logs (``tracking``) and what tags its runs (profile; fingerprint of the whole params)."""

    uri: str
    experiment: str
    profile: str
    params_fingerprint: str = ""


def tracking(params: Params) -> TrackingSettings:
    """The MLflow store (``MLFLOW_TRACKING_URI`` still wins, see :mod:`carmkin.tracking.runs`)."""
    return TrackingSettings(
        params.text("tracking.uri"),
        params.text("tracking.experiment"),
        profile(params),
        json.dumps(params.raw, sort_keys=True),
    )


# ---- generate ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class IkRule:
    """``robot.ik``: the redundancy rule's preferred posture and weights per prismatic joint (m)."""

    preferred: Mapping[str, float]
    weights: Mapping[str, float]


@dataclass(frozen=True)
class GenerationSettings:
    """What determines a dataset's bytes, plus how many processes compute it."""

    dof: int
    n_free: int
    seed: int
    batch_size: int
    near_margin_mm: float
    ik_preferred: Mapping[str, float] = field(default_factory=dict)
    ik_weights: Mapping[str, float] = field(default_factory=dict)
    search_candidates: int = 512  # IK labels: the pose's other solutions tried where the rule's is not free
    search_seed: int = 2026
    search_evaluations: int = 200  # IK labels: distance queries of the clearance ascent per pose
    tol_mm: float = 1.0e-3  # IK labels: the analytic IK's tolerance (ik_solver.tol_mm, tol_deg)
    tol_deg: float = 1.0e-3
    pose_convention: str = "zyx"  # of the pose columns rx ry rz
    workers: int = 1


def ik_rule(params: Params) -> IkRule:
    """``robot.ik``: numbers per joint code (which codes and ranges: :func:`check_ik_rule` with the robot)."""
    tables = {}
    for table in ("preferred", "weights"):
        key = f"robot.ik.{table}"
        values = params.mapping(key, "a mapping from prismatic joint code to number")
        for code, value in values.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"{key}.{code}", value, "a number")
        tables[table] = {code: float(v) for code, v in values.items()}
    for code, weight in tables["weights"].items():
        if weight <= 0:
            raise ConfigError(f"robot.ik.weights.{code}", weight, "a number > 0")
    return IkRule(tables["preferred"], tables["weights"])


def pose_convention(params: Params) -> str:
    """``robot.pose_convention``: how the rx ry rz of the data and the command line give the rotation."""
    value = params.get("robot.pose_convention")
    if value not in POSE_CONVENTIONS:
        raise ConfigError("robot.pose_convention", value, f"one of {list(POSE_CONVENTIONS)}")
    return str(value)


def near_margin_mm(params: Params) -> float:
    margin = params.get("robot.near_margin_mm")
    if isinstance(margin, bool) or not isinstance(margin, (int, float)) or margin < 0:
        raise ConfigError("robot.near_margin_mm", margin, "a number >= 0 (millimetres)")
    return float(margin)


def generation(params: Params, dof: int) -> GenerationSettings:
    """``generate`` (seed, batch size, target of one DoF, workers), ``robot`` and the IK labels' analytic IK
    (``ik_solver.search_candidates``, ``seed``, ``search_evaluations``, ``tol_mm``, ``tol_deg``) for one
    DoF."""
    rule = ik_rule(params)
    return GenerationSettings(
        dof=dof,
        n_free=params.integer(f"generate.n_free.dof{dof}"),
        seed=params.integer("generate.seed", minimum=0),
        batch_size=params.integer("generate.batch_size"),
        near_margin_mm=near_margin_mm(params),
        ik_preferred=rule.preferred,
        ik_weights=rule.weights,
        search_candidates=params.integer("ik_solver.search_candidates", minimum=0),
        search_seed=params.integer("ik_solver.seed", minimum=0),
        search_evaluations=params.integer("ik_solver.search_evaluations", minimum=0),
        tol_mm=params.number("ik_solver.tol_mm"),
        tol_deg=params.number("ik_solver.tol_deg"),
        pose_convention=pose_convention(params),
        workers=params.integer("generate.workers"),
    )


# ---- split ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SplitSettings:
    """``split``: the stratified 70/15/15 split and the domain split that withholds whole clusters."""

    seed: int
    fractions: Mapping[str, float]
    n_strata: int
    domain_clusters: int
    domain_test_fraction: float
    domain_val_fraction: float


def split(params: Params) -> SplitSettings:
    fractions = params.get("split.fractions")
    if not isinstance(fractions, Mapping) or sorted(fractions) != sorted(SPLIT_NAMES):
        raise ConfigError(
            "split.fractions", fractions, f"a mapping with exactly the keys {list(SPLIT_NAMES)}"
        )
    shares = {name: params.fraction(f"split.fractions.{name}") for name in fractions}
    if not math.isclose(sum(shares.values()), 1.0, abs_tol=1e-9):
        raise ConfigError("split.fractions", fractions, "fractions that sum to 1")
    return SplitSettings(
        params.integer("split.seed", minimum=0),
        shares,
        params.integer("split.n_strata"),
        params.integer("split.domain.n_clusters", minimum=2),
        params.fraction("split.domain.test_fraction"),
        params.fraction("split.domain.val_fraction"),
    )


# ---- train ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Encoding:
    """``train.encoding``: how revolute joints and rotations are fed to and learned by the models."""

    revolute: str = "sincos"
    rotation: str = "matrix"

    def __post_init__(self):
        if self.revolute not in REVOLUTE_ENCODINGS:
            raise UnknownChoiceError("train.encoding.revolute", self.revolute, REVOLUTE_ENCODINGS)
        if self.rotation not in ROTATION_ENCODINGS:
            raise UnknownChoiceError("train.encoding.rotation", self.rotation, ROTATION_ENCODINGS)


@dataclass(frozen=True)
class TrainSettings:
    """``train``: directions, seed, encoding, cross-validation and torch threads; the pose convention
    of the data (``robot.pose_convention``)."""

    directions: tuple[str, ...]
    seed: int
    encoding: Encoding
    cv_folds: int
    cv_rows: int
    torch_threads: int
    pose_convention: str = "zyx"


def directions(params: Params) -> tuple[str, ...]:
    values = params.get("train.directions")
    if not isinstance(values, list) or not values or any(d not in DIRECTIONS for d in values):
        raise ConfigError("train.directions", values, f"a non-empty list drawn from {list(DIRECTIONS)}")
    return tuple(values)


def seed(params: Params) -> int:
    """``train.seed``: models, CV rows and every seeded subsample of the learning stages."""
    return params.integer("train.seed", minimum=0)


def training(params: Params) -> TrainSettings:
    return TrainSettings(
        directions(params),
        seed(params),
        Encoding(**params.mapping("train.encoding", "a mapping with revolute and rotation")),
        params.integer("train.cv_folds", minimum=2),
        params.integer("train.cv_rows", minimum=10),
        params.integer("train.torch_threads"),
        pose_convention(params),
    )


@dataclass(frozen=True)
class FamilySettings:
    """``model.<family>``: hyperparameters held fixed, the Optuna search space of the others, and how it
    is searched (``sampler``: ``tpe``, seeded, for ``tuning.n_trials`` trials; ``grid``: every point
    of a discrete space exactly once, see :func:`grid_values`)."""

    name: str
    fixed: Mapping[str, object]
    search: Mapping[str, Mapping]
    sampler: str = "tpe"
    paper: tuple[Reported, ...] = ()

    def study_space(self, dof: int, direction: str, component: str) -> tuple[dict, dict, dict]:
        """(fixed, search, from_paper) of one component's study: the family's settings with the matching
        ``paper`` entries applied in order (their values fixed and taken out of the search; their search
        ranges replacing the family's); ``from_paper`` holds what the paper gave, per hyperparameter:
        ``{value | search, source}``."""
        fixed, search, given = dict(self.fixed), dict(self.search), {}
        for entry in self.paper:
            if entry.matches(dof, direction, component):
                for name, value in entry.values.items():
                    fixed[name] = value
                    search.pop(name, None)
                    given[name] = {"value": value, "source": entry.source}
                for name, spec in entry.search.items():
                    search[name] = spec
                    fixed.pop(name, None)
                    given[name] = {"search": dict(spec), "source": entry.source}
        return fixed, search, given


@dataclass(frozen=True)
class Reported:
    """One entry of ``model.<family>.paper``: hyperparameter values (``values``) or search ranges
    (``search``) the paper reports for some components (``components``; all when absent) of some
    directions and DoFs, with where it says so (``source``)."""

    values: Mapping[str, object]
    search: Mapping[str, Mapping]
    source: str
    directions: tuple[str, ...] = DIRECTIONS
    dofs: tuple[int, ...] = tuple(DOF_CONFIGURATIONS)
    components: tuple[str, ...] | None = None

    def matches(self, dof: int, direction: str, component: str) -> bool:
        return (
            dof in self.dofs
            and direction in self.directions
            and (self.components is None or component in self.components)
        )


SAMPLERS = ("tpe", "grid")
REPORTED_KEYS = ("values", "search", "source", "directions", "dofs", "components")


def reported(family: str, entries: object) -> tuple[Reported, ...]:
    """``model.<family>.paper``: a list of :class:`Reported` entries, each checked."""
    key = f"model.{family}.paper"
    if not isinstance(entries, list):
        raise ConfigError(key, entries, "a list of {values/search, source, directions, dofs, components}")
    out = []
    for i, entry in enumerate(entries):
        at = f"{key}[{i}]"
        if not isinstance(entry, Mapping) or set(entry) - set(REPORTED_KEYS):
            raise ConfigError(at, entry, f"a mapping with keys drawn from {list(REPORTED_KEYS)}")
        values, search = dict(entry.get("values") or {}), dict(entry.get("search") or {})
        if not values and not search:
            raise ConfigError(at, entry, "values or search (what the paper reports)")
        check_search_space(family, search)
        if not isinstance(entry.get("source"), str) or not entry["source"].strip():
            raise ConfigError(f"{at}.source", entry.get("source"), "where the paper reports it (text)")
        lists = {}
        for name, allowed in (
            ("directions", DIRECTIONS),
            ("dofs", tuple(DOF_CONFIGURATIONS)),
            ("components", POSE_COMPONENTS + JOINT_CODES),
        ):
            value = entry.get(name)
            if value is None:
                continue
            if not isinstance(value, list) or not value or any(v not in allowed for v in value):
                raise ConfigError(f"{at}.{name}", value, f"a non-empty list drawn from {list(allowed)}")
            lists[name] = tuple(value)
        out.append(Reported(values, search, entry["source"], **lists))
    return tuple(out)


def grid_values(space: Mapping[str, Mapping]) -> dict[str, list]:
    """The values of each entry of a discrete search space: its ``choices``, or ``low`` to ``high`` by
    ``step`` (default 1) for an int."""
    return {
        name: list(spec["choices"])
        if spec["type"] == "categorical"
        else list(range(int(spec["low"]), int(spec["high"]) + 1, int(spec.get("step", 1))))
        for name, spec in space.items()
    }


def check_search_space(family: str, space: Mapping[str, Mapping]) -> None:
    """Refuse a malformed search space, naming the key."""
    for name, spec in space.items():
        key = f"model.{family}.search.{name}"
        kind = spec.get("type") if isinstance(spec, Mapping) else None
        if kind not in PARAM_TYPES:
            raise ConfigError(f"{key}.type", kind, f"one of {list(PARAM_TYPES)}")
        if kind == "categorical":
            if not spec.get("choices"):
                raise ConfigError(f"{key}.choices", spec.get("choices"), "a non-empty list")
            continue
        low, high = spec.get("low"), spec.get("high")
        if not isinstance(low, (int, float)) or not isinstance(high, (int, float)) or low > high:
            raise ConfigError(key, {"low": low, "high": high}, "numbers with low <= high")
        if spec.get("log") and low <= 0:
            raise ConfigError(f"{key}.low", low, "a number > 0 for a log-scale range")


def families(params: Params) -> dict[str, FamilySettings]:
    """``model``: the trained families, each with its fixed settings and search space."""
    models = params.get("model")
    if not isinstance(models, Mapping) or not models:
        raise ConfigError("model", models, f"a mapping of one or more families from {list(FAMILY_LABELS)}")
    out = {}
    for family, spec in models.items():
        if family not in FAMILY_LABELS:
            raise UnknownChoiceError("model family (config group model/)", family, FAMILY_LABELS)
        spec = dict(spec or {})
        search = dict(spec.get("search", {}))
        check_search_space(family, search)
        fixed = dict(spec.get("fixed", {}))
        if family == "gbm" and fixed.get("booster", "hist") not in GBM_BOOSTERS:
            raise ConfigError("model.gbm.fixed.booster", fixed["booster"], f"one of {list(GBM_BOOSTERS)}")
        sampler = spec.get("sampler", "tpe")
        if sampler not in SAMPLERS:
            raise ConfigError(f"model.{family}.sampler", sampler, f"one of {list(SAMPLERS)}")
        continuous = [name for name, entry in search.items() if entry["type"] == "float"]
        for entry in spec.get("paper") or []:
            if isinstance(entry, Mapping):
                continuous += [n for n, e in (entry.get("search") or {}).items() if e.get("type") == "float"]
        if sampler == "grid" and continuous:
            raise ConfigError(
                f"model.{family}.search.{continuous[0]}",
                dict(search[continuous[0]]),
                "an int range or categorical choices (a grid needs discrete values; or sampler: tpe)",
            )
        out[family] = FamilySettings(family, fixed, search, sampler, reported(family, spec.get("paper", [])))
    return out


@dataclass(frozen=True)
class Heartbeat:
    """``tuning.heartbeat``: how a running trial shows that its worker lives, and how often a trial
    whose worker died is queued again."""

    interval_s: int
    grace_period_s: int
    retries: int


@dataclass(frozen=True)
class TuningSettings:
    """``tuning``: where studies live, their budgets, and the MLP epoch caps in CV and in the refit."""

    storage: str
    heartbeat: Heartbeat
    timeout_s: float | None
    n_trials: Mapping[str, int]
    cv_epochs: int
    refit_epochs: Mapping[int, int]  # per DoF


def tuning(params: Params, trained: Mapping[str, FamilySettings]) -> TuningSettings:
    budgets = params.get("tuning.n_trials")
    for family in trained:
        if not isinstance(budgets, Mapping) or family not in budgets:
            raise ConfigError(f"tuning.n_trials.{family}", None, "a trial budget for every trained family")
    n_trials = {family: params.integer(f"tuning.n_trials.{family}") for family in trained}
    timeout = params.get("tuning.timeout_s")
    if timeout is not None:
        timeout = params.number("tuning.timeout_s")
    interval = params.integer("tuning.heartbeat.interval_s")
    grace = params.integer("tuning.heartbeat.grace_period_s")
    if grace <= interval:
        raise ConfigError(
            "tuning.heartbeat.grace_period_s", grace, f"an integer > tuning.heartbeat.interval_s ({interval})"
        )
    return TuningSettings(
        params.text("tuning.storage"),
        Heartbeat(interval, grace, params.integer("tuning.heartbeat.retries", minimum=0)),
        timeout,
        n_trials,
        params.integer("tuning.mlp_max_epochs.cv"),
        refit_epochs(params),
    )


def refit_epochs(params: Params) -> dict[int, int]:
    """``tuning.mlp_max_epochs.refit``: the MLP epoch cap of the refit, one integer for every DoF or a
    mapping ``dofN: epochs`` (a DoF it leaves out is refused where it is trained: :func:`refit_cap`)."""
    key = "tuning.mlp_max_epochs.refit"
    value = params.get(key)
    if not isinstance(value, Mapping):
        epochs = params.integer(key)
        return {d: epochs for d in DOF_CONFIGURATIONS}
    unknown = [k for k in value if k not in {f"dof{d}" for d in DOF_CONFIGURATIONS}]
    if unknown:
        raise ConfigError(f"{key}.{unknown[0]}", value[unknown[0]], f"keys dof{list(DOF_CONFIGURATIONS)}")
    return {int(k[3:]): params.integer(f"{key}.{k}") for k in value}


def refit_cap(tuning: TuningSettings, dof: int) -> int:
    """The refit's MLP epoch cap at ``dof``, or ConfigError naming the missing key."""
    if dof not in tuning.refit_epochs:
        raise ConfigError(
            f"tuning.mlp_max_epochs.refit.dof{dof}",
            None,
            "an epoch cap for every trained DoF (an integer >= 1)",
        )
    return tuning.refit_epochs[dof]


# ---- evaluation and the review stages ------------------------------------------------------------


@dataclass(frozen=True)
class HeadlineSettings:
    """``headline``: the DoF and families whose test cells are rerun over more seeds (split and model),
    with carmkin's own encodings, and the DoF whose MLPs are refit with ``dof``'s epoch cap."""

    dof: int
    families: tuple[str, ...]
    seeds: tuple[int, ...]
    own_encoding: Encoding
    epoch_cap_dof: int


def headline(params: Params, trained: tuple[str, ...]) -> HeadlineSettings:
    pipeline = dofs(params)
    chosen = {}
    for name in ("dof", "epoch_cap_dof"):
        value = params.get(f"headline.{name}")
        if value not in pipeline:
            raise ConfigError(f"headline.{name}", value, f"one of the pipeline's dofs {pipeline}")
        chosen[name] = int(value)
    families_ = params.get("headline.families")
    if not isinstance(families_, list) or not families_ or any(f not in trained for f in families_):
        raise ConfigError("headline.families", families_, f"a non-empty list drawn from {list(trained)}")
    seeds = params.get("headline.seeds")
    if (
        not isinstance(seeds, list)
        or any(isinstance(v, bool) or not isinstance(v, int) or v < 0 for v in seeds)
        or len(set(seeds)) != len(seeds)
        or seed(params) in seeds
    ):
        raise ConfigError(
            "headline.seeds", seeds, f"a list of distinct integers >= 0 besides train.seed ({seed(params)})"
        )
    return HeadlineSettings(
        chosen["dof"],
        tuple(families_),
        tuple(seeds),
        Encoding(**params.mapping("headline.own_encoding", "a mapping with revolute and rotation")),
        chosen["epoch_cap_dof"],
    )


@dataclass(frozen=True)
class EvaluateSettings:
    """``evaluate``: rows per split for the metrics, single-sample predictions timed."""

    max_rows: int
    latency_samples: int


def evaluate(params: Params) -> EvaluateSettings:
    return EvaluateSettings(params.integer("evaluate.max_rows"), params.integer("evaluate.latency_samples"))


@dataclass(frozen=True)
class RobustnessSettings:
    """``robustness``: noise levels (training standard deviations), draws per level, seed, test rows."""

    sigmas: tuple[float, ...]
    repeats: int
    seed: int
    max_rows: int


def sigmas(params: Params) -> tuple[float, ...]:
    values = params.get("robustness.sigmas")
    if (
        not isinstance(values, list)
        or not values
        or any(isinstance(v, bool) or not isinstance(v, (int, float)) or v <= 0 for v in values)
    ):
        raise ConfigError(
            "robustness.sigmas", values, "a non-empty list of numbers > 0 (feature standard deviations)"
        )
    return tuple(float(v) for v in values)


def robustness(params: Params) -> RobustnessSettings:
    return RobustnessSettings(
        sigmas(params),
        params.integer("robustness.repeats"),
        params.integer("robustness.seed", minimum=0),
        params.integer("robustness.max_rows"),
    )


@dataclass(frozen=True)
class DomainSettings:
    """``domain``: refit rows from the training clusters, rows per evaluated subset."""

    max_train_rows: int
    max_rows: int


def domain(params: Params) -> DomainSettings:
    return DomainSettings(params.integer("domain.max_train_rows"), params.integer("domain.max_rows"))


@dataclass(frozen=True)
class InterpretSettings:
    """``interpret``: which DoFs, test rows and permutations, and the drawn tree."""

    dofs: tuple[int, ...]
    max_rows: int
    repeats: int
    tree_component: str
    tree_depth: int


def interpret_dofs(params: Params, pipeline_dofs: list[int]) -> tuple[int, ...]:
    values = params.get("interpret.dofs")
    if not isinstance(values, list) or not values or any(d not in pipeline_dofs for d in values):
        raise ConfigError("interpret.dofs", values, f"a non-empty list drawn from dofs = {pipeline_dofs}")
    return tuple(values)


def interpret(params: Params) -> InterpretSettings:
    """``interpret`` (that its DoFs are drawn from ``dofs`` is checked by :func:`validate`)."""
    component = params.get("interpret.tree_component")
    if component not in POSE_COMPONENTS:
        raise ConfigError("interpret.tree_component", component, f"one of {', '.join(POSE_COMPONENTS)}")
    values = params.get("interpret.dofs")
    return InterpretSettings(
        tuple(values),  # type: ignore[arg-type]
        params.integer("interpret.max_rows"),
        params.integer("interpret.repeats"),
        str(component),
        params.integer("interpret.tree_depth"),
    )


@dataclass(frozen=True)
class RevalidateSettings:
    """``revalidate``: uniform configurations per DoF checked by both collision engines, and their seed."""

    crosscheck_samples: int
    seed: int


def revalidate(params: Params) -> RevalidateSettings:
    return RevalidateSettings(
        params.integer("revalidate.crosscheck_samples"), params.integer("revalidate.seed", minimum=0)
    )


@dataclass(frozen=True)
class SolverSettings:
    """``ik_solver``: Levenberg-Marquardt settings of ``carmkin ik`` and the baseline stage."""

    max_iterations: int = 40  # per seed
    tolerance_mm: float = 1e-4  # stop when the position error is below this ...
    tolerance_deg: float = 1e-4  # ... and the rotation error below this
    damping: float = 1e-6  # lambda in (J^T J + lambda I) dq = J^T e
    max_seeds: int = 8  # seeds tried per pose before giving up
    seed: int = 2026  # of the uniform retry seeds (rng([seed, pose index])) and of the analytic search
    search_candidates: int = 512  # analytic: other solutions tried when the rule's one collides
    search_evaluations: int = 200  # analytic: distance queries of the clearance ascent per pose
    clearance_floor_mm: float = 0.5  # analytic: the clearance at which the ascent stops
    tol_mm: float = 1.0e-3  # analytic: a pose is solved when FK is within this (mm) ...
    tol_deg: float = 1.0e-3  # ... and this (deg) of it; else unreachable, with that distance


def solver(params: Params) -> SolverSettings:
    section = params.get("ik_solver")
    allowed = list(SolverSettings.__dataclass_fields__)
    if not isinstance(section, Mapping) or sorted(section) != sorted(allowed):
        raise ConfigError("ik_solver", section, f"a mapping with exactly the keys {allowed}")
    return SolverSettings(
        max_iterations=params.integer("ik_solver.max_iterations"),
        tolerance_mm=params.number("ik_solver.tolerance_mm"),
        tolerance_deg=params.number("ik_solver.tolerance_deg"),
        damping=params.number("ik_solver.damping", allow_zero=True),
        max_seeds=params.integer("ik_solver.max_seeds"),
        seed=params.integer("ik_solver.seed", minimum=0),
        search_candidates=params.integer("ik_solver.search_candidates", minimum=0),
        search_evaluations=params.integer("ik_solver.search_evaluations", minimum=0),
        clearance_floor_mm=params.number("ik_solver.clearance_floor_mm"),
        tol_mm=params.number("ik_solver.tol_mm"),
        tol_deg=params.number("ik_solver.tol_deg"),
    )


@dataclass(frozen=True)
class BaselineSettings:
    """``baseline``: test poses solved per DoF, single-configuration FK calls timed."""

    max_poses: int
    fk_latency_samples: int


def baseline(params: Params) -> BaselineSettings:
    return BaselineSettings(
        params.integer("baseline.max_poses"), params.integer("baseline.fk_latency_samples")
    )


def validate(raw: object) -> None:
    """Build every section once; raise ConfigError (key, value, what is allowed) on the first problem."""
    params = Params(raw)  # type: ignore[arg-type]
    pipeline_dofs = dofs(params)
    solver(params)  # before generation, which reads two of its keys
    for dof in pipeline_dofs:
        generation(params, dof)
    split(params)
    trained = families(params)
    chosen_tuning = tuning(params, trained)
    for dof in pipeline_dofs:
        refit_cap(chosen_tuning, dof)
    training(params)  # headline: checked by its stage (a one-DoF sandbox or a one-family sweep has none)
    evaluate(params)
    robustness(params)
    domain(params)
    interpret_dofs(params, pipeline_dofs)
    interpret(params)
    revalidate(params)
    baseline(params)
    tracking(params)
