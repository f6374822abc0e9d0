"""The projected wall time of ``dvc repro`` from measured stage runs, before the run is started and while
it runs.

    python -m carmkin.bench.projection --store sqlite:///build/p58/mlflow.db --store sqlite:///build/p9/mlflow.db
    python -m carmkin.bench.projection --report reports/report.md --running sqlite:///mlflow.db

Every stage of this project's ``dvc.yaml`` with its params (``foreach`` stages once per DoF of the key they
iterate) is priced by the latest FINISHED top-level MLflow run of that stage and DoF in any of the stores
(e.g. sandboxes of the profile, ``carmkin sandbox build/p9 'dofs=[9]'``, run at the commit to be run), and
each stage process's start-up (outside its run: dvc, imports, opening the store) by the median gap between
one stage run's end and the next one's start in those stores. Prints the cost table, the stages no store
has measured (priced at zero: the projection is then a lower bound; ``--assume compare=0.1`` prices a stage
that logs no MLflow run by hand, shown as assumed) and the total against ``--budget``; exits 0 only when
every stage is priced and the total is within it. ``make setup`` is not included.

``--report`` prices the stages no store measured by a committed report.md's "Stage times" table (the last
clean run's stage runs, on the machine that ran it). ``--running`` is the store of a run in progress (the
project's ``mlflow.db``): its finished stages against their prices give this machine's pace, and the run's
projected end is its elapsed wall time plus the unfinished stages' prices (start-ups included) at that pace;
the exit status is then that end's verdict. A machine slower than the one that priced the stages shows in
the first minutes (generate, split, train@5), not at the end.
"""

from __future__ import annotations

import argparse
import re
import statistics
import sys
from pathlib import Path

import yaml

#: Longest gap between two stage runs counted as one process start-up (longer: another session).
MAX_GAP_S = 120.0
#: A stage process's start-up where no store measured one (priced from a report): the committed run's
#: (03ce430, 150 min 34 s wall, 137.7 min of stage runs with compare and report assumed at 0.1 and 0.3:
#: 13.8 s for each of its 56 stages). The sandboxes' median gap, 8.7 s, is too low for a run of the project
#: itself: a sandbox starts without the committed dvc.lock, which DVC re-reads and rewrites after every stage
#: (16,700 lines).
START_UP_S = 13.8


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


def report_stage_times(report: Path) -> dict[tuple[str, str], float]:
    """(stage, DoF or "") -> seconds of the "Stage times" table of a report.md written by the report stage."""
    if not report.is_file():
        raise SystemExit(f"error: --report {report} not found")
    times, inside = {}, False
    for line in report.read_text(encoding="utf-8").splitlines():
        if line.startswith("## "):
            inside = line.startswith("## Stage times")
            continue
        row = re.fullmatch(r"\| ([a-z_]+) \| (\d+|-) \| ([0-9.]+) \|", line.strip()) if inside else None
        if row:
            times[row[1], "" if row[2] == "-" else row[2]] = float(row[3])
    if not times:
        raise SystemExit(f"error: --report {report} has no 'Stage times' table (written by the report stage)")
    return times


def run_once(planned: list[tuple[str, str]]) -> set[str]:
    """The planned stages that run once (no ``foreach``): a DoF they tag is not part of their key."""
    return {stage for stage, dof in planned if not dof}


def stage_key(stage: str, dof: str, once: set[str]) -> tuple[str, str]:
    """The (stage, DoF) key of a measured stage: DoF "" for a stage of ``once``."""
    return (stage, "" if stage in once else dof)


def latest_runs(uris: list[str], experiment: str, once: set[str]) -> tuple[dict, float]:
    """(stage, DoF or "") -> (start s, seconds, commit, store) of the latest FINISHED run over the stores,
    and the median of the stores' start-ups (0 without stores). ``once``: stages run once (a DoF tag on
    them is ignored)."""
    latest: dict[tuple[str, str], tuple[float, float, str, str]] = {}
    gaps = []
    for uri in uris:
        runs = measured_runs(uri, experiment)
        gaps.append(start_up_s(runs))
        for stage, dof, start, end, commit in runs:
            key = stage_key(stage, dof, once)
            if key not in latest or start > latest[key][0]:
                latest[key] = (start, end - start, commit, uri)
    return latest, statistics.median(gaps) if gaps else 0.0


def pace_verdict(planned, prices: dict, uri: str, experiment: str, budget: float) -> bool:
    """Print the running store's pace against ``prices`` ((stage, DoF) -> seconds) and the run's projected
    end (the unfinished stages' prices at that pace, each with the running store's own start-up); True
    when that end is within ``budget`` minutes."""
    running, gap = latest_runs([uri], experiment, run_once(planned))
    done = [key for key in planned if key in running and key in prices]
    if not done:
        print(f"running store {uri}: no finished stage with a price yet; rerun after the first stages")
        return False
    measured = sum(running[key][1] for key in done)
    pace = measured / sum(prices[key] for key in done)
    first = min(start for start, *_ in running.values())
    elapsed = max(start + seconds for start, seconds, *_ in running.values()) - first  # to the last end
    left = [key for key in planned if key not in running]
    remaining = sum(prices.get(key, 0.0) for key in left) * pace + len(left) * gap
    end = (elapsed + remaining) / 60
    print(
        f"running store {uri}: {len(done)} finished stages took {measured / 60:.1f} min against"
        f" {measured / pace / 60:.1f} priced: this machine's pace is {pace:.2f}x"
    )
    unpriced = [f"{s}@{d}" if d else s for s, d in left if (s, d) not in prices]
    if unpriced:
        print(f"not priced, counted as 0 (the end is a lower bound): {', '.join(unpriced)}")
    within = end <= budget and not unpriced
    verdict = "within" if within else "not shown within" if end <= budget else "OVER"
    print(
        f"at that pace the run ends after about {end:.1f} min ({elapsed / 60:.1f} to the last finished stage"
        f" + {len(left)} stages {remaining / 60:.1f}): {verdict} the {budget:g}-minute budget"
    )
    return within


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--store", action="append", default=[], help="an MLflow tracking URI (repeatable)")
    parser.add_argument(
        "--report", type=Path, help="a report.md whose 'Stage times' price the stages no store measured"
    )
    parser.add_argument("--running", metavar="URI", help="the store of a run in progress: its pace and end")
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
    if not (args.store or args.report or assumed):
        raise SystemExit("error: nothing prices the stages: give --store, --report or --assume")
    experiment = params["tracking"]["experiment"]
    once = run_once(planned)
    latest, gap = latest_runs(args.store, experiment, once)
    reported = report_stage_times(args.report) if args.report else {}
    reported = {stage_key(stage, dof, once): s for (stage, dof), s in reported.items()}
    gap = gap if args.store else START_UP_S
    print(f"{'stage':<16} {'minutes':>8}  {'commit':<8} store")
    prices, missing = {}, []
    for key, name in zip(planned, names):
        if key in latest:
            _, prices[key], commit, uri = latest[key]
            print(f"{name:<16} {prices[key] / 60:8.1f}  {commit:<8} {uri}")
        elif name in assumed:
            prices[key] = 60 * assumed[name]
            print(f"{name:<16} {assumed[name]:8.1f}  assumed (--assume)")
        elif key in reported:
            prices[key] = reported[key]
            print(f"{name:<16} {prices[key] / 60:8.1f}  {'report':<8} {args.report}")
        else:
            missing.append(name)
    total_s = sum(prices.values())
    projected = (total_s + len(planned) * gap) / 60
    print(f"stage runs {total_s / 60:.1f} min + {len(planned)} start-ups x {gap:.1f} s = {projected:.1f} min")
    fits = projected <= args.budget and not missing
    if missing:
        print(f"not measured, priced at 0 (the total is a lower bound): {', '.join(missing)}")
    verdict = "within" if fits else "not shown within" if projected <= args.budget else "OVER"
    budget = f"the {args.budget:g}-minute budget (make setup not included)"
    print(f"projected {projected:.1f} min: {verdict} {budget}")
    if args.running:
        fits = pace_verdict(planned, prices, args.running, experiment, args.budget)
    sys.exit(0 if fits else 1)


if __name__ == "__main__":
    main()
