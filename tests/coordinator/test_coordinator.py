"""The Fig. 7 procedure on a closed-form plant, and the coordinator's frames.

The plant of these tests is the closed loop the IMC-PD design gives on a perfect model,
y_i / r = 1 / (T_i s + 1) (docs/design.md §6.1, eq. 10), discretised exactly under a
zero-order hold: y[k+1] = y[k] + (1 - exp(-dt / T_i)) (r[k] - y[k]). On a ramp of slope
a the steady lag of loop i is a T_i, so two loops with constants T_1 and T_2 drift
apart by a |T_1 - T_2|: this sets up desynchronisation with a known size.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest

from ftcnet.coordinator import (
    Coordinator,
    CoordinatorConfig,
    EventKind,
    Phase,
    ReferenceProfile,
)
from ftcnet.errors import ConfigurationError, ParameterError
from ftcnet.fieldbus.enums import FaultClass, Mode

DT = 0.01


class LagPlant:
    """Three first-order loops; the test decides how T_i and the health change."""

    def __init__(self, coord: Coordinator, t_const: list[float], y0: float = 400.0) -> None:
        self.coord = coord
        self.T = list(t_const)
        self.y = [y0] * len(t_const)
        self.stuck = [False] * len(t_const)
        self.health = [FaultClass.HEALTHY] * len(t_const)
        self.tau_id = [4.0] * len(t_const)
        self.conf = 90.0
        self.seen_iterations: list[int] = []
        self.last_iteration = 0
        self.on_reconfigure: Callable[[LagPlant, int, int], None] | None = None
        self.velocity = [0.0] * len(t_const)

    def run(self, t_end: float, t_start: float = 0.0) -> None:
        k0 = round(t_start / DT)
        for k in range(k0, round(t_end / DT)):
            t = k * DT
            c = self.coord
            # statuses of the previous cycle arrive, then the coordinator decides
            for i in range(len(self.y)):
                r_i = c.commands[i].reference_mm if k > k0 else self.y[i]
                volt = max(-12.0, min(12.0, 2.0 * (r_i - self.y[i])))
                c.observe_status(i + 1, t, self.y[i], self.velocity[i], volt, 100.0)
                if k % 10 == 0:
                    c.observe_condition(i + 1, t, 9.43, self.tau_id[i], 15.5, self.conf,
                                        self.health[i], self.T[i])
            c.step(t)
            # a node retunes once per new RECONFIGURE iteration number >= 1
            it = c.commands[0].iteration
            if c.commands[0].mode == Mode.RECONFIGURE and it != self.last_iteration:
                self.last_iteration = it
                if it >= 1:
                    self.seen_iterations.append(it)
                    if self.on_reconfigure is not None:
                        self.on_reconfigure(self, c.commands[0].faulty_node, it)
            for i in range(len(self.y)):
                if self.stuck[i]:
                    self.velocity[i] = 0.0
                    continue
                a = 1.0 - math.exp(-DT / self.T[i])
                dy = a * (c.commands[i].reference_mm - self.y[i])
                self.velocity[i] = dy / DT
                self.y[i] += dy


def halfway_retune(p: LagPlant, faulty: int, iteration: int) -> None:
    """What retuning for the faulty peer does here: each healthy loop's T moves half-way
    to the faulty one's."""
    for i in range(3):
        if i != faulty - 1:
            p.T[i] = 0.5 * (p.T[i] + p.T[faulty - 1])


def _coordinator(strategy: str = "paper", **kw: float | str) -> Coordinator:
    # A ramp of 10 mm/s from 400 mm from t = 1 s (to 1400 mm at 101 s).
    # (the closed forms below are of the measured lengths: no length filter)
    ref = ReferenceProfile.ramp(400.0, 1400.0, start_s=1.0, duration_s=100.0)
    kw.setdefault("length_filter_s", 0.0)
    # (the test plant's voltage is 2 V/mm of error, saturated: no reference governor)
    kw.setdefault("saturation_v", 1e6)
    return Coordinator(CoordinatorConfig(strategy=strategy, **kw), ref)


def _kinds(c: Coordinator) -> list[str]:
    return [str(e.kind) for e in c.events]


def test_synchronised_ramp_gives_no_event() -> None:
    # T = 1.0, 1.5, 2.0 s: steady spread 10 mm/s * 1 s = 10 mm < 25 mm.
    c = _coordinator()
    plant = LagPlant(c, [1.0, 1.5, 2.0])
    plant.run(60.0)
    assert c.events == []
    assert c.monitor.peak_mm == pytest.approx(10.0, rel=1e-2)
    assert all(cmd.mode == Mode.RUN for cmd in c.commands)
    # the commanded reference is the profile's
    assert c.commands[2].reference_mm == pytest.approx(c.reference.value_mm(60.0 - DT))


def test_loss_of_effectiveness_paper_iterates_until_resynchronised() -> None:
    # Node 1 slows from T = 1 s to 5 s at 20 s (its identified tau rises to 8 s): the
    # spread grows towards 10 mm/s * 4 s = 40 mm > 25 mm. Each RECONFIGURE iteration
    # moves the healthy loops' T half-way to the faulty one's (what retuning for the
    # faulty peer does): 1 -> 3 s (spread 20 mm < 25 mm) after iteration 1.
    c = _coordinator(evaluation_period_s=5.0, resync_s=1.0, isolation_wait_s=1.0)
    plant = LagPlant(c, [1.0, 1.0, 1.0])

    plant.on_reconfigure = halfway_retune
    plant.run(20.0)
    assert c.events == []
    plant.T[0] = 5.0
    plant.tau_id[0] = 8.0
    plant.run(60.0, t_start=20.0)

    kinds = _kinds(c)
    assert kinds[:4] == ["detection", "isolation", "classification", "reconfiguration"]
    det = c.events[0]
    # Closed form: the healthy lag stays a * 1 s = 10 mm, the faulty lag goes
    # e1(t) = 50 - 40 exp(-(t - 20) / 5) mm, so the spread 40 (1 - exp(-(t - 20)/5))
    # crosses 25 mm at t* = 20 + 5 ln(40/15) = 24.904 s; detection follows after
    # confirm_cycles = 3 samples above (+0.02 s), within a sample of discretisation.
    t_star = 20.0 + 5.0 * math.log(40.0 / 15.0)
    assert det.t_s == pytest.approx(t_star + 0.02, abs=0.015)
    assert det.data["deviation_mm"] > 25.0
    iso = c.events[1]
    assert (iso.node, iso.fault_class, iso.data["evidence"]) == (
        1, FaultClass.LOSS_OF_EFFECTIVENESS, "model")
    rec = c.events[3]
    assert rec.data["iteration"] == 1 and rec.data["action"] == "retune"
    assert rec.data["eps_s"] == [5.0, 1.0, 1.0]
    assert plant.seen_iterations == [1]
    recovery = c.events[4]
    assert recovery.kind == EventKind.RECOVERY and recovery.node == 1
    # after one iteration the spread settles at 10 * (5 - 3) = 20 mm < 25 mm
    assert c.monitor.deviation_mm == pytest.approx(20.0, rel=0.02)
    assert c.phase is Phase.MONITORING
    # the diagnosis stays latched in RUN mode
    assert c.command(2) [1:4] == (Mode.RUN, 1, FaultClass.LOSS_OF_EFFECTIVENESS)


def _receding_run(own_report: bool, max_iterations: int = 3) -> tuple[Coordinator, LagPlant]:
    # Node 1 slows from T = 1 s to 5 s at 20 s (as in the test above); with
    # own_report its supervisor says so (COND health, EMCY), else only its model does
    c = _coordinator(evaluation_period_s=2.0, resync_s=1.0, isolation_wait_s=1.0,
                     max_iterations=max_iterations, repeat="receding")
    plant = LagPlant(c, [1.0, 1.0, 1.0])
    plant.on_reconfigure = halfway_retune
    plant.run(20.0)
    plant.T[0] = 5.0
    plant.tau_id[0] = 8.0
    if own_report:
        plant.health[0] = FaultClass.LOSS_OF_EFFECTIVENESS
        c.observe_emergency(1, 20.0, 0x8110, int(FaultClass.LOSS_OF_EFFECTIVENESS), 5)
    plant.run(60.0, t_start=20.0)
    return c, plant


@pytest.mark.parametrize("max_iterations", [2, 3])
def test_receding_repeat_iterates_while_the_diagnosis_stands(max_iterations: int) -> None:
    # On the node's own report the iterations go on every evaluation period after
    # re-synchronisation, with no bound and no alarm: the iteration numbers cycle
    # 1..max_iterations, only the first is announced by an iteration 0, and no
    # recovery ends the episode.
    c, plant = _receding_run(own_report=True, max_iterations=max_iterations)
    retunes = c.events.of_kind("reconfiguration")
    t0 = retunes[0].t_s
    # the report starts it, not the spread: detection at 20 s, isolation (supervisor
    # evidence) and the first iteration one cycle later
    assert t0 == pytest.approx(20.0 + DT)
    cycle = list(range(1, max_iterations + 1))
    assert [e.data["iteration"] for e in retunes] == [
        cycle[k % max_iterations] for k in range(len(retunes))]
    assert len(retunes) == math.floor((60.0 - DT - t0) / 2.0 + 1e-9) + 1
    assert [e.t_s for e in retunes] == pytest.approx(
        [t0 + 2.0 * i for i in range(len(retunes))], abs=1e-9)
    assert plant.seen_iterations == [e.data["iteration"] for e in retunes]
    assert "recovery" not in _kinds(c) and "alarm" not in _kinds(c)
    assert c.phase is Phase.RECONFIGURING
    # each iteration halves the healthy loops' distance to T = 5 s (halfway_retune)
    assert plant.T[1] == pytest.approx(5.0 - 4.0 * 0.5 ** len(retunes))


def test_receding_repeat_on_weaker_evidence_ends_as_the_papers() -> None:
    # Diagnosed from the model alone (no report of the node's own), the episode is the
    # paper's: one iteration re-synchronises (spread 20 mm < 25 mm) and it ends
    c, _plant = _receding_run(own_report=False)
    assert c.events.of_kind("isolation")[0].data["evidence"] == "model"
    assert len(c.events.of_kind("reconfiguration")) == 1
    assert len(c.events.of_kind("recovery")) == 1
    assert c.phase is Phase.MONITORING


def test_receding_repeat_needs_paper_and_two_iteration_numbers() -> None:
    with pytest.raises(ConfigurationError, match="needs strategy 'paper'"):
        CoordinatorConfig(strategy="combined", repeat="receding")
    with pytest.raises(ConfigurationError, match="max_iterations >= 2"):
        CoordinatorConfig(repeat="receding", max_iterations=1)


def _loe_reported_at_10s(retune: bool = True, **kw: float | str) -> tuple[Coordinator, LagPlant]:
    """Three equal loops for 10 s, then node 1's supervisor reports a loss of
    effectiveness (COND health and its EMCY at 10 s); ``retune``: RECONFIGURE moves the
    healthy loops half-way to the faulty one (halfway_retune)."""
    c = _coordinator(isolation_wait_s=1.0, **kw)
    plant = LagPlant(c, [1.0, 1.0, 1.0])
    if retune:
        plant.on_reconfigure = halfway_retune
    plant.run(10.0)
    plant.health[0] = FaultClass.LOSS_OF_EFFECTIVENESS
    c.observe_emergency(1, 10.0, 0x8110, int(FaultClass.LOSS_OF_EFFECTIVENESS), 5)
    return c, plant


def test_receding_repeat_starts_on_the_nodes_own_report() -> None:
    # A node's loss-of-effectiveness EMCY starts the procedure while the spread is
    # still within delta (no spread at all here); with repeat="resync" it is only
    # logged and the procedure waits for a detection.
    for repeat, started in (("receding", True), ("resync", False)):
        c, plant = _loe_reported_at_10s(retune=False, repeat=repeat)
        plant.tau_id[0] = 8.0
        plant.run(15.0, t_start=10.0)
        kinds = _kinds(c)
        assert kinds[0] == "diagnosis"
        if started:
            assert kinds[1:5] == ["detection", "isolation", "classification",
                                  "reconfiguration"]
            assert c.events[1].t_s == pytest.approx(10.0)  # the next cycle's step
            assert c.events[1].data["deviation_mm"] == pytest.approx(0.0, abs=1e-9)
            assert c.events[2].node == 1
        else:
            assert kinds == ["diagnosis"]


def test_receding_repeat_ends_when_the_node_reports_health() -> None:
    # The faulty node's EMCY of HEALTHY (its fault cleared) ends the receding episode:
    # a recovery marked cleared, no diagnosis latched (CMD faulty_node 0, mode RUN), no
    # more iterations; a HEALTHY from another node changes nothing.
    c, plant = _loe_reported_at_10s(repeat="receding", evaluation_period_s=1.0)
    plant.tau_id[0] = 8.0
    plant.run(15.0, t_start=10.0)
    c.observe_emergency(2, 15.0, 0x0000, int(FaultClass.HEALTHY), 5)
    plant.run(16.0, t_start=15.0)
    assert c.phase is Phase.RECONFIGURING
    n_retunes = len(c.events.of_kind("reconfiguration"))
    assert n_retunes == 6  # 10.01, 11.01, ..., 15.01 s
    plant.health[0] = FaultClass.HEALTHY
    c.observe_emergency(1, 16.0, 0x0000, int(FaultClass.HEALTHY), 5)
    plant.run(20.0, t_start=16.0)
    rec = c.events.of_kind("recovery")
    assert len(rec) == 1 and rec[0].node == 1 and rec[0].data["cleared"] is True
    assert rec[0].t_s == pytest.approx(16.0 + DT)  # the iteration due then ends it
    assert c.phase is Phase.MONITORING and c.diagnosis is None
    assert c.command(2)[1:4] == (Mode.RUN, 0, FaultClass.HEALTHY)
    assert len(c.events.of_kind("reconfiguration")) == n_retunes


def test_second_episode_retunes_again() -> None:
    # Fault type 1 then type 2 on node 1 (the paper's run): two episodes, each one
    # RECONFIGURE iteration 1. The first cycle of each episode carries iteration 0,
    # so a node that retunes once per new iteration number retunes in both.
    c = _coordinator(evaluation_period_s=5.0, resync_s=1.0, isolation_wait_s=1.0)
    plant = LagPlant(c, [1.0, 1.0, 1.0])

    plant.on_reconfigure = halfway_retune
    plant.run(10.0)
    plant.T[0], plant.tau_id[0] = 5.0, 8.0
    plant.run(40.0, t_start=10.0)
    assert plant.T == [5.0, 3.0, 3.0]
    plant.T[0], plant.tau_id[0] = 7.0, 10.0  # slower still: spread 10 * (7 - 3) = 40 mm
    plant.run(80.0, t_start=40.0)
    assert plant.seen_iterations == [1, 1]
    assert plant.T == [7.0, 5.0, 5.0]
    assert [str(e.kind) for e in c.events].count("recovery") == 2
    assert len(c.events.of_kind("detection")) == 2


def test_unknown_diagnosis_waits_for_condition_data() -> None:
    # The identified tau stays nominal at first, so the coordinator isolates node 1 on
    # its position after isolation_wait_s (class UNKNOWN) and waits; at 20 s the
    # identification shows tau = 8 s: the class is revised to LoE and the retuning
    # starts.
    c = _coordinator(isolation_wait_s=0.5, unknown_wait_s=10.0, weak_evidence_factor=1.0)
    plant = LagPlant(c, [1.0, 1.0, 1.0])
    plant.run(10.0)
    plant.T[0] = 5.0
    plant.run(20.0, t_start=10.0)
    iso = c.events.first("isolation")
    assert iso is not None and iso.node == 1 and iso.fault_class == FaultClass.UNKNOWN
    assert iso.data["evidence"] == "position"
    assert c.phase is Phase.ISOLATING and c.events.first("reconfiguration") is None
    assert all(cmd.mode == Mode.RUN for cmd in c.commands)
    plant.tau_id[0] = 8.0
    plant.run(22.0, t_start=20.0)
    classes = c.events.of_kind("classification")
    assert [e.fault_class for e in classes] == [FaultClass.UNKNOWN,
                                                FaultClass.LOSS_OF_EFFECTIVENESS]
    assert classes[1].data["reclassified_from"] == "UNKNOWN"
    assert 20.0 <= classes[1].t_s <= 20.0 + 0.11  # rechecked every 10 cycles
    rec = c.events.first("reconfiguration")
    assert rec is not None and rec.t_s == classes[1].t_s
    assert c.phase is Phase.RECONFIGURING


def test_unknown_diagnosis_is_answered_as_loe_at_the_deadline() -> None:
    c = _coordinator(isolation_wait_s=0.5, unknown_wait_s=2.0, weak_evidence_factor=1.0)
    plant = LagPlant(c, [1.0, 1.0, 1.0])
    plant.run(10.0)
    plant.T[0] = 5.0
    plant.run(25.0, t_start=10.0)
    det = c.events.first("detection")
    rec = c.events.first("reconfiguration")
    assert det is not None and rec is not None
    assert rec.t_s - det.t_s == pytest.approx(2.5, abs=DT + 1e-9)
    assert rec.fault_class == FaultClass.UNKNOWN and rec.data["iteration"] == 1


def test_unknown_revised_to_lock_in_place_switches_to_hold() -> None:
    c = _coordinator(evaluation_period_s=20.0, isolation_wait_s=0.5, stuck_s=5.0,
                     weak_evidence_factor=1.0)
    plant = LagPlant(c, [1.0, 1.0, 1.0])
    plant.run(10.0)
    plant.stuck[2] = True  # stuck_s = 5 s: the position outlier decides first
    plant.run(25.0, t_start=10.0)
    kinds = [(str(e.kind), e.fault_class) for e in c.events]
    assert kinds[1] == ("isolation", FaultClass.UNKNOWN)
    assert ("classification", FaultClass.LOCK_IN_PLACE) in kinds
    assert c.phase is Phase.HOLDING
    assert all(cmd.mode == Mode.HOLD for cmd in c.commands)


def test_iteration_bound_raises_alarm() -> None:
    # Retuning that does nothing: iterations 1..3 each get 2 s, then an alarm.
    c = _coordinator(evaluation_period_s=2.0, max_iterations=3, isolation_wait_s=0.5)
    plant = LagPlant(c, [1.0, 1.0, 1.0])
    plant.run(10.0)
    plant.T[0] = 5.0
    plant.tau_id[0] = 8.0
    plant.run(40.0, t_start=10.0)
    assert plant.seen_iterations == [1, 2, 3]
    recs = [e for e in c.events if e.kind == "reconfiguration"]
    assert [e.data["iteration"] for e in recs] == [1, 2, 3]
    # each iteration lasts evaluation_period_s = 2 s = 200 cycles
    assert recs[1].t_s - recs[0].t_s == pytest.approx(2.0, abs=1e-9)
    assert recs[2].t_s - recs[1].t_s == pytest.approx(2.0, abs=1e-9)
    alarm = c.events.of_kind("alarm")
    assert len(alarm) == 1 and "iteration bound" in alarm[0].data["reason"]
    assert alarm[0].t_s - recs[2].t_s == pytest.approx(2.0, abs=1e-9)
    assert c.phase is Phase.MONITORING and c.commands[0].mode == Mode.RUN
    # no new detection while the excursion that exhausted the iterations lasts
    assert len(c.events.of_kind("detection")) == 1


def test_lock_in_place_holds_everyone_at_the_stuck_position() -> None:
    c = _coordinator()
    plant = LagPlant(c, [1.0, 1.0, 1.0])
    plant.run(20.0)
    plant.stuck[1] = True
    stuck_at = plant.y[1]
    plant.run(40.0, t_start=20.0)
    iso = c.events.first("isolation")
    assert iso is not None and iso.node == 2 and iso.fault_class == FaultClass.LOCK_IN_PLACE
    assert iso.data["evidence"] == "status"
    hold = c.events.first("reconfiguration")
    assert hold is not None and hold.data["action"] == "hold"
    assert hold.data["safe_reference_mm"] == pytest.approx(stuck_at)
    assert c.phase is Phase.HOLDING
    for cmd in c.commands:
        assert cmd.mode == Mode.HOLD and cmd.reference_mm == pytest.approx(stuck_at)
    # every rope ends at the stuck one; the peer test (still while the peers move at
    # 10 mm/s) detects it after stuck_s = 0.3 s, long before the spread reaches delta
    assert max(abs(y - stuck_at) for y in plant.y) < 1e-3
    det = c.events.first("detection")
    assert det is not None and det.t_s == pytest.approx(20.3, abs=0.015)
    assert det.data["deviation_mm"] < 25.0


@pytest.mark.parametrize("strategy", ["paper", "combined"])
def test_hard_over_stops_the_healthy_nodes(strategy: str) -> None:
    c = _coordinator(strategy)
    plant = LagPlant(c, [1.0, 1.0, 1.0])
    plant.run(10.0)
    # node 3 runs away downwards at 100 mm/s whatever it is told
    plant.stuck[2] = True
    for k in range(200):
        t = 10.0 + k * DT
        for i in range(3):
            v = -100.0 if i == 2 else plant.velocity[i]
            volt = 12.0 if i == 2 else 1.0
            c.observe_status(i + 1, t, plant.y[i], v, volt, 100.0)
        plant.y[2] -= 1.0
        c.step(t)
    iso = c.events.first("isolation")
    assert iso is not None and iso.node == 3 and iso.fault_class == FaultClass.HARD_OVER
    stop = c.events.first("safe_stop")
    assert stop is not None and stop.data["stopped"] == [1, 2]
    assert c.events.first("alarm") is not None
    # the faulty drive cut and braked; every rope held at the faulty one's length,
    # followed at most track_limit_mm = 60 mm (this test rope never stops)
    assert [(cmd.sto, cmd.brake) for cmd in c.commands] == [(0, 0), (0, 0), (1, 1)]
    assert all(cmd.mode == Mode.HOLD for cmd in c.commands)
    assert {cmd.reference_mm for cmd in c.commands} == {stop.data["safe_reference_mm"] - 60.0}
    assert c.phase is Phase.STOPPED


def _runaway(c: Coordinator, plant: LagPlant, t0: float, n: int, speed: float,
             health: FaultClass | None = None, at: int = 0) -> None:
    """Node 3 runs away downwards at ``speed`` against a full drive for n cycles; from
    cycle ``at`` its supervisor reports ``health`` in COND (with 0 % confidence)."""
    for k in range(n):
        t = t0 + k * DT
        for i in range(3):
            v = -speed if i == 2 else plant.velocity[i]
            volt = 12.0 if i == 2 else 1.0
            c.observe_status(i + 1, t, plant.y[i], v, volt, 100.0)
        if health is not None and k >= at:
            c.observe_condition(3, t, 0.01, 25.0, 0.0, 0.0, health, 1.0)
        plant.y[2] -= speed * DT
        c.step(t)


def test_supervisor_report_revises_the_status_verdict() -> None:
    # The status test sees 50 mm/s (< hardover_speed 80 mm/s): FLOAT, safe stop. Two
    # seconds later the node's supervisor, which sees the current, reports HARD_OVER:
    # a new classification, and the stop stays.
    c = _coordinator()
    plant = LagPlant(c, [1.0, 1.0, 1.0])
    plant.run(10.0)
    _runaway(c, plant, 10.0, 500, 50.0, FaultClass.HARD_OVER, at=300)
    classes = [(e.fault_class, e.data["evidence"]) for e in c.events.of_kind("classification")]
    assert classes == [(FaultClass.FLOAT, "status"), (FaultClass.HARD_OVER, "supervisor")]
    assert c.events.of_kind("classification")[1].data["reclassified_from"] == "FLOAT"
    assert len(c.events.of_kind("safe_stop")) == 1
    assert c.phase is Phase.STOPPED and c.diagnosis is not None
    assert c.diagnosis.fault_class == FaultClass.HARD_OVER


def test_hold_becomes_stop_when_the_supervisor_reports_float() -> None:
    c = _coordinator()
    plant = LagPlant(c, [1.0, 1.0, 1.0])
    plant.run(20.0)
    plant.stuck[1] = True
    plant.run(25.0, t_start=20.0)
    assert c.phase is Phase.HOLDING
    for k in range(30):
        t = 25.0 + k * DT
        for i in range(3):
            c.observe_status(i + 1, t, plant.y[i], 0.0, 0.0, 100.0)
        c.observe_condition(2, t, 0.0, 25.0, 0.0, 0.0, FaultClass.FLOAT, 1.0)
        c.step(t)
    assert c.phase is Phase.STOPPED
    assert all(cmd.mode == Mode.HOLD for cmd in c.commands)
    assert [(cmd.sto, cmd.brake) for cmd in c.commands] == [(0, 0), (1, 1), (0, 0)]
    assert c.events.first("safe_stop") is not None


def test_hold_ignores_reports_about_other_nodes() -> None:
    # Holding for node 2's lock-in-place, node 1's supervisor reports LoE (it is being
    # held against its reference): the hold and its diagnosis stay.
    c = _coordinator()
    plant = LagPlant(c, [1.0, 1.0, 1.0])
    plant.run(20.0)
    plant.stuck[1] = True
    plant.run(25.0, t_start=20.0)
    assert c.phase is Phase.HOLDING
    n_events = len(c.events)
    plant.health[0] = FaultClass.LOSS_OF_EFFECTIVENESS
    plant.run(30.0, t_start=25.0)
    assert c.phase is Phase.HOLDING
    assert c.diagnosis is not None and c.diagnosis.node == 2
    assert [str(e.kind) for e in c.events[n_events:]] in ([], ["recovery"])


def test_strategy_none_and_local_only_log() -> None:
    for strategy in ("none", "local"):
        c = _coordinator(strategy)
        plant = LagPlant(c, [1.0, 1.0, 1.0])
        plant.run(10.0)
        plant.T[0] = 5.0
        plant.tau_id[0] = 8.0
        plant.run(40.0, t_start=10.0)
        assert _kinds(c) == ["detection", "isolation", "classification"]
        assert all(cmd.mode == Mode.RUN for cmd in c.commands)
        assert plant.seen_iterations == []
        assert c.commands[0].faulty_node == 1


def test_combined_waits_for_local_retuning_then_iterates() -> None:
    # (the follow band off: it holds the healthy lags to the faulty one, and the spread
    # then returns under delta before the grace ends; tested in test_procedure.py)
    c = _coordinator("combined", local_grace_s=3.0, isolation_wait_s=0.5, follow_band=0.0)
    plant = LagPlant(c, [1.0, 1.0, 1.0])
    plant.run(10.0)
    plant.T[0] = 5.0
    plant.tau_id[0] = 8.0
    plant.run(30.0, t_start=10.0)
    cls = c.events.first("classification")
    rec = c.events.first("reconfiguration")
    assert cls is not None and rec is not None
    assert rec.t_s - cls.t_s == pytest.approx(3.0, abs=1e-9)


def test_combined_local_retuning_that_works_needs_no_iteration() -> None:
    # The faulty node restores its own loop (T back to 1 s) two seconds after the
    # classification: the spread returns under delta within the grace period.
    # (the follow band off, as above)
    c = _coordinator("combined", local_grace_s=8.0, isolation_wait_s=0.5, resync_s=1.0,
                     follow_band=0.0)
    plant = LagPlant(c, [1.0, 1.0, 1.0])
    plant.run(10.0)
    plant.T[0] = 5.0
    plant.tau_id[0] = 8.0
    plant.run(16.0, t_start=10.0)
    cls = c.events.first("classification")
    assert cls is not None and cls.t_s < 16.0 and c.phase is Phase.LOCAL_WAIT
    plant.T[0] = 1.0
    plant.tau_id[0] = 4.0
    plant.run(60.0, t_start=16.0)
    assert c.events.first("reconfiguration") is None
    assert c.events.first("recovery") is not None


def test_silent_node_is_failed_by_the_watchdog_and_the_others_hold_at_its_length() -> None:
    # Node 3 (at 430 mm, the others at 400 mm) goes silent after k = 29. The watchdog
    # (watchdog_cycles = 3, a CiA 301 heartbeat consumer) treats it as failed at the
    # 3rd cycle without a frame, k = 32: the reference stops, never a loss of
    # effectiveness judged on its frozen last STATUS. Still silent at the status
    # timeout (10 cycles, k = 39) it is failed for good: isolated, every node in
    # SAFE_STOP (on its brake) with its last length, 430 mm, as the reference. Its
    # STATUS again at k = 60 clears the alarms; the safe state stays.
    c = _coordinator(status_timeout_s=0.1, watchdog_cycles=3)
    for k in range(100):
        t = k * DT
        for i in (1, 2) if 30 <= k < 60 else (1, 2, 3):
            c.observe_status(i, t, 430.0 if i == 3 else 400.0, 0.0, 0.0, 0.0)
        c.step(t)
    alarms = c.events.of_kind("alarm")
    assert [(a.node, a.data["reason"][:22]) for a in alarms] == [
        (3, "node silent for 3 cycl"), (3, "status timeout"),
        (3, "node silent for 10 cyc"), (3, "status resumed"), (3, "node heard again after")]
    assert [a.t_s for a in alarms] == pytest.approx([0.32, 0.39, 0.39, 0.60, 0.60], abs=1e-9)
    assert c.watchdog_holds == 1
    iso = c.events.first("isolation")
    assert iso is not None and iso.node == 3 and iso.data["evidence"] == "watchdog"
    assert iso.t_s == pytest.approx(0.39, abs=1e-9)
    assert iso.fault_class == FaultClass.UNKNOWN
    assert c.phase is Phase.HOLDING
    assert [cmd.mode for cmd in c.commands] == [Mode.SAFE_STOP] * 3
    assert [cmd.reference_mm for cmd in c.commands] == [430.0] * 3
    assert c.commands[0].faulty_mask == 0b100


def test_a_node_silent_for_3_cycles_stops_the_reference_until_it_is_heard() -> None:
    # Node 2 silent from k = 20 (lost frames on a lossy bus), heard again at k = 25:
    # its 3rd cycle without a frame is k = 22. From there the reference's rate falls by
    # T / governor_slew_s = 0.01 a cycle (0.99, 0.98, 0.97 of the ramp's 1 mm a cycle at
    # k = 22, 23, 24) and climbs back by as much once the node is heard (0.98, 0.99,
    # 1 at k = 25, 26, 27); nothing is isolated
    cfg = CoordinatorConfig(status_timeout_s=0.1)
    assert cfg.governor_slew_s == 1.0
    ref = ReferenceProfile.ramp(400.0, 600.0, 0.0, 2.0)  # 100 mm/s: 1 mm a cycle
    c = Coordinator(cfg, ref, n_nodes=3)
    refs = []
    for k in range(40):
        t = k * DT
        for i in (1, 3) if 20 <= k < 25 else (1, 2, 3):
            c.observe_status(i, t, 400.0, 0.0, 0.0, 0.0)
        c.step(t)
        refs.append(c.commands[0].reference_mm)
    assert c.watchdog_holds == 1 and c.events.first("isolation") is None
    steps = [refs[k] - refs[k - 1] for k in range(20, 29)]
    assert steps == pytest.approx([1.0, 1.0, 0.99, 0.98, 0.97, 0.98, 0.99, 1.0, 1.0],
                                  abs=1e-9)


def test_config_validation_names_parameter() -> None:
    with pytest.raises(ParameterError, match=r"delta_mm must be > 0 mm, got -1\.0"):
        CoordinatorConfig(delta_mm=-1.0)
    with pytest.raises(ParameterError, match="strategy must be one of"):
        CoordinatorConfig(strategy="fastest")
    with pytest.raises(ParameterError, match="max_iterations"):
        CoordinatorConfig(max_iterations=16)
    with pytest.raises(ParameterError, match="repeat must be one of"):
        CoordinatorConfig(repeat="forever")
    with pytest.raises(ConfigurationError, match="hardover_speed_mm_s"):
        CoordinatorConfig(runaway_speed_mm_s=50.0, hardover_speed_mm_s=40.0)
    with pytest.raises(TypeError):
        CoordinatorConfig(delta=25.0)  # type: ignore[call-arg]
    with pytest.raises(ParameterError, match=r"unknown key\(s\) \['delta'\]"):
        CoordinatorConfig.from_mapping({"delta": 25.0})
    cfg = CoordinatorConfig.from_mapping({"delta_mm": 30.0, "w1": 2.0, "strategy": "local"})
    assert cfg.delta_mm == 30.0 and cfg.strategy == "local"
    with pytest.raises(ParameterError, match="reference must be a ReferenceProfile"):
        Coordinator(CoordinatorConfig(), "steps")  # type: ignore[arg-type]


def test_receding_episode_ends_on_cond_health_when_the_emcy_is_lost() -> None:
    # The faulty node's HEALTHY EMCY never arrives (a lost frame), but its COND, sent
    # every 100 ms, says HEALTHY: the next iteration ends the episode all the same.
    c, plant = _loe_reported_at_10s(repeat="receding", evaluation_period_s=1.0)
    plant.run(14.5, t_start=10.0)
    plant.health[0] = FaultClass.HEALTHY  # COND only
    plant.run(17.0, t_start=14.5)
    rec = c.events.of_kind("recovery")
    assert len(rec) == 1 and rec[0].data["cleared"] is True
    assert rec[0].t_s == pytest.approx(15.0 + DT)
    assert c.phase is Phase.MONITORING and c.diagnosis is None


@pytest.mark.parametrize("repeat", ["receding", "resync"])
def test_total_failure_of_the_node_under_accommodation_is_answered(repeat: str) -> None:
    # Node 1, accommodated for a loss of effectiveness (its own report), then reports
    # lock-in-place: evidence as strong as the diagnosis's, but a total failure of the
    # same node, so the coordinator re-classifies and holds every node at the stuck rope
    # (receding: during the episode; resync: the episode has ended, a new detection).
    c, plant = _loe_reported_at_10s(repeat=repeat, evaluation_period_s=1.0)
    plant.T[0] = 5.0
    plant.run(40.0, t_start=10.0)
    assert c.events.of_kind("reconfiguration")
    plant.health[0] = FaultClass.LOCK_IN_PLACE
    plant.stuck[0] = True
    c.observe_emergency(1, 40.0, 0x7320, int(FaultClass.LOCK_IN_PLACE), 5)
    plant.run(45.0, t_start=40.0)
    assert c.phase is Phase.HOLDING
    cls = c.events.of_kind("classification")[-1]
    assert cls.fault_class == FaultClass.LOCK_IN_PLACE
    if repeat == "receding":  # still in the episode: a revision of its diagnosis
        assert cls.data["reclassified_from"] == "LOSS_OF_EFFECTIVENESS"
    else:  # the paper's episode had ended on re-synchronisation: a new detection
        assert "recovery" in _kinds(c)
    hold = [e for e in c.events.of_kind("reconfiguration") if e.data.get("action") == "hold"]
    assert hold and hold[0].node == 1
    assert c.command(2)[1] == Mode.HOLD
    assert c.command(2)[0] == pytest.approx(plant.y[0], abs=0.01)


def test_a_node_lost_before_it_reported_never_gives_a_nan_reference() -> None:
    # A rig's coordinator declares node 2 lost before every node has sent a STATUS
    # (its length still NaN): the safe stop's hold, and every later command, must be
    # lengths (a NaN CMD reference made the real-time rig's coordinator exit 1 with
    # "CMD_1.reference_mm must be in [0, 2000] mm, got nan"); the unknown rope's
    # hold is the last reference sent, which the profile gave at the last step.
    c = _coordinator()
    c.step(0.0)
    sent = c.commands[0].reference_mm
    assert math.isfinite(sent)
    c.node_lost(2, 0.01, 3)
    for k in range(1, 20):
        c.step(0.01 * k)
        for cmd in c.commands:
            assert math.isfinite(cmd.reference_mm)
    assert all(cmd.reference_mm == pytest.approx(sent) for cmd in c.commands)


@pytest.mark.parametrize("stopped", [False, True])
@pytest.mark.parametrize("stop", ["node_lost", "bus_babbling"])
def test_a_node_lost_or_a_babbler_above_the_schedule_keeps_every_rope_in_its_safe_stop(
        stop: str, stopped: bool) -> None:
    # node_lost's and bus_babbling's commands are SAFE_STOP (every rope on its brake at
    # its last length) and stay so: the procedure's STOPPED phase alone gives HOLD, a
    # hold by control, which the next step sent in place of the safe stop; so also
    # where the procedure had stopped already (a float's or hard-over's response)
    c = _coordinator()
    c.step(0.0)
    if stopped:
        c.procedure.phase = Phase.STOPPED
        c.procedure.hold_mm = [c.commands[0].reference_mm] * 3
        c.step(0.005)
        assert [cmd.mode for cmd in c.commands] == [Mode.HOLD] * 3
    if stop == "node_lost":
        c.node_lost(2, 0.01, 10)
    else:
        c.bus_babbling(0.01, 40, top_id=0x000)  # above every id of the schedule
    if not stopped:
        assert [cmd.mode for cmd in c.commands] == [Mode.SAFE_STOP] * 3
    for k in range(2, 12):
        c.step(0.01 * k)
        assert [cmd.mode for cmd in c.commands] == [Mode.SAFE_STOP] * 3
    assert c.phase is Phase.STOPPED
