"""The named clinical views (``planning.views``): the C-arm's angles CW, CT, CO from the robot's joint zeroes.

At CW = CT = CO = 0 the beam (the end-effector's x axis, source at +x) is the table top's normal: AP. In the
table-top frame the C-arm's rotation is ``Rx(CW) Ry(CT) Rz(CO)``, so CO turns the beam about the table's long
axis (LAO/RAO, lateral at -90 deg) and CT tilts it towards the head or the feet (cranial/caudal). The
isocentre lies on both the CT and the CO axis: every view with CW = 0 at one table position has the same
isocentre. docs/planning.md has the mapping and its assumptions (which side is the patient's left).

A view without a table position is placed where it is free (:func:`free_view`): the nearest collision-free
position of the DoF's prismatic joints to ``planning.view_position``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from carmkin.errors import CarmkinError, UnknownChoiceError
from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.robot import CarmTable
from carmkin.planning.settings import PlanningSettings
from carmkin.settings import IkRule


def view_configuration(
    robot: CarmTable,
    views: Mapping[str, Mapping[str, float]],
    name: str,
    position: Mapping[str, float],
    preferred: Mapping[str, float],
) -> np.ndarray:
    """(nq,) SI configuration of view ``name`` at a table position: the view's CW, CT, CO; each prismatic
    joint from ``position`` (m) where it names it, else the IK rule's ``preferred`` posture. Position entries
    for joints the DoF does not have are ignored (they are locked at 0); CarmkinError for a revolute joint or
    a value outside the limits."""
    if name not in views:
        raise UnknownChoiceError("view (planning.views)", name, views)
    q = np.empty(robot.nq)
    for i, joint in enumerate(robot.joints):
        if joint.is_revolute:
            q[i] = np.deg2rad(views[name][joint.code])
            continue
        q[i] = position.get(joint.code, preferred[joint.code])
    for code in position:
        joint = next((j for j in robot.joints if j.code == code), None)
        if joint is not None and joint.is_revolute:
            raise CarmkinError(
                f"table position {dict(position)}: {code} is revolute; a position names prismatic joints"
            )
    if not robot.within_limits(q)[0]:
        i = int(np.flatnonzero((q < robot.lower - 1e-12) | (q > robot.upper + 1e-12))[0])
        joint = robot.joints[i]
        raise CarmkinError(
            f"view {name!r} at {dict(position)}: {joint.code} = {joint.from_si(q[i : i + 1])[0]:g} is "
            "outside "
            f"{joint.describe_range()}"
        )
    return q


@dataclass
class FreeView:
    """A view placed where it is free: its configuration ``q`` (nq,) SI, or None with the ``reason`` (which
    joints and limits were searched, the contact seen most); the positions ``searched``."""

    q: np.ndarray | None
    reason: str
    searched: int


def free_view(
    robot: CarmTable,
    clearance: Callable[[np.ndarray], tuple[float, str]],
    start: np.ndarray,
    weights: np.ndarray,
    margin_m: float,
    points: int,
    seed: int,
) -> FreeView:
    """The configuration with ``start``'s angles (a view, (nq,) SI) at least ``margin_m`` from the table and
    the patient (``clearance``: the smallest distance, m, -inf in contact, and the nearest pair) whose
    prismatic joints are nearest ``start``'s (distance weighted by ``weights``, one per prismatic joint, as
    the IK rule's): ``start`` itself where it keeps the margin; else the first that does of ``points``
    positions (the lattice of the prismatic joints' limits, about ``points`` of it, and as many seeded uniform
    draws) in order of that distance; where it keeps twice the margin, moved back towards ``start`` along the
    segment between them as far as it still does (bisection, 30 steps), so that the motions into the view
    have room within the near margin."""
    prismatic = np.array([not j.is_revolute for j in robot.joints])

    def keeps(q: np.ndarray) -> bool:
        return clearance(q)[0] >= margin_m

    if keeps(start):
        return FreeView(start.copy(), "", 1)
    lower, upper = robot.lower[prismatic], robot.upper[prismatic]
    levels = max(2, int(round(points ** (1.0 / prismatic.sum()))))
    grid = np.stack(np.meshgrid(*[np.linspace(a, b, levels) for a, b in zip(lower, upper)]), axis=-1)
    draws = np.random.default_rng(seed).uniform(lower, upper, size=(points, len(lower)))
    candidates = np.vstack([grid.reshape(-1, len(lower)), draws])
    order = np.argsort(((candidates - start[prismatic]) ** 2 * weights).sum(axis=1), kind="stable")
    seen: dict[str, int] = {}
    q = start.copy()
    for searched, k in enumerate(order, 1):
        q[prismatic] = candidates[k]
        distance, pair = clearance(q)
        if distance >= 2.0 * margin_m:  # room to move back towards the start and still leave the motions room
            return FreeView(_towards(start, q, lambda x: clearance(x)[0] >= 2.0 * margin_m), "", searched)
        if distance >= margin_m:
            return FreeView(q.copy(), "", searched)
        seen[pair] = seen.get(pair, 0) + 1
    limits = ", ".join(f"{j.code} in {j.describe_range()}" for j in robot.joints if not j.is_revolute)
    worst = max(seen, key=seen.get)
    return FreeView(
        None,
        f"no position of {limits} keeps the C-arm {margin_m * 1000:g} mm clear ({len(order)} searched: the "
        f"lattice of the limits and seeded draws); the nearest pair seen most: {worst} ({seen[worst]} of "
        f"{len(order)})",
        len(order),
    )


def _towards(start: np.ndarray, free: np.ndarray, keeps: Callable[[np.ndarray], bool]) -> np.ndarray:
    """The point of the segment from ``free`` (which ``keeps``) to ``start`` nearest ``start`` that bisection
    finds ``keeps``."""
    low, high = 0.0, 1.0  # fraction of the way from free to start: low keeps, high does not
    for _ in range(30):
        middle = (low + high) / 2.0
        if keeps(free + middle * (start - free)):
            low = middle
        else:
            high = middle
    return free + low * (start - free)


def place_view(
    robot: CarmTable,
    checker: CollisionChecker,
    settings: PlanningSettings,
    rule: IkRule,
    name: str,
    position: Mapping[str, float],
) -> FreeView:
    """View ``name`` placed where it is free, nearest the table ``position`` (joints it leaves out: the rule's
    posture): :func:`free_view` over the DoF's prismatic joints, weighted as the rule, keeping
    ``planning.near_margin_mm`` from the table and the patient."""
    start = view_configuration(robot, settings.views, name, position, rule.preferred)
    weights = np.array([rule.weights[j.code] for j in robot.joints if not j.is_revolute])

    def clearance(q: np.ndarray) -> tuple[float, str]:
        report = checker.check(q[None])
        sides = [report.clearance_m[0]]
        if report.patient_clearance_m is not None:
            sides.append(report.patient_clearance_m[0])
        return (-np.inf if report.collides[0] else float(min(sides))), str(report.pair[0])

    found = free_view(
        robot,
        clearance,
        start,
        weights,
        settings.near_margin_mm / 1000.0,
        settings.free_positions,
        settings.seed,
    )
    if found.q is None:
        found.reason = f"{name}: {found.reason}"
    return found
