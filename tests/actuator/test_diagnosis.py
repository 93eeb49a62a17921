"""Tests of the local diagnosis: identification of k and tau against the plant's true
values (ftcnet.plant, from its physics), the resistance estimate, the excitation check
and the performance index (26)."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from ftcnet.actuator.diagnosis import (
    ElectricalResidual,
    PerformanceIndex,
    ResistanceEstimator,
    SpeedObserver,
    VelocityIdentifier,
)
from ftcnet.plant import FAULT_TYPE_1_OHM, FAULT_TYPE_2_OHM, ResistanceChange

from .harness import Rig, square_reference


@pytest.mark.parametrize("resistance_ohm", [None, FAULT_TYPE_1_OHM, FAULT_TYPE_2_OHM])
def test_identification_after_10_s_within_5_percent(resistance_ohm: float | None) -> None:
    # 10 s of normal operation (a 100 mm square reference, 2.5 s half period) with the
    # IR sensor (3 mV noise, compensated), encoder and current sensor; truth:
    # Winch.true_model / resistance_ohm of ftcnet.plant (with the seeded spread).
    faults = [] if resistance_ohm is None else [
        ResistanceChange(actuator=1, onset_s=0.0, end_s=None, resistance_ohm=resistance_ohm)
    ]
    rig = Rig(faults=faults, ir_noise_v=0.003, seed=4)
    rig.run(10.0, square_reference(400.0, 500.0, 2.5))
    node = rig.nodes[0]
    true = rig.crane.winch(0).true_model(rig.t)
    assert true is not None
    assert node.ident.tau_s == pytest.approx(true.tau, rel=0.05)
    assert node.ident.k == pytest.approx(true.k, rel=0.05)
    assert node.resistance.r_ohm == pytest.approx(rig.crane.winch(0).resistance_ohm(rig.t),
                                                  rel=0.05)
    assert node.ident.confidence_pct() > 50.0
    # the healthy peers identify their own (spread) winches too
    for i in (1, 2):
        t_i = rig.crane.winch(i).true_model(rig.t)
        assert t_i is not None
        assert rig.nodes[i].ident.tau_s == pytest.approx(t_i.tau, rel=0.05)


def test_identification_tracks_a_fault_onset() -> None:
    # fault type 2 at 10 s: 10 s later the estimate is the new tau (forgetting).
    rig = Rig(faults=[ResistanceChange(actuator=1, onset_s=10.0, end_s=None,
                                       resistance_ohm=FAULT_TYPE_2_OHM)], ir_noise_v=0.003, seed=5)
    rig.run(10.0, square_reference(400.0, 500.0, 2.5))
    before = rig.crane.winch(0).true_model(5.0)
    assert before is not None
    assert rig.nodes[0].ident.tau_s == pytest.approx(before.tau, rel=0.05)
    rig.run(10.0, square_reference(400.0, 500.0, 2.5))
    after = rig.crane.winch(0).true_model(rig.t)
    assert after is not None and after.tau > 1.3 * before.tau
    assert rig.nodes[0].ident.tau_s == pytest.approx(after.tau, rel=0.05)


def exact_plant_windows(ident: VelocityIdentifier, tau: float, k: float, c: float,
                        u_of_n, n: int) -> None:  # type: ignore[no-untyped-def]
    T = ident.period_s
    a = math.exp(-T / tau)
    x = v = 0.0
    u = 0.0
    for i in range(n):
        ident.update(x, u)
        u = u_of_n(i)
        s = k * u + c
        x += s * T + (v - s) * tau * (1.0 - a)
        v = a * v + (1.0 - a) * s


def test_identifier_is_exact_on_a_first_order_velocity_plant() -> None:
    # Noise-free data from the exact ZOH solution of tau dv/dt + v = k u + c: the
    # integral-form regression is consistent to second order in T, so the estimate
    # converges to the true parameters (to 0.1 %).
    ident = VelocityIdentifier(period_s=0.01, window_cycles=30, forgetting=0.98,
                               min_dv_mm_s=0.1, tau0_s=4.0, k0=9.43)
    rnd = random.Random(3)
    levels = [rnd.uniform(-8.0, 8.0) for _ in range(40)]
    exact_plant_windows(ident, 5.94, 9.2, 2.9, lambda i: levels[(i // 150) % 40], 6000)
    assert ident.tau_s == pytest.approx(5.94, rel=1e-3)
    assert ident.k == pytest.approx(9.2, rel=1e-3)
    assert ident.offset_mm_s == pytest.approx(2.9, abs=0.02)


def test_excitation_check_skips_a_still_input() -> None:
    ident = VelocityIdentifier(period_s=0.01, window_cycles=30, forgetting=0.95,
                               min_dv_mm_s=0.5, tau0_s=4.0, k0=9.43)
    # constant voltage for 60 s: after the initial transient the speed is constant,
    # windows carry no information on tau and must not move the estimate.
    exact_plant_windows(ident, 4.0, 9.43, 0.0, lambda i: 3.0, 6000)
    used = ident.updates
    theta = list(ident.theta)
    exact_plant_windows(ident, 2.0, 5.0, 0.0, lambda i: 0.0, 1)  # one more still sample
    assert ident.skipped > 150
    assert ident.updates == used
    assert ident.theta == theta


def test_resistance_estimator_converges_on_the_electrical_equation() -> None:
    # u = R i + Ke w with independent i and w: RLS recovers R and Ke.
    est = ResistanceEstimator(ke_v_s_rad=0.0185, forgetting=0.995, min_current_a=0.05,
                              r0_ohm=15.5)
    rnd = random.Random(7)
    for _ in range(3000):
        i = rnd.uniform(-0.8, 0.8)
        w = rnd.uniform(-600.0, 600.0)
        est.update(23.0 * i + 0.0175 * w, i, w)
    assert est.r_ohm == pytest.approx(23.0, rel=1e-6)
    assert est.ke_v_s_rad == pytest.approx(0.0175, rel=1e-6)
    n = est.updates
    assert not est.update(1.0, 0.01, 0.0)  # below min_current_a: skipped
    assert est.updates == n


def test_performance_index_closed_form() -> None:
    # (26): a constant |r - y| = 2 mm for longer than rho gives E = 2 mm * rho.
    pi = PerformanceIndex(period_s=0.01, window_cycles=500)
    for _ in range(1234):
        e = pi.update(2.0)
    assert e == pytest.approx(2.0 * 5.0, rel=1e-12)
    # a ramp of errors: E is the sum of the last 500 samples times T
    pi = PerformanceIndex(period_s=0.01, window_cycles=500)
    vals = [0.001 * i for i in range(2000)]
    for v in vals:
        e = pi.update(v)
    assert e == pytest.approx(math.fsum(vals[-500:]) * 0.01, rel=1e-12)


def test_performance_index_counts_a_sample_with_its_periods() -> None:
    # a sample after lost cycles spans 2 or 3 periods and stands for each (rectangle
    # rule): E is the sum of the last rho / T = 500 periods' values times T, not of the
    # last 500 samples; an outage longer than rho fills the whole window
    rnd = random.Random(2)
    pi = PerformanceIndex(period_s=0.01, window_cycles=500)
    per_period: list[float] = []
    for i in range(2000):
        v, m = 0.001 * i, rnd.choice((1, 1, 1, 2, 3))
        e = pi.update(v, m)
        per_period += [v] * m
    assert e == pytest.approx(math.fsum(per_period[-500:]) * 0.01, rel=1e-12)
    assert e != pytest.approx(0.01 * math.fsum(0.001 * i for i in range(1500, 2000)))
    assert pi.update(3.0, 700) == pytest.approx(3.0 * 5.0, rel=1e-12)


def test_speed_observer_tracks_the_speed_from_noisy_lengths() -> None:
    # Exact ZOH simulation of a winch (tau 5.94 s, k 9.3, offset 2.9 mm/s: not the
    # observer's nominal 4 s, 9.43) under a +-6 V square input, 3 mm rms length noise:
    # the observer's speed error is small against speeds of ~55 mm/s (std < 3 mm/s,
    # mean within 1 mm/s); noise-free on its own nominal model it is exact (1e-6).
    obs = SpeedObserver(period_s=0.01, k=9.43, tau_s=4.0, noise_mm=3.0)
    rnd = random.Random(1)
    T, tau, k, c = 0.01, 5.94, 9.3, 2.9
    a = math.exp(-T / tau)
    x, v, u_prev = 400.0, 0.0, 0.0
    errs = []
    for n in range(6000):
        u = 6.0 if (n // 500) % 2 == 0 else -6.0
        vh = obs.update(x + rnd.gauss(0.0, 3.0), u_prev)
        if n > 300:
            errs.append(vh - v)
        s = k * u + c
        x += s * T + (v - s) * tau * (1.0 - a)
        v = a * v + (1.0 - a) * s
        u_prev = u
    mean = sum(errs) / len(errs)
    std = math.sqrt(sum((e - mean) ** 2 for e in errs) / len(errs))
    assert abs(mean) < 1.0 and std < 3.0
    obs = SpeedObserver(period_s=0.01, k=9.43, tau_s=4.0, noise_mm=3.0)
    a = math.exp(-T / 4.0)
    x, v, u_prev = 400.0, 0.0, 0.0
    worst_late = 0.0
    for n in range(3000):
        u = 6.0 if (n // 500) % 2 == 0 else -6.0
        vh = obs.update(x, u_prev)
        if n > 2000:
            worst_late = max(worst_late, abs(vh - v))
        s = 9.43 * u
        x += s * T + (v - s) * 4.0 * (1.0 - a)
        v = a * v + (1.0 - a) * s
        u_prev = u
    assert worst_late < 1e-6


def test_identifier_gap_forgets_the_partial_window() -> None:
    # a None position mid-window is a gap: the window starts over, so feeding a partial
    # window, the gap and then a run of data gives the same estimate as the gap and the
    # run alone (without the reset the partial window's voltage integral would carry
    # over and shift every later window)
    def make() -> VelocityIdentifier:
        return VelocityIdentifier(period_s=0.01, window_cycles=30, forgetting=0.98,
                                  min_dv_mm_s=0.1, tau0_s=4.0, k0=9.43)

    speeds = [20.0 * math.sin(0.01 * i) + 5.0 * (i // 50 % 3) for i in range(2000)]
    xs = [0.0]
    for v in speeds:
        xs.append(xs[-1] + 0.01 * v)
    a, b = make(), make()
    for x in xs[:8]:
        a.update(x, 1.0)
    for ident in (a, b):
        ident.update(None, 1.0)
        for i, x in enumerate(xs[500:]):
            ident.update(x, 0.5 + 0.001 * i)
    assert b.updates > 10
    assert a.theta == b.theta and a.updates == b.updates


def exact_plant_lost_samples(ident: VelocityIdentifier, tau: float, k: float, c: float,
                             levels: list[float], n: int, lost: set[int],
                             with_dt: bool = True) -> None:
    """:func:`exact_plant_windows` with the cycles in ``lost`` missing, as after a lost
    SYNC: no sample and no new voltage that cycle (the held one acts on), so the next
    sample spans 2T or more; ``with_dt`` False feeds it as if it were one period."""
    T = ident.period_s
    a = math.exp(-T / tau)
    x = v = u = 0.0
    dt = T
    for i in range(n):
        if i in lost:
            dt += T
        else:
            ident.update(x, u, dt if with_dt else None)
            dt = T
            u = levels[(i // 150) % len(levels)]
        s = k * u + c
        x += s * T + (v - s) * tau * (1.0 - a)
        v = a * v + (1.0 - a) * s


def test_identifier_is_exact_with_samples_spanning_lost_cycles() -> None:
    # The exact ZOH plant of test_identifier_is_exact_on_a_first_order_velocity_plant,
    # 12 % of the cycles lost (seeded, runs of two or three included: the lossy bus's
    # rate). Taken with their length, samples of 2T and 3T keep the regression exact
    # (diagnosis.py: the integral form averaged over the edge intervals, the midpoint
    # position off by h^2 a / 12): the estimate is the true one to 1e-4, tighter than
    # the 1e-3 of the clean test. Fed as one period each, the same samples give a
    # model off by an order of magnitude, so the test sees the elapsed time's use.
    rnd = random.Random(3)
    levels = [rnd.uniform(-8.0, 8.0) for _ in range(40)]
    rnd = random.Random(5)
    lost = {i for i in range(6000) if rnd.random() < 0.12}
    assert any(i + 1 in lost for i in lost)  # runs of lost cycles: samples of 3T

    def make() -> VelocityIdentifier:
        return VelocityIdentifier(period_s=0.01, window_cycles=30, forgetting=0.98,
                                  min_dv_mm_s=0.1, tau0_s=4.0, k0=9.43)

    ident = make()
    exact_plant_lost_samples(ident, 5.94, 9.2, 2.9, levels, 6000, lost)
    assert ident.tau_s == pytest.approx(5.94, rel=1e-4)
    assert ident.k == pytest.approx(9.2, rel=1e-4)
    assert ident.offset_mm_s == pytest.approx(2.9, abs=1e-3)
    # a window closes once it spans 30 periods of time: 60 s of data hold 200 windows
    # (the first opens with the second sample), not the 176 of 30 samples each
    assert ident.updates + ident.skipped in (199, 200)
    naive = make()
    exact_plant_lost_samples(naive, 5.94, 9.2, 2.9, levels, 6000, lost, with_dt=False)
    assert abs(naive.tau_s / 5.94 - 1.0) > 0.5



def test_speed_observer_over_a_multi_period_sample() -> None:
    # A sample after a lost SYNC spans 2 periods under the held voltage: predicting 2
    # periods and correcting once is exactly a predict-only period (no reading) followed
    # by an ordinary one
    from ftcnet.actuator.diagnosis import SpeedObserver

    def observer() -> SpeedObserver:
        o = SpeedObserver(period_s=0.01, k=9.43, tau_s=4.0, noise_mm=3.0)
        for i in range(50):
            o.update(400.0 + 0.3 * i, 2.0)
        return o

    one, two = observer(), observer()
    one.update(None, 2.5)
    v1 = one.update(416.2, 2.5)
    v2 = two.update(416.2, 2.5, periods=2)
    assert v2 == v1 and (two.x, two.v, two.d) == (one.x, one.v, one.d)


def test_residual_variance_is_the_noise_s_over_a_long_hold_and_raises_no_alarm() -> None:
    # a healthy rope held at rest by its loop for 200 s (a holding voltage of -0.3 V
    # jittering by 0.15 V, the motor still): the residual u - R i is the current
    # sensor's noise times R (2 mA rms, 15.5 ohm: 0.031 V rms), and the learnt variance
    # is its square (closed form), within the estimate's own spread (0.999 forgetting:
    # 1000 samples, a relative sd of sqrt(2 / 1000) = 4.5 %). A variance learnt only
    # from the samples that brought the CUSUM to 0 fell to a third of it, and the hold
    # alarmed (envelope draw float, seed 13201: at 100.6 s, 75 s after the stop).
    R, KE, NOISE = 15.5, 0.0177, 0.002
    rng = random.Random(13201)
    det = ElectricalResidual(period_s=0.01)
    P = [[1e-6, 0.0], [0.0, 1e-9]]  # a settled estimate
    alarms = 0
    seen = []
    for k in range(20000):
        u = -0.3 + rng.gauss(0.0, 0.15)
        i = u / R + rng.gauss(0.0, NOISE)
        alarms += det.update(u, i, 0.0, R, KE, P)
        if k >= 10000:
            seen.append(det.sigma2)
    assert alarms == 0 and not det.alarm
    assert sum(seen) / len(seen) == pytest.approx((R * NOISE) ** 2, rel=0.1)


def _rls_step(theta, P, phi, y, lam):  # type: ignore[no-untyped-def]
    # the textbook RLS step with forgetting (numpy, written apart from the class's)
    phi = np.asarray(phi, dtype=float)
    P = np.asarray(P, dtype=float)
    g = P @ phi / (lam + phi @ P @ phi)
    theta = np.asarray(theta, dtype=float) + g * (y - phi @ theta)
    return theta, (P - np.outer(g, phi @ P)) / lam


def test_a_window_that_takes_tau_out_of_the_physical_region_is_dropped() -> None:
    # Two windows from rest (the start of a ramp), then a third whose update would send
    # tau below 0: on a 10 % lossy bus (seed 0 of paper_fault_local) such a window
    # was clipped to tau = 0.004 s, k = 0.009, and the identifier, its covariance
    # shrunk, settled on k 10.2 and c -2.2 (the payload's sign wrong). Dropped, the
    # estimate and its covariance stay as they were; a physical window is taken as
    # the textbook step computes it.
    ident = VelocityIdentifier(period_s=0.01, window_cycles=30, forgetting=0.98,
                               min_dv_mm_s=0.1, tau0_s=4.0, k0=9.43)
    ident._rls(-0.87, 0.275, 0.3, 0.09)
    ident._rls(-1.99, 0.849, 0.3, 0.53)
    theta, P = list(ident.theta), [row[:] for row in ident.P]
    sigma2, wsum = ident.sigma2, ident._wsum
    phi = (-2.86, 1.257, 0.3)
    # the y that would put tau at -1 s, from the textbook step
    g = np.asarray(P) @ np.asarray(phi) / (0.98 + np.asarray(phi) @ np.asarray(P) @ phi)
    y_bad = float(np.asarray(phi) @ theta + (-1.0 - theta[0]) / g[0])
    assert _rls_step(theta, P, phi, y_bad, 0.98)[0][0] == pytest.approx(-1.0)
    ident._rls(*phi, y_bad)
    assert ident.nonphysical == 1 and ident.updates == 2
    assert ident.theta == theta and ident.P == P
    assert ident.sigma2 == sigma2 and ident._wsum == wsum  # the residual variance too
    y_ok = float(np.asarray(phi) @ theta)  # no error: tau stays where it is
    want_theta, want_P = _rls_step(theta, P, phi, y_ok + 0.05, 0.98)
    assert want_theta[0] > 0.0
    ident._rls(*phi, y_ok + 0.05)
    assert ident.updates == 3 and ident.nonphysical == 1
    assert ident.theta == pytest.approx(list(want_theta), rel=1e-9)
    assert np.asarray(ident.P) == pytest.approx(want_P, rel=1e-9)
