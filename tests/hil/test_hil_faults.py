"""Faults of the rig itself, each with real processes and real signals.

Each test starts ``ftcnet hil`` as a process (fixture ``rig_proc``: whatever happens,
every process the rig recorded is ended by pid afterwards), waits for the run to be
under way (a node's trace file has 100 cycles: I/O of the other processes, bounded by
a timeout), then kills one part. What is asserted is structure, never speed: which
part noticed, at which cycle (the timing record and the traces), how each process
ended (its exit code: a part the rig had to kill has a signal's), and that nothing is
left running or bound.
"""

from __future__ import annotations

import json
import os
import signal

import numpy as np
import pyarrow.parquet as pq
import pytest
from rigkit import alive, wait_for

from ftcnet.hil.busspec import port_free
from ftcnet.sim.scenario import load_scenario

pytestmark = pytest.mark.slow

T = 0.01
RUN = ["paper_normal", "--set", "duration_s=6", "--set", "windows=[]", "--speed", "1"]
SCENARIO = load_scenario("paper_normal", ["duration_s=6", "windows=[]"])
#: At speed 0 no wall-clock watchdog can trip on a stall of a loaded test machine (the
#: cycle waits for the nodes): the kill of one part is then the only fault of the run.
#: The loss of a node is counted in releases, so its 3 cycles are the same as at speed 1.
RUN0 = ["paper_normal", "--set", "duration_s=15", "--set", "windows=[]", "--speed", "0",
        "--status-wait", "1"]


def started(rig, node=2, cycles=100):
    pids = rig.pids()
    wait_for(lambda: rig.rows(node) >= cycles or rig.proc.poll() is not None, 120,
             f"node {node} to run {cycles} cycles")
    assert rig.proc.poll() is None
    return pids


def test_node_killed(rig_proc, tmp_path):
    """SIGKILL a node: the coordinator notices on the 3rd missing STATUS, treats it as
    failed (position unknown), stops the others, and the run ends with results (at
    speed 0: the wait for the dead node's STATUS ends each of those cycles)."""
    out = tmp_path / "out"
    rig = rig_proc([*RUN0, "--out", str(out), "--json"])
    pids = started(rig)
    os.kill(pids["node2"], signal.SIGKILL)
    code, stdout, stderr = rig.finish(300)
    assert code == 0, stderr
    got = json.loads(stdout)
    h = got["hil"]
    assert h["complete"] and list(h["nodes_lost"]) == ["2"]
    assert h["processes"]["node2"]["exit_code"] == -signal.SIGKILL
    assert h["processes"]["node1"]["exit_code"] == 0
    assert h["processes"]["node3"]["exit_code"] == 0
    # the last STATUS of node 2 was that of cycle c: cycles c+1, c+2, c+3 missed, and
    # the release of c+4 declares it lost
    timing = pq.read_table(out / "timing.parquet").to_pandas()
    c = int(np.flatnonzero(np.isfinite(timing["latency2_s"].to_numpy()))[-1])
    t_lost = h["nodes_lost"]["2"]
    assert t_lost == pytest.approx((c + 4) * T)
    kinds = [(e["kind"], e["node"]) for e in got["events"] if e["t_s"] == t_lost]
    assert ("alarm", 2) in kinds and ("safe_stop", 2) in kinds
    events = [json.loads(x) for x in (out / "events.jsonl").read_text().splitlines()]
    stop = next(e for e in events if e["kind"] == "safe_stop")
    assert stop["data"]["stopped"] == [1, 3] and stop["fault_class"] == "UNKNOWN"
    tr = pq.read_table(out / "traces.parquet").to_pandas()
    # node 2's columns end where its process did
    assert np.isnan(tr["y2_mm"].to_numpy()[-1])
    # the others hold: from 4 s after the stop (the hold reference is approached with
    # the loop's eps, about 3 s) to the end, their ropes stay put while the reference
    # they followed before moved (paper_normal ramps at 60 mm/s). The kill lands when
    # the test process gets to it: on a loaded machine the rig (speed 0) may be near
    # its end by then, and there is no settled second left to look at.
    settled = max(14.0, t_lost + 4.0)
    if settled > 14.5:
        pytest.skip(f"node 2 lost at {t_lost:.2f} s of 15 s (the kill landed late): "
                    "no settled hold to check")
    last = tr["t_s"] >= settled
    y2 = tr["y2_mm"].to_numpy()
    y2_last = float(y2[np.isfinite(y2)][-1])
    for n in (1, 3):
        y = tr.loc[last, f"y{n}_mm"].to_numpy()
        assert np.ptp(y) < 2.0, n
        # a safe stop near the lost rope's last length (issue 17: within delta, 25 mm)
        assert abs(y[-1] - y2_last) < 25.0, n


def test_coordinator_killed(rig_proc, tmp_path):
    """SIGKILL the coordinator: every node's watchdog (3 cycles without SYNC) holds its
    length and exits cleanly; ftcnet hil exits 1 with the results marked incomplete.

    The kill must come while the coordinator drives the nodes. At speed 1 a loaded
    machine can stall the coordinator right after its first SYNC: the nodes' watchdogs
    then trip on their own, and their hold cycles fill the 100 trace rows that
    :func:`started` waits for (the trace does not tell hold rows from driven ones). Such
    a run (a node with fewer than 2 SYNC-driven cycles, read after the run) is started
    again, up to 3 times."""
    every_pid: list[int] = []
    for attempt in range(3):
        out = tmp_path / f"out{attempt}"
        rig = rig_proc([*RUN, "--out", str(out), "--json"])
        pids = started(rig)
        every_pid += pids.values()
        os.kill(pids["coordinator"], signal.SIGKILL)
        code, stdout, stderr = rig.finish(300)
        files = [rig.work / f"node{n}.json" for n in (1, 2, 3)]
        assert all(f.is_file() for f in files), (code, stderr)
        ends = [json.loads(f.read_text()) for f in files]
        # before[-2] below needs 2 driven cycles (cycle <= last_cycle) per node
        if min(e["last_cycle"] for e in ends) >= 1:
            break
    else:
        pytest.fail("the coordinator stalled before its 2nd SYNC in 3 runs: "
                    f"last SYNC cycles {[e['last_cycle'] for e in ends]}")
    assert code == 1
    assert "incomplete run" in stderr and "coordinator" in stderr
    h = json.loads(stdout)["hil"]
    assert not h["complete"]
    assert json.loads((out / "summary.json").read_text())["hil"]["complete"] is False
    for n in (1, 2, 3):
        assert h["processes"][f"node{n}"]["exit_code"] == 0  # clean, on its own
        end = json.loads((rig.work / f"node{n}.json").read_text())
        assert end["ended"] == "sync_lost"
        assert end["watchdog_s"] == pytest.approx(3 * T)  # 3 cycles at speed 1
        # the node's own timer tripped once, as in lockstep (SmartActuator.tick): the
        # brake, 0 V, EMCY 0x8130. On a loaded machine the coordinator may have lost a
        # STATUS for 3 cycles before the kill and stopped the ropes (SAFE_STOP: the
        # brake on): the timer then finds the node in its safe state and does not trip
        safe = end["safe_at_watchdog"]
        assert safe in ("", "safe_stop", "watchdog"), safe
        trips = end["counters"]["watchdog_trips"] - end["trips_at_watchdog"]
        assert trips == (1 if safe == "" else 0)
        # the hold: cycles run on the node's own clock after the last SYNC, in
        # SAFE_STOP at the length measured then. From the speed v0 it had, a loop of
        # time constants eps (the IMC design) and tau (the winch) travels less than
        # v0 (eps + tau) before it rests; 1 mm more for the sensor's noise
        assert end["mode"] == "SAFE_STOP"
        rows = np.fromfile(rig.work / f"node{n}.trace").reshape(-1, 12)
        last = end["last_cycle"]
        before = rows[rows[:, 0] <= last, 1]
        held = rows[rows[:, 0] > last, 1]
        assert len(held) > 20
        v0 = abs(before[-1] - before[-2]) / T
        a = SCENARIO.actuators[n - 1]
        bound = v0 * (a.eps_s + a.model_tau_s) + 1.0
        assert np.max(np.abs(held - before[-1])) < bound
    assert not any(alive(p) for p in every_pid)


def test_bus_server_killed(rig_proc, tmp_path):
    """SIGKILL the python-can-remote server: every part ends on its own with an error
    naming the bus (exit 1, within the 2 s the rig gives them before it stops them);
    ftcnet hil exits 1 and writes what it gathered, marked incomplete."""
    out = tmp_path / "out"
    rig = rig_proc([*RUN0, "--out", str(out), "--json"])
    pids = started(rig)
    bus = json.loads((rig.work / "rig.json").read_text())["bus"]
    os.kill(pids["server"], signal.SIGKILL)
    code, stdout, stderr = rig.finish(300)
    assert code == 1
    assert "incomplete run" in stderr and bus.split()[-1] in stderr
    h = json.loads(stdout)["hil"]
    assert not h["complete"] and bus.split()[-1] in h["error"]
    for part in ("node1", "node2", "node3", "coordinator"):
        assert h["processes"][part]["exit_code"] == 1, part
    for n in (1, 2, 3):
        end = json.loads((rig.work / f"node{n}.json").read_text())
        assert end["ended"] == "bus_error" and bus.split()[-1] in end["error"]
    assert h["coordinator_ended"] == "bus_error"
    assert 100 <= h["timing"]["cycles"] < 1500  # what was gathered before the bus went
    assert json.loads((out / "summary.json").read_text())["hil"]["complete"] is False
    assert not any(alive(p) for p in pids.values())


def test_ctrl_c(rig_proc):
    """SIGINT to ftcnet hil: every child stops, no orphan, no port left bound. (Also
    where SIGINT came ignored from the parent, as a shell gives it to a command started
    with ``&``: the rig installs Python's handler itself.) The run is 600 s long at
    speed 0, so that a rig that missed the signal fails the test by its timeout rather
    than by finishing first."""
    rig = rig_proc([RUN0[0], "--set", "duration_s=600", *RUN0[3:]],
                   preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    pids = started(rig)
    port = int(json.loads((rig.work / "rig.json").read_text())["bus"].rsplit(":", 1)[1]
               .strip("/"))
    rig.proc.send_signal(signal.SIGINT)
    code, _out, stderr = rig.finish(60)
    assert code == 130, stderr
    assert "interrupted" in stderr
    assert not any(alive(p) for p in pids.values())
    assert port_free(port)
