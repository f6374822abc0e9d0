"""Redundancy resolution: the rule's QP gives one q_ik per pose, reaching it, at the rule's optimum."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import null_space
from scipy.optimize import least_squares, minimize

from carmkin.errors import UnknownChoiceError
from carmkin.kinematics.redundancy import RedundancyResolver
from tests.conftest import IK_PREFERRED, IK_WEIGHTS, rule_from_configurations


def resolver_for(robots, dof):
    return RedundancyResolver(robots[dof], IK_PREFERRED, IK_WEIGHTS)


def same_pose_other_joints(robot, resolver, q, rng):
    """Move q along the null space of the translation Jacobian (prismatic joints), staying within limits;
    None when 200 random moves all leave the limits (q near a corner of the box)."""
    jac = robot.translation_jacobian(q)[:, resolver.prismatic]
    basis = null_space(jac)
    for _ in range(200):
        step = basis @ rng.normal(size=basis.shape[1]) * 0.05
        other = q.copy()
        other[resolver.prismatic] += step
        if robot.within_limits(other)[0] and np.abs(step).max() > 1e-3:
            return other
    return None


@pytest.mark.parametrize("dof", [7, 8, 9])
def test_two_joint_vectors_with_one_pose_get_one_q_ik(robots, dof):
    robot, resolver = robots[dof], resolver_for(robots, dof)
    rng = np.random.default_rng(dof)
    drawn = robot.sample_uniform(rng, 40)
    moved = [same_pose_other_joints(robot, resolver, q, rng) for q in drawn]
    kept = [i for i, other in enumerate(moved) if other is not None]
    assert len(kept) >= 30  # most configurations have such a move: the test covers them, it never skips
    first, second = drawn[kept], np.array([moved[i] for i in kept])
    assert np.abs(second - first).max() > 1e-2  # really different joints ...
    assert np.allclose(
        robot.fk(first).as_components(), robot.fk(second).as_components(), atol=1e-9
    )  # one pose
    q_first, ok_first = rule_from_configurations(robot, resolver, first)
    q_second, ok_second = rule_from_configurations(robot, resolver, second)
    assert ok_first.all() and ok_second.all()
    assert np.abs(q_first - q_second).max() < 1e-6


@pytest.mark.parametrize("dof", [7, 8, 9])
def test_q_ik_reaches_the_pose_within_limits_at_minimum_cost(robots, dof):
    robot, resolver = robots[dof], resolver_for(robots, dof)
    q = robot.sample_uniform(np.random.default_rng(100 + dof), 300)
    q_ik, ok = rule_from_configurations(robot, resolver, q)
    assert ok.all()
    assert robot.within_limits(q_ik).all()
    assert np.allclose(robot.fk(q_ik).as_components(), robot.fk(q).as_components(), atol=1e-9)
    assert np.all(resolver.cost(q_ik) <= resolver.cost(q) + 1e-12)
    for k in range(12):  # compare with a general-purpose constrained optimiser
        jac = robot.translation_jacobian(q[k])[:, resolver.prismatic]
        target = jac @ q[k, resolver.prismatic]
        best = minimize(
            lambda x: np.sum(resolver.weights * (x - resolver.preferred) ** 2),
            q[k, resolver.prismatic],
            method="SLSQP",
            bounds=list(zip(resolver.lower, resolver.upper)),
            constraints=[{"type": "eq", "fun": lambda x: jac @ x - target}],
            options={"ftol": 1e-14, "maxiter": 500},
        )
        assert resolver.cost(q_ik[k])[0] <= best.fun + 1e-9


@pytest.mark.parametrize("dof", [5, 6])
def test_without_redundancy_q_ik_is_q(robots, dof):
    robot, resolver = robots[dof], resolver_for(robots, dof)
    q = robot.sample_uniform(np.random.default_rng(dof), 50)
    q_ik, ok = rule_from_configurations(robot, resolver, q)
    assert ok.all() and np.array_equal(q_ik, q)


def test_rotation_fixes_the_revolute_joints(robots):
    """The premise of the rule: no other (CW, CT, CO) within limits gives the same rotation."""
    robot = robots[9]
    revolute = [i for i, j in enumerate(robot.joints) if j.is_revolute]
    rng = np.random.default_rng(8)
    for q in robot.sample_uniform(rng, 8):
        target = robot.fk(q).rotation[0]

        def residual(angles, q=q, target=target):
            trial = q.copy()
            trial[revolute] = angles
            return (robot.fk(trial).rotation[0] - target).ravel()

        found = 0
        for _ in range(12):
            start = rng.uniform(robot.lower[revolute], robot.upper[revolute])
            fit = least_squares(
                residual,
                start,
                bounds=(robot.lower[revolute], robot.upper[revolute]),
                xtol=1e-14,
                ftol=1e-14,
                gtol=1e-14,
            )
            if np.abs(fit.fun).max() < 1e-8:  # a solution: it must be the sampled one
                assert np.allclose(fit.x, q[revolute], atol=1e-5), (fit.x, q[revolute])
                found += 1
        assert found >= 2, "the search must find the sampled solution from several starts"


def test_bad_resolver_settings_are_refused(robots):
    with pytest.raises(UnknownChoiceError, match="TL"):
        RedundancyResolver(robots[9], {k: v for k, v in IK_PREFERRED.items() if k != "TL"}, IK_WEIGHTS)
    with pytest.raises(ValueError, match="positive"):
        RedundancyResolver(robots[9], IK_PREFERRED, {**IK_WEIGHTS, "CL": 0.0})
