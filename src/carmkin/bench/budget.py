"""Cost table of the paper's training protocol on this machine, measured before it is run.

    python -m carmkin.bench.budget                       # every DoF of the paper profile
    python -m carmkin.bench.budget --dofs 9 --trees 3

For each DoF (training rows: 70% of the paper profile's free samples; FK: the DoF's joints in, IK: the
six pose components in) it times, on seeded random data of that shape: one tree of scikit-learn's
exact-split ``GradientBoostingRegressor`` (``--gbm-depth``) and one ``HistGradientBoostingRegressor``
iteration, one full-depth Random Forest tree with 2 jobs, and one epoch of the paper's MLP (256/128/64,
batch 32) as the vectorised ensemble of the direction's components. It then prints the cost of one
refit of every component (FK: 6 components, IK: one per joint) with ``--gbm-trees`` boosting trees,
``--rf-trees`` forest trees and ``--mlp-epochs`` epochs, and the cost of one cross-validated trial
(``--cv-rows`` rows, ``--cv-folds`` folds) per component. One JSON line per (DoF, direction, family).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from sklearn.ensemble import GradientBoostingRegressor, HistGradientBoostingRegressor, RandomForestRegressor

from carmkin import settings
from carmkin.bench.mlp import step_ms
from carmkin.choices import DOF_CONFIGURATIONS
from carmkin.config import compose


def seconds_per_unit(make, x: np.ndarray, y: np.ndarray, units: int) -> float:
    """Fit time of ``make(units)`` on (x, y), divided by ``units``."""
    start = time.perf_counter()
    make(units).fit(x, y)
    return (time.perf_counter() - start) / units


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--dofs", default=",".join(map(str, DOF_CONFIGURATIONS)))
    parser.add_argument("--trees", type=int, default=4, help="trees timed per estimator")
    parser.add_argument("--gbm-depth", type=int, default=5)
    parser.add_argument("--gbm-trees", type=int, default=300)
    parser.add_argument("--rf-trees", type=int, default=200)
    parser.add_argument("--mlp-epochs", type=int, default=300)
    parser.add_argument("--cv-rows", type=int, default=10_000)
    parser.add_argument("--cv-folds", type=int, default=5)
    parser.add_argument("--mlp-steps", type=int, default=100, help="Adam steps timed per ensemble size")
    args = parser.parse_args(argv)
    params = settings.Params(compose(["profile=paper"]))
    epoch_step = {k: step_ms(k, (256, 128, 64), (0.3, 0.2), args.mlp_steps, 32) for k in (6, 9)}
    for dof in (int(d) for d in args.dofs.split(",")):
        rows = int(0.7 * params.integer(f"generate.n_free.dof{dof}"))
        for direction, n_in, components in (("fk", dof, 6), ("ik", 6, dof)):
            rng = np.random.default_rng([dof, n_in])
            x = rng.uniform(-1, 1, (rows, n_in))
            y = np.sin(x @ rng.normal(size=n_in)) + 0.1 * x[:, 0] ** 2
            cv_rows = min(args.cv_rows, rows)
            cv_fit_rows = int(cv_rows * (args.cv_folds - 1) / args.cv_folds)
            units = {
                "gbm_exact": lambda n, d=args.gbm_depth: GradientBoostingRegressor(
                    n_estimators=n, max_depth=d, learning_rate=0.2, random_state=0
                ),
                "gbm_hist": lambda n: HistGradientBoostingRegressor(max_iter=n, early_stopping=False),
                "rf": lambda n: RandomForestRegressor(n_estimators=n, n_jobs=2, random_state=0),
            }
            counts = {"gbm_exact": args.gbm_trees, "gbm_hist": args.gbm_trees, "rf": args.rf_trees}
            for family, make in units.items():
                full = seconds_per_unit(make, x, y, args.trees)
                cv = seconds_per_unit(make, x[:cv_fit_rows], y[:cv_fit_rows], args.trees)
                row = {
                    "dof": dof,
                    "direction": direction,
                    "family": family,
                    "train_rows": rows,
                    "s_per_unit": full,
                    "units": counts[family],
                    "refit_min": components * counts[family] * full / 60,
                    "cv_trial_min": components * args.cv_folds * counts[family] * cv / 60,
                }
                print(json.dumps(row), flush=True)
            per_epoch = int(np.ceil(rows / 32)) * epoch_step[6 if components <= 6 else 9] / 1e3
            print(
                json.dumps(
                    {
                        "dof": dof,
                        "direction": direction,
                        "family": "mlp (ensemble)",
                        "train_rows": rows,
                        "s_per_unit": per_epoch,
                        "units": args.mlp_epochs,
                        "refit_min": args.mlp_epochs * per_epoch / 60,
                    }
                ),
                flush=True,
            )


if __name__ == "__main__":
    main()
