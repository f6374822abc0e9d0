"""What every DVC stage's entry point does: parse ``--dof``/``--params``, read the composed params once,
build the stage's typed settings, run it guarded (a user's error is one line and exit 2)."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence

from carmkin.choices import check_dof, dof_help
from carmkin.config import load_params
from carmkin.errors import ConfigError
from carmkin.process import run_guarded
from carmkin.settings import Params, dofs


def selected_dof(raw: dict, dof: object) -> int:
    """``dof`` as an int, refused unless it names a configuration listed in ``dofs``."""
    dof = check_dof(dof)
    listed = dofs(Params(raw))  # a guard, not a setting: DVC's foreach expands the stages from this list
    if dof not in listed:
        raise ConfigError("dofs", listed, f"a list that includes the requested DoF {dof}")
    return dof


def stage_main(
    doc: str,
    configure: Callable[..., object],
    run: Callable[..., object],
    per_dof: bool = True,
    argv: Sequence[str] | None = None,
) -> None:
    """Entry point of a DVC stage: ``[--dof N] [--params params.yaml]``; ``run(configure(params[, dof])[,
    dof])``."""
    parser = argparse.ArgumentParser(description=doc)
    if per_dof:
        parser.add_argument("--dof", required=True, help=dof_help())
    parser.add_argument("--params", default="params.yaml", help="composed params file (default: params.yaml)")
    args = parser.parse_args(argv)

    def action() -> None:
        raw = load_params(args.params)
        if per_dof:
            dof = selected_dof(raw, args.dof)
            run(configure(Params(raw), dof), dof)
        else:
            run(configure(Params(raw)))

    run_guarded(action)
