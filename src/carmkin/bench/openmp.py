"""LightGBM's cross-validation beside busy processes, before and after a threaded random forest fit in the
same process, with OpenMP threads spinning or waiting passively: a first hypothesis for the train stage's
slow first boosting study, which did not repeat on a quiet machine (docs/pipeline.md).

    python -m carmkin.bench.openmp                               # OpenMP's default waiting
    OMP_WAIT_POLICY=PASSIVE python -m carmkin.bench.openmp       # what every stage process uses

Two background processes train a 256/128/64 torch network on one thread each (the network workers); this
process times a 5-fold cross-validation of a 300-tree, depth-3 LightGBM (two threads, 65,535 bins) on 3,000
of 92,000 uniform rows (one train study's trial 0), fits a 100-tree random forest with ``n_jobs=2`` on all
rows, and times the cross-validation twice more. Prints one JSON line per timing. Run it without
``carmkin.stages`` imported, from a shell where OMP_WAIT_POLICY is as you want it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np
from sklearn.ensemble import RandomForestRegressor
from sklearn.model_selection import KFold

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


def cross_validation_s(x: np.ndarray, y: np.ndarray) -> float:
    """Seconds of one 5-fold LightGBM cross-validation (fits only) on (x, y)."""
    from lightgbm import LGBMRegressor

    start = time.perf_counter()
    for fit_rows, _ in KFold(5, shuffle=True, random_state=0).split(x):
        booster = LGBMRegressor(
            n_estimators=300, max_depth=3, num_leaves=8, learning_rate=0.2, max_bin=65535, n_jobs=2,
            verbose=-1,
        )
        booster.fit(x[fit_rows], y[fit_rows])
    return time.perf_counter() - start


def main() -> None:
    rng = np.random.default_rng(0)
    x = rng.uniform(size=(92_000, 6))
    y = np.sin(x @ rng.normal(size=(6, 9)))
    cv_rows = rng.choice(len(x), 3000, replace=False)
    trainers = [subprocess.Popen([sys.executable, "-c", TRAINER]) for _ in range(2)]
    try:
        time.sleep(3)
        policy = os.environ.get("OMP_WAIT_POLICY", "(default)")

        def report(what: str, seconds: float) -> None:
            line = {"omp_wait_policy": policy, "timing": what, "seconds": round(seconds, 2)}
            print(json.dumps(line), flush=True)

        report("cv before the forest", cross_validation_s(x[cv_rows], y[cv_rows, 0]))
        start = time.perf_counter()
        RandomForestRegressor(100, max_leaf_nodes=1024, max_samples=0.5, n_jobs=2, random_state=0).fit(x, y)
        report("forest fit", time.perf_counter() - start)
        for what in ("cv after the forest", "cv again"):
            report(what, cross_validation_s(x[cv_rows], y[cv_rows, 0]))
    finally:
        for trainer in trainers:
            trainer.kill()


if __name__ == "__main__":
    main()
