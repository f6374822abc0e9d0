"""``reports/report.md`` (stage ``report``): every table and figure of the study, as Markdown."""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from carmkin.paths import PATHS
from carmkin.reporting import plots
from carmkin.reporting.comparison import paper_cell_lines, task_space_lines
from carmkin.reporting.evidence import PAPER_FAMILIES
from carmkin.reporting.markdown import image, table_rows

REPORT_FIGURES = PATHS.stage_figures("report")
HEATMAP_METRICS = ("mae", "rmse", "r2")
SPLITS = ("train", "val", "test")


def _component_tables(results: pd.DataFrame, dof: int, direction: str) -> list[str]:
    part = results[
        (results["dof"] == dof)
        & (results["direction"] == direction)
        & results["split"].isin(SPLITS)
        & results["metric"].isin(["mae", "r2"])
    ]
    components = [c for c in dict.fromkeys(part["component"]) if c not in ("overall",)] + ["overall"]
    lines = [f"| family | split | {' | '.join(components)} |", "|---|---|" + "---|" * len(components)]
    for (family, split), rows in part.groupby(["family", "split"], sort=False):
        values = rows.set_index(["component", "metric"])["value"]
        lines.append(
            f"| {family} | {split} | "
            + " | ".join(f"{values[c, 'mae']:.3g} / {values[c, 'r2']:.4f}" for c in components)
            + " |"
        )
    return lines


def _heatmap_figures(results: pd.DataFrame, dof: int, direction: str, folder: Path) -> list[str]:
    lines = []
    for metric in HEATMAP_METRICS:
        part = results[
            (results["dof"] == dof)
            & (results["direction"] == direction)
            & (results["metric"] == metric)
            & results["split"].isin(SPLITS)
            & (results["component"] != "overall")
        ]
        path = plots.heatmaps(
            part,
            SPLITS,
            f"{dof}-DoF {direction.upper()} {metric.upper()} (mm / deg)",
            folder / f"heatmap_{direction}_{metric}_dof{dof}.png",
        )
        lines.append(image(path, f"{metric} heatmap"))
    return lines


def _noise_lines(results: pd.DataFrame, sigmas: list[float]) -> list[str]:
    header = " | ".join(f"sigma {s:g}" for s in sigmas)
    lines = [f"| DoF | direction | family | {header} |", "|---|---|---|" + "---|" * len(sigmas)]
    overall = results[(results["component"] == "overall") & (results["split"] == "test")]
    return lines + table_rows(
        overall,
        ["dof", "direction", "family"],
        lambda v: [
            f"{v['overall', f'mae_noise{s:g}']:.3g} +- {v['overall', f'mae_noise{s:g}_std']:.2g}"
            for s in sigmas
        ],
    )


def _domain_lines(results: pd.DataFrame) -> list[str]:
    lines = [
        "| DoF | direction | family | test (stratified) | domain_val (held-in clusters) | "
        "domain_test (withheld clusters) |",
        "|---|---|---|---|---|---|",
    ]
    overall = results[(results["component"] == "overall") & (results["metric"] == "mae")]
    for (dof, direction, family), part in overall.groupby(["dof", "direction", "family"]):
        values = part.set_index("split")["value"]
        lines.append(
            f"| {dof} | {direction} | {family} | "
            + " | ".join(f"{values[s]:.3g}" for s in ("test", "domain_val", "domain_test"))
            + " |"
        )
    return lines


def _revalidate_lines(results: pd.DataFrame, dofs: list[int]) -> list[str]:
    part = results[results["component"] == "revalidate"]
    lines = ["| family | " + " | ".join(f"{d}-DoF" for d in dofs) + " |", "|---|" + "---|" * len(dofs)]
    for family, rows in part.groupby("family", sort=False):
        values = rows.set_index(["dof", "metric"])["value"]
        lines.append(
            f"| {family} | "
            + " | ".join(
                f"{100 * values[d, 'collision_free']:.2f}% ({100 * values[d, 'valid']:.1f}% valid)"
                for d in dofs
            )
            + " |"
        )
    lines += [
        "",
        "Cross-check of python-fcl against coal (the generator's engine) on uniform configurations:",
        "",
        "| DoF | configurations | agreement | disagreements | collision rate (coal / fcl) |",
        "|---|---|---|---|---|",
    ]
    for dof in dofs:
        check = json.loads(PATHS.metrics("revalidate", dof).read_text())
        lines.append(
            f"| {dof} | {check['n']} | {100 * check['agreement']:.3f}% | {check['disagreements']} | "
            f"{100 * check['collision_rate_coal']:.1f}% / {100 * check['collision_rate_fcl']:.1f}% |"
        )
    return lines


def _assess_lines(dofs: list[int]) -> list[str]:
    """Per DoF and direction, each family's worst landmark at the isocentre (median, p95), the shares within 1
    and 5 mm, and (IK) the median NCC of its DRRs of the aimed views."""
    lines = [
        "| DoF | direction | family | isocentre mm, median | p95 | detector mm, median | within 1 mm | "
        "within 5 mm | DRR NCC, median |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for dof in dofs:
        summary = json.loads(PATHS.metrics("assess", dof).read_text())
        for direction in ("ik", "fk"):
            for family, n in summary.get(direction, {}).items():
                drr = f"{n['drr_ncc_median']:.4f}" if "drr_ncc_median" in n else ""
                lines.append(
                    f"| {dof} | {direction} | {family} | {n['isocentre_mm_median']:.3g} | "
                    f"{n['isocentre_mm_p95']:.3g} | {n['detector_mm_median']:.3g} | "
                    f"{100 * n['within_1mm']:.1f}% | {100 * n['within_5mm']:.1f}% | {drr} |"
                )
    figures = [image(PATHS.figure("assess", dof), f"assess {dof}-DoF") for dof in dofs]
    return [*lines, "", *[f for f, d in zip(figures, dofs) if PATHS.figure("assess", d).is_file()]]


def _baseline_lines(dofs: list[int]) -> list[str]:
    lines = [
        "| DoF | poses | method | model | n | success | p50 (us) | p99 (us) | iterations (mean) | collides |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    seeds = [
        "| DoF | hybrid seed | seed (us/pose) | success | p50 (us) | iterations (mean) | chosen |",
        "|---|---|---|---|---|---|---|",
    ]
    joints = ["| DoF | ml family | joint MAE against the analytic solution (m or deg) |", "|---|---|---|"]
    fk = [
        "| DoF | FK | latency p50 (us) | latency p99 (us) | batch throughput (/s) | test MAE overall |",
        "|---|---|---|---|---|---|",
    ]
    for dof in dofs:
        summary = json.loads(PATHS.metrics("baseline", dof).read_text())
        for poses in ("ik", "near"):
            for method, row in summary[poses].items():
                lines.append(
                    f"| {dof} | {'test' if poses == 'ik' else 'near the table'} | {method} | "
                    f"{row['model_family'] or '-'} | {row['n']} | {100 * row['success']:.2f}% | "
                    f"{row['time_us_p50']:.0f} | {row['time_us_p99']:.0f} | {row['iterations_mean']:.2f} | "
                    f"{100 * row['collides']:.2f}% |"
                )
        for seed, row in summary["hybrid_seeds"].items():
            marker = "yes" if seed == summary["hybrid_seed"] else ""
            seeds.append(
                f"| {dof} | {seed} | {row['seed_us']:.1f} | {100 * row['success']:.2f}% | "
                f"{row['time_us_p50']:.0f} | {row['iterations_mean']:.2f} | {marker} |"
            )
        for family, errors in summary["ml_vs_analytic_joint_mae"].items():
            joints.append(
                f"| {dof} | {family} | " + ", ".join(f"{j} {v:.3g}" for j, v in errors.items()) + " |"
            )
        for name, row in summary["fk"].items():
            mae = f"{row['mae_overall']:.3g}" if "mae_overall" in row else "exact (reference)"
            fk.append(
                f"| {dof} | {name} | {row['latency_p50_us']:.1f} | {row['latency_p99_us']:.1f} | "
                f"{row['throughput_per_s']:.3g} | {mae} |"
            )
    return lines + ["", *seeds, "", *joints, "", *fk]


def _plan_lines(dofs: list[int]) -> list[str]:
    lines = [
        "| DoF | waypoints | segments | direct interpolation touches the table | direct | planned | failed | "
        "planner success | planning p50 / p99 direct (ms) | planning p50 / p99 planned (ms) | "
        "duration / time-optimal (median) | min clearance (mm) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    figures = []
    for dof in dofs:
        summary = json.loads(PATHS.metrics("plan", dof).read_text())
        for kind in ("sequences", "tour"):
            row = summary[kind]

            def times(status: str, row=row) -> str:
                key = f"planning_ms_{status}"
                return f"{row[key + '_p50']:.0f} / {row[key + '_p99']:.0f}" if key + "_p50" in row else "-"

            def shown(key: str, form: str = "{:.1%}", row=row) -> str:
                return "-" if row[key] != row[key] else form.format(row[key])  # NaN: nothing to measure

            lines.append(
                f"| {dof} | {'test configurations' if kind == 'sequences' else 'named views'} | "
                f"{row['segments']} | {shown('direct_interpolation_touches')} | {shown('direct')} | "
                f"{shown('planned')} | {shown('failed')} | {shown('planner_success')} | {times('direct')} | "
                f"{times('planned')} | {shown('duration_over_time_optimal_median', '{:.3f}')} | "
                f"{shown('min_clearance_mm', '{:.1f}')} |"
            )
        figures.append(f"![{dof}-DoF planning](figures/plan_dof{dof}.png)")
    return lines + ["", *figures]


@dataclass(frozen=True)
class StudyScope:
    """What the report covers: the profile, DoFs and directions, and the review stages' settings it quotes."""

    profile: str
    dofs: tuple[int, ...]
    directions: tuple[str, ...]
    sigmas: tuple[float, ...]
    noise_repeats: int
    noise_rows: int  # robustness.max_rows: its seeded subsample of the test rows
    domain_train_rows: int
    interpret_dofs: tuple[int, ...]


#: ``(dof, direction, family, figure path) -> path``: draws the registered model's predictions against the
#: truth.
PredictedFigure = Callable[[int, str, str, Path], Path]


def stage_time_table(times: Sequence[tuple[str, str, float]]) -> list[str]:
    """report.md's "Stage times" rows: (stage, DoF or "", seconds) each, then their sum (``python -m
    carmkin.bench.projection --report`` reads them back)."""
    lines = ["| stage | DoF | wall time (s) |", "|---|---|---|"]
    lines += [f"| {stage} | {dof or '-'} | {seconds:.1f} |" for stage, dof, seconds in times]
    total = sum(seconds for _, _, seconds in times)
    return [*lines, f"| all of the above | | {total:.1f} ({total / 60:.1f} min) |"]


def study_markdown(
    scope: StudyScope,
    results: pd.DataFrame,
    registered: dict,
    commit: str,
    predicted_figure: PredictedFigure,
    times: Sequence[tuple[str, str, float]] = (),
    supplementary_figure: PredictedFigure | None = None,
) -> str:
    """``reports/report.md``: every table and figure of the study (writes the report figures); ``times``: the
    pipeline run's stage wall times, from its MLflow records; ``supplementary_figure``: the paper's
    supplementary figures, drawn for the largest DoF's IK."""
    dofs = list(scope.dofs)
    lines = _intro_lines(scope, results, registered, commit)
    lines += _dof_lines(scope, results, registered, predicted_figure, dofs)
    if supplementary_figure is not None:
        lines += _supplementary_lines(results, max(dofs), supplementary_figure)
    lines += _robustness_to_assess_lines(scope, results, dofs)
    lines += _interpret_lines(scope)
    lines += _task_space_to_stage_time_lines(results, dofs, times)
    return "\n".join(lines)


def _intro_lines(scope: StudyScope, results: pd.DataFrame, registered: dict, commit: str) -> list[str]:
    return [
        "# carmkin study report",
        "",
        f"Profile `{scope.profile}`, commit `{commit}`, generated by the `report` stage of "
        "`make repro` from `reports/results.csv` and the stage tables under `reports/`. Units: mm for "
        "translations and prismatic joints, degrees for angles (wrapped). Every number below is in "
        "`reports/results.csv` or the stage's table; every figure is also an MLflow artifact of the "
        "`report` run.",
        "",
        "## Paper against carmkin, same cells",
        "",
        *paper_cell_lines(results),
        "",
        "## Registered models (best family per DoF and direction)",
        "",
        "| model | family | score |",
        "|---|---|---|",
        *[f"| {name} | {e['family']} | {e['score']:.4g} |" for name, e in sorted(registered.items())],
        "",
    ]


def _dof_lines(scope, results, registered, predicted_figure, dofs) -> list[str]:
    """Per DoF and direction: the component tables, the heat maps, predicted against true, noise curves."""
    folder, lines = REPORT_FIGURES, []
    for dof in dofs:
        lines += [f"## {dof}-DoF", ""]
        for direction in scope.directions:
            family = registered[f"carmkin-{direction}-{dof}dof"]["family"]
            lines += [
                f"### {dof}-DoF {direction.upper()}: MAE / R2 per family, split and component",
                "",
                *_component_tables(results, dof, direction),
                "",
                *_heatmap_figures(results, dof, direction, folder),
                "",
                f"Predicted against true for the registered model ({family}):",
                "",
                image(
                    predicted_figure(dof, direction, family, folder / f"predicted_{direction}_dof{dof}.png"),
                    "predicted vs true",
                ),
                "",
                image(PATHS.stage_figure("robustness", dof, direction), "noise curves"),
                "",
            ]
    return lines


def _supplementary_lines(results: pd.DataFrame, dof: int, draw: PredictedFigure) -> list[str]:
    """The paper's supplementary figures S1-S7: every joint of 100 test samples, predicted and true in row
    order, one figure per family of the paper's seven (IK at ``dof``)."""
    trained = set(results[(results["dof"] == dof) & (results["direction"] == "ik")]["family"])
    families = [f for f in PAPER_FAMILIES if f in trained]
    lines = [
        f"## {dof}-DoF IK, the paper's supplementary figures: predicted and true joints of test samples",
        "",
    ]
    for family in families:
        path = draw(dof, "ik", family, REPORT_FIGURES / f"supplementary_ik_{family}_dof{dof}.png")
        lines += [image(path, f"{family}: predicted and true joints"), ""]
    return lines


def _robustness_to_assess_lines(scope: StudyScope, results: pd.DataFrame, dofs: list[int]) -> list[str]:
    """Noise robustness, domain-level validation, revalidation and the clinical assessment."""
    sigmas = [0.0, *scope.sigmas]
    return [
        "## Noise robustness (test, overall MAE, mean +- std over repeats)",
        "",
        f"Gaussian noise of std sigma (in training standard deviations of each encoded feature), "
        f"{scope.noise_repeats} repeats per sigma, on a seeded subsample of at most {scope.noise_rows:,} "
        "test rows (robustness.max_rows): at sigma 0 the values differ from the evaluate stage's, scored on "
        "its own subsample (evaluate.max_rows).",
        "",
        *_noise_lines(results, sigmas),
        "",
        "## Domain-level validation (overall MAE)",
        "",
        "Each family refit with its tuned hyperparameters on the domain split's training clusters "
        f"(at most {scope.domain_train_rows} rows), beside the stratified test split of the "
        "main models.",
        "",
        *_domain_lines(results),
        "",
        "## Revalidation of predicted IK configurations (python-fcl, numpy FK; the paper's Table 7)",
        "",
        "Collision-free share of every predicted test configuration (valid = within limits, collision-free "
        "and FK within 1 mm and 1 deg of the pose). The paper: 100% at 9-DoF for all models; 5-DoF linear "
        "99.48%, RF/GBM 99.82%.",
        "",
        *_revalidate_lines(results, dofs),
        "",
        "## Clinical assessment: the image each model would give (stage assess)",
        "",
        "The paper's abstract promises a clinical assessment through simulated X-ray generation. Each test "
        "pose is the view asked for; each IK family's answer (and the exact IK's) images it through its own "
        "projection matrix, each FK family's predicted pose is taken as the imaging geometry (a pose prior). "
        "Landmarks: the pose's isocentre and the corners of a 100 mm cube around it (assess.cube_mm); per "
        "test row its worst landmark, in mm at the detector and back-projected to the isocentre plane "
        "(divided by "
        "the magnification, 1.85). DRR NCC: views aimed at the example patient's structures (assess), the "
        "requested view's DRR against each IK family's (docs/imaging.md).",
        "",
        *_assess_lines(dofs),
        "",
    ]


def _interpret_lines(scope: StudyScope) -> list[str]:
    lines = ["## Interpretability (FK)", ""]
    for dof in scope.interpret_dofs:
        figures = PATHS.stage_figures("interpret", dof)
        lines += [
            f"{dof}-DoF. The paper's GBM impurity importance: CL 0.566, TL 0.280, CW 0.153, the rest near 0.",
            "",
            *[image(p, p.stem) for p in sorted(figures.glob("*.png"))],
            "",
        ]
    return lines


def _task_space_to_stage_time_lines(results: pd.DataFrame, dofs: list[int], times) -> list[str]:
    """IK in task space, runtime, the IK baseline, motion planning and the stage times."""
    lines: list[str] = []
    lines += ["## Inverse kinematics in task space", "", *task_space_lines(results), ""]
    lines += [
        "## Runtime (test split; fit time summed over the component models)",
        "",
        "| DoF | direction | family | fit (s) | latency p50 (ms) | batch throughput (/s) |",
        "|---|---|---|---|---|---|",
        *table_rows(
            results[(results["split"] == "test") & (results["component"] == "runtime")],
            ["dof", "direction", "family"],
            lambda v: [f"{v['runtime', m]:.3g}" for m in ("fit_s", "latency_p50_ms", "throughput_per_s")],
        ),
        "",
        "## IK baseline: analytic, ml, numeric and hybrid on test poses and next to the table",
        "",
        "Success: FK within 0.01 mm and 0.01 deg of the pose, within the limits, collision-free. Poses "
        "next to the table: those of near samples (collision-free, within the near margin). ml is the "
        "registered family; hybrid uses the seed family chosen per DoF (the fastest reaching 99.9% of "
        "the test poses; every family's hybrid below). Times per solve include the model's batch "
        "prediction divided by the poses (ml, hybrid); analytic: its share of the closed form over all "
        "poses plus its own collision checks and search (figures: baseline_dof<N>.png).",
        "",
        *_baseline_lines(dofs),
        "",
        "## Motion between configurations: direct interpolation against planning (stage plan)",
        "",
        "Waypoints: seeded sequences of collision-free test configurations, and a tour of the named views "
        "(planning.views) at the table positions of planning.stage. The direct joint interpolation between "
        "two collision-free configurations (the authors' approach) is checked along its whole length "
        "(certified, conservative advancement); where it touches the table or comes nearer than "
        "planning.near_margin_mm, OMPL's RRT-Connect plans around it. Planner success: planned among the "
        "segments that needed a detour; failed also counts waypoints with no collision-free solution. "
        "Durations in planning.profile against the time-optimal rest-to-rest bound of the same path; "
        "clearance over the trajectory's rows (docs/planning.md).",
        "",
        *_plan_lines(dofs),
        "",
        "## Stage times (this pipeline run's MLflow records)",
        "",
        "Wall time of each stage run of this pipeline execution (the runs sharing its `pipeline_id` tag; the "
        "latest run per stage and DoF, in the order they ran), as MLflow recorded them; a stage's process "
        "start-up (imports, opening the store) is outside its run. This report's own run is not included.",
        "",
        *stage_time_table(times),
        "",
    ]
    return lines
