"""``ftcnet reproduce [--out DIR] [--keep-runs] [--json]``: Table 2 and Figs. 9-11.

Runs the shipped paper scenarios (normal; fault types 1 and 2 with each strategy),
writes Table 2 (our J beside the paper's) as CSV and Markdown and the figures of
Figs. 9-11 as PNG, PDF and SVG into ``--out`` (default ``results/reproduce``) as one
folder with its manifest, and prints the table. ``--out`` is checked first: a file or
a folder of other files is exit 2 before any run.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ftcnet.cli.common import Outcome

#: The one-line help of the subcommand (``ftcnet --help``).
HELP = "reproduce the paper's Table 2 and Figs. 9-11"

__all__ = ["register"]


def register(subparsers: Any, parent: argparse.ArgumentParser) -> None:
    """Add the ``reproduce`` subcommand.

    Parameters
    ----------
    subparsers : Any
        The ``add_subparsers()`` object of the ``ftcnet`` parser.
    parent : argparse.ArgumentParser
        The parser of the options every subcommand takes (:func:`ftcnet.cli.common.common_parent`).
    """
    p = subparsers.add_parser(
        "reproduce", parents=[parent], help=HELP,
        description="Run the paper's experiment and write Table 2 and Figs. 9-11.",
    )
    p.add_argument(
        "--out", metavar="DIR", default="results/reproduce",
        help="folder for table2.csv, table2.md and the figures (default: %(default)s)",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument(
        "--keep-runs", action="store_true",
        help="also keep each scenario's results folder (traces, events, summary) under "
        "runs/ in --out, to re-plot without rerunning",
    )
    p.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
        help="override a field of every scenario of the set (TOML value); repeatable",
    )
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> Outcome:
    from ftcnet.analysis.reproduce import CASES, _check_out, reproduce
    from ftcnet.errors import InputError
    from ftcnet.progress import ProgressDisplay, progress_enabled
    from ftcnet.sim.scenario import load_scenario

    try:  # before any work: a bad --out is exit 2 at once
        _check_out(Path(args.out))
    except InputError as exc:
        raise InputError(f"--out {exc}") from None
    load_scenario("paper_normal", args.overrides)  # bad overrides fail before any run
    names = sorted({"paper_normal", *(s for _, s, _ in CASES)})
    with ProgressDisplay("reproduce", enabled=progress_enabled(args),
                         overall=True) as display:
        updates = {
            n: display.task(n, load_scenario(n, args.overrides).duration_s) for n in names
        }
        report = reproduce(
            args.out, figures=not args.no_figures, overrides=args.overrides,
            keep_runs=args.keep_runs,
            progress=(lambda name, done, _total: updates[name](done))
            if display.enabled else None,
        )
    notes = "".join(f"\nnote: {n}" for n in report.notes())
    return Outcome(text=report.markdown() + notes + f"\n\nwritten to {args.out}",
                   data=report.to_dict())
