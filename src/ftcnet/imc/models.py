"""Process models for IMC-PID design: small immutable, validated types.

Five low-order models cover the tuning rules of the literature and the paper's
actuation subsystem (its eq. 8): :class:`FirstOrder` ``k / (tau s + 1)``;
:class:`IntegratingLag` ``k / (s (tau s + 1))``, the paper's eq. (8); :class:`FOPDT`
``k exp(-theta s) / (tau s + 1)``; :class:`SOPDT`
``k exp(-theta s) / ((tau1 s + 1)(tau2 s + 1))``; :class:`IntegratorDelay`
``k exp(-theta s) / s``. Time constants and dead times are in seconds; ``k`` is in
output units per input unit (per second for the integrating models); ``k`` may be
negative (reverse-acting processes) but not zero. Each model converts to a
python-control transfer function with :meth:`to_tf`, the dead time replaced by a Padé
approximation of the stated order, and evaluates its exact frequency response (dead
time included exactly) with :meth:`frequency_response`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

import numpy as np
import numpy.typing as npt

from ftcnet.checks import require_finite, require_nonnegative, require_positive
from ftcnet.errors import ParameterError

if TYPE_CHECKING:
    import control

__all__ = [
    "FOPDT",
    "MODEL_TYPES",
    "SOPDT",
    "FirstOrder",
    "IntegratingLag",
    "IntegratorDelay",
    "ProcessModel",
    "make_model",
]

M = TypeVar("M", bound="ProcessModel")

#: Highest Padé order accepted by :meth:`ProcessModel.to_tf`.
MAX_PADE_ORDER = 10


def _require_gain(name: str, value: object, model: str) -> float:
    v = require_finite(name, value, where=f"model {model}")
    if v == 0.0:
        raise ParameterError(f"{name} must be != 0 (a process with zero gain cannot be "
                             f"controlled), got {v!r} (model {model})")
    return v


def _check_pade_order(pade_order: object) -> int:
    if isinstance(pade_order, bool) or not isinstance(pade_order, int):
        raise ParameterError(
            f"pade_order must be an integer in [1, {MAX_PADE_ORDER}], got {pade_order!r}"
        )
    if not 1 <= pade_order <= MAX_PADE_ORDER:
        raise ParameterError(
            f"pade_order must be an integer in [1, {MAX_PADE_ORDER}], got {pade_order!r}"
        )
    return pade_order


def pade_tf(theta: float, pade_order: int) -> control.TransferFunction:
    """Padé approximation of ``exp(-theta s)`` of the given order as a transfer function.

    Parameters
    ----------
    theta : float
        Dead time in s (>= 0); 0 gives the unit transfer function.
    pade_order : int
        Order of numerator and denominator, 1 to 10.

    Returns
    -------
    control.TransferFunction
        ``exp(-theta s)`` approximated, unit gain at s = 0.
    """
    import control
    order = _check_pade_order(pade_order)
    theta = require_nonnegative("theta", theta, "s")
    if theta == 0.0:
        return control.tf([1.0], [1.0])
    num, den = control.pade(theta, order)
    return control.tf(num, den)


@dataclass(frozen=True)
class ProcessModel:
    """Base of the process models: validation, conversion, evaluation.

    Subclasses are frozen dataclasses; they implement :meth:`_validate` (called from
    ``__post_init__``, converting fields to ``float``) and :meth:`coefficients` (the
    model without its dead time); models with a dead time have a ``theta`` field.
    """

    #: Name of the model on the command line and in :func:`make_model`.
    name: ClassVar[str] = ""
    #: True when the model has a pole at s = 0.
    integrating: ClassVar[bool] = False

    def __post_init__(self) -> None:
        self._validate()

    def _validate(self) -> None:  # pragma: no cover - every subclass overrides
        raise NotImplementedError

    def _set(self, field: str, value: float) -> None:
        object.__setattr__(self, field, value)

    # -- structure -----------------------------------------------------------------
    @property
    def dead_time(self) -> float:
        """Dead time ``theta`` in s (0 for the models without one)."""
        return float(getattr(self, "theta", 0.0))

    @property
    def lags(self) -> tuple[float, ...]:
        """The lag time constants in s (poles at ``-1/tau``), largest first."""
        return ()

    @property
    def dominant_time_constant(self) -> float:
        """The largest lag time constant in s, the ``lambda`` of the noise rule (15).

        0 for a model without a lag (the pure integrator with delay).
        """
        return max(self.lags, default=0.0)

    def parameters(self) -> dict[str, float]:
        """The model's parameters by name, in declaration order."""
        return {f.name: float(getattr(self, f.name)) for f in dataclasses.fields(self)}

    def replace(self: M, **changes: float) -> M:
        """A copy with some parameters changed (validated; unknown names rejected).

        Parameters
        ----------
        **changes : float
            Parameter name to its new value, in the model's units.

        Returns
        -------
        M
            The new model, of the same type.

        Raises
        ------
        ParameterError
            A name that is no parameter, or a value the model's rules refuse.
        """
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise ParameterError(
                f"{unknown[0]} is not a parameter of model {self.name} "
                f"(parameters: {', '.join(sorted(names))})"
            )
        return dataclasses.replace(self, **changes)

    # -- conversion ----------------------------------------------------------------
    def coefficients(self) -> tuple[list[float], list[float]]:
        """Numerator and denominator of the model without its dead time.

        Polynomial coefficients in s, highest power first (numpy's ``polyval`` order).
        """
        raise NotImplementedError  # pragma: no cover

    def rational_tf(self) -> control.TransferFunction:
        """The model without its dead time as a python-control transfer function."""
        import control
        num, den = self.coefficients()
        return control.tf(num, den)

    def to_tf(self, pade_order: int = 1) -> control.TransferFunction:
        """The model as a python-control transfer function.

        Parameters
        ----------
        pade_order : int
            Order (1 to 10) of the Padé approximation replacing the dead time.
            Ignored, but still validated, for models without dead time.

        Returns
        -------
        control.TransferFunction
            Continuous-time, single input and output.
        """
        order = _check_pade_order(pade_order)
        g = self.rational_tf()
        if self.dead_time > 0.0:
            g = g * pade_tf(self.dead_time, order)
        return g

    def frequency_response(self, omega: npt.ArrayLike) -> npt.NDArray[np.complex128]:
        """The exact frequency response ``G(j omega)``, dead time included exactly.

        Parameters
        ----------
        omega : npt.ArrayLike
            Angular frequencies in rad/s (> 0 for the integrating models).

        Returns
        -------
        numpy.ndarray
            Complex values, the shape of ``omega``.
        """
        w = np.asarray(omega, dtype=float)
        s = 1j * w
        num_c, den_c = self.coefficients()
        num = np.polyval(num_c, s)
        den = np.polyval(den_c, s)
        with np.errstate(divide="ignore", invalid="ignore"):
            value = num / den * np.exp(-s * self.dead_time)
        return np.asarray(value, dtype=np.complex128)


@dataclass(frozen=True)
class FirstOrder(ProcessModel):
    """First-order lag ``k / (tau s + 1)``.

    Parameters
    ----------
    k : float
        Static gain (output units per input unit), nonzero.
    tau : float
        Time constant in s, > 0.
    """

    name: ClassVar[str] = "first-order"

    k: float
    tau: float

    def _validate(self) -> None:
        self._set("k", _require_gain("k", self.k, self.name))
        self._set("tau", require_positive("tau", self.tau, "s", f"model {self.name}"))

    @property
    def lags(self) -> tuple[float, ...]:
        return (self.tau,)

    def coefficients(self) -> tuple[list[float], list[float]]:
        return [self.k], [self.tau, 1.0]


@dataclass(frozen=True)
class IntegratingLag(ProcessModel):
    """Integrator with a first-order lag ``k / (s (tau s + 1))``, the paper's eq. (8).

    Parameters
    ----------
    k : float
        Velocity gain (output units per second per input unit), nonzero; for the
        winch, mm/s per V.
    tau : float
        Lag time constant in s, > 0.
    """

    name: ClassVar[str] = "integrating-lag"
    integrating: ClassVar[bool] = True

    k: float
    tau: float

    def _validate(self) -> None:
        self._set("k", _require_gain("k", self.k, self.name))
        self._set("tau", require_positive("tau", self.tau, "s", f"model {self.name}"))

    @property
    def lags(self) -> tuple[float, ...]:
        return (self.tau,)

    def coefficients(self) -> tuple[list[float], list[float]]:
        return [self.k], [self.tau, 1.0, 0.0]


@dataclass(frozen=True)
class FOPDT(ProcessModel):
    """First order plus dead time ``k exp(-theta s) / (tau s + 1)``.

    Parameters
    ----------
    k : float
        Static gain, nonzero.
    tau : float
        Time constant in s, > 0.
    theta : float
        Dead time in s, >= 0.
    """

    name: ClassVar[str] = "fopdt"

    k: float
    tau: float
    theta: float

    def _validate(self) -> None:
        w = f"model {self.name}"
        self._set("k", _require_gain("k", self.k, self.name))
        self._set("tau", require_positive("tau", self.tau, "s", w))
        self._set("theta", require_nonnegative("theta", self.theta, "s", w))

    @property
    def lags(self) -> tuple[float, ...]:
        return (self.tau,)

    def coefficients(self) -> tuple[list[float], list[float]]:
        return [self.k], [self.tau, 1.0]


@dataclass(frozen=True)
class SOPDT(ProcessModel):
    """Second order plus dead time ``k exp(-theta s) / ((tau1 s + 1)(tau2 s + 1))``.

    Parameters
    ----------
    k : float
        Static gain, nonzero.
    tau1, tau2 : float
        Time constants in s, > 0 (either order; :attr:`lags` sorts them).
    theta : float
        Dead time in s, >= 0.
    """

    name: ClassVar[str] = "sopdt"

    k: float
    tau1: float
    tau2: float
    theta: float

    def _validate(self) -> None:
        w = f"model {self.name}"
        self._set("k", _require_gain("k", self.k, self.name))
        self._set("tau1", require_positive("tau1", self.tau1, "s", w))
        self._set("tau2", require_positive("tau2", self.tau2, "s", w))
        self._set("theta", require_nonnegative("theta", self.theta, "s", w))

    @property
    def lags(self) -> tuple[float, ...]:
        return tuple(sorted((self.tau1, self.tau2), reverse=True))

    def coefficients(self) -> tuple[list[float], list[float]]:
        t1, t2 = self.tau1, self.tau2
        return [self.k], [t1 * t2, t1 + t2, 1.0]


@dataclass(frozen=True)
class IntegratorDelay(ProcessModel):
    """Pure integrator with dead time ``k exp(-theta s) / s``.

    Parameters
    ----------
    k : float
        Velocity gain (output units per second per input unit), nonzero.
    theta : float
        Dead time in s, >= 0.
    """

    name: ClassVar[str] = "integrator-delay"
    integrating: ClassVar[bool] = True

    k: float
    theta: float

    def _validate(self) -> None:
        self._set("k", _require_gain("k", self.k, self.name))
        self._set("theta", require_nonnegative("theta", self.theta, "s", f"model {self.name}"))

    def coefficients(self) -> tuple[list[float], list[float]]:
        return [self.k], [1.0, 0.0]


#: The model types by their command-line name.
MODEL_TYPES: Mapping[str, type[ProcessModel]] = {
    cls.name: cls for cls in (FirstOrder, IntegratingLag, FOPDT, SOPDT, IntegratorDelay)
}


def make_model(name: str, **params: Any) -> ProcessModel:
    """Build a model from its name and parameters, with errors fit for a user.

    Parameters
    ----------
    name : str
        One of :data:`MODEL_TYPES` (``"first-order"``, ``"integrating-lag"``,
        ``"fopdt"``, ``"sopdt"``, ``"integrator-delay"``).
    **params : Any
        The model's parameters (see its class); ``None`` values count as missing.

    Returns
    -------
    ProcessModel
        The validated model.

    Raises
    ------
    ParameterError
        Unknown model, unknown or missing parameter, or a value breaking its rule.
    """
    cls = MODEL_TYPES.get(name)
    if cls is None:
        raise ParameterError(
            f"model must be one of {', '.join(MODEL_TYPES)}, got {name!r}"
        )
    names = [f.name for f in dataclasses.fields(cls)]
    given = {key: value for key, value in params.items() if value is not None}
    unknown = sorted(set(given) - set(names))
    if unknown:
        raise ParameterError(
            f"{unknown[0]} is not a parameter of model {name} (parameters: {', '.join(names)})"
        )
    missing = [n for n in names if n not in given]
    if missing:
        raise ParameterError(
            f"model {name} needs parameter {missing[0]} (parameters: {', '.join(names)})"
        )
    return cls(**given)

