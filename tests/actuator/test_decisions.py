"""The node's decisions without frames: :class:`Measurement` and :class:`LocalAccommodation`.

The plant is the design model ``tau dv/dt + v = k u + c`` integrated exactly under a
zero-order hold (its closed form), the electrical equation ``u = R i + Ke w`` exact: the
decisions are checked against the parameters that made the data.
"""

from __future__ import annotations

import math
import random

import pytest

from ftcnet.actuator import NodeConfig
from ftcnet.actuator.accommodation import LocalAccommodation
from ftcnet.actuator.controller import imc_pd_gains, two_dof_gains
from ftcnet.actuator.measurement import Measurement
from ftcnet.fieldbus.enums import FaultClass

T = 0.01


class _Lag:
    """``tau dv/dt + v = k u + c`` under a ZOH of period T (exact)."""

    def __init__(self, k: float, tau: float, c: float = 0.0) -> None:
        self.k, self.tau, self.c = k, tau, c
        self.x = 400.0
        self.v = 0.0

    def step(self, u: float) -> float:
        a = math.exp(-T / self.tau)
        s = self.k * u + self.c
        self.x += s * T + (self.v - s) * self.tau * (1.0 - a)
        self.v = a * self.v + (1.0 - a) * s
        return self.x


def _drive(meas: Measurement, plant: _Lag, seconds: float, rnd: random.Random) -> bool:
    """A random staircase of voltages (a new level every 0.5 s); True if the plant
    changed (an identifier reset) on the way."""
    changed = False
    u = 0.0
    for n in range(round(seconds / T)):
        if n % 50 == 0:
            u = rnd.uniform(-8.0, 8.0)
        x = plant.step(u)
        changed |= meas.identify(x, u, T)[1]
    return changed


def test_measurement_identifies_the_plant_and_sees_it_change() -> None:
    cfg = NodeConfig()
    meas = Measurement(cfg)
    plant = _Lag(9.43, 4.0, -0.3)
    rnd = random.Random(5)
    assert not _drive(meas, plant, 30.0, rnd)
    assert meas.ident.confidence_pct() >= cfg.min_confidence_pct
    assert meas.ident.k == pytest.approx(9.43, rel=0.02)
    assert meas.ident.tau_s == pytest.approx(4.0, rel=0.02)
    assert not meas.off_nominal(has_current=False)
    # the identified model is the plant's: the load feedforward is -c/k
    assert meas.feedforward_v == pytest.approx(0.3 / 9.43, rel=0.1)
    # a 0.75x circuit resistance (tau in proportion, k unchanged): a reset, then the
    # new model, off the nominal by more than loe_enter = 25 %
    plant.tau = 4.0 * 0.75 * 0.78  # 2.34 s: the friction-free motor's tau ~ R
    assert _drive(meas, plant, 20.0, rnd)
    conf = meas.ident.confidence_pct()
    assert conf >= cfg.min_confidence_pct
    model = meas.plant_model(conf, has_current=False, retuned=False)
    assert model is not None
    assert model[1] == pytest.approx(plant.tau, rel=0.05)
    assert meas.off_nominal(has_current=False)


@pytest.mark.parametrize(("r_ohm", "off"), [(15.5, False), (23.25, True), (7.75, True)])
def test_measurement_resistance_decides_off_nominal(r_ohm: float, off: bool) -> None:
    cfg = NodeConfig()
    meas = Measurement(cfg)
    ke = cfg.ke_v_s_rad
    rnd = random.Random(1)
    for n in range(600):
        omega = rnd.uniform(-300.0, 300.0)
        i = rnd.uniform(0.1, 0.6)
        meas.update_resistance(r_ohm * i + ke * omega, i, omega)
        if n % 10 == 0:
            meas.check_settled()
    assert meas.r_settled
    assert meas.resistance.r_ohm == pytest.approx(r_ohm, rel=1e-3)
    assert meas.off_nominal(has_current=True) is off


def test_local_accommodation_retunes_for_the_identified_model() -> None:
    cfg = NodeConfig(strategy="local")
    meas = Measurement(cfg)
    plant = _Lag(9.43, 4.0)
    rnd = random.Random(2)
    _drive(meas, plant, 30.0, rnd)
    acc = LocalAccommodation(cfg)
    # healthy and no plant change: nothing to do
    assert acc.decide(FaultClass.HEALTHY, meas, False, 1.0) is None
    plant.k = 0.6 * 9.43  # a loss of effectiveness (the gain)
    assert _drive(meas, plant, 20.0, rnd)
    gains = acc.decide(FaultClass.LOSS_OF_EFFECTIVENESS, meas, False, 1.0)
    # the two-degree-of-freedom gains of the identified model (the prefiltered law's
    # retuning): the reference-rate gain is eq. (10)'s kd, tau / (k eps)
    assert gains is not None
    assert gains == pytest.approx(two_dof_gains(
        meas.ident.k, meas.ident.tau_s, 1.0, nominal_k=cfg.model_k_mm_s_v,
        nominal_tau_s=cfg.model_tau_s), rel=1e-12)
    assert gains[2] == pytest.approx(imc_pd_gains(meas.ident.k, meas.ident.tau_s, 1.0)[1])
    assert meas.ident.k == pytest.approx(plant.k, rel=0.03)
    assert acc.gains == gains and acc.retunes == 1
    # the same model again: no new retuning
    assert acc.decide(FaultClass.LOSS_OF_EFFECTIVENESS, meas, False, 1.0) is None
    # back to healthy: the nominal gains
    assert acc.on_health(FaultClass.HEALTHY) and acc.gains is None
    # strategy "none" never retunes
    assert LocalAccommodation(NodeConfig(strategy="none")).decide(
        FaultClass.LOSS_OF_EFFECTIVENESS, meas, False, 1.0) is None
