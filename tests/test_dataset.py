"""Dataset generation: labels, poses and IK labels are right, and the same seed gives the same bytes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from carmkin.choices import POSE_COMPONENTS
from carmkin.data.generation import generate, summarise
from carmkin.data.samples import ik_column, read_samples, sample_columns
from carmkin.errors import InputDataError
from carmkin.files import sha256_file, write_parquet
from carmkin.settings import GenerationSettings
from tests.conftest import IK_PREFERRED, IK_WEIGHTS


def settings(dof=9, n_free=250, seed=1, workers=1, batch_size=128):
    return GenerationSettings(
        dof=dof,
        n_free=n_free,
        seed=seed,
        batch_size=batch_size,
        near_margin_mm=20.0,
        ik_preferred=IK_PREFERRED,
        ik_weights=IK_WEIGHTS,
        workers=workers,
    )


@pytest.fixture(scope="module")
def nine_dof():
    return generate(settings(), progress=False)


def test_counts_labels_and_columns(nine_dof):
    frame = nine_dof.frame
    assert list(frame.columns) == sample_columns(9)
    assert (frame["label"] == "free").sum() == 250
    assert frame["label"].iloc[-1] == "free"  # drawing stopped at the target
    assert frame["sample"].tolist() == list(range(len(frame)))
    colliding = frame["label"] == "colliding"
    assert colliding.any() and (frame["label"] == "near").any()
    assert frame.loc[colliding, "clearance_mm"].isna().all()
    assert (frame.loc[frame["label"] == "near", "clearance_mm"] < 20.0).all()
    assert (frame.loc[frame["label"] == "free", "clearance_mm"] >= 20.0).all()
    summary = summarise(nine_dof, settings())
    assert summary["counts"]["free"] == 250 and summary["n_drawn"] == len(frame)
    assert 0.3 < summary["collision_rate"] < 0.6


def test_poses_and_ik_labels_are_consistent(robots, nine_dof):
    robot, frame = robots[9], nine_dof.frame
    q = robot.to_si(frame[list(robot.codes)].to_numpy())
    assert np.allclose(robot.fk(q).as_components(), frame[list(POSE_COMPONENTS)].to_numpy(), atol=1e-9)
    ok = frame["ik_status"] == "ok"
    assert ok.sum() > 0.9 * 250
    assert set(frame.loc[frame["label"] != "free", "ik_status"]) == {""}
    q_ik_cols = [ik_column(c) for c in robot.codes]
    assert frame.loc[~ok, q_ik_cols].isna().all().all()
    q_ik = robot.to_si(frame.loc[ok, q_ik_cols].to_numpy())
    pose_ik = robot.fk(q_ik).as_components()
    pose = frame.loc[ok, list(POSE_COMPONENTS)].to_numpy()
    assert np.abs(pose_ik[:, :3] - pose[:, :3]).max() < 1e-9
    assert np.abs((pose_ik[:, 3:] - pose[:, 3:] + 180) % 360 - 180).max() < 1e-7
    assert robot.within_limits(q_ik).all()


def test_same_seed_same_bytes_whatever_the_worker_count(tmp_path, nine_dof):
    again = generate(settings(workers=2), progress=False)
    other_seed = generate(settings(seed=2), progress=False)
    paths = [
        write_parquet(tmp_path / f"{name}.parquet", result.frame)
        for name, result in (("one", nine_dof), ("two", again), ("other", other_seed))
    ]
    hashes = [sha256_file(p) for p in paths]
    assert hashes[0] == hashes[1]
    assert hashes[0] != hashes[2]


def test_target_smaller_than_a_batch_cuts_the_batch():
    small = generate(dataclasses.replace(settings(dof=5), n_free=7), progress=False)
    assert (small.frame["label"] == "free").sum() == 7
    assert len(small.frame) < 128


def test_read_samples_refuses_broken_files(tmp_path, nine_dof):
    good = write_parquet(tmp_path / "good.parquet", nine_dof.frame)
    assert len(read_samples(good, 9)) == len(nine_dof.frame)
    missing_column = write_parquet(tmp_path / "cut.parquet", nine_dof.frame.drop(columns=["TT"]))
    with pytest.raises(InputDataError, match=r"cut.parquet: missing columns \['TT'\]"):
        read_samples(missing_column, 9)
    truncated = tmp_path / "truncated.parquet"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(InputDataError, match="truncated.parquet: not a readable Parquet file"):
        read_samples(truncated, 9)
    nan_frame = nine_dof.frame.copy()
    nan_frame.loc[3, "CV"] = np.nan
    with pytest.raises(InputDataError, match="row 3, column 'CV': value is NaN"):
        read_samples(write_parquet(tmp_path / "nan.parquet", nan_frame), 9)
    with pytest.raises(InputDataError, match="file not found"):
        read_samples(tmp_path / "absent.parquet", 9)
