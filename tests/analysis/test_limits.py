"""The bound on the paper's strategy (ftcnet.analysis.limits) against closed forms."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from ftcnet.analysis.limits import eps_match, paper_fault_bounds, pd_closed_loop
from ftcnet.errors import ParameterError, ScenarioError
from ftcnet.imc import IntegratingLag
from ftcnet.sim.scenario import load_scenario

NOMINAL = IntegratingLag(k=9.385, tau=4.0)


def _ramps(t: np.ndarray) -> np.ndarray:
    # the paper scenarios' 30 s period: up 0-10 s, hold, down 15-25 s, hold
    return np.interp(np.mod(t, 30.0), [0, 10, 15, 25, 30], [300, 900, 900, 300, 300])


def test_perfect_model_is_first_order() -> None:
    # closed form: 1 / (eps s + 1), unit-step response 1 - exp(-t/eps)
    t = np.linspace(0.0, 20.0, 401)
    y = control.step_response(pd_closed_loop(NOMINAL, NOMINAL, 3.0), t).outputs
    np.testing.assert_allclose(y, 1.0 - np.exp(-t / 3.0), atol=1e-9)


@pytest.mark.parametrize(("k_f", "tau_f"), [(9.385, 2.07), (9.385, 5.92), (6.0, 4.0), (12.0, 3.0)])
def test_mismatched_loop_matches_python_control_feedback(k_f: float, tau_f: float) -> None:
    # (tau s + 1) / (g eps tau' s^2 + (g eps + tau) s + 1), g = k / k', against
    # python-control's own feedback of the PD and the plant
    eps = 3.0
    plant = IntegratingLag(k=k_f, tau=tau_f)
    kp = 1.0 / (NOMINAL.k * eps)
    ref = control.feedback(
        control.tf([NOMINAL.tau * kp, kp], [1]) * control.tf([k_f], [tau_f, 1, 0]), 1
    )
    g = NOMINAL.k / k_f
    closed = control.tf([NOMINAL.tau, 1.0], [g * eps * tau_f, g * eps + NOMINAL.tau, 1.0])
    w = np.logspace(-3, 2, 40)
    ours = pd_closed_loop(plant, NOMINAL, eps)(1j * w)
    np.testing.assert_allclose(ours, ref(1j * w), rtol=1e-9)
    np.testing.assert_allclose(ours, closed(1j * w), rtol=1e-9)


def test_pure_gain_fault_is_matched_exactly_by_eps() -> None:
    # k' = k / 2, tau' = tau: T_f = 1 / (2 eps s + 1), so eps_h = 2 eps matches it exactly
    t = np.arange(0.0, 90.0, 0.01)
    m = eps_match(
        IntegratingLag(k=NOMINAL.k / 2, tau=4.0), NOMINAL, 3.0, t, _ramps(t), window_s=(30.0, 90.0)
    )
    assert m.best_eps_s == pytest.approx(6.0, abs=5e-3)
    assert m.J_best_mm < 1e-3 * m.J_same_mm
    assert m.reduction_pct > 99.9


def test_resistance_faults_leave_most_of_the_deviation() -> None:
    # the acceleration-driven part g eps (tau - tau') s^2 of T_f - T_h is out of reach of
    # eps: for the paper's faults (tau' = 2.07 s and 5.92 s, k unchanged) the best eps of
    # the healthy loops lowers the two-loop J by less than 30 %
    bounds = paper_fault_bounds("paper_fault_paper")
    assert [b.label for b in bounds] == ["fault type 1", "fault type 2"]
    one, two = bounds
    # faster faulty loop -> faster healthy loops (the paper's remark), slower -> slower
    assert one.best_eps_s < 3.0 < two.best_eps_s
    for b in bounds:
        assert b.J_same_mm > 20.0
        assert 0.0 < b.reduction_pct < 30.0
        assert b.J_best_mm > 0.7 * b.J_same_mm


def test_the_search_finds_the_grid_minimum() -> None:
    # independent of the minimiser: a 0.05 s grid of eps_h never beats it by more than
    # the grid's resolution would allow
    t = np.arange(0.0, 65.0, 0.01)
    r = _ramps(t)
    faulty = IntegratingLag(k=NOMINAL.k, tau=2.07)
    m = eps_match(faulty, NOMINAL, 3.0, t, r, window_s=(35.0, 65.0))
    y_f = control.forced_response(pd_closed_loop(faulty, NOMINAL, 3.0), t, r - r[0]).outputs
    mask = (t >= 35.0) & (t < 65.0)
    grid = []
    for e in np.arange(1.5, 4.0, 0.05):
        # the healthy loop in closed form, 1 / (e s + 1)
        y_h = control.forced_response(control.tf([1], [e, 1]), t, r - r[0]).outputs
        grid.append(float(np.mean(np.abs(y_f - y_h)[mask])))
    assert m.J_best_mm <= min(grid) + 1e-6
    assert math.isclose(m.J_same_mm, grid[round((3.0 - 1.5) / 0.05)], rel_tol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"eps_s": -1.0}, "eps_s"),
        ({"eps_s": float("nan")}, "eps_s"),
        ({"bounds_s": (3.0, 1.0)}, "bounds_s"),
        ({"window_s": (500.0, 600.0)}, "window_s"),
        ({"r_mm": np.full(100, np.nan)}, "finite"),
        ({"r_mm": np.zeros(7)}, "same length"),
    ],
)
def test_bad_input_names_what(kwargs: dict, match: str) -> None:
    t = np.arange(100, dtype=float) * 0.1
    args = {"eps_s": 3.0, "t_s": t, "r_mm": _ramps(t)} | kwargs
    with pytest.raises(ParameterError, match=match):
        eps_match(IntegratingLag(k=9.0, tau=2.0), NOMINAL, **args)


def test_scenario_without_resistance_fault() -> None:
    with pytest.raises(ScenarioError, match="no resistance fault"):
        paper_fault_bounds(load_scenario("paper_normal"))
