"""Exception types whose messages say what is wrong, where, and what is allowed."""

from __future__ import annotations

from collections.abc import Iterable


class CarmkinError(Exception):
    """Base class for every error carmkin reports to a user (exit code 2 on the CLI)."""


class ConfigError(CarmkinError):
    """A configuration key has a value that is not allowed."""

    def __init__(self, key: str, value: object, allowed: str):
        self.key, self.value, self.allowed = key, value, allowed
        super().__init__(f"config key '{key}' = {value!r} is not allowed: {allowed}")


class UnknownChoiceError(CarmkinError):
    """A name (DoF, joint code, column, ...) is not one of the valid choices."""

    def __init__(self, what: str, value: object, choices: Iterable[object]):
        self.what, self.value, self.choices = what, value, list(choices)
        listed = ", ".join(str(c) for c in self.choices)
        super().__init__(f"unknown {what} {value!r}; valid choices: {listed}")


class InputDataError(CarmkinError):
    """A data file has a missing column, a bad value or a broken schema."""

    def __init__(self, source: str, message: str, *, row: int | None = None, column: str | None = None):
        self.source, self.row, self.column = source, row, column
        where = source
        if row is not None:
            where += f", row {row}"
        if column is not None:
            where += f", column '{column}'"
        super().__init__(f"{where}: {message}")


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived during a stage: raised in the main thread so that open runs and files are closed.

    A KeyboardInterrupt, so that libraries that clean up after Ctrl-C (Optuna marks the running
    trial FAIL) do the same for SIGTERM.
    """


def interruption(exc: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl-C or SIGTERM behind ``exc``: itself, or one it was raised while handling.

    Cleanup code can fail while an interruption unwinds through it (Optuna raises
    UnboundLocalError when it arrives during its trial bookkeeping); the process is still stopping
    because of the interruption.
    """
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None
