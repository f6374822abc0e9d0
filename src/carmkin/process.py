"""How a carmkin process ends: a user's error is one line and exit code 2, SIGTERM 143, Ctrl-C 130."""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable

from carmkin.errors import CarmkinError, Terminated, interruption

EXIT_USAGE = 2


def _not_an_interruption(record: logging.LogRecord) -> bool:
    """Drop Optuna's "trial failed" traceback when the failure is Ctrl-C / SIGTERM: run_guarded reports it
    once."""
    return not (record.exc_info and isinstance(record.exc_info[1], KeyboardInterrupt))


logging.getLogger("optuna.study._optimize").addFilter(_not_an_interruption)


def run_guarded(action: Callable[[], object]) -> None:
    """Run ``action``; a CarmkinError becomes one line on stderr and exit code 2, SIGTERM exit 143, Ctrl-C
    130."""
    try:
        action()
    except CarmkinError as exc:
        print(f"carmkin: error: {exc}", file=sys.stderr)
        raise SystemExit(EXIT_USAGE) from None
    except BaseException as exc:
        stop = interruption(exc)
        if stop is None:
            raise
        print(
            f"carmkin: stopped ({stop or 'interrupted'}); no partial output was kept, its MLflow run "
            f"is KILLED; "
            "rerun to resume",
            file=sys.stderr,
        )
        raise SystemExit(143 if isinstance(stop, Terminated) else 130) from None
