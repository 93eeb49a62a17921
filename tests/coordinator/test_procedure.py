"""The Fig. 7 decisions (:class:`Procedure`) on condition data alone, without frames.

Each test builds the node views a coordinator would hold, feeds them to
:meth:`Procedure.decide` cycle by cycle, and checks the directive and the episode
record against the procedure's own definitions (docs/interfaces.md, CMD signals): the
detection after ``confirm_cycles`` cycles above delta, the hold at the stuck rope's
length, the iteration 0 that announces an episode, the iteration bound.
"""

from __future__ import annotations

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


def test_detection_after_confirm_cycles_then_hold_at_the_stuck_length() -> None:
    cfg = CoordinatorConfig(delta_mm=25.0, confirm_cycles=3, stuck_s=0.3)
    p = Procedure(cfg, EventLog(), 3)
    views = _views([400.0, 400.0, 400.0])
    for k in range(5):
        d = p.decide(k * DT, views, _lengths(views))
        assert d.mode == Mode.RUN and d.hold_mm is None and d.faulty_node == 0
    # node 2 stuck at 430 mm while driven at 6 V: spread 30 mm > delta
    for k in range(5, 5 + 3):
        views[1].update_status(k * DT, 430.0, 0.0, 6.0, 100.0, 1.0, 20.0, 3.0)
        p.decide(k * DT, views, _lengths(views))
    assert p.events.first("detection") is not None
    assert p.events.first("detection").t_s == 7 * DT  # the 3rd cycle above delta
    assert p.phase is Phase.ISOLATING
    # lock-in-place evidence needs stuck_s = 0.3 s = 30 STATUS frames
    k = 8
    while p.phase is Phase.ISOLATING and k < 100:
        views[1].update_status(k * DT, 430.0, 0.0, 6.0, 100.0, 1.0, 20.0, 3.0)
        d = p.decide(k * DT, views, _lengths(views))
        k += 1
    assert views[1].stuck_cycles == 30
    assert p.phase is Phase.HOLDING
    assert d.mode == Mode.HOLD and d.hold_mm == [430.0, 430.0, 430.0]
    assert d.faulty_node == 2 and d.fault_class == FaultClass.LOCK_IN_PLACE
    assert p.episode.faults[2].evidence == "status"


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
    assert d.mode == Mode.SAFE_STOP and d.hold_mm == [450.0, 400.0, 400.0]
    assert d.fault_class == FaultClass.FLOAT
