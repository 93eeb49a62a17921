"""``ftcnet reproduce [--out DIR] [--json]``: the paper's Table 2 and Figs. 9-11.

Runs the shipped paper scenarios (normal; fault types 1 and 2 with each strategy),
writes Table 2 (our J beside the paper's) as CSV and Markdown and the figures of
Figs. 9-11 as PNG into ``--out`` (default ``results/reproduce``), and prints the table.
"""

from __future__ import annotations

import argparse
from typing import Any

from ftcnet.cli.common import Outcome

#: The one-line help of the subcommand (``ftcnet --help``).
HELP = "reproduce the paper's Table 2 and Figs. 9-11"

__all__ = ["register"]


def register(subparsers: Any, parent: argparse.ArgumentParser) -> None:
    """Add the ``reproduce`` subcommand."""
    p = subparsers.add_parser(
        "reproduce", parents=[parent], help=HELP,
        description="Run the paper's experiment and write Table 2 and Figs. 9-11.",
    )
    p.add_argument(
        "--out", metavar="DIR", default="results/reproduce",
        help="folder for table2.csv, table2.md and the figures (default: %(default)s)",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
        help="override a field of every scenario of the set (TOML value); repeatable",
    )
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> Outcome:
    from ftcnet.analysis.reproduce import reproduce
    from ftcnet.sim.scenario import load_scenario

    load_scenario("paper_normal", args.overrides)  # bad overrides fail before any run
    report = reproduce(args.out, figures=not args.no_figures, overrides=args.overrides)
    return Outcome(text=report.markdown() + f"\n\nwritten to {args.out}", data=report.to_dict())
