"""Isolation and classification (Fig. 7 step 3) on constructed node views."""

from __future__ import annotations

import pytest

from ftcnet.coordinator import CoordinatorConfig, NodeView, isolate
from ftcnet.fieldbus.enums import FaultClass

CFG = CoordinatorConfig()  # 10 ms period: stuck_s = runaway_s = 0.3 s = 30 cycles


def _views(lengths: tuple[float, float, float] = (500.0, 500.0, 500.0)) -> list[NodeView]:
    views = []
    for i, y in enumerate(lengths):
        v = NodeView(i + 1)
        v.length_mm = v.length_f_mm = y
        v.perf_index_mm_s = 100.0
        v.update_condition(0.0, 9.43, 4.0, 15.5, 90.0, FaultClass.HEALTHY, 1.0)
        views.append(v)
    return views


def _status(v: NodeView, n: int, velocity: float, voltage: float) -> None:
    for k in range(n):
        v.update_status(0.01 * k, v.length_mm, velocity, voltage, v.perf_index_mm_s,
                        CFG.stuck_speed_mm_s, CFG.runaway_speed_mm_s, CFG.drive_v)


def test_all_healthy_is_inconclusive_without_fallback() -> None:
    assert isolate(_views(), CFG) is None


def test_supervisor_report_wins_and_most_confident_is_chosen() -> None:
    views = _views()
    views[1].update_condition(1.0, 9.4, 8.0, 23.0, 70.0, FaultClass.LOSS_OF_EFFECTIVENESS, 1.0)
    views[2].update_condition(1.0, 9.4, 6.0, 20.0, 95.0, FaultClass.LOSS_OF_EFFECTIVENESS, 1.0)
    iso = isolate(views, CFG)
    assert iso is not None
    assert (iso.node, iso.fault_class, iso.evidence) == (3, FaultClass.LOSS_OF_EFFECTIVENESS,
                                                         "supervisor")
    # An EMCY counts as certain and beats a COND report.
    views[0].emcy_class = FaultClass.LOCK_IN_PLACE
    iso = isolate(views, CFG)
    assert iso is not None and iso.node == 1 and iso.fault_class == FaultClass.LOCK_IN_PLACE
    assert iso.total_failure


@pytest.mark.parametrize("lengths, node", [
    ((480.0, 500.0, 531.0), 3),  # rope 3 off the others' median (490) by 41 mm
    ((480.0, 531.0, 500.0), 2),  # node 2's rope off by 41 mm, node 3's by 5.5
])
def test_two_equally_sure_reports_name_the_rope_the_spread_came_from(
        lengths: tuple[float, float, float], node: int) -> None:
    # Nodes 2 and 3 stand by an EMCY each (a second fault while the first node still
    # reports its own): the isolation names the one whose filtered rope length is
    # farther from the median of the others' (envelope draw two_faults, seed 15126: by
    # the node order node 2 was named for rope 3, the highest).
    views = _views(lengths)
    views[1].emcy_class = views[2].emcy_class = FaultClass.LOSS_OF_EFFECTIVENESS
    iso = isolate(views, CFG)
    assert iso is not None and iso.node == node and iso.evidence == "supervisor"
    # excluded nodes still count in the others' median
    iso = isolate(views, CFG, exclude={1})
    assert iso is not None and iso.node == node


def test_low_confidence_reports_are_ignored() -> None:
    views = _views()
    views[0].update_condition(1.0, 9.4, 8.0, 23.0, 20.0, FaultClass.LOSS_OF_EFFECTIVENESS, 1.0)
    # confidence 20 % < 50 %: neither the report nor the model (tau 8 s) counts
    assert isolate(views, CFG) is None


def test_total_failure_reports_need_no_identification_confidence() -> None:
    # A floating actuator's identification collapses (confidence 0 %), but its
    # supervisor's stall/runaway verdict does not rest on it.
    views = _views()
    views[1].update_condition(1.0, 0.01, 25.5, 0.0, 0.0, FaultClass.FLOAT, 1.0)
    iso = isolate(views, CFG)
    assert iso is not None and (iso.node, iso.fault_class, iso.evidence) == (
        2, FaultClass.FLOAT, "supervisor")


def test_stuck_rope_is_lock_in_place_after_stuck_s() -> None:
    views = _views()
    _status(views[1], 29, velocity=0.2, voltage=6.0)
    assert isolate(views, CFG) is None  # 29 cycles < 30
    _status(views[1], 30, velocity=0.2, voltage=6.0)
    iso = isolate(views, CFG)
    assert iso is not None and (iso.node, iso.fault_class, iso.evidence) == (
        2, FaultClass.LOCK_IN_PLACE, "status")
    # A rope at rest without drive is not stuck.
    views2 = _views()
    _status(views2[1], 100, velocity=0.0, voltage=0.5)
    assert isolate(views2, CFG) is None


@pytest.mark.parametrize(
    ("velocity", "voltage", "expected"),
    [(100.0, -12.0, FaultClass.HARD_OVER), (40.0, -8.0, FaultClass.FLOAT),
     (-100.0, 12.0, FaultClass.HARD_OVER)],
)
def test_runaway_against_the_drive(velocity: float, voltage: float, expected: FaultClass) -> None:
    views = _views()
    _status(views[2], 30, velocity=velocity, voltage=voltage)
    iso = isolate(views, CFG)
    assert iso is not None and iso.node == 3 and iso.fault_class == expected


def test_fast_motion_with_the_drive_is_not_runaway() -> None:
    views = _views()
    _status(views[2], 100, velocity=100.0, voltage=12.0)
    assert isolate(views, CFG) is None


def test_identified_model_off_nominal_is_loss_of_effectiveness() -> None:
    # Fault type 2 of the paper: 23 ohm instead of 15.5 ohm, tau ~ 4 * 23/15.5 = 5.9 s:
    # relative deviation 0.48 > 0.25.
    views = _views()
    views[0].update_condition(1.0, 9.43, 4.0 * 23.0 / 15.5, 23.0, 90.0, FaultClass.HEALTHY, 1.0)
    views[2].update_condition(1.0, 9.43, 4.4, 15.5, 90.0, FaultClass.HEALTHY, 1.0)  # 0.1: ok
    iso = isolate(views, CFG)
    assert iso is not None and (iso.node, iso.fault_class, iso.evidence) == (
        1, FaultClass.LOSS_OF_EFFECTIVENESS, "model")
    assert iso.score == pytest.approx(23.0 / 15.5 - 1.0)


def test_performance_index_outlier() -> None:
    views = _views()
    views[1].perf_index_mm_s = 180.0  # 80 % above the others' median of 100
    iso = isolate(views, CFG)
    assert iso is not None and (iso.node, iso.evidence) == (2, "performance")
    assert iso.score == pytest.approx(0.8)
    views[1].perf_index_mm_s = 140.0  # 40 % < 50 %: inconclusive
    assert isolate(views, CFG) is None


def test_position_fallback_only_when_allowed() -> None:
    views = _views((500.0, 470.0, 503.0))
    assert isolate(views, CFG) is None
    iso = isolate(views, CFG, allow_fallback=True)
    assert iso is not None and (iso.node, iso.fault_class, iso.evidence) == (
        2, FaultClass.UNKNOWN, "position")
    assert iso.score == pytest.approx(31.5)  # |470 - median(500, 503)|
