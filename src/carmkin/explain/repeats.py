"""Hypothesis 5 of results.md: duplicates that the full-row check misses. A test row whose whole joint vector
is new can still repeat a training row in the joints one pose component depends on (tz on the prismatic
joints and the angles, rx only on CW, CT, CO): a learner that isolates those joints then has seen the
answer. Per dataset of :mod:`carmkin.explain.datasets` and FK component: the share of test rows whose
relevant joints equal some training row's."""

from __future__ import annotations

import numpy as np
import pandas as pd

from carmkin.choices import POSE_COMPONENTS
from carmkin.explain.datasets import SPLIT_COLUMNS, Dataset
from carmkin.kinematics.robot import CarmTable

STEP = 1e-6  # the central difference's step (m, rad)
RELEVANT = 1e-7  # a joint is relevant to a component whose largest |derivative| over the probes exceeds this
PROBES = 64  # seeded uniform configurations where the derivatives are taken


def relevant_joints(robot: CarmTable, seed: int) -> dict[str, tuple[str, ...]]:
    """Per pose component: the joints it depends on, by central differences of the FK at ``PROBES`` seeded
    uniform configurations (angles wrapped; no derivative larger than ``RELEVANT``: independent)."""
    q = robot.sample_uniform(np.random.default_rng([seed, robot.dof, 5]), PROBES)
    largest = np.zeros((len(POSE_COMPONENTS), robot.nq))
    for k in range(robot.nq):
        step = np.zeros(robot.nq)
        step[k] = STEP
        plus, minus = robot.fk(q + step).as_components(), robot.fk(q - step).as_components()
        difference = plus - minus
        difference[:, 3:] = (difference[:, 3:] + 180.0) % 360.0 - 180.0  # degrees, wrapped
        difference[:, 3:] = np.deg2rad(difference[:, 3:])
        largest[:, k] = np.abs(difference / (2 * STEP)).max(axis=0)
    return {
        c: tuple(code for k, code in enumerate(robot.codes) if largest[i, k] > RELEVANT)
        for i, c in enumerate(POSE_COMPONENTS)
    }


def repeated_share(joints: np.ndarray, subset: np.ndarray, columns: list[int]) -> float:
    """Share of test rows whose ``columns`` of ``joints`` (rounded to 1e-9) equal a training row's."""
    keys = np.round(joints[:, columns], 9)
    train = {tuple(row) for row in keys[subset == "train"]}
    test = keys[subset == "test"]
    return float(np.mean([tuple(row) in train for row in test])) if len(test) else float("nan")


def relevant_repeats(robot: CarmTable, datasets: list[Dataset], seed: int) -> pd.DataFrame:
    """Per dataset, split and FK component: its relevant joints and the share of test rows that repeat a
    training row in them (and, ``all``, in every joint)."""
    relevant = relevant_joints(robot, seed)
    codes = list(robot.codes)
    rows = []
    for data in datasets:
        joints = data.joints(robot.dof)
        for split in data.splits:
            subset = data.index[SPLIT_COLUMNS[split]].to_numpy()
            for component, used in [*relevant.items(), ("all", tuple(codes))]:
                share = repeated_share(joints, subset, [codes.index(c) for c in used])
                rows.append(
                    {
                        "dataset": data.name,
                        "split": split,
                        "component": component,
                        "joints": " ".join(used),
                        "test_repeats": share,
                    }
                )
    return pd.DataFrame(rows).assign(dof=robot.dof)
