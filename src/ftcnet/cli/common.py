"""Shared pieces of the command line: the outcome type, one-line argparse errors."""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from typing import Any, NoReturn

__all__ = ["OneLineArgumentParser", "Outcome", "UsageError", "common_parent"]


@dataclass(frozen=True)
class Outcome:
    """What a subcommand produced.

    Attributes
    ----------
    text : str
        The human summary printed without ``--json``.
    data : dict[str, Any]
        The JSON object printed with ``--json``.
    exit_code : int
        0 unless the command found a failed check it must report (e.g. a deadline miss).
    error:
        One line for stderr (``ftcnet CMD: error: ...``) with a non-zero ``exit_code``:
        a run that failed at run time, not on its input (a bus that went away).
    """

    text: str
    data: dict[str, Any] = field(default_factory=dict)
    exit_code: int = 0
    error: str | None = None


class UsageError(Exception):
    """A command-line usage error (unknown option, missing argument)."""

    def __init__(self, message: str, prog: str | None = None) -> None:
        super().__init__(message)
        self.prog = prog


class OneLineArgumentParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line, raised instead of printed.

    argparse prints the usage and the error on two lines and exits; the ftcnet command
    reports every bad input as one line with exit code 2, so errors become
    :class:`UsageError`, which :func:`ftcnet.cli.main` prints.
    """

    def error(self, message: str) -> NoReturn:
        raise UsageError(message, prog=self.prog)


def common_parent() -> argparse.ArgumentParser:
    """The options every subcommand accepts: ``--json`` and ``--debug``."""
    parent = argparse.ArgumentParser(add_help=False)
    parent.add_argument(
        "--json", action="store_true", default=argparse.SUPPRESS,
        help="print one JSON object on stdout instead of the human summary",
    )
    parent.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS,
        help="print the traceback of an internal error",
    )
    return parent
