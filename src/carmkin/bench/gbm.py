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

from carmkin import settings
from carmkin.config import load_params
from carmkin.data.samples import learning_data, learning_frames
from carmkin.data.splits import resplit
from carmkin.kinematics.robot import CarmTable
from carmkin.learning import settings as learning_settings
from carmkin.learning.boosters import booster_errors, within_seed_spread
from carmkin.learning.encoding import Task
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
    parser.add_argument("--max-bin", type=int, help="LightGBM's bins per feature (default: the gbm family's)")
    parser.add_argument("--params", default="params.yaml")
    args = parser.parse_args(argv)
    params = settings.Params(load_params(args.params))
    train, split = learning_settings.training(params), settings.split(params)
    family = learning_settings.families(params)["gbm"]
    samples, _ = learning_data(PATHS, args.dof)
    task = Task(CarmTable(args.dof, pose_convention=train.pose_convention), "fk", train.encoding)
    free = samples[samples["label"] == "free"].reset_index(drop=True)

    def frames_of(seed: int):
        index = resplit(free, split, seed)
        return tuple(learning_frames(samples, index, "fk", s) for s in ("train", "test"))

    values = {"learning_rate": args.learning_rate, "n_estimators": args.trees, "max_depth": args.depth}
    max_bin = args.max_bin or family.fixed.get("max_bin")
    if max_bin is None:
        parser.error(
            f"--max-bin: the gbm family of {args.params} fixes none (booster {family.fixed['booster']})"
        )
    boosters = {
        "exact": {"booster": "exact"},
        "lightgbm": {"booster": "lightgbm", "max_bin": max_bin, "n_jobs": 2},
    }
    seeds = list(range(split.seed, split.seed + args.seeds))
    hyperparameters = {c.name: values for c in task.components}
    errors = booster_errors(task, family, hyperparameters, boosters, frames_of, seeds)
    stats = errors.groupby(["component", "booster"], sort=False)
    for (component, booster), group in stats:
        line = {"dof": args.dof, "component": component, "booster": booster}
        line |= {"test_mae_mean": float(group["test_mae"].mean())}
        line |= {"test_mae_std": float(group["test_mae"].std(ddof=1)) if len(group) > 1 else 0.0}
        line |= {"unit": "deg" if component.startswith("r") else "mm"}
        line |= {"s_per_tree": float((group["fit_s"] / args.trees).mean())}
        print(json.dumps(line), flush=True)
    for row in within_seed_spread(errors).to_dict("records"):
        verdict = {k: row[k] for k in ("component", "mean_difference", "seed_std", "within_spread")}
        print(json.dumps({"dof": args.dof, **verdict}), flush=True)


if __name__ == "__main__":
    main()
