"""GP2Y0A02YK curve, ADC, polynomial compensation; encoder and current sensor."""

import math

import numpy as np
import pytest

from ftcnet.errors import ParameterError
from ftcnet.plant.sensor import Compensation, CurrentSensor, Encoder, IRSensor


def test_curve_reproduces_the_datasheet() -> None:
    # SHARP GP2Y0A02YK electro-optical characteristics: Vo = 0.4 V (typ) at 150 cm and
    # an output change of 2.05 V (typ) from 150 cm to 20 cm; 1.25 V at 50 cm on the curve
    s = IRSensor(noise_v=0.0)
    v = s.voltage_v(np.array([1500.0, 200.0, 500.0]))
    assert v[0] == pytest.approx(0.40, abs=0.002)
    assert v[1] - v[0] == pytest.approx(2.05, abs=0.002)
    assert v[2] == pytest.approx(1.25, abs=0.002)
    # monotonic over the working range, and the near-field fold below 15 cm
    grid = s.voltage_v(np.linspace(200.0, 1500.0, 200))
    assert np.all(np.diff(grid) < 0.0)
    assert s.voltage_v(100.0) < s.voltage_v(150.0)


def test_adc_conversion() -> None:
    s = IRSensor(noise_v=0.0)
    # 12 bits over 0-3 V: round(V / 3 * 4095)
    assert int(s.counts_of_voltage(1.5)) == 2048
    assert int(s.counts_of_voltage(3.5)) == 4095
    assert int(s.counts_of_voltage(-0.1)) == 0
    assert s.read_counts(500.0) == round(float(s.voltage_v(500.0)) / 3.0 * 4095)


def test_compensation_error_over_the_working_range() -> None:
    # the figure quoted in ftcnet.plant.sensor: 4.9 mm max, 1.8 mm rms over 200-1500 mm
    s = IRSensor()
    comp = Compensation.calibrate(s)
    err = comp.error_mm(s)
    assert np.max(np.abs(err)) < 6.0
    assert np.sqrt(np.mean(err**2)) < 2.5
    # a parabola in the raw counts cannot follow the hyperbola (the docstring's 118 mm)
    raw = Compensation.calibrate(s, basis="counts")
    assert np.max(np.abs(raw.error_mm(s))) > 100.0


def test_noise_is_seeded_and_has_the_predicted_spread() -> None:
    # one reading's scatter in mm = noise_v / |dV/dd|, dV/dd = -a / (d + d0)^2
    # (a = 91.32 V cm, d0 = 15.08 cm); at 70 cm: 3 mV / 12.62 mV/cm = 2.38 mm
    a, d0 = 91.32, 15.08
    slope_v_per_mm = a / (70.0 + d0) ** 2 / 10.0
    expected = 0.003 / slope_v_per_mm
    s1, s2 = IRSensor(seed=7), IRSensor(seed=7)
    comp = Compensation.calibrate(s1)
    r1 = s1.read_counts_array(np.full(4000, 700.0))
    r2 = s2.read_counts_array(np.full(4000, 700.0))
    np.testing.assert_array_equal(r1, r2)
    spread = float(np.std(comp.length_mm_array(r1)))
    assert spread == pytest.approx(expected, rel=0.1)
    assert IRSensor(seed=8).read_counts_array(np.full(50, 700.0)).tolist() != r1[:50].tolist()


def test_single_reading_round_trip() -> None:
    s = IRSensor(noise_v=0.0)
    comp = Compensation.calibrate(s)
    for length in (250.0, 600.0, 1100.0, 1450.0):
        assert comp.length_mm(s.read_counts(length)) == pytest.approx(length, abs=6.0)


def test_encoder_and_current_sensor() -> None:
    enc = Encoder(counts_per_rev=2048)
    step = 2.0 * math.pi / 2048
    assert enc.read_counts(1.0) == math.floor(1.0 / step)
    assert enc.read_rad(-1.0) == pytest.approx(math.floor(-1.0 / step) * step)
    cur = CurrentSensor(noise_a=0.0, resolution_a=0.001)
    assert cur.read_a(0.3867) == pytest.approx(0.387)


def test_sensor_validation() -> None:
    with pytest.raises(ParameterError, match="noise_v"):
        IRSensor(noise_v=-0.1)
    with pytest.raises(ParameterError, match="adc_bits"):
        IRSensor(adc_bits=4)
    with pytest.raises(ParameterError, match="length_mm"):
        IRSensor().read_counts(float("nan"))
    with pytest.raises(ParameterError, match="basis"):
        Compensation.calibrate(IRSensor(), basis="cubic")  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        IRSensor(noise=0.1)  # type: ignore[call-arg]


def test_exact_inverse_of_the_curve() -> None:
    # d = a / (V - c) - d0, quantised by one count: at 1500 mm one count is 2.2 mm
    s = IRSensor(noise_v=0.0)
    for length in (200.0, 500.0, 1000.0, 1500.0):
        slope_v_per_mm = 91.32 / (length / 10.0 + 15.08) ** 2 / 10.0
        lsb_mm = 3.0 / 4095 / slope_v_per_mm
        assert s.length_mm(s.read_counts(length)) == pytest.approx(length, abs=0.5 * lsb_mm + 0.2)


def test_scalar_and_array_paths_agree() -> None:
    # the fast scalar reading and the vectorised one draw the same noise and round alike
    lengths = np.linspace(50.0, 1700.0, 300)
    s1, s2 = IRSensor(seed=3), IRSensor(seed=3)
    assert [s1.read_counts(float(x)) for x in lengths] == s2.read_counts_array(lengths).tolist()
    comp = Compensation.calibrate(IRSensor())
    counts = np.arange(0, 4096, 7)
    np.testing.assert_allclose(
        [comp.length_mm(int(c)) for c in counts], comp.length_mm_array(counts), rtol=1e-12
    )


def test_block_drawn_noise_is_the_per_reading_stream() -> None:
    # The sensors draw their noise in blocks; numpy's Generator.standard_normal(n) yields
    # the n numbers of n scalar calls, so every reading must equal the one computed with
    # a draw per reading from default_rng(seed) (the documented formulas, written out
    # here), across block boundaries and with scalar and array reads interleaved.
    from ftcnet.plant.sensor import NOISE_BLOCK

    a, d0, c0 = 91.32, 15.08, -0.153
    rng = np.random.default_rng(11)
    s = IRSensor(seed=11, noise_v=0.003)
    lengths = np.linspace(150.0, 1600.0, 2 * NOISE_BLOCK + 300)
    got: list[int] = []
    for k in range(0, lengths.size, 500):
        chunk = lengths[k : k + 500]
        if (k // 500) % 2:
            got += s.read_counts_array(chunk).tolist()
        else:
            got += [s.read_counts(float(x)) for x in chunk]
    want = []
    for x in lengths:
        v = a / (float(x) / 10.0 + d0) + c0 + 0.003 * float(rng.standard_normal())
        want.append(min(max(round(v / 3.0 * 4095), 0), 4095))
    assert got == want

    rng = np.random.default_rng(5)
    cur = CurrentSensor(seed=5, noise_a=0.002, resolution_a=0.001)
    true_a = np.linspace(-1.0, 1.0, NOISE_BLOCK + 77)
    want_a = [round((float(i) + 0.002 * float(rng.standard_normal())) / 0.001) * 0.001
              for i in true_a]
    assert [cur.read_a(float(i)) for i in true_a] == want_a
    with pytest.raises(ParameterError, match="current_a"):
        cur.read_a(float("inf"))
    with pytest.raises(ParameterError, match="angle_rad"):
        Encoder().read_counts(float("nan"))
