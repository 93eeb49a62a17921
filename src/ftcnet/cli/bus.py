"""``ftcnet bus analyze``: worst-case response times and load of the CAN schedule.

Builds the time-triggered schedule (docs/design.md §5) for the given number of nodes and
periods and prints, per message, the worst-case transmission time C, period T,
deadline D and worst-case response time R by the revised CAN schedulability analysis
of Davis, Burns, Bril and Lukkien (2007), the bus load of the schedule, and whether
every deadline holds. A missed deadline is a result, not an error: it is reported
("every deadline holds: NO", ``"schedulable": false`` in the JSON) with exit code 0;
exit 1 stays reserved for internal errors and 2 for bad input (docs/design.md §11).

Example: ``ftcnet bus analyze`` (3 nodes, 10 ms, 500 kbit/s) reports a mean load of
18.1 % and a peak of 25.0 % with worst-case stuffing, all deadlines met.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from ftcnet.cli.common import OneLineArgumentParser, Outcome, UsageError

#: The one-line help of the subcommand (``ftcnet --help``).
HELP = "fieldbus tools (analyze)"

__all__ = ["register"]


def register(subparsers: Any, parent: argparse.ArgumentParser) -> None:
    """Add the ``bus`` command with its ``analyze`` subcommand.

    Parameters
    ----------
    subparsers : Any
        The ``add_subparsers()`` object of the ``ftcnet`` parser.
    parent : argparse.ArgumentParser
        The parser of the options every subcommand takes (:func:`ftcnet.cli.common.common_parent`).
    """
    p = subparsers.add_parser(
        "bus", parents=[parent], help=HELP,
        description="Fieldbus tools.",
    )
    p.set_defaults(func=_no_action)
    sub = p.add_subparsers(dest="bus_command", metavar="ACTION",
                           parser_class=OneLineArgumentParser)
    a = sub.add_parser(
        "analyze", parents=[parent], help="response times and load of the CAN schedule",
        description=(
            "Worst-case response time of every message of the time-triggered schedule "
            "(Davis et al. 2007) and the bus load. A missed deadline is reported "
            "(\"schedulable\": false with --json) and exits 0; bad input exits 2."
        ),
    )
    a.add_argument("--nodes", type=int, default=3,
                   help="number of smart actuators, 1 .. the DBC's nodes (default 3)")
    a.add_argument("--period-ms", type=float, default=10.0,
                   help="control period in ms (default 10)")
    a.add_argument("--cond-every", type=int, default=10,
                   help="cycles between COND frames (default 10)")
    a.add_argument("--heartbeat-every", type=int, default=10,
                   help="cycles between HEARTBEAT frames (default 10)")
    a.add_argument("--heartbeat-offset", type=int, default=None,
                   help="cycle offset of the heartbeats (default heartbeat-every // 2)")
    a.add_argument("--bitrate", type=float, default=500_000.0,
                   help="bitrate in bit/s, 10000 .. 1000000 (CAN 2.0; default 500000)")
    a.add_argument("--node-jitter-us", type=float, default=0.0,
                   help="release jitter of the nodes' frames after SYNC, in us (default 0)")
    a.add_argument("--deadline-ms", type=float, default=None,
                   help="deadline of every message in ms (default: one period)")
    a.add_argument("--secoc", action="store_true",
                   help="add the SecOC cryptographic PDU of every message (design.md §20)")
    a.set_defaults(func=_analyze)


def _no_action(args: argparse.Namespace) -> Outcome:
    raise UsageError("an action is required: analyze", prog="ftcnet bus")


def _us(x_s: float) -> float:
    return x_s * 1e6


def _analyze(args: argparse.Namespace) -> Outcome:
    from ftcnet.checks import (
        require_in_range,
        require_int_in_range,
        require_nonnegative,
        require_positive,
    )
    from ftcnet.fieldbus.codec import Codec
    from ftcnet.fieldbus.schedule import Schedule

    period_s = require_positive("--period-ms", args.period_ms, "ms") / 1000.0
    jitter_s = require_nonnegative("--node-jitter-us", args.node_jitter_us, "us") / 1e6
    deadline_s = (
        None if args.deadline_ms is None
        else require_positive("--deadline-ms", args.deadline_ms, "ms") / 1000.0
    )
    # the DBC has STATUS/CMD/COND/EMCY/HEARTBEAT messages for these nodes only
    n_nodes = require_int_in_range("--nodes", args.nodes, 1, len(Codec().nodes))
    sched = Schedule.default(
        n_nodes=n_nodes, period_s=period_s, cond_every=args.cond_every,
        heartbeat_every=args.heartbeat_every, heartbeat_offset=args.heartbeat_offset,
        secoc=args.secoc,
    )
    bitrate = require_in_range("--bitrate", args.bitrate, 10_000.0, 1_000_000.0, "bit/s")
    report = sched.analyze(bitrate, node_jitter_s=jitter_s, deadline_s=deadline_s)
    load = sched.load(bitrate)
    by_name = {m.name: m for m in sched.messages}
    peak_ok = load.peak_pct <= 100.0
    ok = report.schedulable and peak_ok
    hb = sched.message("HEARTBEAT", 1)
    lines = [
        f"CAN schedule: {sched.n_nodes} nodes, {args.period_ms:g} ms cycle, COND every "
        f"{args.cond_every}, HEARTBEAT every {args.heartbeat_every} (offset {hb.offset}), "
        f"{bitrate / 1000:g} kbit/s",
        f"bus load with worst-case stuffing: mean {load.mean_pct:.1f} %, peak "
        f"{load.peak_pct:.1f} % (cycle {load.peak_cycle} of {len(load.per_cycle_pct)}); "
        f"utilisation {100 * report.utilisation:.1f} %",
        "",
        f"{'message':<12} {'id':>5} {'dlc':>3} {'C/us':>7} {'T/ms':>7} {'D/ms':>7} "
        f"{'R/us':>8}  ok",
    ]
    rows = []
    for r in report.results:
        m = by_name[r.name]
        period = max(m.every, 1) * period_s
        resp = "inf" if math.isinf(r.response_s) else f"{_us(r.response_s):.0f}"
        kind = "sporadic" if m.every == 0 else "cyclic"
        lines.append(
            f"{r.name:<12} 0x{r.arbitration_id:03X} {m.dlc:>3} {_us(r.transmission_s):>7.0f} "
            f"{period * 1e3:>7g} {r.deadline_s * 1e3:>7g} {resp:>8}  "
            f"{'yes' if r.schedulable else 'NO'}"
        )
        rows.append({
            "name": r.name, "arbitration_id": r.arbitration_id, "dlc": m.dlc, "kind": kind,
            "transmission_us": _us(r.transmission_s), "period_ms": period * 1e3,
            "deadline_ms": r.deadline_s * 1e3, "blocking_us": _us(r.blocking_s),
            "busy_period_us": None if math.isinf(r.busy_period_s) else _us(r.busy_period_s),
            "instances": r.instances,
            "response_us": None if math.isinf(r.response_s) else _us(r.response_s),
            "schedulable": r.schedulable,
        })
    lines += ["", f"every deadline holds: {'yes' if ok else 'NO'}"]
    data = {
        "nodes": sched.n_nodes, "period_ms": args.period_ms, "bitrate_bps": bitrate,
        "cond_every": args.cond_every, "heartbeat_every": args.heartbeat_every,
        "heartbeat_offset": hb.offset,
        "load_pct_mean": load.mean_pct, "load_pct_peak": load.peak_pct,
        "peak_cycle": load.peak_cycle, "utilisation": report.utilisation,
        "messages": rows, "schedulable": ok,
    }
    return Outcome(text="\n".join(lines), data=data)
