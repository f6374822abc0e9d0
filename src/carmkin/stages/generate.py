"""Stage ``generate``: sample, label and IK-label one DoF; write Parquet, summary and figure."""

from __future__ import annotations

from dataclasses import dataclass

import mlflow

from carmkin import settings
from carmkin.choices import DOF_CONFIGURATIONS
from carmkin.data.generation import generate, summarise
from carmkin.files import sha256_file, write_json, write_parquet
from carmkin.kinematics.redundancy import check_ik_rule
from carmkin.kinematics.robot import CarmTable
from carmkin.paths import PATHS
from carmkin.reporting import plots
from carmkin.tracking.runs import flatten, log_numbers, stage_run


@dataclass(frozen=True)
class GenerateStage:
    tracking: settings.TrackingSettings
    generation: settings.GenerationSettings


def configure(params: settings.Params, dof: int) -> GenerateStage:
    check_ik_rule(settings.ik_rule(params), CarmTable(max(DOF_CONFIGURATIONS)))
    return GenerateStage(settings.tracking(params), settings.generation(params, dof))


def run(stage: GenerateStage, dof: int, progress: bool = True) -> dict:
    generation = stage.generation
    with stage_run(stage.tracking, "generate", dof):
        mlflow.log_params(
            {
                "dof": dof,
                **flatten(
                    {
                        "generate": {
                            "seed": generation.seed,
                            "batch_size": generation.batch_size,
                            "n_free": generation.n_free,
                            "workers": generation.workers,
                        },
                        "robot": {
                            "near_margin_mm": generation.near_margin_mm,
                            "ik": {
                                "preferred": dict(generation.ik_preferred),
                                "weights": dict(generation.ik_weights),
                            },
                        },
                    }
                ),
            }
        )
        result = generate(generation, progress=progress)
        out = write_parquet(PATHS.samples(dof), result.frame)
        summary = summarise(result, generation)
        summary.update(file=str(out), sha256=sha256_file(out))
        summary_file = write_json(PATHS.metrics("generate", dof), summary)
        figure = plots.scatter_groups(
            result.frame,
            result.frame["label"].to_numpy(),
            plots.LABEL_COLOURS,
            f"{dof}-DoF samples by label (table-top frame)",
            PATHS.figure("workspace", dof),
        )
        log_numbers(summary)
        mlflow.set_tag("sha256", summary["sha256"])
        mlflow.log_artifact(str(summary_file))
        mlflow.log_artifact(str(figure))
    return summary
