"""The control coordinator on a python-can bus: the rig's time trigger.

:func:`run_coordinator` is the body of ``ftcnet coordinator`` (and of the coordinator
process of ``ftcnet hil``). Cycle ``k`` is released at the absolute deadline
``t0 + k T / speed`` of the monotonic clock (at ``--speed 0`` once every live node's
STATUS of cycle ``k - 1`` arrived, or after ``status_wait_s``): SYNC (counter ``k``)
and CMD_1..n from :meth:`~ftcnet.coordinator.Coordinator.start_cycle` at ``t = k T``.
The frames received between two releases go to
:meth:`~ftcnet.coordinator.Coordinator.handle` just before the next one, in
arbitration order; the STATUS arrivals go to the :class:`~ftcnet.hil.timing.TimingRecord`
as they come. A node silent for ``lost_after`` (3) releases is lost
(:meth:`~ftcnet.coordinator.Coordinator.node_lost`); a failed bus ends the run with a
:class:`~ftcnet.errors.BusError`, what was gathered still written (``coordinator.json``,
``timing.npz``). Why so: docs/design.md §15.3, §15.4, §15.6.
"""

from __future__ import annotations

import contextlib
import json
import math
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ftcnet.errors import BusError
from ftcnet.fieldbus.pycan import frame_from_message
from ftcnet.fieldbus.timing import stuffed_frame_bits
from ftcnet.hil.busspec import BusSpec, open_can_bus
from ftcnet.hil.busspec import recv as _recv
from ftcnet.hil.busspec import send as _send
from ftcnet.hil.process import settle_heap
from ftcnet.hil.timing import TimingRecord

__all__ = ["run_coordinator"]


def run_coordinator(
    scenario: Any,
    spec: BusSpec,
    *,
    speed: float = 1.0,
    work: str | Path | None = None,
    status_wait_s: float = 1.0,
    lost_after: int = 3,
    lead_s: float = 0.05,
    stop: threading.Event | None = None,
    ready: Callable[[], None] | None = None,
    go: Callable[[], bool] | None = None,
) -> dict[str, Any]:
    """Run the coordinator of ``scenario`` on ``spec`` for the scenario's cycles.

    Parameters
    ----------
    scenario : Scenario
        The validated scenario.
    spec : BusSpec
        The bus.
    speed : float
        1 real time, 4 four times faster, 0 as fast as the slowest node allows.
    work : path, optional
        Where ``coordinator.json`` and ``timing.npz`` go.
    status_wait_s : float
        At speed 0, the longest wait for the nodes' STATUS before the next cycle, wall s.
    lost_after : int
        Releases without a STATUS after which a node is lost.
    lead_s : float
        Wall time from the start to the first SYNC, s.
    stop : threading.Event, optional
        Set to end the run early (SIGTERM).
    ready : callable, optional
        Called once the coordinator is on the bus, before the first SYNC.
    go : callable, optional
        Called after ``ready``; blocks until the rig is up, returns False to end the
        run without a cycle (the rig's start signal, ``--go-on-stdin``).

    Returns
    -------
    dict
        ``ended`` (``done``, ``stopped``, ``bus_error``), ``complete``, ``cycles``,
        ``lost_nodes`` ({node: t_s}), ``error``, ``events``, ``frames_rejected``.
    """
    from ftcnet.hil.parts import build_coordinator, node_ids

    parts = build_coordinator(scenario)
    coord, codec = parts.coordinator, parts.codec
    T = float(scenario.period_s)
    n_cycles = int(scenario.n_cycles)
    nodes = node_ids(scenario)
    timing = TimingRecord(n_cycles, nodes)
    stop = stop or threading.Event()
    status_node = {codec.arbitration_id("STATUS", n): n for n in nodes}
    live = set(nodes)
    silent = dict.fromkeys(nodes, 0)  # releases since the node's last STATUS
    lost: dict[int, float] = {}
    out: dict[str, Any] = {"ended": "stopped", "complete": False, "cycles": 0,
                           "error": None, "speed": speed}
    keep_ts = spec.preserves_timestamps
    state = {"k": -1}
    inbox: list[Any] = []
    raw: list[Any] = []  # with SecOC: every frame as received (Coordinator.observe)

    from ftcnet.hil.secoc_io import protected, secoc_for

    # SecOC (§20): the coordinator consumes every frame the nodes send
    sec_tx, sec_rx = secoc_for(scenario, [s.arbitration_id for s in codec.specs
                                          if s.sender != "COORD"], "coordinator")
    coord.observes_raw = sec_rx is not None

    def take(msg: Any) -> None:
        fr = frame_from_message(msg)
        if fr is None:
            return
        if sec_rx is None:
            take_frame(fr)
            return
        raw.append(fr)  # signs of life and foreign ids, before verification
        for v in sec_rx.receive(fr):  # only what verified goes on
            take_frame(v)

    def take_frame(fr: Any) -> None:
        t_mono = time.monotonic()
        k = state["k"]
        # the cycle the frame answers (its timestamp, where the transport keeps it)
        c = round(fr.timestamp / T) if keep_ts else k
        if not 0 <= c <= k:
            c = k
        if c >= 0:
            timing.bus_bits[c] += stuffed_frame_bits(fr.arbitration_id, fr.data)
            timing.frames[c] += 1
        n = status_node.get(fr.arbitration_id)
        if n is not None:
            timing.status(c, n, t_mono)
            silent[n] = 0
        inbox.append(fr)

    def deliver(t: float) -> None:
        """The frames received since the last release, in arbitration order."""
        for fr in raw:
            coord.observe(fr)
        raw.clear()
        inbox.sort(key=lambda f: f.arbitration_id)  # stable: a node's frames in order
        for fr in inbox:
            coord.handle(fr, t)
        inbox.clear()

    def pump_until(deadline: float) -> None:
        while True:
            left = deadline - time.monotonic()
            if left <= 0.0 or stop.is_set():
                return
            msg = _recv(bus, left, spec)
            if msg is not None:
                take(msg)

    def pump_all(k: int, wait_s: float) -> None:
        """Receive until every live node's STATUS of cycle k arrived, or wait_s."""
        deadline = time.monotonic() + wait_s
        while not stop.is_set():
            if all(timing.has_status(k, n) for n in live):
                return
            left = deadline - time.monotonic()
            if left <= 0.0:
                return
            msg = _recv(bus, left, spec)
            if msg is not None:
                take(msg)

    bus = open_can_bus(spec)
    try:
        settle_heap()  # before the first cycle: no full collection of start-up's objects
        if ready is not None:
            ready()
        if go is not None and not go():
            stop.set()
        t0 = time.monotonic() + lead_s
        if speed == 0:
            pump_until(t0)
        for k in range(n_cycles):
            if stop.is_set():
                break
            deadline: float | None = None
            if speed > 0:
                deadline = t0 + k * T / speed
                pump_until(deadline)
            elif k > 0:
                pump_all(k - 1, status_wait_s)
            if stop.is_set():
                break
            t = k * T
            deliver(max(k - 1, 0) * T)
            for n in sorted(live):
                if k > 0:
                    silent[n] += 1 if not timing.has_status(k - 1, n) else 0
                if silent[n] >= lost_after:
                    live.discard(n)
                    lost[n] = t
                    coord.node_lost(n, t, silent[n])
            frames = coord.start_cycle(t)
            state["k"] = k
            timing.released(k, time.monotonic(), deadline)
            for n in live:
                timing.expect(k, n)
            for f0 in frames:
                for f in protected(sec_tx, f0._replace(timestamp=t)):
                    _send(bus, f, spec)
                    timing.bus_bits[k] += stuffed_frame_bits(f.arbitration_id, f.data)
                    timing.frames[k] += 1
            out["cycles"] = k + 1
        else:
            # the last cycle's answers
            if speed > 0:
                pump_until(t0 + n_cycles * T / speed)
            else:
                pump_all(n_cycles - 1, status_wait_s)
            deliver(max(n_cycles - 1, 0) * T)
            out["ended"] = "done"
            out["complete"] = True
    except BusError as exc:
        out["ended"] = "bus_error"
        out["error"] = str(exc)
        raise
    finally:
        with contextlib.suppress(Exception):  # what arrived last still gets logged
            deliver(max(state["k"], 0) * T)
        out["lost_nodes"] = {str(n): t for n, t in lost.items()}
        out["events"] = [e.to_dict() for e in coord.events]
        out["frames_rejected"] = int(coord.frames_rejected)
        if sec_rx is not None:
            sec_rx.flush()
            out["security"] = dict(sec_rx.counts)
        out["summary"] = coord.summary()
        if work is not None:
            w = Path(work)
            timing.save(w / "timing.npz")
            with (w / "coordinator.json").open("w") as fh:
                json.dump(out, fh, allow_nan=True, default=_json_default)
        try:
            bus.shutdown()
        except Exception:  # a dead transport may fail to close: nothing left to release
            pass
    return out


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, float) and math.isnan(o):
        return None
    return str(o)
