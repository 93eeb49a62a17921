"""The rig against the lockstep engine: same scenario and seed, same decisions.

The rig differs from lockstep only in timing: at ``--speed 0`` every cycle waits for
every node, so the frames each part handles per cycle are lockstep's (a node's own
cycle, SYNC to STATUS, sees the peers' STATUS of the previous cycle either way); in
real time a late frame is used a cycle later. The engine's run is the reference (an
independent path: one process, simulated bus); the issue's bounds are J per window
within +-10 % at speed 0, +-20 % at speed 1, and the same detections, isolations and
classes. Timing itself is never asserted: the real-time test checks the structure of
the timing record (every SYNC released, on absolute deadlines).
"""

from __future__ import annotations

import json
import os

import numpy as np
import pyarrow.parquet as pq
import pytest
from rigkit import TRANSPORTS, child_env

from ftcnet.analysis.scoring import scored
from ftcnet.hil.busspec import parse_bus
from ftcnet.hil.rig import RigOptions, run_rig
from ftcnet.sim.engine import run
from ftcnet.sim.scenario import load_scenario

#: paper_fault_paper in 20 s: fault type 1 at 4 s, type 2 at 12 s, three windows.
FAULT20 = [
    "duration_s=20", "faults.0.onset_s=4", "faults.0.end_s=12", "faults.1.onset_s=12",
    'windows=[{name="before", start_s=0.0, end_s=4.0}, '
    '{name="fault1", start_s=4.0, end_s=12.0}, {name="fault2", start_s=12.0, end_s=20.0}]',
]
DECISIONS = ("detection", "isolation", "classification", "safe_stop", "alarm")


def sets(overrides):
    return [a for o in overrides for a in ("--set", o)]


def decisions(events):
    return [(e["kind"], e["node"], e["fault_class"]) for e in events
            if e["kind"] in DECISIONS]


def lockstep(name, overrides):
    sc = load_scenario(name, overrides)
    return scored(run(sc), sc).summary()


def windows_j(summary):
    return {w["name"]: w["J_mm"] for w in summary["metrics"]["windows"]}


def test_virtual_rig_matches_lockstep_bit_for_bit(tmp_path):
    """Threads on python-can's virtual bus at speed 0: the traces are lockstep's."""
    over = ["duration_s=4", "windows=[]"]
    sc = load_scenario("paper_normal", over)
    res = run_rig(sc, RigOptions("paper_normal", over, parse_bus("virtual:agree"),
                                 speed=0.0, status_wait_s=30.0))
    ref = run(sc)
    assert res.hil["complete"], res.hil["error"]
    for col in ("y1_mm", "y2_mm", "y3_mm", "u1_v", "r2_mm", "eps3_s"):
        np.testing.assert_array_equal(res.traces[col], ref.traces[col], err_msg=col)
    assert res.hil["timing"]["cycles"] == sc.n_cycles
    assert res.hil["timing"]["frames_lost"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("bus", TRANSPORTS)
def test_processes_match_lockstep_bit_for_bit_at_speed_0(bus, rig_proc, tmp_path):
    """Every part in its own process, faults and retuning included: lockstep's traces."""
    out = tmp_path / "out"
    rig = rig_proc(["paper_fault_paper", *sets(FAULT20), "--bus", bus, "--speed", "0",
                    "--status-wait", "30", "--out", str(out)])
    code, _stdout, stderr = rig.finish(600)
    assert code == 0, stderr
    tr = pq.read_table(out / "traces.parquet").to_pandas()
    ref = run(load_scenario("paper_fault_paper", FAULT20))
    for col, values in ref.traces.items():
        np.testing.assert_array_equal(tr[col].to_numpy(), values, err_msg=col)


@pytest.mark.slow
@pytest.mark.parametrize("bus", TRANSPORTS)
def test_paper_configuration_agrees_with_lockstep_at_speed_0(bus, plugin_path, rig_proc,
                                                             tmp_path):
    """Two nodes through the benchboard plugin, one simulated, each in its process."""
    out = tmp_path / "out"
    rig = rig_proc(["paper_fault_paper", *sets(FAULT20),
                    "--bus", bus, "--speed", "0", "--status-wait", "30",
                    "--driver", "1=benchboard", "--driver", "2=benchboard",
                    "--out", str(out), "--can-log", "asc", "--json"],
                   env=child_env(plugin_path))
    code, stdout, stderr = rig.finish(600)
    assert code == 0, stderr
    got = json.loads(stdout)
    ref = lockstep("paper_fault_paper", FAULT20)
    assert decisions(got["events"]) == decisions(ref["events"])
    assert decisions(ref["events"])  # the faults were detected, isolated, classified
    jr, jl = windows_j(got), windows_j(ref)
    for name, j in jl.items():
        assert jr[name] == pytest.approx(j, rel=0.10), name
    h = got["hil"]
    assert h["complete"] and h["drivers"] == {"1": "benchboard", "2": "benchboard",
                                              "3": "simulated"}
    n = 2000
    assert h["timing"]["cycles"] == n and h["timing"]["frames_lost"] == 0
    assert {p for p in h["processes"]} == {"node1", "node2", "node3", "coordinator",
                                          "listener", "server"}
    # the results folder of ftcnet run, the full timing record, the listener's CAN log
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["files"]) >= {"traces.parquet", "events.jsonl", "timing.parquet",
                                     "can.asc"}
    timing = pq.read_table(out / "timing.parquet").to_pydict()
    assert len(timing["cycle"]) == n
    from ftcnet.fieldbus.canlog import read_log

    frames = read_log(out / "can.asc")
    assert sum(f.arbitration_id == 0x080 for f in frames) == n  # every SYNC logged


@pytest.mark.slow
@pytest.mark.parametrize("speed", [1.0, 4.0])
@pytest.mark.parametrize("bus", TRANSPORTS)
def test_real_time_rig(bus, speed, rig_proc, tmp_path):
    """5 s of paper_normal paced by SYNC: the record's structure; J at speed 1."""
    over = ["duration_s=5", 'windows=[{name="all", start_s=0.0, end_s=5.0}]']
    out = tmp_path / "out"
    rig = rig_proc(["paper_normal", *sets(over), "--bus", bus,
                    "--speed", repr(speed), "--out", str(out), "--json",
                    # a stall of a loaded test machine is not what this test is about:
                    # 20 cycles before a node holds or is taken as lost
                    "--watchdog", "20", "--lost-after", "20"])
    code, stdout, stderr = rig.finish(600)
    assert code == 0, stderr
    got = json.loads(stdout)
    t = pq.read_table(out / "timing.parquet").to_pandas()
    n, T = 500, 0.01
    assert len(t) == n and got["hil"]["timing"]["cycles"] == n
    # SYNC k is released at or after its deadline, never before; the deadlines are
    # absolute, k T / speed from the first (no drift from chained sleeps)
    late = t["sync_lateness_s"].to_numpy()
    assert np.all(late >= 0.0)
    deadlines = t["release_s"].to_numpy() - late
    np.testing.assert_allclose(deadlines - deadlines[0], np.arange(n) * T / speed,
                               atol=1e-6)
    # every STATUS due accounted for: a latency, or lost
    for node in (1, 2, 3):
        lat = t[f"latency{node}_s"].to_numpy()
        due = t[f"due{node}"].to_numpy()
        assert due.any()
        assert np.all(~due | np.isfinite(lat) | t[f"lost{node}"].to_numpy())
        assert np.all(lat[np.isfinite(lat)] > 0.0)
    if speed == 1.0:
        ref = lockstep("paper_normal", over)
        # The same decisions and J within +-20 % are the claim for a rig that keeps its
        # deadlines: a STATUS that misses one is used a cycle late by the peers'
        # synchronisation term, and on a machine that misses many (a CI machine at load
        # 19 missed enough to raise 26 alarms) the 5 s window's J (about 1.2 mm) moves
        # by more than that. The rig measures its own clock: the figures of a loaded
        # machine are reported, not failed. A few misses are enough on a 2-core CI
        # machine: one run under 15 misses (1 %) gave J 1.598 against 1.216 mm (+31 %),
        # so the comparison needs a rig within 3 misses (0.2 %) of keeping them all.
        misses = got["hil"]["timing"]["deadline_misses"]
        if misses > 0.002 * 3 * n:
            pytest.skip(f"{misses} deadline misses in {3 * n} STATUS frames (machine load "
                        f"{os.getloadavg()[0]:.1f}): J {windows_j(got)['all']:.3f} mm vs "
                        f"lockstep {windows_j(ref)['all']:.3f} mm and "
                        f"{len(decisions(got['events']))} decisions vs "
                        f"{len(decisions(ref['events']))} not compared")
        assert decisions(got["events"]) == decisions(ref["events"])
        assert windows_j(got)["all"] == pytest.approx(windows_j(ref)["all"], rel=0.20)
