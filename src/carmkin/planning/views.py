"""The named clinical views (``planning.views``): the C-arm's angles CW, CT, CO from the robot's joint zeroes.

At CW = CT = CO = 0 the beam (the end-effector's x axis, source at +x) is the table top's normal: AP. In
the table-top frame the C-arm's rotation is ``Rx(CW) Ry(CT) Rz(CO)``, so CO turns the beam about the table's
long axis (LAO/RAO, lateral at -90 deg) and CT tilts it towards the head or the feet (cranial/caudal). The
isocentre lies on both the CT and the CO axis: every view with CW = 0 at one table position has the same
isocentre. docs/planning.md has the mapping and its assumptions (which side is the patient's left).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from carmkin.errors import CarmkinError, UnknownChoiceError
from carmkin.kinematics.robot import CarmTable


def view_configuration(
    robot: CarmTable,
    views: Mapping[str, Mapping[str, float]],
    name: str,
    position: Mapping[str, float],
    preferred: Mapping[str, float],
) -> np.ndarray:
    """(nq,) SI configuration of view ``name`` at a table position: the view's CW, CT, CO; each prismatic
    joint from ``position`` (m) where it names it, else the IK rule's ``preferred`` posture. Position entries
    for joints the DoF does not have are ignored (they are locked at 0); CarmkinError for a revolute joint
    or a value outside the limits."""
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
