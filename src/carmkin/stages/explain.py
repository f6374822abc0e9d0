"""Stage ``explain``: the hypotheses behind the gap between the paper's headline cells and carmkin's,
each measured (results.md reports what held and what did not):

- ``units``: every test cell in standardized units, MAE / SD of the test target (the evaluate stage's test
  rows and units: the variance R2 divides by), beside the paper's numbers in case they were standardized;
- ``implied_sd``: the test target SD that the paper's own RMSE and R2 of one cell imply, beside carmkin's;
- ``pca``: how many components PCA keeps at ``explain.pca_variance`` on the standardized training inputs,
  and on inputs whose joints lie on a regular lattice (``explain.lattice_levels`` values per joint);
- ``trees``: the boosting family's FK models of ``explain.tree_components`` at ``explain.dof`` refit once
  with the most trees of ``explain.trees`` (their chosen hyperparameters otherwise): train and test MAE of
  the first k trees;
- ``lattice``: a dataset of the profile's size at ``explain.dof`` whose joints lie on a regular lattice
  (each point at most once, the same generation, labels and stratified split), the families of
  ``explain.lattice_families`` refit on it with their chosen hyperparameters: test MAE per component on the
  lattice beside the uniform data's, and the nearest training row of each test row on both.

- ``boosters``: the boosting family's FK and IK models at ``explain.dof`` refit with the paper's exact-split
  GradientBoostingRegressor and with their own booster, on ``explain.booster_rows`` training rows drawn with
  each of ``explain.booster_seeds`` seeds: per component, the difference of the mean test MAE against the
  seed spread (``booster_seeds``: every seed's test MAE).

Writes ``reports/explain/{units,implied_sd,pca,trees,lattice,boosters,booster_seeds}.csv``,
``reports/metrics/explain.json`` and ``reports/figures/explain_trees_dof<N>.png``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import partial

import mlflow
import numpy as np
import pandas as pd
from sklearn.decomposition import PCA
from sklearn.preprocessing import StandardScaler

from carmkin import settings
from carmkin.choices import DOF_CONFIGURATIONS, POSE_COMPONENTS
from carmkin.data import splits
from carmkin.data.generation import generate
from carmkin.data.samples import learning_data, learning_frames, subsample
from carmkin.data.splits import resplit
from carmkin.files import write_csv, write_json
from carmkin.kinematics.robot import CarmTable
from carmkin.learning import settings as learning
from carmkin.learning.boosters import booster_errors, within_seed_spread
from carmkin.learning.encoding import Task
from carmkin.learning.metrics import evaluate_split
from carmkin.learning.models import load_model, staged_predictions
from carmkin.learning.refit import Refits
from carmkin.paths import PATHS
from carmkin.reporting import plots
from carmkin.reporting.paper import PAPER_SPREADS
from carmkin.tracking.runs import stage_run


@dataclass(frozen=True)
class ExplainStage:
    tracking: settings.TrackingSettings
    explain: learning.ExplainSettings
    train: learning.TrainSettings
    family: learning.FamilySettings
    dofs: tuple[int, ...]
    max_rows: int  # of the evaluate stage's subsample of each split
    generation: settings.GenerationSettings  # of explain.dof: the lattice dataset's, but for its sampling
    split: settings.SplitSettings
    families: dict[str, learning.FamilySettings]


def configure(params: settings.Params) -> ExplainStage:
    families = learning.families(params)
    explain = learning.explain(params, families)
    return ExplainStage(
        settings.tracking(params),
        explain,
        learning.training(params),
        families[explain.family],
        tuple(settings.dofs(params)),
        params.integer("evaluate.max_rows"),
        settings.generation(params, explain.dof),
        settings.split(params),
        families,
    )


def target_sd(stage: ExplainStage) -> pd.DataFrame:
    """Per DoF, direction and component: the SD of the evaluate stage's test targets, in its units (mm for
    translations and prismatic joints, degrees)."""
    rows = []
    for dof in stage.dofs:
        robot = CarmTable(dof, pose_convention=stage.train.pose_convention)
        samples, index = learning_data(PATHS, dof)
        for direction in stage.train.directions:
            task = Task(robot, direction, stage.train.encoding)
            _, outputs = subsample(
                learning_frames(samples, index, direction, "test"), stage.max_rows, stage.train.seed
            )
            for c in task.components:
                scale = 1.0 if c.is_angle else 1000.0
                sd = float(np.std(outputs[c.name].to_numpy(dtype=float) * scale))
                rows.append({"dof": dof, "direction": direction, "component": c.name, "sd": sd})
    return pd.DataFrame(rows)


def standardized(results: pd.DataFrame, sd: pd.DataFrame) -> pd.DataFrame:
    """Per test cell of a component: MAE, RMSE, R2, the test target's SD and MAE / SD."""
    test = results[(results["split"] == "test") & results["metric"].isin(["mae", "rmse", "r2"])]
    keys = ["profile", "dof", "direction", "family", "component"]
    wide = test.pivot_table(index=keys, columns="metric", values="value").reset_index()
    wide = wide.merge(sd, on=["dof", "direction", "component"])  # the components only
    wide["mae_per_sd"] = wide["mae"] / wide["sd"]
    return wide[[*keys, "mae", "rmse", "r2", "sd", "mae_per_sd"]]


def implied_sd(units: pd.DataFrame) -> pd.DataFrame:
    """Each cell where the paper gives RMSE and R2: the target SD they imply, beside carmkin's (the same
    components' SD on carmkin's test split; the family does not change it)."""
    rows = []
    for cell in PAPER_SPREADS:
        ours = units[(units["dof"] == cell.dof) & (units["direction"] == cell.direction)]
        ours = ours[ours["component"].isin(cell.components)].groupby("component")["sd"].first()
        low, high = cell.implied_sd()
        rows.append(
            {
                "cell": cell.what,
                "unit": cell.unit,
                "paper_where": cell.where,
                "paper_sd_low": low,
                "paper_sd_high": high,
                "carmkin_sd_low": float(ours.min()) if len(ours) else np.nan,
                "carmkin_sd_high": float(ours.max()) if len(ours) else np.nan,
            }
        )
    return pd.DataFrame(rows)


def kept_components(x: np.ndarray, variance: float) -> int:
    """Components PCA keeps for ``variance`` of the standardized ``x``."""
    return int(
        PCA(n_components=variance, svd_solver="full").fit(StandardScaler().fit_transform(x)).n_components_
    )


def lattice(robot: CarmTable, levels: int, rows: int, seed: int) -> np.ndarray:
    """``rows`` configurations drawn (seeded, with replacement) from the regular lattice of ``levels`` values
    per joint (:meth:`CarmTable.lattice_points`)."""
    rng = np.random.default_rng([seed, robot.dof, levels])
    return robot.lattice_points(rng.integers(0, levels**robot.nq, size=rows), levels)


def pca_counts(stage: ExplainStage) -> pd.DataFrame:
    """Per DoF and direction: input width and components kept on the training inputs and on lattice inputs."""
    explain, rows = stage.explain, []
    for dof in stage.dofs:
        robot = CarmTable(dof, pose_convention=stage.train.pose_convention)
        samples, index = learning_data(PATHS, dof)
        q = lattice(robot, explain.lattice_levels, explain.lattice_rows, explain.seed)
        on_lattice = {
            "fk": pd.DataFrame(robot.from_si(q), columns=list(robot.codes)),
            "ik": pd.DataFrame(robot.fk(q).as_components(), columns=list(POSE_COMPONENTS)),
        }
        for direction in stage.train.directions:
            task = Task(robot, direction, stage.train.encoding)
            uniform = task.features(learning_frames(samples, index, direction, "train")[0])
            rows.append(
                {
                    "dof": dof,
                    "direction": direction,
                    "inputs": uniform.shape[1],
                    "kept_uniform": kept_components(uniform, explain.pca_variance),
                    "kept_lattice": kept_components(
                        task.features(on_lattice[direction]), explain.pca_variance
                    ),
                }
            )
    return pd.DataFrame(rows)


def tree_curve(stage: ExplainStage, refits: Refits) -> pd.DataFrame:
    """Train and test MAE per FK component of ``explain.tree_components`` of the first k trees of one refit
    with the most trees (``train.fit_threads`` components at once)."""
    dof, family, counts = stage.explain.dof, stage.family, list(stage.explain.trees)
    tuned = load_model(PATHS.model(dof, "fk", family.name))
    samples, index = learning_data(PATHS, dof)
    frames = {s: learning_frames(samples, index, "fk", s) for s in ("train", "val", "test")}
    curved, task = stage.explain.tree_components, tuned.task
    overrides = {family.staged: max(counts)}
    model = refits.retrain(tuned, family, frames, stage.train.seed, overrides=overrides, components=curved)
    model = model.result()
    rows = []
    for component in (c for c in task.components if c.name in model.estimators):
        for subset in ("train", "test"):
            inputs, outputs = frames[subset]
            true = outputs[component.name].to_numpy(dtype=float)
            staged = staged_predictions(model.estimators[component.name], task.features(inputs), counts)
            for k, predicted in staged.items():
                error = task.error(component, task.decode(component, predicted), true)
                mae = float(np.mean(np.abs(error)))
                rows.append({"component": component.name, "subset": subset, "trees": k, "mae": mae})
    return pd.DataFrame(rows).assign(dof=dof, family=family.name)


def lattice_cells(stage: ExplainStage, refits: Refits) -> tuple[pd.DataFrame, dict]:
    """The lattice dataset's refits against the uniform models, per family, direction and component (test
    MAE), and the nearest-training-row distances of both datasets' test rows (FK inputs)."""
    dof, seed, threads = stage.explain.dof, stage.train.seed, stage.train.fit_threads  # fits, predictions
    generation = dataclasses.replace(stage.generation, lattice_levels=stage.explain.lattice_levels)
    lattice = generate(generation, progress=True).frame
    free = lattice[lattice["label"] == "free"].reset_index(drop=True)
    datasets = {
        "lattice": (lattice, resplit(free, stage.split, stage.split.seed)),
        "uniform": learning_data(PATHS, dof),
    }
    rows, nearest = [], {}
    for sampling, (samples, index) in datasets.items():
        joints = samples.set_index("sample").loc[index["sample"], list(DOF_CONFIGURATIONS[dof])].to_numpy()
        nearest[sampling] = splits.nearest_train_distances(joints, index["split"].to_numpy())["test"]
        for direction in stage.train.directions:
            frames = {s: learning_frames(samples, index, direction, s) for s in ("train", "val", "test")}
            frames["test"] = subsample(frames["test"], stage.max_rows, seed)
            for name in stage.explain.lattice_families:
                model = load_model(PATHS.model(dof, direction, name))
                if sampling == "lattice":
                    model = refits.retrain(model, stage.families[name], frames, seed).result()
                metrics = evaluate_split(model.task, partial(model.predict, threads=threads), *frames["test"])
                keys = {"sampling": sampling, "direction": direction, "family": name}
                rows += [
                    {**keys, "component": c.name, "mae": metrics[c.name]["mae"]}
                    for c in model.task.components
                ]
    return pd.DataFrame(rows).assign(dof=dof), {"nearest_train_test": nearest, "lattice_free": len(free)}


def booster_comparison(stage: ExplainStage) -> pd.DataFrame:
    """The boosting family's FK and IK models at ``explain.dof``, each component with its chosen
    hyperparameters, refit with scikit-learn's exact-split GradientBoostingRegressor (the paper's booster) and
    with the family's own, on ``explain.booster_rows`` training rows drawn with each of
    ``explain.booster_seeds`` seeds (the models' seed too), ``train.fit_threads`` fits at once: test MAE per
    booster and seed on the evaluate stage's test rows."""
    dof, family, explain = stage.explain.dof, stage.family, stage.explain
    threads = stage.train.fit_threads
    samples, index = learning_data(PATHS, dof)
    seeds = [explain.seed + k for k in range(explain.booster_seeds)]
    boosters = {"exact": {"booster": "exact"}, str(family.fixed["booster"]): {}}
    tables = []
    for direction in stage.train.directions:
        tuned = load_model(PATHS.model(dof, direction, family.name))
        train, test = (learning_frames(samples, index, direction, s) for s in ("train", "test"))
        test = subsample(test, stage.max_rows, stage.train.seed)
        hyperparameters = {name: record.hyperparameters for name, record in tuned.details.items()}
        frames_of = lambda seed: (subsample(train, explain.booster_rows, seed), test)  # noqa: B023, E731
        tables.append(
            booster_errors(tuned.task, family, hyperparameters, boosters, frames_of, seeds, threads)
        )
    return pd.concat(tables, ignore_index=True).assign(dof=dof, family=family.name)


def run(stage: ExplainStage) -> dict:
    with stage_run(stage.tracking, "explain", stage.explain.dof):
        units = standardized(pd.read_csv(PATHS.results), target_sd(stage))
        tables = {
            "units": units,
            "implied_sd": implied_sd(units),
            "pca": pca_counts(stage),
        }
        with Refits(stage.train) as refits:
            tables["trees"] = tree_curve(stage, refits)
            tables["lattice"], on_lattice = lattice_cells(stage, refits)
        tables["booster_seeds"] = booster_comparison(stage)
        tables["boosters"] = within_seed_spread(tables["booster_seeds"])
        for name, table in tables.items():
            write_csv(PATHS.explain(name), table)
            mlflow.log_artifact(str(PATHS.explain(name)))
        trees = tables["trees"]
        plots.train_test_trees(trees, PATHS.figure("explain_trees", stage.explain.dof))
        last = trees[trees["trees"] == trees["trees"].max()].pivot_table(
            index="component", columns="subset", values="mae"
        )
        summary = {
            "dof": stage.explain.dof,
            "family": stage.family.name,
            "trees": int(trees["trees"].max()),
            "mae_at_most_trees": {c: {s: float(v) for s, v in row.items()} for c, row in last.iterrows()},
            "pca_kept_uniform_min": int(tables["pca"]["kept_uniform"].min()),
            "lattice": on_lattice,
            "boosters_within_seed_spread": int(tables["boosters"]["within_spread"].sum()),
            "booster_components": len(tables["boosters"]),
            "booster_rows": stage.explain.booster_rows,
            "booster_seeds": stage.explain.booster_seeds,
        }
        write_json(PATHS.explain_summary, summary)
    return summary
