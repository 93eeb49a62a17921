"""The winch's safety inputs: safe torque off (a contactor) and the holding brake."""

from __future__ import annotations

import numpy as np
import pytest

from ftcnet.errors import ParameterError
from ftcnet.plant import Crane, CraneParams
from ftcnet.plant.faults import HardOver

T = 0.01


def _run(crane: Crane, seconds: float, u: float = 0.0) -> list[float]:
    out = []
    for _ in range(round(seconds / T)):
        crane.step(crane.t_s, T, np.full(crane.n, u))
        out.append(float(crane.length_mm[0]))
    return out


def test_safe_torque_off_cuts_a_hard_over() -> None:
    # A hard-over at +supply on winch 1: the rope pays out. Safe torque off opens the
    # motor circuit downstream of the driver: the current is exactly 0 from the next
    # step on, and the drum only coasts under the payload and friction: its
    # acceleration is (tau_load - b w) / J (the winch's equation without motor torque).
    crane = Crane(CraneParams(), seed=1)
    crane.reset([500.0] * 3)
    crane.add_fault(HardOver(actuator=1, onset_s=0.0, direction=1))
    _run(crane, 1.0)
    assert crane.speed_mm_s[0] > 20.0  # the hard-over drives it
    crane.set_safety(0, safe_torque_off=True, brake=False)
    assert crane.safety(0) == (True, False)
    w0 = float(crane.motor_speed_rad_s[0])
    _run(crane, 0.1)
    assert crane.current_a[0] == 0.0
    p = crane.winch(0).physics(crane.t_s)
    w_pred = w0 + 0.1 * (p.load_torque_nm - p.viscous_nms_rad * w0) / p.inertia_kgm2
    assert float(crane.motor_speed_rad_s[0]) == pytest.approx(w_pred, rel=1e-3)


def test_the_brake_holds_the_rope_under_a_hard_over_and_releases() -> None:
    crane = Crane(CraneParams(), seed=2)
    crane.reset([800.0] * 3)
    crane.add_fault(HardOver(actuator=1, onset_s=0.0, direction=-1))
    _run(crane, 0.5)
    crane.set_safety(0, safe_torque_off=True, brake=True)
    held = _run(crane, 5.0)
    assert max(held) - min(held) == 0.0  # the drum does not turn at all
    assert crane.current_a[0] == 0.0
    # released (STO still on): the payload turns the drum again, paying out
    crane.set_safety(0, safe_torque_off=True, brake=False)
    free = _run(crane, 2.0)
    assert free[-1] > held[-1]
    # the other winches were never touched
    assert crane.safety(1) == (False, False)


def test_set_safety_checks_the_index() -> None:
    crane = Crane(CraneParams(), seed=0)
    with pytest.raises(ParameterError, match="winch index"):
        crane.set_safety(3, safe_torque_off=True, brake=False)
