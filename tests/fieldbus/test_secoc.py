"""SecOC: CMAC, freshness, pairing, key files (ftcnet.fieldbus.secoc, keys).

Sources: RFC 4493 section 4 (AES-CMAC test vectors, the same as NIST SP 800-38B
appendix D.1); cantools decoding the cryptographic PDUs with ftcnet.dbc; the frame
length formula of Davis et al. 2007 eq. (3) for the bus load of the SEC frames.
"""

from __future__ import annotations

from pathlib import Path

import cantools
import pytest

from ftcnet.errors import ConfigurationError
from ftcnet.fieldbus import DBC_PATH, Codec, Frame, Schedule
from ftcnet.fieldbus.keys import KEY_FILE_ENV, KeyRing, generate_key_file
from ftcnet.fieldbus.secoc import (
    SEC_ID_OFFSET,
    SecOC,
    SecOCReceiver,
    SecOCTransmitter,
    cmac_aes128,
)

RFC4493_KEY = bytes.fromhex("2b7e151628aed2a6abf7158809cf4f3c")
KEYS = KeyRing("test", {s: bytes([i]) * 16 for i, s in
                        enumerate(("COORD", "ACT_1", "ACT_2", "ACT_3"), 1)})
CODEC = Codec()
CMD2 = CODEC.arbitration_id("CMD", 2)


@pytest.mark.parametrize(("msg", "mac"), [
    ("", "bb1d6929e95937287fa37d129b756746"),
    ("6bc1bee22e409f96e93d7e117393172a", "070a16b46b4d4144f79bdd9dd04a287c"),
    ("6bc1bee22e409f96e93d7e117393172aae2d8a571e03ac9c9eb76fac45af8e5130c81c46a35ce411",
     "dfa66747de9ae63030ca32611497c827"),
])
def test_cmac_matches_rfc4493(msg, mac):
    assert cmac_aes128(RFC4493_KEY, bytes.fromhex(msg)).hex() == mac


def _pair(tx, aid=CMD2, data=b"\x11" * 8, t=0.0):
    return tx.protect(Frame(aid, data, t))


def test_mac_is_truncated_cmac_over_id_payload_and_full_freshness():
    secoc = SecOC(KEYS, CODEC.specs)
    tx = SecOCTransmitter(secoc)
    for fv in range(1, 300):
        auth, sec = _pair(tx, data=bytes([fv & 0xFF]) * 8)
    full = cmac_aes128(KEYS.key("COORD"), CMD2.to_bytes(2, "big") + auth.data
                       + (299).to_bytes(4, "big"))
    assert sec.arbitration_id == CMD2 + SEC_ID_OFFSET
    assert sec.data[0] == 299 & 0xFF and sec.data[1:4] == full[:3]
    # cantools reads the same fields from the DBC's SECCMD_2
    db = cantools.database.load_file(str(DBC_PATH))
    sig = db.decode_message(sec.arbitration_id, sec.data)
    assert sig["freshness"] == 299 & 0xFF
    assert sig["mac"] == int.from_bytes(full[:3], "little")
    assert sig["link"] == sec.data[4]


def test_genuine_frames_pass_and_forgeries_never_advance_the_state():
    secoc = SecOC(KEYS, CODEC.specs)
    tx, rx = SecOCTransmitter(secoc), SecOCReceiver(secoc)
    out = []
    for k in range(50):
        auth, sec = _pair(tx, data=bytes([k]) * 8, t=k * 0.01)
        # a forger sends first: the next payload, the expected freshness, a wrong MAC
        forged = Frame(CMD2, bytes([k + 100]) * 8, k * 0.01)
        link = SecOC.link(CMD2, forged.data)
        fake = Frame(CMD2 + 16, bytes([sec.data[0], 1, 2, 3, link]), k * 0.01)
        for f in (forged, auth, fake, sec):
            out += rx.receive(f)
    rx.flush()
    assert [f.data for f in out] == [bytes([k]) * 8 for k in range(50)]
    assert rx.counts["accepted"] == 50 and rx.counts["lost"] == 0
    assert rx.counts["bad_mac"] == 50 and rx.counts["unauthenticated"] == 50


def test_replays_are_rejected_and_named():
    secoc = SecOC(KEYS, CODEC.specs)
    tx, rx = SecOCTransmitter(secoc), SecOCReceiver(secoc)
    seen = [_pair(tx, data=bytes([k]) * 8, t=k * 0.01) for k in range(20)]
    for pair in seen[:10]:
        for f in pair:
            assert rx.receive(f) in ([], [pair[0]])
    for k, (auth, sec) in enumerate(seen[:5]):  # replayed, byte for byte
        t = 0.5 + k * 0.01
        assert rx.receive(auth._replace(timestamp=t)) == []
        assert rx.receive(sec._replace(timestamp=t)) == []
    assert rx.counts["replay"] == 10  # both frames of each of the 5 pairs
    for auth, sec in seen[10:]:  # the genuine sender goes on unhindered
        rx.receive(auth._replace(timestamp=1.0))
        assert rx.receive(sec._replace(timestamp=1.0)) == [auth._replace(timestamp=1.0)]
    assert rx.counts["accepted"] == 20


def test_long_loss_resynchronises_and_counts_the_lost():
    secoc = SecOC(KEYS, CODEC.specs)
    tx, rx = SecOCTransmitter(secoc), SecOCReceiver(secoc)
    # the authentic PDU of frame 1 and the cryptographic PDU of frame 2 (same payload):
    # they verify as frame 2 (freshness 2), frame 1's PDU was lost
    rx.receive(_pair(tx)[0]), rx.receive(_pair(tx)[1])
    for _ in range(300):  # lost on the bus: freshness 3..302
        _pair(tx)
    # 300 frames in 1 s: too far for the counter to have run at 10 ms (2 a period)
    auth, sec = _pair(tx, data=b"\x22" * 8, t=1.0)
    assert rx.receive(auth) == [] and rx.receive(sec) == []
    # 3 s after the last accepted frame: 302 more values are possible, it verifies
    auth, sec = _pair(tx, data=b"\x33" * 8, t=3.0)
    assert rx.receive(auth) == [] and rx.receive(sec) == [auth]
    assert rx.counts["accepted"] == 2 and rx.counts["lost"] == 301


def test_a_mac_collision_cannot_push_the_counter_epochs_ahead():
    """The 24-bit MAC of a replayed CMD_2 (freshness 3928) equals that of the same
    payload at freshness 4696 (found in a 60 s replay run): accepted at 4696 it would
    have locked the sender out for 468 frames. The time bound refuses the jump."""
    secoc = SecOC(KeyRing.load(Path(__file__).resolve().parents[2]
                               / "src/ftcnet/scenarios/keys/test_rig.keys"), CODEC.specs)
    d = bytes.fromhex("2f0c744e01000000")
    assert secoc.mac(CMD2, d, 3928) == secoc.mac(CMD2, d, 4696)
    tx, rx = SecOCTransmitter(secoc), SecOCReceiver(secoc)
    tx._fv[CMD2] = 4226  # sender and receiver 42.26 s into a run
    rx._last[CMD2], rx._t[CMD2] = 4226, 42.25
    for k in range(2):
        auth, sec = _pair(tx, data=bytes([k]) * 8, t=42.26 + 0.01 * k)
        rx.receive(auth), rx.receive(sec)
    assert rx._last[CMD2] == 4228
    old = Frame(CMD2 + 16, bytes((3928 & 0xFF,)) + secoc.mac(CMD2, d, 3928)
                + bytes((SecOC.link(CMD2, d),)), 42.281)
    assert rx.receive(Frame(CMD2, d, 42.281)) == [] and rx.receive(old) == []
    assert rx.counts["replay"] == 2 and rx._last[CMD2] == 4228


def test_a_bit_flip_is_never_accepted():
    secoc = SecOC(KEYS, CODEC.specs)
    tx, rx = SecOCTransmitter(secoc), SecOCReceiver(secoc)
    for bit in range(64 + 40):
        auth, sec = _pair(tx, t=bit * 0.01)
        a, s = bytearray(auth.data), bytearray(sec.data)
        if bit < 64:
            a[bit // 8] ^= 1 << (bit % 8)
        else:
            s[(bit - 64) // 8] ^= 1 << (bit % 8)
        assert rx.receive(Frame(CMD2, bytes(a), auth.timestamp)) == []
        assert rx.receive(Frame(sec.arbitration_id, bytes(s), auth.timestamp)) == []
    rx.flush()
    assert rx.counts["accepted"] == 0 and rx.rejected == 2 * (64 + 40)


def test_other_ids_pass_through():
    rx = SecOCReceiver(SecOC(KEYS, CODEC.specs))
    f = Frame(0x7FF, b"\x01")
    assert rx.receive(f) == [f]


def test_key_files(tmp_path, monkeypatch):
    p = tmp_path / "rig.keys"
    ring = generate_key_file(p, "rig-1")
    assert KeyRing.load(p).keys == ring.keys and len(set(ring.keys.values())) == 4
    assert p.stat().st_mode & 0o077 == 0
    with pytest.raises(ConfigurationError, match="must not exist"):
        generate_key_file(p, "rig-1")
    with pytest.raises(ConfigurationError, match="readable"):
        KeyRing.load(tmp_path / "none.keys")
    bad = tmp_path / "bad.keys"
    bad.write_text('rig = "r"\n[keys]\nCOORD = "00"\n')
    with pytest.raises(ConfigurationError, match="32 hex digits"):
        KeyRing.load(bad)
    bad.write_text("rig = \n")
    with pytest.raises(ConfigurationError, match="TOML"):
        KeyRing.load(bad)
    bad.write_text('rig = "r"\n[keys]\nCOORD = "' + "00" * 16 + '"\n')
    with pytest.raises(ConfigurationError, match="ACT_1"):
        SecOC(KeyRing.load(bad), CODEC.specs)
    monkeypatch.setenv(KEY_FILE_ENV, str(p))
    assert KeyRing.resolve(None).keys == ring.keys


def test_schedule_load_with_secoc_adds_the_sec_frames():
    # Davis et al. 2007 eq. (3): a worst-case stuffed 11-bit frame of n bytes has
    # 8n + 47 + floor((34 + 8n - 1) / 4) bits; SEC frames have 5 bytes
    bits5 = 8 * 5 + 47 + (34 + 40 - 1) // 4
    plain, sec = Schedule.default(), Schedule.default(secoc=True)
    assert len(sec.messages) == 2 * len(plain.messages)
    # every cycle: SYNC, 3 CMD, 3 STATUS; every 10th: 3 COND, 3 HEARTBEAT (EMCY sporadic)
    added = (7 * 10 + 6) * bits5 / 10 / (0.01 * 500_000) * 100
    assert sec.load(500_000).mean_pct == pytest.approx(plain.load(500_000).mean_pct + added)
    assert sec.analyze(500_000).schedulable


def test_shipped_test_key_file_is_labelled():
    p = Path(__file__).resolve().parents[2] / "src/ftcnet/scenarios/keys/test_rig.keys"
    text = p.read_text()
    assert "TEST KEYS ONLY" in text and KeyRing.load(p).test_only
