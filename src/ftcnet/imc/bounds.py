"""Bounds on the IMC filter constant ``eps`` (the paper's section 2.3).

Two criteria bound ``eps`` from below: noise (14)-(15), ``eps >= lambda / N``
(:func:`noise_lower_bound`), and robust stability (11)-(13), ``||H l_m||_inf < 1`` with
``H = G+ f`` the nominal complementary sensitivity (:func:`robust_lower_bound`: ``eps*``
by bisection on the peak over a frequency grid, refined between grid points;
:func:`tau_mismatch_peak` the closed form of a time-constant mismatch). The upper bound
``eps_max`` comes from the application. :func:`admissible_eps` returns the interval
(:class:`EpsInterval`) with the reason for each end. The uncertainty ``l_m`` is a bound
function ``l_m(omega) -> array`` (rad/s), a set of perturbed plants (process models or
python-control transfer functions: ``l_m(w) = max_i |G_i(j w) / G_m(j w) - 1|``), or
:class:`ParameterIntervals` of the model's parameters, e.g.
``ParameterIntervals(tau=(2.0, 6.0))`` (the plants on a grid over the box).
The criteria and the closed form: docs/design.md §6.2 and §6.7.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np
import numpy.typing as npt

from ftcnet.checks import require_finite, require_in_range, require_positive
from ftcnet.errors import ParameterError, TuningError
from ftcnet.imc.models import ProcessModel, pade_tf

if TYPE_CHECKING:
    import control

__all__ = [
    "BoundFunction",
    "EpsInterval",
    "ParameterIntervals",
    "Uncertainty",
    "admissible_eps",
    "complementary_sensitivity",
    "frequency_grid",
    "noise_lower_bound",
    "relative_error_bound",
    "robust_lower_bound",
    "robust_peak",
    "tau_mismatch_peak",
]

#: A multiplicative-uncertainty bound ``l_m(omega)``, omega in rad/s, values >= 0.
BoundFunction = Callable[[npt.NDArray[np.float64]], npt.ArrayLike]

#: The noise ratio range of the paper's (15).
NOISE_RATIO_RANGE = (10.0, 20.0)


class ParameterIntervals:
    """Intervals of a model's parameters, the uncertainty as a box of plants.

    Parameters
    ----------
    samples : int
        Points per interval on the grid of perturbed plants (>= 2; the endpoints are
        always included).  Where the relative error is largest at an endpoint (the gain
        ``k`` and the lag time constants) the bound is exact; for a dead-time interval
        it is a sampled approximation.
    **intervals : tuple[float, float]
        ``name=(low, high)`` for parameters of the model, in its units (s for time
        constants).  Names are checked against the model when the bound is computed.

    Examples
    --------
    >>> ParameterIntervals(tau=(2.0, 6.0))
    ParameterIntervals(tau=(2.0, 6.0))
    """

    __slots__ = ("_intervals", "_samples")

    def __init__(self, *, samples: int = 5, **intervals: tuple[float, float]) -> None:
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 2:
            raise ParameterError(f"samples must be an integer >= 2, got {samples!r}")
        if not intervals:
            raise ParameterError("ParameterIntervals needs at least one name=(low, high)")
        checked: dict[str, tuple[float, float]] = {}
        for name, pair in intervals.items():
            if not isinstance(pair, tuple | list) or len(pair) != 2:
                raise ParameterError(
                    f"interval {name} must be a pair (low, high), got {pair!r}"
                )
            lo = require_finite(f"{name} low", pair[0])
            hi = require_finite(f"{name} high", pair[1])
            if lo > hi:
                raise ParameterError(
                    f"interval {name} must have low <= high, got ({lo!r}, {hi!r})"
                )
            checked[name] = (lo, hi)
        self._intervals = checked
        self._samples = samples

    @classmethod
    def from_dict(
        cls, intervals: dict[str, tuple[float, float]], *, samples: int = 5
    ) -> ParameterIntervals:
        """The same as ``ParameterIntervals(**intervals, samples=samples)``.

        Parameters
        ----------
        intervals : dict[str, tuple[float, float]]
            ``name: (low, high)`` for parameters of the model, in its units.
        samples : int, optional
            Points per interval, >= 2 (default 5).

        Returns
        -------
        ParameterIntervals
            The intervals.

        Raises
        ------
        ParameterError
            ``samples`` below 2, no interval, or an interval that is not ``low <= high``.
        """
        return cls(samples=samples, **intervals)

    @property
    def intervals(self) -> dict[str, tuple[float, float]]:
        """The intervals by parameter name (a copy)."""
        return dict(self._intervals)

    @property
    def samples(self) -> int:
        """Points per interval on the grid of perturbed plants."""
        return self._samples

    def __repr__(self) -> str:
        body = ", ".join(f"{k}={v!r}" for k, v in self._intervals.items())
        return f"ParameterIntervals({body})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ParameterIntervals):
            return NotImplemented
        return self._intervals == other._intervals and self._samples == other._samples

    def __hash__(self) -> int:
        return hash((tuple(sorted(self._intervals.items())), self._samples))

    def plants(self, model: ProcessModel) -> list[ProcessModel]:
        """The perturbed plants: ``model`` with its parameters on the grid over the box.

        Parameters
        ----------
        model : ProcessModel
            The nominal model.

        Returns
        -------
        list[ProcessModel]
            One plant per grid point (``samples`` per interval, duplicates merged).

        Raises
        ------
        ParameterError
            A name that is not a parameter of ``model``, or an interval whose values
            break the model's rules (a negative time constant, a zero gain).
        """
        names = list(model.parameters())
        for name in self._intervals:
            if name not in names:
                raise ParameterError(
                    f"{name} is not a parameter of model {model.name} "
                    f"(parameters: {', '.join(names)})"
                )
        axes = [
            np.unique(np.linspace(lo, hi, self._samples)) for lo, hi in self._intervals.values()
        ]
        keys = list(self._intervals)
        plants = []
        for point in itertools.product(*axes):
            change = {k: float(v) for k, v in zip(keys, point, strict=True)}
            try:
                plants.append(model.replace(**change))
            except ParameterError as exc:
                raise ParameterError(f"{exc} (uncertainty {self!r})") from None
        return plants

    def scales(self) -> list[float]:
        """The nonzero magnitudes of the endpoints (to size the frequency grid)."""
        return [abs(v) for pair in self._intervals.values() for v in pair if v != 0.0]


#: What :func:`admissible_eps` accepts as the uncertainty.
Uncertainty: TypeAlias = (
    "BoundFunction | ParameterIntervals | Sequence[ProcessModel | control.TransferFunction]"
)


@dataclass(frozen=True)
class EpsInterval:
    """The admissible filter constants, with the reason for each end.

    Attributes
    ----------
    lower, upper : float
        Bounds in s; ``upper`` may be ``inf``.
    lower_reason, upper_reason : str
        Which criterion sets each end, with its numbers.
    lower_inclusive : bool
        False when ``lower`` is the robust-stability bound, which is strict
        (``||H l_m||_inf`` equals 1 there).
    """

    lower: float
    upper: float
    lower_reason: str
    upper_reason: str
    lower_inclusive: bool = True

    def contains(self, eps: float) -> bool:
        """True if ``eps`` (s) is admissible.

        Parameters
        ----------
        eps : float
            The filter constant, s, finite.

        Returns
        -------
        bool
            Whether it lies in the interval (and is > 0).

        Raises
        ------
        ParameterError
            ``eps`` is not finite.
        """
        e = require_finite("eps", eps, "s")
        above = e >= self.lower if self.lower_inclusive else e > self.lower
        return above and e <= self.upper and e > 0.0

    def clip(self, eps: float) -> float:
        """The admissible value nearest to ``eps`` (s).

        Below a strict lower end it returns the next float above ``lower``.

        Parameters
        ----------
        eps : float
            The filter constant, s, finite.

        Returns
        -------
        float
            The admissible value nearest to it, s.

        Raises
        ------
        ParameterError
            ``eps`` is not finite.
        """
        e = require_finite("eps", eps, "s")
        if e > self.upper:
            return self.upper
        low = self.lower if self.lower_inclusive and self.lower > 0.0 else math.nextafter(
            self.lower, math.inf
        )
        return max(e, low)

    def as_dict(self) -> dict[str, Any]:
        """The interval for JSON (``upper`` ``None`` when unbounded)."""
        return {
            "lower_s": self.lower,
            "upper_s": None if math.isinf(self.upper) else self.upper,
            "lower_reason": self.lower_reason,
            "upper_reason": self.upper_reason,
            "lower_inclusive": self.lower_inclusive,
        }


def tau_mismatch_peak(tau: float, tau_true: float, eps: float) -> float:
    """Closed form of ``||H l_m||_inf`` for the paper's PD under ``tau -> tau'``.

    ``|tau - tau'| / (tau' + eps)`` (docs/design.md §6.2, from (13) with
    ``l_m = |tau - tau'| w / |1 + j w tau'|`` and ``H = 1 / (1 + j w eps)``; the peak
    is at ``w = 1 / sqrt(tau' eps)``).

    Parameters
    ----------
    tau : float
        The model's time constant, s, > 0.
    tau_true : float
        The plant's, s, > 0.
    eps : float
        The filter constant, s, > 0.

    Returns
    -------
    float
        The peak, dimensionless (robustly stable below 1).

    Raises
    ------
    ParameterError
        An argument is not finite and > 0.
    """
    t = require_positive("tau", tau, "s")
    tp = require_positive("tau_true", tau_true, "s")
    e = require_positive("eps", eps, "s")
    return abs(t - tp) / (tp + e)


def noise_lower_bound(model: ProcessModel, noise_ratio: float) -> float:
    """The noise criterion (15): ``eps >= lambda / N`` (s).

    ``lambda`` is the model's dominant time constant (0 for a model without a lag,
    which makes the criterion inactive); ``N`` must lie in [10, 20] as in the paper.

    Parameters
    ----------
    model : ProcessModel
        The model.
    noise_ratio : float
        ``N``, in [10, 20].

    Returns
    -------
    float
        The bound, s.

    Raises
    ------
    ParameterError
        ``noise_ratio`` outside [10, 20].
    """
    n = require_in_range("noise_ratio", noise_ratio, *NOISE_RATIO_RANGE, where="paper eq. 15")
    return model.dominant_time_constant / n


def frequency_grid(scales: Iterable[float], points_per_decade: int = 200) -> npt.NDArray[
    np.float64
]:
    """A log-spaced grid in rad/s covering four decades beyond the given time scales (s).

    Parameters
    ----------
    scales : Iterable[float]
        Time scales, s (zeros and non-finite ones left out; none: 1 s).
    points_per_decade : int, optional
        Grid density (default 200; at least 50 points in all).

    Returns
    -------
    npt.NDArray[np.float64]
        The frequencies, rad/s, from ``1e-4 / max(scales)`` to ``1e4 / min(scales)``.
    """
    ts = [abs(float(s)) for s in scales if s and math.isfinite(s)]
    if not ts:
        ts = [1.0]
    lo = math.log10(1e-4 / max(ts))
    hi = math.log10(1e4 / min(ts))
    n = max(math.ceil((hi - lo) * points_per_decade) + 1, 50)
    return np.logspace(lo, hi, n)


def complementary_sensitivity(
    model: ProcessModel, eps: float, *, filter_order: int = 1, pade_order: int = 1
) -> control.TransferFunction:
    """The nominal complementary sensitivity ``H = G+ f`` of the IMC design (13).

    ``G+`` is the all-pass Padé factor of the dead time (1 without one) and
    ``f = 1 / (eps s + 1)^r``.  Its magnitude equals that of ``f``: the dead time adds
    phase only.

    Parameters
    ----------
    model : ProcessModel
        The model.
    eps : float
        The filter constant, s, > 0.
    filter_order : int, optional
        ``r``, in 1 .. 6 (default 1).
    pade_order : int, optional
        The order of the dead time's Padé approximant (default 1).

    Returns
    -------
    control.TransferFunction
        ``H``.

    Raises
    ------
    ParameterError
        ``eps`` not > 0, or ``filter_order`` outside 1 .. 6.
    """
    import control
    e = require_positive("eps", eps, "s")
    r = _filter_order(filter_order)
    f = control.tf([1.0], np.polynomial.polynomial.polypow([1.0, e], r)[::-1].tolist())
    return pade_tf(model.dead_time, pade_order) * f


def _filter_order(filter_order: object) -> int:
    if isinstance(filter_order, bool) or not isinstance(filter_order, int) or not (
        1 <= filter_order <= 6
    ):
        raise ParameterError(f"filter_order must be an integer in [1, 6], got {filter_order!r}")
    return filter_order


def _evaluate(plant: ProcessModel | control.TransferFunction, w: npt.NDArray[np.float64]
              ) -> npt.NDArray[np.complex128]:
    import control
    if isinstance(plant, ProcessModel):
        return plant.frequency_response(w)
    if isinstance(plant, control.TransferFunction):
        if plant.ninputs != 1 or plant.noutputs != 1 or not plant.isctime():
            raise ParameterError("perturbed plants must be SISO continuous-time transfer functions")
        resp = control.frequency_response(plant, w)
        return np.asarray(resp.complex, dtype=np.complex128).reshape(w.shape)
    raise ParameterError(
        "uncertainty plants must be process models or control.TransferFunction, "
        f"got {type(plant).__name__}"
    )


def relative_error_bound(model: ProcessModel, uncertainty: Uncertainty) -> BoundFunction:
    """The bound ``l_m(omega)`` of (11) for any accepted form of the uncertainty.

    Parameters
    ----------
    model : ProcessModel
        The nominal model ``G_m``.
    uncertainty : Uncertainty
        A bound function, a set of perturbed plants or :class:`ParameterIntervals`.

    Returns
    -------
    callable
        ``l_m(omega) -> numpy.ndarray``, omega in rad/s.
    """
    import control
    if isinstance(uncertainty, ParameterIntervals):
        plants: Sequence[ProcessModel | control.TransferFunction] = uncertainty.plants(model)
    elif callable(uncertainty) and not isinstance(uncertainty, control.TransferFunction):
        func = uncertainty

        def bound(w: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
            value = np.asarray(func(np.asarray(w, dtype=float)), dtype=float)
            value = np.broadcast_to(value, np.shape(w)).astype(float)
            if not np.all(np.isfinite(value)) or np.any(value < 0.0):
                raise ParameterError(
                    "uncertainty bound l_m(omega) must be finite and >= 0 on the grid, "
                    f"got min {np.nanmin(value)!r}"
                )
            return value

        return bound
    elif isinstance(uncertainty, Sequence) and not isinstance(uncertainty, str):
        plants = list(uncertainty)
        if not plants:
            raise ParameterError("uncertainty as a set of plants needs at least one plant")
    else:
        raise ParameterError(
            "uncertainty must be a bound function l_m(omega), a set of plants or "
            f"ParameterIntervals, got {type(uncertainty).__name__}"
        )

    models = [p for p in plants if isinstance(p, ProcessModel)]
    others = [p for p in plants if not isinstance(p, ProcessModel)]
    batch = _ModelBatch(models) if models else None
    num0, den0 = (np.asarray(c, dtype=float) for c in model.coefficients())
    theta0 = model.dead_time

    def set_bound(w: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        w = np.asarray(w, dtype=float)
        s = np.asarray(1j * w, dtype=np.complex128)
        g0 = np.polyval(num0, s) / np.polyval(den0, s) * np.exp(-s * theta0)
        worst = np.zeros(w.shape)
        if batch is not None:
            worst = np.max(np.abs(batch.response(s) / g0 - 1.0), axis=0)
        for plant in others:
            worst = np.maximum(worst, np.abs(_evaluate(plant, w) / g0 - 1.0))
        return worst

    return set_bound


class _ModelBatch:
    """Frequency responses of many process models at once (coefficients stacked)."""

    def __init__(self, models: Sequence[ProcessModel]) -> None:
        coeffs = [m.coefficients() for m in models]
        nn = max(len(n) for n, _ in coeffs)
        nd = max(len(d) for _, d in coeffs)
        self.num = np.array([[0.0] * (nn - len(n)) + list(n) for n, _ in coeffs])
        self.den = np.array([[0.0] * (nd - len(d)) + list(d) for _, d in coeffs])
        self.theta = np.array([m.dead_time for m in models])[:, None]

    def response(self, s: npt.NDArray[np.complex128]) -> npt.NDArray[np.complex128]:
        """``G_i(s)`` for every model ``i`` (rows) and point ``s`` (columns)."""
        num = np.zeros((self.num.shape[0], s.size), dtype=complex)
        for c in self.num.T:
            num = num * s + c[:, None]
        den = np.zeros((self.den.shape[0], s.size), dtype=complex)
        for c in self.den.T:
            den = den * s + c[:, None]
        return np.asarray(num / den * np.exp(-self.theta * s), dtype=np.complex128)


def robust_peak(
    model: ProcessModel,
    eps: float,
    uncertainty: Uncertainty,
    *,
    filter_order: int = 1,
    omega: npt.ArrayLike | None = None,
) -> float:
    """``||H l_m||_inf`` of (13) for the filter constant ``eps`` (s).

    Computed on a frequency grid, the largest grid value refined by a bounded scalar
    search between its neighbours.  ``|H| = |f|`` because ``G+`` is all-pass (the tests
    check this against :func:`complementary_sensitivity` evaluated by python-control).

    Parameters
    ----------
    model : ProcessModel
        The nominal model.
    eps : float
        The filter constant, s, > 0.
    uncertainty : Uncertainty
        The plants the true one may be (:func:`relative_error_bound`).
    filter_order : int, optional
        ``r`` of ``f = 1 / (eps s + 1)^r``, in 1 .. 6 (default 1).
    omega : npt.ArrayLike | None, optional
        The frequency grid, rad/s, at least 3 finite values > 0; None (the default):
        :func:`frequency_grid` of the model's and the plants' time scales.

    Returns
    -------
    float
        The peak, dimensionless (robustly stable below 1).

    Raises
    ------
    ParameterError
        ``eps`` not > 0, ``filter_order`` outside 1 .. 6, or a bad ``omega``.
    """
    e = require_positive("eps", eps, "s")
    lm = relative_error_bound(model, uncertainty)
    w = _grid(model, uncertainty, omega, extra=(e,))
    return _peak(e, lm, w, np.asarray(lm(w), dtype=float), _filter_order(filter_order))


def _grid(model: ProcessModel, uncertainty: object, omega: npt.ArrayLike | None,
          extra: Iterable[float] = ()) -> npt.NDArray[np.float64]:
    if omega is not None:
        w = np.asarray(omega, dtype=float).ravel()
        if w.size < 3 or not np.all(np.isfinite(w)) or np.any(w <= 0.0):
            raise ParameterError("omega must hold at least 3 finite frequencies > 0 rad/s")
        return np.sort(w)
    scales = [*model.lags, model.dead_time, *extra]
    if isinstance(uncertainty, ParameterIntervals):
        scales.extend(uncertainty.scales())
    elif isinstance(uncertainty, Sequence):
        for plant in uncertainty:
            if isinstance(plant, ProcessModel):
                scales.extend([*plant.lags, plant.dead_time])
    return frequency_grid(scales)


def _h_magnitude(eps: float, r: int, w: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    # |H(j w)| = |G+(j w)| |f(j w)| = (1 + eps^2 w^2)^(-r/2): G+ is all-pass.  The tests
    # check this against complementary_sensitivity evaluated by python-control.
    return np.asarray((1.0 + (eps * w) ** 2) ** (-r / 2.0), dtype=float)


def _peak(eps: float, lm: BoundFunction, w: npt.NDArray[np.float64], lmw: npt.NDArray[
        np.float64], r: int) -> float:
    values = lmw * _h_magnitude(eps, r, w)
    i = int(np.argmax(values))
    best = float(values[i])
    if 0 < i < w.size - 1:
        lo, hi = math.log(w[i - 1]), math.log(w[i + 1])

        def neg(logw: float) -> float:
            wi = np.array([math.exp(logw)])
            return -float(np.asarray(lm(wi), dtype=float)[0] * _h_magnitude(eps, r, wi)[0])

        from scipy.optimize import minimize_scalar

        res = minimize_scalar(neg, bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-10})
        best = max(best, -float(res.fun))
    return best


def robust_lower_bound(
    model: ProcessModel,
    uncertainty: Uncertainty,
    *,
    filter_order: int = 1,
    omega: npt.ArrayLike | None = None,
    rtol: float = 1e-9,
) -> float:
    """The smallest ``eps*`` (s) with ``||H l_m||_inf < 1`` for every ``eps > eps*``.

    0 when every ``eps > 0`` is robustly stable.

    Parameters
    ----------
    model : ProcessModel
        The nominal model.
    uncertainty : Uncertainty
        The plants the true one may be (:func:`relative_error_bound`).
    filter_order : int, optional
        ``r`` of ``f = 1 / (eps s + 1)^r``, in 1 .. 6 (default 1).
    omega : npt.ArrayLike | None, optional
        The frequency grid, rad/s, at least 3 finite values > 0; None (the default):
        :func:`frequency_grid` of the model's and the plants' time scales.
    rtol : float, optional
        The bisection's relative tolerance on ``eps*`` (default 1e-9).

    Returns
    -------
    float
        ``eps*``, s (0.0 when every ``eps > 0`` is robustly stable).

    Raises
    ------
    TuningError
        When no ``eps`` is robustly stable (``l_m >= 1`` at low frequency, where
        ``|H| -> 1``).
    """
    r = _filter_order(filter_order)
    lm = relative_error_bound(model, uncertainty)
    w = _grid(model, uncertainty, omega)
    lmw = np.asarray(lm(w), dtype=float)
    if float(np.max(lmw)) < 1.0:
        return 0.0  # |H| <= 1 everywhere, so every eps > 0 is robustly stable
    low_freq = float(lmw[0])
    if low_freq >= 1.0:
        raise TuningError(
            "no eps satisfies the robust-stability condition (13) ||H l_m||_inf < 1: "
            f"l_m = {low_freq:.4g} >= 1 at omega = {w[0]:.3g} rad/s, where |H| -> 1"
        )
    scale = max([*model.lags, model.dead_time, 1.0 / float(w[-1])])
    hi = scale
    while _peak(hi, lm, w, lmw, r) >= 1.0:
        hi *= 4.0
        if hi > 1.0 / float(w[0]):
            raise TuningError(
                "no eps satisfies the robust-stability condition (13) ||H l_m||_inf < 1 "
                f"on the frequency grid down to {w[0]:.3g} rad/s"
            )
    lo = 0.0
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if _peak(mid, lm, w, lmw, r) >= 1.0:
            lo = mid
        else:
            hi = mid
    return hi


def admissible_eps(
    model: ProcessModel,
    *,
    noise_ratio: float | None = 20.0,
    uncertainty: Uncertainty | None = None,
    eps_max: float | None = None,
    filter_order: int = 1,
    omega: npt.ArrayLike | None = None,
) -> EpsInterval:
    """The admissible interval of the filter constant ``eps`` (s), with reasons.

    Parameters
    ----------
    model : ProcessModel
        The nominal process model.
    noise_ratio : float | None
        ``N`` of the noise criterion (15), in [10, 20]; ``None`` leaves it out.
    uncertainty : Uncertainty | None
        Multiplicative model uncertainty for the robust-stability bound (13): a bound
        function ``l_m(omega)``, a set of perturbed plants, or
        :class:`ParameterIntervals`; ``None`` leaves it out.
    eps_max : float | None
        The largest acceptable ``eps`` in s (the slowest closed loop the application
        takes); ``None`` for no upper bound.
    filter_order : int
        Order ``r`` of the IMC filter ``1/(eps s + 1)^r`` in ``H``; 1 for the paper's PD
        and the PID rules of :mod:`ftcnet.imc.rules`.
    omega : npt.ArrayLike | None
        Frequency grid in rad/s for (13); by default four decades beyond the time
        scales of the model and the uncertainty, 200 points per decade.

    Returns
    -------
    EpsInterval

    Raises
    ------
    ParameterError
        A bad argument.
    TuningError
        The interval is empty (a lower bound above ``eps_max``, or no robustly stable
        ``eps``).

    Examples
    --------
    >>> from ftcnet.imc import IntegratingLag
    >>> iv = admissible_eps(IntegratingLag(k=9.43, tau=4.0), noise_ratio=10,
    ...                     uncertainty=ParameterIntervals(tau=(1.5, 6.0)))
    >>> round(iv.lower, 6), iv.lower_reason.split(":")[0]
    (1.0, 'robust stability (13)')
    """
    if not isinstance(model, ProcessModel):
        raise ParameterError(f"model must be a ProcessModel, got {type(model).__name__}")
    lower, lower_reason, inclusive = 0.0, "none (any eps > 0)", False
    if noise_ratio is not None:
        nb = noise_lower_bound(model, noise_ratio)
        if nb > 0.0:
            lower, inclusive = nb, True
            lower_reason = (
                f"noise (15): eps >= lambda/N = {model.dominant_time_constant:.6g} s / "
                f"{float(noise_ratio):.6g} = {nb:.6g} s"
            )
    if uncertainty is not None:
        rb = robust_lower_bound(model, uncertainty, filter_order=filter_order, omega=omega)
        if rb > 0.0 and rb >= lower:
            lower, inclusive = rb, False
            lower_reason = f"robust stability (13): ||H l_m||_inf < 1 for eps > {rb:.6g} s"
    if eps_max is None:
        upper, upper_reason = math.inf, "none (no eps_max given)"
    else:
        upper = require_positive("eps_max", eps_max, "s")
        upper_reason = f"eps_max = {upper:.6g} s (given)"
    if upper < lower or (upper == lower and not inclusive):
        raise TuningError(
            f"no admissible eps: the lower bound {lower:.6g} s ({lower_reason}) is not "
            f"below eps_max = {upper:.6g} s"
        )
    return EpsInterval(lower, upper, lower_reason, upper_reason, inclusive)
