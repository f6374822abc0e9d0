"""Robot model: FK against an independent numpy chain, the q = 0 check, limits and conventions."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest

from carmkin.choices import DOF_CONFIGURATIONS, JOINT_CODES, check_dof
from carmkin.errors import UnknownChoiceError
from carmkin.kinematics.robot import CarmTable, rotation_matrices, wrap_degrees

PI = np.pi
# The chain of the robot description, restated independently of the URDF:
# (name, type, parent, child, xyz, rpy, joint code or None). Moving joints act along/about z.
CHAIN = [
    ("fixed", "base", "CArm_Base", (0, 0, 0), (0, 0, 0), None),
    ("prismatic", "CArm_Base", "CArm_Lateral", (0, 0, 0), (0, PI / 2, 0), "CL"),
    ("prismatic", "CArm_Lateral", "CArm_Vertical", (-0.89, 0, 0), (0, -PI / 2, 0), "CV"),
    ("revolute", "CArm_Vertical", "CArm_WigWag", (0, 0, 0.1), (0, 0, 0), "CW"),
    ("prismatic", "CArm_WigWag", "CArm_Horizontal", (0, 0, 0), (-PI / 2, 0, 0), "CH"),
    ("revolute", "CArm_Horizontal", "CArm_Tilt", (0, 0, 0.5), (0, 0, 0), "CT"),
    ("revolute", "CArm_Tilt", "CArm_Orbital", (0, 0, 1.0), (PI / 2, 0, -PI / 2), "CO"),
    ("fixed", "CArm_Orbital", "CArm_EndEffector", (0, 0, 0), (0, 0, 0), None),
    ("fixed", "CArm_Base", "Table_Base", (0.4, 1.575, 0), (0, 0, 0), None),
    ("prismatic", "Table_Base", "Table_Vertical", (0, 0, 0.36), (0, 0, 0), "TV"),
    ("fixed", "Table_Vertical", "Table_Trend", (0, 0, 0.22), (-PI / 2, 0, 0), None),
    ("fixed", "Table_Trend", "Table_Tilt", (0, 0, 0), (PI / 2, 0, -PI / 2), None),
    ("prismatic", "Table_Tilt", "Table_Longitudinal", (0.025, 0, 0), (0, 0, 0), "TL"),
    ("prismatic", "Table_Longitudinal", "Table_Transverse", (0, 0, 0.05), (PI / 2, 0, 0), "TT"),
    ("fixed", "Table_Transverse", "Table_EndEffector", (0.075, 0, 0), (-PI / 2, 0, 0), None),
]
LIMITS = {
    "CL": (-0.5, 0.5),
    "CV": (0, 0.46),
    "CW": (-10, 10),
    "CH": (0, 0.15),
    "CT": (-90, 270),
    "CO": (-100, 100),
    "TV": (0, 0.36),
    "TL": (0, 0.7),
    "TT": (-0.13, 0.13),
}


def _rot(axis: str, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return {
        "x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
        "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
        "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
    }[axis]


def _transform(xyz, rpy) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = _rot("z", rpy[2]) @ _rot("y", rpy[1]) @ _rot("x", rpy[0])
    t[:3, 3] = xyz
    return t


def numpy_world_frames(joints: dict[str, float]) -> dict[str, np.ndarray]:
    """World placement of every link from the chain table; joints in SI, missing ones at 0."""
    frames = {"base": np.eye(4)}
    for kind, parent, child, xyz, rpy, code in CHAIN:
        motion = np.eye(4)
        value = joints.get(code, 0.0) if code else 0.0
        if kind == "prismatic":
            motion[2, 3] = value
        elif kind == "revolute":
            motion[:3, :3] = _rot("z", value)
        frames[child] = frames[parent] @ _transform(xyz, rpy) @ motion
    return frames


def numpy_pose(joints: dict[str, float]) -> np.ndarray:
    frames = numpy_world_frames(joints)
    return np.linalg.inv(frames["Table_EndEffector"]) @ frames["CArm_EndEffector"]


def test_zero_configuration_matches_the_robot_description(robots):
    frames = numpy_world_frames({})
    assert np.allclose(frames["CArm_EndEffector"][:3, 3], [0, 1.5, 0.99], atol=1e-12)
    assert np.allclose(frames["Table_EndEffector"][:3, 3], [0.35, 1.575, 0.68], atol=1e-12)
    for dof, robot in robots.items():
        pose = robot.fk(np.zeros(robot.nq))
        assert np.allclose(pose.translation[0], [0.31, -0.075, 0.35], atol=1e-12), dof
        assert np.allclose(pose.rotation[0], np.eye(3), atol=1e-12), dof
        assert np.allclose(pose.euler_deg()[0], 0.0, atol=1e-9), dof


@pytest.mark.parametrize("dof", sorted(DOF_CONFIGURATIONS))
def test_fk_matches_independent_numpy_chain(robots, dof):
    robot = robots[dof]
    rng = np.random.default_rng(dof)
    corners = np.array(
        [robot.lower, robot.upper, np.where(np.arange(robot.nq) % 2, robot.lower, robot.upper)]
    )
    q = np.vstack([corners, robot.sample_uniform(rng, 60)])
    pose = robot.fk(q)
    for i, qi in enumerate(q):
        expected = numpy_pose(dict(zip(robot.codes, qi)))
        assert np.allclose(pose.translation[i], expected[:3, 3], atol=1e-10), (i, qi)
        assert np.allclose(pose.rotation[i], expected[:3, :3], atol=1e-10), (i, qi)


def test_fk_moves_when_a_joint_moves(robots):
    """Guards the comparison above: a pose that ignored a joint would fail here."""
    robot = robots[9]
    base = robot.fk(np.zeros(9)).as_components()[0]
    for i in range(9):
        q = np.zeros(9)
        q[i] = robot.upper[i] if robot.upper[i] != 0 else robot.lower[i]
        assert np.abs(robot.fk(q).as_components()[0] - base).max() > 1e-3, robot.codes[i]


def test_rpy_matches_pinocchio_and_is_wrapped(robots):
    robot = robots[9]
    pose = robot.fk(robot.sample_uniform(np.random.default_rng(3), 200))
    rpy = pose.euler_deg()
    for r, expected in zip(pose.rotation, rpy):
        ours = np.rad2deg(pin.rpy.matrixToRpy(r))
        assert np.allclose(wrap_degrees(ours - expected), 0.0, atol=1e-7)
    assert np.all((rpy >= -180) & (rpy < 180))
    quat = pose.quaternion_xyzw()
    assert np.allclose(np.linalg.norm(quat, axis=1), 1.0)
    assert list(wrap_degrees(np.array([180.0, -180.0, 190.0, -190.0, 540.0]))) == [
        -180,
        -180,
        -170,
        170,
        -180,
    ]


def test_locked_joints_sit_at_zero(robots):
    rng = np.random.default_rng(5)
    full = robots[9]
    for dof in (5, 6, 7, 8):
        robot = robots[dof]
        q = robot.sample_uniform(rng, 20)
        q_full = np.zeros((20, 9))
        q_full[:, [full.codes.index(c) for c in robot.codes]] = q
        assert np.allclose(robot.fk(q).as_components(), full.fk(q_full).as_components(), atol=1e-12)


def test_limits_and_units_come_from_the_urdf(robots):
    robot = robots[9]
    assert robot.codes == JOINT_CODES
    for joint in robot.joints:
        assert joint.limits_in_file_units == pytest.approx(LIMITS[joint.code], abs=1e-9)
        assert joint.unit == ("deg" if joint.code in ("CW", "CT", "CO") else "m")
    values = robot.sample_uniform(np.random.default_rng(0), 10)
    assert np.allclose(robot.to_si(robot.from_si(values)), values)


def test_translation_jacobian_matches_finite_differences(robots):
    robot = robots[9]
    q = robot.sample_uniform(np.random.default_rng(11), 1)[0]
    eps = 1e-6
    numeric = np.column_stack(
        [
            (robot.fk(q + eps * e).translation[0] - robot.fk(q - eps * e).translation[0]) / (2 * eps)
            for e in np.eye(9)
        ]
    )
    assert np.allclose(robot.translation_jacobian(q), numeric, atol=1e-8)


@pytest.mark.parametrize("bad", [4, 10, "nine", "9.5", None])
def test_unknown_dof_lists_the_choices(bad):
    with pytest.raises(UnknownChoiceError, match="valid choices: 5, 6, 7, 8, 9"):
        CarmTable(bad)
    assert check_dof("7") == 7


def test_the_papers_xyz_convention_gives_the_joint_angles(robots):
    """With R = Rx(rx) Ry(ry) Rz(rz) the pose angles are CW, CT, CO (branch flip where |CT| > 90 deg),
    and rx ry rz turn back into the same rotation."""
    robot = robots[9]
    xyz = CarmTable(9, pose_convention="xyz")
    q = robot.sample_uniform(np.random.default_rng(12), 400)
    pose = xyz.fk(q)
    angles = pose.as_components()[:, 3:]
    cw, ct, co = (np.rad2deg(q[:, robot.codes.index(c)]) for c in ("CW", "CT", "CO"))
    near = np.abs(np.cos(np.deg2rad(ct))) > 1e-3  # away from the gimbal, where only a sum is defined
    flip = np.cos(np.deg2rad(ct)) < 0
    expected = np.column_stack(
        [np.where(flip, cw + 180, cw), np.where(flip, 180 - ct, ct), np.where(flip, co + 180, co)]
    )
    difference = wrap_degrees(angles - expected)[near]
    assert np.abs(difference).max() < 1e-6
    frame = pd.DataFrame(angles, columns=["rx", "ry", "rz"])
    assert np.allclose(rotation_matrices(frame, "xyz"), pose.rotation, atol=1e-12)
    assert np.allclose(xyz.fk(q).translation, robot.fk(q).translation)
    with pytest.raises(UnknownChoiceError, match="zyx, xyz"):
        CarmTable(5, pose_convention="zxz")


@pytest.mark.parametrize("dof", [5, 6, 7, 8, 9])
def test_chain_fk_in_numpy_is_pinocchios_fk(robots, dof):
    """``ChainFk`` (the analytic IK's vectorised FK, which computes the error of every IK answer) against
    Pinocchio's FK of the same reduced model, on random configurations within and beyond the limits."""
    from carmkin.kinematics.analytic import ChainFk

    robot = robots[dof]
    rng = np.random.default_rng(dof)
    q = np.vstack([robot.sample_uniform(rng, 300), rng.uniform(-4, 4, (100, robot.nq))])
    translation, rotation = ChainFk(robot).placements_in_table(q)
    reference = robot.fk(q)
    assert np.abs(translation - reference.translation).max() < 1e-12
    assert np.abs(rotation - reference.rotation).max() < 1e-12
