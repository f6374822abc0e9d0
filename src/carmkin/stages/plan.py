"""Stage ``plan``: motion between collision-free configurations, measured per DoF.

Two sets of waypoints: seeded sequences of collision-free configurations from the test split
(``planning.stage.sequences`` x ``length``) and a tour of the named views at each of
``planning.stage.positions`` (each view placed where it is free nearest the position; a view no reachable
position of which is free fails with the measured reason). Per segment (``reports/plan/dof<N>.csv``): whether
the direct joint interpolation (the authors' approach) touches the table (certified check with a 1 um floor),
whether it keeps the near margin, the planner's status, durations in the drawn profile against the
time-optimal bound, the smallest clearance of the trajectory's rows, planning time. Summary in
``reports/metrics/plan/dof<N>.json``, figure ``reports/figures/plan_dof<N>.png``, all logged to MLflow.
"""

from __future__ import annotations

from dataclasses import dataclass

import mlflow
import numpy as np
import pandas as pd

from carmkin import settings
from carmkin.data.samples import learning_data, learning_frames
from carmkin.files import write_csv, write_json
from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.ik import AnalyticSolver
from carmkin.kinematics.robot import CarmTable
from carmkin.paths import PATHS
from carmkin.planning.planner import TourPlanner, Waypoint, joint_limits
from carmkin.planning.settings import PlanningSettings, PlanStageSettings, plan_stage, planning
from carmkin.planning.trajectory import sample, timed
from carmkin.planning.views import place_view
from carmkin.reporting import plots
from carmkin.tracking.runs import log_numbers, stage_run

#: The direct interpolation "touches the table" where the certified check with this floor (m) is blocked.
CONTACT_M = 1e-6


@dataclass(frozen=True)
class PlanStage:
    tracking: settings.TrackingSettings
    planning: PlanningSettings
    stage: PlanStageSettings
    rule: settings.IkRule
    solver: settings.SolverSettings


def configure(params: settings.Params, dof: int) -> PlanStage:
    return PlanStage(
        settings.tracking(params),
        planning(params),
        plan_stage(params),
        settings.ik_rule(params),
        settings.solver(params),
    )


def sequences(robot: CarmTable, stage: PlanStage, dof: int) -> list[list[Waypoint]]:
    """Seeded sequences of the test split's (collision-free) configurations."""
    samples, index = learning_data(PATHS, dof)
    joints = robot.to_si(learning_frames(samples, index, "fk", "test")[0][list(robot.codes)].to_numpy())
    rng = np.random.default_rng([stage.planning.seed, dof])
    drawn = rng.choice(len(joints), size=(stage.stage.sequences, stage.stage.length))
    return [[Waypoint(f"test {i}", q=joints[i]) for i in row] for row in drawn]


def tour(robot: CarmTable, stage: PlanStage, checker: CollisionChecker) -> list[Waypoint]:
    """The named views in conf order at each stage position, as poses (the IK picks the configurations): each
    placed where it is free nearest the position (:func:`carmkin.planning.views.place_view`), or, where no
    reachable position is free, a waypoint that says why."""
    waypoints = []
    for k, position in enumerate(stage.stage.positions):
        for name in stage.planning.views:
            found = place_view(robot, checker, stage.planning, stage.rule, name, position)
            pose = None if found.q is None else robot.fk(found.q[None]).as_components()[0]
            waypoints.append(Waypoint(f"{name} at position {k + 1}", pose=pose, impossible=found.reason))
    return waypoints


def measured(
    planner: TourPlanner, stage: PlanStage, waypoints: list[Waypoint], kind: str, run: int
) -> list[dict]:
    """One row per segment of one sequence of waypoints."""
    limits = joint_limits(planner.robot, stage.planning)
    origin, segments = planner.plan(waypoints)
    edges = timed(segments, limits, stage.planning.profile)
    trajectory = sample(segments, edges, limits, stage.planning.sample_period_s, origin)
    rows = []
    for k, segment in enumerate(segments):
        ends = (segment.vertices[0], segment.vertices[-1]) if len(segment.vertices) else None
        contact = planner.motion.check(*ends, CONTACT_M).blocked if ends is not None else np.nan
        mine = trajectory.q[trajectory.segment == segment.index]
        clearance = min((planner.motion.clearance(q) for q in mine), default=np.nan)
        rows.append(
            {
                "set": kind,
                "sequence": run,
                "segment": segment.index,
                "status": segment.status,
                "reason": segment.reason,
                "direct_touches": contact,
                "direct_keeps_margin": segment.status == "direct",
                "vertices": len(segment.vertices),
                "duration_s": trajectory.durations[k],
                "time_optimal_s": trajectory.bounds[k],
                "min_clearance_mm": clearance * 1000.0,
                "planning_ms": segment.planning_s * 1000.0,
            }
        )
    return rows


def summary(table: pd.DataFrame) -> dict:
    """Per set: shares of statuses, the direct interpolation's contacts, planner success, times, clearance."""
    out = {}
    for kind, rows in table.groupby("set", sort=False):
        reached = rows[rows["status"] != "failed"]
        detour = rows[rows["status"] != "direct"]
        moving = reached[reached["time_optimal_s"] > 0]
        ends = rows["direct_touches"].notna()
        out[kind] = {
            "segments": int(len(rows)),
            "direct": float((rows["status"] == "direct").mean()),
            "planned": float((rows["status"] == "planned").mean()),
            "failed": float((rows["status"] == "failed").mean()),
            "direct_interpolation_touches": float(rows.loc[ends, "direct_touches"].astype(bool).mean())
            if ends.any()
            else float("nan"),
            "planner_success": float((detour["status"] == "planned").mean()) if len(detour) else float("nan"),
            "duration_over_time_optimal_median": float(
                (moving["duration_s"] / moving["time_optimal_s"]).median()
            )
            if len(moving)
            else float("nan"),
            "min_clearance_mm": float(reached["min_clearance_mm"].min()) if len(reached) else float("nan"),
        }
        for status in ("direct", "planned"):
            times = rows.loc[rows["status"] == status, "planning_ms"]
            if len(times):
                out[kind][f"planning_ms_{status}_p50"] = float(np.percentile(times, 50))
                out[kind][f"planning_ms_{status}_p99"] = float(np.percentile(times, 99))
    return out


def run(stage: PlanStage, dof: int) -> pd.DataFrame:
    robot = CarmTable(dof)
    with stage_run(stage.tracking, "plan", dof):
        planner = TourPlanner(AnalyticSolver(robot, stage.rule, None, stage.solver), stage.planning)
        rows = []
        for run_index, waypoints in enumerate(sequences(robot, stage, dof)):
            rows += measured(planner, stage, waypoints, "sequences", run_index)
        rows += measured(planner, stage, tour(robot, stage, planner.solver.checker), "tour", 0)
        table = pd.DataFrame(rows)
        write_csv(PATHS.table("plan", dof), table)
        numbers = summary(table)
        write_json(PATHS.metrics("plan", dof), {"dof": dof, "profile": stage.planning.profile, **numbers})
        plots.plan_figure(table, dof, PATHS.figure("plan", dof))
        log_numbers(numbers)
        mlflow.log_artifact(str(PATHS.table("plan", dof)))
        mlflow.log_artifact(str(PATHS.figure("plan", dof)))
    return table
