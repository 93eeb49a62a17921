"""Tests of the local controller: gains (10), the closed loop on a perfect model, the
synchronisation laws of (28), saturation and bumpless gain changes."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftcnet.actuator import NodeConfig
from ftcnet.actuator.controller import (
    CrossCoupledSync,
    LocalController,
    NoSync,
    Paper28Sync,
    imc_pd_gains,
    make_sync_law,
    retune_gains,
)
from ftcnet.errors import ConfigurationError, ParameterError
from ftcnet.imc import IntegratingLag, paper_pd
from ftcnet.plant import ResistanceChange

from .harness import Rig, ramped_square

T = 0.01


def simulate(ctl: LocalController, k: float, tau: float, r: float, n: int,
             c: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH simulation of k/(s(tau s+1)) (+ speed offset c) under the controller."""
    a = math.exp(-T / tau)
    x = v = 0.0
    ctl.reset(0.0)
    ys, us = [], []
    for _ in range(n):
        u = ctl.step(r, x, v, [])
        s = k * u + c
        x += s * T + (v - s) * tau * (1.0 - a)
        v = a * v + (1.0 - a) * s
        ys.append(x)
        us.append(u)
    return np.array(ys), np.array(us)


def test_gains_match_ftcnet_imc_paper_pd() -> None:
    # Eq. (10) as implemented independently by ftcnet.imc.paper_pd.
    for k, tau, eps in ((9.43, 4.0, 1.0), (9.2, 2.06, 0.3), (5.0, 5.94, 3.0)):
        g = paper_pd(IntegratingLag(k=k, tau=tau), eps)
        kp, kd = imc_pd_gains(k, tau, eps)
        assert kp == pytest.approx(g.kp, rel=1e-12)
        assert kd == pytest.approx(g.kd, rel=1e-12)


@settings(max_examples=12, deadline=None)
@given(
    k=st.floats(2.0, 20.0),
    tau=st.floats(1.0, 8.0),
    eps=st.floats(0.5, 3.0),
)
def test_prefiltered_loop_on_perfect_model_is_imc_target(k: float, tau: float, eps: float) -> None:
    # With a perfect model the loop from the prefiltered reference is 1/(eps s + 1)
    # (eqs. 9-10), so from r it is 1/((T_r s + 1)(eps s + 1)); python-control computes
    # the reference step response. A 1 mm step keeps the voltage far from saturation.
    tr = 1.0
    kp, kd = imc_pd_gains(k, tau, eps)
    ctl = LocalController(kp=kp, kd=kd, period_s=T, u_max_v=1e3, ref_filter_s=tr)
    n = round(6 * (eps + tr) / T)
    y, _ = simulate(ctl, k, tau, 1.0, n)
    t = np.arange(1, n + 1) * T
    target = control.tf([1.0], [tr * eps, tr + eps, 1.0])
    _, y_ref = control.step_response(target, T=t)
    # discretisation at T = 10 ms (one period of delay through the ZOH): 2 % of the step
    assert np.max(np.abs(y - y_ref)) < 0.02


def test_measurement_derivative_loop_and_retune_formula() -> None:
    # Derivative on the measurement: the loop is 1/((tau s + 1)(eps s + 1)) on a
    # perfect model; retune_gains(..., "measurement") gives a plant with another tau the
    # same nominal loop (coefficient matching, closed form in the docstring).
    tau_n, eps = 4.0, 1.0
    t_end = 30.0
    n = round(t_end / T)
    t = np.arange(1, n + 1) * T
    _, y_nom = control.step_response(control.tf([1.0], [tau_n * eps, tau_n + eps, 1.0]), T=t)
    for k_true, tau_true in ((9.43, 4.0), (9.0, 5.94), (9.6, 2.06)):
        kp, kd = retune_gains(k_true, tau_true, eps, derivative="measurement",
                              nominal_tau_s=tau_n)
        ctl = LocalController(kp=kp, kd=kd, period_s=T, u_max_v=1e3, derivative="measurement")
        y, _ = simulate(ctl, k_true, tau_true, 1.0, n)
        assert np.max(np.abs(y - y_nom)) < 0.01
    # prefiltered mode: retune_gains is eq. (10)
    assert retune_gains(9.0, 5.94, 1.0, derivative="prefiltered", nominal_tau_s=4.0) == (
        imc_pd_gains(9.0, 5.94, 1.0)
    )


def test_reference_step_gives_bounded_voltage_not_a_kick() -> None:
    # prefiltered derivative: a step dr gives u(0+) = kd dr / T_r (closed form), not the
    # kd dr / T of a raw difference.
    k, tau, eps, tr = 9.43, 4.0, 1.0, 1.0
    kp, kd = imc_pd_gains(k, tau, eps)
    ctl = LocalController(kp=kp, kd=kd, period_s=T, u_max_v=1e3, ref_filter_s=tr)
    _, u = simulate(ctl, k, tau, 10.0, 5)
    assert u[0] == pytest.approx(kd * 10.0 / tr, rel=1e-12)
    assert u[0] < kd * 10.0 / T / 50
    ctl = LocalController(kp=kp, kd=kd, period_s=T, u_max_v=1e3, derivative="measurement")
    _, u = simulate(ctl, k, tau, 10.0, 1)
    assert u[0] == pytest.approx(kp * 10.0, rel=1e-12)


def test_saturation() -> None:
    kp, kd = imc_pd_gains(9.43, 4.0, 0.3)
    ctl = LocalController(kp=kp, kd=kd, period_s=T, u_max_v=12.0)
    ctl.reset(0.0)
    assert ctl.step(500.0, 0.0, 0.0, []) == 12.0
    assert ctl.saturated and ctl.u_unsat_v > 12.0
    ctl.reset(0.0)
    assert ctl.step(-500.0, 0.0, 0.0, []) == -12.0


def test_gain_change_is_bumpless() -> None:
    # Halving eps doubles kp and kd: without the bumpless offset u would jump by
    # kp e + kd de (0.74 V here); with it there is no step beyond 0.1 V, and the
    # offset decays (gone after 10 bumpless_s).
    k, tau = 9.43, 4.0
    kp, kd = imc_pd_gains(k, tau, 2.0)
    ctl = LocalController(kp=kp, kd=kd, period_s=T, u_max_v=12.0, bumpless_s=0.5)
    a = math.exp(-T / tau)
    x = v = 0.0
    ctl.reset(0.0)
    us: list[float] = []
    jump_without = None
    for n in range(3000):
        if n == 100:
            kp2, kd2 = imc_pd_gains(k, tau, 1.0)
            jump_without = abs((kp2 - ctl.kp) * ctl.e + (kd2 - ctl.kd) * ctl.de)
            ctl.set_gains(kp2, kd2)
        u = ctl.step(30.0, x, v, [])
        s = k * u
        x += s * T + (v - s) * tau * (1.0 - a)
        v = a * v + (1.0 - a) * s
        us.append(u)
    assert jump_without is not None and jump_without > 0.5
    du = np.abs(np.diff(us))
    # the step at the gain change (u[100] - u[99]) is only the per-period change of
    # the motion under the doubled gains (2 x 0.035 V); bound 0.1 V, vs 0.74 V without
    assert du[99] < 0.1
    assert du[99] < 2.1 * du[98]
    assert abs(ctl.offset_v) < 1e-6


def test_paper28_sync_law() -> None:
    law = Paper28Sync(kf=0.1, delta_mm=25.0)
    # moving up (r > y): a node 30 mm ahead of the slowest is held (u_hold: 0 V
    # without a load feedforward)
    assert law(5.0, 530.0, 800.0, [500.0, 510.0], 0.0) == 0.0
    # the slowest gets u_pd + kf (y_f - y)
    assert law(5.0, 500.0, 800.0, [530.0, 510.0]) == pytest.approx(5.0 + 0.1 * 30.0)
    # within delta: u_pd + kf (y_f - y), the fastest gets u_pd
    assert law(5.0, 520.0, 800.0, [500.0, 510.0]) == pytest.approx(5.0)
    # moving down (r < y): "ahead" is the smaller length
    assert law(-5.0, 470.0, 100.0, [500.0, 495.0], 0.0) == 0.0
    assert law(-5.0, 500.0, 100.0, [480.0]) == pytest.approx(-5.0 - 0.1 * 20.0)
    # no peers: plain PD
    assert law(5.0, 530.0, 800.0, []) == 5.0


def test_the_lead_band_holds_at_the_load_feedforward() -> None:
    # In the band, eq. (28) holds the rope at u_hold, not at 0 V: a winch with a
    # payload's pull c (tau dv/dt = k u + c - v) runs on at v = c at 0 V, and comes to
    # rest at u = -c/k, the load feedforward the node identifies. Envelope fault-free
    # draw 20006 (square, delta 10 mm): the leader at 0 V ran 5 mm/s ahead along the
    # pull while the others braked against it at -0.5 V, 14.66 s above delta. Its
    # load feedforward there, -0.31 V, is a pull of c = 0.31 k_n = 2.9 mm/s.
    law = Paper28Sync(kf=0.1, delta_mm=10.0)
    assert law(5.0, 530.0, 800.0, [500.0, 510.0], -0.31) == -0.31
    assert law(5.0, 505.0, 800.0, [500.0, 510.0], -0.31) == pytest.approx(5.0 + 0.5)
    k, c = 9.43, 0.31 * 9.43  # NodeConfig's k_n, mm/s/V; the pull, mm/s
    ctl = LocalController(kp=1.0 / (k * 3.0), kd=0.0, period_s=T, u_max_v=12.0,
                          derivative="measurement", sync=law)
    ctl.feedforward_v = -c / k  # as the node sets it from its identification
    # held in the band: the controller passes its feedforward through the law
    assert ctl.step(900.0, 530.0, 8.0, [500.0, 510.0]) == pytest.approx(-0.31)
    # out of the band it is part of u_pd: kp e + u_ff (derivative on the measurement)
    assert ctl.step(600.0, 505.0, 0.0, [500.0, 510.0]) == pytest.approx(
        95.0 / (k * 3.0) - 0.31 + 0.1 * 5.0)
    # the other laws take no hold
    assert NoSync()(1.0, 530.0, 800.0, [500.0], -0.31) == 1.0


def test_cross_coupled_and_none() -> None:
    assert CrossCoupledSync(0.2)(1.0, 500.0, 600.0, [510.0, 520.0]) == pytest.approx(4.0)
    assert NoSync()(1.0, 500.0, 600.0, [510.0]) == 1.0
    assert isinstance(make_sync_law("none", 0.0, 25.0), NoSync)
    with pytest.raises(ConfigurationError, match="sync_law"):
        make_sync_law("tight", 0.0, 25.0)


def test_bad_parameters_are_rejected() -> None:
    with pytest.raises(ParameterError, match="eps_s must be > 0"):
        imc_pd_gains(9.43, 4.0, 0.0)
    with pytest.raises(ConfigurationError, match="derivative"):
        LocalController(kp=1.0, kd=1.0, period_s=T, u_max_v=12.0, derivative="raw")
    with pytest.raises(TypeError):
        LocalController(kp=1.0, kd=1.0, period_s=T, u_max_v=12.0, gain=3)  # type: ignore[call-arg]


@pytest.mark.parametrize(("resistance_ohm", "bound_mm"), [(23.0, 25.0), (8.0, 30.0)])
def test_paper28_keeps_the_synchronisation_invariant(resistance_ohm: float,
                                                     bound_mm: float) -> None:
    # Invariant (25) over whole runs on the plant, not one trajectory's shape: node 1
    # with a resistance fault (type 2: slower; type 1: faster), the shipped scenarios'
    # 300-900 mm square reference with 60 mm/s ramps, eps = 3 s. With the reconstructed
    # eq. (28) (kf = 0.02 V/mm) the spread max - min of the rope lengths stays within
    # delta = 25 mm for the slower faulty node; a faster one that is stopped coasts
    # (tau ~ 2 s) a little past delta: bound 30 mm. Without the term it exceeds both.
    spreads = {}
    for law in ("paper28", "none"):
        cfg = NodeConfig(sync_law=law, kf=0.02, eps_s=3.0)
        rig = Rig(configs=cfg, faults=[ResistanceChange(actuator=1, onset_s=0.0,
                                                        resistance_ohm=resistance_ohm)],
                  ir_noise_v=0.003, seed=1, initial_mm=300.0)
        worst = [0.0]

        def watch(r: Rig, worst: list[float] = worst) -> None:
            lengths = r.crane.length_mm
            worst[0] = max(worst[0], float(lengths.max() - lengths.min()))

        rig.run(80.0, ramped_square(300.0, 900.0, 40.0, 60.0, 5.0), watch)
        spreads[law] = worst[0]
    assert spreads["paper28"] <= bound_mm
    assert spreads["none"] > bound_mm


def test_load_feedforward_removes_the_pd_offset() -> None:
    # Closed form: at rest under k/(s(tau s+1)) with a speed offset c, k u + c = 0, so
    # the PD law (no integrator) settles at e = -c / (k kp) = -c eps (kp = 1/(k eps)).
    # With the feedforward u_ff = -c/k the rest needs no error: e -> 0.
    k, tau, eps = 9.43, 4.0, 3.0
    c = -k * 0.30  # the payload's 0.30 V load voltage at 15.5 ohm (plant/winch.py)
    kp, kd = imc_pd_gains(k, tau, eps)
    plain = LocalController(kp=kp, kd=kd, period_s=T, u_max_v=12.0)
    ys, _ = simulate(plain, k, tau, 100.0, 10_000, c)
    assert 100.0 - ys[-1] == pytest.approx(-c * eps, rel=1e-3)
    ff = LocalController(kp=kp, kd=kd, period_s=T, u_max_v=12.0)
    ff.feedforward_v = -c / k
    ys, _ = simulate(ff, k, tau, 100.0, 10_000, c)
    assert abs(100.0 - ys[-1]) < 1e-3
