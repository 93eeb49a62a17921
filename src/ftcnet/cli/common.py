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
    text:
        The human summary printed without ``--json``.
    data:
        The JSON object printed with ``--json``.
    exit_code:
        0 unless the command found a failed check it must report (e.g. a deadline miss).
    """

    text: str
    data: dict[str, Any] = field(default_factory=dict)
    exit_code: int = 0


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
    """The options every subcommand accepts: ``--json``, ``--debug`` and ``--quiet``."""
    parent = argparse.ArgumentParser(add_help=False)
    parent.add_argument(
        "--json", action="store_true", default=argparse.SUPPRESS,
        help="print one JSON object on stdout instead of the human summary",
    )
    parent.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS,
        help="print the traceback of an internal error",
    )
    parent.add_argument(
        "-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
        help="print the summary alone: no progress on stderr, no event list",
    )
    return parent
