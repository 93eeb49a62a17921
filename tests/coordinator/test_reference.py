"""Reference profiles against closed forms and numpy.interp."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftcnet.coordinator import ReferenceProfile
from ftcnet.errors import ParameterError


def test_steps_are_right_continuous() -> None:
    r = ReferenceProfile.steps(500.0, [(5.0, 800.0), (60.0, 400.0)])
    assert r.value_mm(0.0) == 500.0
    assert r.value_mm(4.999) == 500.0
    assert r.value_mm(5.0) == 800.0
    assert r.value_mm(59.99) == 800.0
    assert r.value_mm(60.0) == 400.0
    assert r.value_mm(1e6) == 400.0
    assert r.rate_mm_s(10.0) == 0.0


def test_rate_limited_step_is_a_ramp() -> None:
    # A 300 mm step at 5 s limited to 50 mm/s: r = 500 + 50 (t - 5) until 11 s.
    r = ReferenceProfile.steps(500.0, [(5.0, 800.0)], max_rate_mm_s=50.0)
    assert r.value_mm(5.0) == pytest.approx(500.0)
    assert r.value_mm(8.0) == pytest.approx(650.0)
    assert r.value_mm(11.0) == pytest.approx(800.0)
    assert r.value_mm(20.0) == pytest.approx(800.0)
    assert r.rate_mm_s(7.0) == pytest.approx(50.0)


def test_rate_limited_step_interrupted_starts_from_where_the_ramp_got() -> None:
    # 500 -> 800 at 10 mm/s from 0 s, then back to 500 at 10 s: at 10 s the ramp is
    # at 600, so the second ramp goes 600 -> 500 in 10 s.
    r = ReferenceProfile.steps(500.0, [(0.0, 800.0), (10.0, 500.0)], max_rate_mm_s=10.0)
    assert r.value_mm(10.0) == pytest.approx(600.0)
    assert r.value_mm(15.0) == pytest.approx(550.0)
    assert r.value_mm(20.0) == pytest.approx(500.0)
    assert r.value_mm(25.0) == pytest.approx(500.0)


def test_ramp_closed_form() -> None:
    r = ReferenceProfile.ramp(400.0, 1000.0, start_s=10.0, duration_s=60.0)
    t = np.array([0.0, 10.0, 25.0, 70.0, 100.0])
    np.testing.assert_allclose(r.sample_mm(t), [400.0, 400.0, 550.0, 1000.0, 1000.0])


def test_square_wave_levels() -> None:
    r = ReferenceProfile.square(400.0, 800.0, period_s=20.0, duration_s=100.0, start_s=10.0)
    # low until 10 s; high in [10, 20), low in [20, 30), high in [30, 40) ...
    assert r.value_mm(9.99) == 400.0
    assert r.value_mm(10.0) == 800.0
    assert r.value_mm(19.99) == 800.0
    assert r.value_mm(20.0) == 400.0
    assert r.value_mm(35.0) == 800.0
    low_first = ReferenceProfile.square(
        400.0, 800.0, period_s=20.0, duration_s=100.0, start_s=10.0, first="low"
    )
    assert low_first.value_mm(15.0) == 400.0
    assert low_first.value_mm(20.0) == 800.0
    assert low_first.value_mm(30.0) == 400.0


def test_square_wave_duty_and_mean() -> None:
    # Duty 0.25 over whole periods: the time average is low + 0.25 (high - low).
    r = ReferenceProfile.square(0.0, 100.0, period_s=4.0, duration_s=400.0, duty=0.25)
    t = np.arange(0.0, 400.0, 0.001)
    assert float(np.mean(r.sample_mm(t))) == pytest.approx(25.0, abs=1e-6)


def test_table_linear_matches_numpy_interp() -> None:
    pts = [(0.0, 400.0), (10.0, 600.0), (25.0, 550.0), (40.0, 900.0)]
    r = ReferenceProfile.table(pts)
    t = np.linspace(-5.0, 50.0, 1001)
    expected = np.interp(t, [p[0] for p in pts], [p[1] for p in pts])
    np.testing.assert_allclose(r.sample_mm(t), expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose([r.value_mm(x) for x in t], expected, rtol=0, atol=1e-9)


def test_table_previous_holds() -> None:
    r = ReferenceProfile.table([(0.0, 400.0), (10.0, 600.0)], interpolation="previous")
    assert r.value_mm(9.99) == 400.0
    assert r.value_mm(10.0) == 600.0


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(0.0, 100.0), min_size=1, max_size=12),
    st.lists(st.floats(-10.0, 120.0), min_size=1, max_size=40),
)
def test_value_matches_vectorised_sample_in_any_order(
    step_times: list[float], query: list[float]
) -> None:
    times = sorted(set(step_times))
    steps = [(t, 300.0 + 10.0 * i) for i, t in enumerate(times)]
    r = ReferenceProfile.steps(250.0, steps, max_rate_mm_s=7.0)
    vec = r.sample_mm(np.array(query))
    # value_mm keeps a cursor; queries in arbitrary order must still be exact.
    scalar = [r.value_mm(q) for q in query]
    np.testing.assert_allclose(scalar, vec, rtol=0, atol=1e-9)


def test_from_spec_matches_scenario_schema() -> None:
    spec = {"kind": "steps", "points": [[0.0, 400.0], [5.0, 800.0]], "low_mm": 400.0,
            "high_mm": 800.0, "period_s": 60.0, "start_s": 0.0, "rate_mm_s": 40.0}
    r = ReferenceProfile.from_spec(spec, duration_s=150.0)
    assert r.value_mm(5.0) == pytest.approx(400.0)
    assert r.value_mm(10.0) == pytest.approx(600.0)
    sq = ReferenceProfile.from_spec(
        {"kind": "square", "low_mm": 400.0, "high_mm": 800.0, "period_s": 60.0,
         "start_s": 0.0, "rate_mm_s": 0.0},
        duration_s=150.0,
    )
    assert sq.value_mm(10.0) == 400.0 and sq.value_mm(30.0) == 800.0
    assert sq.value_mm(60.0) == 400.0
    ramps = ReferenceProfile.from_spec({"kind": "ramps", "points": [[0, 400], [10, 500]]}, 20.0)
    assert ramps.value_mm(5.0) == pytest.approx(450.0)


def test_bad_specs_name_key_and_rule() -> None:
    with pytest.raises(ParameterError, match=r"unknown key\(s\) \['colour'\]"):
        ReferenceProfile.from_spec({"kind": "steps", "points": [[0, 1]], "colour": 1}, 10.0)
    with pytest.raises(ParameterError, match="kind must be one of"):
        ReferenceProfile.from_spec({"kind": "sine"}, 10.0)
    with pytest.raises(ParameterError, match="needs at least one point"):
        ReferenceProfile.from_spec({"kind": "steps", "points": []}, 10.0)
    with pytest.raises(ParameterError, match="non-decreasing"):
        ReferenceProfile([0.0, 2.0, 1.0], [1.0, 2.0, 3.0])
    with pytest.raises(ParameterError, match="at most twice"):
        ReferenceProfile([1.0, 1.0, 1.0], [1.0, 2.0, 3.0])
    with pytest.raises(ParameterError, match="max_rate_mm_s must be > 0"):
        ReferenceProfile.steps(0.0, [(1.0, 2.0)], max_rate_mm_s=-1.0)
    with pytest.raises(ParameterError, match="duty"):
        ReferenceProfile.square(0.0, 1.0, 1.0, 10.0, duty=1.0)


def test_time_at_level_looks_back_over_the_monotone_stretch() -> None:
    # The paper's wave (up 60 mm/s for 10 s, hold 5 s, down, hold): the time of a
    # level on a ramp is its closed form t0 + (level - r0) / rate; a level beyond the
    # stretch gives its nearest end (a hold's end, not its start), and the search never
    # crosses a reversal or a step.
    r = ReferenceProfile([0.0, 10.0, 15.0, 25.0, 30.0, 40.0],
                         [300.0, 900.0, 900.0, 300.0, 300.0, 900.0])
    assert r.time_at_mm(8.0, 540.0) == pytest.approx((540.0 - 300.0) / 60.0)
    assert r.time_at_mm(13.0, 660.0) == pytest.approx(6.0)  # back over the hold
    assert r.time_at_mm(20.0, 750.0) == pytest.approx(15.0 + 150.0 / 60.0)  # going down
    assert r.time_at_mm(32.0, 330.0) == pytest.approx(30.5)
    assert r.time_at_mm(32.0, 290.0) == 30.0  # beyond: the hold's end, before a reversal
    assert r.time_at_mm(20.0, 950.0) == 15.0  # beyond the top: the top hold's end
    assert r.time_at_mm(13.0, 950.0) == 13.0  # r(13) moves away from it going back
    assert r.time_at_mm(8.0, 100.0) == 0.0  # the first knot: r is constant before it
    assert r.time_at_mm(8.0, r.value_mm(8.0)) == 8.0
    assert r.time_at_mm(-1.0, 500.0) == -1.0
    assert r.time_at_mm(50.0, 600.0) == pytest.approx(35.0)  # after the last knot
    # the cursor of value_mm is not left behind: later values are still exact
    assert r.value_mm(36.0) == pytest.approx(660.0)
    s = ReferenceProfile.steps(500.0, [(5.0, 800.0), (60.0, 400.0)])
    assert s.time_at_mm(10.0, 600.0) == 10.0  # never rewound into a step
    assert s.time_at_mm(61.0, 450.0) == 61.0
    assert r.time_at_mm(8.0, math.nan) == 8.0


def test_time_ahead_mirrors_time_at() -> None:
    # The same wave: ahead over a ramp the closed form t0 + (level - r0) / rate, across
    # a hold to the next ramp, the nearest end (a hold's start) when the level lies
    # beyond, never across a step or a reversal.
    r = ReferenceProfile([0.0, 10.0, 15.0, 25.0, 30.0, 40.0],
                         [300.0, 900.0, 900.0, 300.0, 300.0, 900.0])
    assert r.time_ahead_mm(2.0, 600.0) == pytest.approx(5.0)
    assert r.time_ahead_mm(26.0, 350.0) == pytest.approx(30.0 + 50.0 / 60.0)
    assert r.time_ahead_mm(12.0, 600.0) == pytest.approx(20.0)  # a hold, then down
    assert r.time_ahead_mm(8.0, 950.0) == 10.0  # beyond the top: the hold's start
    assert r.time_ahead_mm(22.0, 200.0) == 25.0
    assert r.time_ahead_mm(2.0, 200.0) == 2.0  # r moves away from it
    assert r.time_ahead_mm(-5.0, 360.0) == pytest.approx(1.0)  # before the first knot
    assert r.time_ahead_mm(45.0, 950.0) == 45.0  # after the last knot: constant
    assert r.time_ahead_mm(8.0, math.nan) == 8.0
    s = ReferenceProfile.steps(500.0, [(5.0, 800.0), (60.0, 400.0)])
    assert s.time_ahead_mm(1.0, 600.0) == 1.0  # never across a step
    # nor across a step into the ramp after it (600 -> 900 from 5 s to 10 s)
    u = ReferenceProfile([0.0, 5.0, 5.0, 10.0], [300.0, 300.0, 600.0, 900.0])
    assert u.time_ahead_mm(1.0, 700.0) == 1.0
    assert u.time_ahead_mm(6.0, 780.0) == pytest.approx(8.0)  # after it, the ramp
    assert u.time_at_mm(8.0, 400.0) == 5.0  # back: the step's end, never into it
    # both searches agree on a ramp: ahead from tau_back to r(now) is now again
    assert r.time_ahead_mm(r.time_at_mm(8.0, 500.0), r.value_mm(8.0)) == pytest.approx(8.0)

