"""The ``ftcnet`` command: one console script, one subcommand per job.

Every subcommand prints a human summary, or with ``--json`` one JSON object on stdout.
Exit codes (docs/design.md §11): 0 success; 2 bad input or usage, with one line on stderr
naming what and why and no traceback; 1 an internal error (traceback with ``--debug``).
``python -m ftcnet`` is the same command (``ftcnet/__main__.py``).

Subcommands live in their own modules of this package. Each module defines
``register(subparsers, parent)`` which adds its parser and sets ``func`` to a callable
taking the parsed arguments and returning a :class:`ftcnet.cli.common.Outcome`.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import traceback
from collections.abc import Collection, Sequence

from ftcnet import __version__
from ftcnet.cli.common import (
    OneLineArgumentParser,
    Outcome,
    UsageError,
    common_parent,
    unknown_options_error,
)
from ftcnet.errors import InputError

__all__ = ["main"]

#: Modules of this package that provide subcommands, in the order ``--help`` lists them.
SUBCOMMANDS: tuple[str, ...] = (
    "tune",
    "validate",
    "run",
    "reproduce",
    "bound",
    "bus",
    "keys",
    "log",
    "campaign",
    "hil",
    "node",
    "coordinator",
)


def build_parser(commands: Collection[str] | None = None) -> OneLineArgumentParser:
    """Build the argument parser.

    Parameters
    ----------
    commands : collection of str or None
        The subcommands whose full parser is built (their ``register``); the others get
        a parser with their one-line help only (their module's ``HELP``), so that a
        command imports only what it uses. None builds every subcommand in full.

    Returns
    -------
    OneLineArgumentParser
    """
    parent = common_parent()
    parser = OneLineArgumentParser(
        prog="ftcnet",
        description="Fault-tolerant control of networked smart actuators.",
        parents=[parent],
    )
    parser.add_argument("--version", action="version", version=f"ftcnet {__version__}")
    sub = parser.add_subparsers(
        dest="command", metavar="COMMAND", parser_class=OneLineArgumentParser
    )
    for name in SUBCOMMANDS:
        module = importlib.import_module(f"ftcnet.cli.{name}")
        if commands is None or name in commands or not hasattr(module, "HELP"):
            module.register(sub, parent)
        else:
            sub.add_parser(name, help=module.HELP)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code.

    Parameters
    ----------
    argv : Sequence[str] | None, optional
        The arguments after the program name; None (the default) is ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit code: the subcommand's (0 done), 2 for bad input or no subcommand
        (one line on stderr), 130 interrupted, 1 an internal error or a broken pipe.
    """
    args_list = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args_list
    prog = "ftcnet"
    try:
        # the full parser of the subcommand named (of every word that names one)
        parser = build_parser({a for a in args_list if a in SUBCOMMANDS})
        args, extra = parser.parse_known_args(args_list)
        if extra:  # named by the subcommand that refused them, with the closest options
            raise unknown_options_error(_subparser(parser, args), extra)
        if args.command is None:
            parser.print_help(sys.stderr)
            return 2
        prog = f"ftcnet {args.command}"
        outcome: Outcome = args.func(args)
        if outcome.error:
            sys.stderr.write(f"{prog}: error: {_one_line(outcome.error)}\n")
        if getattr(args, "json", False):
            sys.stdout.write(json.dumps(outcome.data, indent=None, allow_nan=False) + "\n")
        else:
            sys.stdout.write(outcome.text.rstrip("\n") + "\n")
        sys.stdout.flush()
        return outcome.exit_code
    except UsageError as exc:
        sys.stderr.write(f"{exc.prog or prog}: error: {_one_line(exc)}\n")
        return 2
    except InputError as exc:
        if debug:
            traceback.print_exc()
        sys.stderr.write(f"{prog}: error: {_one_line(exc)}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"{prog}: interrupted\n")
        return 130
    except BrokenPipeError:
        return 1
    except Exception as exc:
        if debug:
            traceback.print_exc()
        else:
            sys.stderr.write(
                f"{prog}: internal error: {type(exc).__name__}: {_one_line(exc)} "
                "(rerun with --debug for the traceback)\n"
            )
        return 1


def _subparser(parser: OneLineArgumentParser, args: object) -> argparse.ArgumentParser:
    """The deepest subcommand's parser of the parsed ``args`` (``ftcnet bus analyze``)."""
    current: argparse.ArgumentParser = parser
    while True:
        sub = next((a for a in current._actions  # argparse keeps its actions only here
                    if isinstance(a, argparse._SubParsersAction)), None)
        name = None if sub is None else getattr(args, sub.dest or "", None)
        if sub is None or name is None or name not in sub.choices:
            return current
        current = sub.choices[name]


def _one_line(exc: BaseException | str) -> str:
    return " ".join(str(exc).split())
