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

from ftcnet.sim.engine import run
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
    recovery = res.events_of("recovery")
    assert recovery, "the ropes never came back within delta"
    t = res.t_s
    y = res.lengths_mm()
    after = t >= recovery[0].t_s
    gap = np.abs(y[after] - y[after, stuck - 1][:, None])
    assert float(gap.max()) <= delta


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
    # tests/actuator/test_supervisor.py); the coordinator logs it as a diagnosis, no
    # later than its own isolation on that evidence ("supervisor"), and the detection
    # score takes the earlier of that diagnosis and the coordinator's detection.
    from ftcnet.analysis.metrics import detection_scores
    from ftcnet.fieldbus.enums import FaultClass

    data = tomllib.loads(shipped_scenarios()["hard_over"].read_text())
    data.update(duration_s=4.0, windows=[])
    data["faults"][0]["onset_s"] = 1.0
    res = run(Scenario.from_mapping(data, "hard_over_short"))
    (diag,) = res.events_of("diagnosis")
    assert diag.node == 2 and diag.fault_class == FaultClass.HARD_OVER
    assert 1.0 < diag.t_s <= 4.0
    # the node cuts its drive (safe torque off and the brake, docs/design.md §14.3):
    # where the spread never reaches delta the coordinator detects nothing, and the
    # node's diagnosis is the detection
    det = res.events_of("detection")
    for iso in res.events_of("isolation"):
        assert iso.data["evidence"] == "supervisor" and diag.t_s <= iso.t_s
    (s,) = detection_scores(res.events)
    t_det = min([diag.t_s] + [d.t_s for d in det])
    assert s.detected_s == t_det and s.diagnosed_s == diag.t_s
    assert s.detected_by == ("node" if t_det == diag.t_s else "coordinator")
    assert s.classification_correct is True
