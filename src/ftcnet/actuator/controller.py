"""The local controller of a smart actuator: the IMC-PD law (9)-(10) with the
synchronisation term of (28), output saturation and bumpless gain changes.

:class:`LocalController` applies ``u_pd = kp e + kd de/dt + b + u_ff`` (V) with
``e = r_f - y`` (mm) and the measured rope speed ``v`` (mm/s), passes it through the
synchronisation law (:class:`SyncLaw`, :func:`make_sync_law`) and clips it to
``[-u_max, u_max]``. ``derivative="prefiltered"`` (default): ``r_f`` is the reference
through a first-order prefilter ``1/(T_r s + 1)`` and ``de/dt = dr_f/dt - v``;
``derivative="measurement"``: ``r_f = r`` and ``de/dt = -v``. ``b`` is the
bumpless-transfer offset, ``u_ff`` (:attr:`LocalController.feedforward_v`) the load
feedforward. Gains: :func:`imc_pd_gains` (eq. 10), :func:`retune_gains`,
:func:`two_dof_gains`. Plain Python floats throughout: a cycle costs microseconds.
The law's reasons: docs/design.md §7.3, §8 and §18.6.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

from ftcnet.checks import require_finite, require_nonnegative, require_positive
from ftcnet.errors import ConfigurationError
from ftcnet.strategy import lead_over_slowest

__all__ = [
    "CrossCoupledSync",
    "LocalController",
    "NoSync",
    "Paper28Sync",
    "SyncLaw",
    "imc_pd_gains",
    "make_sync_law",
    "retune_gains",
    "two_dof_gains",
]


def imc_pd_gains(k: float, tau_s: float, eps_s: float) -> tuple[float, float]:
    """Gains of eq. (10): ``kp = 1/(k eps)`` (V/mm), ``kd = tau/(k eps)`` (V s/mm).

    The same rule as :func:`ftcnet.imc.paper_pd`, as bare floats for the cycle.

    Parameters
    ----------
    k : float
        The plant's velocity gain, mm/s per V, > 0.
    tau_s : float
        The plant's time constant, s, > 0.
    eps_s : float
        The IMC filter time constant (the closed loop's), s, > 0.

    Returns
    -------
    tuple[float, float]
        ``(kp, kd)``: V/mm and V s/mm.

    Raises
    ------
    ParameterError
        An argument is not a finite number > 0.
    """
    k = require_positive("k", k, "mm/s/V")
    tau_s = require_positive("tau_s", tau_s, "s")
    eps_s = require_positive("eps_s", eps_s, "s")
    return 1.0 / (k * eps_s), tau_s / (k * eps_s)


def retune_gains(
    k: float, tau_s: float, eps_s: float, *, derivative: str, nominal_tau_s: float
) -> tuple[float, float]:
    """Gains that give an identified plant ``k/(s(tau s+1))`` the nominal closed loop.

    With ``derivative="prefiltered"`` this is eq. (10) with the identified ``k`` and
    ``tau``: the loop is ``1/(eps s + 1)`` again. With ``derivative="measurement"`` the
    nominal loop is ``1/((tau_n s + 1)(eps s + 1))``; matching both coefficients of
    ``kp k / (tau s^2 + (1 + kd k) s + kp k)`` gives
    ``kp = tau / (k eps tau_n)`` and ``kd = ((eps + tau_n) tau / (eps tau_n) - 1) / k``.

    Parameters
    ----------
    k : float
        The identified velocity gain, mm/s per V, > 0.
    tau_s : float
        The identified time constant, s, > 0.
    eps_s : float
        The IMC filter time constant, s, > 0.
    derivative : str
        Where the derivative acts: ``"prefiltered"`` or ``"measurement"`` (any other
        value is taken as ``"measurement"``).
    nominal_tau_s : float
        The nominal plant's time constant, s, > 0 (used with ``"measurement"`` only).

    Returns
    -------
    tuple[float, float]
        ``(kp, kd)``: V/mm and V s/mm.

    Raises
    ------
    ParameterError
        A number is not finite and > 0.
    """
    if derivative == "prefiltered":
        return imc_pd_gains(k, tau_s, eps_s)
    k = require_positive("k", k, "mm/s/V")
    tau_s = require_positive("tau_s", tau_s, "s")
    eps_s = require_positive("eps_s", eps_s, "s")
    tn = require_positive("nominal_tau_s", nominal_tau_s, "s")
    kp = tau_s / (k * eps_s * tn)
    kd = ((eps_s + tn) * tau_s / (eps_s * tn) - 1.0) / k
    return kp, kd


def two_dof_gains(
    k: float, tau_s: float, eps_s: float, *, nominal_k: float, nominal_tau_s: float,
    kp_ratio_max: float = 3.0,
) -> tuple[float, float, float]:
    """Gains ``(kp, kd, kd_ref)`` of the two-degree-of-freedom local retuning.

    The law (``derivative="prefiltered"``) is ``u = kp (r_f - y) + kd_ref dr_f/dt -
    kd v``. The reference response of ``k/(s(tau s+1))`` under it is
    ``k (kp + kd_ref s) / (tau s^2 + (1 + k kd) s + k kp)``; with

    - ``kp = tau / (k eps tau_d)`` and ``kd = ((eps + tau_d) tau / (eps tau_d) - 1) / k``
      the characteristic polynomial is ``(tau / (eps tau_d)) (tau_d s + 1)(eps s + 1)``,
    - ``kd_ref = tau / (k eps)`` its numerator is the same constant times
      ``(tau_d s + 1)``,

    so the reference response is the nominal ``1/(eps s + 1)`` whatever ``tau_d``, and a
    deviation from it (the lag a fault built up before it was accommodated, or a
    saturation) decays with ``tau_d`` and ``eps``. ``tau_d = tau`` is eq. (10) for the
    identified model (``kd_ref = kd``, the plant pole cancelled): the deviation then
    decays with the plant's own ``tau`` (8 s after a 2x resistance fault). Here
    ``tau_d = tau_n / 2``, or ``tau`` where the plant is faster than that, and not
    faster than where ``kp`` reaches ``kp_ratio_max`` times the nominal
    ``1 / (k_n eps)`` (``kp`` carries the length sensor's noise into the voltage;
    docs/design.md §18).

    Parameters
    ----------
    k : float
        The identified velocity gain, mm/s per V, > 0.
    tau_s : float
        The identified time constant, s, > 0.
    eps_s : float
        The IMC filter time constant, s, > 0.
    nominal_k : float
        The nominal velocity gain ``k_n``, mm/s per V, > 0.
    nominal_tau_s : float
        The nominal time constant ``tau_n``, s, > 0.
    kp_ratio_max : float, optional
        The largest ``kp`` as a multiple of the nominal ``1 / (k_n eps)``, > 0; default
        3.0.

    Returns
    -------
    tuple[float, float, float]
        ``(kp, kd, kd_ref)``: V/mm, V s/mm, V s/mm.

    Raises
    ------
    ParameterError
        A number is not finite and > 0.
    """
    k = require_positive("k", k, "mm/s/V")
    tau_s = require_positive("tau_s", tau_s, "s")
    eps_s = require_positive("eps_s", eps_s, "s")
    kn = require_positive("nominal_k", nominal_k, "mm/s/V")
    tn = require_positive("nominal_tau_s", nominal_tau_s, "s")
    ratio = require_positive("kp_ratio_max", kp_ratio_max)
    kd_ref = tau_s / (k * eps_s)
    # kp / kp_n = tau k_n / (k tau_d) <= ratio
    td = min(tau_s, max(0.5 * tn, tau_s * kn / (k * ratio)))
    if td == tau_s:
        return 1.0 / (k * eps_s), kd_ref, kd_ref
    kp = tau_s / (k * eps_s * td)
    kd = ((eps_s + td) * tau_s / (eps_s * td) - 1.0) / k
    return kp, kd, kd_ref


class SyncLaw(Protocol):
    """The synchronisation part of eq. (28).

    Called every cycle with the PD voltage, the node's own output and reference, the
    outputs of its fresh peers (mm) and the voltage that holds the rope still against
    its load (V: the load feedforward, 0 without one); returns the voltage before
    saturation.
    """

    def __call__(self, u_pd: float, y: float, r: float, peers: Sequence[float],
                 u_hold: float = 0.0) -> float: ...


class NoSync:
    """No synchronisation term: ``u = u_pd``."""

    def __call__(self, u_pd: float, y: float, r: float, peers: Sequence[float],
                 u_hold: float = 0.0) -> float:
        return u_pd


class CrossCoupledSync:
    """A plain cross-coupled term: ``u = u_pd + kf * (mean(peers) - y)``.

    Parameters
    ----------
    kf : float
        The synchronisation gain, V/mm, >= 0.

    Raises
    ------
    ParameterError
        ``kf`` is not a finite number >= 0.
    """

    def __init__(self, kf: float) -> None:
        self.kf = require_nonnegative("kf", kf, "V/mm")

    def __call__(self, u_pd: float, y: float, r: float, peers: Sequence[float],
                 u_hold: float = 0.0) -> float:
        if not peers:
            return u_pd
        return u_pd + self.kf * (sum(peers) / len(peers) - y)


class Paper28Sync:
    """The reconstruction of eq. (28) (docs/design.md §7.3).

    With the direction of motion ``d = sign(r - y)``, the slowest output ``y_s`` (the
    one furthest behind along ``d``) and the fastest ``y_f`` among the node and its
    peers: ``u = u_hold`` while the node is ahead of the slowest by ``delta`` or more
    along ``d``; otherwise ``u = u_pd + kf (y_f - y)``. ``u_hold`` is the voltage that
    holds the rope still against its load (the load feedforward ``-c/k``): the paper's
    0 V holds a winch with no load, but under a payload's pull a rope at 0 V runs on
    along the pull, and a leader moving that way ran further ahead of the others, which
    brake against the same pull (docs/design.md §7.3).

    Parameters
    ----------
    kf : float
        The synchronisation gain, V/mm, >= 0.
    delta_mm : float
        The lead band ``delta``, mm, > 0.

    Raises
    ------
    ParameterError
        ``kf`` or ``delta_mm`` out of its range.
    """

    def __init__(self, kf: float, delta_mm: float) -> None:
        self.kf = require_nonnegative("kf", kf, "V/mm")
        self.delta_mm = require_positive("delta_mm", delta_mm, "mm")

    def __call__(self, u_pd: float, y: float, r: float, peers: Sequence[float],
                 u_hold: float = 0.0) -> float:
        if not peers:
            return u_pd
        e = r - y
        if e == 0.0:
            return u_pd
        d = 1.0 if e > 0.0 else -1.0
        if lead_over_slowest(d, y, peers) >= self.delta_mm:
            return u_hold
        lead = d * y
        fast = lead
        for p in peers:
            q = d * p
            if q > fast:
                fast = q
        return u_pd + self.kf * d * (fast - lead)


def make_sync_law(name: str, kf: float, delta_mm: float) -> SyncLaw:
    """The synchronisation law called ``name`` (``"paper28"``, ``"cross"``, ``"none"``).

    Parameters
    ----------
    name : str
        ``"paper28"``, ``"cross"`` or ``"none"``.
    kf : float
        The synchronisation gain, V/mm, >= 0 (not used by ``"none"``).
    delta_mm : float
        The lead band ``delta`` of eq. (28), mm, > 0 (``"paper28"`` only).

    Returns
    -------
    SyncLaw
        The law, called every cycle.

    Raises
    ------
    ConfigurationError
        ``name`` is none of the three.
    ParameterError
        ``kf`` or ``delta_mm`` out of its range, for the law that uses it.
    """
    if name == "paper28":
        return Paper28Sync(kf, delta_mm)
    if name == "cross":
        return CrossCoupledSync(kf)
    if name == "none":
        return NoSync()
    raise ConfigurationError(f"sync_law must be 'paper28', 'cross' or 'none', got {name!r}")


class LocalController:
    """The IMC-PD law with synchronisation, saturation and bumpless gain changes.

    Parameters
    ----------
    kp, kd : float
        Initial gains, V/mm and V s/mm.
    period_s : float
        Control period T, s.
    u_max_v : float
        Saturation bound, V.
    derivative : str
        ``"prefiltered"`` or ``"measurement"`` (module docstring).
    ref_filter_s : float
        Prefilter time constant T_r, s (used with ``"prefiltered"``).
    bumpless_s : float
        Decay time constant of the bumpless offset, s.
    sync : SyncLaw | None
        The synchronisation law.
    """

    def __init__(
        self,
        *,
        kp: float,
        kd: float,
        period_s: float,
        u_max_v: float,
        derivative: str = "prefiltered",
        ref_filter_s: float = 0.5,
        bumpless_s: float = 0.5,
        sync: SyncLaw | None = None,
    ) -> None:
        self.kp = require_nonnegative("kp", kp, "V/mm")
        self.kd = require_nonnegative("kd", kd, "V s/mm")
        self.period_s = require_positive("period_s", period_s, "s")
        self.u_max_v = require_positive("u_max_v", u_max_v, "V")
        if derivative not in ("prefiltered", "measurement"):
            raise ConfigurationError(
                f"derivative must be 'prefiltered' or 'measurement', got {derivative!r}"
            )
        self.derivative = derivative
        self._prefilter = derivative == "prefiltered"
        if self._prefilter:
            tr = require_positive("ref_filter_s", ref_filter_s, "s")
            self._alpha = 1.0 - math.exp(-self.period_s / tr)
            self._inv_tr = 1.0 / tr
        else:
            self._alpha = 1.0
            self._inv_tr = 0.0
        self._decay = math.exp(-self.period_s / require_positive("bumpless_s", bumpless_s, "s"))
        self.sync: SyncLaw = sync if sync is not None else NoSync()
        self.r_f = 0.0
        self.feedforward_v = 0.0
        #: kd_ref - kd (two_dof_gains): 0.0 for the gains of eq. (10)
        self.kd_ref_extra = 0.0
        self._at_rest()
        self._started = False

    def _at_rest(self) -> None:
        # the loop's state at rest: no bumpless offset, no error, no output
        self.offset_v = 0.0
        self.e = 0.0
        self.de = 0.0
        self.u_v = 0.0
        self.u_unsat_v = 0.0
        self.saturated = False
        self._drf = 0.0  # the last cycle's prefiltered reference rate, mm/s

    def reset(self, y_mm: float, r_mm: float | None = None) -> None:
        """Start from rest at output ``y_mm``: prefilter state at ``r_mm`` (default y).

        Parameters
        ----------
        y_mm : float
            The output now, mm, finite.
        r_mm : float | None, optional
            The prefiltered reference's start, mm, finite; None (the default) is ``y_mm``.

        Raises
        ------
        ParameterError
            ``y_mm`` or ``r_mm`` is not finite.
        """
        y = require_finite("y_mm", y_mm, "mm")
        self.r_f = y if r_mm is None else require_finite("r_mm", r_mm, "mm")
        self._at_rest()
        self._started = True

    def set_gains(self, kp: float, kd: float, kd_ref: float | None = None) -> None:
        """Change the gains without a step in the voltage (bumpless transfer).

        The offset takes the jump ``(kp_old - kp) e + (kd_old - kd) de/dt`` (and of the
        reference-rate term) of the last cycle and decays with ``bumpless_s``.
        ``kd_ref``: the gain on the prefiltered reference rate (:func:`two_dof_gains`);
        None is ``kd`` (the law of eq. (10)).

        Parameters
        ----------
        kp : float
            The proportional gain, V/mm, >= 0.
        kd : float
            The derivative gain, V s/mm, >= 0.
        kd_ref : float | None, optional
            The gain on the prefiltered reference rate, V s/mm, >= 0; used with
            ``derivative="prefiltered"`` only. None (the default) is ``kd``.

        Raises
        ------
        ParameterError
            A gain is not finite and >= 0.
        """
        kp = require_nonnegative("kp", kp, "V/mm")
        kd = require_nonnegative("kd", kd, "V s/mm")
        extra = 0.0
        if kd_ref is not None and self._prefilter:
            extra = require_nonnegative("kd_ref", kd_ref, "V s/mm") - kd
        self.offset_v += ((self.kp - kp) * self.e + (self.kd - kd) * self.de
                          + (self.kd_ref_extra - extra) * self._drf)
        self.kp = kp
        self.kd = kd
        self.kd_ref_extra = extra

    def step(self, r_mm: float, y_mm: float, v_mm_s: float, peers: Sequence[float]) -> float:
        """One control cycle: the voltage to apply, V (saturated).

        Parameters
        ----------
        r_mm, y_mm : float
            Reference and measured rope length, mm (finite; the node checks them).
        v_mm_s : float
            Measured rope speed, mm/s.
        peers : Sequence[float]
            Outputs of the fresh peers, mm.
        """
        if not self._started:
            self.reset(y_mm, r_mm)
        if self._prefilter:
            rf = self.r_f
            dr = r_mm - rf
            e = rf - y_mm
            drf = dr * self._inv_tr
            self._drf = drf
            de = drf - v_mm_s
            self.r_f = rf + self._alpha * dr
        else:
            e = r_mm - y_mm
            de = -v_mm_s
        self.e = e
        self.de = de
        b = self.offset_v
        u_pd = self.kp * e + self.kd * de + b + self.feedforward_v
        x = self.kd_ref_extra
        if x:  # two_dof_gains of a slower plant: kd_ref on the reference rate
            u_pd += x * self._drf
        if b:  # 0.0 (no gain change yet, or decayed to nothing) stays 0.0
            self.offset_v = b * self._decay
        u = self.sync(u_pd, y_mm, r_mm, peers, self.feedforward_v)
        self.u_unsat_v = u
        lim = self.u_max_v
        if u > lim:
            u = lim
            self.saturated = True
        elif u < -lim:
            u = -lim
            self.saturated = True
        else:
            self.saturated = False
        self.u_v = u
        return u
