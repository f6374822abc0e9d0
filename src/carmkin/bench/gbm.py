"""LightGBM grown as scikit-learn's trees against scikit-learn's exact-split ``GradientBoostingRegressor``
(the paper's booster), on a DoF's own data: is the faster booster the same model within the seed spread?

    python -m carmkin.bench.gbm --dof 7                  # after `dvc repro split@7` (paper profile)
    python -m carmkin.bench.gbm --dof 9 --trees 300 --depth 3 --seeds 3

For each seed s: the stratified split of the free samples with seed s (as the split stage draws it),
both boosters fit with the same learning rate (the paper's 0.2), trees, depth and random_state s on the
training rows of the protocol's encoding (params.yaml), for every FK component, and scored on the test
rows (MAE, mm or deg). Prints one JSON line per (component, booster) with the mean and std over seeds of
the test MAE and the fit seconds per tree, then a line per component: |mean difference| against the
larger seed std (``within_spread``).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from carmkin import settings
from carmkin.config import load_params
from carmkin.data.samples import learning_data, learning_frames
from carmkin.data.splits import stratified_split
from carmkin.kinematics.robot import CarmTable
from carmkin.learning import settings as learning_settings
from carmkin.learning.encoding import Task
from carmkin.learning.families import gbm
from carmkin.learning.models import fit_estimator, predict
from carmkin.paths import PATHS


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--dof", type=int, default=7)
    parser.add_argument("--trees", type=int, default=200)
    parser.add_argument("--depth", type=int, default=3)
    parser.add_argument("--learning-rate", type=float, default=0.2)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--max-bin", type=int, default=65535)
    parser.add_argument("--params", default="params.yaml")
    args = parser.parse_args(argv)
    params = settings.Params(load_params(args.params))
    train, split = learning_settings.training(params), settings.split(params)
    samples, _ = learning_data(PATHS, args.dof)
    task = Task(CarmTable(args.dof, pose_convention=train.pose_convention), "fk", train.encoding)
    free = samples[samples["label"] == "free"].reset_index(drop=True)
    boosters = {
        "exact": {"booster": "exact"},
        "lightgbm": {"booster": "lightgbm", "max_bin": args.max_bin, "n_jobs": 2},
    }
    scores: dict[tuple[str, str], list[float]] = {}
    seconds: dict[str, list[float]] = {b: [] for b in boosters}
    for seed in range(split.seed, split.seed + args.seeds):
        _, subset = stratified_split(
            free[["tx", "ty", "tz"]].to_numpy(), dict(split.fractions), split.n_strata, seed
        )
        index = free[["sample"]].assign(split=subset.astype(str))
        (train_in, train_out), (test_in, test_out) = (
            learning_frames(samples, index, "fk", s) for s in ("train", "test")
        )
        x, x_test = task.features(train_in), task.features(test_in)
        for component in task.components:
            y = task.targets(component, train_out)
            true = test_out[component.name].to_numpy(dtype=float)
            for booster, extra in boosters.items():
                estimator = gbm(
                    **extra,
                    learning_rate=args.learning_rate,
                    n_estimators=args.trees,
                    max_depth=args.depth,
                    n_outputs=y.shape[1],
                    seed=seed,
                )
                start = time.perf_counter()
                fit_estimator(estimator, x, y)
                seconds[booster].append((time.perf_counter() - start) / args.trees / y.shape[1])
                error = task.error(component, task.decode(component, predict(estimator, x_test)), true)
                scores.setdefault((component.name, booster), []).append(float(np.mean(np.abs(error))))
    for component in task.components:
        rows = {}
        for booster in boosters:
            values = np.array(scores[component.name, booster])
            rows[booster] = {
                "mean": float(values.mean()),
                "std": float(values.std(ddof=1)) if len(values) > 1 else 0.0,
            }
            print(
                json.dumps(
                    {
                        "dof": args.dof,
                        "component": component.name,
                        "booster": booster,
                        "test_mae_mean": rows[booster]["mean"],
                        "test_mae_std": rows[booster]["std"],
                        "unit": "deg" if component.is_angle else "mm",
                        "s_per_tree": float(np.mean(seconds[booster])),
                    }
                ),
                flush=True,
            )
        difference = abs(rows["exact"]["mean"] - rows["lightgbm"]["mean"])
        spread = max(rows["exact"]["std"], rows["lightgbm"]["std"])
        print(
            json.dumps(
                {
                    "dof": args.dof,
                    "component": component.name,
                    "mean_difference": difference,
                    "seed_std": spread,
                    "within_spread": bool(difference <= spread),
                }
            ),
            flush=True,
        )


if __name__ == "__main__":
    main()
