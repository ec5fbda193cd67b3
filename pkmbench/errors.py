"""Exceptions that pkmbench raises for bad user input and exhausted budgets."""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = ["PkmbenchError", "ConfigError", "UnknownNameError", "BudgetExhausted", "ContractError", "StoreError"]


class PkmbenchError(Exception):
    """Base class of every error pkmbench reports to a user as one clear line.

    ``exit_status`` is the command line's exit status for it: 2, bad input (before anything
    is written), unless a subclass says otherwise.
    """

    exit_status = 2


class ConfigError(PkmbenchError, ValueError):
    """A user-supplied value (parameter, option, design, path) is not acceptable."""


class UnknownNameError(PkmbenchError, KeyError):
    """A plugin name that no registry knows."""

    def __init__(self, kind: str, name: str, known: Iterable[str]) -> None:
        known = sorted(known)
        close = difflib.get_close_matches(name, known, n=3, cutoff=0.5)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        super().__init__(f"unknown {kind} {name!r}{hint} (known: {', '.join(known) or 'none'})")

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class BudgetExhausted(BaseException):
    """Raised by the runner's counted problem once the evaluation budget is used up.

    Solvers need not catch it: the runner does, and builds the result from what
    the counter saw. It derives from `BaseException` (as `KeyboardInterrupt` does), so
    that an ``except Exception`` in an adapter or a backend library cannot swallow the
    budget stop.
    """


class ContractError(PkmbenchError):
    """A plugin returned something that breaks its interface's contract.

    Raised at the boundary (`Problem.evaluate`, the runner's checks of a solver's
    return value); the runner turns it into the run's failed record.
    """


class StoreError(PkmbenchError):
    """Writing the results directory failed after start-up (full disk, read-only, I/O error)."""

    exit_status = 3
