"""Markdown building blocks shared by the two reports: cells of ``reports/results.csv``, table rows,
images."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from carmkin.paths import PATHS


def value_range(values: pd.Series, digits: int = 3) -> str:
    if values.empty:
        return "n/a"
    low, high = values.min(), values.max()
    return (
        f"{low:.{digits}g}"
        if abs(high - low) <= 1e-12 * max(1.0, abs(high))
        else f"{low:.{digits}g} - {high:.{digits}g}"
    )


def cell_values(results: pd.DataFrame, dof, direction, family, component, metric, split="test") -> pd.Series:
    return results[
        (results["dof"] == dof)
        & (results["direction"] == direction)
        & (results["family"] == family)
        & (results["component"].isin(list(component) if not isinstance(component, str) else [component]))
        & (results["metric"] == metric)
        & (results["split"] == split)
    ]["value"]


def table_rows(rows: pd.DataFrame, keys: list[str], cells) -> list[str]:
    """One Markdown row per group of ``keys``: the keys, then ``cells(values by (component, metric))``."""
    lines = []
    for group, part in rows.groupby(keys):
        values = part.set_index(["component", "metric"])["value"]
        lines.append("| " + " | ".join([*map(str, group), *cells(values)]) + " |")
    return lines


def worst(results: pd.DataFrame, dof, direction, family, components, metric) -> float:
    values = cell_values(results, dof, direction, family, components, metric)
    return float(values.max()) if not values.empty else float("nan")


def image(path: Path, alt: str, relative_to: Path = PATHS.reports) -> str:
    """A Markdown image of ``path``, relative to the report's folder."""
    return f"![{alt}]({path.relative_to(relative_to).as_posix()})"
