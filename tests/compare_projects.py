"""Compare two runs of the pipeline (two project folders, e.g. before and after a refactor):

    python -m tests.compare_projects BEFORE AFTER

- every data and split file (``data/**/*.parquet``): byte-identical?
- every metric file (``reports/metrics/**/*.json``): the same values, key by key, but measured times;
- every table (``reports/**/*.csv``): the same cells, column by column, but measured times.

Measured times (stage durations, fit seconds, latencies, the planner's seconds) and the paths of a run's own
folder differ between any two runs and are left out; everything else must be equal (floats bit for bit).
Prints one line per file that differs and a summary; exits 1 when anything differs.
"""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

import pandas as pd

from carmkin.files import sha256_file

#: Keys and columns that hold a measured time, a ratio of times, a choice made by speed (the baseline's hybrid
#: seed: the fastest family reaching its success share; every family's hybrid results are still compared) or a
#: run's own path or MLflow id, not a computed result.
MEASURED = re.compile(
    r"(^|[._/])(duration_s|fit_s|seconds|time_s|wall_s|elapsed_s|file|started|finished|model_uri)($|[./])"
    r"|_s$|_s_|_us($|_)|_us_p\d+|latency|runtime|per_s$|_per_s|planning_s|planning_ms|solve_s|time_|speedup"
    r"|^hybrid_seed$|^ik\.hybrid\."
)


def measured(key: str) -> bool:
    return bool(MEASURED.search(key))


def flat(value, prefix: str = "") -> dict[str, object]:
    """A JSON value as {dotted key: leaf}."""
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            out |= flat(v, f"{prefix}.{k}" if prefix else str(k))
        return out
    if isinstance(value, list):
        out = {}
        for i, v in enumerate(value):
            out |= flat(v, f"{prefix}[{i}]")
        return out
    return {prefix: value}


def same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def json_differences(before: Path, after: Path) -> list[str]:
    a, b = (flat(json.loads(p.read_text())) for p in (before, after))
    keys = {k for k in a.keys() | b.keys() if not measured(k)}
    return sorted(k for k in keys if k not in a or k not in b or not same(a[k], b[k]))


def csv_differences(before: Path, after: Path) -> list[str]:
    a, b = (pd.read_csv(p) for p in (before, after))
    if list(a.columns) != list(b.columns) or len(a) != len(b):
        return [f"shape {a.shape} {list(a.columns)} -> {b.shape} {list(b.columns)}"]
    kept = [c for c in a.columns if not measured(str(c))]
    if "component" in a.columns:  # a tidy results table: its runtime rows are measured
        rows = ~a["component"].astype(str).str.contains("runtime|latency") & ~a.get(
            "metric", pd.Series([""] * len(a))
        ).astype(str).str.contains("_s$|_us|latency|time")
    else:
        rows = pd.Series(True, index=a.index)
    out = []
    for column in kept:
        x, y = a.loc[rows, column], b.loc[rows, column]
        equal = (x == y) | (x.isna() & y.isna())
        if not equal.all():
            out.append(f"{column}: {int((~equal).sum())} cells")
    return out


def compare(before: Path, after: Path) -> bool:
    report: list[str] = []
    counts = {}
    for kind, pattern in (("data", "data/**/*.parquet"), ("metrics", "reports/metrics/**/*.json")):
        files = sorted(p.relative_to(before) for p in before.glob(pattern))
        counts[kind] = len(files)
        for rel in files:
            if not (after / rel).is_file():
                report.append(f"missing after: {rel}")
            elif kind == "data" and sha256_file(before / rel) != sha256_file(after / rel):
                report.append(f"differs: {rel}")
            elif kind == "metrics" and (keys := json_differences(before / rel, after / rel)):
                report.append(f"differs: {rel}: {', '.join(keys[:8])}{' ...' if len(keys) > 8 else ''}")
    tables = sorted(p.relative_to(before) for p in before.glob("reports/**/*.csv"))
    counts["tables"] = len(tables)
    for rel in tables:
        if not (after / rel).is_file():
            report.append(f"missing after: {rel}")
        elif columns := csv_differences(before / rel, after / rel):
            report.append(f"differs: {rel}: {'; '.join(columns)}")
    for line in report:
        print(line)
    print(
        f"compared {counts['data']} data and split files (bytes), {counts['metrics']} metric files and "
        f"{counts['tables']} tables (every value but measured times): {len(report)} differ"
    )
    return not report


if __name__ == "__main__":
    sys.exit(0 if compare(Path(sys.argv[1]), Path(sys.argv[2])) else 1)
