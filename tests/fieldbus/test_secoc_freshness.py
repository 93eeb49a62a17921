"""SecOC freshness kept across sessions (ftcnet.fieldbus.freshness, docs/design.md §20.6).

The attack: frames recorded in one session under the rig's keys, replayed at the start
of the next. Without a freshness store the new session's receiver takes the first of
them as its sender's first frame, and then every genuine frame below it is a replay (a
lock-out); with the store every recorded frame is at or below the last value the
receiver accepted, and the genuine sender goes on above its reservation.
"""

from __future__ import annotations

import json
import os

import pytest

from ftcnet.errors import ConfigurationError
from ftcnet.fieldbus import Codec, Frame
from ftcnet.fieldbus.freshness import FreshnessStore
from ftcnet.fieldbus.keys import KeyRing
from ftcnet.fieldbus.secoc import SecOC, SecOCReceiver, SecOCTransmitter

KEYS = KeyRing("test", {s: bytes([i]) * 16 for i, s in
                        enumerate(("COORD", "ACT_1", "ACT_2", "ACT_3"), 1)})
CODEC = Codec()
CMD2 = CODEC.arbitration_id("CMD", 2)
T = 0.01


def _session(tx: SecOCTransmitter, rx: SecOCReceiver, n: int, t0: float = 0.0,
             tag: int = 0) -> list[tuple[Frame, Frame]]:
    """n CMD_2 pairs sent by ``tx`` and received by ``rx``; the pairs as sent."""
    sent = []
    for k in range(n):
        auth, sec = tx.protect(Frame(CMD2, bytes([tag, k & 0xFF]) * 4, t0 + k * T))
        sent.append((auth, sec))
        rx.receive(auth)
        assert rx.receive(sec) == [auth]
    return sent


def _replay(rx: SecOCReceiver, pairs: list[tuple[Frame, Frame]], t: float) -> int:
    """Replay ``pairs`` at time ``t``; how many came through."""
    through = 0
    for auth, sec in pairs:
        rx.receive(auth._replace(timestamp=t))
        through += len(rx.receive(sec._replace(timestamp=t)))
    return through


def test_without_a_store_an_earlier_session_replays_and_locks_the_sender_out():
    # the defect the store closes: the same keys, a new session, no state
    secoc = SecOC(KEYS, CODEC.specs)
    old = _session(SecOCTransmitter(secoc), SecOCReceiver(secoc), 300)
    tx, rx = SecOCTransmitter(secoc), SecOCReceiver(secoc)
    assert _replay(rx, old[250:260], 0.0) == 10  # obeyed
    got = 0
    for k in range(20):  # the genuine sender starts at 1: all replays now
        auth, sec = tx.protect(Frame(CMD2, bytes([9, k]) * 4, (k + 1) * T))
        rx.receive(auth)
        got += len(rx.receive(sec))
    assert got == 0 and rx.counts["replay"] == 40


def test_with_a_store_every_recorded_frame_is_a_replay(tmp_path):
    secoc = SecOC(KEYS, CODEC.specs)
    coord, node = tmp_path / "coordinator.json", tmp_path / "node2.json"
    st_tx, st_rx = FreshnessStore(coord, block=100), FreshnessStore(node)
    tx, rx = SecOCTransmitter(secoc, st_tx), SecOCReceiver(secoc, store=st_rx)
    old = _session(tx, rx, 300)
    # blocks of 100 reserved before their first value: 3 writes, the highest 300
    assert st_tx.tx == {CMD2: 300} and st_tx.writes == 3
    rx.flush()  # the session ends: the receiver's last value saved
    assert json.loads(node.read_text())["rx"] == {f"0x{CMD2:03X}": 300}
    # the next session, from the files
    tx2 = SecOCTransmitter(secoc, FreshnessStore(coord, block=100))
    rx2 = SecOCReceiver(secoc, store=FreshnessStore(node))
    assert _replay(rx2, old, 0.0) == 0  # every recorded pair, the last one included
    assert rx2.counts["replay"] == 2 * len(old)
    new = _session(tx2, rx2, 50, t0=0.1, tag=1)  # the genuine sender is not locked out
    assert new[0][1].data[0] == 301 & 0xFF  # it goes on after its reservation
    assert rx2.counts["accepted"] == 50 and rx2.counts["lost"] == 0


def test_a_killed_session_skips_at_most_a_block_and_is_still_heard(tmp_path):
    # SIGKILL: nothing saved at the end. The sender's reservation (a block ahead) and
    # the receiver's periodic save (every save_every_s of frame time) are on disk.
    secoc = SecOC(KEYS, CODEC.specs)
    coord, node = tmp_path / "coordinator.json", tmp_path / "node2.json"
    tx = SecOCTransmitter(secoc, FreshnessStore(coord, block=1024))
    rx = SecOCReceiver(secoc, store=FreshnessStore(node, save_every_s=2.0))
    old = _session(tx, rx, 1100)  # 11 s of frames; no flush: killed
    assert FreshnessStore(coord).tx == {CMD2: 2048}  # the second block reserved
    saved = FreshnessStore(node).rx[CMD2]
    assert saved == 1001  # the last save, at 10 s (saves at 0, 2, ..., 10 s)
    # frames at or below the saved value are replays; the ones after it (the window
    # a kill leaves, at most save_every_s of frames) are not known to be
    rx2 = SecOCReceiver(secoc, store=FreshnessStore(node))
    assert _replay(rx2, old[:saved], 0.0) == 0
    # the genuine sender starts at 2049, 1048 ahead of what the receiver knows: more
    # than the 3 epochs (768 values) of a running session's check, within the 16 of
    # the first frame after a stored value
    tx2 = SecOCTransmitter(secoc, FreshnessStore(coord, block=1024))
    auth, sec = tx2.protect(Frame(CMD2, bytes(8), 20.0))
    assert secoc.mac(CMD2, bytes(auth.data), 2049) == bytes(sec.data[1:4])  # at 2049
    for attempts, heard in ((3, 0), (16, 1)):
        rx2 = SecOCReceiver(secoc, store=FreshnessStore(node), resync_attempts=attempts)
        rx2.receive(auth)
        assert len(rx2.receive(sec)) == heard


def test_a_damaged_store_is_an_error_never_an_empty_state(tmp_path):
    p = tmp_path / "node1.json"
    for text, what in (("{", "cannot be read"), ('{"version": 9}', "not a version-1"),
                       ('{"version": 1, "tx": {"0x181": -1}}', "tx\\[0x181\\]"),
                       ('{"version": 1, "rx": {"4096": 3}}', "11-bit"),
                       ('{"version": 1, "rx": []}', "table")):
        p.write_text(text)
        with pytest.raises(ConfigurationError, match=what):
            FreshnessStore(p)
    with pytest.raises(ConfigurationError, match="block"):
        FreshnessStore(p, block=0)


def test_the_rig_takes_the_freshness_folder_from_the_environment(tmp_path, monkeypatch):
    from ftcnet.hil.secoc_io import FRESHNESS_DIR_ENV, freshness_store, secoc_for
    from ftcnet.sim import load_scenario

    sc = load_scenario("paper_normal", ["duration_s=1"])
    monkeypatch.delenv(FRESHNESS_DIR_ENV, raising=False)
    assert freshness_store("node1") is None
    monkeypatch.setenv(FRESHNESS_DIR_ENV, str(tmp_path / "missing"))
    with pytest.raises(ConfigurationError, match="not a folder"):
        secoc_for(sc, [CMD2], "node2")
    monkeypatch.setenv(FRESHNESS_DIR_ENV, str(tmp_path))
    tx, rx = secoc_for(sc, [CMD2], "coordinator")
    assert tx is not None and rx is not None
    tx.protect(Frame(CMD2, bytes(8), 0.0))
    assert os.listdir(tmp_path) == ["coordinator.freshness.json"]


def test_a_rig_keeps_its_freshness_across_sessions(tmp_path, monkeypatch):
    # the wiring: every part of a virtual rig (threads, speed 0) with
    # FTCNET_SECOC_FRESHNESS_DIR set keeps its file; the second session starts each
    # sender after the first's reservation and is heard throughout (no lock-out), and
    # its traces are the first session's (freshness changes the MACs, not the frames'
    # data)
    from ftcnet.hil.busspec import parse_bus
    from ftcnet.hil.rig import RigOptions, run_rig
    from ftcnet.hil.secoc_io import FRESHNESS_DIR_ENV
    from ftcnet.sim.scenario import load_scenario

    monkeypatch.setenv(FRESHNESS_DIR_ENV, str(tmp_path))
    over = ["duration_s=1", "windows=[]"]
    sc = load_scenario("paper_normal", over)
    runs, reserved = [], []
    for k in range(2):
        res = run_rig(sc, RigOptions("paper_normal", over, parse_bus(f"virtual:fv{k}"),
                                     speed=0.0, status_wait_s=30.0))
        assert res.hil["complete"], res.hil["error"]
        assert res.hil["timing"]["frames_lost"] == 0
        runs.append(res)
        files = sorted(os.listdir(tmp_path))
        assert files == [f"{p}.freshness.json" for p in
                         ("coordinator", "node1", "node2", "node3")]
        doc = json.loads((tmp_path / "coordinator.freshness.json").read_text())
        reserved.append(doc["tx"][f"0x{CODEC.arbitration_id('SYNC'):03X}"])
        # node 1's receiver saved the last SYNC it accepted: the 100th of the session,
        # 100, then 1124 (the second session's SYNCs are 1025-1124)
        node1 = json.loads((tmp_path / "node1.freshness.json").read_text())
        assert node1["rx"][f"0x{CODEC.arbitration_id('SYNC'):03X}"] == [100, 1124][k]
    assert reserved == [1024, 2048]  # one block a session for 100 SYNCs
    for col in ("y1_mm", "y2_mm", "y3_mm", "u2_v"):
        assert (runs[1].traces[col] == runs[0].traces[col]).all(), col
