"""The same nodes and coordinator on every bus: lockstep, python-can ``virtual`` and
python-can ``remote``.

docs/design.md §2: "the same node and coordinator objects run on the lockstep bus
(simulation) and on any python-can bus"; §6: "the same scenario and seed give
bit-identical traces on every bus". The engine runs the real ``SmartActuator`` nodes
and the ``Coordinator`` with the crane stepped in simulated time; with
``bus_factory`` every frame goes out as a ``can.Message`` through python-can and comes
back through the receivers' python-can buses. The expected values are the lockstep
engine's own, on the same scenario and seed: every trace column byte for byte, every
event, the bus summary and every CAN-log entry (id, data, timestamp).

The scenario is ``hard_over`` with its fault moved to 1 s and cut at 4 s, so the
4 s hold node 2's EMCY (its diagnosis, 2.39 s), the coordinator's detection (2.5 s),
isolation, classification and the safe stop of the two healthy actuators (2.51 s,
from the lockstep run): the coordinator's CMD frames change mode while the frames
travel through python-can.

The remote backend's python-can-remote server runs in a thread of this process on a
port the OS picks; the waits are for websocket I/O, bounded by the bus's receive
timeout, not for simulated behaviour.
"""

from __future__ import annotations

import functools
import tomllib
import uuid
from collections.abc import Callable, Iterator
from typing import Any

import can
import pytest

from ftcnet.errors import BusTimeoutError, ParameterError
from ftcnet.fieldbus import Codec, Frame, PythonCanBus
from ftcnet.sim.engine import Engine
from ftcnet.sim.result import Result
from ftcnet.sim.scenario import Scenario, shipped_scenarios
from remote_server import remote_server

ONSET_S = 1.0
DURATION_S = 4.0


def _scenario() -> Scenario:
    """``hard_over`` (node 2, strategy paper) with the fault at 1 s, 4 s long."""
    data = tomllib.loads(shipped_scenarios()["hard_over"].read_text())
    data["duration_s"] = DURATION_S
    data["windows"] = []
    (fault,) = data["faults"]
    fault["onset_s"] = ONSET_S
    fault.pop("end_s", None)
    return Scenario.from_mapping(data, "hard_over_short")


class _Tap:
    """The coordinator's endpoint, recording every frame it receives."""

    def __init__(self, ep: Any) -> None:
        self.ep = ep
        self.received: list[tuple[float, int, bytes]] = []

    def send_all(self, frames: Any) -> None:
        self.ep.send_all(frames)

    def drain(self) -> list[Frame]:
        out: list[Frame] = self.ep.drain()
        self.received.extend((f.timestamp, f.arbitration_id, f.data) for f in out)
        return out


def _run(
    sc: Scenario, bus_factory: Callable[..., Any] | None = None
) -> tuple[Result, Any, list[tuple[float, int, bytes]]]:
    """Run ``sc``; return the result, the bus and what the coordinator received."""
    eng = Engine(sc, keep_can_log=True, bus_factory=bus_factory)
    tap = _Tap(eng.coord_ep)
    eng.coord_ep = tap  # type: ignore[assignment]
    try:
        return eng.run(), eng.bus, tap.received
    finally:
        if hasattr(eng.bus, "shutdown"):
            eng.bus.shutdown()


@pytest.fixture(scope="module")
def lockstep() -> tuple[Result, list[tuple[float, int, bytes]]]:
    res, _bus, received = _run(_scenario())
    return res, received


@pytest.fixture(scope="module")
def remote_url() -> Iterator[str]:
    with remote_server("buses") as url:
        yield url


def _assert_bit_identical(
    got: Result, received: list[tuple[float, int, bytes]],
    lockstep: tuple[Result, list[tuple[float, int, bytes]]],
) -> None:
    want, want_received = lockstep
    # what came back out of python-can, timestamps included (preserve_timestamps)
    assert received == want_received
    assert sorted(got.traces) == sorted(want.traces)
    for key, col in want.traces.items():
        assert got.traces[key].tobytes() == col.tobytes(), key
    assert [e.to_dict() for e in got.events] == [e.to_dict() for e in want.events]
    assert got.bus == want.bus
    assert got.can_log == want.can_log  # (timestamp, id, data): exact floats and bytes
    assert got.metrics == want.metrics


def test_lockstep_run_exercises_the_closed_loop(
    lockstep: tuple[Result, list[tuple[float, int, bytes]]],
) -> None:
    # What the comparison below covers: the hard-over of node 2, which the node
    # diagnoses and cuts itself (safe torque off and the brake, docs/design.md §18.3),
    # and 400 cycles of SYNC + 3 CMD + 3 STATUS (docs/design.md §5), plus COND and
    # HEARTBEAT of each node every 10th cycle and the EMCY frames.
    res, received = lockstep
    kinds = [e.kind for e in res.events]
    assert kinds[0] == "fault_onset"
    diag = next(e for e in res.events if e.kind == "diagnosis")
    assert diag.node == 2 and diag.fault_class == 4  # HARD_OVER
    n_cycles = round(DURATION_S / 0.01)
    assert res.can_log is not None
    ids = [aid for _t, aid, _d in res.can_log]
    assert ids.count(0x080) == n_cycles
    for n in (1, 2, 3):
        assert ids.count(0x100 + n) == n_cycles
        assert ids.count(0x180 + n) == n_cycles
        assert ids.count(0x200 + n) == n_cycles // 10
        assert ids.count(0x700 + n) == n_cycles // 10
    # the coordinator (no acceptance filter) receives every node frame: the data frames,
    # each passed on once its SecOC PDU (id + 0x10, the DBC's SEC* messages) verified
    sec_ids = {s.arbitration_id for s in Codec().specs if s.base.startswith("SEC")}
    assert len(received) == sum(1 for i in ids if i > 0x080 and not 0x100 <= i < 0x180
                                and i not in sec_ids)


Lockstep = tuple[Result, list[tuple[float, int, bytes]]]


@pytest.mark.parametrize("synchronous", [True, False])
def test_virtual_bus_is_bit_identical_to_lockstep(lockstep: Lockstep, synchronous: bool) -> None:
    # synchronous=False: no wait per frame; the receivers' drain polls their python-can
    # queues (virtual delivers inside send, so every frame is there by then)
    factory = functools.partial(PythonCanBus, "virtual", f"buses-{uuid.uuid4()}",
                                synchronous=synchronous)
    got, bus, received = _run(_scenario(), factory)
    assert isinstance(bus, PythonCanBus)
    assert bus.rx_rejected == 0
    _assert_bit_identical(got, received, lockstep)


def test_remote_bus_is_bit_identical_to_lockstep(lockstep: Lockstep, remote_url: str) -> None:
    factory = functools.partial(PythonCanBus, "remote", remote_url, receive_timeout_s=20.0)
    got, bus, received = _run(_scenario(), factory)
    assert isinstance(bus, PythonCanBus)
    _assert_bit_identical(got, received, lockstep)


# -- the injected clock of the python-can adapter (STYLE: "Inject the clock") ---------


class _SteppingClock:
    """A clock that advances ``step_s`` on every read (and counts the reads)."""

    def __init__(self, step_s: float) -> None:
        self.t = 0.0
        self.step_s = step_s
        self.reads = 0

    def __call__(self) -> float:
        self.reads += 1
        self.t += self.step_s
        return self.t


def test_receive_timeouts_run_on_the_injected_clock() -> None:
    # Each read of the clock advances 10 s, beyond the 2 s timeouts: the first check
    # after the deadline is set finds it passed, so both waits end on the clock's
    # time without a wall-clock wait (a real 2 s wait would be the bug).
    clock = _SteppingClock(10.0)
    with PythonCanBus("virtual", f"clock-{uuid.uuid4()}", receive_timeout_s=2.0,
                      clock=clock) as bus:
        a = bus.endpoint("a")
        assert a.recv_wait(2.0) is None
        reads = clock.reads
        assert reads == 3  # deadline, poll timeout, deadline check
        # "b" is on another virtual channel: it never sees a's frame
        other = can.Bus(interface="virtual", channel=f"other-{uuid.uuid4()}")
        try:
            bus.endpoint("b", can_bus=other)
            a.send(Frame(0x181, bytes(8)))
            with pytest.raises(BusTimeoutError, match="did not receive"):
                bus.transmit_window(0.0)
        finally:
            other.shutdown()
        assert clock.reads == reads + 2  # deadline, then the time left is <= 0


def test_clock_must_be_callable() -> None:
    with pytest.raises(ParameterError, match="clock must be a callable"):
        PythonCanBus("virtual", "x", clock=1.0)  # type: ignore[arg-type]
