"""``carmkin params``: compose conf/ into params.yaml (the file every stage reads), or check it."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import yaml

from carmkin.choices import DOF_CONFIGURATIONS
from carmkin.cli.csvfiles import check_output
from carmkin.config import compose, dump, validate
from carmkin.files import write_atomic
from carmkin.kinematics.redundancy import check_ik_rule
from carmkin.kinematics.robot import CarmTable
from carmkin.learning.families import check_family
from carmkin.learning.settings import families
from carmkin.settings import Params, ik_rule


def check_params(raw: object) -> None:
    """Every section's settings, each family's estimator built once from its declaration, and the redundancy
    rule against the robot's joints and limits."""
    validate(raw)
    params = Params(raw)  # a mapping: validate checked it
    for family in families(params).values():
        check_family(family)
    check_ik_rule(ik_rule(params), CarmTable(max(DOF_CONFIGURATIONS)))


def params_command(overrides: Sequence[str], output: Path, check: bool) -> int:
    """Write ``output`` composed from conf/ with ``overrides``, or (``check``) exit 1 if it differs."""
    if not check:
        check_output("--output", output)
    composed = compose(overrides)
    check_params(composed)
    if check:
        current = yaml.safe_load(output.read_text()) if output.is_file() else None
        if current != composed:
            print(
                f"{output} differs from conf/ composed with {list(overrides)}; run `carmkin params`",
                file=sys.stderr,
            )
            return 1
        print(f"{output} matches conf/")
        return 0
    write_atomic(output, lambda tmp: tmp.write_text(dump(composed)))
    print(f"wrote {output}")
    return 0


DESCRIPTION = (
    "Compose conf/config.yaml with Hydra (plus optional overrides such "
    "as profile=smoke) and write it to params.yaml, or --check it."
)


def arguments(verb: argparse.ArgumentParser) -> None:
    verb.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. profile=smoke generate.seed=7")
    verb.add_argument(
        "--output", type=Path, default=Path("params.yaml"), help="file to write (default params.yaml)"
    )
    verb.add_argument("--check", action="store_true", help="exit 1 if the file differs from the composition")


def run(args: argparse.Namespace) -> int:
    return params_command(args.overrides, args.output, args.check)
