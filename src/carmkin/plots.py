"""Figures written by the stages (matplotlib, no display needed)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from carmkin.files import write_atomic  # noqa: E402

LABEL_COLOURS = {"colliding": "tab:red", "near": "tab:orange", "free": "tab:green"}  # drawn in this order
SUBSET_COLOURS = {"train": "tab:blue", "val": "tab:orange", "test": "tab:green"}
PLANES = (("tx", "ty"), ("tx", "tz"), ("ty", "tz"))


def scatter_groups(samples: pd.DataFrame, groups: np.ndarray, colours: dict[str, str], title: str,
                   path: str | Path, planes: Sequence[tuple[str, str]] = PLANES, max_points: int = 8000) -> Path:
    """End-effector positions (table-top frame, mm) in each plane, coloured by group; PNG written atomically."""
    step = max(1, len(samples) // max_points)
    shown, shown_groups = samples.iloc[::step], np.asarray(groups)[::step]
    fig, axes = plt.subplots(1, len(planes), figsize=(5 * len(planes), 4.8), squeeze=False)
    for ax, (a, b) in zip(axes[0], planes):
        for name, colour in colours.items():
            part = shown[shown_groups == name]
            count = int(np.sum(np.asarray(groups) == name))
            ax.scatter(part[a] * 1000, part[b] * 1000, s=1.5, alpha=0.5, c=colour, label=f"{name} ({count})",
                       rasterized=True)
        ax.set_xlabel(f"{a} (mm)")
        ax.set_ylabel(f"{b} (mm)")
        ax.set_aspect("equal", adjustable="datalim")
    axes[0][0].legend(loc="best", markerscale=4, fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    try:
        return write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=90))
    finally:
        plt.close(fig)
