"""Model families fit and predict; the informed Ridge is exact for FK translations."""

from __future__ import annotations

import dataclasses
import json
import math
import pickle

import numpy as np
import pandas as pd
import pytest
import torch

from carmkin.choices import POSE_COMPONENTS
from carmkin.config import compose
from carmkin.errors import ConfigError
from carmkin.learning.encoding import Task
from carmkin.learning.families import check_family, make_estimator
from carmkin.learning.mlp import TorchMLPRegressor, fit_ensemble
from carmkin.learning.models import KinematicsModel, fit_estimator, predict
from carmkin.learning.settings import Encoding
from carmkin.settings import Params
from tests.conftest import declared_families

ENCODING = Encoding("sincos", "matrix")

HYPER = {
    "ridge": {"alpha": 1e-6},
    "ridge_kin": {"alpha": 1e-12, "degree": 3},
    "knn": {"n_neighbors": 5, "p": 2},
    "rf": {
        "n_estimators": 20,
        "max_features": 1.0,
        "min_samples_leaf": 1,
        "n_jobs": 1,
        "max_leaf_nodes": None,
        "max_samples": None,
    },
    "gbm": {
        "booster": "hist",
        "learning_rate": 0.1,
        "max_iter": 100,
        "max_leaf_nodes": 31,
        "l2_regularization": 0.0,
    },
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
    return Task(robot, "fk", ENCODING), joints, pose


@pytest.mark.parametrize("family", sorted(HYPER))
def test_every_family_learns_fk_translation_better_than_the_mean(fk_data, family):
    task, joints, pose = fk_data
    x = task.features(joints)
    y = task.targets(task.components[0], pose)
    estimator = make_estimator(declared_families()[family], HYPER[family], y.shape[1], seed=0)
    fit_estimator(estimator, x[:2500], y[:2500])
    error = predict(estimator, x[2500:]) - y[2500:]
    assert np.mean(error**2) < 0.2 * np.var(y[2500:]), family


def test_informed_ridge_is_exact_for_fk(fk_data):
    """FK translation and the matrix-encoded rotation are degree-3 polynomials of the sin/cos features."""
    task, joints, pose = fk_data
    x = task.features(joints)
    for component in task.components:
        y = task.targets(component, pose)
        estimator = make_estimator(declared_families()["ridge_kin"], HYPER["ridge_kin"], y.shape[1], seed=0)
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
        estimators[component.name] = make_estimator(
            declared_families()["ridge_kin"], HYPER["ridge_kin"], y.shape[1], 0
        )
        fit_estimator(estimators[component.name], x, y)
    model = KinematicsModel(9, "fk", ENCODING, "ridge_kin", estimators, {})
    restored = pickle.loads(pickle.dumps(model))
    out = restored.predict(joints.head(7))
    assert list(out.columns) == list(POSE_COMPONENTS) and len(out) == 7
    assert np.allclose(out[["tx", "ty", "tz"]], pose.head(7)[["tx", "ty", "tz"]], atol=1e-5)


def test_an_ensemble_member_trains_as_the_same_network_alone(fk_data):
    """Vectorised training is the networks' own training side by side: each member (own seed, learning
    rate, patience) ends with the weights, epochs, stopping epoch and learning rate it has alone, one
    of them stopping early while the others go on."""
    task, joints, pose = fk_data
    x = task.features(joints)
    y = np.column_stack([task.targets(c, pose)[:, 0] for c in task.components[:3]])
    x_fit, x_val = x[:600], x[600:800]
    settings = [
        dict(seed=1, lr=1e-3, patience=30),
        dict(seed=2, lr=3e-3, patience=1, lr_patience=0, lr_factor=0.5),  # stops first, lr halved
        dict(seed=3, lr=1e-3, patience=30),
    ]
    shared = dict(hidden=(32, 16), dropout=(0.3, 0.2), batch_size=32, max_epochs=6)
    members = [TorchMLPRegressor(**shared, **s) for s in settings]
    fit_ensemble(members, x_fit, [y[:600, k] for k in range(3)], x_val, [y[600:800, k] for k in range(3)])
    assert members[1].epochs_ < members[0].epochs_ == 6  # one member stopped, the others went on
    for k, s in enumerate(settings):
        alone = TorchMLPRegressor(**shared, **s).fit(x_fit, y[:600, k], x_val, y[600:800, k])
        assert (alone.epochs_, alone.best_epoch_) == (members[k].epochs_, members[k].best_epoch_)
        assert alone.final_lr_ == pytest.approx(members[k].final_lr_)
        assert np.allclose(alone.predict(x[800:]), members[k].predict(x[800:]), rtol=0, atol=1e-5)
    with pytest.raises(ValueError, match="must agree on"):
        fit_ensemble(
            [TorchMLPRegressor(hidden=(8,)), TorchMLPRegressor(hidden=(16,))],
            x_fit,
            [y[:600, 0]] * 2,
            x_val,
            [y[600:800, 0]] * 2,
        )


def test_networks_with_and_without_pca_train_in_one_ensemble_as_alone(fk_data):
    """Members whose PCAs differ (here: none, and one keeping every component) each read their own inputs and
    end as when trained alone; PCAs keeping different widths cannot share an ensemble."""
    task, joints, pose = fk_data
    x, y = task.features(joints), task.targets(task.components[0], pose)[:, 0]
    shared = dict(hidden=(16,), dropout=(0.2,), batch_size=32, max_epochs=3, seed=4)
    members = [TorchMLPRegressor(**shared), TorchMLPRegressor(**shared, pca_variance=0.9999999)]
    fit_ensemble(members, x[:600], [y[:600]] * 2, x[600:800], [y[600:800]] * 2)
    assert members[1].pca_.n_components_ == x.shape[1] and members[0].pca_ is None
    for member in members:
        alone = TorchMLPRegressor(**shared, pca_variance=member.pca_variance).fit(
            x[:600], y[:600], x[600:800], y[600:800]
        )
        assert np.allclose(alone.predict(x[800:]), member.predict(x[800:]), rtol=0, atol=1e-5)
    narrow = [TorchMLPRegressor(**shared), TorchMLPRegressor(**shared, pca_variance=0.5)]
    with pytest.raises(ValueError, match="one width"):
        fit_ensemble(narrow, x[:600], [y[:600]] * 2, x[600:800], [y[600:800]] * 2)


def test_the_written_out_backpropagation_is_autograds_gradient():
    """The trainer's gradient (:func:`_gradient`, dropout masks included) is what torch's autograd computes
    for the same forward pass and loss: each member's mean squared error, summed."""
    from carmkin.learning.mlp import _forward, _gradient, _Members

    rng = torch.Generator().manual_seed(0)
    k, batch, sizes = 3, 32, [7, 16, 8, 5]
    weights = [torch.randn(k, a, b, generator=rng) for a, b in zip(sizes[:-1], sizes[1:])]
    members = _Members(weights, [torch.randn(k, b, generator=rng) for b in sizes[1:]])
    x = torch.randn(k, batch, sizes[0], generator=rng)
    target = torch.randn(k, batch, sizes[-1], generator=rng)
    masks = [(torch.rand(k, batch, 16, generator=rng) >= 0.3) / 0.7, None]
    written = _gradient(members, x, _forward(members, x, masks), masks, target)
    members.flat.requires_grad_()
    loss = ((_forward(members, x, masks)[-1] - target) ** 2).mean(dim=(1, 2)).sum()
    (autograd,) = torch.autograd.grad(loss, members.flat)
    assert torch.allclose(written, autograd, rtol=1e-5, atol=1e-6)


def test_the_trainer_is_torchs_adam_on_the_same_batches(fk_data):
    """Without dropout, a network trained by :func:`fit_ensemble` ends as the same network trained by
    torch.optim.Adam with autograd on the same mini-batches (the member's seeded order), keeping the
    weights of its best validation epoch."""
    task, joints, pose = fk_data
    x, y = task.features(joints), task.targets(task.components[2], pose)[:, 0]
    x_fit, y_fit, x_val, y_val = x[:640], y[:640], x[640:800], y[640:800]
    shared = dict(hidden=(32, 16), dropout=(0.0,), lr=3e-3, batch_size=32, max_epochs=4, seed=5)
    ours = TorchMLPRegressor(**shared, patience=100, lr_patience=100).fit(x_fit, y_fit, x_val, y_val)

    net = ours.network(x.shape[1], 1)  # the same seeded initialisation
    mean, std = y_fit.mean(), y_fit.std() + 1e-12
    xt = torch.as_tensor(ours.scaler_.transform(x_fit), dtype=torch.float32)
    xv = torch.as_tensor(ours.scaler_.transform(x_val), dtype=torch.float32)
    yt = torch.as_tensor((y_fit - mean) / std, dtype=torch.float32).unsqueeze(1)
    yv = torch.as_tensor((y_val - mean) / std, dtype=torch.float32).unsqueeze(1)
    adam, order = torch.optim.Adam(net.parameters(), lr=3e-3), torch.Generator().manual_seed(5)
    best, best_state, best_epoch = np.inf, None, 0
    for epoch in range(4):
        for rows in torch.randperm(len(xt), generator=order).split(32):
            adam.zero_grad()
            torch.nn.functional.mse_loss(net(xt[rows]), yt[rows]).backward()
            adam.step()
        with torch.no_grad():
            loss = float(torch.nn.functional.mse_loss(net(xv), yv))
        if loss < best - 1e-12:
            best, best_epoch = loss, epoch + 1
            best_state = {name: t.clone() for name, t in net.state_dict().items()}
    net.load_state_dict(best_state)
    with torch.no_grad():
        reference = net(torch.as_tensor(ours.scaler_.transform(x[800:]), dtype=torch.float32)).numpy()[:, 0]
    assert ours.best_epoch_ == best_epoch and ours.best_val_loss_ == pytest.approx(best, rel=1e-4)
    assert np.allclose(ours.predict(x[800:]), reference * std + mean, rtol=0, atol=1e-4 * std)


def test_a_network_refit_on_a_worker_process_is_the_same_model(fk_data):
    """The train stage's worker processes (``train.network_workers``) refit networks into exactly the models
    the stage's own process fits (the same seeds and torch threads); two multi-output families of one
    architecture, refit together as one ensemble, end as each refit alone."""
    from carmkin.learning.models import ComponentRecord
    from carmkin.learning.refit import RefitJob, Refits, Rows, trained_together
    from carmkin.learning.settings import TrainSettings

    task, joints, pose = fk_data
    x, convention = task.features(joints), task.robot.pose_convention
    paper = declared_families("paper")
    group = [paper["mlp_multi"], paper["mlp_pca_multi"]]
    values = {"mlp_multi": {}, "mlp_pca_multi": {"pca_variance": 0.9999999}}
    chosen = {
        f.name: {c.name: {**HYPER["mlp"], "max_epochs": 3, **values[f.name]} for c in task.components}
        for f in group
    }
    assert trained_together([paper["mlp"], *group], chosen | {"mlp": chosen["mlp_multi"]}) == [
        [paper["mlp"]],
        group,
    ]
    records = {
        name: {c: ComponentRecord(hp, {}, None, 0, 0, 0, "test", 2000) for c, hp in per.items()}
        for name, per in chosen.items()
    }
    rows = Rows(x[:2000], pose[:2000], x[2000:2500], pose[2000:2500])

    def job(families):
        return RefitJob(9, "fk", ENCODING, convention, tuple(families), records, rows, 7)

    def train(workers: int) -> TrainSettings:
        return TrainSettings(("fk",), 0, ENCODING, 3, 100, 1, 1, workers, convention)

    with Refits(train(1)) as refits:
        remote = {name: future.result(timeout=300) for name, future in refits.submit(job(group)).items()}
    with Refits(train(0)) as refits:
        here = {name: future.result() for name, future in refits.submit(job(group)).items()}
        alone = {f.name: refits.submit(job([f]))[f.name].result() for f in group}
    for f in group:
        assert list(remote[f.name].estimators) == [c.name for c in task.components]
        for name, estimator in here[f.name].estimators.items():
            fit, remote_fit = here[f.name].details[name].fit, remote[f.name].details[name].fit
            assert remote_fit.epochs == fit.epochs == 3 and fit.ensemble == 2
            remote_estimator = remote[f.name].estimators[name]
            assert np.array_equal(remote_estimator.predict(x[2500:]), estimator.predict(x[2500:]))
            assert np.allclose(
                alone[f.name].estimators[name].predict(x[2500:]), estimator.predict(x[2500:]), atol=1e-5
            )


def test_the_mlp_benchmark_reports_steps_and_epochs(capsys):
    from carmkin.bench.mlp import main

    main(["--members", "3", "--steps", "4", "--hidden", "8", "--dropout", "0.1"])
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r.get("members") for r in rows[:2]] == [1, 3]  # timings are the benchmark's to report, not tested
    assert all(math.isfinite(r["step_ms"]) for r in rows[:2])
    assert math.isfinite(rows[1]["speedup_vs_one_by_one"])
    epochs = {r["dof"]: r for r in rows[2:]}
    paper = Params(compose(["profile=paper"]))
    assert sorted(epochs) == [5, 6, 7, 8, 9]
    for dof, row in epochs.items():  # an epoch: the paper profile's training rows in batches of --batch
        training_rows = 0.7 * paper.integer(f"generate.n_free.dof{dof}")
        assert row["steps_per_epoch"] == math.ceil(training_rows / row["batch"])
        # one by one, an IK epoch trains one network per joint, an FK epoch one per pose component
        assert row["ik_epoch_s_one_by_one"] == pytest.approx(row["fk_epoch_s_one_by_one"] * dof / 6)


def test_gbm_exact_booster_is_scikit_learns_gradient_boosting(fk_data):
    """``booster: exact`` is the paper's exact-split GradientBoostingRegressor (scaled inputs do not change
    its splits); an unknown booster is refused naming the choices."""
    from sklearn.ensemble import GradientBoostingRegressor

    task, joints, pose = fk_data
    x, y = task.features(joints), task.targets(task.components[2], pose)
    hp = {"booster": "exact", "learning_rate": 0.2, "n_estimators": 30, "max_depth": 4}
    estimator = make_estimator(declared_families()["gbm"], hp, 1, seed=0)
    fit_estimator(estimator, x[:2000], y[:2000])
    reference = GradientBoostingRegressor(learning_rate=0.2, n_estimators=30, max_depth=4, random_state=0)
    reference.fit(x[:2000], y[:2000, 0])
    assert np.allclose(predict(estimator, x[2000:])[:, 0], reference.predict(x[2000:]), atol=1e-9)
    broken = dataclasses.replace(declared_families()["gbm"], fixed={"booster": "xgb"})
    with pytest.raises(ConfigError, match="hist, exact"):
        check_family(broken)


def test_the_budget_benchmark_prices_every_family_and_direction(capsys):
    from carmkin.bench.budget import main

    main(["--dofs", "5", "--trees", "1", "--gbm-trees", "10", "--rf-trees", "10", "--mlp-steps", "3"])
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert {(r["direction"], r["family"]) for r in rows} == {
        (d, f) for d in ("fk", "ik") for f in ("gbm_exact", "gbm_hist", "rf", "mlp (ensemble)")
    }
    for r in rows:  # the refit's price: its units (trees, epochs) at the measured price of one, per component
        components = 6 if r["direction"] == "fk" else 5
        per_model = 1 if r["family"] == "mlp (ensemble)" else components  # an ensemble epoch trains them all
        assert r["train_rows"] == 5046 and r["units"] in (10, 300)
        assert r["refit_min"] == pytest.approx(per_model * r["units"] * r["s_per_unit"] / 60)


#: LightGBM's bins per feature as the paper protocol's boosting family fixes them (conf/model/paper_gbm.yaml).
MAX_BIN = declared_families("paper")["gbm"].fixed["max_bin"]
STAGED_HYPER = {
    "rf": {**HYPER["rf"], "max_samples": 0.5, "max_leaf_nodes": 64},
    "gbm exact": {"booster": "exact", "learning_rate": 0.2, "max_depth": 3},
    "gbm lightgbm": {
        "booster": "lightgbm",
        "learning_rate": 0.2,
        "max_depth": 3,
        "n_jobs": 2,
        "max_bin": MAX_BIN,
    },
}


@pytest.mark.parametrize("case", sorted(STAGED_HYPER))
def test_the_first_k_trees_predict_as_a_model_fitted_with_k(fk_data, case):
    """What staged tuning relies on: a model's first k trees are the k-tree model of the same seed."""
    from carmkin.learning.models import staged_predictions

    task, joints, pose = fk_data
    x = task.features(joints)
    y = task.targets(task.components[2], pose)
    family = case.split()[0]
    big = make_estimator(declared_families()[family], {**STAGED_HYPER[case], "n_estimators": 30}, 1, seed=3)
    fit_estimator(big, x[:2000], y[:2000])
    staged = staged_predictions(big, x[2000:], [10, 30])
    small = make_estimator(declared_families()[family], {**STAGED_HYPER[case], "n_estimators": 10}, 1, seed=3)
    fit_estimator(small, x[:2000], y[:2000])
    assert np.allclose(staged[10], predict(small, x[2000:]), rtol=0, atol=1e-12)
    assert np.allclose(staged[30], predict(big, x[2000:]), rtol=0, atol=1e-12)
    assert not np.allclose(staged[10], staged[30])


def test_lightgbm_grows_the_same_trees_on_one_thread_as_on_two(fk_data):
    """conf/model/paper_gbm.yaml runs LightGBM on one thread for speed: the model must not depend on it."""
    task, joints, pose = fk_data
    x = task.features(joints)
    y = task.targets(task.components[2], pose)
    hyper = {**STAGED_HYPER["gbm lightgbm"], "max_depth": 5, "n_estimators": 50}
    predictions = []
    for n_jobs in (1, 2):
        model = make_estimator(declared_families()["gbm"], {**hyper, "n_jobs": n_jobs}, 1, seed=3)
        fit_estimator(model, x[:2000], y[:2000])
        predictions.append(predict(model, x[2000:]))
    assert np.array_equal(predictions[0], predictions[1])


def test_a_staged_study_scores_every_tree_count_as_separate_cross_validations(fk_data):
    from carmkin.learning.tuning import cv_mse, staged_cv_mse

    task, joints, pose = fk_data
    x = task.features(joints)[:1500]
    y = task.targets(task.components[0], pose)[:1500]
    hp = STAGED_HYPER["gbm lightgbm"]
    gbm = declared_families()["gbm"]
    staged = staged_cv_mse(gbm, hp, "n_estimators", [5, 20], x, y, folds=3, seed=1)
    for k in (5, 20):
        assert staged[k] == pytest.approx(cv_mse(gbm, {**hp, "n_estimators": k}, x, y, 3, 1), rel=1e-12)
    assert staged[20] < staged[5]


def test_lightgbm_impurity_importance_is_its_normalised_gain(fk_data):
    from carmkin.learning.importance import impurity_importance

    task, joints, pose = fk_data
    x = task.features(joints)
    y = task.targets(task.components[0], pose)
    estimator = make_estimator(
        declared_families()["gbm"], {**STAGED_HYPER["gbm lightgbm"], "n_estimators": 20}, 1, seed=0
    )
    fit_estimator(estimator, x, y)
    importance = impurity_importance(estimator)
    gain = estimator[-1].booster_.feature_importance(importance_type="gain")
    assert importance.sum() == pytest.approx(1.0) and np.allclose(importance, gain / gain.sum())


def test_a_multi_output_family_trains_one_network_that_every_component_reads(fk_data):
    """``outputs: multi`` (the paper's MIMO reading): one network on every component's targets side by side;
    each component's estimator is its columns of that one network, which the bundle predicts once and
    pickles once."""
    from carmkin.learning.models import OutputSlice
    from carmkin.learning.refit import Rows, refit

    task, joints, pose = fk_data
    family = declared_families("paper")["mlp_small_multi"]
    assert family.outputs == "multi" and not family.epoch_cap
    hp = {**dict(family.paper[0].values), **dict(family.paper[1].values), "max_epochs": 5}
    chosen = {c.name: dict(hp) for c in task.components}
    x = task.features(joints)
    fitted = refit(task, family, chosen, Rows(x[:2000], pose[:2000], x[2000:2500], pose[2000:2500]), seed=0)
    slices = [estimator for estimator, _ in fitted.values()]
    assert all(isinstance(s, OutputSlice) and s.estimator is slices[0].estimator for s in slices)
    widths = [task.targets(c, pose[:5]).shape[1] for c in task.components]
    assert [s.stop - s.start for s in slices] == widths and slices[-1].stop == sum(widths)
    assert sum(fit.fit_s for _, fit in fitted.values()) > 0 and {f.epochs for _, f in fitted.values()} == {5}
    model = KinematicsModel(9, "fk", ENCODING, family.name, {n: e for n, (e, _) in fitted.items()}, {})
    network = predict(slices[0].estimator, x[2500:])
    out = model.predict_features(x[2500:], joints.index[2500:])
    for c, s in zip(task.components, slices):
        assert np.array_equal(out[c.name].to_numpy(), task.decode(c, network[:, s.start : s.stop]))
    restored = pickle.loads(pickle.dumps(model))
    assert restored.estimators["tx"].estimator is restored.estimators["rz"].estimator


@pytest.mark.parametrize("family", ["gbm lightgbm", "rf"])
def test_a_refit_gives_the_same_models_however_many_components_fit_at_once(fk_data, family):
    """train.fit_threads schedules a refit's components only: the same predictions serially, two at once."""
    from carmkin.learning.refit import Rows, refit

    task, joints, pose = fk_data
    x = task.features(joints)
    chosen = {c.name: {**STAGED_HYPER[family], "n_estimators": 20} for c in task.components}
    settings = declared_families()[family.split()[0]]
    rows = Rows(x[:2000], pose[:2000], x[2000:], pose[2000:])
    refits = [refit(task, settings, chosen, rows, 3, n) for n in (1, 2)]
    for name in chosen:
        assert np.array_equal(predict(refits[0][name][0], x[2000:]), predict(refits[1][name][0], x[2000:]))


@pytest.mark.parametrize("family", ["knn", "rf", "mlp_small", "mlp_small_multi"])
def test_a_model_predicts_the_same_however_many_estimators_predict_at_once(fk_data, family):
    """evaluate.threads schedules a model's estimators only: the same predictions, bit for bit, one at a time
    or two at once (a multi-output network, shared by every component, predicts once either way)."""
    from carmkin.learning.refit import Rows, refit

    task, joints, pose = fk_data
    settings = declared_families("paper")[family]
    if settings.network:
        hp = {**dict(settings.paper[0].values), **dict(settings.paper[1].values), "max_epochs": 2}
    else:
        hp = HYPER[family]
    chosen = {c.name: dict(hp) for c in task.components}
    x = task.features(joints)
    fitted = refit(task, settings, chosen, Rows(x[:2000], pose[:2000], x[2000:2500], pose[2000:2500]), seed=0)
    model = KinematicsModel(9, "fk", ENCODING, family, {n: e for n, (e, _) in fitted.items()}, {})
    one, two = (model.predict_features(x[2500:], joints.index[2500:], threads) for threads in (1, 2))
    assert list(two.columns) == list(one.columns) and np.array_equal(one.to_numpy(), two.to_numpy())


def test_the_booster_comparison_gives_the_same_errors_however_many_fits_run_at_once(fk_data):
    """explain's boosters table (``train.fit_threads`` fits at once): every (seed, component, booster) cell
    the same test MAE as one fit at a time, in the same order."""
    from carmkin.learning.boosters import booster_errors

    task, joints, pose = fk_data
    chosen = {c.name: {"learning_rate": 0.2, "n_estimators": 15, "max_depth": 3} for c in task.components}
    boosters = {
        "exact": {"booster": "exact"},
        "lightgbm": {"booster": "lightgbm", "n_jobs": 1, "max_bin": MAX_BIN},
    }
    frames_of = lambda seed: ((joints[:1500], pose[:1500]), (joints[1500:], pose[1500:]))  # noqa: E731
    family = declared_families()["gbm"]
    one, two = (booster_errors(task, family, chosen, boosters, frames_of, [0, 1], n) for n in (1, 2))
    assert len(one) == 2 * 2 * len(task.components)
    columns = ["direction", "component", "booster", "seed", "test_mae"]
    pd.testing.assert_frame_equal(one[columns], two[columns])
