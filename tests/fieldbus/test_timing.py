"""CAN frame timing and the response-time analysis.

Sources: ISO 11898-1 frame format as counted by Davis, Burns, Bril and Lukkien (2007),
Real-Time Systems 35:239-272, §2 eq. (3): 47 + 8s bits unstuffed, worst case
34 + 8s + 13 + floor((34 + 8s - 1)/4); CRC catalogue "CRC-15/CAN" check value 0x059E;
a bit-by-bit reference implementation of the CAN bit stream written here from the
standard (independent of the table-driven code); hand-worked fixed points of eqs.
(12)-(15); a discrete-event simulation of non-preemptive fixed-priority arbitration.
"""

from __future__ import annotations

import heapq
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftcnet.errors import ConfigurationError, ParameterError
from ftcnet.fieldbus import (
    RtaMessage,
    Schedule,
    frame_bits,
    response_time_analysis,
    stuffed_frame_bits,
    worst_case_frame_bits,
)
from ftcnet.fieldbus.timing import STUFFED_BITS_BY_DLC, _stuffed_frame_bits_loop, crc15_can


def test_frame_lengths_known_values():
    assert frame_bits(8) == 111
    assert worst_case_frame_bits(8) == 135
    assert frame_bits(0) == 47
    assert worst_case_frame_bits(0) == 55  # 47 + floor(33/4)
    with pytest.raises(ParameterError, match="dlc must be an integer in"):
        frame_bits(9)


def test_crc15_check_value():
    assert crc15_can(b"123456789") == 0x059E


def reference_stuffed_bits(aid: int, data: bytes) -> int:
    """The frame bit by bit: SOF, id, RTR, IDE, r0, DLC, data, CRC-15, then stuffing."""
    bits = [0] + [(aid >> i) & 1 for i in range(10, -1, -1)] + [0, 0, 0]
    bits += [(len(data) >> i) & 1 for i in range(3, -1, -1)]
    for b in data:
        bits += [(b >> i) & 1 for i in range(7, -1, -1)]
    crc = 0
    for x in bits:
        fb = ((crc >> 14) & 1) ^ x
        crc = (crc << 1) & 0x7FFF
        if fb:
            crc ^= 0x4599
    bits += [(crc >> i) & 1 for i in range(14, -1, -1)]
    stuffed, last, run = 0, None, 0
    for x in bits:
        run = run + 1 if x == last else 1
        last = x
        if run == 5:  # insert the complement; it starts a new run
            stuffed += 1
            last, run = 1 - x, 1
    return len(bits) + stuffed + 13


@settings(max_examples=2000, deadline=None)
@given(aid=st.integers(0, 0x7FF), data=st.binary(max_size=8))
def test_exact_stuffing_matches_bitwise_reference(aid, data):
    n = stuffed_frame_bits(aid, data)
    assert n == reference_stuffed_bits(aid, data)
    assert frame_bits(len(data)) <= n <= worst_case_frame_bits(len(data))


@settings(max_examples=3000, deadline=None)
@given(aid=st.integers(0, 0x7FF), data=st.binary(max_size=8) | st.sampled_from(
    [bytes(n) for n in range(9)] + [b"\xff" * n for n in range(9)]))
def test_unrolled_counters_match_the_byte_loop(aid, data):
    # the straight-line counter of each DLC against the table-driven byte loop it replaced
    n = _stuffed_frame_bits_loop(aid, data)
    assert stuffed_frame_bits(aid, data) == n
    assert STUFFED_BITS_BY_DLC[len(data)](aid, bytearray(data)) == n


@given(aid=st.integers(-5, 5000), data=st.binary(min_size=9, max_size=16))
def test_stuffed_bits_of_any_id_and_length_as_before(aid, data):
    # outside CAN 2.0A (ids beyond 11 bits, > 8 bytes) the count is still the loop's
    assert stuffed_frame_bits(aid, data) == _stuffed_frame_bits_loop(aid, data)
    assert stuffed_frame_bits(aid, data[:8]) == _stuffed_frame_bits_loop(aid, data[:8])


def test_all_zero_frame_stuffing_by_hand():
    # id 0, dlc 0: SOF + 11 id + RTR + IDE + r0 + 4 DLC = 19 dominant bits -> a stuff bit
    # after every 4 bits following the first run of 5: 0000 0|1 0000|1 ... gives 4 stuff
    # bits in the 19-bit header (runs of 5, then 4, 4, 4 after each stuff bit).
    hdr_stuff = 1 + (19 - 5) // 4
    assert hdr_stuff == 4
    assert stuffed_frame_bits(0, b"") == reference_stuffed_bits(0, b"")


def test_default_schedule_load_closed_form():
    # per cycle: SYNC (4 B) 95 + 3 CMD (8 B) 3*135 + 3 STATUS (8 B) 3*135 = 905 bits
    # COND cycle adds 3*135 = 405, HEARTBEAT cycle (offset 5) 3*65 = 195.
    sched = Schedule.default(n_nodes=3, period_s=0.01, cond_every=10, heartbeat_every=10)
    load = sched.load(500_000)
    bit = 2e-6
    assert load.per_cycle_pct[1] == pytest.approx(100 * 905 * bit / 0.01)  # 18.1 %
    assert load.per_cycle_pct[0] == pytest.approx(100 * 1310 * bit / 0.01)  # 26.2 %
    assert load.per_cycle_pct[5] == pytest.approx(100 * 1100 * bit / 0.01)  # 22.0 %
    assert load.mean_pct == pytest.approx(100 * 965 * bit / 0.01)  # 19.3 %
    assert load.peak_pct == pytest.approx(26.2)
    assert sched.hyperperiod_cycles == 10
    unstuffed = sched.load(500_000, worst_case=False)
    # unstuffed: SYNC 79 + 3 CMD 3*111 + 3 STATUS 3*111 = 745 bits per cycle
    assert unstuffed.mean_pct == pytest.approx(100 * (10 * 745 + 3 * 111 + 3 * 55)
                                               / 10 * bit / 0.01)


def test_schedule_cycles():
    sched = Schedule.default(n_nodes=2, cond_every=10, heartbeat_every=20)
    assert [m.name for m in sched.due(0)] == ["SYNC", "CMD_1", "CMD_2", "STATUS_1",
                                             "STATUS_2", "COND_1", "COND_2"]
    assert [m.name for m in sched.due(10)][-2:] == ["HEARTBEAT_1", "HEARTBEAT_2"]
    assert sched.is_due("COND", 20) and not sched.is_due("COND", 21)
    assert sched.is_due("HEARTBEAT", 30, node=2) and not sched.is_due("HEARTBEAT", 20)
    assert sched.hyperperiod_cycles == 20
    with pytest.raises(ParameterError, match="heartbeat_offset must be an integer in"):
        Schedule.default(heartbeat_every=10, heartbeat_offset=10)


def test_rta_textbook_example_by_hand():
    # Three messages, C = 1 ms each, T = D = 2.5, 3.5, 3.5 ms, 125 kbit/s (tau = 8 us).
    # A: R = B + C = 2 ms. B: busy period t = 5 ms, Q = 2; q = 0: w = 1 + ceil((w+tau)/2.5)
    # -> 2, R = 3 ms; q = 1: w = 4, R = 4 - 3.5 + 1 = 1.5 ms. C (no blocking): busy period
    # 7 ms, Q = 2; q = 0: w = 2, R = 3 ms; q = 1: w -> 3, 4, 5, 6 (fixed point),
    # R = 6 - 3.5 + 1 = 3.5 ms: the second instance is the worst (Davis et al. §3).
    msgs = [RtaMessage("A", 1, 8, 2.5e-3, 2.5e-3, transmission_s=1e-3),
            RtaMessage("B", 2, 8, 3.5e-3, 3.5e-3, transmission_s=1e-3),
            RtaMessage("C", 3, 8, 3.5e-3, 3.5e-3, transmission_s=1e-3)]
    rep = response_time_analysis(msgs, 125_000)
    a, b, c = rep.results
    assert a.response_s == pytest.approx(2e-3) and a.blocking_s == pytest.approx(1e-3)
    assert (b.busy_period_s, b.instances, b.response_s) == pytest.approx((5e-3, 2, 3e-3))
    assert (c.busy_period_s, c.instances, c.response_s) == pytest.approx((7e-3, 2, 3.5e-3))
    assert rep.schedulable
    assert rep.utilisation == pytest.approx(1 / 2.5 + 2 / 3.5)


def test_rta_overload_is_unschedulable():
    # 8-byte frames at 125 kbit/s take 135 * 8 us = 1.08 ms: utilisation > 1
    msgs = [RtaMessage("A", 1, 8, 2.5e-3, 2.5e-3), RtaMessage("B", 2, 8, 3.5e-3, 3.5e-3),
            RtaMessage("C", 3, 8, 3.5e-3, 3.5e-3)]
    rep = response_time_analysis(msgs, 125_000)
    assert rep.results[0].transmission_s == pytest.approx(1.08e-3)
    assert math.isinf(rep.results[2].response_s) and not rep.schedulable


def test_rta_rejects_duplicate_ids():
    with pytest.raises(ConfigurationError, match="distinct"):
        response_time_analysis([RtaMessage("A", 1, 8, 1e-2, 1e-2),
                                RtaMessage("B", 1, 8, 1e-2, 1e-2)])


def simulate_worst_responses(msgs):
    """Non-preemptive fixed-priority bus, all messages released together at t = 0 and
    periodically after, over two hyperperiods. Returns the max response per id."""
    c = {m.arbitration_id: round(m.transmission_s * 1e9) for m in msgs}
    t = {m.arbitration_id: round(m.period_s * 1e9) for m in msgs}
    horizon = math.lcm(*t.values()) * 2
    releases = [(0, aid) for aid in c]
    heapq.heapify(releases)
    ready = []
    worst = dict.fromkeys(c, 0)
    now = 0
    while releases or ready:
        while releases and releases[0][0] <= now:
            rel, aid = heapq.heappop(releases)
            heapq.heappush(ready, (aid, rel))
            if rel + t[aid] < horizon:
                heapq.heappush(releases, (rel + t[aid], aid))
        if not ready:
            now = releases[0][0]
            continue
        aid, rel = heapq.heappop(ready)
        now += c[aid]
        worst[aid] = max(worst[aid], now - rel)
    return worst


@settings(max_examples=60, deadline=None)
@given(
    periods=st.lists(st.sampled_from([2, 4, 5, 10, 20]), min_size=2, max_size=6),
    cs=st.lists(st.integers(1, 4), min_size=6, max_size=6),
)
def test_rta_bounds_a_simulated_synchronous_release(periods, cs):
    msgs = [RtaMessage(f"m{i}", i + 1, 8, p * 1e-3, p * 1e-3, transmission_s=cs[i] * 1e-4)
            for i, p in enumerate(periods)]
    rep = response_time_analysis(msgs, 500_000)
    if rep.utilisation >= 1.0:
        return
    sim = simulate_worst_responses(msgs)
    for r in rep.results:
        assert sim[r.arbitration_id] <= round(r.response_s * 1e9)
    # the lowest priority has no blocking: the synchronous release is its critical instant
    low = rep.results[-1]
    assert round(low.response_s * 1e9) - sim[low.arbitration_id] <= 2000


def test_default_schedule_meets_every_deadline():
    rep = Schedule.default().analyze(500_000)
    assert rep.schedulable
    # SYNC, the highest priority: blocked by the longest lower frame (8 bytes, 270 us)
    sync = rep.results[0]
    assert sync.transmission_s == pytest.approx(95 * 2e-6)
    assert sync.response_s == pytest.approx((135 + 95) * 2e-6)
    # all frames of the busiest cycle fit before the lowest priority one completes
    hb3 = rep.results[-1]
    assert hb3.response_s <= 0.01
