"""The ``carmkin`` command line: one module per verb, each declaring its ``DESCRIPTION``, its
``arguments(parser)`` and its ``run(args)`` (the exit status). :data:`VERBS` is the table; a verb's module is
imported only when that verb runs. Errors in the user's input exit with code 2 and one message."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from carmkin.process import run_guarded

#: Each verb: its module and its one-line help (``carmkin --help`` lists them without importing any).
VERBS: dict[str, tuple[str, str]] = {
    "fk": ("carmkin.cli.fk", "forward kinematics + collision check of joint rows in a CSV file"),
    "ik": (
        "carmkin.cli.ik",
        "joints for the poses of a CSV file: analytic, ml, numeric or hybrid inverse kinematics",
    ),
    "show": (
        "carmkin.cli.show",
        "a 3D scene of the robot at the configurations of a joint file (HTML, optionally PNG)",
    ),
    "plan": (
        "carmkin.cli.plan",
        "collision-free, time-parametrised motion through the waypoints of a CSV file",
    ),
    "xray": (
        "carmkin.cli.xray",
        "the digitally reconstructed radiograph (DRR) each configuration of a file takes of the patient",
    ),
    "tune": ("carmkin.cli.tune", "an Optuna worker: run trials of one study in a shared storage"),
    "params": ("carmkin.cli.params", "compose conf/ into params.yaml (the file every stage reads)"),
    "sandbox": ("carmkin.cli.sandbox", "copy the project to a folder and compose its params there"),
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser of every verb, or with the arguments of verb ``only`` alone (the others listed by name)."""
    parser = argparse.ArgumentParser(
        prog="carmkin",
        description="Kinematics of a C-arm fluoroscope on an operating table: models, data and checks.",
        epilog="Bad input exits with code 2 and a message naming the file, row, column and allowed range.",
    )
    verbs = parser.add_subparsers(dest="verb", required=True, metavar="VERB")
    for name, (module_name, summary) in VERBS.items():
        verb = verbs.add_parser(name, help=summary)
        if only is None or name == only:
            module = importlib.import_module(module_name)
            verb.description = module.DESCRIPTION
            module.arguments(verb)
            verb.set_defaults(run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(argv[0] if argv and argv[0] in VERBS else "").parse_args(argv)
    status = 0

    def action() -> None:
        nonlocal status
        if hasattr(args, "dof") and hasattr(args, "params"):  # --dof names a configuration of those params
            from carmkin.config import user_params

            user_params(args.params)
        status = args.run(args)

    run_guarded(action)
    return status


if __name__ == "__main__":
    sys.exit(main())
