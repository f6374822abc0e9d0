"""``planning``: the typed settings of ``carmkin plan`` and the plan stage, read once from the composed params
(defaults live in ``conf/config.yaml`` only; docs/planning.md says where each comes from)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from carmkin.choices import JOINT_CODES
from carmkin.errors import ConfigError
from carmkin.settings import Params

PLANNERS = ("rrt_connect", "bit_star")
VIEW_JOINTS = ("CW", "CT", "CO")


@dataclass(frozen=True)
class PlanningSettings:
    """Joint motion limits per joint code in file units (m or deg per s, s^2, s^3), the time profile, the near
    margin (mm) below which a motion is planned around, the OMPL planner and its time per attempt (s), the
    waypoint solutions tried, the period of the trajectory's rows (s), the planner's seed, the named views
    (view -> {CW, CT, CO} in deg), the table position a view that gives none starts from (joint code -> m) and
    the positions it tries where that one is not free."""

    velocity: Mapping[str, float]
    acceleration: Mapping[str, float]
    jerk: Mapping[str, float]
    profile: str
    near_margin_mm: float
    planner: str
    planning_time_s: float
    alternatives: int
    sample_period_s: float
    seed: int
    views: Mapping[str, Mapping[str, float]]
    view_position: Mapping[str, float]
    free_positions: int


@dataclass(frozen=True)
class PlanStageSettings:
    """``planning.stage``: seeded sequences of test-split configurations (how many, how long) and the table
    positions of the tour of the named views (each a mapping of prismatic joint codes to m; joints a
    position leaves out, or the DoF lacks, take the IK rule's preferred posture)."""

    sequences: int
    length: int
    positions: tuple[Mapping[str, float], ...]


def _per_joint(params: Params, key: str) -> dict[str, float]:
    values = params.mapping(key, f"a mapping from every joint code {list(JOINT_CODES)} to a number > 0")
    if sorted(values) != sorted(JOINT_CODES):
        raise ConfigError(key, values, f"a number > 0 for exactly the joint codes {list(JOINT_CODES)}")
    return {code: params.number(f"{key}.{code}") for code in JOINT_CODES}


def views(params: Params) -> dict[str, dict[str, float]]:
    """``planning.views``: view name -> {CW, CT, CO} (deg; omitted: 0)."""
    views = params.mapping("planning.views", "a mapping from view name to {CW, CT, CO} angles (deg)")
    if not views:
        raise ConfigError("planning.views", views, "at least one named view")
    out = {}
    for name, angles in views.items():
        key = f"planning.views.{name}"
        if not isinstance(angles, Mapping) or not set(angles) <= set(VIEW_JOINTS):
            raise ConfigError(key, angles, f"a mapping of some of {list(VIEW_JOINTS)} to angles in deg")
        for code, value in angles.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"{key}.{code}", value, "an angle in deg")
        out[str(name)] = {code: float(angles.get(code, 0.0)) for code in VIEW_JOINTS}
    return out


def _position(key: str, position: object) -> dict[str, float]:
    """A table position: joint code -> m (which joints are prismatic and in range: checked with the robot)."""
    if not isinstance(position, Mapping):
        raise ConfigError(
            key, position, "a mapping of prismatic joint codes to m ({}: the IK rule's posture)"
        )
    for code, value in position.items():
        if code not in JOINT_CODES or isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(
                f"{key}.{code}", value, f"a joint code of {list(JOINT_CODES)} with a value in m"
            )
    return {str(code): float(value) for code, value in position.items()}


def planning(params: Params) -> PlanningSettings:
    """``planning`` (without ``planning.stage``)."""
    from carmkin.planning.timing import check_profile

    profile = params.text("planning.profile")
    try:
        check_profile(profile)
    except Exception as exc:
        raise ConfigError("planning.profile", profile, str(exc)) from None
    planner = params.text("planning.planner")
    if planner not in PLANNERS:
        raise ConfigError("planning.planner", planner, f"one of {list(PLANNERS)}")
    return PlanningSettings(
        velocity=_per_joint(params, "planning.velocity"),
        acceleration=_per_joint(params, "planning.acceleration"),
        jerk=_per_joint(params, "planning.jerk"),
        profile=profile,
        near_margin_mm=params.number("planning.near_margin_mm"),
        planner=planner,
        planning_time_s=params.number("planning.planning_time_s"),
        alternatives=params.integer("planning.alternatives"),
        sample_period_s=params.number("planning.sample_period_s"),
        seed=params.integer("planning.seed", minimum=0),
        views=views(params),
        view_position=_position("planning.view_position", params.get("planning.view_position")),
        free_positions=params.integer("planning.free_positions"),
    )


def plan_stage(params: Params) -> PlanStageSettings:
    """``planning.stage``."""
    positions = params.get("planning.stage.positions")
    if not isinstance(positions, list) or not positions:
        raise ConfigError(
            "planning.stage.positions", positions, "a non-empty list of {joint code: m} mappings"
        )
    return PlanStageSettings(
        sequences=params.integer("planning.stage.sequences"),
        length=params.integer("planning.stage.length", minimum=2),
        positions=tuple({str(c): float(v) for c, v in p.items()} for p in positions),
    )
