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


def test_flipped_source_clears_the_ellipsoidal_column_until_the_table_rises(robots):
    """Orbit the C by 180 deg: the X-ray source points down, beside the table column. The column's
    bounding cylinder would touch it (the spec's false rejection); the ellipsoid leaves a few cm, and
    raising the table by 0.2 m brings the column onto the source housing."""
    robot = robots[9]
    checker = CollisionChecker(robot)
    q = np.zeros(9)
    q[robot.codes.index("CT")] = np.pi  # tilt 180 deg flips the beam axis: source below
    flipped = checker.check(q)
    assert (
        not flipped.collides[0] and flipped.pair[0] == "CArm_EndEffector/source_housing|Table_Vertical/column"
    )
    assert 0.02 < flipped.clearance_m[0] < 0.06
    q[robot.codes.index("TV")] = 0.2
    raised = checker.check(q)
    assert raised.collides[0] and raised.pair[0] == "CArm_EndEffector/source_housing|Table_Vertical/column"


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
    """docs/robot.md: uniform sampling collides 37-48% of the time depending on the configuration."""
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


def _box_meets_ellipsoid_brute_force(axes, rotation, centre, half, n=24) -> bool:
    """Brute force: a dense grid of points in the box (ellipsoid frame) and points on the ellipsoid's
    surface, any point of one inside the other."""
    g = np.linspace(-1, 1, n)
    grid = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3) * half
    inside = np.sum(((grid @ rotation.T + centre) / axes) ** 2, axis=1) <= 1
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 400), np.linspace(0, np.pi, 200))
    surface = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], -1).reshape(-1, 3) * axes
    local = (surface - centre) @ rotation  # into the box frame
    return bool(inside.any() or np.all(np.abs(local) <= half, axis=1).any())


def test_both_engines_model_the_column_as_the_sidecars_ellipsoid_checked_by_brute_force(robots):
    import coal
    import fcl

    from carmkin.choices import ellipsoids
    from carmkin.crosscheck.fcl_engine import FclCarmTable

    axes = np.array(ellipsoids()["Table_Vertical/column"])
    robot = robots[9]
    column = robot.collision_model.geometryObjects[robot.geometry_labels.index("Table_Vertical/column")]
    assert isinstance(column.geometry, coal.Ellipsoid) and np.allclose(column.geometry.radii, axes)
    fcl_column = next(s for s in FclCarmTable(9).shapes if s.name == "Table_Vertical/column")
    assert isinstance(fcl_column.geometry, fcl.Ellipsoid) and np.allclose(fcl_column.geometry.radii, axes)

    rng = np.random.default_rng(7)
    agree = decided = 0
    for _ in range(300):
        half = rng.uniform(0.02, 0.08, 3)
        rotation = pin.rpy.rpyToMatrix(*rng.uniform(-np.pi, np.pi, 3))
        centre = rng.uniform(-1, 1, 3) * (axes + half.max())
        box = coal.Box(*(2 * half))
        gap = coal.distance(
            column.geometry, coal.Transform3s(), box, coal.Transform3s(rotation, centre),
            coal.DistanceRequest(), coal.DistanceResult(),
        )  # fmt: skip
        if abs(gap) < 0.005:  # within the brute force's resolution: no verdict to compare
            continue
        truth = _box_meets_ellipsoid_brute_force(axes, rotation, centre, half)
        hit_coal = coal.collide(
            column.geometry, coal.Transform3s(), box, coal.Transform3s(rotation, centre),
            coal.CollisionRequest(), coal.CollisionResult(),
        ) > 0  # fmt: skip
        request, result = fcl.CollisionRequest(), fcl.CollisionResult()
        hit_fcl = fcl.collide(
            fcl.CollisionObject(fcl_column.geometry, fcl.Transform()),
            fcl.CollisionObject(fcl.Box(*(2 * half)), fcl.Transform(rotation, centre)),
            request, result,
        ) > 0  # fmt: skip
        decided += 1
        agree += hit_coal == truth and hit_fcl == truth
        assert hit_coal == truth and hit_fcl == truth, (centre, half, gap)
    assert decided > 200 and agree == decided


@pytest.mark.parametrize(
    "text", ["Table_Vertical/column: {ellipsoid: [0.26, 0.3]}", "Table_Vertical/column: {sphere: 0.3}"]
)
def test_a_malformed_shape_sidecar_is_refused_naming_the_file(tmp_path, text):
    from carmkin.choices import ellipsoids

    path = tmp_path / "shapes.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=r"shapes.yaml: 'Table_Vertical/column' must be \{ellipsoid"):
        ellipsoids(path)
