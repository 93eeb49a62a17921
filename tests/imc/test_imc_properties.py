"""Property tests (hypothesis) of the paper's claims, checked through python-control.

docs/design.md §6.1: with a perfect model k/(s(tau s + 1)) the PD (10) gives exactly the
closed loop 1/(eps s + 1), whose unit-step IAE is int_0^inf exp(-t/eps) dt = eps.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftcnet.imc import FOPDT, IntegratingLag, closed_loop, imc_design, paper_pd, step_metrics

K = st.one_of(st.floats(0.05, 50.0), st.floats(-50.0, -0.05))
TAU = st.floats(0.05, 50.0)
EPS = st.floats(0.02, 20.0)


@settings(max_examples=30, deadline=None)
@given(k=K, tau=TAU, eps=EPS)
def test_paper_pd_on_perfect_model_is_first_order(k: float, tau: float, eps: float) -> None:
    m = IntegratingLag(k=k, tau=tau)
    g = paper_pd(m, eps)
    # the loop built by python-control from the model and the PD, no cancellation by us
    t = control.feedback(m.to_tf() * g.to_tf(), 1)
    w = np.logspace(-2, 2, 30) / eps
    got = np.array([complex(t(1j * x)) for x in w])
    np.testing.assert_allclose(got, 1.0 / (1.0 + 1j * w * eps), rtol=1e-9)
    # and as polynomials: T = c (tau s + 1) / (c (tau s + 1)(eps s + 1)), the lag cancelled
    # exactly (minreal is not used: it misses the cancellation when tau == eps)
    num = np.trim_zeros(np.asarray(t.num[0][0], dtype=float), "f")
    den = np.trim_zeros(np.asarray(t.den[0][0], dtype=float), "f")
    np.testing.assert_allclose(num / num[-1], [tau, 1.0], rtol=1e-9)
    np.testing.assert_allclose(den / den[-1], np.polymul([tau, 1.0], [eps, 1.0]), rtol=1e-9)
    assert num[-1] == pytest.approx(den[-1], rel=1e-12)


@settings(max_examples=20, deadline=None)
@given(k=K, tau=TAU, eps=EPS)
def test_iae_of_unit_step_equals_eps(k: float, tau: float, eps: float) -> None:
    m = IntegratingLag(k=k, tau=tau)
    fig = step_metrics(closed_loop(m, paper_pd(m, eps)))
    assert fig.iae == pytest.approx(eps, rel=1e-5)
    assert fig.overshoot_pct == 0.0


@settings(max_examples=15, deadline=None)
@given(k=K, tau=TAU, theta=st.floats(0.05, 10.0), eps=EPS, order=st.integers(1, 3))
def test_eq_5b_classical_loop_equals_g_plus_f(k: float, tau: float, theta: float, eps: float,
                                              order: int) -> None:
    d = imc_design(FOPDT(k=k, tau=tau, theta=theta), eps, pade_order=order)
    t = control.feedback(d.factorization.plant * d.gc, 1)
    want = d.factorization.g_plus * d.filter
    w = np.logspace(-2, 2, 20) / max(eps, theta)
    np.testing.assert_allclose([complex(t(1j * x)) for x in w],
                               [complex(want(1j * x)) for x in w], rtol=1e-6, atol=1e-9)
