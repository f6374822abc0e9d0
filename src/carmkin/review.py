"""The reviewer's stages, beyond the paper: noise robustness, domain-level validation,
interpretability, an independent revalidation with python-fcl, and the IK baseline.

Each writes a tidy table (``RESULT_COLUMNS``; the ``results`` stage gathers the ones that
concern every family into ``reports/results.csv``), a DVC metrics file where it has
headline numbers, and figures under ``reports/figures``; every stage is an MLflow run.

Metric names added to ``reports/results.csv``:

- robustness (split ``test``): ``<metric>_noise<sigma>`` is the mean over the repeats with
  Gaussian noise of std ``sigma`` (in training standard deviations) added to every encoded
  test feature, ``<metric>_noise<sigma>_std`` its spread; ``<metric>_noise0`` is the same
  subsample without noise;
- domain: splits ``domain_val`` (held-in clusters) and ``domain_test`` (withheld clusters)
  of a refit on the domain split's training clusters with the tuned hyperparameters;
- revalidate (IK, split ``test``, component ``revalidate``): shares ``within_limits``,
  ``collision_free`` (python-fcl), ``fk_consistent`` (FK in numpy within 1 mm and 1 deg),
  ``valid`` (all three), and ``position_median_mm`` / ``rotation_median_deg``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd

from carmkin import dataset, plots
from carmkin.collision import CollisionChecker
from carmkin.config import get
from carmkin.encoding import rotation_matrices
from carmkin.errors import ConfigError, InputDataError
from carmkin.evaluation import evaluate_split, geodesic_deg, tidy
from carmkin.fcl_engine import FclCarmTable
from carmkin.files import write_csv, write_json
from carmkin.ik import NumericIk, SolverSettings
from carmkin.layout import check_dof_selected, learning_data, load_model, metrics_path, results_path, subsample
from carmkin.models import KinematicsModel, fit_estimator, make_estimator, predict
from carmkin.robot import POSE_COMPONENTS, CarmTable
from carmkin.tracking import stage_run

TABLES = ("robustness", "domain", "revalidate")  # per-family tables gathered into reports/results.csv


def table_path(stage: str, dof: int) -> Path:
    return Path("reports") / stage / f"dof{dof}.csv"


def figure(stage: str, dof: int, name: str) -> Path:
    """``reports/figures/<stage>/dof<N>/<name>.png``: one output folder per stage and DoF."""
    return Path("reports/figures") / stage / f"dof{dof}" / f"{name}.png"


def noise_metric(metric: str, sigma: float) -> str:
    return f"{metric}_noise{sigma:g}"


def _families(params: dict) -> list[str]:
    return list(get(params, "model"))  # type: ignore[arg-type]


def _seed(params: dict, key: str) -> int:
    return int(get(params, key))  # type: ignore[arg-type]


def _predict_features(model: KinematicsModel, x: np.ndarray, index: pd.Index) -> pd.DataFrame:
    """Decoded predictions (file units) from already encoded features."""
    task = model.task
    return pd.DataFrame({c.name: task.decode(c, predict(model.estimators[c.name], x)) for c in task.components},
                        index=index)


def _log_table(table: pd.DataFrame, prefix: str = "") -> None:
    mlflow.log_metrics({f"{prefix}{r.direction}.{r.family}.{r.split}.{r.component}.{r.metric}": float(r.value)
                        for r in table.itertuples() if np.isfinite(r.value)})


def run_robustness(params: dict, dof: int) -> pd.DataFrame:
    """Stage ``robustness``: metrics of every model with Gaussian noise on the standardized test features."""
    check_dof_selected(params, dof)
    cfg, profile = get(params, "robustness"), str(get(params, "profile.name"))
    sigmas, repeats, seed = [0.0, *map(float, cfg["sigmas"])], int(cfg["repeats"]), int(cfg["seed"])
    samples, index = learning_data(dof)
    tables, curves = [], []
    with stage_run(params, "robustness", dof):
        for d, direction in enumerate(get(params, "train.directions")):  # type: ignore[arg-type]
            train_in, _ = dataset.learning_frames(samples, index, direction, "train")
            test_in, test_out = subsample(dataset.learning_frames(samples, index, direction, "test"),
                                          int(cfg["max_rows"]), seed)
            for family in _families(params):
                model = load_model(dof, direction, family)
                task = model.task
                spread = task.features(train_in).std(axis=0)
                x = task.features(test_in)
                rows: dict[str, dict[str, float]] = {}
                for s, sigma in enumerate(sigmas):
                    draws = []
                    for r in range(repeats if sigma > 0 else 1):
                        noise = np.random.default_rng([seed, dof, d, s, r]).standard_normal(x.shape)
                        predicted = _predict_features(model, x + sigma * spread * noise, test_in.index)
                        draws.append(evaluate_split(task, lambda _, p=predicted: p, test_in, test_out))
                    for component in draws[0]:
                        for metric in draws[0][component]:
                            values = np.array([draw[component][metric] for draw in draws])
                            cell = rows.setdefault(component, {})
                            cell[noise_metric(metric, sigma)] = float(values.mean())
                            cell[noise_metric(metric, sigma) + "_std"] = float(values.std(ddof=1)) \
                                if len(values) > 1 else 0.0
                    curves += [{"direction": direction, "family": family, "component": c, "sigma": sigma,
                                **{m: rows[c][noise_metric(m, sigma)] for m in ("mae", "rmse", "r2")},
                                **{f"{m}_std": rows[c][noise_metric(m, sigma) + "_std"] for m in ("mae", "rmse", "r2")}}
                               for c in [*task.output_columns, "overall"]]
                tables.append(tidy({"test": rows}, profile=profile, dof=dof, direction=direction, family=family))
        table = pd.concat(tables, ignore_index=True)
        write_csv(table_path("robustness", dof), table)
        curve = pd.DataFrame(curves)
        overall = curve[curve["component"] == "overall"]
        wide = overall.pivot_table(index="sigma", columns=["direction", "family"], values="mae")
        wide.columns = [f"{d}_{f}" for d, f in wide.columns]
        write_csv(Path("reports/plots/robustness") / f"dof{dof}.csv", wide.reset_index())
        for direction, part in curve.groupby("direction"):
            path = plots.noise_curves(part, f"{dof}-DoF {direction.upper()}: test metrics against feature noise",
                                      figure("robustness", dof, direction))
            mlflow.log_artifact(str(path))
        _log_table(table[table["component"] == "overall"])
        mlflow.log_artifact(str(table_path("robustness", dof)))
    return table


def run_domain(params: dict, dof: int) -> pd.DataFrame:
    """Stage ``domain``: refit every family (tuned hyperparameters) on the domain split's training clusters;
    metrics on held-in validation rows and on the withheld workspace clusters."""
    check_dof_selected(params, dof)
    cfg, profile = get(params, "domain"), str(get(params, "profile.name"))
    seed = _seed(params, "train.seed")
    samples, index = learning_data(dof)
    tables = []
    with stage_run(params, "domain", dof):
        for direction in get(params, "train.directions"):  # type: ignore[union-attr]
            frames = {s: dataset.learning_frames(samples, index, direction, s, column="domain_split")
                      for s in ("train", "val", "test")}
            train_in, train_out = subsample(frames["train"], int(cfg["max_train_rows"]), seed)
            evaluated = {f"domain_{s}": subsample(frames[s], int(cfg["max_rows"]), seed) for s in ("val", "test")}
            for family in _families(params):
                tuned = load_model(dof, direction, family)
                task = tuned.task
                x, x_val = task.features(train_in), task.features(evaluated["domain_val"][0])
                estimators = {}
                for component in task.components:
                    y = task.targets(component, train_out)
                    estimator = make_estimator(family, tuned.details[component.name]["hyperparameters"], y.shape[1],
                                               seed)
                    fit_estimator(estimator, x, y, x_val, task.targets(component, evaluated["domain_val"][1]))
                    estimators[component.name] = estimator
                refit = KinematicsModel(dof, direction, tuned.encoding, family, estimators, {})
                metrics = {s: evaluate_split(task, refit.predict, *f) for s, f in evaluated.items()}
                tables.append(tidy(metrics, profile=profile, dof=dof, direction=direction, family=family))
        table = pd.concat(tables, ignore_index=True)
        write_csv(table_path("domain", dof), table)
        _log_table(table[table["component"] == "overall"])
        mlflow.log_artifact(str(table_path("domain", dof)))
    return table


def _feature_joints(robot: CarmTable, revolute_sincos: bool) -> list[str]:
    """The joint behind each FK feature column (a revolute joint has two columns as sin/cos)."""
    return [j.code for j in robot.joints for _ in range(2 if j.is_revolute and revolute_sincos else 1)]


def _feature_names(robot: CarmTable, revolute_sincos: bool) -> list[str]:
    return [name for j in robot.joints
            for name in ((f"sin {j.code}", f"cos {j.code}") if j.is_revolute and revolute_sincos else (j.code,))]


def impurity_importance(estimator) -> np.ndarray:
    """Normalised impurity decrease per feature of a fitted rf / gbm pipeline (mean over outputs for GBM).

    For HistGradientBoosting it is the summed split gain per feature over every tree.
    """
    final = estimator[-1]
    if hasattr(final, "feature_importances_"):
        return np.asarray(final.feature_importances_, dtype=float)
    boosters = getattr(final, "estimators_", [final])
    totals = []
    for booster in boosters:
        gain = np.zeros(booster.n_features_in_)
        for iteration in booster._predictors:
            for predictor in iteration:
                nodes = predictor.nodes[~predictor.nodes["is_leaf"].astype(bool)]
                np.add.at(gain, nodes["feature_idx"].astype(int), nodes["gain"])
        totals.append(gain / gain.sum() if gain.sum() > 0 else gain)
    return np.mean(totals, axis=0)


def run_interpret(params: dict, dof: int) -> pd.DataFrame:
    """Stage ``interpret``: FK joint importances (permutation for every family, impurity for the trees)
    per pose component, and depth-limited drawings of the first RF and GBM trees."""
    cfg = get(params, "interpret")
    if dof not in cfg["dofs"]:
        raise ConfigError("interpret.dofs", cfg["dofs"], f"a list that includes the requested DoF {dof}")
    check_dof_selected(params, dof)
    seed, repeats = _seed(params, "train.seed"), int(cfg["repeats"])
    samples, index = learning_data(dof)
    test_in, test_out = subsample(dataset.learning_frames(samples, index, "fk", "test"), int(cfg["max_rows"]), seed)
    robot = CarmTable(dof)
    records = []
    with stage_run(params, "interpret", dof):
        for family in _families(params):
            model = load_model(dof, "fk", family)
            task = model.task

            def mae(inputs: pd.DataFrame) -> dict[str, float]:
                metrics = evaluate_split(task, model.predict, inputs, test_out)
                return {c: metrics[c]["mae"] for c in task.output_columns}

            base = mae(test_in)
            rng = np.random.default_rng([seed, dof])
            for joint in robot.codes:
                increase = []
                for _ in range(repeats):
                    permuted = test_in.copy()
                    permuted[joint] = rng.permutation(permuted[joint].to_numpy())
                    after = mae(permuted)
                    increase.append([after[c] - base[c] for c in task.output_columns])
                values = np.array(increase)
                records += [{"family": family, "component": c, "joint": joint, "kind": "permutation",
                             "value": float(values[:, k].mean()), "std": float(values[:, k].std())}
                            for k, c in enumerate(task.output_columns)]
            if family in ("rf", "gbm"):
                joints = _feature_joints(robot, model.encoding.revolute == "sincos")
                for c in task.output_columns:
                    importance = pd.Series(impurity_importance(model.estimators[c]), index=joints).groupby(level=0).sum()
                    records += [{"family": family, "component": c, "joint": j, "kind": "impurity",
                                 "value": float(importance[j]), "std": 0.0} for j in robot.codes]
                component = str(cfg["tree_component"])
                pipeline = model.estimators[component]
                path = plots.draw_tree(pipeline, _feature_names(robot, model.encoding.revolute == "sincos"),
                                       int(cfg["tree_depth"]),
                                       f"{dof}-DoF FK {component}: first tree of {family} (depth <= {cfg['tree_depth']})",
                                       figure("interpret", dof, f"tree_{family}"))
                mlflow.log_artifact(str(path))
        table = pd.DataFrame.from_records(records, columns=["family", "component", "joint", "kind", "value", "std"])
        write_csv(table_path("interpret", dof), table)
        for kind, part in table.groupby("kind"):
            path = plots.importance_bars(part, f"{dof}-DoF FK: {kind} importance of each joint per pose component",
                                         figure("interpret", dof, f"importance_{kind}"))
            mlflow.log_artifact(str(path))
        mlflow.log_artifact(str(table_path("interpret", dof)))
    return table


def crosscheck(dof: int, n: int, seed: int) -> tuple[dict, pd.DataFrame]:
    """Uniform configurations checked by coal (the generator's engine) and python-fcl: agreement and disagreements."""
    robot, engine = CarmTable(dof), FclCarmTable(dof)
    q = robot.sample_uniform(np.random.default_rng([seed, dof, 1]), n)
    coal = CollisionChecker(robot).check(q)
    flags, pairs = engine.collides(q)
    differ = np.flatnonzero(flags != coal.collides)
    distance = engine.distance(q[differ]) if len(differ) else np.zeros(0)
    disagreements = pd.DataFrame({"configuration": differ, **{c: robot.from_si(q[differ])[:, i] if len(differ)
                                                              else [] for i, c in enumerate(robot.codes)},
                                  "coal_collides": coal.collides[differ], "fcl_collides": flags[differ],
                                  "coal_clearance_mm": coal.clearance_m[differ] * 1000.0,
                                  "fcl_distance_mm": distance * 1000.0, "coal_pair": coal.pair[differ],
                                  "fcl_pair": [pairs[i] for i in differ]})
    summary = {"n": n, "agreement": float(np.mean(flags == coal.collides)), "disagreements": int(len(differ)),
               "collision_rate_coal": float(coal.collides.mean()), "collision_rate_fcl": float(flags.mean())}
    return summary, disagreements


def run_revalidate(params: dict, dof: int) -> pd.DataFrame:
    """Stage ``revalidate``: every predicted IK configuration of the test split checked with python-fcl and
    numpy FK (no Pinocchio); and python-fcl cross-checked against the generator's engine."""
    check_dof_selected(params, dof)
    cfg, profile = get(params, "revalidate"), str(get(params, "profile.name"))
    samples, index = learning_data(dof)
    poses, _ = dataset.learning_frames(samples, index, "ik", "test")
    engine = FclCarmTable(dof)
    tables = []
    with stage_run(params, "revalidate", dof):
        summary, disagreements = crosscheck(dof, int(cfg["crosscheck_samples"]), int(cfg["seed"]))
        write_csv(Path("reports/revalidate") / f"crosscheck_dof{dof}.csv", disagreements)
        for family in _families(params):
            model = load_model(dof, "ik", family)
            q = model.task.robot.to_si(model.predict(poses)[list(model.task.robot.codes)].to_numpy())
            within = np.all((q >= engine.lower - 1e-12) & (q <= engine.upper + 1e-12), axis=1)
            clipped = np.clip(q, engine.lower, engine.upper)
            collides, _ = engine.collides(clipped)
            translation, rotation = engine.pose(clipped)
            position_mm = np.linalg.norm(translation - poses[list(POSE_COMPONENTS[:3])].to_numpy(), axis=1) * 1000
            rotation_deg = geodesic_deg(rotation, rotation_matrices(poses))
            consistent = (position_mm < 1.0) & (rotation_deg < 1.0)
            cells = {"within_limits": float(within.mean()), "collision_free": float(1 - collides.mean()),
                     "fk_consistent": float(consistent.mean()), "valid": float((within & ~collides & consistent).mean()),
                     "position_median_mm": float(np.median(position_mm)),
                     "rotation_median_deg": float(np.median(rotation_deg))}
            tables.append(tidy({"test": {"revalidate": cells}}, profile=profile, dof=dof, direction="ik",
                               family=family))
        table = pd.concat(tables, ignore_index=True)
        write_csv(table_path("revalidate", dof), table)
        summary["n_test_poses"] = len(poses)
        summary["collision_free"] = {r.family: float(r.value) for r in table[table["metric"] == "collision_free"]
                                     .itertuples()}
        write_json(metrics_path("revalidate", dof), summary)
        mlflow.log_metrics({"crosscheck.agreement": summary["agreement"],
                            "crosscheck.disagreements": summary["disagreements"]})
        _log_table(table)
        mlflow.log_artifact(str(table_path("revalidate", dof)))
    return table


def solver_settings(params: dict) -> SolverSettings:
    return SolverSettings(**dict(get(params, "ik_solver")))  # type: ignore[arg-type]


def best_family(direction: str, dof: int) -> str:
    """The family registered as best for (direction, DoF) by the ``results`` stage."""
    registered = json.loads(Path("reports/metrics/results.json").read_text())["registered"]
    return registered[f"carmkin-{direction}-{dof}dof"]["family"]


def _percentiles(values: np.ndarray, name: str) -> dict[str, float]:
    return {f"{name}_p50": float(np.percentile(values, 50)), f"{name}_p99": float(np.percentile(values, 99))}


def run_baseline(params: dict, dof: int) -> pd.DataFrame:
    """Stage ``baseline``: ml, numeric and hybrid IK side by side on test poses; analytic vs learned FK."""
    check_dof_selected(params, dof)
    cfg, seed = get(params, "baseline"), _seed(params, "train.seed")
    samples, index = learning_data(dof)
    poses_in, _ = subsample(dataset.learning_frames(samples, index, "ik", "test"), int(cfg["max_poses"]), seed)
    family = best_family("ik", dof)
    model = load_model(dof, "ik", family)
    robot = model.task.robot
    solver = NumericIk(robot, solver_settings(params))
    poses = poses_in[list(POSE_COMPONENTS)].to_numpy()
    with stage_run(params, "baseline", dof):
        start = time.perf_counter()
        predicted = model.predict(poses_in)
        ml_us = np.full(len(poses), (time.perf_counter() - start) * 1e6 / len(poses))
        q_ml = robot.to_si(predicted[list(robot.codes)].to_numpy())
        solutions = {"ml": solver.assess(poses, q_ml, ml_us), "numeric": solver.solve(poses),
                     "hybrid": solver.solve(poses, q_ml, seed_time_us=ml_us)}
        rows = [{"dof": dof, "method": method, "model_family": family if method != "numeric" else "",
                 "n": len(poses), "success": float(s.success.mean()), "converged": float(s.converged.mean()),
                 "collides": float(s.collides.mean()), "within_limits": float(s.within_limits.mean()),
                 "position_median_mm": float(np.median(s.pos_err_mm)), "rotation_median_deg": float(np.median(s.rot_err_deg)),
                 **_percentiles(s.time_us, "time_us"), "iterations_mean": float(s.iterations.mean()),
                 "iterations_p99": float(np.percentile(s.iterations, 99))} for method, s in solutions.items()]
        table = pd.DataFrame(rows)
        write_csv(table_path("baseline", dof), table)
        fk = fk_latency(robot, samples, int(cfg["fk_latency_samples"]), seed)
        learned = pd.read_csv(results_path(dof))
        learned = learned[(learned["direction"] == "fk") & (learned["split"] == "test")]
        for fam, part in learned.groupby("family"):
            values = part.set_index(["component", "metric"])["value"]
            fk[f"learned.{fam}"] = {"latency_p50_us": float(values[("runtime", "latency_p50_ms")] * 1000),
                                    "latency_p99_us": float(values[("runtime", "latency_p99_ms")] * 1000),
                                    "throughput_per_s": float(values[("runtime", "throughput_per_s")]),
                                    "mae_overall": float(values[("overall", "mae")])}
        summary = {"dof": dof, "ik": {r["method"]: {k: v for k, v in r.items() if k not in ("dof", "method")}
                                      for r in rows}, "fk": fk,
                   "hybrid_speedup_p50": float(np.median(solutions["numeric"].time_us)
                                               / np.median(solutions["hybrid"].time_us))}
        write_json(metrics_path("baseline", dof), summary)
        for r in rows:
            mlflow.log_metrics({f"{r['method']}.{k}": float(v) for k, v in r.items()
                                if isinstance(v, float)})
        mlflow.log_artifact(str(table_path("baseline", dof)))
    return table


def fk_latency(robot: CarmTable, samples: pd.DataFrame, n: int, seed: int) -> dict[str, dict[str, float]]:
    """Analytic (Pinocchio) FK: single-configuration latency p50/p99 in us and batch throughput."""
    free = samples[samples["label"] == "free"]
    rows = np.random.default_rng(seed).choice(len(free), min(n, len(free)), replace=False)
    q = robot.to_si(free.iloc[rows][list(robot.codes)].to_numpy())
    latencies = []
    for qi in q:
        start = time.perf_counter()
        robot.relative_placement(qi)
        latencies.append((time.perf_counter() - start) * 1e6)
    start = time.perf_counter()
    robot.fk(q)
    return {"analytic": {"latency_p50_us": float(np.percentile(latencies, 50)),
                         "latency_p99_us": float(np.percentile(latencies, 99)),
                         "throughput_per_s": len(q) / (time.perf_counter() - start)}}


def gathered_tables(dofs: list[int]) -> list[pd.DataFrame]:
    """The per-family tables of the review stages, for the ``results`` stage."""
    missing = [str(table_path(stage, dof)) for stage in TABLES for dof in dofs if not table_path(stage, dof).is_file()]
    if missing:
        raise InputDataError(missing[0], f"file not found (run the stages that write {missing})")
    return [pd.read_csv(table_path(stage, dof)) for stage in TABLES for dof in dofs]

