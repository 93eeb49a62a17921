"""The lockstep bus saturates: queueing behind a babbler, starvation, blocking.

With ``stuffing="worst"`` every frame takes the worst-case length of Davis et al.
(2007) eq. (3): ``34 + 8 s + 13 + floor((34 + 8 s - 1) / 4)`` bits, 135 for 8 data
bytes and 95 for 4; at 500 kbit/s a bit is 2 us. A frame's end-of-frame is 3 bits
(the interframe space) before the end of its slot.
"""

from __future__ import annotations

import math

import pytest

from ftcnet.fieldbus import BusFault, Frame, LockstepBus, worst_case_frame_bits

BIT = 2e-6
T = 0.01


def test_the_closed_forms_used_here():
    assert worst_case_frame_bits(8) == 34 + 64 + 13 + (34 + 64 - 1) // 4 == 135
    assert worst_case_frame_bits(4) == 34 + 32 + 13 + (34 + 32 - 1) // 4 == 95


def test_a_frame_queues_behind_a_higher_priority_flood_for_its_bit_times():
    # 2,000 babble frames/s from t = 0: 20 per 10 ms cycle after the first (due at
    # floor(t * rate) + 1), all of id 0x000, ahead of the SYNC-like 0x080
    bus = LockstepBus(stuffing="worst", period_s=T, faults=[
        BusFault("babble", sender="babbler", babble_id=0x000, rate_hz=2000.0)])
    coord, _, rx = bus.endpoint("coord"), bus.endpoint("babbler"), bus.endpoint("rx")
    got = []
    for c in range(5):
        coord.send(Frame(0x080, bytes(4)))
        bus.transmit_window(c * T)
        got.append([f for f in rx.drain() if f.arbitration_id == 0x080])
    n = [1] + [20] * 4
    for c in range(5):
        (sync,) = got[c]
        expected = c * T + (n[c] * 135 + 95 - 3) * BIT
        assert sync.timestamp == pytest.approx(expected, abs=1e-12)
    assert bus.stats.babbled == sum(n) and bus.stats.waited == 0


def test_a_full_rate_flood_starves_a_lower_priority_id_until_it_ends():
    # the babbler's frames per window are capped at a period of 47-bit frames:
    # ceil(10 ms * 500 kbit/s / 47) = 107, which at 135 bits take 28.9 ms: every window
    # is full, 0x181 never starts before the next cycle, and each new 0x181 overwrites
    # the one waiting; after the flood ends (40 ms) it goes out in the next window
    bus = LockstepBus(stuffing="worst", period_s=T, faults=[
        BusFault("babble", sender="babbler", babble_id=0x000, rate_hz=21_000.0,
                 end_s=0.04)])
    node, _, rx = bus.endpoint("node"), bus.endpoint("babbler"), bus.endpoint("rx")
    assert math.ceil(T * 500_000 / 47) == 107
    seen = []
    bus.transmit_window(0.0)  # the flood's first frame (due at its start)
    for c in range(1, 8):
        node.send(Frame(0x181, bytes([c]) + bytes(7)))
        bus.transmit_window(c * T)
        seen += [(c, f.data[0]) for f in rx.drain() if f.arbitration_id == 0x181]
    # windows 1-3 are flooded; the bus, busy into window 4 by the last babble frame
    # that started before 40 ms, sends the newest 0x181 (of cycle 4) there
    assert seen == [(4, 4), (5, 5), (6, 6), (7, 7)]
    st = bus.stats
    # the 0x181 of cycles 1, 2, 3 each waited once and was overwritten by the next
    assert st.waited == 3 and st.overwritten == 3 and st.load_pct_max > 99.0


def test_a_low_priority_flood_blocks_a_frame_by_at_most_one_frame():
    # the blocking term of the response-time analysis: a frame of higher priority
    # waits at most for the one lower-priority frame already on the wire
    bus = LockstepBus(stuffing="worst", period_s=T, faults=[
        BusFault("babble", sender="babbler", babble_id=0x7FF, rate_hz=21_000.0)])
    node, _, rx = bus.endpoint("node"), bus.endpoint("babbler"), bus.endpoint("rx")
    for c in range(6):
        node.send(Frame(0x181, bytes(8)))
        bus.transmit_window(c * T)
        (f,) = [g for g in rx.drain() if g.arbitration_id == 0x181]
        assert c * T <= f.timestamp - (135 - 3) * BIT <= c * T + 135 * BIT + 1e-12
