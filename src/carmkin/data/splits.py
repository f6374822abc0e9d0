"""Stratified train/val/test splits over the workspace, and a split that withholds whole clusters.

Stratified split (rule): strata are k-means clusters (``n_strata``, seeded) of the
standardized end-effector translation (tx, ty, tz). Samples are put in a random order
(seeded) grouped by stratum, then dealt out along that order so that after every sample
each subset's count is as close as possible to its fraction of the samples dealt so far
(largest deficit first). Totals are within one sample of the fractions, and every
stratum is split in the same proportions to within two samples.

Domain split: other k-means clusters (``domain.n_clusters``) of the same features; whole
clusters, taken in a seeded random order, are withheld as ``test`` until they hold at
least ``domain.test_fraction`` of the samples; the rest is dealt into train/val the same
way, stratified by cluster.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd
from sklearn.cluster import KMeans

from carmkin.choices import TRANSLATION_COMPONENTS
from carmkin.settings import SplitSettings

SUBSETS = ("train", "val", "test")


def workspace_clusters(translation: np.ndarray, n_clusters: int, seed: int) -> np.ndarray:
    """k-means labels (0..n_clusters-1) of the standardized translations, relabelled by cluster size."""
    n_clusters = min(n_clusters, len(translation))
    features = (translation - translation.mean(axis=0)) / translation.std(axis=0)
    labels = KMeans(n_clusters=n_clusters, n_init=4, random_state=seed).fit_predict(features)
    sizes = np.bincount(labels, minlength=n_clusters)
    rank = np.empty(n_clusters, dtype=np.int64)
    rank[np.lexsort((np.arange(n_clusters), -sizes))] = np.arange(n_clusters)
    return rank[labels]


def deal(groups: np.ndarray, fractions: Mapping[str, float], rng: np.random.Generator) -> np.ndarray:
    """Assign each sample a subset name: random order within groups, largest-deficit dealing (module doc)."""
    names = list(fractions)
    shares = np.array([fractions[n] for n in names], dtype=float)
    permutation = rng.permutation(len(groups))
    order = permutation[np.argsort(groups[permutation], kind="stable")]
    counts = np.zeros(len(names))
    dealt = np.empty(len(groups), dtype=np.int64)
    for position, sample in enumerate(order):
        choice = int(np.argmax(shares * (position + 1) - counts))
        counts[choice] += 1
        dealt[sample] = choice
    return np.array(names, dtype=object)[dealt]


def stratified_split(
    translation: np.ndarray, fractions: Mapping[str, float], n_strata: int, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """(stratum, subset) per sample for the stratified split."""
    strata = workspace_clusters(translation, n_strata, seed)
    return strata, deal(strata, fractions, np.random.default_rng([seed, 1]))


def resplit(free: pd.DataFrame, split: SplitSettings, seed: int) -> pd.DataFrame:
    """The stratified split of the free samples ``free`` (their translations) with ``split``'s fractions and
    strata and the seed ``seed``: per sample, its ``sample`` id, ``stratum`` and ``split`` (subset name). The
    split stage's index with ``seed = split.seed``; every other stage's re-split with another seed."""
    strata, subset = stratified_split(
        free[list(TRANSLATION_COMPONENTS)].to_numpy(), dict(split.fractions), split.n_strata, seed
    )
    return pd.DataFrame(
        {"sample": free["sample"].to_numpy(), "stratum": strata.astype(np.int64), "split": subset.astype(str)}
    )


def group_split(groups: np.ndarray, fractions: Mapping[str, float], seed: int) -> np.ndarray:
    """Subset name per sample, whole groups (a trajectory's segments) dealt to the subsets in a seeded order
    (:func:`deal` over the groups): no group is in two subsets."""
    unique, inverse = np.unique(groups, return_inverse=True)
    dealt = deal(np.zeros(len(unique), dtype=np.int64), fractions, np.random.default_rng([seed, 3]))
    return dealt[inverse]


def domain_split(
    translation: np.ndarray, n_clusters: int, test_fraction: float, val_fraction: float, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """(cluster, subset) per sample, ``test`` being whole withheld clusters."""
    clusters = workspace_clusters(translation, n_clusters, seed + 1)
    rng = np.random.default_rng([seed, 2])
    withheld: list[int] = []
    for cluster in rng.permutation(int(clusters.max()) + 1):
        if np.isin(clusters, withheld).mean() >= test_fraction:
            break
        withheld.append(int(cluster))
    test = np.isin(clusters, withheld)
    if test.all():
        raise ValueError(f"withholding clusters for test_fraction={test_fraction} leaves no training data")
    subset = np.full(len(clusters), "test", dtype=object)
    subset[~test] = deal(clusters[~test], {"train": 1.0 - val_fraction, "val": val_fraction}, rng)
    return clusters, subset


def stratum_deviation(strata: np.ndarray, subset: np.ndarray) -> float:
    """Largest |share of a stratum in a subset - its share overall|, in percentage points."""
    worst = 0.0
    overall = np.bincount(strata, minlength=strata.max() + 1) / len(strata)
    for name in np.unique(subset):
        part = strata[subset == name]
        share = np.bincount(part, minlength=len(overall)) / len(part)
        worst = max(worst, float(np.abs(share - overall).max()))
    return 100.0 * worst


def nearest_train_distances(features: np.ndarray, subset: np.ndarray) -> dict[str, dict[str, float]]:
    """A leakage check: for the val and test rows, the distance to the nearest training row in the
    features standardized on the training rows (min, p5, median, p95), and how many rows have an exact
    duplicate (distance < 1e-9) in training. Test rows no closer to training than val rows are, and no
    duplicates, mean the split hands the test no copies of what was learned."""
    from sklearn.neighbors import NearestNeighbors
    from sklearn.preprocessing import StandardScaler

    train = subset == "train"
    scaler = StandardScaler().fit(features[train])
    index = NearestNeighbors(n_neighbors=1).fit(scaler.transform(features[train]))
    out = {}
    for name in ("val", "test"):
        rows = subset == name
        if not rows.any():
            continue
        distance = index.kneighbors(scaler.transform(features[rows]))[0][:, 0]
        out[name] = {
            "min": float(distance.min()),
            "p5": float(np.percentile(distance, 5)),
            "median": float(np.median(distance)),
            "p95": float(np.percentile(distance, 95)),
            "duplicates": int((distance < 1e-9).sum()),
        }
    return out
