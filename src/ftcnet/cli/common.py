"""Shared pieces of the command line: the outcome type, one-line argparse errors."""

from __future__ import annotations

import argparse
import difflib
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, NoReturn

__all__ = [
    "OneLineArgumentParser",
    "Outcome",
    "UsageError",
    "common_parent",
    "did_you_mean",
    "unknown_options_error",
]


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
    error : str | None
        One line for stderr (``ftcnet CMD: error: ...``) with a non-zero ``exit_code``:
        a run that failed at run time, not on its input (a bus that went away).
    """

    text: str
    data: dict[str, Any] = field(default_factory=dict)
    exit_code: int = 0
    error: str | None = None


class UsageError(Exception):
    """A command-line usage error (unknown option, missing argument).

    Parameters
    ----------
    message : str
        What is wrong, one line.
    prog : str | None, optional
        The program the error is printed for (``ftcnet run``); None (the default): the
        command's own.
    """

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
        """Raise argparse's error as a :class:`UsageError`, instead of printing and exiting.

        Parameters
        ----------
        message : str
            argparse's message.

        Raises
        ------
        UsageError
            Always: the message, with the closest choices for a mistyped one.
        """
        raise UsageError(message + _suggestion(self, message), prog=self.prog)


_INVALID_CHOICE = re.compile(r"invalid choice: '([^']*)'")


def _suggestion(parser: argparse.ArgumentParser, message: str) -> str:
    """``" (did you mean 'x'?)"`` for a mistyped subcommand or choice, else ``""``."""
    m = _INVALID_CHOICE.search(message)
    if m is None:
        return ""
    choices: list[str] = []
    for action in parser._actions:  # argparse keeps its actions only here
        if action.choices is not None:
            choices += [str(c) for c in action.choices]
    return did_you_mean(m.group(1), choices)


def did_you_mean(word: str, candidates: Iterable[str]) -> str:
    """``" (did you mean 'x'?)"`` with the closest candidates (difflib), or ``""``.

    Parameters
    ----------
    word : str
        The word given.
    candidates : Iterable[str]
        The words it may have meant.

    Returns
    -------
    str
        The suggestion, with its leading space, or ``""``.
    """
    close = difflib.get_close_matches(word, list(candidates), n=2, cutoff=0.6)
    if not close:
        return ""
    return " (did you mean " + " or ".join(repr(c) for c in close) + "?)"


def unknown_options_error(parser: argparse.ArgumentParser, extra: Sequence[str]) -> UsageError:
    """The error for arguments ``parser`` (a subcommand's) does not know, with the
    closest options it does know.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    extra : Sequence[str]
        The arguments it did not know.

    Returns
    -------
    UsageError
        The error, to raise.
    """
    options = [o for a in parser._actions for o in a.option_strings]
    words = [
        arg + (did_you_mean(arg.split("=", 1)[0], options) if arg.startswith("-") else "")
        for arg in extra
    ]
    text = "unrecognized arguments: " + " ".join(words)
    return UsageError(text, prog=parser.prog)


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
