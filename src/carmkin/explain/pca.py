"""How many components does PCA keep at ``explain.pca_variance``: on the standardized training inputs, and on
inputs whose joints lie on a regular lattice (``explain.lattice_levels`` values per joint)?"""

from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.decomposition import PCA
from sklearn.preprocessing import StandardScaler

from carmkin.choices import POSE_COMPONENTS
from carmkin.data.samples import learning_data, learning_frames
from carmkin.explain.inputs import ExplainStage
from carmkin.kinematics.robot import CarmTable
from carmkin.learning.encoding import Task
from carmkin.paths import PATHS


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
