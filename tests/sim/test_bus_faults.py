"""Bus faults of the scenario (``[[bus.faults]]``) and the watchdogs that handle them.

The numbers come from the rules: a node is silent for ``watchdog_cycles`` = 3 cycles
(its frames of cycles k, k+1, k+2 missing) when the coordinator opens cycle k+3; it is
failed for good at the status timeout, ``status_timeout_s`` / T = 10 cycles; a node
hears no SYNC or CMD in its ``cmd_timeout_cycles`` = 3rd period without them (cycles
k, k+1, k+2: it trips at k+2, docs/design.md §19.5). The spread after a stop is against
``delta_mm``.
"""

from __future__ import annotations

import numpy as np
import pytest

from ftcnet.errors import ScenarioError
from ftcnet.fieldbus.enums import Mode
from ftcnet.sim import load_scenario
from ftcnet.sim.engine import Engine

T = 0.01
ONSET = 5.0
SHORT = ("duration_s=7",)


def _run(*faults: str, extra: tuple[str, ...] = (), keep_can_log: bool = False):
    sc = load_scenario("paper_normal", (*SHORT, *extra, f"bus.faults=[{','.join(faults)}]"))
    eng = Engine(sc, keep_can_log=keep_can_log)
    return sc, eng, eng.run()


def _lengths(res) -> np.ndarray:
    return np.vstack([res.traces[f"y{k}_mm"] for k in (1, 2, 3)])


def _cycle(t_s: float) -> int:
    return round(t_s / T)


def test_a_silent_node_is_held_in_3_cycles_and_failed_at_the_status_timeout():
    sc, _, res = _run(f'{{kind="silence",sender="node2",start_s={ONSET}}}')
    k = _cycle(ONSET)
    held = [e for e in res.events if e.kind == "alarm" and e.node == 2
            and "silent for 3 cycles: the reference stopping" in e.data.get("reason", "")]
    assert [_cycle(e.t_s) for e in held] == [k + 3]
    iso = [e for e in res.events if e.kind == "isolation"]
    # failed (class UNKNOWN, evidence watchdog), never a loss of effectiveness
    assert [(e.node, e.data["evidence"], _cycle(e.t_s)) for e in iso] == [(2, "watchdog", k + 10)]
    assert all(e.kind != "classification" or e.fault_class.name == "UNKNOWN"
               for e in res.events)
    # the others stop near the silent rope's last length: within delta of it
    y = _lengths(res)
    t = res.traces["t_s"]
    last2 = y[1, t < ONSET][-1]
    after = t >= ONSET + 0.5
    assert np.max(np.abs(y[[0, 2]][:, after] - last2)) < sc.coordinator.delta_mm
    assert np.ptp(y[[0, 2]][:, t >= ONSET + 1.0], axis=1).max() < 1.0  # they stand


def test_a_silent_coordinator_puts_every_node_in_its_safe_state_in_3_cycles():
    sc, eng, res = _run(f'{{kind="silence",sender="coordinator",start_s={ONSET}}}')
    k = _cycle(ONSET)
    t = res.traces["t_s"]
    for n, node in enumerate(eng.nodes, 1):
        assert node.counters["watchdog_trips"] == 1
        assert node.safe_state == (False, True, "watchdog")
        u = res.traces[f"u{n}_v"]
        # the trace row of cycle k+1 is the last with the drive on: 0 V from k+2
        assert np.all(u[t >= (k + 2) * T - 1e-9] == 0.0) and u[k + 1] != 0.0
    y = _lengths(res)
    after = y[:, t >= (k + 3) * T - 1e-9]
    assert np.all(np.ptp(after, axis=1) == 0.0)  # the brakes hold
    assert np.max(after.max(0) - after.min(0)) <= sc.coordinator.delta_mm


def test_a_high_priority_babbler_starves_the_schedule_and_is_stopped():
    sc, eng, res = _run(f'{{kind="babble",sender="node1",start_s={ONSET},babble_id=0,'
                        f'rate_hz=21000.0}}', keep_can_log=True)
    k = _cycle(ONSET)
    log = res.can_log
    assert log is not None
    # from the first full cycle of the flood (k+1) no SYNC (0x080) reaches the bus
    sync_t = [t for t, aid, _ in log if aid == 0x080]
    assert max(sync_t) < (k + 1) * T
    assert all(n.counters["watchdog_trips"] == 1 for n in eng.nodes)
    # the flood's first full cycle is k+1; 3 cycles of it are seen at k+4
    alarm = [e for e in res.events
             if e.kind == "alarm" and "bus babbling" in e.data.get("reason", "")]
    assert [_cycle(e.t_s) for e in alarm] == [k + 4] and "above" in alarm[0].data["reason"]
    stop = [e for e in res.events if e.kind == "safe_stop"]
    assert stop and _cycle(stop[0].t_s) == k + 4
    # the safe stop lasts: SAFE_STOP to the end (never a hold by control), every rope
    # on its brake (here the flood also silences every node, whose status timeout
    # latches it too; tests/coordinator/test_coordinator.py pins bus_babbling's own)
    assert [eng.coordinator.command(n)[1] for n in (1, 2, 3)] == [Mode.SAFE_STOP] * 3
    assert all(n.safe_state[1] for n in eng.nodes)
    y = _lengths(res)
    t = res.traces["t_s"]
    assert np.max(np.ptp(y[:, t >= ONSET + 0.1], axis=0)) <= sc.coordinator.delta_mm
    assert eng.bus.stats.waited > 0 and eng.bus.stats.load_pct_max > 99.0


def test_a_low_priority_babbler_is_an_alarm_and_the_schedule_runs_on():
    _, eng, res = _run(f'{{kind="babble",sender="node1",start_s={ONSET},babble_id=2047,'
                        f'rate_hz=21000.0}}')
    alarm = [e for e in res.events
             if e.kind == "alarm" and "bus babbling" in e.data.get("reason", "")]
    assert len(alarm) == 1 and "below" in alarm[0].data["reason"]
    assert not [e for e in res.events if e.kind in ("safe_stop", "isolation")]
    assert all(n.counters["watchdog_trips"] == 0 for n in eng.nodes)
    assert eng.coordinator.watchdog_holds == 0
    # every STATUS of the schedule still arrives (the flood, below it, only blocks a
    # frame by one frame): no status timeout, no cycle of a node without its STATUS
    assert not [e for e in res.events if e.data.get("reason") == "status timeout"]
    assert all(v.missed_cycles == 0 for v in eng.coordinator.views)
    assert eng.bus.stats.babbled > 100 * 100


def test_a_babbling_run_is_deterministic():
    spec = f'{{kind="babble",sender="node3",start_s={ONSET},babble_id=0x100,rate_hz=5000.0}}'
    a = _run(spec)[2]
    b = _run(spec)[2]
    for name, col in a.traces.items():
        assert np.array_equal(col, b.traces[name], equal_nan=True), name
    assert a.bus == b.bus and [e.t_s for e in a.events] == [e.t_s for e in b.events]


def test_corruption_at_10_percent_trips_no_watchdog():
    # a corrupted frame fails its E2E check but shows the node's transmitter works:
    # a sign of life (AUTOSAR E2E: ERROR, not NO NEW DATA); no watchdog may trip
    sc = load_scenario("paper_normal", ("duration_s=20", "bus.corrupt_prob=0.1", "seed=3"))
    eng = Engine(sc)
    res = eng.run()
    assert res.bus.crc_errors > 0.09 * res.bus.frames
    assert eng.coordinator.watchdog_holds == 0
    assert all(n.counters["watchdog_trips"] == 0 for n in eng.nodes)
    assert not [e for e in res.events if "silent" in e.data.get("reason", "")]
    # (a corrupted EMCY or HEARTBEAT, unprotected in this database, can still raise a
    # false diagnosis: the authentication of every frame is issue 17's item 1)


def test_a_watchdog_trip_on_a_lossy_bus_stops_every_rope_and_raises_no_alarm():
    # 10 % frame loss, SecOC pairs: a node hears neither SYNC nor CMD for 3 periods and
    # brakes. Its rope loses its 60 mm/s, which the winch (tau 4 s) takes seconds to
    # regain: driving on, the others pulled 65 mm ahead (seed 777 before the nodes'
    # own clock, node 3 at 9.79 s: spread 69.6 mm), the coordinator detected it and
    # isolated the node (UNKNOWN, then loss of effectiveness), a false alarm. Now the
    # node's HEARTBEAT in STOPPED pauses every rope (SAFE_STOP) until it is OPERATIONAL
    # again, and the spread stays below delta. Seed 792: node 2 at 7.44 s.
    sc = load_scenario("paper_normal", ("duration_s=13", "seed=792", "windows=[]",
                                        "bus.drop_prob=0.1"))
    eng = Engine(sc)
    res = eng.run()
    trips = [n.counters["watchdog_trips"] for n in eng.nodes]
    assert trips[1] >= 1, f"no watchdog trip of node 2 to test ({trips}): pick another seed"
    assert eng.coordinator.watchdog_pauses == sum(trips)
    assert [e for e in res.events if e.kind in ("detection", "isolation", "diagnosis")] == []
    y = _lengths(res)
    t = res.traces["t_s"]
    assert np.ptp(y[:, t > 7.0], axis=0).max() < 0.5 * sc.coordinator.delta_mm


@pytest.mark.parametrize(("override", "message"), [
    ('bus.faults=[{kind="silence"}]', "sender must name the silence endpoint"),
    ('bus.faults=[{kind="babble",sender="node1",rate_hz=1e6}]', "rate_hz"),
    ('bus.faults=[{kind="silence",sender="node4"}]', "sender"),
    ('bus.faults=[{kind="silence",sender="node1",start_s="3"}]', "start_s"),
    ('bus.faults=[{kind="drop",probability=true}]', "probability"),
    ('bus.faults=[{kind="drop",ids=[2048]}]', "ids"),
    ('bus.faults=[{kind="silence",sender="node1",start_s=7.0}]', "must be < duration_s"),
    ('bus.faults=[{kind="silence",sender="node1",start_s=3.0,end_s=2.0}]', "end_s"),
    ('bus.faults=[{kind="explode",sender="node1"}]', "kind"),
])
def test_bus_fault_rules_are_checked(override, message):
    with pytest.raises(ScenarioError, match=message):
        load_scenario("paper_normal", (*SHORT, override))


def test_a_lost_emcy_is_not_a_lost_diagnosis():
    # The node's EMCY (and its SecOC PDU) lost: before its copies (NodeConfig.
    # emcy_copies, one with each of the next CONDs) the coordinator never heard the
    # node's diagnosis of fault 1 (seed 2 of Table 2 at 10 % loss: no `diagnosis`,
    # the paper's strategy idle until the spread reached delta, J +344 %). Now it is
    # heard with the next COND, at most cond_every = 10 periods later (docs/design.md
    # §19.6).
    base = ("duration_s=33", "windows=[]")

    def diagnoses(extra: tuple[str, ...]) -> list[float]:
        res = Engine(load_scenario("paper_fault_paper", (*base, *extra))).run()
        return [e.t_s for e in res.events if e.kind == "diagnosis" and e.node == 1]

    (t_diag,) = diagnoses(())
    ids = "[129, 145]"  # EMCY_1 and SECEMCY_1 (ftcnet.dbc)
    lost = diagnoses((f"bus.faults=[{{kind=\"drop\",ids={ids},start_s={t_diag - 0.005},"
                      f"end_s={t_diag + 0.005}}}]",))
    assert len(lost) == 1 and t_diag + 0.5 * T < lost[0] < t_diag + 10.5 * T


def test_a_late_cmd_is_no_lost_sync():
    # A CMD held back to the next window reaches the nodes in the next period, before
    # that period's SYNC: it was sent in the period before, so it says nothing of this
    # SYNC, and the node waits for it (review of the own clock, docs/design.md §19.6:
    # taken for a lost SYNC, it ran 882 cycles on the own clock in 30 s and the SYNC
    # behind it was ignored). Every SYNC arrives here: no cycle on the own clock.
    _, eng, _ = _run('{kind="delay",probability=0.1,ids=[257,258,259]}',
                        extra=("duration_s=20",))
    assert eng.bus.stats.delayed > 100  # CMDs held back to the next window
    for node in eng.nodes:
        assert node.counters["own_clock_cycles"] == 0
        assert node.counters["sync_ignored"] == 0
