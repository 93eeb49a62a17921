"""Attacks on the bus as scenario entries, against SecOC (ftcnet.sim.attacks, §20).

The reference for every attack is the attack-free run of the same scenario and seed:
with SecOC, no forged or replayed frame may reach a node or the coordinator, so the
trajectory must be the attack-free one bit for bit (0 genuine frames lost, no wrong
isolation, the same spread), and every attack frame must be counted as rejected.
Without SecOC the issue's defect must reproduce (a forged CMD_2 with reference
1500 mm and counter + 1 is obeyed and the genuine CMDs are rejected as repeats).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from ftcnet.cli import main
from ftcnet.sim import load_scenario
from ftcnet.sim.engine import Engine
from ftcnet.sim.scenario import Scenario

DURATION = ["duration_s=20"]
FORGE_CMD2 = ('bus.attacks=[{kind="forge", message="CMD_2", start_s=5.0, end_s=15.0, '
              'signals={reference_mm=1500.0}}]')


def _run(overrides, secoc=True):
    sc = load_scenario("paper_normal", [*DURATION, *overrides])
    if not secoc:
        d = sc.model_dump(mode="json")
        d["bus"]["secoc"] = None
        sc = Scenario.from_mapping(d)
    eng = Engine(sc)
    return eng, eng.run()


@pytest.fixture(scope="module")
def clean():
    return _run([])


def _same_traces(a, b):
    return all(np.array_equal(a.traces[k], b.traces[k], equal_nan=True) for k in a.traces)


def test_forged_cmd_is_obeyed_without_secoc(clean):
    """The defect of issue 17 item 1, reproduced: E2E alone is no authentication."""
    eng, res = _run([FORGE_CMD2], secoc=False)
    _, ref = clean
    # the genuine CMD_2 frames carry the counter the forger already used: repeats
    assert eng.nodes[1].counters["cmd_rejected"] >= 900
    r2 = res.traces["r2_mm"][(res.traces["t_s"] >= 6) & (res.traces["t_s"] < 15)]
    assert np.allclose(r2, 1500.0)  # node 2 follows the forger's reference
    spread = np.ptp(np.c_[[res.traces[f"y{n}_mm"] for n in (1, 2, 3)]], axis=0).max()
    spread0 = np.ptp(np.c_[[ref.traces[f"y{n}_mm"] for n in (1, 2, 3)]], axis=0).max()
    assert spread > spread0 + 50.0
    assert any(e.kind == "isolation" and e.node == 2 for e in res.events)


ATTACKS = {
    "forge_cmd2": FORGE_CMD2,
    "forge_cmd2_no_mac": FORGE_CMD2.replace("}}]", "}, mac=\"none\"}]"),
    "forge_status1": ('bus.attacks=[{kind="forge", message="STATUS_1", start_s=2.0, '
                      'end_s=18.0, signals={length_mm=1400.0, perf_index_mm_s=4000.0}}]'),
    "forge_heartbeat2": ('bus.attacks=[{kind="forge", message="HEARTBEAT_2", start_s=1.0, '
                         'end_s=19.0, signals={node_state=4}}]'),
    "forge_sync": ('bus.attacks=[{kind="forge", message="SYNC", start_s=1.0, end_s=10.0, '
                   'signals={cycle=99999}}]'),
    "replay_cmd2": ('bus.attacks=[{kind="replay", message="CMD_2", start_s=5.0, '
                    'end_s=15.0, lag_s=3.0}]'),
    "replay_status3": ('bus.attacks=[{kind="replay", message="STATUS_3", start_s=5.0, '
                       'end_s=15.0, lag_s=0.5}]'),
    "flood_status1": ('bus.attacks=[{kind="flood", message="STATUS_1", start_s=5.0, '
                      'end_s=10.0, rate=5}]'),
    "counter_steal_cmd1": ('bus.attacks=[{kind="counter-steal", message="CMD_1", '
                           'start_s=5.0, end_s=15.0, skip=1}]'),
    "counter_steal_status2": ('bus.attacks=[{kind="counter-steal", message="STATUS_2", '
                              'start_s=5.0, end_s=15.0, skip=3}]'),
}


@pytest.mark.parametrize("name", list(ATTACKS))
def test_secoc_rejects_every_attack_frame_and_loses_no_genuine_one(clean, name):
    eng0, ref = clean
    eng, res = _run([ATTACKS[name]])
    sec, sec0 = res.bus.security, ref.bus.security
    assert sec is not None and sec0 is not None
    sent = sec["attack_frames"]
    assert sent > 0
    # 0 genuine frames lost: every receiver accepted exactly the attack-free frames
    assert sec["accepted"] == sec0["accepted"] and sec["lost"] == sec0["lost"] == 0
    # 100 % of the attack frames rejected: each reached its receivers and none passed
    rejected = sum(sec[r] for r in ("bad_mac", "replay", "unauthenticated", "unpaired"))
    assert rejected >= sent
    # the trajectory is the attack-free one, bit for bit: no wrong isolation, same spread
    assert _same_traces(res, ref)
    assert [e for e in res.events if e.kind != "security"] == [
        e for e in ref.events if e.kind != "security"]
    # nothing forged reached the E2E layer: no genuine frame was taken for a repeat
    for n0, n1 in zip(eng0.nodes, eng.nodes, strict=True):
        assert n1.counters == n0.counters
    assert any(e.kind == "security" for e in res.events)


def test_replays_are_named_replays():
    _, res = _run([ATTACKS["replay_cmd2"]])
    sec = res.bus.security
    # one node consumes CMD_2: both frames of every replayed pair are named replays
    assert sec["replay"] == sec["attack_frames"]


def test_heartbeat_bit_flips_raise_no_alarm_with_secoc():
    # a "left OPERATIONAL" alarm only for a node that really left it: its own
    # watchdog's trip (a SYNC and CMD pair lost to corruption 3 cycles in a row), at
    # most one per trip; never for a bit-flipped HEARTBEAT
    eng, res = _run(["bus.corrupt_prob=0.1"])
    alarms = [e for e in res.events if e.kind == "alarm"
              and "left OPERATIONAL" in str(e.data.get("reason", ""))]
    for node in (1, 2, 3):
        trips = eng.nodes[node - 1].counters["watchdog_trips"]
        assert sum(e.node == node for e in alarms) <= trips
    assert all("(STOPPED)" in e.data["reason"] for e in alarms)
    assert res.bus.crc_errors > 0 and res.bus.security["bad_mac"] + \
        res.bus.security["unauthenticated"] + res.bus.security["unpaired"] > 0


def test_an_attack_is_a_plain_ftcnet_run(tmp_path, capsys):
    src = load_scenario("paper_normal").model_dump(mode="json")
    text = (tmp_path / "a.toml")
    from importlib import resources
    base = (resources.files("ftcnet") / "scenarios" / "paper_normal.toml").read_text()
    text.write_text(base.replace('key_file = "keys/test_rig.keys"',
                                 f'key_file = "{src["bus"]["secoc"]["key_file"]}"')
                    + '\n[[bus.attacks]]\nkind = "forge"\nmessage = "CMD_2"\nstart_s = 2.0\n'
                      'end_s = 4.0\nsignals = {reference_mm = 1500.0}\n')
    out = tmp_path / "out"
    assert main(["run", str(text), "--set", "duration_s=5", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    sec = summary["bus"]["security"]
    assert sec["attack_frames"] == 400 and sec["unauthenticated"] == 200
    assert sec["bad_mac"] == 200
    capsys.readouterr()


def test_a_missing_key_file_is_exit_2(tmp_path, capsys, monkeypatch):
    assert main(["run", "paper_normal", "--set", "duration_s=1", "--set",
                 f'bus.secoc.key_file="{tmp_path / "none.keys"}"',
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "key_file" in err[0] and "readable" in err[0]
    monkeypatch.setenv("FTCNET_SECOC_KEY_FILE", str(tmp_path / "env.keys"))
    assert main(["validate", "paper_normal"]) == 2
    assert "FTCNET_SECOC_KEY_FILE" in capsys.readouterr().err


def test_log_decode_reports_mac_failures(tmp_path, capsys):
    from importlib import resources

    keys = str(resources.files("ftcnet") / "scenarios" / "keys" / "test_rig.keys")
    out = tmp_path / "run"
    assert main(["run", "paper_normal", "--set", "duration_s=1", "--set",
                 'outputs.can_log="asc"', "--out", str(out)]) == 0
    capsys.readouterr()
    log = out / "can.asc"
    assert main(["log", "decode", str(log), "--key-file", keys, "--json"]) == 0
    clean = json.loads(capsys.readouterr().out)["damage"]
    assert clean["secoc_checked"] and clean["mac_failures"] == 0 and clean["clean"]
    # flip the last bit of the MAC of the second SECCMD_2 (id 0x112): that frame's pair
    # is rejected (its MAC fits no payload), nothing else
    lines = log.read_text().splitlines()
    idx = [i for i, ln in enumerate(lines) if ln.split()[2:3] == ["112"]][1]
    fields = lines[idx].split()
    fields[8] = f"{int(fields[8], 16) ^ 1:02X}"  # payload byte 2: a MAC byte
    lines[idx] = " ".join(fields)
    bad = tmp_path / "bad.asc"
    bad.write_text("\n".join(lines) + "\n")
    assert main(["log", "decode", str(bad), "--key-file", keys, "--json", "--strict"]) == 2
    dmg = json.loads(capsys.readouterr().out)["damage"]
    assert dmg["mac_failures"] == 2
    assert sorted(e["reason"] for e in dmg["secoc"]) == ["bad_mac", "unauthenticated"]
