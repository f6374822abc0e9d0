"""The benchmarks without a test elsewhere run on tiny inputs and print what they claim; their timings are
theirs to report (docs/benchmarks.md), not tested."""

from __future__ import annotations

import json

from carmkin.config import compose
from carmkin.settings import Params, dofs
from tests.conftest import ROOT


def test_the_openmp_benchmark_predicts_the_same_on_one_and_two_threads(capsys):
    from carmkin.bench.openmp import main

    main(["--rows", "200", "--trees", "5"])
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [(r["beside"], r["max_depth"]) for r in rows] == [
        (beside, depth) for beside in ("quiet", "two torch trainers") for depth in (3, 5)
    ]
    assert all(r["same_predictions"] for r in rows)  # the reason the stages may run one thread
    assert all(r["one_thread_s"] > 0 and r["two_threads_s"] > 0 for r in rows)


def test_the_planning_benchmark_accounts_for_every_segment(capsys):
    from carmkin.bench.plan import main

    main(["--dofs", "5,9", "--segments", "4", "--params", str(ROOT / "params.yaml")])
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["dof"] for r in rows] == [5, 9]
    for row in rows:  # each segment connected directly, by a detour, or failed
        assert row["segments"] == 4
        assert row["direct"]["n"] + row["planned"]["n"] + row["failed"] == 4
        assert row["motion_checks_per_s"] > 0


def test_the_generation_benchmark_makes_every_dataset_of_the_profile(capsys):
    from carmkin.bench.generate import main

    main(["--profile", "smoke", "--steps", "200", "--workers", "1"])
    out = capsys.readouterr().out
    smoke = Params(compose(["profile=smoke"], conf_dir=ROOT / "conf"))
    for step in ("fk", "collision test", "clearance (free samples)", "IK labelling (free samples)"):
        assert f"  {step} " in out
    for dof in dofs(smoke):  # every dataset reaches the profile's target of free samples
        assert f"  {dof}-DoF: {smoke.integer(f'generate.n_free.dof{dof}'):>7,} free of" in out
