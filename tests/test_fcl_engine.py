"""The independent engine: numpy FK from the URDF and python-fcl contact, against Pinocchio and coal."""

from __future__ import annotations

import ast
import inspect

import numpy as np
import pytest

from carmkin.crosscheck import fcl_engine
from carmkin.crosscheck.fcl_engine import FclCarmTable
from carmkin.kinematics.collision import CollisionChecker


def test_shares_no_code_with_the_generator_engine():
    imported = set()
    for node in ast.walk(ast.parse(inspect.getsource(fcl_engine))):
        if isinstance(node, ast.Import):
            imported |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            imported.add(node.module)
    assert "pinocchio" not in imported and not any(m.startswith("carmkin.kinematics") for m in imported)
    assert imported & {"fcl"}


@pytest.mark.parametrize("dof", [5, 7, 9])
def test_numpy_fk_matches_pinocchio(robots, dof):
    robot, engine = robots[dof], FclCarmTable(dof)
    q = robot.sample_uniform(np.random.default_rng(dof), 300)
    translation, rotation = engine.pose(q)
    pose = robot.fk(q)
    assert np.abs(translation - pose.translation).max() < 1e-12
    assert np.abs(rotation - pose.rotation).max() < 1e-12
    assert np.allclose(engine.lower, robot.lower) and np.allclose(engine.upper, robot.upper)


@pytest.mark.parametrize("dof", [5, 9])
def test_contact_agrees_with_coal_and_names_a_carm_table_pair(robots, dof):
    robot, engine = robots[dof], FclCarmTable(dof)
    q = robot.sample_uniform(np.random.default_rng(10 + dof), 1500)
    flags, pairs = engine.collides(q)
    coal = CollisionChecker(robot).check(q)
    assert 0.3 < flags.mean() < 0.6
    assert np.array_equal(flags, coal.collides)
    for flag, pair in zip(flags, pairs):
        assert (pair.startswith("CArm_") and "|Table_" in pair) if flag else pair == ""


def test_distance_matches_coal_clearance_for_free_configurations(robots):
    robot, engine = robots[9], FclCarmTable(9)
    q = robot.sample_uniform(np.random.default_rng(3), 300)
    coal = CollisionChecker(robot).check(q)
    free = ~coal.collides
    difference = np.abs(engine.distance(q[free]) - coal.clearance_m[free])
    # box-box distances agree to ~1e-9 m; GJK on the detector cylinder stops within ~0.1 mm in both engines
    assert np.median(difference) < 1e-8 and difference.max() < 1e-4
    assert np.all(engine.distance(q[coal.collides][:20]) <= 1e-9)
