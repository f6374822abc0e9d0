"""Which families' models depend on the CPU: each family refit under the kernels another machine would pick.

    python -m carmkin.bench.machines --dof 5                 # after `dvc repro train@5` (any profile)
    python -m carmkin.bench.machines --dof 5 --seeds 3 --families ridge,knn,rf,gbm,mlp_small

Every family's trained bundle (``models/dofN``) is refit with its chosen hyperparameters on the training rows
(:class:`carmkin.learning.refit.Refits`) in one child process per kernel set: this CPU's own, then AVX2's
and AVX's (OpenBLAS, MKL and torch's ATen told to use them: the kernels of a machine without AVX-512, or
without AVX2), each with the run's seed and ``--seeds - 1`` more. Per family and direction one JSON line:
``same_bits`` (the test predictions of every kernel set are the same bits), ``kernel_rel`` (the largest
relative difference of a component's test MAE between kernel sets, seed by seed) against ``seed_rel`` (the
smallest std over the seeds of a component's test MAE, relative to its mean): a kernel difference below the
seed spread does not change a comparison between families.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import subprocess
import sys

import numpy as np

#: Environment of each kernel set (this CPU's own: none).
KERNELS = {
    "native": {},
    "avx2": {
        "OPENBLAS_CORETYPE": "Haswell",
        "MKL_ENABLE_INSTRUCTIONS": "AVX2",
        "ATEN_CPU_CAPABILITY": "avx2",
    },
    "avx": {
        "OPENBLAS_CORETYPE": "Sandybridge",
        "MKL_ENABLE_INSTRUCTIONS": "AVX",
        "ATEN_CPU_CAPABILITY": "default",
    },
}


def refit_scores(dof: int, families: list[str] | None, seeds: int, params_file: str) -> dict:
    """{direction/family: {"bits": hash of every seed's test predictions, "mae": [[test MAE per component]
    per seed]}} of this process's kernels."""
    import torch

    from carmkin.config import load_params
    from carmkin.data.samples import learning_data, learning_frames
    from carmkin.kinematics.robot import CarmTable
    from carmkin.learning import settings as learning
    from carmkin.learning.encoding import Task
    from carmkin.learning.metrics import evaluate_split
    from carmkin.learning.models import load_model
    from carmkin.learning.refit import Refits
    from carmkin.paths import PATHS
    from carmkin.settings import Params

    params = Params(load_params(params_file))
    train = learning.training(params)
    torch.set_num_threads(train.torch_threads)
    declared = learning.families(params)
    samples, index = learning_data(PATHS, dof)
    out = {}
    for direction in train.directions:
        task = Task(CarmTable(dof, pose_convention=train.pose_convention), direction, train.encoding)
        frames = {s: learning_frames(samples, index, direction, s) for s in ("train", "val", "test")}
        for name in families or list(declared):
            tuned = load_model(PATHS.model(dof, direction, name))
            digest, maes = hashlib.sha256(), []
            for seed in range(train.seed, train.seed + seeds):
                with Refits(dataclasses.replace(train, network_workers=0, fit_threads=1)) as refits:
                    model = refits.retrain(
                        tuned, declared[name], frames, seed, encoding=train.encoding
                    ).result()
                predicted = model.predict(frames["test"][0])
                digest.update(predicted.to_numpy().tobytes())
                scores = evaluate_split(task, lambda _: predicted, *frames["test"])
                maes.append([scores[c.name]["mae"] for c in task.components])
            out[f"{direction}/{name}"] = {"bits": digest.hexdigest(), "mae": maes}
    return out


def compare(runs: dict[str, dict]) -> list[dict]:
    """One row per direction/family: same bits under every kernel set, the largest relative test-MAE
    difference between kernel sets, the smallest relative seed std of a component's test MAE."""
    rows = []
    for key in runs["native"]:
        native = np.array(runs["native"][key]["mae"])  # (seeds, components)
        others = [np.array(run[key]["mae"]) for run in runs.values()]
        kernel_rel = max(float(np.max(np.abs(o - native) / np.abs(native))) for o in others)
        seed_std = native.std(axis=0, ddof=1) / native.mean(axis=0) if len(native) > 1 else None
        seed_rel = None if seed_std is None else float(np.min(seed_std))
        rows.append(
            {
                "model": key,
                "same_bits": len({run[key]["bits"] for run in runs.values()}) == 1,
                "kernel_rel": kernel_rel,
                "seed_rel": seed_rel,
                "kernels": list(runs),
            }
        )
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--dof", type=int, default=5)
    parser.add_argument("--seeds", type=int, default=3, help="the run's seed and this many minus one more")
    parser.add_argument("--families", help="comma-separated (default: every family of params.yaml)")
    parser.add_argument("--kernels", default=",".join(KERNELS), help=f"from {list(KERNELS)}")
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    families = args.families.split(",") if args.families else None
    if args.child:
        print(json.dumps(refit_scores(args.dof, families, args.seeds, args.params)))
        return
    kernels = args.kernels.split(",")
    unknown = sorted(set(kernels) - set(KERNELS))
    if unknown or "native" not in kernels:
        parser.error(f"--kernels: {unknown or kernels} (allowed: {list(KERNELS)}, native among them)")
    runs = {}
    for kernel in kernels:
        child = [sys.executable, "-m", "carmkin.bench.machines", "--child", "--dof", str(args.dof)]
        child += ["--seeds", str(args.seeds), "--params", args.params]
        child += ["--families", args.families] if args.families else []
        done = subprocess.run(
            child, env={**os.environ, **KERNELS[kernel]}, capture_output=True, text=True, check=False
        )
        if done.returncode != 0:
            raise SystemExit(f"the {kernel} refit failed:\n{done.stderr[-3000:]}")
        runs[kernel] = json.loads(done.stdout.splitlines()[-1])
    for row in compare(runs):
        print(json.dumps({"dof": args.dof, "seeds": args.seeds, **row}), flush=True)


if __name__ == "__main__":
    main()
