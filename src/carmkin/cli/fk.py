"""``carmkin fk``: poses, collision status and clearance for the joint rows of a CSV file."""

from __future__ import annotations

from pathlib import Path

from tqdm import tqdm

from carmkin.choices import DOF_CONFIGURATIONS, POSE_COMPONENTS, check_dof
from carmkin.cli.csvfiles import check_limits, read_checked
from carmkin.config import compose, load_params
from carmkin.files import atomic_path
from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.robot import CarmTable
from carmkin.settings import Params, pose_convention


def fk_command(
    dof: int | str,
    input_path: Path,
    output_path: Path,
    progress: bool = True,
    params_path: Path = Path("params.yaml"),
) -> int:
    """``carmkin fk``: poses (rx ry rz in ``robot.pose_convention`` of ``params_path``, zyx without one),
    collision status and clearance for the joint rows of a CSV file."""
    dof = check_dof(dof)
    source = str(input_path)
    params = Params(load_params(params_path) if params_path.is_file() else compose([]))
    robot = CarmTable(dof, pose_convention=pose_convention(params))
    checker = CollisionChecker(robot)
    expected = list(DOF_CONFIGURATIONS[dof])
    rows = 0
    what = f"a {dof}-DoF joint file"
    with atomic_path(output_path) as tmp, tqdm(desc="carmkin fk", unit="rows", disable=not progress) as bar:
        for first_row, chunk, values in read_checked(
            input_path, expected, what, "prismatic joints in m, revolute in deg"
        ):
            check_limits(robot, values, first_row, source)
            q = robot.to_si(values)
            out = chunk.copy()
            out[list(POSE_COMPONENTS)] = robot.fk(q).as_components()
            report = checker.check(q)
            out["collides"] = report.collides
            out["clearance_mm"] = report.clearance_m * 1000.0
            out.to_csv(tmp, mode="a", header=rows == 0, index=False)
            rows += len(chunk)
            bar.update(len(chunk))
    return rows
