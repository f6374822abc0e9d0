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


def scatter_groups(
    samples: pd.DataFrame,
    groups: np.ndarray,
    colours: dict[str, str],
    title: str,
    path: str | Path,
    planes: Sequence[tuple[str, str]] = PLANES,
    max_points: int = 8000,
) -> Path:
    """End-effector positions (table-top frame, mm) in each plane, coloured by group; PNG written
    atomically."""
    step = max(1, len(samples) // max_points)
    shown, shown_groups = samples.iloc[::step], np.asarray(groups)[::step]
    fig, axes = plt.subplots(1, len(planes), figsize=(5 * len(planes), 4.8), squeeze=False)
    for ax, (a, b) in zip(axes[0], planes):
        for name, colour in colours.items():
            part = shown[shown_groups == name]
            count = int(np.sum(np.asarray(groups) == name))
            ax.scatter(
                part[a] * 1000,
                part[b] * 1000,
                s=1.5,
                alpha=0.5,
                c=colour,
                label=f"{name} ({count})",
                rasterized=True,
            )
        ax.set_xlabel(f"{a} (mm)")
        ax.set_ylabel(f"{b} (mm)")
        ax.set_aspect("equal", adjustable="datalim")
    axes[0][0].legend(loc="best", markerscale=4, fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def _save(fig, path: str | Path, dpi: int = 90) -> Path:
    try:
        fig.tight_layout()
        return write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))
    finally:
        plt.close(fig)


def noise_curves(curves: pd.DataFrame, title: str, path: str | Path) -> Path:
    """MAE, RMSE and R2 against sigma, one row of panels per component, one line per family (+- std)."""
    components = list(dict.fromkeys(curves["component"]))
    metrics = ("mae", "rmse", "r2")
    fig, axes = plt.subplots(len(components), 3, figsize=(12, 2.2 * len(components)), squeeze=False)
    for row, component in zip(axes, components):
        part = curves[curves["component"] == component]
        for ax, metric in zip(row, metrics):
            for family, line in part.groupby("family", sort=False):
                ax.errorbar(
                    line["sigma"],
                    line[metric],
                    yerr=line[f"{metric}_std"],
                    marker="o",
                    ms=3,
                    capsize=2,
                    label=family,
                )
            ax.set_title(f"{component} {metric.upper()}", fontsize=9)
            ax.set_xlabel("sigma (feature std)", fontsize=8)
            if metric != "r2":
                ax.set_yscale("log")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(title)
    return _save(fig, path)


def importance_bars(table: pd.DataFrame, title: str, path: str | Path) -> Path:
    """Bars of joint importance: one row of panels per family, one panel per pose component."""
    families = list(dict.fromkeys(table["family"]))
    components = list(dict.fromkeys(table["component"]))
    fig, axes = plt.subplots(
        len(families), len(components), figsize=(2.3 * len(components), 1.9 * len(families)), squeeze=False
    )
    for row, family in zip(axes, families):
        for ax, component in zip(row, components):
            part = table[(table["family"] == family) & (table["component"] == component)]
            ax.bar(part["joint"], part["value"], yerr=part["std"], color="tab:blue")
            ax.set_title(f"{family}: {component}", fontsize=8)
            ax.tick_params(labelsize=7)
    fig.suptitle(title)
    return _save(fig, path)


def first_tree(pipeline):
    """The first fitted tree (``sklearn.tree.DecisionTreeRegressor``) of a Random Forest or
    ``GradientBoostingRegressor`` pipeline (first output), or None where none is published
    (``HistGradientBoostingRegressor``)."""
    if not hasattr(pipeline, "steps"):
        return None
    final = pipeline[-1]
    if hasattr(final, "estimators_") and not hasattr(final, "feature_importances_"):
        final = final.estimators_[0]  # MultiOutputRegressor: the first output's estimator
    trees = getattr(final, "estimators_", None)
    if trees is None or not hasattr(final, "feature_importances_"):
        return None
    first = trees[0]
    return (
        first[0] if isinstance(first, np.ndarray) else first
    )  # GradientBoostingRegressor: (n_iter, 1) array


def _tree_arrays(pipeline, tree) -> dict[str, np.ndarray]:
    """Nodes of ``tree`` (public ``tree_`` arrays), thresholds in unscaled feature units (the pipeline's
    scaler)."""
    scaler, nodes = pipeline[0], tree.tree_
    arrays = {
        "left": nodes.children_left,
        "right": nodes.children_right,
        "feature": nodes.feature,
        "threshold": nodes.threshold,
        "value": nodes.value[:, 0, 0],
        "samples": nodes.n_node_samples,
    }
    feature = np.clip(arrays["feature"], 0, None)
    arrays["threshold"] = arrays["threshold"] * scaler.scale_[feature] + scaler.mean_[feature]
    return arrays


def draw_tree(pipeline, tree, feature_names: Sequence[str], depth: int, title: str, path: str | Path) -> Path:
    """``tree`` of a fitted pipeline (see :func:`first_tree`) down to ``depth``: split rule, samples and
    value."""
    nodes = _tree_arrays(pipeline, tree)
    positions: dict[int, tuple[float, int]] = {}
    next_leaf = [0]

    def place(node: int, level: int) -> float:
        if nodes["left"][node] < 0 or level == depth:
            positions[node] = (float(next_leaf[0]), level)
            next_leaf[0] += 1
            return positions[node][0]
        x = (place(nodes["left"][node], level + 1) + place(nodes["right"][node], level + 1)) / 2
        positions[node] = (x, level)
        return x

    place(0, 0)
    fig, ax = plt.subplots(figsize=(max(8.0, 1.9 * next_leaf[0]), 1.9 * (depth + 1)))
    for node, (x, level) in positions.items():
        expanded = nodes["left"][node] >= 0 and level < depth
        if expanded:
            for child in (nodes["left"][node], nodes["right"][node]):
                cx, cl = positions[child]
                ax.plot([x, cx], [-level, -cl], color="grey", lw=0.8, zorder=1)
            text = f"{feature_names[nodes['feature'][node]]} <= {nodes['threshold'][node]:.4g}\n"
        else:
            text = "leaf\n" if nodes["left"][node] < 0 else "...\n"
        text += f"n={int(nodes['samples'][node])}\nvalue={nodes['value'][node]:.4g}"
        ax.text(
            x,
            -level,
            text,
            ha="center",
            va="center",
            fontsize=7,
            zorder=2,
            bbox={"boxstyle": "round", "fc": "lightyellow" if expanded else "lightgrey", "ec": "grey"},
        )
    ax.set_xlim(-0.7, next_leaf[0] - 0.3)
    ax.set_ylim(-depth - 0.6, 0.6)
    ax.axis("off")
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def heatmaps(table: pd.DataFrame, splits: Sequence[str], title: str, path: str | Path) -> Path:
    """Family x component heatmap of one metric, one panel per split (``table``: family, component, split,
    value)."""
    fig, axes = plt.subplots(1, len(splits), figsize=(4.4 * len(splits), 3.6), squeeze=False)
    for ax, split in zip(axes[0], splits):
        grid = table[table["split"] == split].pivot(index="family", columns="component", values="value")
        grid = grid.reindex(
            index=list(dict.fromkeys(table["family"])), columns=list(dict.fromkeys(table["component"]))
        )
        image = ax.imshow(grid.to_numpy(dtype=float), cmap="viridis", aspect="auto")
        ax.set_xticks(range(grid.shape[1]), grid.columns, fontsize=7, rotation=45)
        ax.set_yticks(range(grid.shape[0]), grid.index, fontsize=7)
        for (i, j), value in np.ndenumerate(grid.to_numpy(dtype=float)):
            ax.text(j, i, f"{value:.2g}", ha="center", va="center", fontsize=6, color="white")
        ax.set_title(split, fontsize=9)
        fig.colorbar(image, ax=ax, shrink=0.8)
    fig.suptitle(title)
    return _save(fig, path)


def predicted_vs_true(
    true: pd.DataFrame, predicted: pd.DataFrame, units: dict[str, str], title: str, path: str | Path
) -> Path:
    """One scatter panel per column: prediction against truth, with the identity line."""
    columns = list(true.columns)
    fig, axes = plt.subplots(1, len(columns), figsize=(2.6 * len(columns), 2.8), squeeze=False)
    for ax, column in zip(axes[0], columns):
        t, p = true[column].to_numpy(dtype=float), predicted[column].to_numpy(dtype=float)
        ax.scatter(t, p, s=6, alpha=0.7)
        low, high = float(min(t.min(), p.min())), float(max(t.max(), p.max()))
        ax.plot([low, high], [low, high], color="grey", lw=0.8)
        ax.set_title(f"{column} ({units[column]})", fontsize=8)
        ax.tick_params(labelsize=6)
    axes[0][0].set_ylabel("predicted", fontsize=8)
    fig.suptitle(title, fontsize=9)
    return _save(fig, path)


def predicted_and_true_lines(
    true: pd.DataFrame, predicted: pd.DataFrame, units: dict[str, str], title: str, path: str | Path
) -> Path:
    """One panel per column: the true and predicted values of the rows in order (the paper's supplementary
    "temporal comparison" of test samples)."""
    columns = list(true.columns)
    fig, axes = plt.subplots(len(columns), 1, figsize=(7.5, 1.3 * len(columns)), squeeze=False, sharex=True)
    rows = np.arange(len(true))
    for ax, column in zip(axes[:, 0], columns):
        ax.plot(rows, true[column].to_numpy(dtype=float), color="black", lw=1.0, label="true")
        ax.plot(rows, predicted[column].to_numpy(dtype=float), color="tab:orange", lw=0.9, label="predicted")
        ax.set_ylabel(f"{column} ({units[column]})", fontsize=7)
        ax.tick_params(labelsize=6)
    axes[0, 0].legend(fontsize=6, loc="upper right")
    axes[-1, 0].set_xlabel("test sample", fontsize=7)
    fig.suptitle(title, fontsize=9)
    return _save(fig, path)


METHOD_COLOURS = {"analytic": "tab:green", "numeric": "tab:blue", "hybrid": "tab:purple", "ml": "tab:orange"}


def success_against_time(table: pd.DataFrame, title: str, path: str | Path) -> Path:
    """IK methods as points: success (%) against the p50 time per solve (log scale), a line to the p99;
    circles for test poses, triangles for poses next to the table; ml and hybrid labelled by family."""
    fig, ax = plt.subplots(figsize=(7.5, 5))
    for _, row in table.iterrows():
        colour, marker = METHOD_COLOURS[row["method"]], "o" if row["poses"] == "test" else "^"
        y = 100 * row["success"]
        ax.plot([row["time_us_p50"], row["time_us_p99"]], [y, y], color=colour, alpha=0.35, linewidth=1)
        ax.scatter(row["time_us_p50"], y, color=colour, marker=marker, s=36, zorder=3)
        label = row["method"] + (f" {row['model_family']}" if row["model_family"] else "")
        ax.annotate(
            f"{label} ({row['poses']})",
            (row["time_us_p50"], y),
            fontsize=7,
            xytext=(4, 3),
            textcoords="offset points",
        )
    ax.set_xscale("log")
    ax.set_xlabel("time per solve (us): p50, line to p99")
    ax.set_ylabel("success (%): within 0.01 mm, 0.01 deg, limits, collision-free")
    for method, colour in METHOD_COLOURS.items():
        ax.scatter([], [], color=colour, label=method)
    ax.scatter([], [], color="grey", marker="o", label="test poses")
    ax.scatter([], [], color="grey", marker="^", label="next to the table")
    ax.legend(fontsize=8, loc="center right")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    return _save(fig, path)


def tree_curve(curve: pd.DataFrame, path: str | Path) -> Path:
    """Test MAE against the number of boosting trees, one panel per direction and unit, one line per
    component (``headline`` stage)."""
    panels = list(curve.groupby(["direction", "unit"], sort=False))
    fig, axes = plt.subplots(1, len(panels), figsize=(4.5 * len(panels), 3.2), squeeze=False)
    for ax, ((direction, unit), part) in zip(axes[0], panels):
        for component, line in part.groupby("component", sort=False):
            ax.plot(line["trees"], line["mae"], marker="o", ms=3, label=component)
        ax.set_title(f"{direction.upper()}, test MAE ({unit})", fontsize=9)
        ax.set_xlabel("trees", fontsize=8)
        ax.set_yscale("log")
        ax.legend(fontsize=7)
    fig.suptitle(f"gradient boosting, {int(curve['dof'].iloc[0])}-DoF: error against trees")
    return _save(fig, path)


def train_test_trees(curve: pd.DataFrame, path: str | Path) -> Path:
    """Stage explain: train (dashed) and test (solid) MAE against the number of trees of one boosting fit, one
    panel per unit (translations in mm, angles in deg), one colour per FK component."""
    curve = curve.assign(unit=["mm" if c.startswith("t") else "deg" for c in curve["component"]])
    panels = list(curve.groupby("unit", sort=False))
    fig, axes = plt.subplots(1, len(panels), figsize=(4.8 * len(panels), 3.4), squeeze=False)
    for ax, (unit, part) in zip(axes[0], panels):
        for n, (component, lines) in enumerate(part.groupby("component", sort=False)):
            for subset, style in (("test", "-"), ("train", "--")):
                line = lines[lines["subset"] == subset]
                label = component if subset == "test" else None
                ax.plot(line["trees"], line["mae"], style, color=f"C{n}", marker="o", ms=3, label=label)
        ax.set_title(f"FK, MAE ({unit}); dashed: train", fontsize=9)
        ax.set_xlabel("trees", fontsize=8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.legend(fontsize=7)
    fig.suptitle(
        f"{curve['family'].iloc[0]}, {int(curve['dof'].iloc[0])}-DoF: one fit, error of its first k trees"
    )
    return _save(fig, path)


def mae_against_dof(table: pd.DataFrame, path: str | Path) -> Path:
    """Stage compare: test MAE against DoF (columns ``panel``, ``family``, ``dof``, ``mae``), one panel per
    ``panel`` (in order of appearance; its unit in parentheses), one line per family, log scale."""
    panels = list(table.groupby("panel", sort=False))
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.6), squeeze=False)
    for ax, (panel, part) in zip(axes[0], panels):
        for n, (family, line) in enumerate(part.groupby("family", sort=False)):
            style = "--" if n >= 10 else "-"
            ax.plot(line["dof"], line["mae"], style, color=f"C{n % 10}", marker="o", ms=3, label=family)
        ax.set_title(panel, fontsize=9)
        ax.set_xlabel("DoF", fontsize=8)
        ax.set_xticks(sorted(part["dof"].unique()))
        ax.set_yscale("log")
    axes[0][-1].legend(fontsize=6, loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.suptitle("test MAE against DoF (mean over the panel's components)")
    return _save(fig, path)


def plan_figure(table: pd.DataFrame, dof: int, path: str | Path) -> Path:
    """Stage plan: per set of waypoints, the share of segments whose direct interpolation touches the table,
    and how the segments were reached (direct, planned, failed); planning time per segment by status."""
    fig, (shares, times) = plt.subplots(1, 2, figsize=(10, 3.8))
    kinds = list(dict.fromkeys(table["set"]))
    labels = ["direct interpolation\ntouches the table", "direct", "planned", "failed"]
    width = 0.8 / max(len(kinds), 1)
    for k, kind in enumerate(kinds):
        rows = table[table["set"] == kind]
        touches = (
            rows["direct_touches"].dropna().astype(bool).mean() if rows["direct_touches"].notna().any() else 0
        )
        values = [touches, *((rows["status"] == s).mean() for s in ("direct", "planned", "failed"))]
        shares.bar(np.arange(4) + k * width, values, width, label=f"{kind} ({len(rows)} segments)")
    shares.set_xticks(np.arange(4) + width * (len(kinds) - 1) / 2, labels, fontsize=8)
    shares.set_ylabel("share of segments")
    shares.set_ylim(0, 1)
    shares.legend(fontsize=8)
    for status, colour in (("direct", "tab:blue"), ("planned", "tab:orange"), ("failed", "tab:red")):
        values = table.loc[table["status"] == status, "planning_ms"]
        if len(values):
            times.hist(
                values,
                bins=np.geomspace(0.5, max(values.max(), 1.0) * 1.5, 30),
                alpha=0.6,
                color=colour,
                label=f"{status} ({len(values)})",
            )
    times.set_xscale("log")
    times.set_xlabel("planning time per segment (ms, IK included)")
    times.set_ylabel("segments")
    times.legend(fontsize=8)
    fig.suptitle(f"{dof}-DoF: motion between collision-free configurations")
    return _save(fig, path)
