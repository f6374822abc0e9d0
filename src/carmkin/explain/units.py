"""Were the paper's errors in other units, or its targets narrower? Every test cell in standardized units
(MAE / SD of the test target: the variance R2 divides by), scaled to [0, 1] (MAE / range of the test
target) and in SI (m, rad: printed at two decimals, a GBM error of millimetres reads 0.00); the target SD
the paper's own RMSE and R2 of a cell imply, beside carmkin's (hypothesis 6 of results.md)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from carmkin.data.samples import learning_data, learning_frames, subsample
from carmkin.explain.inputs import ExplainStage
from carmkin.kinematics.robot import CarmTable
from carmkin.learning.encoding import Task
from carmkin.paths import PATHS
from carmkin.reporting.paper import PAPER_SPREADS


def target_spread(stage: ExplainStage) -> pd.DataFrame:
    """Per DoF, direction and component: the SD and range (max - min) of the evaluate stage's test targets, in
    its units (mm for translations and prismatic joints, degrees), and whether it is an angle."""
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
                values = outputs[c.name].to_numpy(dtype=float) * (1.0 if c.is_angle else 1000.0)
                spread = {"sd": float(np.std(values)), "range": float(np.ptp(values)), "angle": c.is_angle}
                rows.append({"dof": dof, "direction": direction, "component": c.name, **spread})
    return pd.DataFrame(rows)


def standardized(results: pd.DataFrame, sd: pd.DataFrame) -> pd.DataFrame:
    """Per test cell of a component: MAE, RMSE, R2, the test target's SD, MAE / SD, MAE / range and MAE in SI
    (m or rad)."""
    test = results[(results["split"] == "test") & results["metric"].isin(["mae", "rmse", "r2"])]
    keys = ["profile", "dof", "direction", "family", "component"]
    wide = test.pivot_table(index=keys, columns="metric", values="value").reset_index()
    wide = wide.merge(sd, on=["dof", "direction", "component"])  # the components only
    wide["mae_per_sd"] = wide["mae"] / wide["sd"]
    wide["mae_per_range"] = wide["mae"] / wide["range"]
    wide["mae_si"] = np.where(wide["angle"].astype(bool), np.deg2rad(wide["mae"]), wide["mae"] / 1000.0)
    return wide[[*keys, "mae", "rmse", "r2", "sd", "mae_per_sd", "mae_per_range", "mae_si"]]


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
