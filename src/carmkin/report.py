"""The Markdown reports: ``reports/results.md`` (stage ``compare``: the paper's numbers beside
carmkin's for the same cells, and what the paper did not measure) and ``reports/report.md``
(stage ``report``: every table and figure of the study)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from carmkin.models import FAMILY_LABELS, PAPER_FAMILIES
from carmkin.paper import PAPER_CELLS, PRISMATIC_9DOF, REVOLUTE_9DOF, ROTATIONS, TRANSLATIONS


def _range(values: pd.Series, digits: int = 3) -> str:
    if values.empty:
        return "n/a"
    low, high = values.min(), values.max()
    return f"{low:.{digits}g}" if abs(high - low) <= 1e-12 * max(1.0, abs(high)) else f"{low:.{digits}g} - {high:.{digits}g}"


def _cell(results: pd.DataFrame, dof, direction, family, component, metric, split="test") -> pd.Series:
    return results[(results["dof"] == dof) & (results["direction"] == direction) & (results["family"] == family)
                   & (results["component"].isin(list(component) if not isinstance(component, str) else [component]))
                   & (results["metric"] == metric) & (results["split"] == split)]["value"]


def _table(rows: pd.DataFrame, keys: list[str], cells) -> list[str]:
    """One Markdown row per group of ``keys``: the keys, then ``cells(values by (component, metric))``."""
    lines = []
    for group, part in rows.groupby(keys):
        values = part.set_index(["component", "metric"])["value"]
        lines.append("| " + " | ".join([*map(str, group), *cells(values)]) + " |")
    return lines


def _worst(results: pd.DataFrame, dof, direction, family, components, metric) -> float:
    values = _cell(results, dof, direction, family, components, metric)
    return float(values.max()) if not values.empty else float("nan")


def _targets(results: pd.DataFrame) -> list[str]:
    """carmkin's own 9-DoF targets (issue: training), worst component against the target."""
    if not (results["dof"] == 9).any():
        return []
    paper = [f for f in PAPER_FAMILIES if (results["family"] == f).any()]
    fk = {f: (_worst(results, 9, "fk", f, TRANSLATIONS, "mae"), _worst(results, 9, "fk", f, ROTATIONS, "mae"))
          for f in paper}
    best_fk = min(fk, key=lambda f: fk[f][0] + fk[f][1])
    ik = {f: (_worst(results, 9, "ik", f, PRISMATIC_9DOF, "mae"), _worst(results, 9, "ik", f, REVOLUTE_9DOF, "mae"),
              _worst(results, 9, "ik", f, "task_position", "median_mm")) for f in results["family"].unique()}
    best_ik = min(ik, key=lambda f: ik[f][2])
    rows = [
        ("FK, best of the paper's families, translation MAE", "<= 0.02 mm", f"{fk[best_fk][0]:.3g} mm ({best_fk})"),
        ("FK, best of the paper's families, rotation MAE", "<= 0.005 deg", f"{fk[best_fk][1]:.3g} deg ({best_fk})"),
        ("FK, informed Ridge, translation MAE", "<= 0.001 mm",
         f"{_worst(results, 9, 'fk', 'ridge_kin', TRANSLATIONS, 'mae'):.3g} mm"),
        ("IK, prismatic joint MAE", "<= 1 mm", f"{ik[best_ik][0]:.3g} mm ({best_ik})"),
        ("IK, revolute joint MAE", "<= 0.05 deg", f"{ik[best_ik][1]:.3g} deg ({best_ik})"),
        ("IK, task-space position error, median", "<= 1 mm", f"{ik[best_ik][2]:.3g} mm ({best_ik})"),
    ]
    return ["", "## carmkin's 9-DoF targets (worst component, test)", "", "| target | goal | reached |",
            "|---|---|---|", *[f"| {a} | {b} | {c} |" for a, b, c in rows]]


def paper_cell_lines(results: pd.DataFrame) -> list[str]:
    """Markdown table: each of the paper's cells beside carmkin's same family and best family."""
    lines = ["| cell | metric | paper | carmkin (same family) | carmkin, best family |", "|---|---|---|---|---|"]
    for cell in PAPER_CELLS:
        ours = _cell(results, cell.dof, cell.direction, cell.family, cell.components, cell.metric)
        families = results[(results["dof"] == cell.dof) & (results["direction"] == cell.direction)]["family"].unique()
        per_family = {f: _cell(results, cell.dof, cell.direction, f, cell.components, cell.metric) for f in families}
        pick = (max if cell.metric == "r2" else min)(per_family, key=lambda f: per_family[f].mean())
        paper = f"{cell.low:g}" if cell.low == cell.high else f"{cell.low:g} - {cell.high:g}"
        unit = f" {cell.unit}" if cell.unit else ""
        lines.append(f"| {cell.dof}-DoF {cell.what} | {cell.metric.upper()} | {paper}{unit} | "
                     f"{_range(ours)}{unit} | {_range(per_family[pick])}{unit} ({pick}) |")
    return lines


def comparison_markdown(results: pd.DataFrame, registered: dict, command: str, commit: str) -> str:
    """The comparison report as Markdown text."""
    profile = ", ".join(sorted(set(results["profile"])))
    lines = [
        "# carmkin results beside Jaheen et al. 2026",
        "",
        f"Profile `{profile}`, commit `{commit}`, produced by `{command}` (stage `compare`, from "
        "`reports/results.csv`). Test split; mm for translations and prismatic joints, degrees for angles "
        "(angle errors wrapped).",
        "",
        "## The paper's cells",
        "",
        *paper_cell_lines(results),
    ]
    lines += _targets(results)
    lines += [
        "",
        "Ranges are over the components of the cell. IK is not compared like for like: the paper's joint",
        "labels came from its own redundancy resolution (closest to the preceding state), carmkin's from",
        "the minimal weighted displacement rule (README), so joint-space errors measure different targets.",
        "",
        "## Inverse kinematics in task space (not reported by the paper)",
        "",
        "FK of the predicted joints, clipped to the limits, against the requested pose.",
        "",
        "| DoF | family | position median (mm) | position p95 (mm) | rotation median (deg) | within 1 mm and 1 deg | raw prediction within limits |",
        "|---|---|---|---|---|---|---|",
    ]
    test = results[results["split"] == "test"]
    lines += _table(test[test["direction"] == "ik"], ["dof", "family"], lambda v: [
        f"{v['task_position', 'median_mm']:.3g}", f"{v['task_position', 'p95_mm']:.3g}",
        f"{v['task_rotation', 'median_deg']:.3g}", f"{100 * v['task', 'within_1mm_1deg']:.1f}%",
        f"{100 * v['task', 'within_limits']:.1f}%"])
    lines += [
        "",
        "## Forward kinematics: every family (test MAE, max over components)",
        "",
        "| DoF | family | translation MAE (mm) | rotation MAE (deg) | geodesic median (deg) |",
        "|---|---|---|---|---|",
    ]
    lines += _table(test[test["direction"] == "fk"], ["dof", "family"], lambda v: [
        f"{max(v[c, 'mae'] for c in TRANSLATIONS):.3g}", f"{max(v[c, 'mae'] for c in ROTATIONS):.3g}",
        f"{v['rotation_geodesic', 'median_deg']:.3g}"])
    lines += [
        "",
        "## Runtime (test split; fit time summed over the component models)",
        "",
        "| DoF | direction | family | fit (s) | latency p50 (ms) | latency p99 (ms) | batch throughput (/s) |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += _table(test[test["component"] == "runtime"], ["dof", "direction", "family"], lambda v: [
        f"{v['runtime', m]:.3g}" for m in ("fit_s", "latency_p50_ms", "latency_p99_ms", "throughput_per_s")])
    lines += ["", "## Registered models (best family per DoF and direction)", "",
              "| model | family | version | score |", "|---|---|---|---|"]
    for name, entry in sorted(registered.items()):
        lines.append(f"| {name} | {entry['family']} | {entry['version']} | {entry['score']:.4g} |")
    lines += ["", "Families: " + "; ".join(f"`{k}` {v}" for k, v in FAMILY_LABELS.items()) + ".", ""]
    return "\n".join(lines)


def run_compare(params: dict) -> str:
    """Stage ``compare``: write reports/results.md from reports/results.csv and the registry summary."""
    import json
    from pathlib import Path

    from carmkin.files import write_atomic
    from carmkin.tracking import git_commit

    results = pd.read_csv("reports/results.csv")
    registered = json.loads(Path("reports/metrics/results.json").read_text())["registered"]
    text = comparison_markdown(results, registered, "make repro", git_commit())
    write_atomic("reports/results.md", lambda tmp: tmp.write_text(text))
    return text


REPORT_FIGURES = Path("reports/figures/report")
HEATMAP_METRICS = ("mae", "rmse", "r2")
SPLITS = ("train", "val", "test")


def _image(path: Path, alt: str) -> str:
    return f"![{alt}]({path.relative_to('reports').as_posix()})"


def _component_tables(results: pd.DataFrame, dof: int, direction: str) -> list[str]:
    part = results[(results["dof"] == dof) & (results["direction"] == direction) & results["split"].isin(SPLITS)
                   & results["metric"].isin(["mae", "r2"])]
    components = [c for c in dict.fromkeys(part["component"]) if c not in ("overall",)] + ["overall"]
    lines = [f"| family | split | {' | '.join(components)} |", "|---|---|" + "---|" * len(components)]
    for (family, split), rows in part.groupby(["family", "split"], sort=False):
        values = rows.set_index(["component", "metric"])["value"]
        lines.append(f"| {family} | {split} | " + " | ".join(
            f"{values[c, 'mae']:.3g} / {values[c, 'r2']:.4f}" for c in components) + " |")
    return lines


def _heatmap_figures(results: pd.DataFrame, dof: int, direction: str, folder: Path) -> list[str]:
    from carmkin import plots

    lines = []
    for metric in HEATMAP_METRICS:
        part = results[(results["dof"] == dof) & (results["direction"] == direction) & (results["metric"] == metric)
                       & results["split"].isin(SPLITS) & (results["component"] != "overall")]
        path = plots.heatmaps(part, SPLITS, f"{dof}-DoF {direction.upper()} {metric.upper()} (mm / deg)",
                              folder / f"heatmap_{direction}_{metric}_dof{dof}.png")
        lines.append(_image(path, f"{metric} heatmap"))
    return lines


def _predicted_figure(dof: int, direction: str, family: str, folder: Path, seed: int) -> str:
    from carmkin import dataset, plots
    from carmkin.layout import learning_data, load_model, subsample

    samples, index = learning_data(dof)
    inputs, outputs = subsample(dataset.learning_frames(samples, index, direction, "test"), 100, seed)
    model = load_model(dof, direction, family)
    units = {c.name: ("deg" if c.is_angle else "m") for c in model.task.components}
    path = plots.predicted_vs_true(outputs, model.predict(inputs), units,
                                   f"{dof}-DoF {direction.upper()}, {family}: 100 test samples",
                                   folder / f"predicted_{direction}_dof{dof}.png")
    return _image(path, "predicted vs true")


def _noise_lines(results: pd.DataFrame, sigmas: list[float]) -> list[str]:
    header = " | ".join(f"sigma {s:g}" for s in sigmas)
    lines = [f"| DoF | direction | family | {header} |", "|---|---|---|" + "---|" * len(sigmas)]
    overall = results[(results["component"] == "overall") & (results["split"] == "test")]
    return lines + _table(overall, ["dof", "direction", "family"], lambda v: [
        f"{v['overall', f'mae_noise{s:g}']:.3g} +- {v['overall', f'mae_noise{s:g}_std']:.2g}" for s in sigmas])


def _domain_lines(results: pd.DataFrame) -> list[str]:
    lines = ["| DoF | direction | family | test (stratified) | domain_val (held-in clusters) | "
             "domain_test (withheld clusters) |", "|---|---|---|---|---|---|"]
    overall = results[(results["component"] == "overall") & (results["metric"] == "mae")]
    for (dof, direction, family), part in overall.groupby(["dof", "direction", "family"]):
        values = part.set_index("split")["value"]
        lines.append(f"| {dof} | {direction} | {family} | " + " | ".join(
            f"{values[s]:.3g}" for s in ("test", "domain_val", "domain_test")) + " |")
    return lines


def _revalidate_lines(results: pd.DataFrame, dofs: list[int]) -> list[str]:
    import json

    part = results[results["component"] == "revalidate"]
    lines = ["| family | " + " | ".join(f"{d}-DoF" for d in dofs) + " |", "|---|" + "---|" * len(dofs)]
    for family, rows in part.groupby("family", sort=False):
        values = rows.set_index(["dof", "metric"])["value"]
        lines.append(f"| {family} | " + " | ".join(
            f"{100 * values[d, 'collision_free']:.2f}% ({100 * values[d, 'valid']:.1f}% valid)" for d in dofs) + " |")
    lines += ["", "Cross-check of python-fcl against coal (the generator's engine) on uniform configurations:", "",
              "| DoF | configurations | agreement | disagreements | collision rate (coal / fcl) |", "|---|---|---|---|---|"]
    for dof in dofs:
        check = json.loads((Path("reports/metrics/revalidate") / f"dof{dof}.json").read_text())
        lines.append(f"| {dof} | {check['n']} | {100 * check['agreement']:.3f}% | {check['disagreements']} | "
                     f"{100 * check['collision_rate_coal']:.1f}% / {100 * check['collision_rate_fcl']:.1f}% |")
    return lines


def _baseline_lines(dofs: list[int]) -> list[str]:
    import json

    lines = ["| DoF | method | model | poses | success | p50 (us) | p99 (us) | iterations (mean) | collides |",
             "|---|---|---|---|---|---|---|---|---|"]
    fk = ["| DoF | FK | latency p50 (us) | latency p99 (us) | batch throughput (/s) | test MAE overall |",
          "|---|---|---|---|---|---|"]
    for dof in dofs:
        summary = json.loads((Path("reports/metrics/baseline") / f"dof{dof}.json").read_text())
        for method, row in summary["ik"].items():
            lines.append(f"| {dof} | {method} | {row['model_family'] or '-'} | {row['n']} | {100 * row['success']:.2f}% | "
                         f"{row['time_us_p50']:.0f} | {row['time_us_p99']:.0f} | {row['iterations_mean']:.2f} | "
                         f"{100 * row['collides']:.2f}% |")
        for name, row in summary["fk"].items():
            mae = f"{row['mae_overall']:.3g}" if "mae_overall" in row else "exact (reference)"
            fk.append(f"| {dof} | {name} | {row['latency_p50_us']:.1f} | {row['latency_p99_us']:.1f} | "
                      f"{row['throughput_per_s']:.3g} | {mae} |")
    return lines + ["", *fk]


def study_markdown(params: dict, results: pd.DataFrame, registered: dict, commit: str) -> str:
    """``reports/report.md``: every table and figure of the study (writes the report figures)."""
    from carmkin.config import get

    dofs = [int(d) for d in get(params, "dofs")]  # type: ignore[union-attr]
    seed = int(get(params, "train.seed"))  # type: ignore[arg-type]
    folder = REPORT_FIGURES
    lines = [
        "# carmkin study report", "",
        f"Profile `{get(params, 'profile.name')}`, commit `{commit}`, generated by the `report` stage of "
        "`make repro` from `reports/results.csv` and the stage tables under `reports/`. Units: mm for "
        "translations and prismatic joints, degrees for angles (wrapped). Every number below is in "
        "`reports/results.csv` or the stage's table; every figure is also an MLflow artifact of the `report` run.", "",
        "## Paper against carmkin, same cells", "", *paper_cell_lines(results), "",
        "## Registered models (best family per DoF and direction)", "",
        "| model | family | score |", "|---|---|---|",
        *[f"| {name} | {e['family']} | {e['score']:.4g} |" for name, e in sorted(registered.items())], "",
    ]
    for dof in dofs:
        lines += [f"## {dof}-DoF", ""]
        for direction in get(params, "train.directions"):  # type: ignore[union-attr]
            family = registered[f"carmkin-{direction}-{dof}dof"]["family"]
            lines += [f"### {dof}-DoF {direction.upper()}: MAE / R2 per family, split and component", "",
                      *_component_tables(results, dof, direction), "",
                      *_heatmap_figures(results, dof, direction, folder), "",
                      f"Predicted against true for the registered model ({family}):", "",
                      _predicted_figure(dof, direction, family, folder, seed), "",
                      _image(Path("reports/figures/robustness") / f"dof{dof}" / f"{direction}.png", "noise curves"),
                      ""]
    sigmas = [0.0, *map(float, get(params, "robustness.sigmas"))]  # type: ignore[arg-type]
    lines += ["## Noise robustness (test, overall MAE, mean +- std over repeats)", "",
              f"Gaussian noise of std sigma (in training standard deviations of each encoded feature), "
              f"{get(params, 'robustness.repeats')} repeats per sigma.", "", *_noise_lines(results, sigmas), "",
              "## Domain-level validation (overall MAE)", "",
              "Each family refit with its tuned hyperparameters on the domain split's training clusters "
              f"(at most {get(params, 'domain.max_train_rows')} rows), beside the stratified test split of the "
              "main models.", "", *_domain_lines(results), "",
              "## Revalidation of predicted IK configurations (python-fcl, numpy FK; the paper's Table 7)", "",
              "Collision-free share of every predicted test configuration (valid = within limits, collision-free "
              "and FK within 1 mm and 1 deg of the pose). The paper: 100% at 9-DoF for all models; 5-DoF linear "
              "99.48%, RF/GBM 99.82%.", "", *_revalidate_lines(results, dofs), "",
              "## Interpretability (FK)", ""]
    for dof in get(params, "interpret.dofs"):  # type: ignore[union-attr]
        figures = Path("reports/figures/interpret") / f"dof{dof}"
        lines += [f"{dof}-DoF. The paper's GBM impurity importance: CL 0.566, TL 0.280, CW 0.153, the rest near 0.",
                  "", *[_image(p, p.stem) for p in sorted(figures.glob("*.png"))], ""]
    lines += ["## Runtime (test split; fit time summed over the component models)", "",
              "| DoF | direction | family | fit (s) | latency p50 (ms) | batch throughput (/s) |",
              "|---|---|---|---|---|---|",
              *_table(results[(results["split"] == "test") & (results["component"] == "runtime")],
                      ["dof", "direction", "family"], lambda v: [
                          f"{v['runtime', m]:.3g}" for m in ("fit_s", "latency_p50_ms", "throughput_per_s")]), "",
              "## IK baseline: ml, numeric and hybrid on test poses", "",
              "Success: FK within 0.01 mm and 0.01 deg of the pose, within the limits, collision-free. Times per "
              "solve include the model's batch prediction divided by the poses (ml, hybrid).", "",
              *_baseline_lines(dofs), ""]
    return "\n".join(lines)


def run_report(params: dict) -> str:
    """Stage ``report``: reports/report.md and its figures (the figure folder is emptied first; the
    Markdown file is written atomically once every figure exists)."""
    import json
    import shutil

    import mlflow

    from carmkin.files import write_atomic
    from carmkin.tracking import git_commit, stage_run

    results = pd.read_csv("reports/results.csv")
    registered = json.loads(Path("reports/metrics/results.json").read_text())["registered"]
    shutil.rmtree(REPORT_FIGURES, ignore_errors=True)
    with stage_run(params, "report"):
        text = study_markdown(params, results, registered, git_commit())
        write_atomic("reports/report.md", lambda tmp: tmp.write_text(text))
        mlflow.log_artifact("reports/report.md")
        for folder in ("report", "robustness", "interpret"):
            if (Path("reports/figures") / folder).is_dir():
                mlflow.log_artifacts(str(Path("reports/figures") / folder), artifact_path=f"figures/{folder}")
    return text
