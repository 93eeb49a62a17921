"""Tests of the reconfiguration module: the bounded golden-section search against
scipy.optimize.minimize_scalar (bounded), the admissible interval, the prediction of
(27), the paper's strategy through CMD frames and the local strategy."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from ftcnet.actuator import NodeConfig
from ftcnet.actuator.controller import imc_pd_gains, two_dof_gains
from ftcnet.actuator.reconfig import (
    LoopModel,
    golden_section,
    local_retune,
    predict_loop,
    retune_cost,
)
from ftcnet.errors import ParameterError, ReconfigurationError
from ftcnet.fieldbus.enums import FaultClass, Mode
from ftcnet.plant import FAULT_TYPE_1_OHM, FAULT_TYPE_2_OHM, ResistanceChange

from .harness import Rig, square_reference

K, TAU = 9.43, 4.0
ARGS = {"horizon_s": 5.0, "step_s": 0.05, "u_max_v": 12.0, "derivative": "prefiltered",
        "ref_filter_s": 1.0}


def cost_for(tau_faulty: float, r: float, y0: float, yj0: float):  # type: ignore[no-untyped-def]
    kp_j, kd_j = imc_pd_gains(K, TAU, 1.0)
    faulty = predict_loop(LoopModel(K, tau_faulty, 0.0, kp_j, kd_j), r_mm=r, y0_mm=yj0,
                          v0_mm_s=0.0, rf0_mm=yj0, **ARGS)  # type: ignore[arg-type]
    own = LoopModel(K, TAU, 0.0, 0.0, 0.0)

    def cost(eps: float) -> float:
        return retune_cost(eps, own=own, faulty=faulty, design_k=K, design_tau_s=TAU,
                           w1=1.0, w2=1.0, r_mm=r, y0_mm=y0, v0_mm_s=0.0, rf0_mm=y0,
                           **ARGS)  # type: ignore[arg-type]
    return cost


@pytest.mark.parametrize(("tau_faulty", "r", "y0"), [
    (FAULT_TYPE_2_OHM / 15.5 * TAU, 450.0, 400.0),
    (FAULT_TYPE_1_OHM / 15.5 * TAU, 450.0, 400.0),
    (5.0, 380.0, 420.0),
])
def test_golden_section_agrees_with_scipy_bounded(tau_faulty: float, r: float,
                                                  y0: float) -> None:
    cost = cost_for(tau_faulty, r, y0, y0)
    lo, hi = 0.2, 8.0
    g = golden_section(cost, lo, hi, xtol=1e-4)
    s = minimize_scalar(cost, bounds=(lo, hi), method="bounded", options={"xatol": 1e-5})
    assert g.x == pytest.approx(s.x, abs=2e-3)
    # J is piecewise smooth (saturation switches on the 50 ms prediction grid): 0.1 %
    assert g.fun == pytest.approx(s.fun, rel=1e-3, abs=1e-9)
    # and a dense grid finds nothing better
    grid = np.linspace(lo, hi, 400)
    assert g.fun <= min(cost(float(e)) for e in grid) + 1e-6


def test_retuning_slows_the_healthy_loop_for_a_slower_faulty_one() -> None:
    # the faulty node is slower (type 2: tau x 1.48) -> the optimum eps is larger than
    # the nominal 1 s; faster (type 1) -> smaller
    slow = golden_section(cost_for(5.94, 450.0, 400.0, 400.0), 0.2, 8.0)
    fast = golden_section(cost_for(2.06, 450.0, 400.0, 400.0), 0.2, 8.0)
    assert slow.x > 1.2
    assert fast.x < 1.0


@settings(max_examples=60, deadline=None)
@given(
    a=st.floats(-50.0, 50.0),
    width=st.floats(1e-3, 100.0),
    x_star=st.floats(-200.0, 200.0),
    curv=st.floats(0.01, 100.0),
)
def test_golden_section_stays_in_the_interval(a: float, width: float, x_star: float,
                                              curv: float) -> None:
    b = a + width
    seen: list[float] = []

    def f(x: float) -> float:
        seen.append(x)
        return curv * (x - x_star) ** 2

    res = golden_section(f, a, b, xtol=1e-6 * max(1.0, width))
    assert all(a <= x <= b for x in seen)
    # a convex quadratic: the minimiser is x* clipped to the interval (closed form)
    assert res.x == pytest.approx(min(max(x_star, a), b), abs=2e-6 * max(1.0, width))


def test_golden_section_rejects_bad_input() -> None:
    with pytest.raises(ReconfigurationError, match="lower < upper"):
        golden_section(lambda x: x, 2.0, 1.0)
    with pytest.raises(ReconfigurationError, match="not finite"):
        golden_section(lambda x: math.nan, 0.0, 1.0)


def test_predict_loop_matches_python_control_without_saturation() -> None:
    # predict_loop on a perfect model: the step response of 1/((T_r s+1)(eps s+1))
    kp, kd = imc_pd_gains(K, TAU, 1.0)
    p = predict_loop(LoopModel(K, TAU, 0.0, kp, kd), r_mm=5.0, y0_mm=0.0, v0_mm_s=0.0,
                     rf0_mm=0.0, horizon_s=8.0, step_s=0.01, u_max_v=1e3,
                     derivative="prefiltered", ref_filter_s=1.0)
    t = np.arange(1, len(p.y_mm) + 1) * 0.01
    _, y = control.step_response(5.0 * control.tf([1.0], [1.0, 2.0, 1.0]), T=t)
    assert np.max(np.abs(np.array(p.y_mm) - y)) < 0.02 * 5.0


def test_local_retune_authority() -> None:
    kw = {"c_mm_s": 0.0, "eps_s": 1.0, "nominal_tau_s": TAU, "horizon_s": 5.0,
          "step_s": 0.05, "u_max_v": 12.0, "derivative": "prefiltered", "ref_filter_s": 1.0}
    # a slower winch (type 2) for a 10 mm step: eq. (10) with the identified model
    g = local_retune(k_hat=9.3, tau_hat_s=5.9, probe_step_mm=10.0, **kw)  # type: ignore[arg-type]
    assert g == pytest.approx(imc_pd_gains(9.3, 5.9, 1.0))
    # a winch at 20 % effectiveness for a 100 mm step would need > 12 V: no authority
    assert local_retune(k_hat=1.9, tau_hat_s=4.0, probe_step_mm=100.0, **kw) is None  # type: ignore[arg-type]


@pytest.mark.parametrize("resistance_ohm", [FAULT_TYPE_1_OHM, FAULT_TYPE_2_OHM])
def test_local_strategy_restores_the_nominal_step_response(resistance_ohm: float) -> None:
    # Node 1 has a resistance fault from the start; with the local strategy it
    # re-identifies, is classified LoE and retunes itself. A 10 mm step (no saturation)
    # then follows the nominal loop 1/((T_r s+1)(eps s+1)) (python-control) within
    # 0.5 mm (5 % of the step); without the strategy it is off by more than that.
    # The load feedforward is off: it does not change a step response (a constant
    # voltage, tested in test_node.py) but it changes the excitation history, hence the
    # identified k by a fraction of a percent (9.32 against 9.25 mm/s/V here, true 9.48),
    # which this test of the retuning formula should not depend on.
    errors = {}
    for strategy in ("local", "none"):
        cfg = NodeConfig(strategy=strategy, sync_law="none", load_feedforward=False)
        rig = Rig(configs=cfg, faults=[ResistanceChange(actuator=1, onset_s=0.0,
                                                        resistance_ohm=resistance_ohm)],
                  noise_mm=0.5, seed=3)
        rig.run(24.0, square_reference(400.0, 430.0, 3.0))
        node = rig.nodes[0]
        if strategy == "local":
            assert node.health == FaultClass.LOSS_OF_EFFECTIVENESS
            assert node.local_gains is not None
            assert node.counters["local_retunes"] >= 1
        rig.run(10.0, lambda t: 400.0)  # settle at 400 mm
        y0 = float(rig.crane.length_mm[0])
        ys: list[float] = []

        def record(r: Rig, ys: list[float] = ys, y0: float = y0) -> None:
            ys.append(float(r.crane.length_mm[0]) - y0)

        rig.run(12.0, lambda t: 410.0, record)
        t = np.arange(1, len(ys) + 1) * rig.period
        # one period of delay: the CMD reaches the law with the next SYNC
        _, target = control.step_response(10.0 * control.tf([1.0], [1.0, 2.0, 1.0]),
                                          T=t - rig.period)
        errors[strategy] = float(np.max(np.abs(np.array(ys) - target)))
    assert errors["local"] < 0.5
    assert errors["none"] > errors["local"]


def _slowed_node_1(cfg: NodeConfig, noise_mm: float) -> Rig:
    """Three nodes, node 1 slowed by fault type 2 from the start, after 14 s of a
    100 mm square wave (the identifiers confident)."""
    rig = Rig(configs=cfg, faults=[ResistanceChange(actuator=1, onset_s=0.0,
                                                    resistance_ohm=FAULT_TYPE_2_OHM)],
              noise_mm=noise_mm, seed=3)
    rig.run(14.0, square_reference(400.0, 500.0, 3.5))
    return rig


def _reconfigure_for_node_1(rig: Rig) -> None:
    """The coordinator's RECONFIGURE naming node 1 (LoE), iteration 1 (scripted)."""
    rig.mode = Mode.RECONFIGURE
    rig.faulty_node = 1
    rig.fault_class = FaultClass.LOSS_OF_EFFECTIVENESS
    rig.iteration = 1


def test_paper_strategy_retunes_healthy_nodes_on_reconfigure() -> None:
    # Node 1 slowed by fault type 2; the coordinator (scripted here) sends RECONFIGURE
    # naming node 1. Nodes 2 and 3 solve (27) and slow down (eps > nominal), within the
    # admissible interval; node 1 (the faulty one) keeps its eps; an iteration number
    # is solved once.
    cfg = NodeConfig(strategy="paper")
    rig = _slowed_node_1(cfg, noise_mm=1.0)
    _reconfigure_for_node_1(rig)
    rig.run(1.0, lambda t: 400.0)
    assert rig.nodes[0].eps_s == cfg.eps_s
    for node in rig.nodes[1:]:
        assert node.counters["reconfigurations"] == 1
        assert node.eps_s > cfg.eps_s
        assert node.eps_interval.contains(node.eps_s)
        kp, kd = imc_pd_gains(cfg.model_k_mm_s_v, cfg.model_tau_s, node.eps_s)
        assert node.controller.kp == pytest.approx(kp)
        assert node.controller.kd == pytest.approx(kd)
    # iteration 2 runs again with fresh data; the iteration bound is respected
    rig.iteration = 2
    rig.run(0.5, lambda t: 400.0)
    assert all(n.counters["reconfigurations"] == 2 for n in rig.nodes[1:])
    rig.iteration = cfg.max_iterations + 1
    rig.run(0.5, lambda t: 400.0)
    assert all(n.counters["reconfigurations"] == 2 for n in rig.nodes[1:])
    # the coordinator clears the faulty node: nominal tuning again
    rig.mode = Mode.RUN
    rig.faulty_node = 0
    rig.run(0.5, lambda t: 400.0)
    assert all(n.eps_s == cfg.eps_s for n in rig.nodes)


def test_local_strategy_follows_a_second_fault() -> None:
    # Fault type 1 (0-20 s) then type 2 (from 20 s) on node 1: the local gains of the
    # first are dropped when the identifier sees the plant change, and the node retunes
    # for the second: kd = tau_hat / (k_hat eps) with tau_hat ~ 5.9 s (eq. 10).
    cfg = NodeConfig(strategy="local", sync_law="none")
    rig = Rig(configs=cfg, faults=[
        ResistanceChange(actuator=1, onset_s=0.0, end_s=20.0, resistance_ohm=FAULT_TYPE_1_OHM),
        ResistanceChange(actuator=1, onset_s=20.0, resistance_ohm=FAULT_TYPE_2_OHM),
    ], ir_noise_v=0.003, seed=3)
    rig.run(20.0, square_reference(400.0, 430.0, 3.0))
    node = rig.nodes[0]
    assert node.local_gains is not None
    kd_first = node.local_gains[2]
    rig.run(14.0, square_reference(400.0, 430.0, 3.0))
    true = rig.crane.winch(0).true_model(rig.t)
    assert true is not None
    assert node.ident.resets >= 1
    assert node.local_gains is not None
    assert node.ident.tau_s == pytest.approx(true.tau, rel=0.05)
    # the fault was there from the start: the node never identified a healthy plant
    # of its own (Measurement.note_healthy), so it retunes for the identified model
    # itself
    assert node.measurement.healthy_model is None
    assert node.accommodation.model is not None
    k_m, tau_m = node.accommodation.model
    assert (k_m, tau_m) == pytest.approx((node.ident.k, node.ident.tau_s), rel=0.06)
    # the slower plant: the two-degree-of-freedom gains of that model
    assert node.local_gains == pytest.approx(
        two_dof_gains(k_m, tau_m, 1.0, nominal_k=cfg.model_k_mm_s_v,
                      nominal_tau_s=cfg.model_tau_s), rel=1e-9)
    assert node.local_gains[2] > 2.0 * kd_first


def test_solve_eps_from_a_moving_state_matches_identical_loops() -> None:
    # Two identical loops (same plant, the faulty one on eps_j = 2 s) from the same
    # state in motion (speed, prefilter behind the output) under a ramp: the predicted
    # outputs coincide exactly at eps = eps_j, so (27) with w1 = w2 = 1 is 0 there and
    # the golden section finds eps_j.
    from ftcnet.actuator.reconfig import solve_eps

    kp_j, kd_j = imc_pd_gains(K, TAU, 2.0)
    refs = [500.0 + 60.0 * 0.05 * (q + 1) for q in range(60)]  # 60 mm/s for 3 s
    state = (480.0, 55.0, 470.0)
    res = solve_eps(
        lower_s=0.2, upper_s=8.0, own=LoopModel(K, TAU, 0.0, 0.0, 0.0),
        faulty=LoopModel(K, TAU, 0.0, kp_j, kd_j), design_k=K, design_tau_s=TAU,
        w1=1.0, w2=1.0, r_mm=refs, own_state=state, faulty_state=state, horizon_s=3.0,
        step_s=0.05, u_max_v=12.0, derivative="prefiltered", ref_filter_s=1.0,
    )
    assert res.x == pytest.approx(2.0, abs=2e-3)
    assert res.fun == pytest.approx(0.0, abs=0.05)


def test_retune_from_state_follows_the_faulty_loop_where_it_is() -> None:
    # Fault type 2 slows node 1 (tau 4 -> 5.9 s). On a ramp, RECONFIGURE with
    # retune_from="state": nodes 2 and 3 solve (27) from their current state and node
    # 1's (from its STATUS) over the next rho, the reference extrapolated; node 1 lags,
    # so they slow down (eps above nominal) within the admissible interval.
    cfg = NodeConfig(strategy="paper", retune_from="state", rho_s=3.0)
    rig = _slowed_node_1(cfg, noise_mm=0.5)
    rig.run(4.0, lambda t: 400.0 + 20.0 * (t - 14.0))  # a ramp of 20 mm/s
    _reconfigure_for_node_1(rig)
    rig.run(0.02, lambda t: 400.0 + 20.0 * (t - 14.0))
    assert rig.nodes[0].eps_s == cfg.eps_s
    for node in rig.nodes[1:]:
        assert node.counters["reconfigurations"] == 1
        assert node.last_reconfig is not None
        assert node.eps_s == node.last_reconfig["eps_s"]
        assert node.eps_s > cfg.eps_s
        assert node.eps_interval.contains(node.eps_s)
    with pytest.raises(ParameterError, match="retune_from must be one of"):
        NodeConfig(retune_from="future")  # type: ignore[arg-type]


def test_retune_from_state_needs_a_confident_model_of_the_faulty_node() -> None:
    # From the loops' current state a guessed model of node j would steer the node
    # towards wherever node j happens to be: no retuning before node j's COND has once
    # reported min_confidence_pct.
    cfg = NodeConfig(strategy="paper", retune_from="state", rho_s=3.0,
                     min_confidence_pct=100.0)
    rig = _slowed_node_1(cfg, noise_mm=0.5)
    assert all(not n.peers[1].was_confident for n in rig.nodes[1:])
    _reconfigure_for_node_1(rig)
    rig.run(0.02, lambda t: 400.0)
    for node in rig.nodes[1:]:
        assert node.counters["reconfig_skipped"] == 1
        assert node.counters["reconfigurations"] == 0
        assert node.eps_s == cfg.eps_s


def test_prediction_carries_the_bumpless_offset() -> None:
    # No feedback (kp = kd = 0) and an offset b that does not decay: the plant from
    # rest under a constant b, x(t) = k b (t - tau (1 - exp(-t/tau))) (closed form);
    # with decay d per step the voltage of step n is b d^n (u_peak the first)
    loop = LoopModel(K, TAU, 0.0, 0.0, 0.0)
    args = {**ARGS, "derivative": "measurement"}
    pred = predict_loop(loop, r_mm=0.0, y0_mm=0.0, v0_mm_s=0.0, rf0_mm=0.0,
                        offset_v=2.0, offset_decay=1.0, **args)  # type: ignore[arg-type]
    t = np.arange(1, len(pred.y_mm) + 1) * ARGS["step_s"]
    np.testing.assert_allclose(pred.y_mm, K * 2.0 * (t - TAU * (1 - np.exp(-t / TAU))),
                               rtol=1e-12)
    assert pred.u_peak_v == 2.0  # the voltage the law asks for, offset included
    # decay 0: the offset acts for the first step only, then the rope coasts
    pulse = predict_loop(loop, r_mm=0.0, y0_mm=0.0, v0_mm_s=0.0, rf0_mm=0.0,
                         offset_v=2.0, offset_decay=0.0, **args)  # type: ignore[arg-type]
    assert pulse.y_mm[0] == pred.y_mm[0]
    a = np.exp(-ARGS["step_s"] / TAU)
    v1 = (1 - a) * K * 2.0  # speed after the pulse, then v1 a^n and x -> x1 + v1 tau
    assert pulse.y_mm[-1] == pytest.approx(pulse.y_mm[0] + v1 * TAU * (1 - a ** (len(t) - 1)),
                                           rel=1e-9)
    none = predict_loop(loop, r_mm=0.0, y0_mm=0.0, v0_mm_s=0.0, rf0_mm=0.0, **args)  # type: ignore[arg-type]
    assert none.y_mm == [0.0] * len(none.y_mm)


def test_bumpless_offset_after_is_the_controllers() -> None:
    # Bumpless.offset_after is LocalController.set_gains' offset for the same change
    from ftcnet.actuator.controller import LocalController
    from ftcnet.actuator.reconfig import Bumpless

    kp, kd = imc_pd_gains(K, TAU, 3.0)
    ctl = LocalController(kp=kp, kd=kd, period_s=0.01, u_max_v=12.0)
    for k in range(50):
        ctl.step(400.0 + 2.0 * k, 395.0 + 1.5 * k, 120.0, [])
    kp2, kd2 = imc_pd_gains(K, TAU, 1.7)
    b = Bumpless(ctl.offset_v, ctl.kp, ctl.kd, ctl.e, ctl.de, 0.9)
    ctl.set_gains(kp2, kd2)
    assert b.offset_after(kp2, kd2) == pytest.approx(ctl.offset_v, rel=1e-15)
    assert ctl.offset_v != 0.0


def test_a_node_named_faulty_drops_the_eps_it_chose_for_another() -> None:
    # Nodes 2 and 3 retune against node 1; the coordinator then names node 2 the
    # faulty one (a revised isolation): node 2 returns to its configured eps (its
    # retuning was for another node's fault), node 3 keeps its own until it solves again.
    cfg = NodeConfig(strategy="paper")
    rig = _slowed_node_1(cfg, noise_mm=1.0)
    _reconfigure_for_node_1(rig)
    rig.run(1.0, lambda t: 400.0)
    eps3 = rig.nodes[2].eps_s
    assert rig.nodes[1].eps_s != cfg.eps_s and eps3 != cfg.eps_s
    rig.faulty_node = 2
    rig.iteration = 0
    rig.run(0.5, lambda t: 400.0)
    assert rig.nodes[1].eps_s == cfg.eps_s
    assert rig.nodes[2].eps_s == eps3


def test_retune_from_state_skips_a_stale_faulty_node() -> None:
    # Node 1's STATUS stops arriving (stale after stale_cycles): from its frozen length
    # the healthy nodes would chase a phantom, so they do not retune.
    cfg = NodeConfig(strategy="paper", retune_from="state", rho_s=3.0)
    rig = _slowed_node_1(cfg, noise_mm=0.5)
    for node in rig.nodes[1:]:
        assert node.peers[1].was_confident
    rig.nodes[0] = _Silent(rig.nodes[0])  # node 1 sends nothing from now on
    rig.run(0.2, lambda t: 400.0)  # 20 cycles > stale_cycles = 5
    _reconfigure_for_node_1(rig)
    rig.run(0.02, lambda t: 400.0)
    for node in rig.nodes[1:]:
        assert node.counters["reconfigurations"] == 0
        assert node.counters["reconfig_skipped"] >= 1
        assert node.eps_s == cfg.eps_s


class _Silent:
    """A node that runs but whose frames are lost (its STATUS goes stale)."""

    def __init__(self, node: object) -> None:
        self.node = node

    def handle(self, frame: object, t_s: float) -> list[object]:
        self.node.handle(frame, t_s)  # type: ignore[attr-defined]
        return []

    def __getattr__(self, name: str) -> object:
        return getattr(self.node, name)
