"""Stage ``revalidate``: every predicted IK configuration of the test split checked with python-fcl and
numpy FK (no Pinocchio); and python-fcl cross-checked against the generator's engine (coal).

Metrics in ``reports/results.csv`` (IK, split ``test``, component ``revalidate``): shares
``within_limits``, ``collision_free`` (python-fcl), ``fk_consistent`` (FK in numpy within 1 mm
and 1 deg), ``valid`` (all three), and ``position_median_mm`` / ``rotation_median_deg``.
"""

from __future__ import annotations

from dataclasses import dataclass

import mlflow
import numpy as np
import pandas as pd

from carmkin import settings
from carmkin.choices import TRANSLATION_COMPONENTS
from carmkin.crosscheck.fcl_engine import FclCarmTable
from carmkin.data.samples import learning_data, learning_frames
from carmkin.files import write_csv, write_json
from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.robot import CarmTable, rotation_matrices
from carmkin.learning.metrics import geodesic_deg, tidy
from carmkin.learning.models import load_model, trained_families
from carmkin.paths import PATHS
from carmkin.tracking.runs import log_table, stage_run


@dataclass(frozen=True)
class RevalidateStage:
    tracking: settings.TrackingSettings
    revalidate: settings.RevalidateSettings


def configure(params: settings.Params, dof: int) -> RevalidateStage:
    return RevalidateStage(settings.tracking(params), settings.revalidate(params))


def crosscheck(dof: int, n: int, seed: int) -> tuple[dict, pd.DataFrame]:
    """Uniform configurations checked by coal (the generator's engine) and python-fcl: agreement and
    disagreements."""
    robot, engine = CarmTable(dof), FclCarmTable(dof)
    q = robot.sample_uniform(np.random.default_rng([seed, dof, 1]), n)
    coal = CollisionChecker(robot).check(q)
    flags, pairs = engine.collides(q)
    differ = np.flatnonzero(flags != coal.collides)
    distance = engine.distance(q[differ]) if len(differ) else np.zeros(0)
    joints = {c: robot.from_si(q[differ])[:, i] if len(differ) else [] for i, c in enumerate(robot.codes)}
    disagreements = pd.DataFrame(
        {
            "configuration": differ,
            **joints,
            "coal_collides": coal.collides[differ],
            "fcl_collides": flags[differ],
            "coal_clearance_mm": coal.clearance_m[differ] * 1000.0,
            "fcl_distance_mm": distance * 1000.0,
            "coal_pair": coal.pair[differ],
            "fcl_pair": [pairs[i] for i in differ],
        }
    )
    summary = {
        "n": n,
        "agreement": float(np.mean(flags == coal.collides)),
        "disagreements": int(len(differ)),
        "collision_rate_coal": float(coal.collides.mean()),
        "collision_rate_fcl": float(flags.mean()),
    }
    return summary, disagreements


def revalidated(
    engine: FclCarmTable, q: np.ndarray, poses: pd.DataFrame, convention: str = "zyx"
) -> dict[str, float]:
    """Shares of predicted joints (SI) within limits, free of contact and reaching their pose (python-fcl,
    numpy FK)."""
    within = np.all((q >= engine.lower - 1e-12) & (q <= engine.upper + 1e-12), axis=1)
    clipped = np.clip(q, engine.lower, engine.upper)
    collides, _ = engine.collides(clipped)
    translation, rotation = engine.pose(clipped)
    position_mm = np.linalg.norm(translation - poses[list(TRANSLATION_COMPONENTS)].to_numpy(), axis=1) * 1000
    rotation_deg = geodesic_deg(rotation, rotation_matrices(poses, convention))
    consistent = (position_mm < 1.0) & (rotation_deg < 1.0)
    return {
        "within_limits": float(within.mean()),
        "collision_free": float(1 - collides.mean()),
        "fk_consistent": float(consistent.mean()),
        "valid": float((within & ~collides & consistent).mean()),
        "position_median_mm": float(np.median(position_mm)),
        "rotation_median_deg": float(np.median(rotation_deg)),
    }


def run(stage: RevalidateStage, dof: int) -> pd.DataFrame:
    revalidate = stage.revalidate
    samples, index = learning_data(PATHS, dof)
    poses, _ = learning_frames(samples, index, "ik", "test")
    engine = FclCarmTable(dof)
    tables = []
    with stage_run(stage.tracking, "revalidate", dof):
        summary, disagreements = crosscheck(dof, revalidate.crosscheck_samples, revalidate.seed)
        write_csv(PATHS.crosscheck(dof), disagreements)
        for family in trained_families(PATHS.training_summary(dof)):
            model = load_model(PATHS.model(dof, "ik", family))
            robot = model.task.robot
            q = robot.to_si(model.predict(poses)[list(robot.codes)].to_numpy())
            cells = revalidated(engine, q, poses, robot.pose_convention)
            tables.append(
                tidy(
                    {"test": {"revalidate": cells}},
                    profile=stage.tracking.profile,
                    dof=dof,
                    direction="ik",
                    family=family,
                )
            )
        table = pd.concat(tables, ignore_index=True)
        write_csv(PATHS.table("revalidate", dof), table)
        summary["n_test_poses"] = len(poses)
        summary["collision_free"] = {
            r.family: float(r.value) for r in table[table["metric"] == "collision_free"].itertuples()
        }
        write_json(PATHS.metrics("revalidate", dof), summary)
        mlflow.log_metrics(
            {
                "crosscheck.agreement": summary["agreement"],
                "crosscheck.disagreements": summary["disagreements"],
            }
        )
        log_table(table)
        mlflow.log_artifact(str(PATHS.table("revalidate", dof)))
    return table
