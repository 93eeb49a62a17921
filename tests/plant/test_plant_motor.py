"""DC motor: Table 1 conversions, the CTMS reference model, python-control systems."""

import math

import control
import numpy as np
import pytest

from ftcnet.errors import ParameterError
from ftcnet.plant.motor import MotorParams, no_load_friction_nm


def test_table1_units() -> None:
    # Paper Table 1 converted by hand (docs/design.md §6.6):
    # Ke = 1.85 mV/rpm * 60 / (2 pi); Kt = 0.17 kgf cm/A * 9.80665 N/kgf * 0.01 m/cm
    m = MotorParams.table1()
    assert m.ke_v_s_rad == pytest.approx(1.85e-3 * 60.0 / (2.0 * math.pi), rel=1e-12)
    assert m.ke_v_s_rad == pytest.approx(0.017666, rel=1e-4)
    assert m.kt_nm_a == pytest.approx(0.17 * 9.80665 * 0.01, rel=1e-12)
    assert m.kt_nm_a == pytest.approx(0.016671, rel=1e-4)
    assert m.rotor_inertia_kgm2 == pytest.approx(2.2e-6, rel=1e-12)
    assert m.inductance_h == pytest.approx(2.2e-3, rel=1e-12)
    assert m.resistance_ohm == 8.0


CTMS = {"J": 3.2284e-6, "b": 3.5077e-6, "K": 0.0274, "R": 4.0, "L": 2.75e-6}


def _ctms_motor() -> MotorParams:
    return MotorParams(
        resistance_ohm=CTMS["R"],
        inductance_h=CTMS["L"],
        ke_v_s_rad=CTMS["K"],
        kt_nm_a=CTMS["K"],
        rotor_inertia_kgm2=CTMS["J"],
        viscous_nms_rad=CTMS["b"],
    )


def test_ctms_position_tf_published_coefficients() -> None:
    # University of Michigan CTMS, "DC Motor Position: System Modeling": MATLAB prints
    # P_motor = 0.0274 / (8.878e-12 s^3 + 1.291e-05 s^2 + 0.0007648 s)
    tf = _ctms_motor().position_tf()
    num = np.ravel(tf.num[0][0])
    den = np.ravel(tf.den[0][0])
    assert num[-1] == pytest.approx(0.0274, rel=1e-12)
    assert den == pytest.approx([8.878e-12, 1.291e-05, 0.0007648, 0.0], rel=5e-4, abs=1e-20)


def test_ctms_state_space_matches_closed_form_tf() -> None:
    # K / (s ((J s + b)(L s + R) + K^2)) from the CTMS page, against python-control's
    # conversion of the motor's state-space matrices (angle output, voltage input)
    j, b, k, r, lh = (CTMS[x] for x in "JbKRL")
    ref = control.tf([k], np.polymul([1.0, 0.0], np.polyadd(np.polymul([j, b], [lh, r]), [k * k])))
    sys = _ctms_motor().state_space()
    ours = control.ss2tf(sys[2, 0])
    w = np.logspace(-1, 5, 60)
    h_ref = ref(1j * w)
    h_ours = ours(1j * w)
    # ss2tf leaves rounding-level numerator terms (relative 2e-7 at 1e5 rad/s)
    np.testing.assert_allclose(h_ours, h_ref, rtol=1e-6)
    np.testing.assert_allclose(np.sort(ours.poles()), np.sort(ref.poles()), rtol=1e-9)


def test_state_space_load_torque_input() -> None:
    # speed response to a load torque, steady state: w = T (L s + R) / (...) at s=0
    # = T R / (b R + K^2)
    m = _ctms_motor()
    g = control.minreal(control.ss2tf(m.state_space()[1, 1]), verbose=False)
    b, k, r = CTMS["b"], CTMS["K"], CTMS["R"]
    assert float(np.real(control.dcgain(g))) == pytest.approx(r / (b * r + k * k), rel=1e-9)


def test_no_load_friction_from_table1() -> None:
    # steady no-load point: i0 = (V - Ke w0) / R, T_f = Kt i0 (12 V, 5800 rpm)
    m = MotorParams.table1()
    w0 = 5800.0 * 2.0 * math.pi / 60.0
    i0 = (12.0 - m.ke_v_s_rad * w0) / 8.0
    assert i0 == pytest.approx(0.1587, abs=2e-4)
    assert no_load_friction_nm(m) == pytest.approx(m.kt_nm_a * i0, rel=1e-12)
    with pytest.raises(ParameterError, match="speed_rpm"):
        no_load_friction_nm(m, speed_rpm=7000.0)


@pytest.mark.parametrize(
    ("field", "value"),
    [("resistance_ohm", -1.0), ("inductance_h", 0.0), ("kt_nm_a", float("nan")),
     ("viscous_nms_rad", -1e-6)],
)
def test_bad_motor_parameters_name_the_field(field: str, value: float) -> None:
    with pytest.raises(ParameterError, match=field):
        MotorParams(**{field: value})


def test_unknown_keyword_rejected() -> None:
    with pytest.raises(TypeError):
        MotorParams(resistence_ohm=8.0)  # type: ignore[call-arg]
