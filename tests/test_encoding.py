"""Encodings are continuous and decode back to the physical values."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from carmkin.choices import POSE_COMPONENTS
from carmkin.errors import UnknownChoiceError
from carmkin.kinematics.robot import CarmTable, wrap_degrees
from carmkin.learning.encoding import Task
from carmkin.learning.settings import Encoding


def poses(robot, n=500, seed=0) -> tuple[pd.DataFrame, pd.DataFrame]:
    q = robot.sample_uniform(np.random.default_rng(seed), n)
    joints = pd.DataFrame(robot.from_si(q), columns=list(robot.codes))
    return joints, pd.DataFrame(robot.fk(q).as_components(), columns=list(POSE_COMPONENTS))


@pytest.mark.parametrize("convention", ["zyx", "xyz"])
@pytest.mark.parametrize("rotation", ["matrix", "sincos", "euler"])
def test_fk_targets_decode_to_the_pose(robots, rotation, convention):
    robot = robots[9] if convention == "zyx" else CarmTable(9, pose_convention=convention)
    task = Task(robot, "fk", Encoding("sincos", rotation))
    joints, pose = poses(robot)
    for component in task.components:
        decoded = task.decode(component, task.targets(component, pose))
        error = task.error(component, decoded, pose[component.name].to_numpy())
        assert np.abs(error).max() < 1e-6, component.name


@pytest.mark.parametrize("revolute", ["sincos", "degrees"])
def test_ik_joint_targets_decode_into_the_joint_range(robots, revolute):
    task = Task(robots[9], "ik", Encoding(revolute, "matrix"))
    joints, _ = poses(robots[9])
    joints.loc[:3, "CT"] = [-90.0, 200.0, 269.9, 179.0]  # beyond +-180: decoded into -90..270, not wrapped
    for component in task.components:
        decoded = task.decode(component, task.targets(component, joints))
        assert np.allclose(decoded, joints[component.name], atol=1e-9), component.name


def test_features_are_continuous_across_the_wrap(robots):
    task = Task(robots[9], "ik", Encoding("sincos", "matrix"))
    _, pose = poses(robots[9], n=2)
    a, b = pose.copy(), pose.copy()
    a["rz"], b["rz"] = 179.999, -179.999
    assert np.abs(task.features(a) - task.features(b)).max() < 1e-3
    assert wrap_degrees(np.array([179.999 - -179.999]))[0] == pytest.approx(-0.002)


def test_feature_widths(robots):
    assert Task(robots[9], "fk", Encoding("sincos", "matrix")).features(poses(robots[9])[0]).shape[1] == 12
    assert Task(robots[9], "fk", Encoding("degrees", "matrix")).features(poses(robots[9])[0]).shape[1] == 9
    assert Task(robots[5], "ik", Encoding("sincos", "matrix")).features(poses(robots[5])[1]).shape[1] == 12
    assert Task(robots[5], "ik", Encoding("sincos", "euler")).features(poses(robots[5])[1]).shape[1] == 6


def test_unknown_encoding_lists_the_choices():
    with pytest.raises(UnknownChoiceError, match="matrix, sincos, euler"):
        Encoding("sincos", "quaternion")
