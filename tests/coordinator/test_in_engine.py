"""The coordinator's responses in the lockstep engine with the real nodes and crane.

The acceptance criteria of issue 6 that belong to the coordinator, checked on the
shipped scenarios (shortened after the fault): lock-in-place ends with every rope within
delta of the stuck one and staying there; float and hard-over stop the healthy ropes;
a fault-free run logs no event. The bounds come from (25) (delta) and from the plant's
rope-speed limit (k * 12 V ~ 113 mm/s, docs/interfaces.md) for the stopping distance.
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from ftcnet.fieldbus.enums import FaultClass
from ftcnet.sim import load_scenario
from ftcnet.sim.engine import Engine, run
from ftcnet.sim.scenario import Scenario, shipped_scenarios


def _scenario(name: str, after_s: float, **overrides: object) -> Scenario:
    data = tomllib.loads(shipped_scenarios()[name].read_text())
    onsets = [f["onset_s"] for f in data.get("faults", [])]
    data["duration_s"] = (min(onsets) + after_s) if onsets else after_s
    data["windows"] = []
    data["faults"] = [f for f in data.get("faults", []) if f["onset_s"] < data["duration_s"]]
    data.update(overrides)
    return Scenario.from_mapping(data, name)


def test_lock_in_place_every_rope_ends_at_the_stuck_one() -> None:
    sc = _scenario("lock_in_place", after_s=20.0)
    res = run(sc)
    delta = sc.coordinator.delta_mm
    stuck = sc.faults[0].actuator
    hold = res.events_of("reconfiguration")
    assert hold and hold[0].data["action"] == "hold" and hold[0].node == stuck
    t = res.t_s
    y = res.lengths_mm()
    after = t >= hold[0].t_s
    gap = np.abs(y[after] - y[after, stuck - 1][:, None])
    assert float(gap.max()) <= delta  # from the response on, never beyond delta
    assert float(gap[-1].max()) < 0.1 * delta  # and at the end at the stuck rope


# Onset 35 s: the end of a 60 mm/s ramp, the ropes at full speed. Held by control
# alone, the healthy ropes ran on past the faulty one by their drives' stopping
# distance (from 56 mm/s at -12 V with tau ~ 4 s: ~42 mm): 61.5 mm (lock-in-place),
# 45.8 mm (float), 43.9 mm (hard-over) on seed 8.
@pytest.mark.parametrize("name", ["lock_in_place", "float", "hard_over"])
def test_a_total_failure_at_full_speed_stops_every_rope_on_its_brake_first(name: str) -> None:
    sc = load_scenario(name, ["faults.0.onset_s=35.0", "seed=8", "duration_s=45"])
    res = run(sc)
    faulty = sc.faults[0].actuator
    kind = "reconfiguration" if name == "lock_in_place" else "safe_stop"
    resp = res.events_of(kind)[0]
    assert resp.node == faulty
    assert resp.data["brakes_s"] == pytest.approx(5 * sc.period_s)
    t = res.t_s
    y = res.lengths_mm()
    k = int(np.searchsorted(t, resp.t_s - 1e-9))
    # the ideal brake (docs/design.md §18.3) holds each drum from the response's first
    # CMD: the 5 cycles of SAFE_STOP leave every length unchanged, at 0 V
    braked = slice(k, k + 5)
    assert np.all(np.ptp(y[braked], axis=0) == 0.0)
    # 0 V through the 5 braked cycles and the one whose cycle ran on the last SAFE_STOP
    # before the HOLD released the brake; the hold by control drives from the next
    healthy = [n for n in (1, 2, 3) if n != faulty]
    for n in (1, 2, 3):
        assert np.all(res.traces[f"u{n}_v"][k:k + 6] == 0.0)
    assert all(res.traces[f"u{n}_v"][k + 6] != 0.0 for n in healthy)
    after = t >= sc.faults[0].onset_s
    gap = np.abs(y[after] - y[after, faulty - 1][:, None])
    assert float(gap.max()) <= sc.coordinator.delta_mm


@pytest.mark.parametrize("name", ["float", "hard_over"])
def test_total_failure_stops_the_healthy_ropes(name: str) -> None:
    sc = _scenario(name, after_s=20.0)
    res = run(sc)
    faulty = sc.faults[0].actuator
    stop = res.events_of("safe_stop")
    assert stop and stop[0].node == faulty
    assert stop[0].data["stopped"] == [n for n in (1, 2, 3) if n != faulty]
    assert res.events_of("alarm")
    t = res.t_s
    y = res.lengths_mm()
    healthy = [i for i in range(y.shape[1]) if i != faulty - 1]
    # At the end the healthy ropes are at rest: under 2 mm/s, against the 60 mm/s
    # reference ramps they were following.
    late = t >= t[-1] - 2.0
    speed = np.abs(np.diff(y[late][:, healthy], axis=0)).max() / sc.period_s
    assert float(speed) < 2.0


def test_fault_free_run_logs_nothing() -> None:
    sc = _scenario("paper_normal", after_s=60.0, seed=7)
    res = run(sc)
    assert [e.kind for e in res.events] == []


def test_node_diagnosis_is_logged_and_scored() -> None:
    # hard_over (node 2) with the fault at 1 s: the node's supervisor announces
    # HARD_OVER by EMCY within 3 s of the onset (the stated bound of
    # tests/actuator/test_supervisor.py); the coordinator logs it as a diagnosis, isolates
    # on it and cuts the drive (safe torque off and brake, every rope held at node 2's
    # length); the detection score takes the earlier of the diagnosis and the detection.
    from ftcnet.analysis.metrics import detection_scores
    from ftcnet.fieldbus.enums import FaultClass

    data = tomllib.loads(shipped_scenarios()["hard_over"].read_text())
    data.update(duration_s=4.0, windows=[])
    data["faults"][0]["onset_s"] = 1.0
    res = run(Scenario.from_mapping(data, "hard_over_short"))
    # (after the cut drive the node may re-diagnose its now idle winch: the first
    # diagnosis is the fault's)
    diag = res.events_of("diagnosis")[0]
    assert diag.node == 2 and diag.fault_class == FaultClass.HARD_OVER
    assert 1.0 < diag.t_s <= 4.0
    # the node cuts its drive itself (safe torque off and the brake); the coordinator
    # may also isolate it (from the node's report or the runaway rope): every
    # isolation names node 2 as hard-over, never before the node's own diagnosis
    for iso in res.events_of("isolation"):
        assert iso.node == 2 and iso.fault_class == FaultClass.HARD_OVER
        assert diag.t_s <= iso.t_s
    det = res.events_of("detection")
    (s,) = detection_scores(res.events)
    t_det = min([diag.t_s] + [d.t_s for d in det])
    assert s.detected_s == t_det and s.diagnosed_s == diag.t_s
    assert s.classification_correct is True
    # after the onset the rope travels (its drive cut) at most the 60 mm
    y = res.lengths_mm()[:, 1]
    t = res.t_s
    assert float(np.abs(y[t >= 1.0] - y[t >= 1.0][0]).max()) <= 60.0


def test_no_false_detection_at_a_tight_delta() -> None:
    # Issue 14: fault-free at delta = 10 mm, the measured lengths spread up to ~20 mm
    # (sensor noise) while the true spread stays under ~8 mm; the coordinator detects
    # on filtered lengths and condition data: no detection, no node diagnosis (the
    # unfiltered coordinator logged its first false detection at 14.1 s of this run).
    from ftcnet.analysis.metrics import false_detections

    sc = _scenario("paper_fault_paper", after_s=40.0, seed=23, faults=[],
                   coordinator={**tomllib.loads(shipped_scenarios()["paper_fault_paper"]
                                               .read_text())["coordinator"],
                                "delta_mm": 10.0})
    res = run(sc)
    y = res.lengths_mm()
    assert float((y.max(axis=1) - y.min(axis=1)).max()) < 10.0  # truly synchronised
    assert false_detections(res.events) == []


@pytest.mark.parametrize(("kind", "actuator", "onset_s", "strategy"), [
    ("hard_over", 1, 20.0, "none"),
    ("float", 3, 60.0, "local"),
])
def test_total_failure_never_drags_the_healthy_ropes(kind: str, actuator: int,
                                                     onset_s: float, strategy: str) -> None:
    # Issue 14: under none/local the synchronisation term (28) used to pull the healthy
    # ropes to 1100-1500 mm (and under paper the faulty rope ran to the 1600 mm end
    # stop). Now, under every strategy: the faulty drive is cut and braked (CMD sto,
    # brake), the faulty rope travels <= 60 mm after onset, and every rope ends within
    # delta of it.
    data = tomllib.loads(shipped_scenarios()["paper_fault_paper"].read_text())
    data.update(duration_s=onset_s + 15.0, windows=[],
                faults=[{"kind": kind, "actuator": actuator, "onset_s": onset_s}])
    data["coordinator"].update(strategy=strategy, repeat="resync")
    sc = Scenario.from_mapping(data, f"{kind}_short")
    res = run(sc)
    y = res.lengths_mm()
    t = res.t_s
    j = actuator - 1
    after = y[t >= onset_s, j]
    assert float(np.abs(after - after[0]).max()) <= 60.0
    assert float(y.max()) < 1000.0 and float(y.min()) > 250.0  # far from the end stops
    assert float(np.abs(y[-1] - y[-1, j]).max()) <= sc.coordinator.delta_mm
    (stop,) = res.events_of("safe_stop")
    assert stop.node == actuator and stop.data["safe_torque_off"] is True


# --- synchronised to the slowest at the reference level (docs/design.md §17.6) --------


def _window_j(faults: str, strategy: str, onset: float) -> tuple[float, float, float]:
    """J of eq. (29) in the 30 s after ``onset`` (paper_normal, seed 7): with the
    fault, without it (the same seed), and the largest spread with the fault."""
    from ftcnet.analysis.metrics import deviation_mm, sync_index_mm

    out = []
    for f in (faults, "[]"):
        eng = Engine(load_scenario("paper_normal", (
            f"duration_s={onset + 30.0}", "seed=7", "windows=[]", f"faults={f}",
            f'coordinator.strategy="{strategy}"', "coordinator.w1=0.0",
        )))
        res = eng.run()
        t = res.traces["t_s"]
        y = np.column_stack([res.traces[f"y{n}_mm"] for n in (1, 2, 3)])
        m = (t >= onset) & (t < onset + 30.0)
        out.append((sync_index_mm(y[m]), float(np.max(deviation_mm(y[m])))))
    return out[0][0], out[1][0], out[0][1]


def test_combined_holds_the_healthy_ropes_to_a_drive_that_lost_effectiveness() -> None:
    # The case: a pure loss of effectiveness defeats the node's own retuning
    # (the drive saturates at the ramps: gamma 0.62 needs 10 V of the 12 for 60 mm/s,
    # and the retuning needs 2-3 s to tell a gain fault from a resistance fault). Under
    # combined the coordinator holds the healthy nodes' references back to it (the
    # follow band): J within the target, +25 % or +1 mm of the fault-free run,
    # where local alone misses it.
    fault = '[{kind="loss_of_effectiveness", actuator=3, onset_s=35.0, gamma=0.62}]'
    j, j0, spread = _window_j(fault, "combined", 35.0)
    assert j <= max(1.25 * j0, j0 + 1.0), (j, j0)
    assert spread < 25.0
    j_local, j0_local, _ = _window_j(fault, "local", 35.0)
    assert j_local > max(1.25 * j0_local, j0_local + 1.0), (j_local, j0_local)


@pytest.mark.parametrize("onset", [35.0, 52.0])
def test_a_gain_fault_coasting_at_zero_current_is_not_a_float(onset: float) -> None:
    # gamma 0.62 on a ramp up (35 s) and down (52 s): the motor coasts at zero current
    # (gamma u = Ke w) for a window or two after the loss of effectiveness is
    # diagnosed, which reads as an open circuit; both were classified FLOAT (0.3 s and
    # 1.8 s after the diagnosis) and the crane stopped. From a loss of effectiveness an
    # open circuit must persist for persistence_s (1 s): never a float here.
    eng = Engine(load_scenario("paper_normal", (
        f"duration_s={onset + 8.0}", "seed=7", "windows=[]",
        f'faults=[{{kind="loss_of_effectiveness", actuator=3, onset_s={onset}, '
        'gamma=0.62}]', 'coordinator.strategy="combined"',
    )))
    res = eng.run()
    classes = [int(e.fault_class or 0) for e in res.events
               if e.kind == "diagnosis" and e.node == 3]
    assert classes and classes[0] == int(FaultClass.LOSS_OF_EFFECTIVENESS)
    assert int(FaultClass.FLOAT) not in classes


def test_a_resistance_drop_on_a_lossy_bus_is_no_hard_over() -> None:
    """paper_fault_none's fault type 1 (8 ohm from 30 s) on a bus that drops 10 % of the
    frames: node 1 diagnoses a loss of effectiveness, never a hard-over (the window test
    took the nominal-R voltage, 9 V under a 5 V command, for a driver at its rail and
    cut the drive at 31.08 s: J +2400 % in Table 2's window); the rope is never held."""
    sc = load_scenario("paper_fault_none", ["bus.drop_prob=0.1", "duration_s=40",
                                            "windows=[]"])
    res = run(sc)
    diags = [e for e in res.events_of("diagnosis") if e.node == 1]
    assert diags and diags[0].fault_class == FaultClass.LOSS_OF_EFFECTIVENESS
    assert all(e.fault_class != FaultClass.HARD_OVER for e in res.events
               if e.node == 1 and e.fault_class is not None)
    y1 = res.lengths_mm()[:, 0]
    moved = float(np.ptp(y1[(res.t_s >= 32.0) & (res.t_s < 40.0)]))
    assert moved > 100.0  # it follows the ramp: it was at 316 mm from 31.08 s


def test_a_large_gain_loss_slowing_under_a_saturated_command_is_no_hard_over() -> None:
    # An envelope draw (seed 13800, ramps, combined): gamma 0.347 on actuator 3 at
    # 51.72 s, on the ramp down at 60 mm/s. The drive saturates at -12 V, yet the rope
    # slows towards gamma k u = 40 mm/s: against the nominal model's prediction
    # (ratio -0.3), which the window test took for a speed change against the command,
    # a hard-over at 53.69 s (drive cut, the crane stopped). Any gain loss lies between
    # the nominal prediction and the coast (gamma 0): only a change beyond the coast is
    # against the command. Node 3 stays in the loss-of-effectiveness class.
    eng = Engine(load_scenario("paper_normal", (
        "duration_s=58", "seed=13800", "windows=[]", 'reference.kind="ramps"',
        'faults=[{kind="loss_of_effectiveness", actuator=3, onset_s=51.71910166211147, '
        'gamma=0.3466736066994017}]', 'coordinator.strategy="combined"',
        'coordinator.w1=0.0',
    )))
    res = eng.run()
    classes = [int(e.fault_class or 0) for e in res.events
               if e.kind in ("diagnosis", "classification") and e.node == 3]
    assert classes and classes[0] == int(FaultClass.LOSS_OF_EFFECTIVENESS)
    assert int(FaultClass.HARD_OVER) not in classes
    assert not any(e.kind == "safe_stop" for e in res.events)
