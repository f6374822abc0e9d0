"""``carmkin fk``: poses, collision status and clearance for the joint rows of a CSV file."""

from __future__ import annotations

from pathlib import Path

from tqdm import tqdm

from carmkin.choices import CONVENTION_COLUMN, DOF_CONFIGURATIONS, POSE_COMPONENTS, check_dof
from carmkin.cli.csvfiles import FK_EXTRAS, check_limits, chosen_convention, read_checked, say_convention
from carmkin.files import atomic_path
from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.robot import CarmTable


def fk_command(
    dof: int | str,
    input_path: Path,
    output_path: Path,
    progress: bool = True,
    params_path: Path = Path("params.yaml"),
    convention: str | None = None,
) -> int:
    """``carmkin fk``: poses (rx ry rz in ``convention``, else ``robot.pose_convention`` of ``params_path``,
    zyx without one; recorded in a ``pose_convention`` column), collision status and clearance for the joint
    rows of a CSV file."""
    dof = check_dof(dof)
    source = str(input_path)
    convention, why = chosen_convention(convention, params_path)
    robot = CarmTable(dof, pose_convention=convention)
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
            out[CONVENTION_COLUMN] = convention
            report = checker.check(q)
            collides, clearance = FK_EXTRAS
            out[collides], out[clearance] = report.collides, report.clearance_m * 1000.0
            if rows == 0:
                say_convention("fk", convention, why)
            out.to_csv(tmp, mode="a", header=rows == 0, index=False)
            rows += len(chunk)
            bar.update(len(chunk))
    return rows
