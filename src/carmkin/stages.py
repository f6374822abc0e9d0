"""The pipeline's stages as functions of the composed params: what ``pipelines/*.py`` run for DVC."""

from __future__ import annotations

import time
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd

from carmkin import dataset, plots, splits
from carmkin.config import get
from carmkin.errors import InputDataError
from carmkin.files import sha256_file, write_csv, write_json, write_parquet
from carmkin.layout import (check_dof_selected, figure_path, learning_data, load_model, metrics_path, model_path,
                            results_path, samples_path, split_index_path, subsample)
from carmkin.robot import TRANSLATION_COMPONENTS
from carmkin.tracking import flatten, log_kinematics_model, stage_run


def _log_numbers(summary: dict) -> None:
    numbers = {k: float(v) for k, v in flatten(summary).items()
               if isinstance(v, (int, float)) and not isinstance(v, bool) and k not in ("dof", "seed")}
    mlflow.log_metrics(numbers)


def generate_settings(params: dict, dof: int) -> dataset.GenerationSettings:
    """The generation settings of one DoF, read from the composed params."""
    return dataset.GenerationSettings(
        dof=dof,
        n_free=int(get(params, f"generate.n_free.dof{dof}")),  # type: ignore[arg-type]
        seed=int(get(params, "generate.seed")),  # type: ignore[arg-type]
        batch_size=int(get(params, "generate.batch_size")),  # type: ignore[arg-type]
        near_margin_mm=float(get(params, "robot.near_margin_mm")),  # type: ignore[arg-type]
        ik_preferred=dict(get(params, "robot.ik.preferred")),  # type: ignore[arg-type]
        ik_weights=dict(get(params, "robot.ik.weights")),  # type: ignore[arg-type]
        workers=int(get(params, "generate.workers")),  # type: ignore[arg-type]
    )


def run_generate(params: dict, dof: int, progress: bool = True) -> dict:
    """Stage ``generate``: sample, label and IK-label one DoF; write Parquet, summary and figure."""
    check_dof_selected(params, dof)
    settings = generate_settings(params, dof)
    with stage_run(params, "generate", dof):
        mlflow.log_params({"dof": dof, **flatten({"generate": get(params, "generate"),
                                                  "robot": get(params, "robot")})})
        result = dataset.generate(settings, progress=progress)
        out = write_parquet(samples_path(dof), result.frame)
        summary = dataset.summarise(result, settings)
        summary.update(file=str(out), sha256=sha256_file(out))
        summary_file = write_json(metrics_path("generate", dof), summary)
        figure = plots.scatter_groups(result.frame, result.frame["label"].to_numpy(), plots.LABEL_COLOURS,
                                      f"{dof}-DoF samples by label (table-top frame)", figure_path("workspace", dof))
        _log_numbers(summary)
        mlflow.set_tag("sha256", summary["sha256"])
        mlflow.log_artifact(str(summary_file))
        mlflow.log_artifact(str(figure))
    return summary


def run_split(params: dict, dof: int) -> dict:
    """Stage ``split``: stratified 70/15/15 and domain split of the free samples of one DoF."""
    check_dof_selected(params, dof)
    start = time.perf_counter()
    with stage_run(params, "split", dof):
        mlflow.log_params({"dof": dof, **flatten({"split": get(params, "split")})})
        samples = dataset.read_samples(samples_path(dof), dof)
        free = samples[samples["label"] == "free"].reset_index(drop=True)
        translation = free[list(TRANSLATION_COMPONENTS)].to_numpy()
        seed = int(get(params, "split.seed"))  # type: ignore[arg-type]
        strata, subset = splits.stratified_split(translation, dict(get(params, "split.fractions")),  # type: ignore[arg-type]
                                                 int(get(params, "split.n_strata")), seed)  # type: ignore[arg-type]
        clusters, domain = splits.domain_split(translation, int(get(params, "split.domain.n_clusters")),  # type: ignore[arg-type]
                                               float(get(params, "split.domain.test_fraction")),  # type: ignore[arg-type]
                                               float(get(params, "split.domain.val_fraction")), seed)  # type: ignore[arg-type]
        index = pd.DataFrame({"sample": free["sample"].to_numpy(), "stratum": strata.astype(np.int64),
                              "split": subset.astype(str), "domain_cluster": clusters.astype(np.int64),
                              "domain_split": domain.astype(str)})
        out = write_parquet(split_index_path(dof), index)
        ik_ok = free["ik_status"].to_numpy() == "ok"
        summary = {
            "dof": dof,
            "n": len(index),
            "counts": {name: int((subset == name).sum()) for name in splits.SUBSETS},
            "fractions": {name: float((subset == name).mean()) for name in splits.SUBSETS},
            "ik_counts": {name: int(((subset == name) & ik_ok).sum()) for name in splits.SUBSETS},
            "max_stratum_deviation_pp": splits.stratum_deviation(strata, subset),
            "domain": {
                "withheld_clusters": sorted(int(c) for c in np.unique(clusters[domain == "test"])),
                "counts": {name: int((domain == name).sum()) for name in splits.SUBSETS},
                "test_share": float((domain == "test").mean()),
            },
            "duration_s": time.perf_counter() - start,
            "file": str(out),
            "sha256": sha256_file(out),
        }
        summary_file = write_json(metrics_path("split", dof), summary)
        figure = plots.scatter_groups(free, subset, plots.SUBSET_COLOURS, f"{dof}-DoF stratified split",
                                      figure_path("split", dof))
        _log_numbers(summary)
        mlflow.set_tag("sha256", summary["sha256"])
        mlflow.log_artifact(str(summary_file))
        mlflow.log_artifact(str(figure))
    return summary


def run_evaluate(params: dict, dof: int) -> pd.DataFrame:
    """Stage ``evaluate``: metrics of every trained model on train/val/test; MLflow models logged."""
    from carmkin.evaluation import evaluate_split, runtime, tidy

    check_dof_selected(params, dof)
    cfg, profile = get(params, "evaluate"), str(get(params, "profile.name"))
    seed = int(get(params, "train.seed"))  # type: ignore[arg-type]
    samples, index = learning_data(dof)
    tables, logged = [], {}
    with stage_run(params, "evaluate", dof):
        for direction in get(params, "train.directions"):  # type: ignore[union-attr]
            frames = {s: subsample(dataset.learning_frames(samples, index, direction, s), int(cfg["max_rows"]), seed)
                      for s in splits.SUBSETS}
            for family in get(params, "model"):  # type: ignore[union-attr]
                path = model_path(dof, direction, family)
                model = load_model(dof, direction, family)
                metrics = {s: evaluate_split(model.task, model.predict, *frames[s]) for s in splits.SUBSETS}
                fit_s = sum(d["fit_s"] for d in model.details.values())
                metrics["test"]["runtime"] = runtime(model.predict, frames["test"][0], fit_s,
                                                     int(cfg["latency_samples"]))
                table = tidy(metrics, profile=profile, dof=dof, direction=direction, family=family)
                tables.append(table)
                tags = {"stage": "evaluate", "dof": str(dof), "direction": direction, "family": family,
                        "component": "all", "profile": profile}
                with mlflow.start_run(run_name=f"evaluate-{dof}dof-{direction}-{family}", nested=True, tags=tags):
                    mlflow.log_metrics({f"{r.split}.{r.component}.{r.metric}": float(r.value)
                                        for r in table.itertuples() if np.isfinite(r.value)})
                    example = frames["test"][0].head(5)
                    logged[f"{direction}/{family}"] = log_kinematics_model(path, example, model.predict(example))
        results = pd.concat(tables, ignore_index=True)
        write_csv(results_path(dof), results)
        test = results[(results["split"] == "test") & (results["component"] != "runtime")]
        write_json(metrics_path("evaluate", dof), {
            "dof": dof, "model_uri": logged,
            "test": {f"{r.direction}/{r.family}/{r.component}/{r.metric}": float(r.value) for r in test.itertuples()
                     if r.component in ("overall", "rotation_geodesic", "task_position", "task_rotation", "task")}})
        mlflow.log_artifact(str(results_path(dof)))
    return results


#: How the best family of a (DoF, direction) is chosen, from its test metrics.
BEST_FAMILY_SCORE = {
    "fk": [("overall", "mae")],  # mean of the per-component MAE (mm and deg)
    "ik": [("task_position", "mean_mm"), ("task_rotation", "mean_deg")],  # FK(predicted joints) vs pose
}


def check_results_complete(results: pd.DataFrame) -> None:
    """Every (DoF, direction) has the same (component, split, metric) cells for every family, all finite."""
    if not np.all(np.isfinite(results["value"].to_numpy(dtype=float))):
        bad = results[~np.isfinite(results["value"].to_numpy(dtype=float))].iloc[0]
        raise InputDataError("reports/results.csv", f"non-finite value in {bad.to_dict()}")
    for (dof, direction), group in results.groupby(["dof", "direction"]):
        cells = {f: set(zip(g["component"], g["split"], g["metric"])) for f, g in group.groupby("family")}
        reference = set.union(*cells.values())
        for family, have in cells.items():
            if have != reference:
                missing = sorted(reference - have)[:3]
                raise InputDataError("reports/results.csv", f"{dof}-DoF {direction} {family} lacks {missing}")


def run_results(params: dict) -> dict:
    """Stage ``results``: one tidy table (evaluate, robustness, domain, revalidate) for every DoF, and the
    best family per (DoF, direction) registered."""
    import json

    from mlflow import MlflowClient

    from carmkin.review import gathered_tables

    dofs = list(get(params, "dofs"))  # type: ignore[arg-type]
    results = pd.concat([pd.read_csv(results_path(dof)) for dof in dofs] + gathered_tables(dofs), ignore_index=True)
    check_results_complete(results)
    write_csv(Path("reports/results.csv"), results)
    registered = {}
    with stage_run(params, "results"):
        client = MlflowClient()
        test = results[results["split"] == "test"]
        for (dof, direction), group in test.groupby(["dof", "direction"]):
            scores = {}
            for family, rows in group.groupby("family"):
                value = rows.set_index(["component", "metric"])["value"]
                scores[family] = float(sum(value[key] for key in BEST_FAMILY_SCORE[direction]))
            best = min(scores, key=scores.get)
            uri = json.loads(metrics_path("evaluate", int(dof)).read_text())["model_uri"][f"{direction}/{best}"]
            name = f"carmkin-{direction}-{dof}dof"
            version = mlflow.register_model(uri, name)
            for (component, metric), value in group[group["family"] == best].set_index(
                    ["component", "metric"])["value"].items():
                if component in ("overall", "rotation_geodesic", "task_position", "task_rotation", "task"):
                    client.set_model_version_tag(name, version.version, f"test.{component}.{metric}", f"{value:.6g}")
            client.set_model_version_tag(name, version.version, "family", best)
            client.set_registered_model_alias(name, "best", version.version)
            registered[name] = {"family": best, "version": int(version.version), "score": scores[best],
                                "scores": scores}
            mlflow.log_metric(f"best_score.{direction}.{dof}dof", scores[best])
        write_json(Path("reports/metrics/results.json"), {"registered": registered,
                                                          "score": {d: [list(k) for k in keys]
                                                                    for d, keys in BEST_FAMILY_SCORE.items()}})
    return registered
