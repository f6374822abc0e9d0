"""Splits: disjoint, exact fractions, strata kept, whole clusters withheld, same seed same bytes."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from carmkin.data.splits import (
    SUBSETS,
    domain_split,
    nearest_train_distances,
    stratified_split,
    stratum_deviation,
)
from carmkin.files import sha256_file, write_parquet

FRACTIONS = {"train": 0.70, "val": 0.15, "test": 0.15}


def workspace(n: int, seed: int = 0) -> np.ndarray:
    """Anisotropic blobs standing in for end-effector translations (m)."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-0.5, 0.5, size=(5, 3))
    return centres[rng.integers(0, 5, n)] + rng.normal(scale=0.08, size=(n, 3))


@pytest.mark.parametrize("n", [300, 1003, 20000])
def test_stratified_split_is_a_partition_with_exact_fractions(n):
    strata, subset = stratified_split(workspace(n), FRACTIONS, n_strata=8, seed=4)
    assert set(subset) == set(SUBSETS) and len(subset) == n  # every sample in exactly one subset
    for name, share in FRACTIONS.items():
        assert abs((subset == name).mean() - share) <= 0.005  # within 0.5 percentage points
    for stratum in np.unique(strata):  # each stratum split in the same proportions (two samples)
        members = subset[strata == stratum]
        for name, share in FRACTIONS.items():
            assert abs((members == name).sum() - share * len(members)) <= 2.0
    assert stratum_deviation(strata, subset) < 100 * 16 / (0.15 * n) + 1e-9


def test_strata_follow_the_workspace():
    translation = workspace(2000)
    strata, _ = stratified_split(translation, FRACTIONS, n_strata=5, seed=1)
    spread_within = np.mean([translation[strata == s].std(axis=0).mean() for s in np.unique(strata)])
    assert spread_within < 0.6 * translation.std(axis=0).mean()


def test_same_seed_same_bytes(tmp_path):
    translation = workspace(1500)

    def index_file(seed, name):
        strata, subset = stratified_split(translation, FRACTIONS, 6, seed)
        clusters, domain = domain_split(translation, 6, 0.15, 0.15, seed)
        frame = pd.DataFrame(
            {
                "stratum": strata,
                "split": subset.astype(str),
                "domain_cluster": clusters,
                "domain_split": domain.astype(str),
            }
        )
        return sha256_file(write_parquet(tmp_path / name, frame))

    assert index_file(3, "a.parquet") == index_file(3, "b.parquet")
    assert index_file(3, "a.parquet") != index_file(4, "c.parquet")


def test_domain_split_withholds_whole_clusters():
    clusters, subset = domain_split(
        workspace(3000), n_clusters=8, test_fraction=0.15, val_fraction=0.15, seed=2
    )
    test_clusters = set(clusters[subset == "test"])
    assert test_clusters and test_clusters.isdisjoint(set(clusters[subset != "test"]))
    assert (subset == "test").mean() >= 0.15
    rest = subset[subset != "test"]
    assert abs((rest == "val").mean() - 0.15) <= 0.005


def test_withholding_everything_is_refused():
    with pytest.raises(ValueError, match="leaves no training data"):
        domain_split(workspace(100), n_clusters=2, test_fraction=0.99, val_fraction=0.1, seed=0)


def test_nearest_train_distances_find_copies_and_compare_val_with_test():
    rng = np.random.default_rng(4)
    features = rng.uniform(-1, 1, (3000, 5))
    subset = np.array(["train"] * 2100 + ["val"] * 450 + ["test"] * 450)
    clean = nearest_train_distances(features, subset)
    assert clean["test"]["duplicates"] == clean["val"]["duplicates"] == 0
    assert 0.8 < clean["test"]["median"] / clean["val"]["median"] < 1.25  # the same distribution
    leaked = features.copy()
    leaked[2550:2560] = leaked[:10]  # ten test rows copied from training
    report = nearest_train_distances(leaked, subset)
    assert report["test"]["duplicates"] == 10 and report["test"]["min"] == 0.0
