"""The Fig. 7 decisions (:class:`Procedure`) on condition data alone, without frames.

Each test builds the node views a coordinator would hold, feeds them to
:meth:`Procedure.decide` cycle by cycle, and checks the directive and the episode
record against the procedure's own definitions (docs/interfaces.md, CMD signals): the
detection after ``confirm_cycles`` cycles above delta, the hold at the stuck rope's
length, the iteration 0 that announces an episode, the iteration bound.
"""

from __future__ import annotations

import math

import pytest

from ftcnet.coordinator import CoordinatorConfig, EventLog, NodeView
from ftcnet.coordinator.procedure import Phase, Procedure
from ftcnet.fieldbus.enums import FaultClass, Mode

DT = 0.01


def _views(lengths: list[float]) -> list[NodeView]:
    views = [NodeView(i + 1) for i in range(len(lengths))]
    for v, y in zip(views, lengths, strict=True):
        v.update_status(0.0, y, 0.0, 0.0, 100.0, 1.0, 20.0, 3.0)
        v.update_condition(0.0, 9.43, 4.0, 15.5, 90.0, int(FaultClass.HEALTHY), 2.0)
    return views


def _lengths(views: list[NodeView]) -> list[float]:
    return [v.length_mm for v in views]


def test_an_excursion_is_a_fault_only_with_condition_data_then_hold_at_the_stuck_length(
) -> None:
    # Node 2 stuck at 430 mm while driven at 6 V: the spread, 30 mm, exceeds delta
    # (25 mm) from cycle 5 but stays below weak_evidence_factor * delta = 50 mm, so the
    # excursion is the objective missed, not a fault, until the condition data explain
    # it: the lock-in-place test needs stuck_s = 0.3 s = 30 STATUS frames (k = 34).
    cfg = CoordinatorConfig(delta_mm=25.0, confirm_cycles=3, stuck_s=0.3,
                            length_filter_s=0.0)
    p = Procedure(cfg, EventLog(), 3)
    views = _views([400.0, 400.0, 400.0])
    for k in range(5):
        d = p.decide(k * DT, views, _lengths(views))
        assert d.mode == Mode.RUN and d.hold_mm is None and d.faulty_node == 0
    k = 5
    while p.phase is not Phase.HOLDING and k < 100:
        views[1].update_status(k * DT, 430.0, 0.0, 6.0, 100.0, 1.0, 20.0, 3.0)
        d = p.decide(k * DT, views, _lengths(views))
        if k == 7:  # the 3rd cycle above delta: desynchronised, nothing logged
            assert p.phase is Phase.ISOLATING and list(p.events) == []
        k += 1
    assert views[1].stuck_cycles == 30 and k - 1 == 34
    det = p.events.first("detection")
    assert det is not None and det.t_s == 34 * DT
    assert p.phase is Phase.HOLDING
    # every rope on its brake first (SAFE_STOP, 5 CMDs: the healthy ropes would run on
    # past the stuck one by their drives' stopping distance), then held by control
    modes = [d.mode]
    for k in range(35, 41):
        views[1].update_status(k * DT, 430.0, 0.0, 0.0, 100.0, 1.0, 20.0, 3.0)
        modes.append(p.decide(k * DT, views, _lengths(views)).mode)
    assert modes == [Mode.SAFE_STOP] * 5 + [Mode.HOLD] * 2
    assert d.hold_mm == [430.0, 430.0, 430.0]
    assert d.faulty_node == 2 and d.fault_class == FaultClass.LOCK_IN_PLACE
    assert d.faulty_mask == 0b010
    assert p.episode.faults[2].evidence == "status"


def test_an_excursion_without_condition_data_that_resynchronises_logs_nothing() -> None:
    # 30 mm for 0.5 s, then back: below 2 delta and no condition data: no detection
    cfg = CoordinatorConfig(delta_mm=25.0, resync_s=0.1, length_filter_s=0.0)
    p = Procedure(cfg, EventLog(), 3)
    views = _views([400.0, 400.0, 400.0])
    for k in range(100):
        y = 430.0 if 10 <= k < 60 else 400.0
        views[1].update_status(k * DT, y, 0.0, 0.0, 100.0, 1.0, 20.0, 3.0)
        p.decide(k * DT, views, _lengths(views))
    assert list(p.events) == [] and p.phase is Phase.MONITORING


def test_node_report_starts_a_receding_episode_announced_by_iteration_0() -> None:
    cfg = CoordinatorConfig(repeat="receding", evaluation_period_s=1.0)
    p = Procedure(cfg, EventLog(), 3)
    views = _views([400.0, 401.0, 402.0])  # synchronised: no spread detection
    p.decide(0.0, views, _lengths(views))
    views[2].emcy_class = int(FaultClass.LOSS_OF_EFFECTIVENESS)
    p.report(3, int(FaultClass.LOSS_OF_EFFECTIVENESS))
    assert p.episode.node_report
    p.decide(DT, views, _lengths(views))  # detection on the node's report
    assert p.phase is Phase.ISOLATING and not p.episode.node_report
    d = p.decide(2 * DT, views, _lengths(views))  # supervisor evidence: iteration 1
    assert p.phase is Phase.RECONFIGURING and p.episode.receding
    assert (d.mode, d.faulty_node, d.iteration) == (Mode.RECONFIGURE, 3, 0)
    d = p.decide(3 * DT, views, _lengths(views))
    assert d.iteration == 1
    # 1 s later (100 cycles) the next iteration; the announce is not repeated
    its = [p.decide((4 + k) * DT, views, _lengths(views)).iteration for k in range(100)]
    assert its[-1] == 2 and 0 not in its
    # the node clears its report: at the next evaluation the episode ends, cleared
    views[2].emcy_class = None
    for k in range(100):
        d = p.decide((104 + k) * DT, views, _lengths(views))
    assert p.phase is Phase.MONITORING and p.diagnosis is None
    assert d.faulty_node == 0 and d.mode == Mode.RUN
    rec = p.events.first("recovery")
    assert rec is not None and rec.data["cleared"] is True


def test_iteration_bound_ends_the_episode_with_an_alarm() -> None:
    cfg = CoordinatorConfig(evaluation_period_s=0.1, max_iterations=3, isolation_wait_s=0.0)
    p = Procedure(cfg, EventLog(), 3)
    views = _views([400.0, 400.0, 400.0])
    views[0].update_condition(0.0, 9.43, 6.0, 15.5, 90.0, int(FaultClass.HEALTHY), 2.0)
    views[0].update_status(0.0, 450.0, 0.0, 0.0, 100.0, 1.0, 20.0, 3.0)
    its = []
    for k in range(200):
        its.append(p.decide(k * DT, views, _lengths(views)).iteration)
    # tau 6 s off the nominal 4 s by 50 % > model_tolerance 25 %: isolated on the model
    iso = p.events.first("isolation")
    assert iso is not None and iso.node == 1 and iso.data["evidence"] == "model"
    alarm = [e for e in p.events if e.kind == "alarm"]
    assert alarm and alarm[0].data["iterations"] == 3
    assert max(its) == 3 and p.iteration == 0


def test_total_failure_of_the_accommodated_node_escalates_to_a_stop() -> None:
    cfg = CoordinatorConfig(evaluation_period_s=1.0, isolation_wait_s=0.0)
    p = Procedure(cfg, EventLog(), 3)
    views = _views([400.0, 400.0, 400.0])
    views[0].update_condition(0.0, 9.43, 6.0, 15.5, 90.0, int(FaultClass.HEALTHY), 2.0)
    views[0].update_status(0.0, 450.0, 0.0, 0.0, 100.0, 1.0, 20.0, 3.0)
    for k in range(10):
        p.decide(k * DT, views, _lengths(views))
    assert p.phase is Phase.RECONFIGURING and p.episode.primary == 1
    views[0].emcy_class = int(FaultClass.FLOAT)
    p.report(1, int(FaultClass.FLOAT))
    assert p.episode.escalation
    d = p.decide(10 * DT, views, _lengths(views))
    assert p.phase is Phase.STOPPED
    # every rope on its brake for 5 CMDs (SAFE_STOP), then held by control at the
    # floating rope's length, its own brake engaged for good (CMD brake)
    assert d.mode == Mode.SAFE_STOP and d.hold_mm == [450.0, 450.0, 450.0]
    for k in range(11, 15):
        assert p.decide(k * DT, views, _lengths(views)).mode == Mode.SAFE_STOP
    d = p.decide(15 * DT, views, _lengths(views))
    assert d.mode == Mode.HOLD and d.hold_mm == [450.0, 450.0, 450.0]
    assert d.fault_class == FaultClass.FLOAT
    assert (d.brake_mask, d.sto_mask) == (0b001, 0b001)


def test_a_tracked_node_is_classified_again_on_its_report_while_the_crane_is_stopped(
) -> None:
    # Envelope draw two_faults, seed 11821: node 3 floats (every rope stopped), then
    # node 2 floats on its held rope; its first report is a loss of effectiveness (the
    # residual's alarm, 0.43 s), its FLOAT comes 0.9 s later. The stopped crane runs no
    # total-failure tests: the class followed the first report and stayed wrong. Now
    # node 2's class follows its report, and its drive is cut and braked.
    cfg = CoordinatorConfig(length_filter_s=0.0)
    p = Procedure(cfg, EventLog(), 3)
    views = _views([400.0, 400.0, 400.0])
    views[2].emcy_class = int(FaultClass.FLOAT)
    p.report(3, int(FaultClass.FLOAT))
    d = p.decide(0.0, views, _lengths(views))
    assert p.phase is Phase.STOPPED and (d.brake_mask, d.sto_mask) == (0b100, 0b100)
    loe, flt = int(FaultClass.LOSS_OF_EFFECTIVENESS), int(FaultClass.FLOAT)
    views[1].emcy_class = loe
    p.report(2, loe)
    p.decide(DT, views, _lengths(views))
    assert p.episode.faults[2].fault_class == FaultClass.LOSS_OF_EFFECTIVENESS
    views[1].emcy_class = flt
    p.report(2, flt)
    d = p.decide(2 * DT, views, _lengths(views))
    cls = [(e.node, e.fault_class) for e in p.events if e.kind == "classification"]
    assert cls == [(3, FaultClass.FLOAT), (2, FaultClass.LOSS_OF_EFFECTIVENESS),
                   (2, FaultClass.FLOAT)]
    assert p.episode.faults[2].fault_class == FaultClass.FLOAT
    assert p.phase is Phase.STOPPED and (d.brake_mask, d.sto_mask) == (0b110, 0b110)


def test_an_episode_on_weaker_evidence_becomes_receding_on_the_nodes_report() -> None:
    # Issue 14, larger resistance faults: the spread detection (here the model rule,
    # tau 6 s against the nominal 4 s) comes before the node's own EMCY; once the report
    # arrives the episode lasts as long as it does (receding), instead of ending with
    # "iteration bound reached without re-synchronisation".
    cfg = CoordinatorConfig(repeat="receding", evaluation_period_s=0.1, max_iterations=3,
                            isolation_wait_s=0.0, length_filter_s=0.0)
    p = Procedure(cfg, EventLog(), 3)
    views = _views([400.0, 400.0, 400.0])
    views[0].update_condition(0.0, 9.43, 6.0, 15.5, 90.0, int(FaultClass.HEALTHY), 2.0)
    views[0].update_status(0.0, 450.0, 0.0, 0.0, 100.0, 1.0, 20.0, 3.0)
    for k in range(15):
        p.decide(k * DT, views, _lengths(views))
    assert p.diagnosis is not None and p.diagnosis.evidence == "model"
    assert not p.episode.receding
    views[0].emcy_class = int(FaultClass.LOSS_OF_EFFECTIVENESS)
    views[0].update_condition(0.15, 9.43, 6.0, 15.5, 90.0,
                              int(FaultClass.LOSS_OF_EFFECTIVENESS), 2.0)
    p.report(1, int(FaultClass.LOSS_OF_EFFECTIVENESS))
    for k in range(15, 300):
        p.decide(k * DT, views, _lengths(views))
    assert p.episode.receding and p.phase is Phase.RECONFIGURING
    assert p.diagnosis is not None and p.diagnosis.evidence == "supervisor"
    assert [e for e in p.events if e.kind == "alarm"] == []


def test_a_second_fault_is_isolated_and_tracked_beside_the_first() -> None:
    # Issue 14: node 1 under accommodation, then node 3 reports its own loss of
    # effectiveness: node 3 is isolated on its report, both are in the CMD's
    # faulty_mask (bits 0 and 2), and node 1 stays the node the others match.
    cfg = CoordinatorConfig(repeat="receding", evaluation_period_s=1.0,
                            length_filter_s=0.0)
    p = Procedure(cfg, EventLog(), 3)
    views = _views([400.0, 400.0, 400.0])
    loe = int(FaultClass.LOSS_OF_EFFECTIVENESS)
    views[0].emcy_class = loe
    p.report(1, loe)
    for k in range(50):
        d = p.decide(k * DT, views, _lengths(views))
    assert d.faulty_node == 1 and d.faulty_mask == 0b001
    views[2].emcy_class = loe
    p.report(3, loe)
    d = p.decide(50 * DT, views, _lengths(views))
    iso = [e for e in p.events if e.kind == "isolation"]
    assert [(e.node, e.data["evidence"]) for e in iso] == [(1, "supervisor"), (3, "supervisor")]
    assert iso[1].data["faulty_nodes"] == [1, 3]
    assert sorted(p.episode.faults) == [1, 3]
    assert d.faulty_node == 1 and d.faulty_mask == 0b101
    # node 1 recovers: node 3 becomes the node under accommodation
    views[0].emcy_class = None
    for k in range(51, 400):
        d = p.decide(k * DT, views, _lengths(views))
    assert d.faulty_node == 3 and d.faulty_mask == 0b100


def test_two_standing_reports_are_both_isolated_when_the_spread_detects() -> None:
    # Envelope draw two_faults, seed 13625 (strategy none): node 2's loss of
    # effectiveness and node 3's resistance fault were reported while no episode was
    # open (the ropes synchronised); the spread detected later. The episode isolates
    # the rope the spread came from (rope 3, off the others' median by 35 mm against
    # node 2's 25) and, in the same cycle, tracks node 2 beside it: both in the mask.
    cfg = CoordinatorConfig(delta_mm=25.0, confirm_cycles=3, length_filter_s=0.0)
    p = Procedure(cfg, EventLog(), 3)
    views = _views([400.0, 400.0, 400.0])
    loe = int(FaultClass.LOSS_OF_EFFECTIVENESS)
    for n in (2, 3):
        views[n - 1].emcy_class = loe
        p.report(n, loe)
    d = p.decide(0.0, views, _lengths(views))
    assert d.faulty_mask == 0 and [e for e in p.events if e.kind == "isolation"] == []
    lengths = [400.0, 390.0, 430.0]
    for k in range(1, 10):
        for v, y in zip(views, lengths, strict=True):
            v.update_status(k * DT, y, 0.0, 0.0, 100.0, 1.0, 20.0, 3.0)
        d = p.decide(k * DT, views, _lengths(views))
    iso = [e for e in p.events if e.kind == "isolation"]
    assert [e.node for e in iso] == [3, 2] and iso[0].t_s == iso[1].t_s
    assert iso[1].data["faulty_nodes"] == [2, 3]
    assert d.faulty_node == 3 and d.faulty_mask == 0b110


def test_the_reference_slows_while_a_faulty_actuator_saturates() -> None:
    # Synchronised to the slowest actuator: node 1 diagnosed (LoE) at 12 V, the spread
    # at 0.5 delta: the rate goes (slew 1 per s) to (0.7 - 0.5) / (0.7 - 0.3) = 0.5;
    # at 0.8 delta to 0; the drive back inside its range for governor_hold_s = 0.5 s,
    # it returns to 1.
    cfg = CoordinatorConfig(delta_mm=20.0, length_filter_s=0.0, repeat="receding")
    p = Procedure(cfg, EventLog(), 3)
    views = _views([400.0, 400.0, 400.0])
    loe = int(FaultClass.LOSS_OF_EFFECTIVENESS)
    views[0].emcy_class = loe
    p.report(1, loe)

    def run(k0: int, n: int, y1: float, u1: float) -> float:
        d = None
        for k in range(k0, k0 + n):
            views[0].update_status(k * DT, y1, 0.0, u1, 100.0, 1.0, 20.0, 3.0)
            d = p.decide(k * DT, views, _lengths(views))
        assert d is not None
        return d.rate

    assert run(0, 10, 400.0, 6.0) == 1.0  # not saturated
    assert run(10, 200, 410.0, 12.0) == pytest.approx(0.5)
    assert run(210, 200, 416.0, 12.0) == pytest.approx(0.0, abs=1e-9)
    assert run(410, 40, 416.0, 6.0) == pytest.approx(0.0, abs=1e-9)  # within the hold
    assert run(450, 200, 416.0, 6.0) == pytest.approx(1.0)


@pytest.mark.parametrize("strategy", ["paper", "combined"])
def test_the_reference_slows_to_a_saturated_actuator_it_has_not_diagnosed(
        strategy: str) -> None:
    # Issue 14 (gamma 0.48 on actuator 3 at 31.6 s, seed 42042: the spread above delta
    # for 16.8 s under local, 2.1 s under combined, 0 under paper): node 1 reports a
    # loss of effectiveness itself (EMCY and COND) and drives at 12 V; the spread of
    # 0.5 delta is below delta, so nothing is diagnosed yet (repeat "resync"), and the
    # rate still goes to
    # (0.7 - 0.5) / (0.7 - 0.3) = 0.5; not without the report (a saturated drive
    # alone: a healthy node at its limit on a ramp). Strategies "none" and "local" never
    # govern.
    loe = int(FaultClass.LOSS_OF_EFFECTIVENESS)
    for strat, want, reported in ((strategy, 0.5, True), (strategy, 1.0, False),
                                  ("none", 1.0, True), ("local", 1.0, True)):
        cfg = CoordinatorConfig(delta_mm=20.0, length_filter_s=0.0, strategy=strat)
        p = Procedure(cfg, EventLog(), 3)
        views = _views([400.0, 400.0, 400.0])
        if reported:
            views[0].emcy_class = loe
            views[0].update_condition(0.0, 9.43, 4.0, 15.5, 90.0, loe, 2.0)
            p.report(1, loe)
        d = None
        for k in range(200):
            # moving (10 mm/s: not stuck), 10 mm (0.5 delta) from the others
            views[0].update_status(k * DT, 410.0, 10.0, 12.0, 100.0, 1.0, 20.0, 3.0)
            d = p.decide(k * DT, views, _lengths(views))
        assert d is not None and p.diagnosis is None
        assert d.rate == pytest.approx(want)


def test_the_reference_waits_for_a_faulty_loop_it_cannot_match() -> None:
    # governor_on_spread: with a diagnosed loss of effectiveness the rate follows
    # the spread alone: 0.5 delta -> (0.7 - 0.5) / (0.7 - 0.3) = 0.5 at 6 V, and back
    # to 1 once the spread is below 0.3 delta.
    cfg = CoordinatorConfig(delta_mm=20.0, length_filter_s=0.0, repeat="receding",
                            governor_on_spread=True)
    p = Procedure(cfg, EventLog(), 3)
    views = _views([400.0, 400.0, 400.0])
    loe = int(FaultClass.LOSS_OF_EFFECTIVENESS)
    views[0].emcy_class = loe
    views[0].update_condition(0.0, 9.43, 9.0, 37.8, 90.0, loe, 2.0)
    p.report(1, loe)

    def run(k0: int, n: int, y1: float) -> float:
        d = None
        for k in range(k0, k0 + n):
            views[0].update_status(k * DT, y1, 0.0, 6.0, 100.0, 1.0, 20.0, 3.0)
            d = p.decide(k * DT, views, _lengths(views))
        assert d is not None
        return d.rate

    assert run(0, 10, 400.0) == 1.0
    assert run(10, 200, 410.0) == pytest.approx(0.5)
    assert run(210, 200, 403.0) == pytest.approx(1.0)


def _loe_reported(strategy: str, lengths: list[float], k_mm_s_v: float,
                  eps_s: float) -> tuple[Procedure, list[NodeView]]:
    """A procedure (delta 20 mm, no length filter) whose node 1 reports a loss of
    effectiveness (EMCY and COND with ``k_mm_s_v``, ``eps_s``)."""
    cfg = CoordinatorConfig(delta_mm=20.0, length_filter_s=0.0, strategy=strategy)
    p = Procedure(cfg, EventLog(), 3)
    views = _views(lengths)
    loe = int(FaultClass.LOSS_OF_EFFECTIVENESS)
    views[0].emcy_class = loe
    views[0].update_condition(0.0, k_mm_s_v, 4.0, 15.5, 90.0, loe, eps_s)
    p.report(1, loe)
    return p, views


def test_the_governor_keeps_its_rate_while_a_length_is_not_known() -> None:
    # A rig where node 1's length is not known yet (NaN): the spread is
    # NaN. Node 1 reports a loss of effectiveness at 12 V, so the governor is active;
    # a NaN spread must leave the rate where it was (1.0 here), never NaN (a NaN rate
    # made the CMD reference NaN: the real-time rig's coordinator exited 1 with
    # "CMD_1.reference_mm must be in [0, 2000] mm, got nan").
    p, views = _loe_reported("combined", [400.0, 400.0, 400.0], 9.43, 2.0)
    for k in range(50):
        views[0].update_status(k * DT, 410.0, 10.0, 12.0, 100.0, 1.0, 20.0, 3.0)
        d = p.decide(k * DT, views, [math.nan, 400.0, 400.0])
        assert math.isfinite(d.rate) and d.rate == 1.0


# --- the follow band (strategy combined, docs/design.md §17.6) ------------------------


def _follow_case(strategy: str, lengths: list[float], r_mm: float) -> list[float]:
    """Node 1 reports a loss of effectiveness; the shifts of the references after one
    decision at profile reference ``r_mm`` with the ropes at ``lengths``."""
    p, views = _loe_reported(strategy, lengths, 5.7, 3.0)
    d = p.decide(0.0, views, lengths, reference_mm=r_mm)
    return list(d.follow_mm) if d.follow_mask else [0.0, 0.0, 0.0]


def test_the_follow_band_shifts_a_healthy_reference_back_by_gain_times_the_excess() -> None:
    # The faulty rope at 700 mm: node 2 is 12 mm from it, node 3 0.5 mm. The band is
    # follow_band delta = 0.05 x 20 = 1 mm, the gain 15: node 2's reference goes
    # towards it by 15 x (12 - 1) = 165 mm, capped at follow_max delta = 4 x 20 = 80
    # mm; node 3 is inside the band, the faulty node 1 keeps the profile.
    cfg = CoordinatorConfig()
    assert (cfg.follow_band, cfg.follow_gain, cfg.follow_max) == (0.05, 15.0, 4.0)
    assert _follow_case("combined", [700.0, 712.0, 700.5], 900.0) == [0.0, -80.0, 0.0]
    # 4 mm above it: 15 x (4 - 1) = 45 mm down, below the cap; 4 mm below: 45 mm up,
    # whichever way the profile goes
    for r in (900.0, 300.0):
        assert _follow_case("combined", [700.0, 704.0, 700.5], r) == [0.0, -45.0, 0.0]
        assert _follow_case("combined", [700.0, 696.0, 700.5], r) == [0.0, 45.0, 0.0]
    # both healthy ropes out of the band, on either side
    assert _follow_case("combined", [700.0, 690.0, 703.0], 900.0) == [0.0, 80.0, -30.0]


@pytest.mark.parametrize("strategy", ["none", "paper", "local"])
def test_the_follow_band_is_the_combined_strategy_only(strategy: str) -> None:
    assert _follow_case(strategy, [700.0, 712.0, 700.5], 900.0) == [0.0, 0.0, 0.0]


@pytest.mark.parametrize(("key", "value"), [("follow_band", 1.5), ("follow_band", -0.1),
                                            ("follow_gain", -1.0), ("follow_max", 11.0)])
def test_a_follow_setting_out_of_its_range_is_refused_by_name(key: str, value: float) -> None:
    with pytest.raises(ValueError, match=key):
        CoordinatorConfig(**{key: value})


@pytest.mark.parametrize(("y1_mm", "waits"), [(460.0, True), (380.0, False)])
def test_a_rope_held_by_the_lead_band_is_no_lock_in_place(y1_mm: float, waits: bool) -> None:
    # The reference rises at 500 mm, ropes 2 and 3 rise at 20 mm/s (>= peer_moving x
    # stuck speed = 10 mm/s) from 400 and 405 mm, rope 1 stands undriven (0 V). At
    # 460 mm it leads the slowest rope by 60 mm >= delta = 25 mm along sign(r - y): the
    # nodes' law of eq. (28) holds it at its load feedforward (Paper28Sync; 0 V here:
    # none identified), and its standing is no
    # evidence. At 380 mm it is the slowest: 30 cycles (stuck_s = 0.3 s) of standing
    # while the peers move are the lock-in-place evidence.
    from ftcnet.actuator.controller import Paper28Sync

    cfg = CoordinatorConfig(delta_mm=25.0, stuck_s=0.3, length_filter_s=0.0)
    sync = Paper28Sync(kf=0.5, delta_mm=cfg.delta_mm)
    assert (sync(6.0, y1_mm, 500.0, [400.0, 405.0], 0.0) == 0.0) is waits  # the law
    p = Procedure(cfg, EventLog(), 3)
    views = _views([y1_mm, 400.0, 405.0])
    still = []
    for k in range(40):
        t = k * DT
        views[0].update_status(t, y1_mm, 0.0, 0.0, 100.0, 1.0, 20.0, 3.0)
        views[1].update_status(t, 400.0 + 0.2 * k, 20.0, 6.0, 100.0, 1.0, 20.0, 3.0)
        views[2].update_status(t, 405.0 + 0.2 * k, 20.0, 6.0, 100.0, 1.0, 20.0, 3.0)
        p.decide(t, views, _lengths(views), reference_mm=500.0)
        still.append(views[0].still_cycles)
    locked = [f for f in p.episode.faults.values() if f.fault_class == FaultClass.LOCK_IN_PLACE]
    if waits:
        assert max(still) == 0 and locked == []
    else:
        assert max(still) >= 30
        assert [f.node for f in locked] == [1] and locked[0].evidence == "status"
