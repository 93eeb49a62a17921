"""What eps alone can do (ftcnet.analysis.limits), against closed forms."""

from __future__ import annotations

import json

import control
import numpy as np
import pytest

from ftcnet.analysis.limits import eps_match, paper_fault_bounds, pd_closed_loop
from ftcnet.errors import ParameterError, ScenarioError
from ftcnet.imc import IntegratingLag
from ftcnet.plant import WinchParams
from ftcnet.sim.scenario import load_scenario

#: The design winch (15.5 ohm circuit): k = 9.385 mm/s/V, tau = 4 s (tests/plant).
NOMINAL = WinchParams().physics().model()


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


def test_derivative_on_the_measurement() -> None:
    # u = kp e - kd dy/dt on a perfect model: 1 / ((tau s + 1)(eps s + 1))
    ours = pd_closed_loop(NOMINAL, NOMINAL, 3.0, derivative="measurement")
    ref = control.tf([1.0], [NOMINAL.tau * 3.0, NOMINAL.tau + 3.0, 1.0])
    w = np.logspace(-3, 2, 30)
    np.testing.assert_allclose(ours(1j * w), ref(1j * w), rtol=1e-9)
    with pytest.raises(ParameterError, match="derivative"):
        pd_closed_loop(NOMINAL, NOMINAL, 3.0, derivative="filtered")


def test_pure_gain_fault_is_matched_exactly_by_eps() -> None:
    # k' = k / 2, tau' = tau: T_f = 1 / (2 eps s + 1), so eps_h = 2 eps matches it exactly
    t = np.arange(0.0, 90.0, 0.01)
    m = eps_match(IntegratingLag(k=NOMINAL.k / 2, tau=NOMINAL.tau), NOMINAL, 3.0, t,
                  _ramps(t), window_s=(30.0, 90.0))
    assert m.best_eps_s == pytest.approx(6.0, abs=5e-3)
    assert m.J_best_mm < 1e-3 * m.J_same_mm
    assert m.reduction_pct > 99.9


def _grid_j(tau_f: float, eps_grid: np.ndarray, t: np.ndarray, r: np.ndarray,
            mask: np.ndarray) -> np.ndarray:
    # independent of the module: the closed forms T_f = (tau s + 1) / (eps tau' s^2 +
    # (eps + tau) s + 1) (g = 1: a resistance fault leaves k) and T_h = 1 / (e s + 1)
    tau, eps = NOMINAL.tau, 3.0
    y_f = control.forced_response(
        control.tf([tau, 1.0], [eps * tau_f, eps + tau, 1.0]), t, r - r[0]).outputs
    return np.array([
        np.mean(np.abs(y_f - control.forced_response(
            control.tf([1.0], [e, 1.0]), t, r - r[0]).outputs)[mask])
        for e in eps_grid
    ])


@pytest.mark.parametrize(("tau_f", "window"), [(2.07, (35.0, 65.0)), (5.92, (100.0, 130.0))])
def test_resistance_faults_leave_most_of_the_deviation(
    tau_f: float, window: tuple[float, float]
) -> None:
    # the acceleration-driven part eps (tau - tau') s^2 of T_f - T_h is out of reach of
    # eps: on a 0.05 s grid of eps_h (closed forms, python-control) the best eps of the
    # healthy loops removes less than 30 % of the two-loop J for the paper's faults
    # (tau' = 2.07 s and 5.92 s, tests/plant), and the module finds that minimum
    t = np.arange(0.0, window[1], 0.01)
    r = _ramps(t)
    mask = (t >= window[0]) & (t < window[1])
    grid = np.arange(1.0, 6.0, 0.05)
    j = _grid_j(tau_f, grid, t, r, mask)
    j_same = j[round((3.0 - 1.0) / 0.05)]
    assert j.min() > 0.7 * j_same
    m = eps_match(IntegratingLag(k=NOMINAL.k, tau=tau_f), NOMINAL, 3.0, t, r, window_s=window)
    assert m.J_same_mm == pytest.approx(j_same, rel=1e-6)
    assert m.J_best_mm <= j.min() + 1e-6
    assert m.J_best_mm == pytest.approx(j.min(), rel=2e-3)
    # faster faulty loop -> faster healthy loops (the paper's remark), slower -> slower
    assert (m.best_eps_s < 3.0) == (tau_f < NOMINAL.tau)


def test_paper_fault_bounds_uses_the_scenarios_loops() -> None:
    # the shipped scenario: both faults, their labels, eps 3 s, and reductions below
    # 30 % as in the test above (the nodes' design model 9.43 mm/s/V and the 1 s
    # reference prefilter of the scenario move them a little)
    one, two = paper_fault_bounds("paper_fault_paper")
    assert (one.label, two.label) == ("fault type 1", "fault type 2")
    assert one.eps_s == two.eps_s == 3.0
    assert one.best_eps_s < 3.0 < two.best_eps_s
    for b in (one, two):
        assert 0.0 < b.reduction_pct < 30.0
        assert b.J_best_mm <= b.J_same_mm
    # actuators listed out of order: the faulty actuator's own eps is used
    sc = load_scenario("paper_fault_paper", [
        "actuators=[{node=3, eps_s=3.0}, {node=2, eps_s=3.0}, {node=1, eps_s=2.0}]"])
    assert {b.eps_s for b in paper_fault_bounds(sc)} == {2.0}


def test_no_mismatch_no_reduction() -> None:
    # faulty == healthy: J 0 with eps unchanged, and the search does not make it worse
    t = np.arange(0.0, 40.0, 0.01)
    m = eps_match(NOMINAL, NOMINAL, 3.0, t, _ramps(t))
    assert m.J_same_mm < 1e-9 and m.best_eps_s == 3.0 and m.J_best_mm == m.J_same_mm
    assert m.reduction_pct == 0.0 and m.to_dict()["reduction_pct"] == 0.0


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


def test_command_prints_and_exits_2_on_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    from ftcnet.cli import main

    assert main(["bound", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["scenario"] == "paper_fault_paper"
    assert [f["label"] for f in out["faults"]] == ["fault type 1", "fault type 2"]
    assert main(["bound", "paper_normal"]) == 2
    assert "no resistance fault" in capsys.readouterr().err
    assert main(["bound", "nosuch"]) == 2


# --- the eps chosen again every period (receding_match) ------------------------------


def test_discrete_loop_matches_python_control_c2d() -> None:
    # _simulate is the nodes' law each 10 ms period on the plant held under a ZOH; the
    # same loop assembled from python-control's exact c2d of k/(s(tau s + 1)) (states
    # x, v) and the law's matrices gives the same outputs
    from ftcnet.analysis.limits import _loop, _simulate

    h, tr = 0.01, 1.0
    plant = IntegratingLag(k=9.0, tau=2.5)
    loop = _loop(plant, NOMINAL, 3.0)
    pd = control.c2d(control.ss([[0.0, 1.0], [0.0, -1.0 / plant.tau]],
                                [[0.0], [plant.k / plant.tau]], [[1.0, 0.0]], [[0.0]]),
                     h, method="zoh")
    ad, bd = np.asarray(pd.A), np.asarray(pd.B)[:, 0]
    alpha = 1.0 - np.exp(-h / tr)
    t = np.arange(0.0, 40.0, h)
    r = _ramps(t)
    z = np.array([r[0], 0.0])
    f = r[0]
    ref = []
    for ri in r:  # u = kp (r_f - x) + kd ((r - r_f) / T_r - v), then r_f steps
        u = loop.kp * (f - z[0]) + loop.kd * ((ri - f) / tr - z[1])
        f += alpha * (ri - f)
        z = ad @ z + bd * u
        ref.append(z[0])
    ours, last = _simulate(loop, (r[0], 0.0, r[0]), r, h, "error", tr)
    np.testing.assert_allclose(ours, ref, rtol=0.0, atol=1e-8)
    assert last[2] == pytest.approx(f)


def test_receding_without_mismatch_keeps_eps() -> None:
    # faulty == healthy: the predictions coincide at eps, so eps is never changed
    from ftcnet.analysis.limits import receding_match

    t = np.arange(0.0, 40.0, 0.01)
    m = receding_match(NOMINAL, NOMINAL, 3.0, t, _ramps(t), window_s=(20.0, 30.0))
    assert m.J_same_mm == 0.0 and m.J_receding_mm == 0.0
    assert m.eps_range_s == (3.0, 3.0) and m.reduction_pct == 0.0


def test_receding_goes_below_the_best_constant_eps() -> None:
    # the shipped scenario: an eps chosen every 0.25 s over the next 2.5 s leaves less of
    # either fault's two-loop J than the best constant eps of eps_match (19.5 % / 27.8 %
    # removed), using the whole admissible interval of the nodes (0.2 s .. 8 s)
    from ftcnet.analysis.limits import paper_fault_receding

    const = paper_fault_bounds("paper_fault_paper")
    rec = paper_fault_receding("paper_fault_paper")
    for c, r in zip(const, rec, strict=True):
        assert r.label == c.label and (r.period_s, r.horizon_s) == (0.25, 2.5)
        # the same two-loop J with eps unchanged, continuous (eps_match) or per period
        assert r.J_same_mm == pytest.approx(c.J_same_mm, rel=0.01)
        assert r.J_receding_mm < c.J_best_mm
        assert 0.2 <= r.eps_range_s[0] < 3.0 < r.eps_range_s[1] <= 8.0
    # the scenario's own period and horizon are read from it; a scenario that retunes
    # once per excursion gets the shipped 0.25 s and 2.5 s
    sc = load_scenario("paper_fault_paper", ["coordinator.evaluation_period_s=1.0"])
    assert {m.period_s for m in paper_fault_receding(sc)} == {1.0}
    assert {(m.period_s, m.horizon_s) for m in paper_fault_receding("paper_fault_oneoff")} == {
        (0.25, 2.5)}


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"period_s": 0.0}, "period_s"),
        ({"horizon_s": -1.0}, "horizon_s"),
        ({"bounds_s": (3.0, 1.0)}, "bounds_s"),
        ({"window_s": (500.0, 600.0)}, "window_s"),
        ({"derivative": "filtered"}, "derivative"),
    ],
)
def test_receding_bad_input(kwargs: dict, match: str) -> None:
    from ftcnet.analysis.limits import receding_match

    t = np.arange(0.0, 40.0, 0.01)
    args = {"window_s": (20.0, 30.0), **kwargs}
    with pytest.raises(ParameterError, match=match):
        receding_match(NOMINAL, NOMINAL, 3.0, t, _ramps(t), **args)
