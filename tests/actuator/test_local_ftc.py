"""Regression tests of the node-side fault tolerance over the LoE class (issue 14).

Short runs of the shipped ``paper_normal`` scenario (its 30 s ramp period: up 0-10 s,
hold 900 mm, down 15-25 s, hold 300 mm) under the local strategy with a fault swapped
in. The bounds are the issue's targets (LoE detection median <= 1.0 s, the end of a
fault reported ~3 s after it clears, a re-onset diagnosed as fast as the first onset,
retuning rate-limited, no false diagnosis) or closed forms (python-control for the
two-degree-of-freedom law, the friction-free DC motor's tau proportional to R).
"""

from __future__ import annotations

import itertools

import control
import numpy as np
import pytest

from ftcnet.actuator import LocalAccommodation, NodeConfig, two_dof_gains
from ftcnet.actuator.node import LOE_CODES
from ftcnet.fieldbus.enums import FaultClass
from ftcnet.sim import load_scenario
from ftcnet.sim.engine import Engine
from ftcnet.sim.result import Result

K_N, TAU_N = 9.43, 4.0

_LOCAL = (
    'coordinator.strategy="local"', 'coordinator.repeat="resync"', "coordinator.w1=1.0",
    "coordinator.evaluation_period_s=5.0", "coordinator.rho_s=5.0",
)


def _run(faults: str, duration_s: float, *extra: str, seed: int = 5) -> tuple[Engine, Result]:
    eng = Engine(load_scenario("paper_normal", (
        f"duration_s={duration_s}", "windows=[]", f"seed={seed}", f"faults={faults}",
        *_LOCAL, *extra,
    )))
    return eng, eng.run()


def _diagnoses(res: Result, node: int) -> list[tuple[float, int, int]]:
    return [(e.t_s, int(e.fault_class or 0), int(e.data["fault_code"]))
            for e in res.events if e.kind == "diagnosis" and e.node == node]


@pytest.mark.parametrize(("k", "tau"), [(K_N, 8.0), (0.6 * K_N, 4.0), (K_N, 2.0),
                                        (K_N, 12.0), (0.8 * K_N, 6.0)])
def test_two_dof_gains_give_the_nominal_reference_response(k: float, tau: float) -> None:
    # u = kp (rf - y) + kd_ref drf/dt - kd v on k/(s(tau s + 1)): the reference response
    # is 1/(eps s + 1) whatever the plant, and the closed loop's poles are -1/tau_d and
    # -1/eps, tau_d = min(tau, max(tau_n/2, tau k_n/(3 k))) (python-control, not the
    # closed form of the docstring)
    eps = 3.0
    kp, kd, kd_ref = two_dof_gains(k, tau, eps, nominal_k=K_N, nominal_tau_s=TAU_N)
    s = control.tf("s")
    plant = k / (s * (tau * s + 1))
    ref = plant * (kp + kd_ref * s) / (1 + plant * (kp + kd * s))
    w = np.logspace(-3, 2, 30)
    got = ref(1j * w)
    want = 1.0 / (eps * 1j * w + 1.0)
    assert np.allclose(got, want, rtol=1e-9, atol=1e-12)
    td = min(tau, max(0.5 * TAU_N, tau * K_N / (3.0 * k)))
    poles = np.sort(np.real(control.poles(control.feedback(plant * (kp + kd * s), 1))))
    assert poles == pytest.approx(np.sort([-1.0 / td, -1.0 / eps]), rel=1e-6)
    # kp carries the sensor's noise: at most 3x the nominal 1/(k_n eps)
    assert kp <= 3.0 / (K_N * eps) * (1 + 1e-12)


def test_two_dof_gains_are_eq_10_where_the_plant_pole_is_fast() -> None:
    # a plant no slower than tau_n/2: the gains of eq. (10), the plant pole cancelled
    kp, kd, kd_ref = two_dof_gains(K_N, 1.5, 3.0, nominal_k=K_N, nominal_tau_s=TAU_N)
    assert (kp, kd, kd_ref) == pytest.approx((1 / (K_N * 3.0), 1.5 / (K_N * 3.0),
                                              1.5 / (K_N * 3.0)), rel=1e-12)


def test_a_resistance_fault_at_rest_is_detected_within_one_second() -> None:
    # 0.75x of the 15.5 ohm circuit on actuator 1 at 26.5 s, the rope at rest on its
    # 300 mm hold (the speed does not change: only the holding current shows it). The
    # residual u - R0 i - Ke0 w moves by dR i; the CUSUM sees it, and the node reports
    # a loss of effectiveness within the median target (1.0 s).
    eng, res = _run('[{kind="resistance", actuator=1, onset_s=26.5, resistance_ohm=11.625}]',
                    33.0)
    d = _diagnoses(res, 1)
    assert d and d[0][1] == FaultClass.LOSS_OF_EFFECTIVENESS
    assert 26.5 < d[0][0] <= 27.5
    node = eng.nodes[0]
    assert node.measurement.residual.alarms == 1
    # the estimate, restarted from the healthy reference, finds the new circuit once
    # the next ramp (30 s) drives the winch (below 1 V it is not updated)
    assert node.resistance.r_ohm == pytest.approx(11.625, rel=0.05)
    assert node.measurement.fault_kind(True) == "resistance"
    for other in eng.nodes[1:]:
        assert other.measurement.residual.alarms == 0
        assert not _diagnoses(res, other.node_id)


def test_a_gain_fault_at_steady_speed_is_detected_within_one_second() -> None:
    # gamma = 0.7 on actuator 3 at 34 s, mid-way up the 60 mm/s ramp: the residual is
    # (1 - gamma) u ~ 2 V at once (the speed change the identification needs comes
    # later); a loss of effectiveness within 1.0 s
    _, res = _run('[{kind="loss_of_effectiveness", actuator=3, onset_s=34.0, gamma=0.7}]',
                    36.0)
    d = _diagnoses(res, 3)
    assert d and d[0][1] == FaultClass.LOSS_OF_EFFECTIVENESS
    assert 34.0 < d[0][0] <= 35.0
    assert not _diagnoses(res, 1) and not _diagnoses(res, 2)


def test_no_false_diagnosis_on_saturating_steps_at_delta_10() -> None:
    # fault-free, the envelope's step reference (150 mm steps: every loop saturates, the
    # current peaks at ~0.8 A) at delta 10: the residual's variance covers what the
    # estimate does not know yet (phi' P phi) and the model leaves out (the floor):
    # no alarm, no diagnosis
    eng, res = _run("[]", 45.0, "coordinator.delta_mm=10.0",
                    'reference={kind="steps", points=[[0.0, 300.0], [10.0, 450.0], '
                    '[30.0, 600.0], [40.0, 450.0]]}', seed=20003)
    assert not [e for e in res.events if e.kind == "diagnosis"]
    assert all(n.measurement.residual.alarms == 0 for n in eng.nodes)


def test_intermittent_fault_end_and_re_onset() -> None:
    # 2x the circuit resistance on actuator 2 from 30 to 45 s, again from 55 s. The end
    # is reported within the issue's ~3 s, the node is back on its nominal gains by then,
    # and the re-onset is diagnosed as fast as the first onset (+0.3 s, one window)
    _, res = _run('[{kind="resistance", actuator=2, onset_s=30.0, end_s=45.0, '
                    'resistance_ohm=31.0}, {kind="resistance", actuator=2, onset_s=55.0, '
                    'resistance_ohm=31.0}]', 57.0)
    d = _diagnoses(res, 2)
    first = [t for t, c, _ in d if c == FaultClass.LOSS_OF_EFFECTIVENESS and t < 45.0]
    end = [t for t, c, _ in d if c == FaultClass.HEALTHY]
    again = [t for t, c, _ in d if c == FaultClass.LOSS_OF_EFFECTIVENESS and t >= 45.0]
    assert first and end and again
    assert 45.0 < end[0] <= 48.0
    assert again[0] >= 55.0  # nothing false in between
    assert again[0] - 55.0 <= first[0] - 30.0 + 0.3
    assert first[0] - 30.0 <= 1.0
    assert not _diagnoses(res, 1) and not _diagnoses(res, 3)


def test_local_retuning_of_a_slower_plant_is_two_dof_and_rate_limited(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # 2x the circuit resistance on actuator 2 at 30 s (the worst probe of the issue's
    # last measurement was this fault: +235 % with eq. (10)'s gains, retuned 6 times in
    # 8 s). The model is the winch's own healthy one with tau doubled (tau proportional
    # to R), the gains are two_dof_gains of it, and two retunings are >= 1 s apart
    # (NodeConfig.retune_interval_s)
    calls: dict[int, int] = {}
    retuned: dict[int, list[float]] = {}
    orig = LocalAccommodation.decide

    def decide(self: LocalAccommodation, *a: object) -> tuple[float, float, float] | None:
        # called once per cycle: the call count is the time in periods
        n = calls[id(self)] = calls.get(id(self), 0) + 1
        g = orig(self, *a)  # type: ignore[arg-type]
        if g is not None:
            retuned.setdefault(id(self), []).append(n * 0.01)
        return g

    monkeypatch.setattr(LocalAccommodation, "decide", decide)
    eng, res = _run('[{kind="resistance", actuator=2, onset_s=30.0, resistance_ohm=31.0}]',
                    40.0)
    node = eng.nodes[1]
    cfg: NodeConfig = node.config
    times = retuned.get(id(node.accommodation), [])
    assert times and all(b - a >= cfg.retune_interval_s - 0.011
                         for a, b in itertools.pairwise(times))
    assert len(times) <= 4
    model = node.accommodation.model
    assert model is not None
    assert model[1] == pytest.approx(2.0 * TAU_N, rel=0.08)
    assert node.local_gains == pytest.approx(
        two_dof_gains(model[0], model[1], node.eps_s, nominal_k=cfg.model_k_mm_s_v,
                      nominal_tau_s=cfg.model_tau_s), rel=1e-12)
    assert any(code & 0xFFF0 == LOE_CODES["resistance"] for _, _, code in _diagnoses(res, 2))
