"""One contract suite for every bus backend (after python-can's back2back tests).

The same traffic on lockstep, virtual, remote (server thread) and remote across
processes must give the same decoded signals, in the same order, with the same
simulated timestamps; fault injection is seeded in the shared base class, so it must
give the same rejections everywhere. Expected values: the signals sent, quantised to
each signal's resolution; the timestamps from the frame bit lengths (``stuffed_frame_bits``,
checked against a bitwise reference in test_timing.py) at 2 us per bit.
"""

from __future__ import annotations

import pytest

from ftcnet.fieldbus import (
    BusFault,
    Codec,
    E2EReceiver,
    E2ESender,
    FieldBus,
    Frame,
    Mode,
    NodeState,
    Schedule,
    stuffed_frame_bits,
)

CODEC = Codec()
SCHED = Schedule.default(n_nodes=3, period_s=0.01, cond_every=4, heartbeat_every=4)


def run_traffic(bus: FieldBus, cycles: int = 12, rx_out: dict | None = None):
    """A coordinator and three nodes exchanging the scheduled frames.

    Returns, per endpoint, the list of (t, message, node, signals) it decoded, and the
    per-endpoint E2E counters.
    """
    coord = bus.endpoint("coordinator")
    nodes = [bus.endpoint(f"node{i}") for i in (1, 2, 3)]
    tx_c = E2ESender()
    tx_n = [E2ESender() for _ in nodes]
    rx = {ep.name: E2EReceiver(CODEC, stale_after_cycles=3) for ep in [coord, *nodes]}
    if rx_out is not None:
        rx_out.update(rx)
    seen: dict[str, list] = {ep.name: [] for ep in [coord, *nodes]}

    def take(ep):
        r = rx[ep.name]
        while (f := ep.recv()) is not None:
            d = r.receive(f)
            if d is not None:
                seen[ep.name].append((f.timestamp, d.name, d.node, d.signals))

    for c in range(cycles):
        t = c * SCHED.period_s
        for r in rx.values():
            r.new_cycle()
        coord.send(CODEC.encode("SYNC", None, {"cycle": c}))
        for n in (1, 2, 3):
            coord.send(CODEC.encode("CMD", n, {
                "reference_mm": 500.0 + 10.0 * c + n, "mode": Mode.RUN if c < 8 else Mode.HOLD,
                "faulty_node": 0, "fault_class": 0, "iteration": c % 16,
                "faulty_mask": 0, "sto": 0, "brake": 0}, e2e=tx_c))
        bus.transmit_window(t)
        for i, ep in enumerate(nodes):
            n = i + 1
            take(ep)
            # a node answers from what it received: the reference of its own CMD
            refs = [s["reference_mm"] for (_, name, node, s) in seen[ep.name]
                    if name == "CMD" and node == n]
            y = refs[-1] - 1.5 if refs else 0.0
            ep.send(CODEC.encode("STATUS", n, {
                "length_mm": y, "velocity_mm_s": -2.5 * n, "voltage_v": 0.05 * c,
                "perf_index_mm_s": c + n}, e2e=tx_n[i]))
            if SCHED.is_due("COND", c):
                ep.send(CODEC.encode("COND", n, {
                    "k_mm_s_v": 9.43, "tau_s": 4.0 + 0.001 * c, "resistance_ohm": 15.5,
                    "confidence_pct": 50 + c, "health": 0, "eps_s": 1.25}))
            if SCHED.is_due("HEARTBEAT", c):
                ep.send(CODEC.encode("HEARTBEAT", n, {"node_state": NodeState.OPERATIONAL}))
        bus.transmit_window(t)
        take(coord)
    for ep in nodes:
        take(ep)
    return seen, {k: r.counters for k, r in rx.items()}


_REFERENCE: dict = {}


def reference(**options):
    """The lockstep run, computed once per option set."""
    from ftcnet.fieldbus import LockstepBus

    key = tuple(sorted(options.items()))
    if key not in _REFERENCE:
        _REFERENCE[key] = run_traffic(LockstepBus(**options))
    return _REFERENCE[key]


def test_same_decoded_signals_same_order(make_bus):
    seen, counters = run_traffic(make_bus())
    ref_seen, ref_counters = reference()
    assert seen == ref_seen
    assert counters == ref_counters
    assert all(c.rejected == 0 for c in counters.values())


def test_signals_and_order_are_the_ones_sent(make_bus):
    seen, _ = run_traffic(make_bus())
    coord = seen["coordinator"]
    # cycle 0, coordinator: STATUS_1..3, then COND_1..3 (COND due in cycle 0)
    names = [(m, n) for _, m, n, _ in coord[:6]]
    assert names == [("STATUS", 1), ("STATUS", 2), ("STATUS", 3),
                     ("COND", 1), ("COND", 2), ("COND", 3)]
    # node 2's status in cycle 3 answers CMD_2 of cycle 3: 500 + 30 + 2 - 1.5 mm
    st2 = [s for _, m, n, s in coord if m == "STATUS" and n == 2]
    assert st2[3]["length_mm"] == pytest.approx(530.5, abs=0.005)
    assert st2[3]["alive"] == 3
    assert st2[3]["voltage_v"] == pytest.approx(0.15, abs=0.025)
    # node 1 sees SYNC, CMD_1..3, then its peers' STATUS_2, STATUS_3 (not its own)
    n1 = seen["node1"]
    assert [(m, n) for _, m, n, _ in n1[:6]] == [("SYNC", None), ("CMD", 1), ("CMD", 2),
                                                 ("CMD", 3), ("STATUS", 2), ("STATUS", 3)]


def test_timestamps_are_end_of_frame_bit_times(make_bus):
    bus = make_bus()
    a, b = bus.endpoint("a"), bus.endpoint("b")
    frames = [CODEC.encode("STATUS", 1, {"length_mm": 1000.0, "velocity_mm_s": 1.0,
                                         "voltage_v": 2.0, "perf_index_mm_s": 3}),
              CODEC.encode("SYNC", None, {"cycle": 7}),
              CODEC.encode("HEARTBEAT", 3, {"node_state": 5})]
    for f in frames:
        a.send(f)
    end = bus.transmit_window(0.02)
    got = [b.recv() for _ in range(3)]
    order = sorted(frames, key=lambda f: f.arbitration_id)
    assert [g.arbitration_id for g in got] == [0x080, 0x181, 0x703]
    bits = 0
    for f, g in zip(order, got, strict=True):
        bits += stuffed_frame_bits(f.arbitration_id, f.data)
        assert g.timestamp == pytest.approx(0.02 + (bits - 3) * 2e-6, abs=1e-12)
        assert g.data == f.data
    assert end == pytest.approx(0.02 + bits * 2e-6, abs=1e-12)
    assert a.recv() is None  # no frame comes back to its sender


def test_seeded_faults_give_the_same_rejections_everywhere(make_bus):
    options = {"seed": 7, "corrupt_prob": 0.1, "drop_prob": 0.05}
    seen, counters = run_traffic(make_bus(**options))
    ref_seen, ref_counters = reference(**options)
    assert seen == ref_seen and counters == ref_counters
    total = sum(c.rejected + c.lost for c in counters.values())
    assert total > 0  # the faults did happen


def test_stats_agree(make_bus):
    bus = make_bus()
    run_traffic(bus, cycles=5)
    from ftcnet.fieldbus import LockstepBus

    ref = LockstepBus()
    run_traffic(ref, cycles=5)
    assert bus.stats == ref.stats
    # 7 frames a cycle, COND in cycles 0 and 4, HEARTBEAT (offset 2) in cycle 2
    assert bus.stats.frames == 5 * 7 + 2 * 3 + 3


def test_silenced_node_goes_stale_on_every_backend(make_bus):
    bus = make_bus(faults=[BusFault("silence", sender="node2", start_s=0.05)])
    receivers: dict = {}
    seen, _ = run_traffic(bus, cycles=10, rx_out=receivers)
    st2 = [t for t, m, n, _ in seen["coordinator"] if m == "STATUS" and n == 2]
    assert len(st2) == 5 and max(st2) < 0.05
    coord = receivers["coordinator"]
    assert coord.is_stale(0x182) and coord.missed_cycles(0x182) == 4  # cycles 6-9 closed
    assert not coord.is_stale(0x181) and not coord.is_stale(0x183)
    assert bus.stats.silenced == 5 + 1 + 1  # STATUS of cycles 5-9, COND 8, HEARTBEAT 6


def test_bad_frames_from_the_bus_are_counted_not_raised(make_bus):
    bus = make_bus()
    bad, good = bus.endpoint("bad"), bus.endpoint("good")
    bad.send(Frame(0x181, b"\x01\x02"))          # truncated STATUS_1
    bad.send(Frame(0x555, bytes(8)))             # unknown id
    bad.send(Frame(0x182, bytes(8)))             # STATUS_2 with a wrong CRC
    bus.transmit_window(0.0)
    rx = E2EReceiver(CODEC)
    out = [rx.receive(f) for f in good.drain()]
    assert out == [None, None, None]
    assert (rx.counters.malformed, rx.counters.crc_errors) == (2, 1)


def test_acceptance_filters(make_bus):
    bus = make_bus()
    a = bus.endpoint("a")
    only_cmd2 = bus.endpoint("n2", accept={0x080, 0x102})
    everything = bus.endpoint("all")
    for aid in (0x181, 0x102, 0x101, 0x080):
        a.send(Frame(aid, b"\x00\x01"))
    bus.transmit_window(0.0)
    assert [f.arbitration_id for f in only_cmd2.drain()] == [0x080, 0x102]
    assert [f.arbitration_id for f in everything.drain()] == [0x080, 0x101, 0x102, 0x181]


def test_python_can_adapter_errors():
    from ftcnet.errors import BusError, ParameterError
    from ftcnet.fieldbus import PythonCanBus

    with pytest.raises(ParameterError, match="interface must be one of"):
        PythonCanBus("nonsense", "x")
    with pytest.raises(BusError, match="cannot open remote bus on channel"):
        PythonCanBus("remote", "ws://127.0.0.1:1/").endpoint("a")  # nothing listens on 1
    with pytest.raises(TypeError):
        PythonCanBus("virtual", "x", bitrate_bps=1)  # unknown keyword


def test_drain_returns_what_recv_would_on_an_asynchronous_python_can_bus():
    # Endpoint.drain() is recv() called until None: without synchronous delivery the
    # frames wait in python-can's own queue, not the endpoint's, and must come out too,
    # in arbitration order (0x080 before 0x181) as the window sent them.
    import uuid

    from ftcnet.fieldbus import PythonCanBus

    with PythonCanBus("virtual", f"drain-{uuid.uuid4()}", synchronous=False) as bus:
        a, b = bus.endpoint("a"), bus.endpoint("b")
        for aid in (0x181, 0x080):
            a.send(Frame(aid, b"\x01"))
        bus.transmit_window(0.0)
        assert [f.arbitration_id for f in b.drain()] == [0x080, 0x181]
        assert b.drain() == []
