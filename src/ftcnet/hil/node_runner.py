"""A smart actuator node on a python-can bus, its cycle triggered by the coordinator's SYNC.

:func:`run_node` is the body of ``ftcnet node`` (and of each node process of ``ftcnet
hil``). It opens its own python-can bus object and hands SYNC, its CMD and the peers'
STATUS and COND to :meth:`~ftcnet.actuator.SmartActuator.handle` at the time of the
SYNC counter's cycle, ``t = cycle T`` (the node's clock is the coordinator's); on a SYNC
the driver's ``sync(t)`` hook runs first, then the node's cycle, and its frames go out
at once, STATUS last. Without SYNC for 3 cycles the watchdog puts the node in its safe
state (:meth:`~ftcnet.actuator.SmartActuator.tick`), holds its length for ``hold_s``
(:meth:`~ftcnet.actuator.SmartActuator.hold_cycle`) and exits cleanly; a failed bus ends
it with a :class:`~ftcnet.errors.BusError` naming the bus. It writes ``node{N}.trace``
and ``node{N}.json`` to the work folder and returns a :class:`NodeRunResult`.
Time, frame order, watchdog and files: docs/design.md §15.1, §15.3, §15.4, §15.6.
"""

from __future__ import annotations

import json
import threading
import time
from array import array
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ftcnet.errors import BusError
from ftcnet.fieldbus.pycan import frame_from_message
from ftcnet.hil.busspec import BusSpec, open_can_bus
from ftcnet.hil.busspec import recv as _recv
from ftcnet.hil.busspec import send as _send
from ftcnet.hil.process import settle_heap

__all__ = ["TRACE_COLUMNS", "NodeRunResult", "run_node"]

#: Columns of a node's trace file, before the node's own TRACE_FIELDS.
TRACE_COLUMNS = ("cycle", "y_true_mm", "compute_s")


class NodeRunResult(dict[str, Any]):
    """How a node run ended: ``ended`` (``done``, ``sync_lost``, ``stopped``,
    ``bus_error``), ``cycles``, ``sync_lost`` (frames), ``counters``, ``error``; on
    ``sync_lost`` also ``safe_at_watchdog`` (the node's safe-state reason when its
    watchdog expired, ``""`` none) and ``trips_at_watchdog`` (its watchdog trips
    before)."""


def run_node(
    scenario: Any,
    node_id: int,
    spec: BusSpec,
    *,
    driver: str = "simulated",
    driver_options: dict[str, str] | None = None,
    speed: float = 1.0,
    work: str | Path | None = None,
    sync_timeout_s: float = 2.0,
    watchdog_cycles: int = 3,
    start_timeout_s: float = 60.0,
    hold_s: float = 1.0,
    stop: threading.Event | None = None,
    ready: Callable[[], None] | None = None,
    parts: Any = None,
) -> NodeRunResult:
    """Run node ``node_id`` of ``scenario`` on ``spec`` until the scenario's last cycle.

    Parameters
    ----------
    scenario : Scenario
        The validated scenario.
    node_id : int
        The node (1-based).
    spec : BusSpec
        The bus.
    driver : str
        The driver plugin's name (:mod:`ftcnet.hil.drivers`).
    driver_options : dict, optional
        Options for the driver's factory.
    speed : float
        The rig's speed (1 real time; 0 as fast as the parts allow): sets the watchdog.
    work : path, optional
        Where the trace and the end record go (none written without).
    watchdog_cycles : int
        Periods without SYNC (``T / speed`` of wall time each) before the safe hold.
    sync_timeout_s : float
        The watchdog at speed 0, wall s.
    start_timeout_s : float
        How long to wait for the first SYNC, wall s.
    hold_s : float
        How long the node holds its length after SYNC stopped before it exits, wall s.
    stop : threading.Event, optional
        Set to end the run (SIGTERM).
    ready : callable, optional
        Called once the node listens on the bus.
    parts : NodeParts, optional
        Prebuilt parts (default :func:`ftcnet.hil.parts.build_node`).

    Returns
    -------
    NodeRunResult
    """
    from ftcnet.actuator.node import TRACE_FIELDS
    from ftcnet.hil.parts import build_node

    if parts is None:
        parts = build_node(scenario, node_id, driver, driver_options)
    node, drv, codec = parts.node, parts.driver, parts.codec
    T = float(scenario.period_s)
    n_cycles = int(scenario.n_cycles)
    stop = stop or threading.Event()
    sync_id = codec.arbitration_id("SYNC")
    status_id = codec.arbitration_id("STATUS", node_id)
    cmd_id = codec.arbitration_id("CMD", node_id)
    peers = [m for m in codec.nodes if m != node_id]
    accept = [sync_id, cmd_id,
              *(codec.arbitration_id("STATUS", m) for m in peers),
              *(codec.arbitration_id("COND", m) for m in peers)]
    watchdog_s = watchdog_cycles * T / speed if speed > 0 else float(sync_timeout_s)
    dog_sync = getattr(drv, "sync", None)
    truth = getattr(drv, "true_length_mm", None)
    trace_fh = None
    if work is not None:
        trace_fh = (Path(work) / f"node{node_id}.trace").open("wb")
    res = NodeRunResult(node=node_id, ended="stopped", cycles=0, sync_lost=0, error=None,
                        watchdog_s=watchdog_s, last_cycle=-1)
    row: list[float] = []
    rows_pending = 0
    # the row of the last cycle, written once the cycle's CMD is in (lockstep records
    # after the whole cycle: the node's reference is then the cycle's CMD's)
    pending: list[tuple[int, float]] = []
    # the peers' frames that arrive between a SYNC and the node's CMD of that cycle:
    # handled after the CMD (lockstep's order: the command window, then the answers; a
    # RECONFIGURE CMD retunes from the peers' data of the previous cycle)
    peers_held: list[Any] = []

    def record(cycle: int, compute_s: float) -> None:
        nonlocal rows_pending
        if trace_fh is None:
            return
        row.clear()
        row.extend((float(cycle), truth() if truth is not None else node.y_mm, compute_s))
        node.trace_into(row)
        trace_fh.write(array("d", row).tobytes())
        rows_pending += 1
        if rows_pending >= 10:
            trace_fh.flush()
            rows_pending = 0

    def flush_pending() -> None:
        if pending:
            record(*pending.pop())

    from collections import deque

    from ftcnet.hil.secoc_io import protected, secoc_for, with_sec_ids

    # the scenario's key file (§20), the rig's freshness file (§20.6)
    sec_tx, sec_rx = secoc_for(scenario, accept, f"node{node_id}")
    verified: deque[Any] = deque()
    accept = with_sec_ids(accept, sec_rx is not None)
    bus = open_can_bus(spec)
    try:
        bus.set_filters([{"can_id": a, "can_mask": 0x7FF, "extended": False} for a in accept])
        settle_heap()  # before the first cycle: no full collection of start-up's objects
        if ready is not None:
            ready()
        last_cycle = -1
        t_last = 0.0
        t_sync = time.monotonic()
        waited_from = t_sync
        final_until: float | None = None  # after the last SYNC: wait for its CMD
        while not stop.is_set():
            now = time.monotonic()
            if final_until is not None:
                if not pending or now >= final_until:
                    break
                limit = final_until
            else:
                limit = ((waited_from + start_timeout_s) if last_cycle < 0
                         else (t_sync + watchdog_s))
            if now >= limit:
                if last_cycle < 0:
                    raise BusError(f"node {node_id}: no SYNC on bus {spec.describe()} "
                                   f"within {start_timeout_s:g} s")
                flush_pending()
                res["ended"] = "sync_lost"
                res["safe_at_watchdog"] = node.safe_state[2]
                res["trips_at_watchdog"] = int(node.counters["watchdog_trips"])
                _hold(node, drv, dog_sync, last_cycle, T, speed, hold_s, stop, bus, spec,
                      record, sec_tx)
                break
            if verified:
                fr = verified.popleft()
            else:
                msg = _recv(bus, min(limit - now, 0.1), spec)
                if msg is None:
                    continue
                fr = frame_from_message(msg)
                if fr is None:
                    continue
                if sec_rx is not None:  # only what verified goes on
                    verified.extend(sec_rx.receive(fr))
                    continue
            if fr.arbitration_id != sync_id:
                if fr.arbitration_id == cmd_id:
                    node.handle(fr, t_last)
                    flush_pending()
                    # the command window is over: the peers' answers to this SYNC
                    for held in peers_held:
                        node.handle(held, t_last)
                    peers_held.clear()
                elif pending:
                    peers_held.append(fr)  # before this cycle's CMD: after it, as in lockstep
                else:
                    node.handle(fr, t_last)
                continue
            t_rx = time.monotonic()
            cycle = int.from_bytes(fr.data[:4], "little")
            if cycle <= last_cycle:
                continue  # a repeated or older SYNC
            flush_pending()  # its CMD was lost
            for held in peers_held:
                node.handle(held, t_last)
            peers_held.clear()
            if last_cycle >= 0 and cycle > last_cycle + 1:
                res["sync_lost"] += cycle - last_cycle - 1
            last_cycle = res["last_cycle"] = cycle
            t_sync = t_rx
            t_last = cycle * T
            if dog_sync is not None:
                dog_sync(t_last)
            outs = node.handle(fr, t_last)
            # STATUS last: the coordinator's latency and speed-0 release key on it
            outs.sort(key=lambda f: (f.arbitration_id == status_id, f.arbitration_id))
            for o in outs:
                for g in protected(sec_tx, o._replace(timestamp=t_last)):
                    _send(bus, g, spec)
            # (the true length stays the one sampled: the crane moves on the next SYNC)
            pending.append((cycle, time.monotonic() - t_rx))
            res["cycles"] += 1
            if cycle >= n_cycles - 1:
                res["ended"] = "done"
                final_until = time.monotonic() + min(watchdog_s, 1.0)
        flush_pending()
    except BusError as exc:
        res["ended"] = "bus_error"
        res["error"] = str(exc)
        raise
    finally:
        close = getattr(drv, "close", None)
        if close is not None:
            close()
        res["counters"] = dict(node.counters)
        if sec_rx is not None:
            sec_rx.flush()
            res["security"] = dict(sec_rx.counts)
        res["mode"] = node.mode.name
        res["trace_fields"] = list(TRACE_FIELDS)
        if trace_fh is not None:
            trace_fh.close()
            with (Path(str(work)) / f"node{node_id}.json").open("w") as fh:
                json.dump(res, fh)
        try:
            bus.shutdown()
        except Exception:  # a dead transport may fail to close: nothing left to release
            pass
    return res


def _hold(node: Any, drv: Any, dog_sync: Any, last_cycle: int, T: float, speed: float,
          hold_s: float, stop: threading.Event, bus: Any, spec: BusSpec,
          record: Callable[[int, float], None], sec_tx: Any = None) -> None:
    """The safe state: hold the length on the node's own clock for ``hold_s``.

    First the node's own timer at the cycle the watchdog expired
    (:meth:`~ftcnet.actuator.SmartActuator.tick`, as the lockstep engine calls it: the
    brake, 0 V, EMCY 0x8130), then the hold cycles. A node already in a safe state
    (``safe_at_watchdog`` of the result: on its brake by the coordinator's SAFE_STOP,
    say, after the coordinator lost a node's STATUS to a loaded machine) stays in it:
    the timer finds the brake on and does not trip again, as in lockstep.
    """
    from ftcnet.hil.secoc_io import protected

    step_s = T / speed if speed > 0 else T
    t_end = time.monotonic() + hold_s
    nxt = time.monotonic()
    cycle = last_cycle
    t_trip = (last_cycle + node.config.cmd_timeout_cycles) * T
    try:
        for o in node.tick(t_trip):
            for g in protected(sec_tx, o._replace(timestamp=t_trip)):
                _send(bus, g, spec)
    except BusError:
        pass  # the safe state is applied; the bus may be what failed
    while not stop.is_set() and nxt < t_end:
        cycle += 1
        t = cycle * T
        if dog_sync is not None:
            dog_sync(t)
        t0 = time.monotonic()
        outs = node.hold_cycle(t)
        try:
            for o in outs:
                for g in protected(sec_tx, o._replace(timestamp=t)):
                    _send(bus, g, spec)
        except BusError:
            pass  # holding is what matters: the bus may be what failed
        record(cycle, time.monotonic() - t0)
        nxt += step_s
        time.sleep(max(0.0, nxt - time.monotonic()))
