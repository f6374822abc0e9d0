"""The projected wall time of ``dvc repro`` from measured stage runs, before the run is started.

    python -m carmkin.bench.projection --store sqlite:///build/p58/mlflow.db --store sqlite:///build/p9/mlflow.db

Every stage of this project's ``dvc.yaml`` with its params (``foreach`` stages once per DoF of the key they
iterate) is priced by the latest FINISHED top-level MLflow run of that stage and DoF in any of the stores
(e.g. sandboxes of the profile, ``carmkin sandbox build/p9 'dofs=[9]'``, run at the commit to be run), and
each stage process's start-up (outside its run: dvc, imports, opening the store) by the median gap between
one stage run's end and the next one's start in those stores. Prints the cost table, the stages no store
has measured (priced at zero: the projection is then a lower bound; ``--assume compare=0.1`` prices a stage
that logs no MLflow run by hand, shown as assumed) and the total against ``--budget``; exits 0 only when
every stage is priced and the total is within it. ``make setup`` is not included.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import yaml

#: Longest gap between two stage runs counted as one process start-up (longer: another session).
MAX_GAP_S = 120.0


def planned_stages(dvc_yaml: Path, params: dict) -> list[tuple[str, str]]:
    """(stage, DoF or "") of every stage ``dvc repro`` runs, in dvc.yaml's order."""
    planned = []
    for name, stage in yaml.safe_load(dvc_yaml.read_text())["stages"].items():
        if "foreach" not in stage:
            planned.append((name, ""))
            continue
        node: object = params
        for part in stage["foreach"].removeprefix("${").removesuffix("}").split("."):
            node = node[part]  # type: ignore[index]
        planned += [(name, str(dof)) for dof in node]  # type: ignore[union-attr]
    return planned


def measured_runs(uri: str, experiment: str) -> list[tuple[str, str, float, float, str]]:
    """(stage, DoF or "", start s, end s, commit) of the FINISHED top-level stage runs of one store."""
    import mlflow

    client = mlflow.MlflowClient(tracking_uri=uri)
    found = client.get_experiment_by_name(experiment)
    if found is None:
        raise SystemExit(f"error: store {uri} has no experiment {experiment!r} (tracking.experiment)")
    runs = client.search_runs(
        [found.experiment_id], "attributes.status = 'FINISHED'", max_results=50000, order_by=["start_time"]
    )
    return [
        (
            r.data.tags["stage"],
            r.data.tags.get("dof", ""),
            r.info.start_time / 1e3,
            r.info.end_time / 1e3,
            r.data.tags.get("git_commit", "?")[:7],
        )
        for r in runs
        if "mlflow.parentRunId" not in r.data.tags and "stage" in r.data.tags
    ]


def start_up_s(runs: list[tuple[str, str, float, float, str]]) -> float:
    """Median gap between consecutive stage runs of one store (0 if there is none)."""
    ordered = sorted(runs, key=lambda r: r[2])
    gaps = [b[2] - a[3] for a, b in zip(ordered, ordered[1:]) if 0 <= b[2] - a[3] <= MAX_GAP_S]
    return statistics.median(gaps) if gaps else 0.0


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--store", action="append", required=True, help="an MLflow tracking URI (repeatable)")
    parser.add_argument("--params", type=Path, default=Path("params.yaml"), help="the run's composed params")
    parser.add_argument("--dvc-yaml", type=Path, default=Path("dvc.yaml"))
    parser.add_argument("--budget", type=float, default=150.0, help="minutes (default 150)")
    parser.add_argument(
        "--assume",
        action="append",
        default=[],
        metavar="STAGE=MINUTES",
        help="price a stage that logs no MLflow run (compare) by hand; shown as assumed (repeatable)",
    )
    args = parser.parse_args(argv)
    assumed = {}
    for item in args.assume:
        name, _, minutes = item.partition("=")
        try:
            assumed[name] = float(minutes)
        except ValueError:
            raise SystemExit(f"error: --assume {item!r}: expected STAGE=MINUTES, e.g. compare=0.1") from None
    for path in (args.params, args.dvc_yaml):
        if not path.is_file():
            raise SystemExit(f"error: {path} not found (run from the project root, or pass its path)")
    params = yaml.safe_load(args.params.read_text())
    planned = planned_stages(args.dvc_yaml, params)
    names = [f"{stage}@{dof}" if dof else stage for stage, dof in planned]
    unknown = sorted(set(assumed) - set(names))
    if unknown:
        raise SystemExit(
            f"error: --assume names no stage of {args.dvc_yaml}: {', '.join(unknown)}"
            f" (stages: {', '.join(names)})"
        )
    latest: dict[tuple[str, str], tuple[float, float, str, str]] = {}
    gaps = []
    once = {stage for stage, dof in planned if not dof}  # a stage run once may still tag its DoF
    for uri in args.store:
        runs = measured_runs(uri, params["tracking"]["experiment"])
        gaps.append(start_up_s(runs))
        for stage, dof, start, end, commit in runs:
            key = (stage, "" if stage in once else dof)
            if key not in latest or start > latest[key][0]:
                latest[key] = (start, end - start, commit, uri)
    gap = statistics.median(gaps)
    print(f"{'stage':<16} {'minutes':>8}  {'commit':<8} store")
    total_s, missing = 0.0, []
    for (stage, dof), name in zip(planned, names):
        if (stage, dof) not in latest:
            if name in assumed:
                minutes = assumed[name]
                total_s += 60 * minutes
                print(f"{name:<16} {minutes:8.1f}  assumed (--assume)")
            else:
                missing.append(name)
            continue
        _, seconds, commit, uri = latest[stage, dof]
        total_s += seconds
        print(f"{name:<16} {seconds / 60:8.1f}  {commit:<8} {uri}")
    start_ups = len(planned) * gap
    projected = (total_s + start_ups) / 60
    print(f"stage runs {total_s / 60:.1f} min + {len(planned)} start-ups x {gap:.1f} s = {projected:.1f} min")
    fits = projected <= args.budget and not missing
    if missing:
        print(f"not measured, priced at 0 (the total is a lower bound): {', '.join(missing)}")
    verdict = "within" if fits else "not shown within" if projected <= args.budget else "OVER"
    budget = f"the {args.budget:g}-minute budget (make setup not included)"
    print(f"projected {projected:.1f} min: {verdict} {budget}")
    sys.exit(0 if fits else 1)


if __name__ == "__main__":
    main()
