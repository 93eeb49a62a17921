"""The lockstep engine: determinism, bus accounting, events, and the loop physics.

Sources of the expected numbers:

- frame counts: the schedule of docs/design.md §5 (SYNC, 3 CMD and 3 STATUS every 10 ms
  cycle; COND and HEARTBEAT of each node every 100 ms);
- bus load bounds: CAN 2.0A frame length 44 + 8 DLC bits without stuffing and
  44 + 8 DLC + floor((34 + 8 DLC - 1) / 4) with worst-case stuffing, plus the 3-bit
  interframe space (Davis, Burns, Bril, Lukkien, "Controller Area Network (CAN)
  schedulability analysis: refuted, revisited and revised", Real-Time Systems 2007,
  eq. 2), with the DLCs read from the DBC by cantools;
- the closed loop: python-control's ``input_output_response`` on the same saturated
  IMC-PD loop (eq. 9-10 with the reference prefilter of the node) around the winch's
  k / (s (tau s + 1)) plus its gravity load, the physics taken from ftcnet.plant.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ftcnet.sim.engine import TRACE_NODE_FIELDS, Engine, run
from ftcnet.sim.result import Result
from ftcnet.sim.scenario import Scenario, load_scenario, shipped_scenarios

SHIPPED = sorted(shipped_scenarios())


def _short(name: str, after_s: float = 8.0, bus: dict[str, float] | None = None) -> Scenario:
    """A shipped scenario cut to ``after_s`` past its first fault (8 s if it has none),
    with ``bus`` overriding fields of its ``[bus]`` table.

    The first fault's detection and response happen within that time; later faults
    are dropped with the rest of the run.
    """
    data = tomllib.loads(shipped_scenarios()[name].read_text())
    if bus:
        data.setdefault("bus", {}).update(bus)
    onsets = [f["onset_s"] for f in data.get("faults", [])]
    dur = min(data["duration_s"], (min(onsets) + after_s) if onsets else 8.0)
    data["duration_s"] = dur
    data["windows"] = []
    data["faults"] = [f for f in data.get("faults", []) if f["onset_s"] < dur]
    for f in data["faults"]:
        if f.get("end_s") is not None and f["end_s"] > dur:
            del f["end_s"]
    return Scenario.from_mapping(data, name)


def _assert_identical(sc: Scenario) -> Result:
    a = Engine(sc).run()
    b = Engine(sc).run()
    assert sorted(a.traces) == sorted(b.traces)
    for key in a.traces:
        assert a.traces[key].tobytes() == b.traces[key].tobytes(), key
    assert [e.to_dict() for e in a.events] == [e.to_dict() for e in b.events]
    assert a.bus == b.bus
    return a


@pytest.mark.parametrize("name", SHIPPED)
def test_same_seed_gives_bit_identical_traces(name: str) -> None:
    # Gymnasium-style determinism check: two independent engines, the same shipped
    # scenario (its first 10 s: spread, sensor noise, bus and the first moves).
    _assert_identical(load_scenario(name, ("duration_s=10.0", "windows=[]", "faults=[]")))


def test_fault_path_is_bit_identical() -> None:
    # Through a fault, its detection, isolation and the coordinator's response.
    sc = _short("lock_in_place", after_s=4.0)
    kinds = {e.kind for e in _assert_identical(sc).events}
    assert {"fault_onset", "detection", "isolation"} <= kinds


def test_another_seed_gives_another_trajectory() -> None:
    base = ("duration_s=6.0", "windows=[]")
    a = run(load_scenario("paper_normal", (*base, "seed=1")))
    b = run(load_scenario("paper_normal", (*base, "seed=2")))
    # the manufacturing spread and the sensor noise both follow the seed
    assert not np.array_equal(a.traces["y1_mm"], b.traces["y1_mm"])
    assert not np.array_equal(a.traces["ym1_mm"], b.traces["ym1_mm"])


def test_trace_layout_and_initial_state() -> None:
    sc = load_scenario("paper_normal", ("duration_s=2.0", "windows=[]",
                                        "plant.initial_length_mm=[400.0, 450.0, 500.0]"))
    res = run(sc)
    n = 200
    np.testing.assert_array_equal(res.t_s, np.arange(n) * 0.01)
    assert all(len(v) == n for v in res.traces.values())
    # the true rope lengths at t = 0 are the initial state, exactly
    assert [res.traces[f"y{k}_mm"][0] for k in (1, 2, 3)] == [400.0, 450.0, 500.0]
    assert res.simulated_s == pytest.approx(2.0)
    for k in (1, 2, 3):
        assert np.all(np.abs(res.traces[f"u{k}_v"]) <= 12.0)  # the driver saturates


def test_trace_columns_are_what_the_nodes_record(monkeypatch: pytest.MonkeyPatch) -> None:
    # Each node column is the value its trace_into appended every cycle (trace_row's,
    # by name); a field of TRACE_NODE_FIELDS that no node records is NaN.
    from ftcnet.actuator.node import TRACE_FIELDS

    sc = load_scenario("paper_fault_none", (
        "duration_s=2.0", "windows=[]", "faults[0].onset_s=0.5", "faults[0].end_s=1.0",
        "faults[1].onset_s=1.0"))
    monkeypatch.setitem(TRACE_NODE_FIELDS, "not_recorded", "extra{n}")
    eng = Engine(sc)
    seen: list[list[dict[str, float]]] = [[] for _ in eng.nodes]
    for node, rows in zip(eng.nodes, seen, strict=True):
        def spy(out, _f=node.trace_into, _rows=rows):  # type: ignore[no-untyped-def]
            before = len(out)
            _f(out)
            _rows.append(dict(zip(TRACE_FIELDS, out[before:], strict=True)))

        node.trace_into = spy  # type: ignore[method-assign]
    res = eng.run()
    assert tuple(seen[0][0]) == TRACE_FIELDS  # trace_row's names, in trace_into's order
    for k, rows in enumerate(seen, start=1):
        assert len(rows) == sc.n_cycles
        for field, tmpl in TRACE_NODE_FIELDS.items():
            col = res.traces[tmpl.format(n=k)]
            expected = np.array([r.get(field, math.nan) for r in rows], dtype=float)
            assert col.dtype == np.float64 and col.flags.c_contiguous
            assert col.tobytes() == expected.tobytes(), (k, field)
        assert np.isnan(res.traces[f"extra{k}"]).all()
        assert not np.isnan(res.traces[f"u{k}_v"]).any()


def test_bus_frames_and_load_match_the_schedule() -> None:
    import cantools

    from ftcnet.fieldbus import database

    res = run(load_scenario("paper_normal", ("duration_s=10.0", "windows=[]")))
    cycles = 1000
    # every frame is followed by its SecOC cryptographic PDU (docs/design.md §20)
    assert res.bus.frames == 2 * (cycles * (1 + 3 + 3) + 2 * 3 * cycles // 10)
    assert (res.bus.dropped, res.bus.crc_errors, res.bus.overruns) == (0, 0, 0)

    dbc_path = Path(database.__file__).with_name("ftcnet.dbc")
    db = cantools.database.load_file(str(dbc_path))
    dlc = {m.name: m.length for m in db.messages}

    def dlc_of(prefix: str) -> int:
        return next(v for k, v in dlc.items() if k.startswith(prefix))

    per_cycle = [dlc_of("SYNC")] + [dlc_of("CMD")] * 3 + [dlc_of("STATUS")] * 3
    every_tenth = [dlc_of("COND")] * 3 + [dlc_of("HEARTBEAT")] * 3
    per_cycle += [dlc_of("SECSYNC")] + [dlc_of("SECCMD")] * 3 + [dlc_of("SECSTATUS")] * 3
    every_tenth += [dlc_of("SECCOND")] * 3 + [dlc_of("SECHEARTBEAT")] * 3
    bit_s = 1.0 / 500_000

    def bits(d: int, stuffed: bool) -> int:
        return 44 + 8 * d + (math.floor((34 + 8 * d - 1) / 4) if stuffed else 0)

    lo = (sum(bits(d, False) for d in per_cycle) + 0.1 * sum(bits(d, False)
          for d in every_tenth)) * bit_s / 0.01 * 100.0
    hi = (sum(bits(d, True) + 3 for d in per_cycle) + 0.1 * sum(bits(d, True) + 3
          for d in every_tenth)) * bit_s / 0.01 * 100.0
    assert lo <= res.bus.load_pct_mean <= hi


def test_fault_onsets_are_logged_from_the_scenario() -> None:
    res = run(_short("lock_in_place", after_s=1.0))
    onsets = res.events_of("fault_onset")
    assert [(e.t_s, e.node, getattr(e.fault_class, "name", None)) for e in onsets] == [
        (30.0, 2, "LOCK_IN_PLACE")
    ]


def test_closed_loop_matches_python_control() -> None:
    """One rope of the engine against the same loop in python-control.

    No spread, no sensor noise, no synchronisation term, no coordinator action: each
    node is the IMC-PD law u = kp (r_f - y) + kd (dr_f/dt - v) with kp = 1/(k eps),
    kd = tau/(k eps) (eq. 10, design model k = 9.43 mm/s/V, tau = 4 s), the reference
    prefilter r_f = r / (T_r s + 1), the output clipped at 12 V, on the winch
    k' / (s (tau s + 1)) with its gravity load. The node's measured length must follow
    python-control's continuous-time solution to within 1.5 mm (the difference is the
    10 ms sampling, the bus's one-cycle command delay and the 12-bit ADC). The node's
    load feedforward (its identified -c/k, NodeConfig.load_feedforward) enters the
    python-control loop as the held voltage the node used, recorded from a second run
    of the same deterministic scenario.
    """
    import control as ct

    from ftcnet.plant import WinchParams

    over = (
        "duration_s=30.0", "windows=[]", "plant.spread_pct=0.0", "sensor.noise_v=0.0",
        'coordinator.strategy="none"', 'reference.kind="square"', "reference.points=[]",
        "reference.low_mm=300.0", "reference.high_mm=900.0", "reference.period_s=40.0",
        "reference.start_s=5.0", "reference.rate_mm_s=20.0",
        *(f'actuators[{i}].sync_law="none"' for i in range(3)),
    )
    sc = load_scenario("paper_normal", over)
    eng = Engine(sc)
    res = eng.run()
    cfg = eng.nodes[0].config
    phys = WinchParams().physics()
    k, tau, v_load = phys.gain_mm_s_v, phys.tau_s, phys.load_voltage_v
    kp = 1.0 / (cfg.model_k_mm_s_v * cfg.eps_s)
    kd = cfg.model_tau_s / (cfg.model_k_mm_s_v * cfg.eps_s)
    tr = cfg.ref_filter_s
    t = res.t_s
    r = sc.reference.to_profile(sc.duration_s).sample_mm(t)
    twin = Engine(sc)
    ff = []
    for tk in t.tolist():
        twin.step(tk)
        ff.append(twin.nodes[0].controller.feedforward_v)
    ff_arr = np.array(ff)
    assert np.max(np.abs(ff_arr)) > 0.2  # the feedforward (~0.3 V payload) is in the loop

    def update(_t: float, x: np.ndarray, u: np.ndarray, _p: dict) -> list[float]:
        y, v, rf = x
        i = min(len(ff_arr) - 1, max(0, int(_t / sc.period_s + 1e-9)))
        volts = float(np.clip(kp * (rf - y) + kd * ((u[0] - rf) / tr - v) + ff_arr[i],
                              -12.0, 12.0))
        return [v, (k * (volts + v_load) - v) / tau, (u[0] - rf) / tr]

    loop = ct.nlsys(update, lambda _t, x, _u, _p: x[:1], inputs=1, outputs=1, states=3)
    y0 = sc.plant.initial_length_mm[0]
    resp = ct.input_output_response(loop, t, r, [y0, 0.0, y0])
    err = np.abs(res.traces["ym1_mm"] - resp.outputs)
    assert np.max(err) < 1.5
    assert np.max(np.abs(r - resp.outputs)) > 20.0  # the loop did move: a real check


def test_lock_in_place_every_rope_ends_within_delta_of_the_stuck_one() -> None:
    # Issue 6: after a lock-in-place the coordinator sends every node the stuck
    # position (Fig. 7 step 4); every rope must end within delta of the stuck rope and
    # stay there once the hold has settled.
    sc = load_scenario("lock_in_place")
    res = run(sc)
    y = res.lengths_mm()
    t = res.t_s
    stuck = y[t >= 30.0, 1]
    assert np.ptp(stuck) < 0.5  # the rope of actuator 2 does not move after the onset
    hold = [e for e in res.events if e.kind == "reconfiguration" and e.data.get("action") == "hold"]
    assert hold and hold[0].node == 2
    settled = t >= hold[0].t_s + 15.0
    assert np.max(np.abs(y[settled] - stuck[-1]), axis=None) < sc.coordinator.delta_mm
    from ftcnet.analysis.figures import response_figure  # (Result.plot is gone: layering)

    fig = response_figure(res)
    ax_a, ax_b = fig.axes[:2]
    assert len(ax_a.get_lines()) >= 4  # reference + three ropes
    onset_lines = [ln for ln in ax_b.get_lines() if list(ln.get_xdata()) == [30.0, 30.0]]
    assert onset_lines  # the fault onset is marked on the deviation panel


def test_acceptance_filters_deliver_what_nodes_consume_and_change_nothing() -> None:
    # SmartActuator.handle acts on SYNC, its own CMD and its peers' STATUS and COND
    # (docs/interfaces.md, "One control cycle"); with the engine's acceptance filters a
    # node receives exactly these ids, and the run through a fault (detection,
    # isolation, EMCY) is bit-identical to one that delivers every frame to every node.
    sc = _short("lock_in_place", after_s=4.0)
    # without SecOC: its receivers verify only the ids a participant consumes and drop
    # the others (docs/design.md §20.2), which would hide what the filters change
    d = sc.model_dump(mode="json")
    d["bus"]["secoc"] = None
    sc = Scenario.from_mapping(d)
    runs = {}
    for filters in (True, False):
        eng = Engine(sc, acceptance_filters=filters)
        seen: list[set[int]] = []
        for node in eng.nodes:
            ids: set[int] = set()
            seen.append(ids)

            def spy(frame, t_s, _h=node.handle, _ids=ids):  # type: ignore[no-untyped-def]
                _ids.add(frame.arbitration_id)
                return _h(frame, t_s)

            node.handle = spy  # the engine calls node.handle for every frame
        runs[filters] = (eng.run(), seen)
    a, seen_a = runs[True]
    b, seen_b = runs[False]
    for key in a.traces:
        assert a.traces[key].tobytes() == b.traces[key].tobytes(), key
    assert [e.to_dict() for e in a.events] == [e.to_dict() for e in b.events]
    assert a.bus == b.bus
    assert "isolation" in {e.kind for e in a.events}
    for n, (ids_a, ids_b) in enumerate(zip(seen_a, seen_b, strict=True), start=1):
        peers = [m for m in (1, 2, 3) if m != n]
        expected = {0x080, 0x100 + n, *(0x180 + m for m in peers), *(0x200 + m for m in peers)}
        assert ids_a == expected
        # unfiltered, the node also got the other CMDs and its peers' HEARTBEAT
        assert ids_b > expected and {0x700 + m for m in peers} <= ids_b


def test_paper_experiment_local_strategy_meets_issue_6() -> None:
    """Issue 6's targets on the shipped paper scenarios (J of eq. 29, true rope lengths):
    without reconfiguration J rises by >= 100 % for both faults; with the local
    strategy it stays within +10 % of the normal J and the spread never leaves delta
    (eq. 25, 25 mm), so the deviation is back under delta at once; the paper's
    strategy lowers J against no reconfiguration."""
    from ftcnet.analysis import scored  # the engine no longer scores (layering)
    from ftcnet.sim.engine import run

    faults: dict[str, list[dict]] = {}

    def windows(name: str) -> dict[str, tuple[float, float]]:
        sc = load_scenario(name)
        res = scored(run(sc), sc)
        faults[name] = res.metrics["faults"]
        return {w["name"]: (w["J_mm"], w["max_deviation_mm"]) for w in res.metrics["windows"]}

    j_normal = windows("paper_normal")["normal"][0]
    none = windows("paper_fault_none")
    local = windows("paper_fault_local")
    paper = windows("paper_fault_paper")
    oneoff = windows("paper_fault_oneoff")
    for w in ("fault1", "fault2"):
        assert none[w][0] >= 2.0 * j_normal
        # one retuning per excursion helps, but cannot reach the normal J (scenario
        # comments: no constant eps matches a resistance fault's loop)
        assert oneoff[w][0] < none[w][0]
        assert oneoff[w][0] > 1.25 * j_normal
        # Fig. 7 repeated every 0.25 s brings J within the +25 % target of the normal J
        # (3.32 / 4.25 mm against 14.46 / 13.69 mm), and the spread stays within delta
        # in the windows
        assert paper[w][0] <= 1.25 * j_normal
        assert paper[w][1] < 25.0
        assert local[w][0] <= 1.10 * j_normal
        assert local[w][1] < 25.0
    # each fault's detection is reported, also where the spread never reaches delta:
    # node 1 diagnoses fault 1 by its supervisor and fault 2 (same class) by the
    # identifier's change detection, which repeats its EMCY
    for name in ("paper_fault_none", "paper_fault_paper", "paper_fault_local",
                 "paper_fault_oneoff"):
        one, two = faults[name]
        assert (one["onset_s"], two["onset_s"]) == (30.0, 90.0)
        for f in (one, two):
            assert f["isolation_correct"] is True and f["classification_correct"] is True
            # fault type 2 follows type 1 without a gap: its repeat EMCY needs the
            # new resistance estimate settled, 3.2 s (issue 14's LoE p95 target is 3 s)
            assert 0.0 < f["delay_s"] < 3.5 and f["detected_by"] == "node"


def test_a_fault_clearing_is_not_a_new_fault() -> None:
    """Fault type 1 alone, 30-90 s: the plant change at its end is the fault clearing,
    so node 1 repeats no EMCY (its resistance estimate is back at nominal) and reports
    HEALTHY; with fault type 2 following (paper_fault_local) it repeats once."""
    from ftcnet.sim.engine import Engine

    sc = load_scenario("paper_fault_none", [
        'faults=[{kind="resistance", actuator=1, onset_s=30.0, end_s=90.0, '
        'resistance_ohm=8.0, label="fault type 1"}]', "duration_s=100.0", "windows=[]",
    ])
    eng = Engine(sc)
    res = eng.run()
    diag = [(e.t_s, int(e.fault_class)) for e in res.events if e.kind == "diagnosis"]
    # (30.59 s: the electrical residual's CUSUM, docs/design.md §18.5; 31.49 s by the
    # settled estimate, 32.69 s before that)
    assert diag[0] == (pytest.approx(30.59), 1) and all(t < 90.0 or fc == 0 for t, fc in diag)
    assert any(t > 90.0 and fc == 0 for t, fc in diag)
    assert eng.nodes[0].counters["emcy_repeats"] == 0
    eng2 = Engine(load_scenario("paper_fault_local", ["duration_s=100.0", "windows=[]"]))
    res2 = eng2.run()
    assert eng2.nodes[0].counters["emcy_repeats"] == 1
    (rep,) = [e for e in res2.events if e.kind == "diagnosis" and e.t_s > 90.0]
    assert int(rep.fault_class) == 1 and rep.data["fault_code"] == 0x8111


LOSSY_BUS = ["bus.delay_prob=0.1", "bus.drop_prob=0.02"]


@pytest.mark.parametrize("seed", [None, 3, 17])
def test_late_and_lost_syncs_raise_no_false_diagnosis(seed: int | None) -> None:
    """A fault-free run on a bus that delays 10 % of the frames to the next window and
    drops 2 %: a delayed SYNC reaches the nodes with the next one, at the same instant.
    The nodes run one cycle per instant (the second SYNC is ignored) and take the cycle
    after a missing one as a sample of 2T or 3T (speed over the elapsed time, diagnosis
    windows of 30 periods of time). Before the first, a second cycle on the same plant
    state saw a rope that stopped, and the supervisors reported hard-over 20 times in
    150 s (the first at 13.83 s); before the second, the windows were dropped at every
    gap and the nodes identified nothing (4 windows in 30 s). Seeds 1-20 over the full
    150 s gave no detection and a largest deviation of 8.19 mm when this was written;
    here the scenario's seed and two of them: 3 (the one window of the 20 runs whose
    startup estimate, 5 windows from the prior, was off by more than loe_enter; the
    persistence of 3 windows kept it from a diagnosis) and 17 (the 8.19 mm). Since the
    nodes' own clock (docs/design.md §19.6) a period whose SYNC is late or lost runs
    its cycle on the node's clock when its CMD comes (or at the node's timer): no
    sample spans 2T any more (that path is the HIL node's, own_clock=False:
    tests/actuator/test_supervisor.py), and the late SYNC is the one ignored."""
    from ftcnet.sim.engine import Engine

    sets = [*LOSSY_BUS, "duration_s=60.0", "windows=[]"]
    if seed is not None:
        sets.append(f"seed={seed}")
    eng = Engine(load_scenario("paper_normal", sets))
    res = eng.run()
    assert [e for e in res.events if e.kind in ("diagnosis", "detection")] == []
    for node in eng.nodes:
        assert node.counters["sync_ignored"] > 100 and node.counters["sync_gaps"] == 0
        # the SYNC or its SecOC PDU late or lost in ~18 % of the periods (1,059-1,106
        # of 6,000 for these seeds): their cycles ran on the node's own clock
        assert node.counters["own_clock_cycles"] > 0.15 * 6000
        # and the 60 s hold their ~200 windows: the identification is confident
        assert node.ident.updates + node.ident.skipped >= 190
        assert node.ident.confidence_pct() > 50.0
    assert float(np.max(res.deviation_mm())) < 25.0


def test_node_diagnoses_both_faults_on_a_lossy_bus() -> None:
    """paper_fault_none on the lossy bus: node 1 diagnoses the two resistance faults as
    loss of effectiveness itself, before the coordinator sees the crane desynchronise,
    and the coordinator classifies them on that report (metrics.faults says
    classified_by "coordinator", as on the clean bus: it logs the verdicts). On the
    clean bus the diagnoses come 2.69 s and 1.70 s after the onsets
    (test_a_fault_clearing_is_not_a_new_fault, README); here 2.21 s and 1.89 s.
    Before the diagnosis windows took samples of 2T and 3T, only the coordinator
    detected the faults (4.3 s and 14.4 s after the onsets) and classified them
    UNKNOWN."""
    from ftcnet.analysis.metrics import detection_scores
    from ftcnet.fieldbus.enums import FaultClass
    from ftcnet.sim.engine import Engine

    sc = load_scenario("paper_fault_none", [*LOSSY_BUS, "duration_s=95.0", "windows=[]"])
    # without SecOC: a frame and its cryptographic PDU are two frames, so a pair is lost
    # with 1 - (1 - p)^2 and delayed likewise; this test pins the node's diagnosis at
    # the stated loss of the data frames (docs/design.md §20 on what SecOC costs here)
    d = sc.model_dump(mode="json")
    d["bus"]["secoc"] = None
    sc = Scenario.from_mapping(d)
    res = Engine(sc).run()
    scores = detection_scores(res.events)
    assert [s.onset_s for s in scores] == [30.0, 90.0]
    for s in scores:
        assert s.detected_by == "node" and s.diagnosed_s is not None
        assert s.diagnosed_s - s.onset_s < 3.5  # fault type 2: 3.2 s (see above)
        assert s.classified_as == FaultClass.LOSS_OF_EFFECTIVENESS
        assert s.classification_correct
    diag = [e for e in res.events if e.kind == "diagnosis"]
    assert {(e.node, e.fault_class) for e in diag} == {(1, FaultClass.LOSS_OF_EFFECTIVENESS)}
    # the coordinator's verdicts rest on node 1's own report (its supervisor's EMCY)
    cls = [e for e in res.events if e.kind == "classification"]
    assert cls and {(e.node, e.data["evidence"]) for e in cls} == {(1, "supervisor")}


@pytest.mark.parametrize(("name", "max_delay_s"), [
    ("lock_in_place", 2.0), ("float", 4.0), ("hard_over", 3.0),
])
def test_total_failures_diagnosed_on_a_lossy_bus(name: str, max_delay_s: float) -> None:
    """The total-failure scenarios on the lossy bus: the faulty node (2) diagnoses the
    class of the fault within the delays the supervisor's tests state (tests/actuator/
    test_supervisor.py: lock-in-place 2 s, float 4 s, hard-over 3 s); measured 1.07 s,
    1.07 s and 2.58 s (clean bus: 1.19 s, 1.19 s, 2.39 s). Before, lock-in-place was
    not diagnosed by the node at all, float and hard-over after 7.15 s."""
    from ftcnet.analysis.metrics import detection_scores
    from ftcnet.sim.engine import Engine

    sc = _short(name, after_s=max_delay_s + 1.0, bus={"drop_prob": 0.02, "delay_prob": 0.1})
    res = Engine(sc).run()
    (score,) = detection_scores(res.events)
    assert score.fault_class is not None
    # the coordinator's peer test may see a lock-in-place first (0.32 s: every rope is
    # then held, and the node need not diagnose it); after a hard-over the cut drive
    # leaves the node a winch that does not follow, which it may report again: the
    # fault's own diagnosis is the first
    diag = [e for e in res.events if e.kind == "diagnosis"]
    if diag:
        assert (diag[0].node, diag[0].fault_class) == (score.node, score.fault_class)
    assert diag or score.detected_by == "coordinator"
    assert 0.0 < score.detected_s - score.onset_s <= max_delay_s
    assert score.isolation_correct and score.classification_correct


def test_receding_episode_ends_when_the_fault_clears() -> None:
    """Fault type 1 alone, 30-90 s, with the receding horizon: node 1's own report
    starts the iterations (2.69 s after onset, as its diagnosis in every strategy),
    they go on every 0.25 s while the fault stands, and its report of HEALTHY after
    the fault clears ends them (recovery, cleared): the healthy nodes return to the
    configured eps 3 s and the ropes stay together."""
    from ftcnet.sim.engine import Engine

    sc = load_scenario("paper_fault_paper", [
        "duration_s=100.0", "windows=[]",
        'faults=[{kind="resistance", actuator=1, onset_s=30.0, end_s=90.0, '
        'resistance_ohm=8.0}]',
    ])
    res = Engine(sc).run()
    diag = [e for e in res.events if e.kind == "diagnosis"]
    assert [e.fault_class for e in diag] == [1, 0]  # LoE, then HEALTHY
    # the electrical residual (§18.5); 31.49 by the settled estimate, 32.69 before that
    assert diag[0].t_s == pytest.approx(30.59)
    retunes = [e for e in res.events if e.kind == "reconfiguration"]
    assert retunes[0].t_s == pytest.approx(diag[0].t_s + 0.02, abs=0.011)
    assert all(diag[0].t_s < e.t_s < diag[1].t_s + 0.02 for e in retunes)
    rec = [e for e in res.events if e.kind == "recovery"]
    assert len(rec) == 1 and rec[0].data["cleared"] is True
    t = res.t_s
    for n in (2, 3):
        eps = res.traces[f"eps{n}_s"]
        assert len(np.unique(eps[(t > 35.0) & (t < 90.0)])) > 50  # re-chosen all along
        assert np.all(eps[t > rec[0].t_s + 0.1] == 3.0)
    # after the fault clears the spread stays within delta (the control objective (25))
    # and settles: the node reports the end ~3 s after it (docs/design.md §18), so the
    # transient of the change back is no longer under 5 mm at once, but is by the end
    # (the node's end report at 90.89 s since the residual CUSUM, §18.5: 5.6 mm at
    # 98 s, decaying, 2.8 mm at 100 s)
    dev = res.deviation_mm()
    assert float(np.max(dev[t > 92.0])) < sc.coordinator.delta_mm
    assert float(np.max(dev[t > 99.0])) < 5.0
