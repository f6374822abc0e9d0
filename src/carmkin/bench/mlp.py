"""MLP training benchmark: one network at a time against the vectorised ensemble, per step and per epoch.

    python -m carmkin.bench.mlp                    # the paper's 256/128/64 (dropout 0.3/0.2), batch 32
    python -m carmkin.bench.mlp --members 6,9 --steps 300 --hidden 128,64,32 --dropout 0,0

Times ``--steps`` Adam steps (after a warm-up) of one network and of ensembles of each ``--members``
count, on seeded random data with 12 input features (the paper profile's IK features; FK has 9 or
fewer), on the device torch picks (CUDA when present). Then the cost of one epoch of the paper's
recipe per DoF (the training subset: 70% of the paper profile's free samples; batch 32): one by
one (components x steps x per-step time) and as one ensemble per (direction, family), and the
worst case of 300 epochs for one MLP family (FK: 6 components, IK: the DoF's joints). Prints one
JSON line per measurement.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch

from carmkin import settings
from carmkin.choices import DOF_CONFIGURATIONS
from carmkin.config import compose
from carmkin.learning.mlp import TorchMLPRegressor, fit_ensemble, torch_device


def step_ms(
    members: int, hidden: tuple[int, ...], dropout: tuple[float, ...], steps: int, batch: int
) -> float:
    """Milliseconds per Adam step of an ensemble of ``members`` networks: the time between the ends of its
    second and fourth epochs (of ``steps`` batches each, the small validation pass included), over the
    steps in between."""
    rng = np.random.default_rng(0)
    x = rng.normal(size=(steps * batch, 12))
    ys = [np.sin(x @ rng.normal(size=12)) for _ in range(members)]
    x_val, ys_val = x[:batch], [y[:batch] for y in ys]

    estimators = [
        TorchMLPRegressor(hidden=hidden, dropout=dropout, batch_size=batch, max_epochs=4, seed=m)
        for m in range(members)
    ]
    ends: list[float] = []

    def on_epoch(member: int, epoch: int, loss: float) -> None:
        if member == 0:
            ends.append(time.perf_counter())

    fit_ensemble(estimators, x, ys, x_val, ys_val, on_epoch=on_epoch)
    return (ends[3] - ends[1]) / (2 * steps) * 1e3  # epochs 3 and 4: warmed up, set-up excluded


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--members", default="2,6,9", help="ensemble sizes, e.g. 6,9")
    parser.add_argument("--steps", type=int, default=200, help="steps per timed epoch")
    parser.add_argument("--hidden", default="256,128,64")
    parser.add_argument("--dropout", default="0.3,0.2")
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads (the smoke profile: 1)")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    hidden = tuple(int(h) for h in args.hidden.split(","))
    dropout = tuple(float(d) for d in args.dropout.split(","))
    device = str(torch_device())
    base = {
        "device": device,
        "threads": args.threads,
        "hidden": hidden,
        "dropout": dropout,
        "batch": args.batch,
    }
    one = step_ms(1, hidden, dropout, args.steps, args.batch)
    print(json.dumps({**base, "members": 1, "step_ms": one}), flush=True)
    per_step = {1: one}
    for members in (int(m) for m in args.members.split(",")):
        ms = step_ms(members, hidden, dropout, args.steps, args.batch)
        per_step[members] = ms
        print(
            json.dumps(
                {**base, "members": members, "step_ms": ms, "speedup_vs_one_by_one": members * one / ms}
            ),
            flush=True,
        )
    params = settings.Params(compose(["profile=paper"]))
    for dof in DOF_CONFIGURATIONS:
        steps = int(np.ceil(0.7 * params.integer(f"generate.n_free.dof{dof}") / args.batch))
        row = {**base, "dof": dof, "steps_per_epoch": steps}
        for direction, k in (("fk", 6), ("ik", len(DOF_CONFIGURATIONS[dof]))):
            ensemble_ms = per_step.get(k)
            if ensemble_ms is None:  # interpolate linearly in the members between the measured sizes
                sizes = sorted(per_step)
                ensemble_ms = float(np.interp(k, sizes, [per_step[s] for s in sizes]))
            row[f"{direction}_epoch_s_one_by_one"] = k * steps * one / 1e3
            row[f"{direction}_epoch_s_ensemble"] = steps * ensemble_ms / 1e3
            row[f"{direction}_300_epochs_h_ensemble"] = 300 * steps * ensemble_ms / 3.6e6
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
