"""Crane: seeded manufacturing spread, determinism, properties, the clock."""

import numpy as np
import pytest

from ftcnet.plant import Crane, CraneParams, WinchParams


def test_spread_is_seeded_and_bounded() -> None:
    a, b, c = Crane(seed=11), Crane(seed=11), Crane(seed=12)
    pa = [a.winch(i).physics() for i in range(3)]
    pb = [b.winch(i).physics() for i in range(3)]
    pc = [c.winch(i).physics() for i in range(3)]
    assert pa == pb
    assert pa != pc
    nominal = WinchParams().physics()
    for p in pa + pc:
        assert 8.0 * 0.97 + 7.5 <= p.resistance_ohm <= 8.0 * 1.03 + 7.5
        assert abs(p.kt_nm_a / nominal.kt_nm_a - 1.0) <= 0.03
        # Kt and Ke move together (one magnet)
        assert p.kt_nm_a / nominal.kt_nm_a == pytest.approx(p.ke_v_s_rad / nominal.ke_v_s_rad)
        assert abs(p.inertia_kgm2 / nominal.inertia_kgm2 - 1.0) <= 0.03
    # the three "identical" actuators are not identical
    taus = [a.winch(i).true_model(0.0).tau for i in range(3)]  # type: ignore[union-attr]
    assert max(taus) - min(taus) > 0.01
    # without spread they are
    z = Crane(CraneParams(spread=0.0), seed=11)
    assert all(z.winch(i).physics() == nominal for i in range(3))


def test_same_seed_same_trajectory() -> None:
    rng = np.random.default_rng(3)
    volts = rng.uniform(-4, 4, size=(300, 3))
    out = []
    for _ in range(2):
        crane = Crane(seed=5)
        crane.reset(length_mm=[400.0, 600.0, 900.0])
        for k in range(300):
            crane.step(k * 0.01, 0.01, volts[k])
        out.append(np.concatenate([crane.length_mm, crane.current_a]))
    np.testing.assert_array_equal(out[0], out[1])


def test_rest_and_first_step_closed_form() -> None:
    # at rest, a voltage step: over one 10 ms step, i(t) ~ V/R (1 - exp(-R t / L))
    # (the speed barely moves in 10 ms against tau = 4 s)
    crane = Crane(CraneParams(spread=0.0), seed=0)
    crane.reset(length_mm=[500.0, 500.0, 500.0])
    assert crane.length_mm.tolist() == pytest.approx([500.0, 500.0, 500.0])
    assert crane.current_a.tolist() == [0.0, 0.0, 0.0]
    crane.step(0.0, 1e-4, np.array([6.0, 0.0, -6.0]))
    tau_e = 2.2e-3 / 15.5
    i_expected = 6.0 / 15.5 * (1.0 - np.exp(-1e-4 / tau_e))
    assert crane.current_a[0] == pytest.approx(i_expected, rel=1e-3)
    assert crane.current_a[2] == pytest.approx(-i_expected, rel=1e-3)
    assert crane.t_s == pytest.approx(1e-4)
    assert crane.applied_v.tolist() == [6.0, 0.0, -6.0]


def test_positive_voltage_pays_out() -> None:
    crane = Crane(seed=0)
    crane.reset(length_mm=[800.0, 800.0, 800.0])
    for k in range(500):
        crane.step(k * 0.01, 0.01, np.array([6.0, -6.0, 0.0]))
    length = crane.length_mm
    assert length[0] > 900.0 and length[1] < 700.0
    # at 0 V the payload's weight pays rope out slowly (its 0.30 V equivalent)
    assert 800.0 < length[2] < 820.0


def _floats_match_the_properties(crane: Crane) -> None:
    # Crane.state_floats (the drivers' and the engine's reads) against the public
    # properties, which read the state array itself
    x = crane.state_floats()
    assert x[0::3] == tuple(crane.current_a.tolist())
    assert x[1::3] == tuple(crane.motor_speed_rad_s.tolist())
    assert x[2::3] == tuple(crane.motor_angle_rad.tolist())
    out: list[float] = []
    crane.lengths_mm_into(out)
    assert out == crane.length_mm.tolist()


def test_state_floats_follow_every_change_of_the_state() -> None:
    from ftcnet.plant import Float, LockInPlace, LossOfEffectiveness

    crane = Crane(seed=3)
    for _ in range(5):
        crane.step(crane.t_s, 0.01, [6.0, 8.0, 10.0])
        _floats_match_the_properties(crane)
    # simulate: one step split by a fault event, then a block written over the state
    crane.add_fault(LossOfEffectiveness(actuator=1, onset_s=crane.t_s + 0.015, gamma=0.5))
    crane.simulate(crane.t_s, 0.01, np.full((100, 3), 9.0))
    _floats_match_the_properties(crane)
    # faults whose onset is now: the open driver's current and the brake's speed are 0
    crane.add_fault(Float(actuator=2, onset_s=crane.t_s))
    _floats_match_the_properties(crane)
    assert crane.state_floats()[3] == 0.0
    crane.add_fault(LockInPlace(actuator=3, onset_s=crane.t_s))
    _floats_match_the_properties(crane)
    assert crane.state_floats()[7] == 0.0
    crane.step(crane.t_s, 0.01, [6.0, 8.0, 10.0])
    _floats_match_the_properties(crane)
    crane.reset([500.0, 600.0, 700.0], t_s=crane.t_s)
    _floats_match_the_properties(crane)
