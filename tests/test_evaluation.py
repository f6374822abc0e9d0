"""Metrics: known values, task-space errors, and the completeness check of results.csv."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from carmkin.choices import POSE_COMPONENTS
from carmkin.errors import InputDataError
from carmkin.learning.metrics import error_metrics, geodesic_deg, task_space
from carmkin.stages.results import check_results_complete


def test_error_metrics_known_values():
    metrics = error_metrics(np.array([1.0, -1.0, 2.0, -2.0]), np.array([0.0, 2.0, 4.0, 6.0]))
    assert metrics == pytest.approx({"mae": 1.5, "mse": 2.5, "rmse": np.sqrt(2.5), "r2": 1 - 2.5 / 5.0})


def test_geodesic_of_known_rotations():
    a = Rotation.from_euler("z", [[0], [30], [170]], degrees=True).as_matrix()
    b = Rotation.from_euler("z", [[0], [0], [-170]], degrees=True).as_matrix()
    assert geodesic_deg(a, b) == pytest.approx([0.0, 30.0, 20.0])


def test_task_space_errors(robots):
    robot = robots[9]
    q = robot.sample_uniform(np.random.default_rng(1), 50)
    joints = pd.DataFrame(robot.from_si(q), columns=list(robot.codes))
    pose = pd.DataFrame(robot.fk(q).as_components(), columns=list(POSE_COMPONENTS))
    exact = task_space(robot, joints, pose)
    assert exact["task_position"]["max_mm"] < 1e-6 and exact["task_rotation"]["max_deg"] < 1e-5
    assert exact["task"] == {"within_1mm_1deg": 1.0, "within_limits": 1.0}
    moved = joints.copy()
    moved["CV"] += 0.002  # 2 mm along the C-arm column, the pose moves by 2 mm
    moved.loc[0, "CV"] = 5.0  # far outside its range: clipped for FK, counted as outside the limits
    shifted = task_space(robot, moved, pose)
    assert shifted["task_position"]["median_mm"] == pytest.approx(2.0, abs=1e-6)
    assert shifted["task"]["within_limits"] == pytest.approx(49 / 50)
    assert shifted["task"]["within_1mm_1deg"] == 0.0


def test_results_completeness_check():
    rows = [
        {
            "profile": "smoke",
            "dof": 5,
            "direction": "fk",
            "family": f,
            "component": c,
            "split": "test",
            "metric": "mae",
            "value": 1.0,
        }
        for f in ("ridge", "knn")
        for c in ("tx", "ty")
    ]
    complete = pd.DataFrame(rows)
    check_results_complete(complete)
    with pytest.raises(InputDataError, match="knn lacks"):
        check_results_complete(complete.iloc[:-1])
    broken = complete.copy()
    broken.loc[2, "value"] = np.nan
    with pytest.raises(InputDataError, match="non-finite"):
        check_results_complete(broken)
