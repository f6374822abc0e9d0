"""LightGBM's 5-fold cross-validation on one and on two threads, on a quiet machine and beside two busy torch
trainers (the train stage's network workers): why the stages' boosters run one thread
(conf/model/paper_gbm.yaml) and why only the test targets wait passively (Makefile).

    python -m carmkin.bench.openmp                               # OpenMP's default waiting
    OMP_WAIT_POLICY=PASSIVE python -m carmkin.bench.openmp       # what the test targets use

Times carmkin's LightGBM booster (65,535 bins, 300 trees, learning rate 0.2, depth 3 and 5) fitted on the
folds of 3,000 uniform 9-feature rows (one train study's trial), and checks that one and two threads predict
the same. Prints one JSON line per timing. Run it from a shell where OMP_WAIT_POLICY is as you want it.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np
from sklearn.model_selection import KFold

from carmkin.config import compose
from carmkin.learning.families import gradient_booster

TRAINER = """
import torch
torch.set_num_threads(1)
relu = torch.nn.ReLU
net = torch.nn.Sequential(torch.nn.Linear(9, 256), relu(), torch.nn.Linear(256, 128), relu(),
                          torch.nn.Linear(128, 64), relu(), torch.nn.Linear(64, 9))
opt, x = torch.optim.Adam(net.parameters()), torch.randn(32, 9)
while True:
    opt.zero_grad(); net(x).square().mean().backward(); opt.step()
"""


def cross_validation(
    x: np.ndarray, y: np.ndarray, n_jobs: int, depth: int, max_bin: int, trees: int = 300
) -> tuple[float, np.ndarray]:
    """Seconds of one 5-fold cross-validation (fits only) and its out-of-fold predictions."""
    hyper = {"n_estimators": trees, "learning_rate": 0.2, "max_depth": depth, "max_bin": max_bin}
    hyper["n_jobs"] = n_jobs
    start, predictions = time.perf_counter(), np.empty_like(y)
    for fit_rows, held_out in KFold(5, shuffle=True, random_state=0).split(x):
        booster = gradient_booster("lightgbm", hyper, 0).fit(x[fit_rows], y[fit_rows])
        predictions[held_out] = booster.predict(x[held_out])
    return time.perf_counter() - start, predictions


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=3000, help="uniform 9-feature rows (default 3,000)")
    parser.add_argument("--trees", type=int, default=300, help="trees per fit (default 300)")
    args = parser.parse_args(argv)
    max_bin = compose(["model=[paper_gbm]"])["model"]["gbm"]["fixed"]["max_bin"]  # the paper protocol's
    rng = np.random.default_rng(0)
    x = rng.uniform(size=(args.rows, 9))
    y = np.sin(x @ rng.normal(size=9))
    policy = os.environ.get("OMP_WAIT_POLICY", "(default)")
    for beside in ("quiet", "two torch trainers"):
        busy = 0 if beside == "quiet" else 2
        trainers = [subprocess.Popen([sys.executable, "-c", TRAINER]) for _ in range(busy)]
        try:
            time.sleep(3 if trainers else 0)
            for depth in (3, 5):
                (one_s, one), (two_s, two) = (
                    cross_validation(x, y, n, depth, max_bin, args.trees) for n in (1, 2)
                )
                line = {"omp_wait_policy": policy, "beside": beside, "max_depth": depth}
                line |= {"one_thread_s": round(one_s, 2), "two_threads_s": round(two_s, 2)}
                line["same_predictions"] = bool(np.array_equal(one, two))
                print(json.dumps(line), flush=True)
        finally:
            for trainer in trainers:
                trainer.kill()


if __name__ == "__main__":
    main()
