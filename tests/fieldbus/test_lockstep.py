"""The lockstep bus: arbitration, timing, load, overruns, fault injection.

Expected values from the frame bit lengths (``stuffed_frame_bits``, checked against a
bitwise reference in test_timing.py and the closed forms 111/135 bits) at 500 kbit/s
(2 us per bit) and the 10 ms cycle.
"""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftcnet.errors import CodecError, ConfigurationError, ParameterError
from ftcnet.fieldbus import BusFault, Frame, LockstepBus, stuffed_frame_bits

BIT = 2e-6


def test_arbitration_order_lower_id_first_fifo_for_equal_ids():
    bus = LockstepBus()
    a, b, rx = bus.endpoint("a"), bus.endpoint("b"), bus.endpoint("rx")
    a.send(Frame(0x200, b"\x01"))
    b.send(Frame(0x181, b"\x02"))
    a.send(Frame(0x181, b"\x03"))
    b.send(Frame(0x080, b"\x04"))
    bus.transmit_window(0.0)
    assert [(f.arbitration_id, f.data) for f in rx.drain()] == [
        (0x080, b"\x04"), (0x181, b"\x02"), (0x181, b"\x03"), (0x200, b"\x01")]
    assert [f.arbitration_id for f in a.drain()] == [0x080, 0x181]  # b's frames only


def test_window_starts_when_the_bus_is_free_and_load_is_counted_per_cycle():
    bus = LockstepBus(bitrate=500_000, period_s=0.01)
    a, b = bus.endpoint("a"), bus.endpoint("b")
    f = Frame(0x181, bytes(range(8)))
    n = stuffed_frame_bits(f.arbitration_id, f.data)
    a.send(f)
    end1 = bus.transmit_window(0.0)
    a.send(f)
    end2 = bus.transmit_window(0.0)  # same start time: queued behind the first window
    assert end1 == pytest.approx(n * BIT) and end2 == pytest.approx(2 * n * BIT)
    assert [g.timestamp for g in b.drain()] == pytest.approx([(n - 3) * BIT, (2 * n - 3) * BIT])
    bus.transmit_window(0.02)  # an empty window in cycle 2
    st = bus.stats
    assert st.load_pct_per_cycle == pytest.approx((100 * 2 * n * BIT / 0.01, 0.0, 0.0))
    assert st.frames == 2 and st.overruns == 0 and st.windows == 3


def test_overrun_when_a_window_runs_into_the_next_cycle():
    # the bus saturates: the frames that cannot start before 10 ms wait for the next
    # window; the last one that starts before 10 ms ends after it (an overrun)
    bus = LockstepBus(period_s=0.01)
    a, b = bus.endpoint("a"), bus.endpoint("b")
    frames = [Frame(0x100 + i, b"\xaa" * 8) for i in range(50)]
    lengths = [stuffed_frame_bits(f.arbitration_id, f.data) for f in frames]
    bits = sum(lengths)
    assert bits * BIT > 0.01  # 50 frames of >= 111 bits (11.1 ms) do not fit in 10 ms
    starts = [sum(lengths[:k]) * BIT for k in range(50)]
    fit = sum(1 for t in starts if t < 0.01)
    a.send_all(frames)
    end = bus.transmit_window(0.0)
    assert end == pytest.approx(sum(lengths[:fit]) * BIT) and end > 0.01
    assert len(b.drain()) == fit and bus.queued() == 50 - fit
    assert bus.stats.overruns == 1 and bus.stats.waited == 50 - fit
    assert bus.stats.load_pct_per_cycle[0] == pytest.approx(100 * end / 0.01)
    # the next cycle's window starts late, when the bus is free, with the rest
    end2 = bus.transmit_window(0.01)
    assert end2 == pytest.approx(bits * BIT)
    assert [f.arbitration_id for f in b.drain()] == [0x100 + i for i in range(fit, 50)]


def test_worst_case_stuffing_option():
    bus = LockstepBus(stuffing="worst")
    a, _ = bus.endpoint("a"), bus.endpoint("b")
    a.send(Frame(0x181, bytes(8)))
    assert bus.transmit_window(0.0) == pytest.approx(135 * BIT)


def _traffic(bus, cycles=20):
    eps = [bus.endpoint(n) for n in ("coord", "node1", "node2")]
    for c in range(cycles):
        for i, ep in enumerate(eps):
            ep.send(Frame(0x180 + i, bytes([c, i]) + bytes(6)))
        bus.transmit_window(c * 0.01)
    return {ep.name: ep.drain() for ep in eps}


def test_drop_fault_by_sender():
    bus = LockstepBus(faults=[BusFault("drop", sender="node1")])
    got = _traffic(bus)
    assert all(f.arbitration_id != 0x181 for f in got["coord"] + got["node2"])
    assert bus.stats.dropped == 20 and bus.stats.frames == 60  # dropped frames use the bus


def test_corrupt_fault_flips_exactly_one_bit():
    clean = _traffic(LockstepBus())
    bus = LockstepBus(seed=3, faults=[BusFault("corrupt", probability=0.5, sender="coord")])
    bad = _traffic(bus)
    flips = 0
    for f, g in zip(clean["node1"], bad["node1"], strict=True):
        diff = sum(bin(x ^ y).count("1") for x, y in zip(f.data, g.data, strict=True))
        assert diff in (0, 1) and (diff == 0 or f.arbitration_id == 0x180)
        flips += diff
    assert flips == bus.stats.crc_errors and 0 < flips < 20


def test_delay_fault_moves_a_frame_to_the_next_window():
    bus = LockstepBus(faults=[BusFault("delay", arbitration_ids=frozenset({0x182}),
                                       start_s=0.0, end_s=0.005)])
    a, b = bus.endpoint("a"), bus.endpoint("b")
    a.send(Frame(0x182, b"\x01"))
    a.send(Frame(0x181, b"\x02"))
    bus.transmit_window(0.0)
    assert [f.arbitration_id for f in b.drain()] == [0x181]
    a.send(Frame(0x183, b"\x03"))
    bus.transmit_window(0.01)
    got = b.drain()
    assert [f.arbitration_id for f in got] == [0x182, 0x183]
    assert got[0].timestamp > 0.01 and bus.stats.delayed == 1


def test_silence_and_babble():
    bus = LockstepBus(faults=[
        BusFault("silence", sender="node2", start_s=0.1),
        BusFault("babble", sender="node1", babble_id=0x000, count=45, start_s=0.05,
                 end_s=0.06),
    ])
    got = _traffic(bus)
    coord = got["coord"]
    assert max(f.timestamp for f in coord if f.arbitration_id == 0x182) < 0.1
    babble = [f for f in coord if f.arbitration_id == 0x000]
    # the bus saturates: of the 45 babble frames (>= 45 * 111 bits = 9.99 ms, more with
    # their stuff bits) those that start before the next cycle (50 ms + 10 ms) go out;
    # the others are overwritten by the babbler, and the normal frames of cycle 5,
    # starved (id 0x000 wins every arbitration), wait for the window of cycle 6
    lengths = [stuffed_frame_bits(0, f.data) for f in babble]
    starts = [0.05 + sum(lengths[:k]) * BIT for k in range(len(babble))]
    assert all(t < 0.06 for t in starts) and starts[-1] + lengths[-1] * BIT >= 0.06 - 111 * BIT
    assert 40 <= len(babble) < 45 and all(0.05 < f.timestamp < 0.0605 for f in babble)
    cycle5 = [f for f in coord if 0.05 <= f.timestamp < 0.07]
    assert [f.arbitration_id for f in cycle5[:len(babble)]] == [0] * len(babble)
    assert min(f.timestamp for f in cycle5 if f.arbitration_id) > 0.06
    st = bus.stats
    # the three normal frames of cycle 5 waited, and their successors of cycle 6
    # (same sender and id) overwrote them
    assert st.silenced == 10 and st.babbled == 45 and st.waited == 3 and st.overwritten == 3
    assert st.load_pct_per_cycle[5] > 100.0 and st.overruns == 1


def test_same_seed_same_faults_other_seed_other_faults():
    def run(seed):
        bus = LockstepBus(seed=seed, drop_prob=0.2, corrupt_prob=0.2, delay_prob=0.2)
        return _traffic(bus), bus.stats

    assert run(11) == run(11)
    assert run(11) != run(12)


def test_bad_input_is_rejected():
    bus = LockstepBus()
    a = bus.endpoint("a")
    with pytest.raises(ConfigurationError, match="unique"):
        bus.endpoint("a")
    with pytest.raises(CodecError, match="11-bit id"):
        a.send(Frame(0x800, b""))
    with pytest.raises(CodecError, match="at most 8 data bytes"):
        a.send(Frame(0x100, bytes(9)))
    bus.transmit_window(0.02)
    with pytest.raises(ParameterError, match="t_start_s must not decrease"):
        bus.transmit_window(0.01)
    with pytest.raises(ParameterError, match="bitrate must be > 0"):
        LockstepBus(bitrate=0)
    with pytest.raises(ParameterError, match="drop_prob must be in"):
        LockstepBus(drop_prob=1.5)
    with pytest.raises(TypeError):
        LockstepBus(bitrate_bps=500_000)  # unknown keyword
    with pytest.raises(ParameterError, match="kind must be one of"):
        BusFault("explode")
    with pytest.raises(ParameterError, match="sender must name the babbling endpoint"):
        BusFault("babble")


@settings(max_examples=200, deadline=None)
@given(frames=st.lists(st.tuples(st.integers(0, 2), st.integers(0, 0x7FF),
                                 st.binary(max_size=8)), max_size=25))
def test_random_windows_order_timing_and_load(frames):
    bus = LockstepBus()
    eps = [bus.endpoint(f"e{i}") for i in range(3)]
    listen = bus.endpoint("listener")
    for src, aid, data in frames:
        eps[src].send(Frame(aid, data))
    end = bus.transmit_window(0.0)
    got = listen.drain()
    # lower id first, FIFO (send order) among equal ids
    expected = [f for _, f in sorted(enumerate(frames), key=lambda x: (x[1][1], x[0]))]
    assert [(g.arbitration_id, g.data) for g in got] == [(a, d) for _, a, d in expected]
    bits = 0
    for g in got:
        bits += stuffed_frame_bits(g.arbitration_id, g.data)
        assert g.timestamp == pytest.approx((bits - 3) * BIT, abs=1e-12)
    assert end == pytest.approx(bits * BIT, abs=1e-12)
    assert bus.stats.load_pct_per_cycle[0] == pytest.approx(100 * bits * BIT / 0.01)


def test_drain_polls_an_endpoint_whose_recv_polls():
    # drain() is recv() until None: the base endpoint's queue is all there is, but a
    # subclass whose recv finds more frames (as python-can's polls its bus) is polled
    from ftcnet.fieldbus import Endpoint

    class Polling(Endpoint):
        __slots__ = ("extra",)

        def recv(self) -> Frame | None:
            got = super().recv()
            if got is None and self.extra:
                return self.extra.pop(0)
            return got

    class PollingBus(LockstepBus):
        def _new_endpoint(self, name, index, accept):
            ep = Polling(self, name, index, accept)
            ep.extra = [Frame(0x700, b"\x05")]
            return ep

    bus = PollingBus()
    a, b = bus.endpoint("a"), bus.endpoint("b")
    a.send(Frame(0x181, b"\x01"))
    bus.transmit_window(0.0)
    assert [f.arbitration_id for f in b.drain()] == [0x181, 0x700]
    assert b.drain() == []
    plain = LockstepBus()
    c, d = plain.endpoint("c"), plain.endpoint("d")
    c.send(Frame(0x181, b"\x01"))
    plain.transmit_window(0.0)
    assert [f.arbitration_id for f in d.drain()] == [0x181] and d.drain() == []
