"""The DBC and the compiled codec.

Sources: the message table of docs/interfaces.md and docs/design.md §5 (ids, names,
enums); cantools 45 (``Database.encode_message(strict=True)`` and
``decode_message``) as the independent implementation the fast codec must match
bit for bit.
"""

from __future__ import annotations

import math

import cantools
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from codec_strategies import signal_values
from ftcnet.errors import CodecError, E2EError
from ftcnet.fieldbus import DBC_PATH, Codec, E2ESender, FaultClass, Frame, Mode, NodeState

CODEC = Codec()
DB = cantools.database.load_file(str(DBC_PATH), strict=True)

# docs/interfaces.md, ftcnet.fieldbus: message -> (base id, signals)
TABLE = {
    "SYNC": (0x080, {"cycle"}),
    "EMCY": (0x080, {"fault_code", "fault_class", "node_state"}),
    "CMD": (0x100, {"reference_mm", "mode", "faulty_node", "fault_class", "iteration",
                    "faulty_mask", "sto", "brake", "alive", "crc"}),
    "STATUS": (0x180, {"length_mm", "velocity_mm_s", "voltage_v", "perf_index_mm_s",
                       "alive", "crc"}),
    "COND": (0x200, {"k_mm_s_v", "tau_s", "resistance_ohm", "confidence_pct", "health",
                     "eps_s"}),
    "HEARTBEAT": (0x700, {"node_state"}),
}
# docs/interfaces.md: each message's SecOC cryptographic PDU, its id + 0x10
TABLE.update({f"SEC{b}": (i + 0x10, {"freshness", "mac", "link"}) for b, (i, _s) in
              list(TABLE.items())})
# ranges the design asks for (prompt of issue 4): (low must be <=, high must be >=)
REQUIRED_RANGES = {
    "length_mm": (0.0, 2000.0), "reference_mm": (0.0, 2000.0),
    "velocity_mm_s": (-300.0, 300.0), "voltage_v": (-12.75, 12.75),
    "perf_index_mm_s": (0.0, 4000.0), "k_mm_s_v": (0.0, 50.0), "tau_s": (0.0, 30.0),
    "resistance_ohm": (0.0, 100.0), "confidence_pct": (0.0, 100.0), "eps_s": (0.0, 15.0),
}


def test_message_table_matches_interfaces():
    for spec in CODEC.specs:
        base_id, signals = TABLE[spec.base]
        assert spec.arbitration_id == base_id + (spec.node or 0)
        assert {s.name for s in spec.signals} == signals
        assert spec.dlc <= 8
    names = {s.name for s in CODEC.specs}
    for n in (1, 2, 3):
        for base in ("EMCY", "CMD", "STATUS", "COND", "HEARTBEAT"):
            assert f"{base}_{n}" in names
    assert "SYNC" in names


def test_signal_ranges_and_resolution_cover_the_design():
    for spec in CODEC.specs:
        for s in spec.signals:
            if s.name in REQUIRED_RANGES:
                lo, hi = REQUIRED_RANGES[s.name]
                assert s.minimum <= lo and s.maximum >= hi, (spec.name, s.name)
            if s.name in ("length_mm", "reference_mm"):
                assert s.scale == 0.01  # 0.01 mm, docs/design.md §5


def test_enum_value_tables_match_the_enums():
    enums = {"fault_class": FaultClass, "health": FaultClass, "mode": Mode,
             "node_state": NodeState}
    for msg in DB.messages:
        for sig in msg.signals:
            if sig.name in enums:
                assert {int(k): str(v) for k, v in sig.choices.items()} == {
                    int(m): m.name for m in enums[sig.name]
                }


def _points(s):
    """min, max, one resolution step above min, and the middle, on the raw grid."""
    lo_raw = math.ceil(round((s.minimum - s.offset) / s.scale, 9))
    hi_raw = math.floor(round((s.maximum - s.offset) / s.scale, 9))
    raws = {lo_raw, hi_raw, lo_raw + 1, (lo_raw + hi_raw) // 2}
    return [r * s.scale + s.offset for r in sorted(raws)]


def _valid(spec, values):
    out = {}
    for s in spec.signals:
        out[s.name] = values.get(s.name, s.enum(0) if s.enum else max(s.minimum, 0.0))
    return out


@pytest.mark.parametrize("spec", CODEC.specs, ids=lambda s: s.name)
def test_every_signal_round_trips_at_min_max_and_resolution(spec):
    for s in spec.signals:
        if s.enum is not None:
            points = list(s.enum)
        else:
            points = _points(s)
        for v in points:
            sig = _valid(spec, {s.name: v})
            f = CODEC.encode(spec.base, spec.node, sig)
            got = CODEC.decode(f, check_crc=False).signals[s.name]
            assert abs(got - v) <= abs(s.scale) / 2, (s.name, v, got)
            # and the same bytes as cantools
            assert f.data == DB.encode_message(spec.name, sig, strict=True)


def test_resolution_step_is_distinguishable():
    base = {"length_mm": 1000.0, "velocity_mm_s": 0.0, "voltage_v": 0.0, "perf_index_mm_s": 0}
    a = CODEC.decode(CODEC.encode("STATUS", 1, base)).signals["length_mm"]
    b = CODEC.decode(CODEC.encode("STATUS", 1, {**base, "length_mm": 1000.01})).signals
    assert b["length_mm"] - a == pytest.approx(0.01, abs=1e-9)


@pytest.mark.parametrize("spec", CODEC.specs, ids=lambda s: s.name)
@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_bit_identical_to_cantools_on_random_signals(spec, data):
    values = data.draw(signal_values(spec))
    ours = CODEC.encode(spec.base, spec.node, values)
    theirs = DB.encode_message(spec.name, values, strict=True)
    assert ours.data == theirs
    dec_ours = CODEC.decode(ours, check_crc=False).signals
    dec_theirs = DB.decode_message(spec.name, theirs, decode_choices=False)
    assert dec_ours == dec_theirs
    assert [type(v) is float for v in dec_ours.values()] == [
        type(v) is float for v in dec_theirs.values()
    ]


@settings(max_examples=300, deadline=None)
@given(payload=st.binary(min_size=8, max_size=8))
def test_decode_matches_cantools_on_random_payloads(payload):
    spec = CODEC.spec("COND", 2)
    theirs = DB.decode_message(spec.name, payload, decode_choices=False)
    ok = all(
        spec.signal(k).minimum - 1e-9 <= v <= spec.signal(k).maximum + 1e-9
        and (spec.signal(k).enum is None or v in set(spec.signal(k).enum))
        for k, v in theirs.items()
    )
    if ok:
        assert CODEC.decode(Frame(spec.arbitration_id, payload)).signals == theirs
    else:  # strict: raw values outside a signal's range are rejected
        with pytest.raises(CodecError):
            CODEC.decode(Frame(spec.arbitration_id, payload))


def test_e2e_fields_are_filled_and_checked():
    tx = E2ESender()
    sig = {"length_mm": 812.34, "velocity_mm_s": 12.3, "voltage_v": -4.5,
           "perf_index_mm_s": 77}
    f0 = CODEC.encode("STATUS", 2, sig, e2e=tx)
    f1 = CODEC.encode("STATUS", 2, sig, e2e=tx)
    d0, d1 = CODEC.decode(f0).signals, CODEC.decode(f1).signals
    assert (d0["alive"], d1["alive"]) == (0, 1)
    # cantools agrees on the whole payload, CRC included
    assert DB.encode_message("STATUS_2", d1, strict=True) == f1.data
    bad = Frame(f1.arbitration_id, bytes([f1.data[0] ^ 0x01]) + f1.data[1:])
    with pytest.raises(E2EError, match="crc"):
        CODEC.decode(bad)


@pytest.mark.parametrize(
    ("message", "node", "signals", "match"),
    [
        ("STATUS", 1, {"length_mm": 2000.02, "velocity_mm_s": 0, "voltage_v": 0,
                       "perf_index_mm_s": 0}, r"length_mm must be in \[0, 2000\] mm, got 2000.02"),
        ("STATUS", 1, {"length_mm": -0.5, "velocity_mm_s": 0, "voltage_v": 0,
                       "perf_index_mm_s": 0}, "length_mm must be in"),
        ("STATUS", 1, {"length_mm": math.nan, "velocity_mm_s": 0, "voltage_v": 0,
                       "perf_index_mm_s": 0}, "got nan"),
        ("STATUS", 1, {"length_mm": 1.0, "velocity_mm_s": 0, "voltage_v": 13.0,
                       "perf_index_mm_s": 0}, "voltage_v must be in"),
        ("STATUS", 1, {"length_mm": 1.0, "velocity_mm_s": 0, "voltage_v": 0},
         r"\['perf_index_mm_s'\] are missing"),
        ("STATUS", 1, {"length_mm": 1.0, "velocity_mm_s": 0, "voltage_v": 0,
                       "perf_index_mm_s": 0, "speed": 1}, r"\['speed'\] are not in STATUS_1"),
        ("STATUS", 1, {"length_mm": "1", "velocity_mm_s": 0, "voltage_v": 0,
                       "perf_index_mm_s": 0}, "must be a real number"),
        ("STATUS", 4, {}, r"node must be one of \[1, 2, 3\] for STATUS, got 4"),
        ("SYNC", 1, {"cycle": 1}, "node must be None for SYNC"),
        ("STATE", 1, {}, "message must be one of"),
        ("CMD", 1, {"reference_mm": 1.0, "mode": 5, "faulty_node": 0, "fault_class": 0,
                    "iteration": 0, "faulty_mask": 0, "sto": 0,
                    "brake": 0}, r"mode must be a Mode \(RUN=0"),
        ("COND", 1, {"k_mm_s_v": 9.43, "tau_s": 4.0, "resistance_ohm": 15.5,
                     "confidence_pct": 90, "health": 5, "eps_s": 1.0},
         "health must be a FaultClass"),
    ],
)
def test_strict_encoding_errors_name_the_signal_value_and_rule(message, node, signals, match):
    with pytest.raises(CodecError, match=match):
        CODEC.encode(message, node, signals)


@pytest.mark.parametrize(
    ("frame", "match"),
    [
        (Frame(0x555, bytes(8)), "0x555 is not in the database"),
        (Frame(0x181, bytes(5)), r"STATUS_1 \(0x181\) must have 8 data bytes, got 5"),
        (Frame(0x701, b"\x03"), "node_state must be a NodeState"),
        (Frame(0x201, b"\xff" * 8), "must be in"),
    ],
)
def test_malformed_frames_raise_codec_errors(frame, match):
    with pytest.raises(CodecError, match=match):
        CODEC.decode(frame)


def test_enum_signals_decode_as_their_enums():
    f = CODEC.encode("CMD", 3, {"reference_mm": 500.0, "mode": Mode.SAFE_STOP,
                                "faulty_node": 1, "fault_class": FaultClass.LOCK_IN_PLACE,
                                "iteration": 2, "faulty_mask": 1, "sto": 0, "brake": 1})
    name, node, sig, _ = CODEC.decode(f)
    assert (name, node) == ("CMD", 3)
    assert sig["mode"] is Mode.SAFE_STOP and sig["fault_class"] is FaultClass.LOCK_IN_PLACE


@pytest.mark.parametrize("spec", [s for s in Codec().specs if s.e2e], ids=lambda s: s.name)
@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_decode_shared_after_another_payload_is_a_fresh_decode(spec, data):
    # decode_shared keeps the last payload of each id: after another payload of the id
    # (or one whose CRC byte and alive counter alone differ) the result must be what a
    # codec that never saw the first payload decodes (signals, their order, CRC verdict,
    # or the same error)
    codec = Codec()
    values = data.draw(signal_values(spec))
    first = codec.encode(spec.base, spec.node, values)
    b = bytearray(first.data)
    if data.draw(st.booleans()):  # only CRC and alive changed
        b[0] = data.draw(st.integers(0, 255))
        b[1] = (b[1] & 0xF0) | data.draw(st.integers(0, 15))
    else:
        b = bytearray(data.draw(st.binary(min_size=spec.dlc, max_size=spec.dlc)))
    second = Frame(first.arbitration_id, bytes(b))
    codec.decode_shared(first)

    def outcome(c: Codec) -> object:
        try:
            p = c.decode_shared(second)
        except CodecError as exc:
            return str(exc)
        return [(k, type(v), v) for k, v in p.signals.items()], p.crc_ok, p.name, p.node

    assert outcome(codec) == outcome(Codec())
