"""The IMC design procedure on transfer functions: factorise, filter, invert (eqs. 2-5b).

:func:`factorize` splits ``G = G+ G-`` (:class:`Factorization`): ``G+`` the
non-invertible part (dead time through its Padé or Taylor approximation, right-half-plane
zeros), ``G+(0) = 1``, all-pass or the plain polynomial ``prod (1 - s/z)``.
:func:`imc_design` (:class:`IMCDesign`) builds the IMC controller ``q = G-^-1 f`` (3)
with the filter ``f = 1 / (eps s + 1)^r`` (4) (``filter_type=2``: ``(beta s + 1) / (eps
s + 1)^r`` for integrating plants) and the classical controller ``Gc = q / (1 - G q)``
(5b) (:func:`classical_controller`); :func:`model_tf` is a process model's transfer
function. :func:`pid_from_tf` reads PID gains (with an optional series filter) off such
a controller, which is how the closed-form rules of :mod:`ftcnet.imc.rules` are
checked. The choices behind each step: docs/design.md §6.7.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from ftcnet.checks import require_nonnegative, require_positive
from ftcnet.errors import ParameterError, TuningError
from ftcnet.imc.gains import PIDGains
from ftcnet.imc.models import ProcessModel

if TYPE_CHECKING:
    import control

__all__ = [
    "Factorization",
    "IMCDesign",
    "classical_controller",
    "factorize",
    "imc_design",
    "model_tf",
    "pid_from_tf",
]

Poly = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Factorization:
    """``G = G+ G-`` with ``G+(0) = 1``.

    Attributes
    ----------
    plant : control.TransferFunction
        The rational plant that was factorised.
    g_plus : control.TransferFunction
        The non-invertible factor (unit static gain).
    g_minus : control.TransferFunction
        The invertible factor (stable zeros only, may keep common factors).
    """

    plant: control.TransferFunction
    g_plus: control.TransferFunction
    g_minus: control.TransferFunction


@dataclass(frozen=True)
class IMCDesign:
    """An IMC design: the factorisation, the filter, ``q`` and the classical ``Gc``.

    Attributes
    ----------
    factorization : Factorization
        ``G = G+ G-``.
    eps : float
        Filter constant in s.
    filter_order : int
        ``r`` in ``f = (beta s + 1) / (eps s + 1)^r``.
    beta : float
        Lead of a type-2 filter in s (0 for the type-1 filter (4)).
    filter : control.TransferFunction
        ``f``.
    q : control.TransferFunction
        The IMC controller ``G-^-1 f`` (3); improper when ``filter_order`` is below the
        relative degree of ``G-``.
    gc : control.TransferFunction
        The equivalent classical controller ``q / (1 - G q)`` (5b), reduced.
    """

    factorization: Factorization
    eps: float
    filter_order: int
    beta: float
    filter: control.TransferFunction
    q: control.TransferFunction
    gc: control.TransferFunction


def _coeffs(p: npt.ArrayLike) -> Poly:
    c = np.atleast_1d(np.asarray(p, dtype=float))
    nz = np.flatnonzero(c)
    return c[nz[0]:] if nz.size else np.zeros(1)


def _num_den(g: control.TransferFunction) -> tuple[Poly, Poly]:
    import control
    if not isinstance(g, control.TransferFunction):
        raise ParameterError(f"plant must be a control.TransferFunction, got {type(g).__name__}")
    if g.ninputs != 1 or g.noutputs != 1 or not g.isctime():
        raise ParameterError("plant must be a SISO continuous-time transfer function")
    return _coeffs(g.num[0][0]), _coeffs(g.den[0][0])


def model_tf(
    model: ProcessModel | control.TransferFunction, *, delay: str = "pade", pade_order: int = 1
) -> control.TransferFunction:
    """The rational plant used by the design.

    Parameters
    ----------
    model : ProcessModel | control.TransferFunction
        A process model, or a transfer function (returned unchanged).
    delay : str
        How the dead time is approximated: ``"pade"`` (of ``pade_order``) or
        ``"taylor"`` (``exp(-theta s) ~ 1 - theta s``, as in [SEB] Table 12.1).
    pade_order : int
        Order of the Padé approximation, 1 to 10.
    """
    import control
    if isinstance(model, control.TransferFunction):
        _num_den(model)
        return model
    if not isinstance(model, ProcessModel):
        raise ParameterError(
            f"plant must be a process model or control.TransferFunction, got "
            f"{type(model).__name__}"
        )
    if delay == "pade":
        return model.to_tf(pade_order=pade_order)
    if delay == "taylor":
        theta = model.dead_time
        g = model.rational_tf()
        return g * control.tf([-theta, 1.0], [1.0]) if theta > 0.0 else g
    raise ParameterError(f"delay must be 'pade' or 'taylor', got {delay!r}")


def factorize(
    plant: ProcessModel | control.TransferFunction,
    *,
    allpass: bool = True,
    delay: str = "pade",
    pade_order: int = 1,
) -> Factorization:
    """Factorise ``G = G+ G-`` (the paper's step 1, eq. 2).

    Parameters
    ----------
    plant : ProcessModel | control.TransferFunction
        A process model (its dead time approximated as ``delay`` says) or a rational
        transfer function.
    allpass : bool
        ``True``: ``G+`` all-pass; ``False``: ``G+ = prod (1 - s/z)``.
    delay : str
        See :func:`model_tf`.
    pade_order : int
        See :func:`model_tf`.

    Raises
    ------
    TuningError
        A pole in the open right half-plane (IMC needs a stable plant; integrators are
        accepted) or a zero on the imaginary axis (it cannot be inverted nor put in an
        all-pass factor).
    """
    import control
    g = model_tf(plant, delay=delay, pade_order=pade_order)
    num, den = _num_den(g)
    if not np.any(num):
        raise TuningError("the plant has zero gain at every frequency: nothing to invert")
    poles = np.roots(den)
    scale = max(1.0, float(np.max(np.abs(poles)))) if poles.size else 1.0
    if np.any(poles.real > 1e-9 * scale):
        raise TuningError(
            f"the plant has a pole in the right half-plane ({poles[poles.real > 0][0]:.4g}); "
            "IMC needs a stable plant"
        )
    zeros = np.roots(num)
    zscale = max(1.0, float(np.max(np.abs(zeros)))) if zeros.size else 1.0
    on_axis = np.abs(zeros.real) <= 1e-12 * zscale
    if np.any(on_axis):
        raise TuningError(
            f"the plant has a zero on the imaginary axis ({zeros[on_axis][0]:.4g}); "
            "it can neither be inverted nor factored out"
        )
    rhp = zeros[zeros.real > 0.0]
    lhp = zeros[zeros.real < 0.0]
    num_plus = np.real(np.poly(rhp)) if rhp.size else np.ones(1)
    if allpass and rhp.size:
        den_plus = np.real(np.poly(-np.conj(rhp)))
        c = den_plus[-1] / num_plus[-1]
    else:
        den_plus = np.ones(1)
        c = 1.0 / num_plus[-1]
    gain = num[0]
    num_minus = (gain / c) * np.polymul(np.real(np.poly(lhp)) if lhp.size else [1.0], den_plus)
    g_plus = control.tf((c * num_plus).tolist(), den_plus.tolist())
    g_minus = control.tf(_coeffs(num_minus).tolist(), den.tolist())
    return Factorization(plant=g, g_plus=g_plus, g_minus=g_minus)


def _strip_trailing_zeros(p: Poly, count: int) -> Poly:
    return p[: p.size - count] if count else p


def _trailing_zero_count(p: Poly, rtol: float = 0.0) -> int:
    scale = float(np.max(np.abs(p))) if p.size else 0.0
    n = 0
    for value in p[::-1]:
        if abs(value) <= rtol * scale and n < p.size - 1:
            n += 1
        else:
            break
    return n


def imc_design(
    plant: ProcessModel | control.TransferFunction,
    eps: float,
    *,
    filter_order: int | None = None,
    filter_type: int = 1,
    allpass: bool = True,
    delay: str = "pade",
    pade_order: int = 1,
) -> IMCDesign:
    """The IMC design of the paper's section 2.1-2.2 for ``plant`` and ``eps`` (s).

    Parameters
    ----------
    plant : ProcessModel | control.TransferFunction
        Process model or rational transfer function.
    eps : float
        Filter constant in s, > 0.
    filter_order : int | None
        ``r``; by default the smallest that makes ``q`` proper (the relative degree of
        ``G-``, plus one for ``filter_type=2``).  ``1`` with an integrating lag gives
        the paper's PD (10).
    filter_type : int
        1: ``f = 1/(eps s + 1)^r`` (4); 2: ``f = (beta s + 1)/(eps s + 1)^r`` for
        integrating plants (needs ``r >= 2``).
    allpass : bool
        See :func:`factorize`.
    delay : str
        See :func:`factorize`.
    pade_order : int
        See :func:`factorize`.

    Returns
    -------
    IMCDesign
    """
    import control
    e = require_positive("eps", eps, "s")
    if filter_type not in (1, 2):
        raise ParameterError(f"filter_type must be 1 or 2, got {filter_type!r}")
    fac = factorize(plant, allpass=allpass, delay=delay, pade_order=pade_order)
    ng, dg = _num_den(fac.g_minus)
    reldeg = dg.size - ng.size
    if filter_order is None:
        r = max(1, reldeg) + (filter_type - 1)
        r = max(r, filter_type)
    else:
        if isinstance(filter_order, bool) or not isinstance(filter_order, int) or not (
            filter_type <= filter_order <= 8
        ):
            raise ParameterError(
                f"filter_order must be an integer in [{filter_type}, 8] for filter_type "
                f"{filter_type}, got {filter_order!r}"
            )
        r = filter_order
    np_, dp = _num_den(fac.g_plus)
    # normalise G+ = Np/Dp so that Np(0) = Dp(0) = 1 exactly
    np_, dp = np_ / dp[-1], dp / dp[-1]
    np_[-1] = 1.0
    df = np.array([1.0])
    for _ in range(r):
        df = np.polymul(df, [e, 1.0])
    if filter_type == 1:
        nf = np.array([1.0])
        beta = 0.0
    else:
        # d/ds (G+ f) at 0 = Np'(0) - Dp'(0) + beta - r eps = 0
        dnp = np_[-2] if np_.size > 1 else 0.0
        ddp = dp[-2] if dp.size > 1 else 0.0
        beta = r * e - (dnp - ddp)
        require_nonnegative("beta (type-2 filter lead)", beta, "s")
        nf = np.array([beta, 1.0])
    d = np.polysub(np.polymul(dp, df), np.polymul(np_, nf))
    d[-1] = 0.0
    if filter_type == 2:
        d[-2] = 0.0
    n = np.asarray(np.polymul(np.polymul(nf, dg), dp), dtype=float)
    dd = np.asarray(np.polymul(ng, _coeffs(d)), dtype=float)
    common = min(_trailing_zero_count(n), _trailing_zero_count(dd))
    n, dd = _strip_trailing_zeros(n, common), _strip_trailing_zeros(dd, common)
    gc = control.minreal(control.tf(n.tolist(), _coeffs(dd).tolist()), verbose=False)
    f = control.tf(nf.tolist(), df.tolist())
    q = control.tf(np.polymul(nf, dg).tolist(), np.polymul(ng, df).tolist())
    return IMCDesign(
        factorization=fac, eps=e, filter_order=r, beta=beta, filter=f, q=q, gc=gc
    )


def classical_controller(
    plant: ProcessModel | control.TransferFunction, eps: float, **options: Any
) -> control.TransferFunction:
    """``Gc = q / (1 - G q)`` (5b) of :func:`imc_design` (same keyword options).

    Parameters
    ----------
    plant : ProcessModel | control.TransferFunction
        Process model or rational transfer function.
    eps : float
        Filter constant, s, > 0.
    **options : Any
        The keyword options of :func:`imc_design`.

    Returns
    -------
    control.TransferFunction
        ``Gc``.
    """
    return imc_design(plant, eps, **options).gc


def pid_from_tf(gc: control.TransferFunction, *, rule: str = "", rtol: float = 1e-9
                ) -> PIDGains:
    """Read PID gains off a controller ``(n2 s^2 + n1 s + n0) / (s (tau_f s + 1))``.

    Also accepted: without integrator (``(n1 s + n0) / (tau_f s + 1)``) and without
    filter.  Returns the parallel form with ``tau_f`` for the series filter.

    Parameters
    ----------
    gc : control.TransferFunction
        The controller.
    rule : str, optional
        The rule's name, carried into the result (default ``""``).
    rtol : float, optional
        The relative tolerance under which a denominator coefficient counts as 0 (the
        integrator); default 1e-9.

    Returns
    -------
    PIDGains
        The gains, parallel form.

    Raises
    ------
    TuningError
        When the controller does not have a PID structure.
    """
    import control
    num, den = _num_den(control.minreal(gc, verbose=False))
    integ = _trailing_zero_count(den, rtol)
    if integ > 1:
        raise TuningError("the controller has a double integrator: not a PID")
    core = _strip_trailing_zeros(den, integ)
    if core.size > 2:
        raise TuningError(f"the controller's denominator has degree {den.size - 1}: not a PID")
    a0 = core[-1]
    tau_f = core[0] / a0 if core.size == 2 else 0.0
    n = num / a0
    if n.size > 2 + integ:
        raise TuningError(f"the controller's numerator has degree {num.size - 1}: not a PID")
    n = np.concatenate([np.zeros(2 + integ - n.size), n])
    if integ:
        kd, kp, ki = (float(v) for v in n)
    else:
        kd, kp = (float(v) for v in n)
        ki = 0.0
    if tau_f < 0.0:
        raise TuningError(f"the controller's filter is unstable (tau_f = {tau_f:.4g} s)")
    return PIDGains(kp=kp, ki=ki, kd=kd, form="parallel", rule=rule, tau_f=tau_f)

