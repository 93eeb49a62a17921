"""Metrics against closed forms on constructed signals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftcnet.analysis import metrics as m
from ftcnet.coordinator.events import Event
from ftcnet.errors import ParameterError

DT = 0.01


def _grid(duration_s: float) -> np.ndarray:
    return np.arange(0.0, duration_s, DT)


def test_sync_index_constant_offsets_is_spread() -> None:
    # Three ropes at fixed offsets 0, 7, 12 mm: y_f - y_s = 12 mm at every sample,
    # so J of (29) = 12 mm exactly and the maximum deviation too.
    t = _grid(10.0)
    base = 500.0 + 3.0 * t
    y = np.column_stack([base, base + 7.0, base + 12.0])
    assert m.sync_index_mm(y) == pytest.approx(12.0, abs=1e-12)
    assert m.max_deviation_mm(y) == pytest.approx(12.0, abs=1e-12)


def test_sync_index_sine_spread_mean_is_2a_over_pi() -> None:
    # y1 = A sin(w t), y2 = -A sin(w t), y3 = 0: spread = 2 A |sin(w t)|. Over a whole
    # number of periods the mean of |sin| is 2/pi, so J = 4 A / pi; the max is 2 A.
    a, f = 10.0, 0.5
    t = np.arange(0.0, 20.0, 1e-3)
    s = a * np.sin(2 * np.pi * f * t)
    y = np.column_stack([s, -s, np.zeros_like(s)])
    assert m.sync_index_mm(y) == pytest.approx(4 * a / np.pi, rel=1e-5)
    assert m.max_deviation_mm(y) == pytest.approx(2 * a, rel=1e-6)


def test_window_is_half_open_and_selects_samples() -> None:
    # Spread 1 mm before 15 s, 5 mm in [15, 45), 100 mm after: the Table 2 style
    # window 15-45 s sees 5 mm only.
    t = _grid(60.0)
    spread = np.where(t < 15.0, 1.0, np.where(t < 45.0 - 1e-9, 5.0, 100.0))
    y = np.column_stack([np.zeros_like(t), spread, 0.5 * spread])
    assert m.sync_index_mm(y, t, 15.0, 45.0) == pytest.approx(5.0)
    assert m.max_deviation_mm(y, t, 15.0, 45.0) == pytest.approx(5.0)
    mask = m.window_mask(t, 15.0, 45.0)
    assert int(mask.sum()) == 3000
    assert m.max_deviation_mm(y, t, None, None) == pytest.approx(100.0)


def test_deviation_per_sample() -> None:
    y = np.array([[1.0, 4.0, 2.0], [3.0, 3.0, 3.0], [-1.0, 0.0, 9.0]])
    np.testing.assert_allclose(m.deviation_mm(y), [3.0, 0.0, 10.0])


@settings(max_examples=50, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(-1e3, 1e3), st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)
        ),
        min_size=1,
        max_size=50,
    )
)
def test_sync_index_equals_mean_pairwise_max(rows: list[tuple[float, float, float]]) -> None:
    # Independent form of (29): the largest |y_i - y_j| over the pairs, averaged.
    y = np.array(rows)
    pair = np.max(
        [np.abs(y[:, i] - y[:, j]) for i in range(3) for j in range(3) if i != j], axis=0
    )
    assert m.sync_index_mm(y) == pytest.approx(float(np.mean(pair)), abs=1e-9)


def test_paper_table2_change_pct() -> None:
    # Table 2: 29.709 vs 10.2718 -> +189.2 %; 21.347 -> +107.8 %; 10.107 -> -1.6 %;
    # 12.639 -> +23.0 % (rounded as printed in the paper).
    ref = 10.2718
    assert round(m.change_pct(29.709, ref), 1) == 189.2
    assert round(m.change_pct(21.347, ref), 1) == 107.8
    assert round(m.change_pct(10.107, ref), 1) == -1.6
    assert round(m.change_pct(12.639, ref), 1) == 23.0
    with pytest.raises(ParameterError, match="reference"):
        m.change_pct(1.0, 0.0)


def test_tracking_iae_ramp_error_closed_form() -> None:
    # r = 0, y_1 = c t: IAE over [0, T] = c T^2 / 2 (trapezoid is exact on lines);
    # y_2 = -2 (constant): IAE = 2 T; y_3 = r: 0.
    t = np.linspace(0.0, 4.0, 401)
    c = 3.0
    y = np.column_stack([c * t, np.full_like(t, -2.0), np.zeros_like(t)])
    iae = m.tracking_iae(t, np.zeros_like(t), y)
    np.testing.assert_allclose(iae, [c * 16.0 / 2.0, 8.0, 0.0], rtol=1e-12, atol=1e-12)


def test_tracking_iae_sine_closed_form_and_window() -> None:
    # e = sin(t) over [0, 2 pi): integral of |sin| = 4 (trapezoid error O(h^2)).
    t = np.linspace(0.0, 4 * np.pi, 40001)
    y = np.sin(t)[:, None]
    iae = m.tracking_iae(t, np.zeros_like(t), y, 0.0, 2 * np.pi)
    assert iae[0] == pytest.approx(4.0, rel=1e-5)


def test_tracking_iae_per_node_reference() -> None:
    t = np.linspace(0.0, 1.0, 11)
    r = np.column_stack([np.ones_like(t), 2 * np.ones_like(t)])
    y = np.zeros((11, 2))
    np.testing.assert_allclose(m.tracking_iae(t, r, y), [1.0, 2.0])
    with pytest.raises(ParameterError, match="r_mm"):
        m.tracking_iae(t, np.ones((11, 3)), y)


def test_time_to_resync_closed_form() -> None:
    # Spread 30 exp(-(t - 10)/2) after a fault at 10 s (0 before): it falls below
    # 25 mm at t* = 10 + 2 ln(30/25) and stays there. With 10 ms samples the first
    # sample strictly after the crossing gives t* rounded up to the grid.
    t = _grid(40.0)
    spread = np.where(t >= 10.0, 30.0 * np.exp(-(t - 10.0) / 2.0), 0.0)
    y = np.column_stack([np.zeros_like(t), spread, spread / 3])
    exact = 2.0 * math.log(30.0 / 25.0)
    got = m.time_to_resync_s(t, y, fault_s=10.0, delta_mm=25.0)
    assert exact <= got < exact + DT + 1e-9


def test_time_to_resync_never_and_immediate() -> None:
    t = _grid(20.0)
    y_bad = np.column_stack([np.zeros_like(t), np.where(t >= 5.0, 40.0, 0.0)])
    assert m.time_to_resync_s(t, y_bad, 5.0, 25.0) == math.inf
    # A window end before the record's end: the excursion 5-8 s ends at 8 s.
    y_win = np.column_stack([np.zeros_like(t), np.where((t >= 5.0) & (t < 8.0), 40.0, 0.0)])
    assert m.time_to_resync_s(t, y_win, 5.0, 25.0, end_s=15.0) == pytest.approx(3.0)
    y_ok = np.column_stack([np.zeros_like(t), np.full_like(t, 10.0)])
    assert m.time_to_resync_s(t, y_ok, 5.0, 25.0) == 0.0
    with pytest.raises(ParameterError, match="delta_mm"):
        m.time_to_resync_s(t, y_ok, 5.0, 0.0)


def _ev(t: float, kind: str, node: int = 0, fc: int | None = None) -> Event:
    return Event(t, kind, node, fc)


def test_detection_scores_delay_and_isolation() -> None:
    events = [
        _ev(30.0, "fault_onset", 1, 1),
        _ev(31.25, "detection"),
        _ev(32.0, "isolation", 1),
        _ev(32.0, "classification", 1, 1),
        _ev(90.0, "fault_onset", 1, 1),
        _ev(92.5, "detection"),
        _ev(93.0, "isolation", 2),
        _ev(93.0, "classification", 2, 2),
    ]
    s1, s2 = m.detection_scores(events)
    assert s1.delay_s == pytest.approx(1.25)
    assert s1.isolation_correct and s1.classification_correct
    assert s2.delay_s == pytest.approx(2.5)
    assert not s2.isolation_correct and s2.isolated_node == 2
    assert s2.classification_correct is False
    assert s1.to_dict()["delay_s"] == pytest.approx(1.25)


def test_settled_classification_is_scored() -> None:
    # UNKNOWN (position outlier) revised to LoE at 34.5 s, LoE again at 40 s: the
    # settled verdict is LoE, first logged in its final run at 34.5 s.
    events = [
        _ev(30.0, "fault_onset", 1, 1),
        _ev(31.0, "detection"),
        _ev(32.0, "isolation", 1, 7),
        _ev(32.0, "classification", 1, 7),
        _ev(34.5, "classification", 1, 1),
        _ev(40.0, "classification", 1, 1),
        _ev(90.0, "fault_onset", 2, 4),
        _ev(91.0, "classification", 2, 3),  # float by the status test ...
        _ev(92.0, "classification", 2, 4),  # ... hard-over by the supervisor
    ]
    s1, s2 = m.detection_scores(events)
    assert s1.classified_as == 1 and s1.classified_s == 34.5
    assert s1.classification_correct is True
    assert s2.classified_as == 4 and s2.classified_s == 92.0
    assert s2.classification_correct is True
    (u,) = m.detection_scores(events[:4])
    assert u.classified_as == 7 and u.classification_correct is False


def test_node_diagnosis_detects_when_the_coordinator_does_not() -> None:
    # The local strategy of paper_fault_local: node 1 diagnoses LoE (class 1) 2.69 s
    # after the onset at 30 s and the crane never desynchronises (no detection,
    # isolation or classification by the coordinator). The events are those of
    # `Engine(load_scenario("paper_fault_local")).run()` up to 90 s.
    events = [_ev(30.0, "fault_onset", 1, 1), _ev(32.69, "diagnosis", 1, 1)]
    (s,) = m.detection_scores(events)
    assert s.detected_s == 32.69 and s.delay_s == pytest.approx(2.69, abs=1e-12)
    assert (s.detected_by, s.isolated_by, s.classified_by) == ("node", "node", "node")
    assert s.isolated_node == 1 and s.isolation_correct is True
    assert s.classified_as == 1 and s.classified_s == 32.69
    assert s.classification_correct is True and s.diagnosed_s == 32.69
    d = s.to_dict()
    assert d["detected_by"] == "node" and d["diagnosed_s"] == 32.69


def test_earliest_of_detection_and_diagnosis_wins() -> None:
    # Coordinator first (31.0 < 31.5): its detection, isolation and class count; the
    # node's diagnosis is still reported. Then node first (91.2 < 92.0): the delay is
    # the node's, isolation and class stay the coordinator's. A HEALTHY diagnosis (a
    # node clearing) detects nothing; at equal times the coordinator is named.
    events = [
        _ev(30.0, "fault_onset", 1, 1),
        _ev(31.0, "detection"),
        _ev(31.5, "diagnosis", 1, 1),
        _ev(31.5, "isolation", 1, 1),
        _ev(31.5, "classification", 1, 1),
        _ev(60.0, "diagnosis", 1, 0),
        _ev(90.0, "fault_onset", 2, 2),
        _ev(90.5, "diagnosis", 3, 0),
        _ev(91.2, "diagnosis", 2, 2),
        _ev(92.0, "detection"),
        _ev(92.0, "isolation", 2, 2),
        _ev(92.0, "classification", 2, 1),
        _ev(120.0, "fault_onset", 3, 1),
        _ev(121.0, "detection"),
        _ev(121.0, "diagnosis", 3, 1),
    ]
    s1, s2, s3 = m.detection_scores(events)
    assert (s1.detected_s, s1.detected_by, s1.diagnosed_s) == (31.0, "coordinator", 31.5)
    assert s1.isolated_by == "coordinator" and s1.classified_by == "coordinator"
    assert s2.detected_s == 91.2 and s2.detected_by == "node"
    assert s2.delay_s == pytest.approx(1.2, abs=1e-12)
    assert s2.isolated_node == 2 and s2.isolated_by == "coordinator"
    # the coordinator's verdict (LoE) is scored, not the node's (LiP): wrong
    assert s2.classified_as == 1 and s2.classification_correct is False
    assert s3.detected_by == "coordinator" and s3.isolated_by == "node"


def test_false_node_diagnosis_is_a_false_detection() -> None:
    events = [
        _ev(5.0, "diagnosis", 2, 1),  # a node diagnoses a fault that is not there
        _ev(6.0, "diagnosis", 2, 0),  # and clears it: not a detection
        _ev(50.0, "fault_onset", 1, 1),
        _ev(51.0, "diagnosis", 1, 1),
    ]
    assert [(e.t_s, e.kind) for e in m.false_detections(events)] == [(5.0, "diagnosis")]
    (s,) = m.detection_scores(events)
    assert s.detected_s == 51.0 and s.detected_by == "node"


def test_detection_missed_and_false_detections() -> None:
    events = [_ev(3.0, "detection"), _ev(50.0, "fault_onset", 3)]
    (s,) = m.detection_scores(events)
    assert s.detected_s is None and s.delay_s is None and s.isolation_correct is None
    assert s.classification_correct is None
    assert (s.detected_by, s.isolated_by, s.classified_by, s.diagnosed_s) == (None,) * 4
    assert [e.t_s for e in m.false_detections(events)] == [3.0]
    assert m.false_detections([_ev(1.0, "fault_onset", 1), _ev(2.0, "detection")]) == []


def test_bad_inputs_name_the_parameter() -> None:
    with pytest.raises(ParameterError, match="y_mm"):
        m.sync_index_mm(np.zeros(5))
    with pytest.raises(ParameterError, match="t_s is required"):
        m.sync_index_mm(np.zeros((5, 3)), None, 1.0, 2.0)
    with pytest.raises(ParameterError, match="no samples"):
        m.sync_index_mm(np.zeros((5, 3)), np.arange(5.0), 10.0, 20.0)
    with pytest.raises(ParameterError, match="increasing"):
        m.max_deviation_mm(np.zeros((3, 3)), [0.0, 2.0, 1.0], 0.0, 5.0)
    with pytest.raises(ParameterError, match="1-D array of times"):
        m.window_mask(np.zeros((2, 2)))
    with pytest.raises(ParameterError, match="end_s must be > start_s"):
        m.window_mask(np.arange(5.0), 3.0, 3.0)
    with pytest.raises(ParameterError, match="finite"):
        m.deviation_mm([[1.0, math.nan]])


def test_gain_smoothness_metrics_closed_form() -> None:
    from ftcnet.analysis.metrics import gain_changes, time_at_bound_pct, total_variation

    t = np.arange(10) * 0.1
    # node 1 changes at samples 3 and 7, node 2 never: 2 changes
    eps = np.column_stack([[1.0] * 3 + [2.0] * 4 + [8.0] * 3, [0.2] * 10])
    assert gain_changes(eps) == 2
    assert gain_changes(eps, t, 0.15, 0.45) == 1  # samples 2..4: 1.0, 2.0, 2.0
    assert gain_changes(eps, t, 0.25, 0.65) == 0  # samples 3..6: 2.0 throughout
    # at a bound of [0.2, 8]: node 1 for 3 samples (8.0), node 2 for all 10: 13 of 20
    assert time_at_bound_pct(eps, 0.2, 8.0) == 65.0
    u = np.column_stack([[0.0, 1.0, -1.0, 0.0], [2.0, 2.0, 2.0, 2.0]])
    assert total_variation(u) == 4.0  # |1| + |-2| + |1|


def test_a_second_fault_isolated_inside_the_first_ones_episode_is_detected() -> None:
    # envelope seed 12241 under strategy none: a loss of effectiveness on actuator 1
    # at 57.9 s opens the episode (its node diagnoses it, the coordinator detects); a
    # lock-in-place on actuator 3 at 92.65 s is isolated by the coordinator 0.31 s
    # later inside that episode, with no detection event of its own and no EMCY of
    # node 3. The isolation of the onset's node is its detection; an isolation of
    # another node is not.
    events = [
        _ev(57.895, "fault_onset", 1, 1),
        _ev(58.49, "diagnosis", 1, 1),
        _ev(58.50, "detection"),
        _ev(58.50, "isolation", 1, 1),
        _ev(92.65, "fault_onset", 3, 2),
        _ev(92.70, "isolation", 1, 1),  # node 1 again: not the onset's node
        _ev(92.96, "isolation", 3, 2),
        _ev(92.96, "classification", 3, 2),
    ]
    s1, s2 = m.detection_scores(events)
    assert s1.detected_s == 58.49 and s1.detected_by == "node"
    assert s2.detected_s == 92.96 and s2.detected_by == "coordinator"
    assert s2.delay_s == pytest.approx(0.31, abs=1e-9)
    assert s2.classification_correct is True
    (s,) = m.detection_scores([_ev(92.65, "fault_onset", 3, 2), _ev(92.7, "isolation", 1, 1)])
    assert s.detected_s is None


def test_the_class_is_the_onset_node_s_and_a_healthy_node_isolated_later_is_counted() -> None:
    # Envelope draw float, seed 13201: node 3 floats at 25.32 s, is classified FLOAT at
    # 25.49 s; at 128.4 s the coordinator isolates healthy node 2 and classifies it a
    # loss of effectiveness. The float's class is node 3's (FLOAT, right); node 2's
    # isolation is one wrong isolation of the episode, not the float's class.
    events = [
        _ev(25.32, "fault_onset", 3, 3),
        _ev(25.48, "diagnosis", 3, 3),
        _ev(25.49, "isolation", 3, 3),
        _ev(25.49, "classification", 3, 3),
        _ev(128.39, "diagnosis", 2, 1),
        _ev(128.40, "isolation", 2, 1),
        _ev(128.40, "classification", 2, 1),
    ]
    (s,) = m.detection_scores(events)
    assert s.classified_as == 3 and s.classification_correct is True
    assert s.classified_s == 25.49 and s.wrong_isolations == 1
    # without a classification of node 3, its own diagnoses settle the class; node 2's
    # diagnosis is not node 3's
    (s,) = m.detection_scores([e for e in events if e.kind != "classification"])
    assert s.classified_as == 3 and s.classified_by == "node"
    assert s.to_dict()["wrong_isolations"] == 1
    # a second fault's own node is not a wrong isolation in its episode
    s1, s2 = m.detection_scores([*events[:4], _ev(90.0, "fault_onset", 2, 1), *events[4:]])
    assert s1.wrong_isolations == 0 and s2.wrong_isolations == 0
    assert s2.classified_as == 1 and s2.classification_correct is True


def test_an_isolation_of_several_nodes_at_once_is_right_when_it_names_the_onset_s() -> None:
    # two_faults, seed 13625: the detection at 73.38 s isolated node 2 (its standing
    # loss of effectiveness) and node 3 (the new resistance fault) in the same cycle
    events = [
        _ev(49.83, "fault_onset", 2, 1),
        _ev(50.39, "diagnosis", 2, 1),
        _ev(70.87, "fault_onset", 3, 1),
        _ev(71.39, "diagnosis", 3, 1),
        _ev(73.38, "detection"),
        _ev(73.38, "isolation", 2, 1),
        _ev(73.38, "isolation", 3, 1),
        _ev(81.48, "isolation", 2, 1),
    ]
    s1, s2 = m.detection_scores(events)
    assert s1.isolated_node == 2 and s1.isolated_by == "node"  # no isolation in its time
    assert s2.isolated_node == 3 and s2.isolation_correct is True
    assert s2.wrong_isolations == 0
    # node 2 alone at that decision: the second fault's isolation is wrong
    (_, s2) = m.detection_scores([e for e in events if not (e.node == 3 and e.kind == "isolation")])
    assert s2.isolated_node == 2 and s2.isolation_correct is False
