"""Closed-form IMC-PID and SIMC tuning rules, each with its source.

Every rule takes a process model and the filter constant ``eps`` in s (``lambda`` in
Rivera et al., ``tau_c`` in Skogestad) and returns :class:`~ftcnet.imc.gains.PIDGains`
in the form the source publishes; :func:`tune` picks one by name. Sources: [KLV] the
paper, eqs. (8)-(10) (:func:`paper_pd`); [RMS86] D. E. Rivera, M. Morari, S. Skogestad,
"Internal model control. 4. PID controller design", Ind. Eng. Chem. Process Des. Dev.
25 (1986) 252-265, Table 1; [SEB] D. E. Seborg, T. F. Edgar, D. A. Mellichamp, F. J.
Doyle, *Process Dynamics and Control*, 3rd ed., Wiley 2011, Table 12.1 (IMC-based PID
settings, the delay rows); [SIMC] S. Skogestad, "Simple analytic rules for model
reduction and PID controller tuning", J. Process Control 13 (2003) 291-309
(:func:`simc`). Each IMC rule is the exact classical equivalent (5b) of an IMC design
with the filter ``1 / (eps s + 1)`` and the factorisation named in its docstring;
:mod:`ftcnet.imc.factorization` reproduces each (the tests check that they agree).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from ftcnet.checks import require_positive
from ftcnet.errors import ConfigurationError, ParameterError
from ftcnet.imc.gains import PIDGains
from ftcnet.imc.models import (
    FOPDT,
    SOPDT,
    FirstOrder,
    IntegratingLag,
    IntegratorDelay,
    ProcessModel,
)

__all__ = [
    "RULES",
    "imc_first_order",
    "imc_fopdt",
    "imc_integrating_lag_pid",
    "imc_integrator_delay",
    "imc_sopdt",
    "paper_pd",
    "simc",
    "tune",
]


def _eps(eps: object, what: str = "eps") -> float:
    return require_positive(what, eps, "s", "the IMC filter constant")


def _require(model: object, cls: type, rule: str) -> None:
    if not isinstance(model, cls):
        raise ParameterError(
            f"rule {rule} needs a model of type {cls.__name__}, got {type(model).__name__}"
        )


def paper_pd(model: IntegratingLag, eps: float) -> PIDGains:
    """The paper's IMC-PD (10) for ``k / (s (tau s + 1))``.

    ``kp = 1 / (k eps)``, ``kd = tau / (k eps)``.

    With a perfect model the closed loop is exactly ``1 / (eps s + 1)``.  It is also
    the integrating-lag "PD" row of [RMS86] Table 1 (``G+ = 1``, ``f = 1/(eps s + 1)``).

    Parameters
    ----------
    model : IntegratingLag
        The integrating-lag model (8).
    eps : float
        IMC filter constant in s, > 0: the closed-loop time constant.

    Returns
    -------
    PIDGains
        Parallel form, ``ki = 0``.
    """
    _require(model, IntegratingLag, "paper-pd (10)")
    e = _eps(eps)
    kp = 1.0 / (model.k * e)
    return PIDGains(kp=kp, ki=0.0, kd=model.tau * kp, form="parallel", rule="paper-pd (10)")


def imc_integrating_lag_pid(model: IntegratingLag, eps: float) -> PIDGains:
    """IMC-PID for ``k / (s (tau s + 1))`` with the type-2 filter ([RMS86] Table 1).

    ``f = (2 eps s + 1) / (eps s + 1)^2`` removes the offset to ramps and step loads at
    the plant input (the PD (10) leaves one):
    ``Kc = (2 eps + tau) / (k eps^2)``, ``tau_i = 2 eps + tau``,
    ``tau_d = 2 eps tau / (2 eps + tau)`` (ideal form).

    Parameters
    ----------
    model : IntegratingLag
        The model.
    eps : float
        The IMC filter constant, s, > 0.

    Returns
    -------
    PIDGains
        Ideal form.

    Raises
    ------
    ParameterError
        Another model type, or ``eps`` not > 0.
    """
    _require(model, IntegratingLag, "imc integrating-lag PID")
    e = _eps(eps)
    tau = model.tau
    kc = (2.0 * e + tau) / (model.k * e * e)
    return PIDGains.from_ideal(
        kc, 2.0 * e + tau, 2.0 * e * tau / (2.0 * e + tau),
        rule="imc-rms86 integrating-lag PID (type-2 filter)",
    )


def imc_first_order(model: FirstOrder, eps: float) -> PIDGains:
    """IMC-PI for ``k / (tau s + 1)`` ([RMS86] Table 1, first-order row).

    ``Kc = tau / (k eps)``, ``tau_i = tau`` (ideal form); closed loop ``1/(eps s + 1)``.

    Parameters
    ----------
    model : FirstOrder
        The model.
    eps : float
        The IMC filter constant, s, > 0.

    Returns
    -------
    PIDGains
        Ideal form.

    Raises
    ------
    ParameterError
        Another model type, or ``eps`` not > 0.
    """
    _require(model, FirstOrder, "imc first-order")
    e = _eps(eps)
    return PIDGains.from_ideal(
        model.tau / (model.k * e), model.tau, 0.0, rule="imc-rms86 first-order PI"
    )


def imc_fopdt(model: FOPDT, eps: float, *, variant: str = "pid") -> PIDGains:
    """IMC-PID for ``k exp(-theta s) / (tau s + 1)`` with a first-order Padé delay.

    Two rows of [RMS86] Table 1 (also [SEB] Table 12.1):

    ``variant="pid"`` (``G+ = 1 - theta s / 2``, improper ``q``):
        ``Kc = (tau + theta/2) / (k (eps + theta/2))``, ``tau_i = tau + theta/2``,
        ``tau_d = tau theta / (2 tau + theta)``.
    ``variant="pid-filter"`` (all-pass ``G+ = (1 - theta s/2) / (1 + theta s/2)``):
        ``Kc = (2 tau + theta) / (2 k (eps + theta))``, same ``tau_i``, ``tau_d``, and a
        filter ``tau_f = eps theta / (2 (eps + theta))``.

    Parameters
    ----------
    model : FOPDT
        The FOPDT model.
    eps : float
        IMC filter constant in s, > 0.  [RMS86] recommend ``eps > 0.8 theta`` (``pid``)
        and ``eps > 0.25 theta`` (``pid-filter``) for robustness.
    variant : str
        ``"pid"`` or ``"pid-filter"``.

    Returns
    -------
    PIDGains
        Ideal form.
    """
    _require(model, FOPDT, "imc fopdt")
    e = _eps(eps)
    k, tau, theta = model.k, model.tau, model.theta
    tau_i = tau + theta / 2.0
    tau_d = tau * theta / (2.0 * tau + theta)
    if variant == "pid":
        kc = tau_i / (k * (e + theta / 2.0))
        return PIDGains.from_ideal(kc, tau_i, tau_d, rule="imc-rms86 fopdt pade PID")
    if variant == "pid-filter":
        kc = (2.0 * tau + theta) / (2.0 * k * (e + theta))
        tau_f = e * theta / (2.0 * (e + theta))
        return PIDGains.from_ideal(
            kc, tau_i, tau_d, rule="imc-rms86 fopdt pade PID with filter", tau_f=tau_f
        )
    raise ParameterError(f"variant must be 'pid' or 'pid-filter', got {variant!r}")


def imc_sopdt(model: SOPDT, eps: float) -> PIDGains:
    """IMC-PID for ``k exp(-theta s) / ((tau1 s + 1)(tau2 s + 1))``.

    ``Kc = (tau1 + tau2) / (k (eps + theta))``, ``tau_i = tau1 + tau2``,
    ``tau_d = tau1 tau2 / (tau1 + tau2)`` (ideal form): the second-order row of [RMS86]
    Table 1 (``theta = 0``) with the delay as ``G+ = 1 - theta s`` as in [SEB]
    Table 12.1.

    Parameters
    ----------
    model : SOPDT
        The model.
    eps : float
        The IMC filter constant, s, > 0.

    Returns
    -------
    PIDGains
        Ideal form.

    Raises
    ------
    ParameterError
        Another model type, or ``eps`` not > 0.
    """
    _require(model, SOPDT, "imc sopdt")
    e = _eps(eps)
    t1, t2 = model.tau1, model.tau2
    kc = (t1 + t2) / (model.k * (e + model.theta))
    return PIDGains.from_ideal(kc, t1 + t2, t1 * t2 / (t1 + t2), rule="imc-rms86 sopdt PID")


def imc_integrator_delay(model: IntegratorDelay, eps: float) -> PIDGains:
    """IMC-PI for ``k exp(-theta s) / s`` ([SEB] Table 12.1; [RMS86] Table 1 at theta=0).

    Delay as ``G+ = 1 - theta s``, filter ``((2 eps + theta) s + 1) / (eps s + 1)^2``
    (the type-2 filter that removes the offset to ramps and step loads):
    ``Kc = (2 eps + theta) / (k (eps + theta)^2)``, ``tau_i = 2 eps + theta``.

    Parameters
    ----------
    model : IntegratorDelay
        The model.
    eps : float
        The IMC filter constant, s, > 0.

    Returns
    -------
    PIDGains
        Ideal form.

    Raises
    ------
    ParameterError
        Another model type, or ``eps`` not > 0.
    """
    _require(model, IntegratorDelay, "imc integrator-delay")
    e = _eps(eps)
    theta = model.theta
    kc = (2.0 * e + theta) / (model.k * (e + theta) ** 2)
    return PIDGains.from_ideal(kc, 2.0 * e + theta, 0.0, rule="imc-seborg integrator-delay PI")


def simc(model: ProcessModel, eps: float) -> PIDGains:
    """Skogestad's SIMC rules [SIMC], with ``tau_c = eps``.

    With ``tau1`` the dominant and ``tau2`` the second lag:

    - first order / FOPDT: ``Kc = tau1 / (k (tau_c + theta))``,
      ``tau_i = min(tau1, 4 (tau_c + theta))`` (PI);
    - SOPDT: the same and ``tau_d = tau2`` (series form);
    - integrator with delay ``k' exp(-theta s)/s``: ``Kc = 1 / (k' (tau_c + theta))``,
      ``tau_i = 4 (tau_c + theta)`` (PI);
    - integrating lag ``k'/(s (tau2 s + 1))``: the same and ``tau_d = tau2`` (series).

    Parameters
    ----------
    model : ProcessModel
        A first-order, FOPDT, SOPDT, integrator-delay or integrating-lag model.
    eps : float
        ``tau_c``, s, > 0.

    Returns
    -------
    PIDGains
        Series form (the form of [SIMC]).

    Raises
    ------
    ParameterError
        Another model type, or ``eps`` not > 0.
    """
    tc = _eps(eps, "eps (tau_c)")
    theta = model.dead_time
    if isinstance(model, FirstOrder | FOPDT):
        k, t1, t2 = model.k, model.tau, 0.0
        integrating = False
    elif isinstance(model, SOPDT):
        k = model.k
        t1, t2 = model.lags
        integrating = False
    elif isinstance(model, IntegratorDelay):
        k, t1, t2 = model.k, 0.0, 0.0
        integrating = True
    elif isinstance(model, IntegratingLag):
        k, t1, t2 = model.k, 0.0, model.tau
        integrating = True
    else:
        raise ParameterError(f"rule simc has no setting for model {type(model).__name__}")
    if integrating:
        kc = 1.0 / (k * (tc + theta))
        tau_i = 4.0 * (tc + theta)
    else:
        kc = t1 / (k * (tc + theta))
        tau_i = min(t1, 4.0 * (tc + theta))
    return PIDGains.from_series(kc, tau_i, t2, rule=f"simc-skogestad2003 {model.name}")


def _imc(model: ProcessModel, eps: float) -> PIDGains:
    if isinstance(model, IntegratingLag):
        return paper_pd(model, eps)
    if isinstance(model, FirstOrder):
        return imc_first_order(model, eps)
    if isinstance(model, FOPDT):
        return imc_fopdt(model, eps)
    if isinstance(model, SOPDT):
        return imc_sopdt(model, eps)
    if isinstance(model, IntegratorDelay):
        return imc_integrator_delay(model, eps)
    raise ParameterError(f"rule imc has no setting for model {type(model).__name__}")


#: The rule families by name: ``imc`` (the paper's PD and the [RMS86] rows) and ``simc``.
RULES: Mapping[str, Callable[[ProcessModel, float], PIDGains]] = {"imc": _imc, "simc": simc}


def tune(model: ProcessModel, eps: float, rule: str = "imc") -> PIDGains:
    """PID gains for ``model`` with filter constant ``eps`` by the named rule family.

    Parameters
    ----------
    model : ProcessModel
        Any of the process models of :mod:`ftcnet.imc.models`.
    eps : float
        IMC filter constant (``lambda``, ``tau_c``) in s, > 0.
    rule : str
        ``"imc"``: the paper's PD (10) for the integrating lag and the [RMS86] rows
        otherwise (FOPDT: the ``pid`` variant); ``"simc"``: Skogestad's SIMC rules.

    Returns
    -------
    PIDGains
        In the form the source publishes.

    Raises
    ------
    ParameterError
        Unknown rule, or a bad ``eps``.
    """
    func = RULES.get(rule)
    if func is None:
        raise ParameterError(f"rule must be one of {', '.join(RULES)}, got {rule!r}")
    if not isinstance(model, ProcessModel):
        raise ConfigurationError(f"model must be a ProcessModel, got {type(model).__name__}")
    return func(model, eps)
