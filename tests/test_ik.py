"""Numerical and seeded IK: reaches reachable poses within limits and free of contact, deterministically."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from carmkin.choices import POSE_COMPONENTS
from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.ik import SUCCESS_DEG, SUCCESS_MM, NumericIk
from carmkin.kinematics.robot import CarmTable, rotation_matrices
from tests.conftest import ROOT, rule_from_configurations, solver_settings


def free_configurations(robot, n, seed):
    checker = CollisionChecker(robot)
    q = robot.sample_uniform(np.random.default_rng(seed), 4 * n)
    return q[~checker.check(q).collides][:n]


@pytest.mark.parametrize("dof", [5, 9])
def test_cold_start_reaches_free_poses(robots, dof):
    robot = robots[dof]
    q = free_configurations(robot, 80, dof)
    poses = robot.fk(q).as_components()
    solved = NumericIk(robot, solver_settings()).solve(poses)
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
    solver = NumericIk(robot, solver_settings())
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
    solver = NumericIk(robot, solver_settings())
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
    one_seed = NumericIk(robot, replace(solver_settings(), max_seeds=1)).solve(poses, colliding)
    retried = NumericIk(robot, solver_settings()).solve(poses, colliding)
    failed = ~one_seed.success
    assert failed.sum() >= 3  # seeds in contact do leave poses unsolved: the retry has work to do here
    assert retried.success[failed].all()  # ... and the further seeds solve every one of them
    assert np.all(retried.iterations[failed] > one_seed.iterations[failed])  # by iterating from more seeds
    assert np.array_equal(retried.q[~failed], one_seed.q[~failed])  # a solved first seed is kept as it is
    assert retried.success.mean() >= 0.95


def rule_for(robot):
    from carmkin.settings import IkRule
    from tests.conftest import IK_PREFERRED, IK_WEIGHTS

    codes = [j.code for j in robot.joints if not j.is_revolute]
    return IkRule({c: IK_PREFERRED[c] for c in codes}, {c: IK_WEIGHTS[c] for c in codes})


def analytic_for(robot):
    from carmkin.kinematics.ik import AnalyticSolver

    return AnalyticSolver(robot, rule_for(robot), None, solver_settings())


@pytest.mark.parametrize("dof", [5, 6, 7, 8, 9])
def test_analytic_reaches_every_free_pose_exactly_with_the_rules_joints(robots, dof):
    robot = robots[dof]
    solver = analytic_for(robot)
    q = free_configurations(robot, 400, seed=dof)
    poses = robot.fk(q).as_components()
    solved = solver.solve(poses)
    assert set(solved.status) <= {"ok", "collides"}  # every pose of a free configuration is reachable
    # exact to rounding: 1e-4 mm and deg at worst (near the gimbal the decomposition loses ~1/cos CT digits)
    assert np.all(solved.pos_err_mm < 1e-4) and np.all(solved.rot_err_deg < 1e-4)
    assert solved.within_limits.all() and robot.within_limits(solved.q, tol=0.0).all()
    rule, ok = rule_from_configurations(robot, solver.ik.resolver, q)  # q itself below 7 DoF
    assert ok.all()
    same = np.all(np.abs(solved.q - rule) < 1e-7, axis=1)
    rule_collides = CollisionChecker(robot).check(rule).collides
    assert np.all(same | rule_collides)  # the rule's joints wherever they are free of the table
    searched = ~same
    cost = solver.ik.resolver.cost
    assert np.all(cost(solved.q[searched]) >= cost(rule[searched]) - 1e-12)  # the rule's optimum is the floor
    assert (solved.status[searched] == "ok").all()  # an alternative is only taken when it is free
    # the search finds a free alternative for every rule solution that collides here (benchmark: 99.9% of
    # 2,000 free 9-DoF poses collision-free overall)
    assert (solved.status == "ok").all()


@pytest.mark.parametrize("dof", [5, 6, 9])
def test_analytic_solves_standard_views_on_the_gimbal_and_the_limits(robots, dof):
    """CT and CO at multiples of 90 deg (CT = +-90 is the gimbal, 270 the upper limit), CW = 0, every
    prismatic joint at home (0: a limit for CV, CH, TV, TL)."""
    robot = robots[dof]
    solver = analytic_for(robot)
    views = [(ct, co) for ct in (-90, 0, 90, 180, 270) for co in (-90, 0, 90)]
    q = np.zeros((len(views), robot.nq))
    q[:, robot.codes.index("CT")] = np.deg2rad([ct for ct, _ in views])
    q[:, robot.codes.index("CO")] = np.deg2rad([co for _, co in views])
    solved = solver.solve(robot.fk(q).as_components())
    assert (solved.status != "unreachable").all()
    assert np.all(solved.pos_err_mm < 1e-6) and np.all(solved.rot_err_deg < 1e-6)  # exactly on the edges
    assert robot.within_limits(solved.q, tol=0.0).all()
    expected = q.copy()
    expected[:, robot.codes.index("CT")] = np.where(
        np.isclose(q[:, robot.codes.index("CT")], 1.5 * np.pi), -np.pi / 2, q[:, robot.codes.index("CT")]
    )  # noqa: E501
    if dof <= 6:  # the pose fixes every joint: the view's own (CT = 270 is reported as the same -90)
        assert np.allclose(solved.q, expected, atol=1e-9)


def test_analytic_names_poses_it_cannot_reach_without_raising(robots):
    robot = robots[5]
    solver = analytic_for(robot)
    q = free_configurations(robot, 5, seed=3)
    poses = robot.fk(q).as_components()
    poses[1, :3] += [0.03, 0.04, -0.05]  # 5 DoF: two prismatic joints cannot follow any shift
    poses[2, 3] += 30.0  # CW beyond its +-10 deg
    poses[3, :3] = [3.0, 3.0, 3.0]
    solved = solver.solve(poses)
    assert list(solved.status[1:4]) == ["unreachable"] * 3 and np.isnan(solved.q[1:4]).all()
    assert set(solved.status[[0, 4]]) <= {"ok", "collides"}


def test_the_ik_benchmark_reports_both_methods_on_the_same_poses(capsys):
    import json

    from carmkin.bench.ik import main

    argv = ["--dofs", "7", "--poses", "30", "--numeric-poses", "5", "--views", "60", "--near", "20"]
    main([*argv, "--params", str(ROOT / "params.yaml")])
    row, *sets = [json.loads(line) for line in capsys.readouterr().out.strip().splitlines()]
    assert row["dof"] == 7 and row["poses"] == 30 and sum(row["analytic_status"].values()) == 30
    assert row["analytic_status"]["unreachable"] == 0 and row["analytic_max_pos_err_mm"] < 1e-4
    assert row["numeric_poses"] == 5 and row["numeric_success"] >= 0.8  # LM, not exact: a seed may stall
    assert [(s["set"], s["noise"]) for s in sets] == [
        ("views", 0.0), ("views", 1e-9), ("views", 1e-7), ("views", 1e-5), ("near_table", 1e-8)
    ]
    assert all(s["solved"] == s["poses"] > 0 for s in sets[:3] + sets[4:]), sets  # noise <= 1e-7, near
    assert sets[3]["refused_reachable"] == 0 and sets[3]["unreachable_without_distance"] == 0


def pose_steps(poses):
    """(N - 1,) step of a pose path: translation (m) plus rotation angle (rad) between consecutive rows."""
    r = rotation_matrices(pd.DataFrame(poses, columns=list(POSE_COMPONENTS)))
    cos = (np.einsum("nij,nij->n", r[1:], r[:-1]) - 1.0) / 2.0
    return np.linalg.norm(np.diff(poses[:, :3], axis=0), axis=1) + np.arccos(np.clip(cos, -1.0, 1.0))


def joint_step_ratio(q, poses):
    """Largest joint step (m or rad) per unit of pose step along a path."""
    return float((np.abs(np.diff(q, axis=0)).max(axis=1) / pose_steps(poses)).max())


#: ``carmkin ik --continuity`` on these paths: every joint step within this multiple of the pose step.
CONTINUITY_BOUND = 2.0


def test_continuity_follows_an_orbital_sweep_without_jumps(robots):
    """CO from -90 to 90 deg in 1 deg steps at a fixed table (the first seeded draw whose whole sweep is
    collision-free), continued from the sweep's first configuration: every row exact and free, the
    prismatic joints stay put (the isocentre does not move), CO moves by the pose's step."""
    robot = robots[9]
    solver = analytic_for(robot)
    checker, rng = CollisionChecker(robot), np.random.default_rng(11)
    for _ in range(400):
        q = np.repeat(robot.sample_uniform(rng, 1), 181, axis=0)
        q[:, robot.codes.index("CO")] = np.deg2rad(np.linspace(-90, 90, 181))
        if not checker.check(q).collides.any():
            break
    else:
        pytest.fail("no collision-free sweep in 400 draws")
    poses = robot.fk(q).as_components()
    path = solver.solve(poses, continuity=True, previous=q[0])
    assert (path.status == "ok").all(), dict(zip(*np.unique(path.status, return_counts=True)))
    assert np.all(path.pos_err_mm < 1e-6) and np.all(path.rot_err_deg < 1e-6)
    assert joint_step_ratio(path.q, poses) <= CONTINUITY_BOUND
    prismatic = solver.ik.prismatic
    assert np.abs(path.q[:, prismatic] - q[0, prismatic]).max() < 1e-9


def test_continuity_slides_along_the_table_where_the_rule_alone_jumps(robots):
    """The isocentre slides 0.3 m along the table in 2.5 mm steps at a fixed orientation. The first path
    (seeded draws) on which the rule's per-row solution jumps (its search picks far-apart free solutions)
    is solved with continuity: no jump, every row exact and collision-free."""
    robot = robots[9]
    solver = analytic_for(robot)
    checker = CollisionChecker(robot)
    rng = np.random.default_rng(3)
    for _ in range(400):
        q0 = robot.sample_uniform(rng, 1)
        if checker.collides(q0[0]):
            continue
        poses = np.repeat(robot.fk(q0).as_components(), 121, axis=0)
        poses[:, 0] += np.linspace(-0.15, 0.15, 121)
        rule = solver.solve(poses)
        if (rule.status == "ok").all() and joint_step_ratio(rule.q, poses) > 10 * CONTINUITY_BOUND:
            break
    else:
        pytest.fail("no path in 400 draws on which the rule alone jumps")
    path = solver.solve(poses, continuity=True)
    assert (path.status == "ok").all() and not path.collides.any()
    assert np.all(path.pos_err_mm < 1e-6) and np.all(path.rot_err_deg < 1e-6)
    assert robot.within_limits(path.q, tol=0.0).all()
    assert joint_step_ratio(path.q, poses) <= CONTINUITY_BOUND
    assert np.allclose(path.q[0], rule.q[0])  # the first row is the rule's
    halves = solver.solve(poses[60:], continuity=True, previous=path.q[59])  # a path continued in chunks
    assert np.allclose(halves.q, path.q[60:], atol=1e-12)


@pytest.mark.parametrize("method", ["analytic", "numeric"])
def test_ik_reads_poses_in_the_papers_xyz_convention(method):
    """Poses written with R = Rx Ry Rz (rx ry rz = CW CT CO) are solved as exactly as carmkin's own."""
    robot = CarmTable(9, pose_convention="xyz")
    q = free_configurations(robot, 40, seed=21)
    poses = robot.fk(q).as_components()
    if method == "analytic":
        solved = analytic_for(robot).solve(poses)
    else:
        solved = NumericIk(robot, solver_settings()).solve(poses)
    if method == "analytic":  # exact: every free pose reached
        assert solved.reached.all(), np.flatnonzero(~solved.reached)
    else:  # Levenberg-Marquardt from mid-range may stall in a local minimum (its retries bound how often)
        assert solved.reached.mean() >= 0.95
    assert np.all(solved.pos_err_mm[solved.reached] < SUCCESS_MM)
    assert np.allclose(
        robot.fk(solved.q[solved.reached]).as_components()[:, :3], poses[solved.reached, :3], atol=1e-6
    )


# ---- poses carmkin did not make (carmkin.bench.poses): noise, standard views, the gimbal, the table ----


@pytest.mark.parametrize("dof", [5, 6, 7, 8, 9])
def test_standard_views_are_solved_under_noise_up_to_1e7(robots, dof):
    """Standard views (angles on 0/+-45/+-90/180/270 deg, CW on its limits, prismatic joints on their limits
    and mid-range; a seeded subset of the product, those >= 0.1 mm from the table), their poses perturbed by
    1e-9 and 1e-7 (m and rad): every one solved within the tolerance, within the limits, collision-free,
    re-checked with Pinocchio's FK and a fresh collision checker."""
    from carmkin.bench.poses import assess, perturbed_poses, standard_views

    robot = robots[dof]
    solver = analytic_for(robot)
    source = standard_views(robot, 300, seed=dof)
    assert len(source) >= 100
    for noise in (1e-9, 1e-7):
        result = assess(solver, source, perturbed_poses(robot, source, noise, seed=dof))
        assert result["solved"] == result["poses"], (noise, result)


@pytest.mark.parametrize("dof", [5, 6, 9])
def test_at_noise_1e5_a_view_is_solved_or_unreachable_with_its_distance(robots, dof):
    """1e-5 (m, rad) moves many views with joints on their limits out of reach by more than the tolerance:
    each row is then solved or unreachable with a finite distance, and no row is refused that the view's own
    configuration reaches within the tolerance; the distance is at most the view's own residual."""
    from carmkin.bench.poses import assess, perturbed_poses, standard_views

    robot = robots[dof]
    solver = analytic_for(robot)
    source = standard_views(robot, 200, seed=dof)
    poses = perturbed_poses(robot, source, 1e-5, seed=dof)
    result = assess(solver, source, poses)
    assert result["status"]["unreachable"] > 0  # the set does test the refusal
    assert result["solved"] + result["status"]["unreachable"] == result["poses"], result
    assert result["refused_reachable"] == 0 and result["unreachable_without_distance"] == 0, result
    out = solver.solve(poses)
    far = out.status == "unreachable"
    own = robot.fk(source[far])
    own_mm = np.linalg.norm(own.translation - poses[far, :3], axis=1) * 1000.0
    assert np.all(out.pos_err_mm[far] <= own_mm + 1e-9)  # the nearest found is no farther than the view's own


@pytest.mark.parametrize("dof", [7, 8, 9])
def test_poses_millimetres_from_the_table_are_solved_collision_free(robots, dof):
    """Seeded configurations 0.1-20 mm from the table, poses with noise 1e-8: every one solved and free
    (the search finds the free solution where the rule's collides)."""
    from carmkin.bench.poses import assess, near_table, perturbed_poses

    robot = robots[dof]
    solver = analytic_for(robot)
    source, clearance_mm = near_table(robot, 150, seed=dof)
    assert clearance_mm.min() >= 0.1 and clearance_mm.max() <= 20.0
    result = assess(solver, source, perturbed_poses(robot, source, 1e-8, seed=dof))
    assert result["solved"] == result["poses"], result


def test_the_clearance_ascent_frees_poses_the_candidates_leave(robots):
    """With one seeded candidate (plus the polytope's lattice), near-table poses whose rule solution collides
    and whose candidates all collide go to the clearance ascent: it never answers with a configuration in
    contact, its best clearance is at least the best candidate's, and it frees some of them."""
    from dataclasses import replace

    from carmkin.bench.poses import near_table, perturbed_poses
    from carmkin.kinematics.ik import AnalyticSolver

    robot = robots[9]
    exact = analytic_for(robot).ik
    settings = replace(analytic_for(robot).settings, search_candidates=1)
    solver = AnalyticSolver(robot, rule_for(robot), None, settings)
    checker = CollisionChecker(robot)
    source = near_table(robot, 300, seed=1)[0]
    poses = perturbed_poses(robot, source, 1e-8, seed=1)
    freed, left = 0, 0
    for q in exact.solve(poses[:, :3], robot.fk(source).rotation).q:
        if not checker.collides(q):
            continue
        candidates = exact.alternatives(q[None], solver.search.table)[0]
        if any(not checker.collides(c) for c in candidates):
            continue  # the first phase answers these
        best_candidate = max(checker.pair_distances(c).min() for c in [q, *candidates])
        result = solver.search.find(q, checker.collides, solver.floor_m)
        assert result.clearance_m >= best_candidate - 1e-12 and result.evaluations > 0
        if result.q is not None:
            assert not CollisionChecker(robot).collides(result.q) and result.clearance_m > 0
            freed += 1
        else:
            left += 1
    assert freed >= 2, (freed, left)


def test_near_the_gimbal_at_5_dof_every_pose_is_solved(robots):
    """Uniform collision-free 5-DoF configurations with CT within 5 deg of +-90 deg, poses with noise 1e-8:
    the CW/CO split is ill-conditioned there, the nonlinear fallback solves every one."""
    from carmkin.bench.poses import assess, near_gimbal, perturbed_poses

    robot = robots[5]
    source = near_gimbal(robot, 400, seed=5)
    result = assess(analytic_for(robot), source, perturbed_poses(robot, source, 1e-8, seed=5))
    assert result["solved"] == result["poses"], result


def test_a_pose_out_of_reach_reports_how_far_and_the_tolerance_decides(robots):
    """6-DoF poses made with CW at 10.01 deg, 0.01 deg beyond its limit: unreachable at the default 1e-3 mm
    and 1e-3 deg, with a distance beyond the tolerance but no farther (in units of the tolerance) than the
    configuration with CW put on its limit, which misses by 0.01 deg; with a 0.02 deg tolerance every one is
    solved within it, CW exactly on its limit."""
    from dataclasses import replace

    from carmkin.kinematics.ik import AnalyticSolver

    robot = robots[6]
    solver = analytic_for(robot)
    q = free_configurations(robot, 200, seed=8)
    cw, ct = robot.codes.index("CW"), robot.codes.index("CT")
    q = q[np.abs(np.cos(q[:, ct])) > 0.3][:20]
    q[:, cw] = np.deg2rad(10.01)
    pose = robot.fk(q).as_components()
    tight = solver.solve(pose)
    assert (tight.status == "unreachable").all() and np.isnan(tight.q).all()
    scaled = np.hypot(tight.pos_err_mm / 1e-3, tight.rot_err_deg / 1e-3)
    assert np.all((tight.pos_err_mm > 1e-3) | (tight.rot_err_deg > 1e-3))  # beyond the tolerance ...
    assert np.all(scaled <= 10.0 + 1e-6), scaled  # ... and no farther than CW on its limit (0.01 deg)
    loosened = replace(solver.settings, tol_deg=0.02)
    loose = AnalyticSolver(robot, rule_for(robot), None, loosened).solve(pose)
    assert (loose.status != "unreachable").all()
    assert np.all(loose.rot_err_deg <= 0.02) and np.all(loose.pos_err_mm <= 1e-3)
    assert np.all(loose.q[:, cw] == robot.upper[cw]) and robot.within_limits(loose.q, tol=0.0).all()
