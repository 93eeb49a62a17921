"""``ftcnet hil SCENARIO [--bus SPEC] [--speed X] [--out DIR] [--driver N=NAME] ...``.

Runs a scenario on the HIL rig (:func:`ftcnet.hil.rig.run_rig`): one OS process per
node and one for the coordinator, on a real python-can transport (``--bus remote``
starts a python-can-remote server on a free 127.0.0.1 port), paced by the
coordinator's SYNC (``--speed 1`` real time, ``4`` four times faster, ``0`` as fast as
the slowest part allows). It writes the results folder of ``ftcnet run`` (traces,
events, summary with metrics, the listener's CAN log) plus ``timing.parquet``, and
prints the run's metrics, events and timing figures. A run that did not complete (the
bus server or the coordinator gone) writes what it gathered, marked incomplete
(``hil.complete`` false), and exits 1.
"""

from __future__ import annotations

import argparse
from typing import Any

from ftcnet.cli.common import Outcome
from ftcnet.cli.node import add_rig_options

__all__ = ["register", "score_rig"]


def register(subparsers: Any, parent: argparse.ArgumentParser) -> None:
    """Add the ``hil`` subcommand.

    Parameters
    ----------
    subparsers : Any
        The ``add_subparsers()`` object of the ``ftcnet`` parser.
    parent : argparse.ArgumentParser
        The parser of the options every subcommand takes (:func:`ftcnet.cli.common.common_parent`).
    """
    p = subparsers.add_parser(
        "hil", parents=[parent], help="run a scenario on the HIL rig (one process per part)",
        description="Run a scenario with every node and the coordinator in its own "
        "process on a python-can bus, in real time or faster.",
    )
    add_rig_options(p, bus_required=False)
    p.add_argument("--out", metavar="DIR", default=None, help="write the results folder here")
    p.add_argument("--driver", dest="drivers", action="append", default=[],
                   metavar="N=NAME", help="node N's driver plugin (default simulated); "
                   "repeatable")
    p.add_argument("--port", type=int, default=0,
                   help="the remote server's port on 127.0.0.1 (default: a free one)")
    p.add_argument("--can-log", choices=("asc", "blf"), default=None,
                   help="write the listener's CAN log (default: the scenario's outputs)")
    p.add_argument("--status-wait", type=float, default=1.0, metavar="S",
                   help="at --speed 0: the longest wait for the nodes' STATUS, wall s")
    p.add_argument("--sync-timeout", type=float, default=None, metavar="S",
                   help="at --speed 0: the nodes' wait for SYNC before their safe hold "
                   "(default 2 x --status-wait + 1)")
    p.add_argument("--watchdog", type=int, default=3, metavar="N",
                   help="periods without SYNC before a node holds its length (default 3)")
    p.add_argument("--lost-after", type=int, default=3, metavar="N",
                   help="releases without a node's STATUS before the coordinator takes it "
                   "as lost (default 3)")
    p.add_argument("--hold", type=float, default=1.0, metavar="S",
                   help="wall seconds a node holds its length after SYNC stopped")
    p.set_defaults(func=_run)


def _drivers(items: list[str]) -> dict[int, str]:
    from ftcnet.errors import InputError
    from ftcnet.hil.process import key_values

    out: dict[int, str] = {}
    for k, v in key_values(items, "--driver").items():
        try:
            out[int(k)] = v
        except ValueError:
            raise InputError(f"--driver must be N=NAME with a node number N, got "
                             f"{k}={v!r}") from None
    return out


def _run(args: argparse.Namespace) -> Outcome:
    from ftcnet.cli.run import _text
    from ftcnet.errors import InputError
    from ftcnet.hil.busspec import parse_bus
    from ftcnet.hil.process import check_speed
    from ftcnet.hil.rig import RigOptions, run_rig
    from ftcnet.hil.secoc_io import check_freshness_dir
    from ftcnet.sim.scenario import load_scenario

    spec = parse_bus(args.bus)
    speed = check_speed(args.speed)
    scenario = load_scenario(args.scenario, args.overrides)
    check_freshness_dir(scenario)  # before any process starts: exit 2 at once
    opts = RigOptions(
        scenario=args.scenario, overrides=list(args.overrides), bus=spec, speed=speed,
        drivers=_drivers(args.drivers), port=args.port, work=args.work,
        can_log=args.can_log, status_wait_s=args.status_wait,
        sync_timeout_s=args.sync_timeout, hold_s=args.hold,
        watchdog_cycles=args.watchdog, lost_after=args.lost_after,
        rt_priority=args.rt_priority,
    )
    raw = run_rig(scenario, opts)
    try:
        result = score_rig(raw, scenario)
    except InputError as exc:
        raise RuntimeError(f"{args.scenario}: scoring the rig run failed: {exc}") from exc
    if args.out is not None:
        try:
            result.write(args.out, traces=scenario.outputs.traces,
                         events=scenario.outputs.events, extra_files=raw.extra_files())
        except InputError as exc:
            raise InputError(f"--out {exc}") from None
    data = result.summary()
    h = raw.hil
    text = _text(data, args.out, result.events) + "\n" + _timing_text(h)
    if not h["complete"]:
        return Outcome(text=text, data=data, exit_code=1,
                       error=f"incomplete run: {h['error']}")
    return Outcome(text=text, data=data)


def score_rig(raw: Any, scenario: Any) -> Any:
    """Attach the metrics, over the cycles in which every rope's length is known.

    A node lost (killed) or a run cut short (its coordinator or bus gone) leaves ropes
    whose length nobody recorded; the metrics then cover the run up to the first such
    cycle (``metrics.scored_until_s``), with the windows and faults inside it.

    Parameters
    ----------
    raw : Any
        The rig's :class:`~ftcnet.sim.result.Result`; its ``metrics`` are replaced.
    scenario : Any
        The :class:`~ftcnet.sim.scenario.Scenario` it ran.

    Returns
    -------
    Any
        ``raw`` itself.
    """
    import numpy as np

    from ftcnet.analysis.scoring import score
    from ftcnet.sim.result import Result

    y = raw.lengths_mm()
    known = np.all(np.isfinite(y), axis=1)
    if known.all():
        raw.metrics = score(raw, scenario)
        return raw
    n_ok = int(np.argmin(known))
    t_end = n_ok * scenario.period_s
    if n_ok < 2:
        raw.metrics = {"scored_until_s": t_end, "windows": []}
        return raw
    cut = Result(
        scenario_name=raw.scenario_name, traces={k: v[:n_ok] for k, v in raw.traces.items()},
        events=[e for e in raw.events if e.t_s < t_end], bus=raw.bus, simulated_s=t_end,
    )
    part = scenario.model_copy(update={
        "duration_s": t_end,
        "windows": [w for w in scenario.windows if w.end_s <= t_end],
        "faults": [f for f in scenario.faults if f.onset_s < t_end],
    })
    raw.metrics = {**score(cut, part), "scored_until_s": t_end}
    return raw


def _ms(d: dict[str, Any]) -> str:
    if d.get("p50_ms") is None:
        return "n/a"
    return f"p50 {d['p50_ms']:.3f} / p99 {d['p99_ms']:.3f} / max {d['max_ms']:.3f} ms"


def _timing_text(h: dict[str, Any]) -> str:
    t = h["timing"]
    lines = [
        f"  rig: bus {h['bus']}, speed {h['speed']:g}, {t['cycles']} cycles"
        + ("" if h["complete"] else f", INCOMPLETE ({h['error']})"),
        f"  SYNC lateness   {_ms(t['sync_lateness'])}",
        f"  node latency    {_ms(t['node_latency'])}",
    ]
    for n, d in t["nodes"].items():
        lines.append(f"    node {n} ({h['drivers'][n]}): {_ms(d)}, "
                     f"{d['deadline_misses']} deadline misses, {d['status_lost']} lost")
    lines.append(f"  deadline misses {t['deadline_misses']}, frames lost {t['frames_lost']} "
                 f"(STATUS {t['status_lost']}, SYNC {t['sync_lost']})")
    for n, ts in h["nodes_lost"].items():
        lines.append(f"  node {n} lost at {ts:.2f} s: the others stopped")
    return "\n".join(lines)
