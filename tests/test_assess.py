"""The clinical assessment's landmark errors: the vectorised projection is the geometry file's matrix, a
known isocentre shift gives itself back at the isocentre, and the exact IK's answers give 0 on poses from
elsewhere."""

from __future__ import annotations

import numpy as np

from carmkin.imaging.geometry import placements, project_points, view_of
from carmkin.imaging.settings import DetectorSettings
from carmkin.kinematics.ik import AnalyticSolver
from carmkin.settings import ik_rule
from carmkin.stages.assess import configuration_placements, landmark_errors, landmarks, summarise
from tests.conftest import configured, solver_settings

DETECTOR = DetectorSettings(source_x_m=0.5, detector_x_m=-0.425, detector_mm=200.0, pixels=256)


def random_placements(robot, n: int, seed: int) -> np.ndarray:
    return configuration_placements(robot, robot.sample_uniform(np.random.default_rng(seed), n))


def test_the_vectorised_projection_is_the_geometry_files_matrix(robots):
    ee = random_placements(robots[9], 20, 1)
    points = landmarks(ee[:, :3, 3], 100.0) + np.random.default_rng(2).normal(0, 0.02, (20, 9, 3))
    vectorised = project_points(ee, points, DETECTOR)
    for k in range(len(ee)):
        view = view_of(
            ee[k], np.diag([1000.0, 1000.0, 1000.0, 1.0]), DETECTOR
        )  # the "CT" is the table, in mm
        assert np.allclose(vectorised[k], view.project(points[k] * 1000.0), atol=1e-9)


def test_a_known_isocentre_shift_gives_itself_back_at_the_isocentre(robots):
    """A 1 mm shift across the beam: the isocentre landmark is 1 mm off at the isocentre plane (1.85 mm at the
    detector); along the beam it does not move in the image at all."""
    ee = random_placements(robots[9], 50, 3)
    points = landmarks(ee[:, :3, 3], 100.0)
    magnification = DETECTOR.sid_mm / (DETECTOR.source_x_m * 1000.0)
    for axis, expected in ((1, 1.0), (2, 1.0), (0, 0.0)):  # the end-effector's y, z (across), x (the beam)
        shifted = ee.copy()
        shifted[:, :3, 3] += 0.001 * ee[:, :3, axis]
        at_detector, at_iso = landmark_errors(ee, shifted, points, DETECTOR)
        assert np.allclose(at_iso[:, 0], expected, atol=1e-9)
        assert np.allclose(at_detector[:, 0], expected * magnification, atol=1e-9)
    numbers = summarise(*landmark_errors(ee, ee, points, DETECTOR))
    assert numbers["isocentre_mm_p95"] == 0.0 and numbers["within_1mm"] == 1.0


def test_the_exact_ik_gives_no_landmark_error_on_poses_from_elsewhere(robots):
    """Poses of seeded configurations with 1e-9 of noise on every component (exported numbers): the exact IK's
    answers image every landmark where the pose does, within 1e-6 mm."""
    robot = robots[9]
    q = robot.sample_uniform(np.random.default_rng(4), 300)
    poses = robot.fk(q).as_components() + np.random.default_rng(5).normal(0, 1e-9, (300, 6))
    solved = AnalyticSolver(robot, ik_rule(configured()), None, solver_settings()).solve(poses)
    assert solved.converged.all()
    from scipy.spatial.transform import Rotation

    rotation = Rotation.from_euler(
        "ZYX", poses[:, 3:][:, ::-1], degrees=True
    ).as_matrix()  # zyx, independently
    true = placements(poses[:, :3], rotation)
    at_detector, at_iso = landmark_errors(
        true, configuration_placements(robot, solved.q), landmarks(poses[:, :3], 100.0), DETECTOR
    )
    assert at_iso.max() < 1e-6 and at_detector.max() < 1e-6


def test_the_clinical_claim_row_reports_the_best_family_and_the_exact_ik():
    import pandas as pd

    from carmkin.reporting.claims import UNTESTABLE, Evidence, clinical_rows

    def numbers(median: float, within: float) -> dict:
        return {"isocentre_mm_median": median, "isocentre_mm_p95": 2 * median, "within_1mm": within}

    summary = {
        "ik": {"gbm": numbers(3.2, 0.1), "mlp": numbers(1.5, 0.4), "exact_ik": numbers(0.0, 1.0)},
        "fk": {"gbm": numbers(0.8, 0.7), "mlp": numbers(2.0, 0.2)},
    }
    assert clinical_rows(Evidence(pd.DataFrame())) == []
    (row,) = clinical_rows(Evidence(pd.DataFrame(), assess={5: {"ik": {}}, 9: summary}))
    assert row.verdict == UNTESTABLE and row.where == "abstract"
    assert "9-DoF IK: the best family (mlp) images the worst landmark 1.5 mm" in row.carmkin
    assert "40.0% of test poses within 1 mm), the exact IK 0 mm (p95)" in row.carmkin
    assert row.carmkin.endswith("FK as a pose prior: gbm 0.8 mm")
