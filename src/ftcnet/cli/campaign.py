"""``ftcnet campaign plan|run|report``: many seeded runs on dask.distributed, their statistics.

- ``ftcnet campaign plan SPEC`` validates every run of a spec and counts them per case.
- ``ftcnet campaign run SPEC --out DIR [--workers N | --scheduler ADDRESS] [--resume]``
  runs the plan on a LocalCluster of N worker processes (default: the cores) or on an
  existing cluster, storing one row per run in DIR (:mod:`ftcnet.campaign.store`);
  progress on stderr.
- ``ftcnet campaign report DIR [--out REPORT_DIR]`` computes the diagnosis statistics
  and writes the Markdown report, CSV tables and figures (default ``DIR/report``).

A bad spec or axis exits 2 with one line naming it, before anything runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ftcnet.cli.common import OneLineArgumentParser, Outcome

__all__ = ["register"]


def register(subparsers: Any, parent: argparse.ArgumentParser) -> None:
    """Add the ``campaign`` subcommand and its ``plan``, ``run`` and ``report``.

    Parameters
    ----------
    subparsers : Any
        The ``add_subparsers()`` object of the ``ftcnet`` parser.
    parent : argparse.ArgumentParser
        The parser of the options every subcommand takes (:func:`ftcnet.cli.common.common_parent`).
    """
    p = subparsers.add_parser(
        "campaign", parents=[parent], help="many seeded runs on Dask, and their statistics",
        description="Campaigns: plan, run (dask.distributed) and report.",
    )
    sub = p.add_subparsers(dest="campaign_command", metavar="ACTION",
                           parser_class=OneLineArgumentParser)
    p.set_defaults(func=lambda a: _missing(p))

    pl = sub.add_parser("plan", parents=[parent], help="validate a spec and count its runs")
    pl.add_argument("spec", help="campaign spec (TOML), or the name of a shipped one")
    pl.set_defaults(func=_plan)

    r = sub.add_parser("run", parents=[parent], help="run a campaign on a Dask cluster")
    r.add_argument("spec", help="campaign spec (TOML), or the name of a shipped one")
    r.add_argument("--out", metavar="DIR", required=True, help="the campaign folder")
    where = r.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N",
                       help="worker processes of the local cluster (default: the cores)")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="an existing cluster's scheduler, e.g. tcp://10.0.0.5:8786")
    r.add_argument("--resume", action="store_true",
                   help="skip the runs already stored in DIR")
    r.add_argument("--batch", type=int, default=16, metavar="N",
                   help="rows per batch file (default 16)")
    r.add_argument("--flush", type=float, default=5.0, metavar="S",
                   help="a batch is also written S s after its first row finished "
                        "(default 5; 0 writes every row at once)")
    r.set_defaults(func=_run)

    rp = sub.add_parser("report", parents=[parent], help="statistics of a campaign folder")
    rp.add_argument("folder", metavar="DIR", help="the campaign folder")
    rp.add_argument("--out", metavar="REPORT_DIR", default=None,
                    help="the report folder (default DIR/report)")
    rp.set_defaults(func=_report)


def _missing(p: argparse.ArgumentParser) -> Outcome:
    from ftcnet.cli.common import UsageError

    raise UsageError("an action is required: plan, run or report", prog=p.prog)


def _plan(args: argparse.Namespace) -> Outcome:
    from ftcnet.campaign.spec import load_campaign, plan_summary

    spec = load_campaign(args.spec)
    runs, duplicates, twins = spec.plan_and_duplicates()
    per_case = plan_summary(runs)
    data = {"campaign": spec.name, "runs": len(runs), "cases": per_case,
            "base": str(spec.base), "duplicates_dropped": duplicates,
            "twins_already_planned": twins}
    lines = [f"{spec.name}: {len(runs)} runs, all valid (base {spec.base.name}); "
             f"{duplicates} duplicate run{'' if duplicates == 1 else 's'} dropped"
             + (f", {twins} fault-free twin{'' if twins == 1 else 's'} already in the plan"
                if spec.baselines else "")]
    lines += [f"  {c}: {n}" for c, n in per_case.items()]
    return Outcome(text="\n".join(lines), data=data)


def _run(args: argparse.Namespace) -> Outcome:
    from ftcnet.campaign.runner import check_address, run_campaign
    from ftcnet.campaign.spec import load_campaign

    spec = load_campaign(args.spec)
    if args.scheduler is not None:
        check_address(args.scheduler)  # before the plan and the folder
    runs = spec.plan()  # every run validated before anything starts
    out = run_campaign(
        spec, args.out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
        batch_size=args.batch, flush_s=args.flush, plan=runs,
    )
    data = {"campaign": spec.name, "out": str(args.out), **out.to_dict()}
    text = (
        f"{spec.name}: {out.planned} runs planned, {out.skipped} already stored, "
        f"{out.ran} run now ({out.failed} failed) on {out.workers} workers in "
        f"{out.wall_s:.1f} s"
    )
    if out.wall_s > 0:
        text += (f" ({out.ran / out.wall_s:.2f} runs/s, "
                 f"{out.simulated_s / out.wall_s:.0f} simulated s per s)")
    text += f"\n  results in {args.out}; report: ftcnet campaign report {args.out}"
    return Outcome(text=text, data=data)


def _report(args: argparse.Namespace) -> Outcome:
    from ftcnet.campaign.report import build_report, markdown_table, write_report

    rep = build_report(args.folder)
    out = Path(args.out) if args.out is not None else Path(args.folder) / "report"
    files = write_report(rep, out)
    data = {**rep.summary(), "out": str(out), "files": files}
    text = "\n".join([
        f"{rep.name}: {data['runs']} runs ({data['failed']} failed), {data['faults']} faults",
        markdown_table(rep.diagnosis).rstrip(),
        markdown_table(rep.false_alarms).rstrip(),
        f"  report written to {out / 'report.md'}",
    ])
    return Outcome(text=text, data=data)
