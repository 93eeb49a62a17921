"""End-to-end protection: CRC-8 SAE J1850, alive counters, staleness.

Sources: the CRC catalogue (Greg Cook, "CRC-8/SAE-J1850": poly 0x1D, init 0xFF,
xorout 0xFF, check 0x4B for "123456789"); the example results of the AUTOSAR
Specification of CRC Routines (SWS_CRCLibrary, CRC8 SAE J1850 table); crccheck's
``Crc8SaeJ1850`` as an independent implementation.
"""

from __future__ import annotations

import pytest
from crccheck.crc import Crc8SaeJ1850
from hypothesis import given, settings
from hypothesis import strategies as st

from ftcnet.fieldbus import (
    Codec,
    E2EReceiver,
    E2ESender,
    E2EStatus,
    Frame,
    crc8_sae_j1850,
    e2e_crc,
)

CODEC = Codec()
STATUS = {"length_mm": 640.0, "velocity_mm_s": -3.2, "voltage_v": 1.25, "perf_index_mm_s": 9}


def test_crc8_check_value():
    assert crc8_sae_j1850(b"123456789") == 0x4B


@pytest.mark.parametrize(
    ("hexdata", "crc"),
    [("00000000", 0x59), ("F20183", 0x37), ("0FAA0055", 0x79), ("00FF5511", 0xB8),
     ("332255AABBCCDDEEFF", 0xCB), ("926B55", 0x8C), ("FFFFFFFF", 0x74)],
)
def test_crc8_autosar_examples(hexdata, crc):
    assert crc8_sae_j1850(bytes.fromhex(hexdata)) == crc


@settings(max_examples=200, deadline=None)
@given(data=st.binary(max_size=16), data_id=st.integers(0, 0x7FF))
def test_crc8_matches_crccheck(data, data_id):
    assert crc8_sae_j1850(data) == Crc8SaeJ1850.calc(data)
    payload = b"\x00" + data[:7]
    expected = Crc8SaeJ1850.calc(bytes([data_id & 0xFF, data_id >> 8]) + payload[1:])
    assert e2e_crc(data_id, payload) == expected


def _status_frames(n, node=1, start=0):
    tx = E2ESender()
    return [CODEC.encode("STATUS", node, STATUS, e2e=tx) for _ in range(start + n)][start:]


def test_counter_runs_0_to_14_and_wraps():
    frames = _status_frames(17)
    alive = [CODEC.decode(f).signals["alive"] for f in frames]
    assert alive == [*range(15), 0, 1]
    rx = E2EReceiver(CODEC)
    statuses = [rx.check(f) for f in frames]
    assert statuses[0] is E2EStatus.INITIAL
    assert set(statuses[1:]) == {E2EStatus.OK}
    assert rx.counters.accepted == 17 and rx.counters.lost == 0


def test_repeated_counter_is_rejected_and_counted():
    f = _status_frames(1)[0]
    rx = E2EReceiver(CODEC)
    assert rx.receive(f) is not None
    assert rx.receive(f) is None
    c = rx.counters
    assert (c.repeated, c.accepted, c.rejected) == (1, 1, 1)


def test_skipped_counters_are_counted_as_lost():
    frames = _status_frames(10)
    rx = E2EReceiver(CODEC)
    kept = [frames[0], frames[1], frames[4], frames[5], frames[9]]  # lose 2, 3, 6, 7, 8
    statuses = [rx.check(f) for f in kept]
    assert statuses == [E2EStatus.INITIAL, E2EStatus.OK, E2EStatus.OK_SOME_LOST,
                        E2EStatus.OK, E2EStatus.OK_SOME_LOST]
    assert rx.counters.lost == 5


def test_stale_after_configured_missed_cycles():
    frames = _status_frames(3)
    aid = frames[0].arbitration_id
    rx = E2EReceiver(CODEC, stale_after_cycles=2)
    assert rx.is_stale(aid)  # nothing received yet
    rx.new_cycle()
    rx.receive(frames[0])
    assert not rx.is_stale(aid)
    rx.new_cycle()  # closes the cycle with a frame: 0 missed
    assert rx.missed_cycles(aid) == 0
    rx.new_cycle()  # a cycle without: 1 missed
    assert not rx.is_stale(aid)
    rx.new_cycle()  # 2 missed -> stale
    assert rx.is_stale(aid) and rx.missed_cycles(aid) == 2
    # the next valid frame re-initialises (no lost count for the outage)
    assert rx.check(frames[2]) is E2EStatus.INITIAL
    assert not rx.is_stale(aid) and rx.counters.lost == 0


@settings(max_examples=300, deadline=None)
@given(bit=st.integers(0, 63), node=st.integers(1, 3), n=st.integers(1, 20))
def test_a_corrupted_frame_never_reaches_the_consumer(bit, node, n):
    frames = _status_frames(n + 1, node)
    rx = E2EReceiver(CODEC)
    for f in frames[:-1]:
        assert rx.receive(f) is not None
    f = frames[-1]
    b = bytearray(f.data)
    b[bit >> 3] ^= 1 << (bit & 7)
    assert rx.receive(Frame(f.arbitration_id, bytes(b))) is None
    c = rx.counters
    assert c.rejected == 1 and c.accepted == n


def test_frame_of_one_message_cannot_pass_as_another():
    f = _status_frames(1, node=1)[0]
    rx = E2EReceiver(CODEC)
    # the same payload under STATUS_2's id fails: the data id is in the CRC
    assert rx.receive(Frame(0x182, f.data)) is None
    assert rx.counters.crc_errors == 1


@pytest.mark.parametrize(
    "frame",
    [Frame(0x181, b"\x00"), Frame(0x181, bytes(9)), Frame(0x7FF, bytes(8)),
     Frame(0x701, b"\x09"), Frame(0x181, b"\x00\x0f" + bytes(6))],
)
def test_malformed_frames_are_counted_not_raised(frame):
    rx = E2EReceiver(CODEC)
    assert rx.receive(frame) is None
    assert rx.counters.malformed == 1


def test_unprotected_messages_pass_and_refresh():
    f = CODEC.encode("HEARTBEAT", 1, {"node_state": 5})
    rx = E2EReceiver(CODEC)
    assert rx.receive(f).signals["node_state"] == 5
    assert rx.receive(f) is not None  # no counter: repeats are fine
    assert not rx.is_stale(f.arbitration_id)


@settings(max_examples=200, deadline=None)
@given(
    ops=st.lists(
        st.tuples(st.sampled_from(["next", "repeat", "skip", "flip", "cycle", "alive15"]),
                  st.integers(0, 63)),
        max_size=60,
    )
)
def test_receive_counts_as_check_does(ops):
    # receive() has the accepted path of check() inline; on any stream of frames
    # (in order, repeated, lost, corrupted, a counter of 15, cycles without frames)
    # both must pass on the same frames, count the same and agree on staleness.
    frames = _status_frames(40)
    aid = frames[0].arbitration_id
    by_receive = E2EReceiver(CODEC, stale_after_cycles=2)
    by_check = E2EReceiver(CODEC, stale_after_cycles=2)
    k = 0
    for op, bit in ops:
        if op == "cycle":
            by_receive.new_cycle()
            by_check.new_cycle()
            continue
        if op == "skip":
            k = min(k + 2, len(frames) - 1)
        elif op == "next":
            k = min(k + 1, len(frames) - 1)
        f = frames[k]
        if op == "flip":
            b = bytearray(f.data)
            b[bit >> 3] ^= 1 << (bit & 7)
            f = Frame(aid, bytes(b))
        elif op == "alive15":
            b = bytearray(f.data)
            b[1] |= 0x0F
            b[0] = e2e_crc(aid, b)
            f = Frame(aid, bytes(b))
        got = by_receive.receive(f)
        try:
            CODEC.decode(f, check_crc=False)
        except Exception:
            by_check.count_malformed()
            accepted = False
        else:
            accepted = by_check.check(f) in {E2EStatus.OK, E2EStatus.INITIAL,
                                             E2EStatus.OK_SOME_LOST}
        assert (got is not None) == accepted
        assert by_receive.counters == by_check.counters
        assert by_receive.is_stale(aid) == by_check.is_stale(aid)
        assert by_receive.missed_cycles(aid) == by_check.missed_cycles(aid)


@settings(max_examples=100, deadline=None)
@given(events=st.lists(st.sampled_from(["cycle", "ok", "skip", "repeat", "corrupt"]),
                       max_size=40))
def test_receive_shared_counts_as_receive_and_shares_the_codec_payload(events):
    # the same sequence of cycles and frames through receive() and receive_shared():
    # the same counts, freshness and values; the shared payload is the codec's own
    frames = _status_frames(60)
    aid = frames[0].arbitration_id
    a, b = E2EReceiver(CODEC, stale_after_cycles=2), E2EReceiver(CODEC, stale_after_cycles=2)
    k = 0
    for ev in events:
        if ev == "cycle":
            a.new_cycle()
            b.new_cycle()
        else:
            if ev == "skip":
                k += 1
            f = frames[k % len(frames)]
            if ev == "corrupt":
                f = Frame(aid, bytes([f.data[0] ^ 1]) + f.data[1:])
            if ev != "repeat":
                k += 1
            da, pb = a.receive(f), b.receive_shared(f)
            assert (da is None) == (pb is None)
            if pb is not None:
                assert da == pb.decoded(f.timestamp)
                assert pb is CODEC.decode_shared(f)
                assert da.signals is not pb.signals
        assert a.counters == b.counters
        assert a.missed_cycles(aid) == b.missed_cycles(aid)
        assert a.is_stale(aid) == b.is_stale(aid)
