"""Collision-annotated datasets: seeded uniform sampling, labels, poses and IK labels.

Every drawn configuration is kept with its label, so the collision-free learning set is
a filter, not a loss:

- ``colliding``: some C-arm shape touches a table shape;
- ``near``: collision-free, but closer than the margin (default 20 mm);
- ``free``: clearance of at least the margin. Only these are learned from.

A free sample's IK label is ``analytic(pose(q))``, the closed form with the redundancy rule
(:mod:`carmkin.kinematics.analytic`, the same code as ``carmkin ik --method analytic``); where that
solution is not free, the search's (:mod:`carmkin.kinematics.search`, the same as ``carmkin ik``'s, with
"free" for "collision-free": its lowest-cost free candidate, else the clearance ascent's point if that is
free; ``ik_status`` ``searched``); the sample loses its IK label only when the search finds none
(``collides`` / ``near``: counted in the summary).

Batch ``b`` of DoF ``d`` draws from ``numpy.random.default_rng([seed, d, b])`` (the explain stage's
datasets under other samplings: :mod:`carmkin.data.sampling`), and batches are consumed in order until the
target count of ``free`` samples is reached (the last batch is cut at that sample). The bytes therefore
depend on the seed, the batch size and the target, never on the number of worker processes.
"""

from __future__ import annotations

import math
import multiprocessing
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
from tqdm import tqdm

from carmkin.choices import POSE_COMPONENTS
from carmkin.data.samples import IK_LABELLED, IK_STATUSES, LABELS, ik_column
from carmkin.data.sampling import batch_configurations
from carmkin.errors import CarmkinError
from carmkin.kinematics.analytic import AnalyticIk, Tolerance, search_table
from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.redundancy import RedundancyResolver
from carmkin.kinematics.robot import CarmTable
from carmkin.kinematics.search import FreeSolutionSearch
from carmkin.settings import GenerationSettings


class Labeller:
    """Per-process robot, collision checker and closed-form IK for one DoF."""

    def __init__(self, settings: GenerationSettings):
        self.settings = settings
        self.robot = CarmTable(settings.dof, pose_convention=settings.pose_convention)
        self.checker = CollisionChecker(self.robot)
        self.ik = AnalyticIk(
            self.robot,
            RedundancyResolver(self.robot, settings.ik_preferred, settings.ik_weights),
            Tolerance.from_file_units(settings.tol_mm, settings.tol_deg),
        )
        self.search = FreeSolutionSearch(
            self.ik,
            self.checker,
            search_table(settings.search_candidates, settings.search_seed),
            settings.search_evaluations,
        )

    def label(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Labels, clearance (mm) and pair for configurations q (SI)."""
        report = self.checker.check(q)
        clearance_mm = report.clearance_m * 1000.0
        labels = np.where(
            report.collides,
            "colliding",
            np.where(clearance_mm < self.settings.near_margin_mm, "near", "free"),
        )
        return labels, clearance_mm, report.pair

    def _not_free(self, q: np.ndarray) -> bool:
        """Colliding (the cheap test first) or closer to the table than the near margin."""
        if self.checker.collides(q):
            return True
        return self.checker.closest_pair(q)[1] * 1000.0 < self.settings.near_margin_mm

    def ik_labels(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q_ik, ik_status) for free configurations q (SI): the closed form's solution of their pose with
        the redundancy rule (``ok``) or, where that is not free, the search's lowest-cost free solution
        (``searched``); none found: the rule's label (``collides``, ``near``) and NaN joints; no solution
        within the limits: ``unresolved``."""
        translation, rotation = self.ik.fk.placements_in_table(q)
        solved = self.ik.solve(translation, rotation)
        q_ik, status = solved.q, np.where(solved.status == "ok", "ok", "unresolved").astype(object)
        found = np.flatnonzero(status == "ok")
        # a solution equal to q is q itself: free by construction; any other is labelled
        moved = found[~np.all(np.isclose(q_ik[found], q[found], rtol=0.0, atol=1e-12), axis=1)]
        if len(moved):
            labels = self.label(q_ik[moved])[0]
            rejected = moved[labels != "free"]
            status[rejected] = np.where(labels[labels != "free"] == "colliding", "collides", "near")
            margin_m = self.settings.near_margin_mm / 1000.0
            for i in rejected:
                alternative = self.search.find(q_ik[i], self._not_free, margin_m).q
                if alternative is not None:
                    q_ik[i], status[i] = alternative, "searched"
        q_ik[~np.isin(status, IK_LABELLED)] = np.nan
        return q_ik, status

    def configurations(self, index: int) -> np.ndarray:
        """Batch ``index``'s configurations (SI) under the settings' sampling."""
        s = self.settings
        return batch_configurations(self.robot, s.sampling, s.seed, index, s.batch_size, s.n_free)

    def batch(self, index: int) -> pd.DataFrame:
        self.checker.reset()  # a batch's results must not depend on the batch before it
        q = self.configurations(index)
        labels, clearance_mm, pair = self.label(q)
        poses = self.robot.fk(q).as_components()

        free = labels == "free"
        q_ik = np.full_like(q, np.nan)
        status = np.full(len(q), "", dtype=object)
        q_ik[free], status[free] = self.ik_labels(q[free])

        frame = pd.DataFrame(self.robot.from_si(q), columns=list(self.robot.codes))
        frame[list(POSE_COMPONENTS)] = poses
        frame["label"] = labels.astype(str)
        frame["clearance_mm"] = clearance_mm
        frame["pair"] = pair.astype(str)
        frame["ik_status"] = status.astype(str)
        q_ik_file = self.robot.from_si(q_ik)
        for i, code in enumerate(self.robot.codes):
            frame[ik_column(code)] = q_ik_file[:, i]
        return frame


_WORKER: Labeller | None = None
NO_FREE_BATCHES = 20  # batches drawn without one free sample before generation gives up


def _init_worker(settings: GenerationSettings) -> None:
    global _WORKER
    _WORKER = Labeller(settings)


def _worker_batch(index: int) -> pd.DataFrame:
    assert _WORKER is not None
    return _WORKER.batch(index)


@dataclass
class GenerationResult:
    frame: pd.DataFrame
    n_batches: int
    duration_s: float


def generate(settings: GenerationSettings, progress: bool = True, label: str = "") -> GenerationResult:
    """Draw batches until ``settings.n_free`` free samples exist; return every drawn sample (``label``: the
    progress bar's name of the dataset)."""
    start = time.perf_counter()
    batches: list[pd.DataFrame] = []
    n_free, next_index = 0, 0
    bar = tqdm(
        total=settings.n_free,
        desc=f"generate {settings.dof}-DoF {label}".rstrip(),
        unit="free",
        disable=not progress,
        leave=False,
    )
    if settings.workers > 1:
        pool = multiprocessing.get_context("fork").Pool(settings.workers, _init_worker, (settings,))
        run_wave = pool.imap
    else:
        local = Labeller(settings)
        pool, run_wave = None, lambda fn, indices: map(lambda i: local.batch(i), indices)
    try:
        while n_free < settings.n_free:
            rate = (n_free / (next_index * settings.batch_size)) if next_index else 0.5
            needed = math.ceil((settings.n_free - n_free) / max(rate, 0.05) / settings.batch_size)
            wave = range(next_index, next_index + max(needed, settings.workers))
            for frame in run_wave(_worker_batch, wave):
                next_index += 1
                free_here = int((frame["label"] == "free").sum())
                if n_free + free_here >= settings.n_free:
                    cut = np.flatnonzero(frame["label"].to_numpy() == "free")[settings.n_free - n_free - 1]
                    frame = frame.iloc[: cut + 1]
                    free_here = settings.n_free - n_free
                batches.append(frame)
                n_free += free_here
                bar.update(free_here)
                if n_free >= settings.n_free:
                    break
                if n_free == 0 and next_index >= NO_FREE_BATCHES:
                    raise CarmkinError(
                        f"{settings.dof}-DoF, sampling {settings.sampling.kind}: not one free sample in the "
                        f"first {next_index * settings.batch_size:,} drawn: every configuration it draws "
                        "touches the table or lies within the near margin"
                    )
    except BaseException:
        if pool is not None:  # interrupted (SIGTERM, Ctrl-C) or failed: stop the workers now
            pool.terminate()
        raise
    finally:
        bar.close()
    if pool is not None:
        # Let the wave's remaining batches finish and the workers exit on their sentinels. Not terminate():
        # when it raced a worker that had just exited, Pool left a fresh worker blocked forever on the task
        # queue's lock (seen as a hung `dvc repro`, CPython 3.11).
        pool.close()
        pool.join()
    frame = pd.concat(batches, ignore_index=True)
    frame.insert(0, "sample", np.arange(len(frame), dtype=np.int64))
    return GenerationResult(frame, next_index, time.perf_counter() - start)


def summarise(result: GenerationResult, settings: GenerationSettings) -> dict:
    """Counts, rates and throughput of one generated dataset (JSON-ready)."""
    frame = result.frame
    counts = {label: int((frame["label"] == label).sum()) for label in LABELS}
    free = frame[frame["label"] == "free"]
    ik_counts = {status: int((free["ik_status"] == status).sum()) for status in IK_STATUSES}
    n = len(frame)
    return {
        "dof": settings.dof,
        "joints": list(settings.joints),
        "seed": settings.seed,
        "target_free": settings.n_free,
        "n_drawn": n,
        "n_batches": result.n_batches,
        "counts": counts,
        "collision_rate": counts["colliding"] / n,
        "near_rate": counts["near"] / n,
        "ik": {
            "resolved": ik_counts["ok"] + ik_counts["searched"],
            "searched": ik_counts["searched"],
            "failed": {k: v for k, v in ik_counts.items() if k not in IK_LABELLED},
            "failure_rate": 1.0 - (ik_counts["ok"] + ik_counts["searched"]) / max(len(free), 1),
        },
        "duration_s": result.duration_s,
        "samples_per_s": n / result.duration_s,
    }
