"""``ftcnet node SCENARIO --id N --bus SPEC [--driver NAME] [--speed X] [--work DIR]``.

Runs one smart actuator of the scenario on a python-can bus, its cycle triggered by the
coordinator's SYNC (:func:`ftcnet.hil.node_runner.run_node`): how a rig is spread over
machines or given real hardware through a driver plugin (group ``ftcnet.drivers``).
It prints ``node N ready`` once it listens, and its end (cycles, SYNC lost) when the
scenario's last cycle ran, or after its watchdog held the length. A failing bus exits 1
with one line naming the bus; SIGTERM / Ctrl-C end it cleanly.
"""

from __future__ import annotations

import argparse
from typing import Any

from ftcnet.cli.common import Outcome
from ftcnet.cli.validate import add_set_option

__all__ = ["add_rig_options", "part_setup", "register"]


def part_setup(args: argparse.Namespace) -> tuple[Any, float, Any]:
    """The bus spec, speed and scenario of one rig part's command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``bus``, ``speed``, ``scenario``, ``overrides``).

    Returns
    -------
    tuple
        ``(BusSpec, speed, Scenario)``.

    Raises
    ------
    InputError
        A ``remote`` bus without the server's URL, a bad speed, a bad scenario, or a
        ``FTCNET_SECOC_FRESHNESS_DIR`` that is not a folder.
    """
    from ftcnet.errors import InputError
    from ftcnet.hil.busspec import parse_bus
    from ftcnet.hil.process import check_speed
    from ftcnet.hil.secoc_io import check_freshness_dir
    from ftcnet.sim.scenario import load_scenario

    spec = parse_bus(args.bus)
    if spec.channel is None:
        raise InputError("--bus remote needs the server's URL here: remote:ws://HOST:PORT/")
    speed = check_speed(args.speed)
    scenario = load_scenario(args.scenario, args.overrides)
    check_freshness_dir(scenario)  # before any work: a bad folder is exit 2 at once
    return spec, speed, scenario


def add_rig_options(p: argparse.ArgumentParser, *, bus_required: bool) -> None:
    """The options every rig command takes: scenario, --set, --bus, --speed, --work,
    --rt-priority.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    bus_required : bool
        Whether ``--bus`` must be given (else it defaults to ``remote``).
    """
    p.add_argument("scenario", help="scenario file, or the name of a shipped scenario")
    add_set_option(p)
    p.add_argument(
        "--bus", required=bus_required, default="remote", metavar="SPEC",
        help="remote[:ws://HOST:PORT/], virtual[:CHANNEL], socketcan:CHANNEL or "
        "INTERFACE:CHANNEL",
    )
    p.add_argument("--speed", type=float, default=1.0, metavar="X",
                   help="1 real time, 4 four times faster, 0 as fast as the parts allow")
    p.add_argument("--work", metavar="DIR", default=None,
                   help="write this part's trace and end record here")
    p.add_argument("--rt-priority", type=int, default=None, metavar="N",
                   help="run under the SCHED_FIFO real-time policy at this priority (1..99; "
                   "needs root or CAP_SYS_NICE); default: the ordinary scheduler")


def register(subparsers: Any, parent: argparse.ArgumentParser) -> None:
    """Add the ``node`` subcommand.

    Parameters
    ----------
    subparsers : Any
        The ``add_subparsers()`` object of the ``ftcnet`` parser.
    parent : argparse.ArgumentParser
        The parser of the options every subcommand takes (:func:`ftcnet.cli.common.common_parent`).
    """
    p = subparsers.add_parser(
        "node", parents=[parent], help="run one smart actuator on a CAN bus",
        description="Run one smart actuator node of a scenario on a python-can bus.",
    )
    add_rig_options(p, bus_required=True)
    p.add_argument("--id", dest="node_id", type=int, required=True, metavar="N",
                   help="the node number (1..3)")
    p.add_argument("--driver", default="simulated", metavar="NAME",
                   help="driver plugin (entry-point group ftcnet.drivers); default simulated")
    p.add_argument("--driver-option", dest="driver_options", action="append", default=[],
                   metavar="KEY=VALUE", help="an option for the driver plugin; repeatable")
    p.add_argument("--sync-timeout", type=float, default=2.0, metavar="S",
                   help="at --speed 0: wall seconds without SYNC before the safe hold")
    p.add_argument("--watchdog", type=int, default=3, metavar="N",
                   help="periods without SYNC before the node holds its length (default 3)")
    p.add_argument("--hold", type=float, default=1.0, metavar="S",
                   help="wall seconds the node holds its length after SYNC stopped")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> Outcome:
    from ftcnet.errors import BusError
    from ftcnet.hil.node_runner import run_node
    from ftcnet.hil.parts import build_node
    from ftcnet.hil.process import key_values, part_signals, say, set_realtime

    set_realtime(args.rt_priority)  # first: every thread started later inherits it
    spec, speed, scenario = part_setup(args)
    options = key_values(args.driver_options, "--driver-option")
    parts = build_node(scenario, args.node_id, args.driver, options)  # bad input: exit 2
    stop = part_signals()
    quiet = getattr(args, "json", False)
    try:
        res = run_node(
            scenario, args.node_id, spec, driver=args.driver, driver_options=options,
            speed=speed, work=args.work, sync_timeout_s=args.sync_timeout,
            watchdog_cycles=args.watchdog,
            hold_s=args.hold, stop=stop, parts=parts,
            ready=lambda: say(f"node {args.node_id} ready on {spec.describe()}", quiet),
        )
    except BusError as exc:
        return Outcome(text="", data={"error": str(exc)}, exit_code=1, error=str(exc))
    text = (f"node {args.node_id}: {res['cycles']} cycles, ended {res['ended']}, "
            f"{res['sync_lost']} SYNC lost")
    return Outcome(text=text, data=dict(res))
