"""``ftcnet coordinator SCENARIO --bus SPEC [--speed X] [--work DIR]``.

Runs the control coordinator with its reference generator on a python-can bus
(:func:`ftcnet.hil.coordinator_runner.run_coordinator`): the rig's time trigger, SYNC
on absolute deadlines of the monotonic clock. It prints ``coordinator ready`` once it
is on the bus, then runs the scenario's cycles and prints its events and the timing
record. A failing bus exits 1 with one line naming the bus.
"""

from __future__ import annotations

import argparse
from typing import Any

from ftcnet.cli.common import Outcome
from ftcnet.cli.node import add_rig_options, part_setup

__all__ = ["register"]


def register(subparsers: Any, parent: argparse.ArgumentParser) -> None:
    """Add the ``coordinator`` subcommand.

    Parameters
    ----------
    subparsers : Any
        The ``add_subparsers()`` object of the ``ftcnet`` parser.
    parent : argparse.ArgumentParser
        The parser of the options every subcommand takes (:func:`ftcnet.cli.common.common_parent`).
    """
    p = subparsers.add_parser(
        "coordinator", parents=[parent], help="run the control coordinator on a CAN bus",
        description="Run the coordinator of a scenario on a python-can bus (SYNC master).",
    )
    add_rig_options(p, bus_required=True)
    p.add_argument("--status-wait", type=float, default=1.0, metavar="S",
                   help="at --speed 0: the longest wait for the nodes' STATUS, wall s")
    p.add_argument("--lost-after", type=int, default=3, metavar="N",
                   help="releases without a node's STATUS before it is lost (default 3)")
    p.add_argument("--go-on-stdin", action="store_true",
                   help="after the ready line, wait for a line on stdin before the first "
                   "SYNC (how ftcnet hil starts the cycles once every part is up)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> Outcome:
    from ftcnet.errors import BusError
    from ftcnet.hil.coordinator_runner import run_coordinator
    from ftcnet.hil.process import part_signals, say, set_realtime
    from ftcnet.hil.timing import TimingRecord

    set_realtime(args.rt_priority)  # first: every thread started later inherits it
    spec, speed, scenario = part_setup(args)
    stop = part_signals()
    quiet = getattr(args, "json", False)
    try:
        res = run_coordinator(
            scenario, spec, speed=speed, work=args.work, status_wait_s=args.status_wait,
            lost_after=args.lost_after,
            stop=stop, ready=lambda: say(f"coordinator ready on {spec.describe()}", quiet),
            go=_stdin_go if args.go_on_stdin else None,
        )
    except BusError as exc:
        return Outcome(text="", data={"error": str(exc)}, exit_code=1, error=str(exc))
    lines = [f"coordinator: {res['cycles']} cycles, ended {res['ended']}"]
    for e in res["events"]:
        who = f" node {e['node']}" if e.get("node") else ""
        lines.append(f"  {e['t_s']:8.2f} s  {e['kind']}{who}")
    data = {k: v for k, v in res.items()}
    if args.work is not None:
        from pathlib import Path

        rec = TimingRecord.load(Path(args.work) / "timing.npz")
        data["timing"] = rec.summary(period_s=scenario.period_s, bitrate=scenario.bus.bitrate)
    return Outcome(text="\n".join(lines), data=data)


def _stdin_go() -> bool:
    """Wait for the start line on stdin; False at its end (the rig gone)."""
    import sys

    return bool(sys.stdin.readline())
