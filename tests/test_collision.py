"""Collision checks on hand-built configurations with hand-computed distances."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from carmkin.kinematics.collision import CollisionChecker

DETECTOR_TABLE = "CArm_EndEffector/detector|Table_EndEffector/table_top"
# At q = 0 the beam axis is vertical with the detector below the isocentre (z = 0.99 m):
# detector top = 0.99 - 0.5875 + 0.325 / 2 = 0.565 m; table-top underside = 0.68 - 0.075 = 0.605 m.
# Raising the C-arm by CV closes that 40 mm gap one to one.
DETECTOR_TOP_Z, TABLE_UNDERSIDE_Z = 0.565, 0.605


@pytest.fixture(scope="module")
def checker5(robots):
    return CollisionChecker(robots[5])


@pytest.mark.parametrize("cv", [0.0, 0.015, 0.03])
def test_clearance_equals_hand_computed_gap(checker5, cv):
    report = checker5.check(np.array([cv, 0, 0, 0, 0]))
    assert not report.collides[0]
    assert report.clearance_m[0] == pytest.approx(TABLE_UNDERSIDE_Z - (DETECTOR_TOP_Z + cv), abs=1e-9)
    assert report.pair[0] == DETECTOR_TABLE


@pytest.mark.parametrize(
    "cv, first_pair",
    [
        (0.05, DETECTOR_TABLE),
        (0.2, DETECTOR_TABLE),
        (0.46, "CArm_EndEffector/c_segment_00|Table_EndEffector/table_top"),
    ],
)
def test_detector_raised_into_the_table_top_collides(checker5, cv, first_pair):
    """At full height the C itself reaches the table top too; its pair comes first in the pair order."""
    report = checker5.check(np.array([cv, 0, 0, 0, 0]))
    assert report.collides[0]
    assert np.isnan(report.clearance_m[0])
    assert report.pair[0] == first_pair


def test_table_lowered_onto_source_collides(robots):
    """Orbit the C by 180 deg: the X-ray source now points down, under the isocentre."""
    robot = robots[9]
    checker = CollisionChecker(robot)
    q = np.zeros(9)
    free = checker.check(q)
    q[robot.codes.index("CT")] = np.pi  # tilt 180 deg flips the beam axis: source below
    flipped = checker.check(q)
    assert not free.collides[0]
    assert flipped.collides[0] and flipped.pair[0].startswith("CArm_EndEffector/source")


def test_carm_self_contact_is_not_counted(robots, checker5):
    """The C-arm base and lateral rail boxes overlap by construction; that is not a collision."""
    geometry = robots[5].collision_model.copy()
    names = [o.name for o in geometry.geometryObjects]
    geometry.addCollisionPair(pin.CollisionPair(names.index("CArm_Base_0"), names.index("CArm_Lateral_0")))
    data = pin.GeometryData(geometry)
    q = np.zeros(5)
    assert pin.computeCollisions(robots[5].model, robots[5].data, geometry, data, q, False)
    assert not checker5.collides(q)
    assert all(
        label.split("|")[0].startswith("CArm_") and label.split("|")[1].startswith("Table_")
        for label in checker5.pair_labels
    )
    assert len(checker5.pair_labels) == 29 * 5


def test_uniform_sampling_collision_rate_is_in_the_expected_band(robots):
    """robot.md: uniform sampling collides 37-48% of the time depending on the configuration."""
    for dof in (5, 9):
        robot = robots[dof]
        checker = CollisionChecker(robot)
        q = robot.sample_uniform(np.random.default_rng(dof), 3000)
        rate = np.mean([checker.collides(qi) for qi in q])
        assert 0.33 < rate < 0.52, (dof, rate)


def test_results_do_not_depend_on_earlier_queries(robots):
    robot = robots[9]
    q = robot.sample_uniform(np.random.default_rng(2), 200)
    a, b = CollisionChecker(robot), CollisionChecker(robot)
    a.check(q[::-1])
    a.reset()
    first, second = a.check(q), b.check(q)
    assert np.array_equal(first.collides, second.collides)
    assert np.array_equal(first.clearance_m, second.clearance_m, equal_nan=True)
