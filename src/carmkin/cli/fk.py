"""``carmkin fk``: poses, collision status and clearance for the joint rows of a CSV file."""

from __future__ import annotations

import argparse
from pathlib import Path

from tqdm import tqdm

from carmkin.choices import CONVENTION_COLUMN, DOF_CONFIGURATIONS, POSE_COMPONENTS, check_dof
from carmkin.cli.arguments import check_chunk_rows, chunk_argument, file_arguments, params_argument
from carmkin.cli.csvfiles import (
    FK_CHUNK_ROWS,
    FK_EXTRAS,
    check_input,
    check_limits,
    check_output,
    chosen_convention,
    read_checked,
    say_convention,
)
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
    chunk_rows: int = FK_CHUNK_ROWS,
) -> int:
    """``carmkin fk``: poses (rx ry rz in ``convention``, else ``robot.pose_convention`` of ``params_path``,
    zyx without one; recorded in a ``pose_convention`` column), collision status and clearance for the joint
    rows of a CSV file, ``chunk_rows`` at a time."""
    dof = check_dof(dof)
    check_chunk_rows(chunk_rows)
    check_input(input_path)
    check_output("--output", output_path, [input_path])
    source = str(input_path)
    convention, why = chosen_convention(convention, params_path)
    robot = CarmTable(dof, pose_convention=convention)
    checker = CollisionChecker(robot)
    expected = list(DOF_CONFIGURATIONS[dof])
    rows = 0
    what = f"a {dof}-DoF joint file"
    with atomic_path(output_path) as tmp, tqdm(desc="carmkin fk", unit="rows", disable=not progress) as bar:
        for first_row, chunk, values in read_checked(
            input_path, expected, what, "prismatic joints in m, revolute in deg", chunk_rows=chunk_rows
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


DESCRIPTION = (
    "Read joint columns by code (CL CV CW CH CT CO TV TL TT; prismatic in m, "
    "revolute in deg) and write the same rows plus tx ty tz (m), rx ry rz (deg; C-arm isocentre "
    "in the table-top frame; params.yaml robot.pose_convention: zyx, the default, is "
    "R = Rz(rz) Ry(ry) Rx(rx), xyz is R = Rx(rx) Ry(ry) Rz(rz), the paper's), collides "
    "and clearance_mm (empty when colliding)."
)


def arguments(verb: argparse.ArgumentParser) -> None:
    file_arguments(verb, "CSV with exactly the DoF's joint columns")
    params_argument(verb, " for robot.pose_convention (zyx without one)")
    chunk_argument(verb, FK_CHUNK_ROWS)
    verb.add_argument(
        "--convention",
        default=None,
        help="rx ry rz as zyx (R = Rz Ry Rx) or xyz (R = Rx Ry Rz, the paper's); default: "
        "robot.pose_convention of --params, zyx without one. Recorded in the output's pose_convention column",
    )


def run(args: argparse.Namespace) -> int:
    rows = fk_command(
        args.dof,
        args.input,
        args.output,
        progress=not args.no_progress,
        params_path=args.params,
        convention=args.convention,
        chunk_rows=args.chunk_rows,
    )
    print(f"wrote {rows} rows to {args.output}")
    return 0
