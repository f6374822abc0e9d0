"""The sample and split files: their columns, their checks on reading, and the learning rows they give.

A DoF's sample file (``data/raw/dof<N>/samples.parquet``) holds every drawn configuration:
``sample``, the DoF's joint codes (m, deg), the pose ``tx ty tz rx ry rz``, ``label``
(free / near / colliding), ``clearance_mm``, ``pair``, ``ik_status`` and the resolved IK
labels ``q_ik_<code>``. Its split index (``data/splits/dof<N>/index.parquet``) gives each
free sample its ``stratum``, ``split``, ``domain_cluster`` and ``domain_split``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from carmkin.choices import DOF_CONFIGURATIONS, POSE_COMPONENTS
from carmkin.errors import InputDataError
from carmkin.paths import Paths

LABELS = ("free", "near", "colliding")
#: Outcome of the IK labelling of a ``free`` sample ("" for samples that are not free): ``ok`` the rule's
#: solution, ``searched`` the search's (the rule's one was not free), ``unresolved`` no solution within the
#: limits, ``collides`` / ``near`` the rule's solution was not free and the search found no free one.
IK_STATUSES = ("ok", "searched", "unresolved", "collides", "near")
#: The statuses whose samples carry an IK label.
IK_LABELLED = ("ok", "searched")


def ik_column(code: str) -> str:
    """Column holding the resolved IK label of joint ``code``."""
    return f"q_ik_{code}"


def sample_columns(dof: int) -> list[str]:
    """Columns of a DoF's sample file, in order."""
    codes = DOF_CONFIGURATIONS[dof]
    return ["sample", *codes, *POSE_COMPONENTS, "label", "clearance_mm", "pair", "ik_status"] + [
        ik_column(c) for c in codes
    ]


def read_samples(path: str | Path, dof: int) -> pd.DataFrame:
    """Read a sample file and check that it has the columns of ``dof``; raise InputDataError otherwise."""
    path = Path(path)
    if not path.is_file():
        raise InputDataError(str(path), "file not found (run the generate stage first)")
    try:
        frame = pd.read_parquet(path)
    except Exception as exc:  # pyarrow raises several types for broken files
        raise InputDataError(
            str(path), f"not a readable Parquet file ({exc.__class__.__name__}: {exc})"
        ) from None
    expected = sample_columns(dof)
    missing = [c for c in expected if c not in frame.columns]
    if missing:
        raise InputDataError(str(path), f"missing columns {missing}; a {dof}-DoF sample file has {expected}")
    bad_label = ~frame["label"].isin(LABELS)
    if bad_label.any():
        raise InputDataError(
            str(path),
            f"label must be one of {list(LABELS)}",
            row=int(np.flatnonzero(bad_label)[0]),
            column="label",
        )
    numeric = [*DOF_CONFIGURATIONS[dof], *POSE_COMPONENTS]
    nan_rows = frame[numeric].isna().any(axis=1)
    if nan_rows.any():
        row = int(np.flatnonzero(nan_rows)[0])
        column = next(c for c in numeric if pd.isna(frame[c].iloc[row]))
        raise InputDataError(str(path), "value is NaN", row=row, column=column)
    return frame


def split_index(path: str | Path) -> pd.DataFrame:
    """Read a split index file (columns sample, stratum, split, domain_cluster, domain_split)."""
    path = Path(path)
    if not path.is_file():
        raise InputDataError(str(path), "file not found (run the split stage first)")
    index = pd.read_parquet(path)
    missing = [c for c in ("sample", "split", "domain_split") if c not in index.columns]
    if missing:
        raise InputDataError(str(path), f"missing columns {missing}")
    return index


def learning_frames(
    samples: pd.DataFrame, index: pd.DataFrame, direction: str, subset: str, column: str = "split"
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(inputs, outputs) of one subset in file units: FK joints -> pose; IK pose -> resolved joints.

    IK uses only samples with an IK label (``ik_status`` in :data:`IK_LABELLED`).
    """
    rows = samples.set_index("sample").loc[index.loc[index[column] == subset, "sample"].to_numpy()]
    codes = [c for c in samples.columns if c in DOF_CONFIGURATIONS[9]]
    if direction == "fk":
        return rows[codes], rows[list(POSE_COMPONENTS)]
    rows = rows[rows["ik_status"].isin(IK_LABELLED)]
    return rows[list(POSE_COMPONENTS)], rows[[ik_column(c) for c in codes]].set_axis(codes, axis=1)


def subsample(
    frames: tuple[pd.DataFrame, pd.DataFrame], n: int, seed: int
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """At most ``n`` rows of (inputs, outputs), drawn with ``seed`` and kept in file order."""
    inputs, outputs = frames
    if len(inputs) <= n:
        return inputs, outputs
    rows = np.sort(np.random.default_rng(seed).choice(len(inputs), n, replace=False))
    return inputs.iloc[rows], outputs.iloc[rows]


def learning_data(paths: Paths, dof: int) -> tuple[pd.DataFrame, pd.DataFrame]:
    """A DoF's samples and split index, both checked on reading."""
    return read_samples(paths.samples(dof), dof), split_index(paths.split_index(dof))
