"""Numerical and seeded IK: reaches reachable poses within limits and free of contact, deterministically."""

from __future__ import annotations

import numpy as np
import pytest

from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.ik import SUCCESS_DEG, SUCCESS_MM, NumericIk
from carmkin.settings import SolverSettings


def free_configurations(robot, n, seed):
    checker = CollisionChecker(robot)
    q = robot.sample_uniform(np.random.default_rng(seed), 4 * n)
    return q[~checker.check(q).collides][:n]


@pytest.mark.parametrize("dof", [5, 9])
def test_cold_start_reaches_free_poses(robots, dof):
    robot = robots[dof]
    q = free_configurations(robot, 80, dof)
    poses = robot.fk(q).as_components()
    solved = NumericIk(robot).solve(poses)
    assert solved.success.mean() >= 0.97
    ok = solved.success
    assert np.all(solved.pos_err_mm[ok] < SUCCESS_MM) and np.all(solved.rot_err_deg[ok] < SUCCESS_DEG)
    assert solved.within_limits.all() and np.all(robot.within_limits(solved.q))
    reached = robot.fk(solved.q[ok])
    assert np.allclose(reached.translation, poses[ok, :3], atol=1e-5)
    assert not CollisionChecker(robot).check(solved.q[ok]).collides.any()


def test_a_close_seed_needs_fewer_iterations_and_results_repeat(robots):
    robot = robots[9]
    q = free_configurations(robot, 40, 1)
    poses = robot.fk(q).as_components()
    solver = NumericIk(robot)
    cold = solver.solve(poses)
    seeded = solver.solve(poses, q + np.random.default_rng(2).normal(0, 0.005, q.shape))
    assert seeded.success.all()
    assert seeded.iterations.mean() < cold.iterations.mean()
    again = solver.solve(poses)
    assert np.array_equal(again.q, cold.q) and np.array_equal(again.iterations, cold.iterations)


def test_assess_reports_exact_labels_as_success_and_clips_raw_predictions(robots):
    robot = robots[6]
    q = free_configurations(robot, 20, 4)
    poses = robot.fk(q).as_components()
    solver = NumericIk(robot)
    exact = solver.assess(poses, q, np.zeros(len(q)))
    assert exact.success.all() and np.all(exact.iterations == 0)
    outside = q.copy()
    outside[:, 0] = robot.upper[0] + 0.05
    assessed = solver.assess(poses, outside, np.zeros(len(q)))
    assert not assessed.within_limits.any() and np.all(assessed.q[:, 0] == robot.upper[0])


def test_retries_solve_the_poses_a_colliding_first_seed_leaves_unsolved(robots):
    robot = robots[9]
    checker = CollisionChecker(robot)
    q = free_configurations(robot, 30, 7)
    poses = robot.fk(q).as_components()
    colliding = robot.sample_uniform(np.random.default_rng(8), 200)
    colliding = colliding[checker.check(colliding).collides][:30]
    one_seed = NumericIk(robot, SolverSettings(max_seeds=1)).solve(poses, colliding)
    retried = NumericIk(robot).solve(poses, colliding)
    failed = ~one_seed.success
    assert failed.sum() >= 3  # seeds in contact do leave poses unsolved: the retry has work to do here
    assert retried.success[failed].all()  # ... and the further seeds solve every one of them
    assert np.all(retried.iterations[failed] > one_seed.iterations[failed])  # by iterating from more seeds
    assert np.array_equal(retried.q[~failed], one_seed.q[~failed])  # a solved first seed is kept as it is
    assert retried.success.mean() >= 0.95
