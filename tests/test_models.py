"""Model families fit and predict; the informed Ridge is exact for FK translations."""

from __future__ import annotations

import pickle

import numpy as np
import pandas as pd
import pytest

from carmkin.choices import POSE_COMPONENTS
from carmkin.errors import UnknownChoiceError
from carmkin.learning.encoding import Task
from carmkin.learning.mlp import TorchMLPRegressor
from carmkin.learning.models import KinematicsModel, fit_estimator, make_estimator, predict
from carmkin.settings import Encoding

HYPER = {
    "ridge": {"alpha": 1e-6},
    "ridge_kin": {"alpha": 1e-12, "degree": 3},
    "knn": {"n_neighbors": 5, "p": 2},
    "rf": {"n_estimators": 20, "max_features": 1.0, "min_samples_leaf": 1, "n_jobs": 1},
    "gbm": {"learning_rate": 0.1, "max_iter": 100, "max_leaf_nodes": 31, "l2_regularization": 0.0},
    "mlp": {
        "hidden": [64, 64],
        "dropout": [0.0],
        "lr": 3e-3,
        "batch_size": 64,
        "max_epochs": 40,
        "patience": 10,
        "lr_patience": 5,
        "lr_factor": 0.9,
    },
}
HYPER["mlp_pca"] = {**HYPER["mlp"], "pca_variance": 0.999}


@pytest.fixture(scope="module")
def fk_data(robots):
    robot = robots[9]
    q = robot.sample_uniform(np.random.default_rng(0), 3000)
    joints = pd.DataFrame(robot.from_si(q), columns=list(robot.codes))
    pose = pd.DataFrame(robot.fk(q).as_components(), columns=list(POSE_COMPONENTS))
    return Task(robot, "fk", Encoding()), joints, pose


@pytest.mark.parametrize("family", sorted(HYPER))
def test_every_family_learns_fk_translation_better_than_the_mean(fk_data, family):
    task, joints, pose = fk_data
    x = task.features(joints)
    y = task.targets(task.components[0], pose)
    estimator = make_estimator(family, HYPER[family], y.shape[1], seed=0)
    fit_estimator(estimator, x[:2500], y[:2500])
    error = predict(estimator, x[2500:]) - y[2500:]
    assert np.mean(error**2) < 0.2 * np.var(y[2500:]), family


def test_informed_ridge_is_exact_for_fk(fk_data):
    """FK translation and the matrix-encoded rotation are degree-3 polynomials of the sin/cos features."""
    task, joints, pose = fk_data
    x = task.features(joints)
    for component in task.components:
        y = task.targets(component, pose)
        estimator = make_estimator("ridge_kin", HYPER["ridge_kin"], y.shape[1], seed=0)
        fit_estimator(estimator, x[:2500], y[:2500])
        decoded = task.decode(component, predict(estimator, x[2500:]))
        error = np.abs(task.error(component, decoded, pose[component.name].to_numpy()[2500:]))
        assert error.max() < 1e-3, (component.name, error.max())  # mm or deg


def test_mlp_early_stops_and_pickles_for_cpu(fk_data):
    task, joints, pose = fk_data
    x, y = task.features(joints), task.targets(task.components[0], pose)
    mlp = TorchMLPRegressor(
        hidden=(16,), dropout=(0.0,), lr=1e-2, batch_size=256, max_epochs=200, patience=3, lr_patience=2
    )
    mlp.fit(x[:2000], y[:2000, 0], x[2000:2500], y[2000:2500, 0])
    assert mlp.epochs_ < 200  # stopped early
    again = pickle.loads(pickle.dumps(mlp))
    assert np.allclose(again.predict(x[2500:]), mlp.predict(x[2500:]))


def test_kinematics_model_predicts_named_columns_and_pickles(fk_data):
    task, joints, pose = fk_data
    x = task.features(joints)
    estimators = {}
    for component in task.components:
        y = task.targets(component, pose)
        estimators[component.name] = make_estimator("ridge_kin", HYPER["ridge_kin"], y.shape[1], 0)
        fit_estimator(estimators[component.name], x, y)
    model = KinematicsModel(9, "fk", Encoding(), "ridge_kin", estimators, {})
    restored = pickle.loads(pickle.dumps(model))
    out = restored.predict(joints.head(7))
    assert list(out.columns) == list(POSE_COMPONENTS) and len(out) == 7
    assert np.allclose(out[["tx", "ty", "tz"]], pose.head(7)[["tx", "ty", "tz"]], atol=1e-5)


def test_unknown_family_lists_the_choices():
    with pytest.raises(UnknownChoiceError, match="ridge, knn, rf, gbm, mlp, mlp_pca, ridge_kin"):
        make_estimator("svm", {}, 1, 0)
