"""Compare two runs of the pipeline (two project folders, e.g. before and after a refactor):

    python -m tests.compare_projects BEFORE AFTER

prints how many data and split files are byte-identical and the largest relative difference over
every cell of ``reports/results.csv`` (runtime cells excluded: they are measured, not computed).
Exits 1 when a file differs or a cell differs by more than 1e-9 relative.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

from carmkin.files import sha256_file

KEYS = ["profile", "dof", "direction", "family", "component", "split", "metric"]


def compare(before: Path, after: Path, rtol: float = 1e-9) -> bool:
    files = sorted(p.relative_to(before) for p in before.glob("data/**/*.parquet"))
    differ = [
        f for f in files if not (after / f).is_file() or sha256_file(before / f) != sha256_file(after / f)
    ]
    print(f"data and split files: {len(files) - len(differ)} of {len(files)} byte-identical")
    for name in differ:
        print(f"  differs: {name}")
    tables = [pd.read_csv(p / "reports/results.csv") for p in (before, after)]
    merged = tables[0].merge(tables[1], on=KEYS, how="outer", suffixes=("_before", "_after"), indicator=True)
    matched = merged[merged["_merge"] == "both"]
    print(f"results.csv: {len(tables[0])} rows before, {len(tables[1])} after, {len(matched)} matched")
    cells = matched[matched["component"] != "runtime"]
    x, y = cells["value_before"].to_numpy(float), cells["value_after"].to_numpy(float)
    relative = np.where(x == y, 0.0, np.abs(x - y) / np.maximum(np.abs(x), 1e-300))
    print(
        f"metric cells compared: {len(cells)}; largest relative difference {relative.max():.3g}; "
        f"over {rtol:g}: {int((relative > rtol).sum())}"
    )
    return not differ and len(matched) == len(tables[0]) == len(tables[1]) and not (relative > rtol).any()


if __name__ == "__main__":
    sys.exit(0 if compare(Path(sys.argv[1]), Path(sys.argv[2])) else 1)
