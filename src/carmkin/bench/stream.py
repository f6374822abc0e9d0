"""Streaming benchmark of the command line: `carmkin fk` and `carmkin ik` on large files.

    python -m carmkin.bench.stream --rows 1000000          # fk on 1,000,000 rows, ik (numeric) on --ik-rows
    python -m carmkin.bench.stream --rows 20000 --ik-rows 2000

Writes a seeded file of free 9-DoF configurations (joints, and their poses for ik) under a
temporary folder, runs each command in a child process and prints its wall time, rows per
second and peak resident memory (the child's ``ru_maxrss``). Both commands read and write in
chunks, so the peak does not grow with the number of rows.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from carmkin.choices import POSE_COMPONENTS
from carmkin.kinematics.robot import CarmTable


def write_inputs(folder: Path, rows: int, seed: int = 0) -> tuple[Path, Path]:
    """A joint file of ``rows`` uniform 9-DoF configurations and a pose file of their FK, in chunks."""
    robot = CarmTable(9)
    joints, poses = folder / "joints.csv", folder / "poses.csv"
    rng = np.random.default_rng(seed)
    for start in range(0, rows, 100_000):
        q = robot.sample_uniform(rng, min(100_000, rows - start))
        header = start == 0
        pd.DataFrame(robot.from_si(q), columns=list(robot.codes)).to_csv(
            joints, mode="a", header=header, index=False
        )
        pd.DataFrame(robot.fk(q).as_components(), columns=list(POSE_COMPONENTS)).to_csv(
            poses, mode="a", header=header, index=False
        )
    return joints, poses


#: The child: the verbs' modules imported first, then the kernel's peak-RSS mark reset to the current RSS
#: (Linux: /proc/self/clear_refs), so that ``growth`` is what the rows took, whatever importing cost.
CHILD = """
import json, resource, sys
import carmkin.cli.fk, carmkin.cli.ik
from carmkin.cli.main import main

def status(key):
    return next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith(key))

imported = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
base = status("VmRSS:")
with open("/proc/self/clear_refs", "w") as marks:
    marks.write("5")
main(sys.argv[1:])
print(json.dumps([max(imported, status("VmHWM:")), status("VmHWM:") - base]))
"""


def measure(args: list[str]) -> dict[str, float]:
    """Wall time, peak RSS (MiB, the child's own) and the peak's growth over the RSS once the verbs' modules
    are imported (what the rows took) of ``carmkin ARGS`` in a fresh process."""
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", CHILD, *args, "--no-progress"], check=True, capture_output=True, text=True
    )
    wall = time.perf_counter() - start
    peak, growth = json.loads(done.stdout.strip().splitlines()[-1])
    return {"wall_s": wall, "peak_rss_mib": peak / 1024, "growth_mib": growth / 1024}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=1_000_000, help="rows for carmkin fk")
    parser.add_argument("--ik-rows", type=int, default=100_000, help="rows for carmkin ik --method numeric")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        joints, poses = write_inputs(folder, max(args.rows, args.ik_rows))
        if args.ik_rows < args.rows:
            pd.read_csv(poses, nrows=args.ik_rows).to_csv(folder / "ik_poses.csv", index=False)
            poses = folder / "ik_poses.csv"
        results = {
            "fk": {
                "rows": args.rows,
                **measure(
                    ["fk", "--dof", "9", "--input", str(joints), "--output", str(folder / "fk_out.csv")]
                ),
            },
            "ik_numeric": {
                "rows": args.ik_rows,
                **measure(
                    [
                        "ik",
                        "--dof",
                        "9",
                        "--input",
                        str(poses),
                        "--output",
                        str(folder / "ik_out.csv"),
                        "--method",
                        "numeric",
                        "--params",
                        str(folder / "none.yaml"),
                    ]
                ),
            },
        }
    for name, r in results.items():
        r["rows_per_s"] = r["rows"] / r["wall_s"]
        print(
            f"{name:11s} {r['rows']:>9,d} rows  {r['wall_s']:8.1f} s  {r['rows_per_s']:9,.0f} rows/s  "
            f"peak RSS {r['peak_rss_mib']:.0f} MiB"
        )
    print(json.dumps(results))
    return results


if __name__ == "__main__":
    main()
