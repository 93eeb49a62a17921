"""Filter-constant bounds: noise (14)-(15) and robust stability (11)-(13).

Closed form (docs/design.md §6.2): for the paper's PD on k/(s(tau s+1)) with the true time
constant tau', l_m(w) = |tau - tau'| w / |1 + j w tau'| and H = 1/(1 + j w eps), so
||H l_m||_inf = |tau - tau'| / (tau' + eps) (peak at w = 1/sqrt(tau' eps)); hence the
robust lower bound for tau' in [lo, hi] is eps* = max(0, tau - 2 lo).
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from ftcnet.errors import ParameterError, TuningError
from ftcnet.imc import (
    FOPDT,
    EpsInterval,
    FirstOrder,
    IntegratingLag,
    ParameterIntervals,
    admissible_eps,
    complementary_sensitivity,
    imc_design,
    noise_lower_bound,
    robust_lower_bound,
    robust_peak,
    tau_mismatch_peak,
)

NOMINAL = IntegratingLag(k=9.43, tau=4.0)


@settings(max_examples=25, deadline=None)
@given(
    tau=st.floats(0.1, 20.0), tau_true=st.floats(0.1, 20.0), eps=st.floats(0.01, 20.0)
)
def test_peak_agrees_with_tau_mismatch_closed_form(tau: float, tau_true: float,
                                                   eps: float) -> None:
    m = IntegratingLag(k=2.0, tau=tau)
    got = robust_peak(m, eps, [m.replace(tau=tau_true)])
    assert got == pytest.approx(tau_mismatch_peak(tau, tau_true, eps), rel=1e-6, abs=1e-12)


@pytest.mark.parametrize(
    ("interval", "want"),
    [((1.5, 6.0), 1.0), ((1.0, 3.0), 2.0), ((0.5, 4.0), 3.0), ((3.0, 6.0), 0.0)],
)
def test_robust_bound_for_tau_interval_is_closed_form(interval: tuple[float, float],
                                                      want: float) -> None:
    got = robust_lower_bound(NOMINAL, ParameterIntervals(tau=interval))
    assert got == pytest.approx(want, rel=1e-7, abs=1e-12)


def test_the_three_uncertainty_forms_agree() -> None:
    # tau' = 1.2 for tau = 4: eps* = 4 - 2.4 = 1.6
    tp = 1.2
    as_intervals = robust_lower_bound(NOMINAL, ParameterIntervals(tau=(tp, tp)))
    as_models = robust_lower_bound(NOMINAL, [NOMINAL.replace(tau=tp)])
    as_tfs = robust_lower_bound(NOMINAL, [NOMINAL.replace(tau=tp).to_tf()])
    as_function = robust_lower_bound(
        NOMINAL, lambda w: (4.0 - tp) * w / np.sqrt(1.0 + (tp * w) ** 2)
    )
    for got in (as_intervals, as_models, as_tfs, as_function):
        assert got == pytest.approx(1.6, rel=1e-7)


def test_dead_time_uncertainty_against_dense_numpy_grid() -> None:
    # theta' in {1, 3} for theta = 2: l_m = |exp(-j w (theta'-theta)) - 1| = 2 |sin(w/2)|;
    # eps* solves max_w 2|sin(w/2)| / sqrt(1 + eps^2 w^2) = 1, found here independently.
    w = np.linspace(1e-4, 60.0, 600_001)

    def excess(eps: float) -> float:
        return float(np.max(2.0 * np.abs(np.sin(w / 2.0)) / np.sqrt(1.0 + (eps * w) ** 2))) - 1.0

    want = brentq(excess, 0.1, 10.0, xtol=1e-12)
    got = robust_lower_bound(FOPDT(k=1.0, tau=10.0, theta=2.0),
                             ParameterIntervals(theta=(1.0, 3.0), samples=2))
    assert got == pytest.approx(want, rel=1e-6)


def test_gain_uncertainty() -> None:
    # l_m = |k'/k - 1| is flat: 0.4 < 1 -> every eps > 0; 1.5 >= 1 -> no eps (|H(0)| = 1)
    assert robust_lower_bound(NOMINAL, ParameterIntervals(k=(0.6 * 9.43, 1.4 * 9.43))) == 0.0
    with pytest.raises(TuningError, match=r"no eps satisfies the robust-stability"):
        robust_lower_bound(NOMINAL, ParameterIntervals(k=(9.43, 2.5 * 9.43)))


def test_noise_bound_is_lambda_over_n_and_matches_eq_14() -> None:
    assert noise_lower_bound(NOMINAL, 10) == pytest.approx(0.4)
    assert noise_lower_bound(NOMINAL, 20) == pytest.approx(0.2)
    # (14): |q(inf)| / |q(0)| = tau/eps for q = (tau s + 1)/(k (eps s + 1)); at eps = tau/N
    # it equals N (q from the IMC design, evaluated by python-control)
    m = FirstOrder(k=2.0, tau=3.0)
    q = imc_design(m, noise_lower_bound(m, 15.0)).q
    ratio = abs(complex(q(1j * 1e9))) / abs(float(control.dcgain(q)))
    assert ratio == pytest.approx(15.0, rel=1e-6)
    with pytest.raises(ParameterError, match=r"noise_ratio must be in \[10.0, 20.0\]"):
        noise_lower_bound(NOMINAL, 5.0)


def test_admissible_interval_reasons_and_ends() -> None:
    # the actuator's case: tau' in [1.5, 6] s, N = 10 -> robust 1.0 s beats noise 0.4 s
    iv = admissible_eps(NOMINAL, noise_ratio=10, uncertainty=ParameterIntervals(tau=(1.5, 6.0)))
    assert iv.lower == pytest.approx(1.0, rel=1e-7)
    assert iv.lower_reason.startswith("robust stability (13)")
    assert not iv.lower_inclusive
    assert iv.upper == math.inf
    # tau' in [3, 6]: robust bound inactive, the noise bound 4/10 sets the lower end
    iv = admissible_eps(NOMINAL, noise_ratio=10, uncertainty=ParameterIntervals(tau=(3.0, 6.0)),
                        eps_max=2.0)
    assert (iv.lower, iv.upper) == (pytest.approx(0.4), 2.0)
    assert iv.lower_reason.startswith("noise (15)")
    assert iv.upper_reason.startswith("eps_max")
    assert iv.contains(0.4) and iv.contains(2.0) and not iv.contains(0.39)
    assert not iv.contains(2.01)
    assert iv.clip(0.1) == pytest.approx(0.4) and iv.clip(5.0) == 2.0 and iv.clip(1.0) == 1.0
    with pytest.raises(TuningError, match="no admissible eps"):
        admissible_eps(NOMINAL, uncertainty=ParameterIntervals(tau=(1.0, 6.0)), eps_max=1.5)


def test_strict_lower_end() -> None:
    iv = EpsInterval(1.0, math.inf, "robust", "none", lower_inclusive=False)
    assert not iv.contains(1.0)
    assert iv.clip(0.5) > 1.0 and iv.contains(iv.clip(0.5))
    assert iv.as_dict()["upper_s"] is None


def test_bad_uncertainty_input() -> None:
    with pytest.raises(ParameterError, match=r"theta is not a parameter of model integrating"):
        admissible_eps(NOMINAL, uncertainty=ParameterIntervals(theta=(0.0, 1.0)))
    with pytest.raises(ParameterError, match=r"interval tau must have low <= high"):
        ParameterIntervals(tau=(6.0, 2.0))
    with pytest.raises(ParameterError, match=r"tau must be > 0 s, got -1.0"):
        admissible_eps(NOMINAL, uncertainty=ParameterIntervals(tau=(-1.0, 2.0)))
    with pytest.raises(ParameterError, match=r"l_m\(omega\) must be finite and >= 0"):
        admissible_eps(NOMINAL, uncertainty=lambda w: -np.ones_like(w))
    with pytest.raises(ParameterError, match=r"uncertainty must be a bound function"):
        admissible_eps(NOMINAL, uncertainty=3.0)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        admissible_eps(NOMINAL, noise=10)  # type: ignore[call-arg]


def test_h_is_g_plus_f_with_magnitude_of_f() -> None:
    # (13) uses |H| = |G+ f| = (1 + eps^2 w^2)^(-r/2): G+ (Padé of the delay) is all-pass
    w = np.logspace(-3, 3, 50)
    for r in (1, 2):
        h = complementary_sensitivity(FOPDT(k=1.0, tau=10.0, theta=2.0), 0.7, filter_order=r,
                                      pade_order=3)
        mag = np.abs(np.array([complex(h(1j * x)) for x in w]))
        np.testing.assert_allclose(mag, (1.0 + (0.7 * w) ** 2) ** (-r / 2.0), rtol=1e-10)
