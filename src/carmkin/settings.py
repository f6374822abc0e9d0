"""Typed, frozen settings: one object per section of the composed ``params.yaml``, checked once.

A stage reads its settings through :class:`Params` at its entry point and hands these objects
down; no module below the stages sees the raw dictionary. The learning sections live beside their
code (:mod:`carmkin.learning.settings`), planning's in :mod:`carmkin.planning.settings`;
:func:`carmkin.config.validate` checks them all. Every value comes from ``conf/``: no field has a
default. :class:`Params` records every key it is asked for, so a test can compare what each stage
reads with its ``params:`` list in ``dvc.yaml``. Errors name the key, its value and what is allowed.

This module sits at the bottom of the package (only :mod:`carmkin.choices` and
:mod:`carmkin.errors` below it), so that every layer can take these types. Checks that need
the robot model (a preferred posture within the joint limits) are made where the robot is
built: :func:`carmkin.kinematics.redundancy.check_ik_rule`.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass

from carmkin.choices import (
    CONFIGURATIONS_KEY,
    DOF_CONFIGURATIONS,
    POSE_COMPONENTS,
    POSE_CONVENTIONS,
    register_configurations,
)
from carmkin.errors import ConfigError

SPLIT_NAMES = ("train", "val", "test")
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

    def __init__(self, raw: object):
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


def dof_configurations(params: Params) -> dict[int, tuple[str, ...]]:
    """``robot.configurations``: checked, then made the DoF configurations every layer uses."""
    return register_configurations(params.get(CONFIGURATIONS_KEY))


def configuration(params: Params, dof: int) -> tuple[str, ...]:
    """``robot.configurations.dof<N>``: the active joints of one DoF configuration, as registered."""
    key = f"{CONFIGURATIONS_KEY}.dof{dof}"
    codes = params.get(key)
    if dof not in DOF_CONFIGURATIONS or list(DOF_CONFIGURATIONS[dof]) != codes:
        raise ConfigError(
            key,
            codes,
            f"the registered configuration {list(DOF_CONFIGURATIONS.get(dof, ()))} "
            "(load the params through carmkin.config, which registers them)",
        )
    return DOF_CONFIGURATIONS[dof]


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
    params_fingerprint: str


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


SAMPLINGS = ("uniform", "lattice", "levels", "subranges", "trajectories")


@dataclass(frozen=True)
class Sampling:
    """How a dataset draws its configurations (:mod:`carmkin.data.sampling`; the pipeline's datasets are
    ``uniform``, the explain stage's ``explain.datasets`` the others):

    - ``uniform``: within the joint limits;
    - ``lattice``: each point at most once of the regular lattice of ``lattice_levels`` values per joint,
      its corners (the limits included) or, ``centred``, its cells' centres;
    - ``levels``: each joint uniformly on its ``values`` (file units), or on steps of ``steps`` from its
      lower limit; a joint in neither, uniformly within its limits;
    - ``subranges``: the prismatic joints uniformly on an interval of width sqrt(12) ``sd_mm`` (a target SD
      of ``sd_mm``) about ``centres`` (m; kept within the limits), the revolute joints within their limits;
    - ``trajectories``: minimum-jerk joint motions between consecutive uniform waypoints, ``segment_samples``
      samples per segment (sample i lies on segment i // segment_samples).
    """

    kind: str
    lattice_levels: int
    centred: bool
    values: Mapping[str, tuple[float, ...]]
    steps: Mapping[str, float]
    sd_mm: float
    centres: Mapping[str, float]
    segment_samples: int


#: The pipeline's datasets' sampling.
UNIFORM = Sampling("uniform", 0, False, {}, {}, 0.0, {}, 0)


@dataclass(frozen=True)
class GenerationSettings:
    """What determines a dataset's bytes, plus how many processes compute it."""

    dof: int
    joints: tuple[str, ...]  # robot.configurations.dof<N>: the active joints
    n_free: int
    seed: int
    batch_size: int
    near_margin_mm: float
    ik_preferred: Mapping[str, float]
    ik_weights: Mapping[str, float]
    search_candidates: int  # IK labels: the pose's other solutions tried where the rule's is not free
    search_seed: int
    search_evaluations: int  # IK labels: distance queries of the clearance ascent per pose
    tol_mm: float  # IK labels: the analytic IK's tolerance (ik_solver.tol_mm, tol_deg)
    tol_deg: float
    pose_convention: str  # of the pose columns rx ry rz
    workers: int
    sampling: Sampling  # UNIFORM: the pipeline's datasets; the explain stage's draw otherwise


def _joint_numbers(params: Params, key: str, many: bool) -> dict:
    """A mapping from joint code to a number (``many``: to a non-empty list of numbers), at ``key``."""
    table = params.mapping(key, "a mapping from joint code to " + ("a list of numbers" if many else "number"))
    codes = DOF_CONFIGURATIONS[max(DOF_CONFIGURATIONS)]
    out = {}
    for code, value in table.items():
        items = value if many and isinstance(value, list) and value else [value]
        numbers = [v for v in items if isinstance(v, (int, float)) and not isinstance(v, bool)]
        if code not in codes or len(numbers) != len(items) or (not many and numbers[0] <= 0):
            allowed = f"joint codes of {list(codes)} to " + ("lists of numbers" if many else "numbers > 0")
            raise ConfigError(f"{key}.{code}", value, allowed)
        out[code] = tuple(float(v) for v in numbers) if many else float(numbers[0])
    return out


def sampling(params: Params, key: str) -> Sampling:
    """A dataset's ``sampling`` at ``key`` and the keys its kind takes (:class:`Sampling`): ``lattice``:
    ``lattice_levels``, ``centred``; ``levels``: ``values``, ``steps``; ``subranges``: ``sd_mm`` (about
    ``robot.ik.preferred``); ``trajectories``: ``segment_samples``."""
    kind = params.get(f"{key}.sampling")
    if kind not in SAMPLINGS:
        raise ConfigError(f"{key}.sampling", kind, f"one of {list(SAMPLINGS)}")
    fields = {"kind": str(kind)}
    if kind == "lattice":
        fields["lattice_levels"] = params.integer(f"{key}.lattice_levels", minimum=2)
        centred = params.get(f"{key}.centred")
        if not isinstance(centred, bool):
            raise ConfigError(f"{key}.centred", centred, "true or false")
        fields["centred"] = centred
    elif kind == "levels":
        fields["values"] = _joint_numbers(params, f"{key}.values", many=True)
        fields["steps"] = _joint_numbers(params, f"{key}.steps", many=False)
    elif kind == "subranges":
        fields["sd_mm"] = params.number(f"{key}.sd_mm")
        fields["centres"] = dict(ik_rule(params).preferred)
    elif kind == "trajectories":
        fields["segment_samples"] = params.integer(f"{key}.segment_samples", minimum=2)
    return dataclasses.replace(UNIFORM, **fields)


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


def dataset_sizes(params: Params) -> dict[int, int]:
    """``generate.n_free``: collision-free samples per DoF, for every DoF it lists (``dofN: n``)."""
    sizes = params.mapping("generate.n_free", "a mapping dofN: samples")
    allowed = [f"dof{d}" for d in DOF_CONFIGURATIONS]
    unknown = [k for k in sizes if k not in allowed]
    if unknown:
        raise ConfigError(f"generate.n_free.{unknown[0]}", sizes[unknown[0]], f"keys drawn from {allowed}")
    return {int(k[3:]): params.integer(f"generate.n_free.{k}") for k in sizes}


def generation(params: Params, dof: int) -> GenerationSettings:
    """``generate`` (seed, batch size, target of one DoF, workers), ``robot`` and the IK labels' analytic IK
    (``ik_solver.search_candidates``, ``seed``, ``search_evaluations``, ``tol_mm``, ``tol_deg``) for one
    DoF."""
    rule = ik_rule(params)
    return GenerationSettings(
        dof=dof,
        joints=configuration(params, dof),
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
        sampling=UNIFORM,  # the pipeline's datasets are uniform; the explain stage's datasets draw otherwise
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


# ---- evaluation and the review stages ------------------------------------------------------------


@dataclass(frozen=True)
class EvaluateSettings:
    """``evaluate``: rows per split for the metrics, single-sample predictions timed, and how many of a
    model's estimators predict the metrics' rows at once (the same predictions; the timings: one)."""

    max_rows: int
    latency_samples: int
    threads: int


def evaluate(params: Params) -> EvaluateSettings:
    return EvaluateSettings(
        params.integer("evaluate.max_rows"),
        params.integer("evaluate.latency_samples"),
        params.integer("evaluate.threads"),
    )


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
    """``interpret``: its DoFs drawn from ``dofs``."""
    component = params.get("interpret.tree_component")
    if component not in POSE_COMPONENTS:
        raise ConfigError("interpret.tree_component", component, f"one of {', '.join(POSE_COMPONENTS)}")
    return InterpretSettings(
        interpret_dofs(params, dofs(params)),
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
class AssessSettings:
    """``assess``: the landmark cube's side (mm) around each test pose's isocentre; the DRR sample: how many
    views aimed at structures of the example patient (drawn from ``views`` x ``targets`` with ``seed``), the
    pixels per side of their images."""

    cube_mm: float
    drr_views: int
    drr_pixels: int
    views: tuple[str, ...]
    targets: tuple[str, ...]
    seed: int


def assess(params: Params) -> AssessSettings:
    views, targets = params.get("assess.views"), params.get("assess.targets")
    for key, value in (("assess.views", views), ("assess.targets", targets)):
        if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
            raise ConfigError(key, value, "a non-empty list of names")
    return AssessSettings(
        params.number("assess.cube_mm"),
        params.integer("assess.drr_views", minimum=0),
        params.integer("assess.drr_pixels", minimum=2),
        tuple(views),
        tuple(targets),
        params.integer("assess.seed", minimum=0),
    )


@dataclass(frozen=True)
class SolverSettings:
    """``ik_solver``: Levenberg-Marquardt settings of ``carmkin ik`` and the baseline stage."""

    max_iterations: int  # per seed
    tolerance_mm: float  # stop when the position error is below this ...
    tolerance_deg: float  # ... and the rotation error below this
    damping: float  # lambda in (J^T J + lambda I) dq = J^T e
    max_seeds: int  # seeds tried per pose before giving up
    seed: int  # of the uniform retry seeds (rng([seed, pose index])) and of the analytic search
    search_candidates: int  # analytic: other solutions tried when the rule's one collides
    search_evaluations: int  # analytic: distance queries of the clearance ascent per pose
    clearance_floor_mm: float  # analytic: the clearance at which the ascent stops
    tol_mm: float  # analytic: a pose is solved when FK is within this (mm) ...
    tol_deg: float  # ... and this (deg) of it; else unreachable, with that distance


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
    """``baseline``: test poses solved per DoF, single-configuration FK calls timed, and the share of the
    test poses a hybrid seed family must solve (the fastest such is chosen)."""

    max_poses: int
    fk_latency_samples: int
    hybrid_min_success: float


def baseline(params: Params) -> BaselineSettings:
    return BaselineSettings(
        params.integer("baseline.max_poses"),
        params.integer("baseline.fk_latency_samples"),
        params.fraction("baseline.hybrid_min_success"),
    )
