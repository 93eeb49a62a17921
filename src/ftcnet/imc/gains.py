"""PID gains with their form stated, and conversion between the forms.

Three forms of the same PID controller are in common use (Åström and Hägglund,
*Advanced PID Control*, ISA 2006, ch. 3): parallel ``C(s) = kp + ki / s + kd s``;
ideal (ISA, "standard") ``C(s) = Kc (1 + 1 / (tau_i s) + tau_d s)``; series
(interacting, "cascade") ``C(s) = Kc' (1 + 1 / (tau_i' s)) (1 + tau_d' s)``.
:class:`PIDGains` always stores the parallel coefficients ``kp``, ``ki``, ``kd``, so
``u = kp e + ki integral(e) + kd de/dt`` holds whatever the form; ``form`` states the
form in which the rule publishes its settings, and :attr:`PIDGains.kc`,
:attr:`PIDGains.tau_i`, :attr:`PIDGains.tau_d` report the settings in that form.
:meth:`PIDGains.to_form` converts. ``tau_f`` is the time constant of an optional
first-order filter in series with the whole controller (the "PID with filter" rows of
Rivera, Morari and Skogestad, 1986).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from ftcnet.checks import require_finite, require_nonnegative
from ftcnet.errors import ConfigurationError, ParameterError

if TYPE_CHECKING:
    import control

__all__ = ["FORMS", "Form", "PIDGains"]

Form = Literal["parallel", "ideal", "series"]

#: The forms :class:`PIDGains` knows.
FORMS: tuple[str, ...] = ("parallel", "ideal", "series")


def _check_form(form: object) -> Form:
    if form not in FORMS:
        raise ParameterError(f"form must be one of {', '.join(FORMS)}, got {form!r}")
    return form  # type: ignore[return-value]


def _form_settings(form: str, kc: float, tau_i: float, tau_d: float) -> tuple[float, float, float]:
    """Validated ``(Kc, tau_i, tau_d)`` of the ideal or series form (``Kc != 0``)."""
    kc = require_finite("kc", kc)
    if kc == 0.0:
        raise ParameterError(f"kc must be != 0 in the {form} form, got 0.0")
    return kc, _require_tau_i(tau_i), require_nonnegative("tau_d", tau_d, "s")


@dataclass(frozen=True)
class PIDGains:
    """A PID controller, its parallel coefficients and the form it is published in.

    Parameters
    ----------
    kp : float
        Proportional gain (parallel form).
    ki : float
        Integral gain in 1/s (parallel form); 0 for P and PD.
    kd : float
        Derivative gain in s (parallel form); 0 for P and PI.
    form : Form
        ``"parallel"``, ``"ideal"`` or ``"series"``: the form of :attr:`kc`,
        :attr:`tau_i`, :attr:`tau_d`.
    rule : str
        The tuning rule that produced the gains, with its source.
    tau_f : float
        Time constant in s of a first-order filter ``1 / (tau_f s + 1)`` in series with
        the whole controller; 0 for none.
    """

    kp: float
    ki: float
    kd: float
    form: Form = "parallel"
    rule: str = ""
    tau_f: float = 0.0

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd"):
            object.__setattr__(self, name, require_finite(name, getattr(self, name)))
        object.__setattr__(self, "tau_f", require_nonnegative("tau_f", self.tau_f, "s"))
        _check_form(self.form)
        if not isinstance(self.rule, str):
            raise ParameterError(f"rule must be a string, got {self.rule!r}")
        if self.kp == 0.0 and self.ki == 0.0 and self.kd == 0.0:
            raise ParameterError("kp, ki and kd must not all be 0, got kp=ki=kd=0")

    # -- construction from the other forms ----------------------------------------------
    @classmethod
    def from_ideal(
        cls, kc: float, tau_i: float = math.inf, tau_d: float = 0.0, *, rule: str = "",
        tau_f: float = 0.0,
    ) -> PIDGains:
        """Gains from ideal-form settings ``Kc (1 + 1/(tau_i s) + tau_d s)``.

        ``tau_i = inf`` means no integral action.

        Parameters
        ----------
        kc : float
            ``Kc``, finite and != 0.
        tau_i : float, optional
            The integral time, s, > 0 (default inf: none).
        tau_d : float, optional
            The derivative time, s, >= 0 (default 0.0).
        rule : str, optional
            The rule's name (default ``""``).
        tau_f : float, optional
            The series filter's time constant, s (default 0.0: none).

        Returns
        -------
        PIDGains
            The gains, ``form="ideal"``.

        Raises
        ------
        ParameterError
            A setting out of its range.
        """
        kc, ti, td = _form_settings("ideal", kc, tau_i, tau_d)
        ki = 0.0 if math.isinf(ti) else kc / ti
        return cls(kp=kc, ki=ki, kd=kc * td, form="ideal", rule=rule, tau_f=tau_f)

    @classmethod
    def from_series(
        cls, kc: float, tau_i: float = math.inf, tau_d: float = 0.0, *, rule: str = "",
        tau_f: float = 0.0,
    ) -> PIDGains:
        """Gains from series-form settings ``Kc (1 + 1/(tau_i s)) (1 + tau_d s)``.

        ``tau_i = inf`` means no integral action.

        Parameters
        ----------
        kc : float
            ``Kc``, finite and != 0.
        tau_i : float, optional
            The integral time, s, > 0 (default inf: none).
        tau_d : float, optional
            The derivative time, s, >= 0 (default 0.0).
        rule : str, optional
            The rule's name (default ``""``).
        tau_f : float, optional
            The series filter's time constant, s (default 0.0: none).

        Returns
        -------
        PIDGains
            The gains, ``form="series"``.

        Raises
        ------
        ParameterError
            A setting out of its range.
        """
        kc, ti, td = _form_settings("series", kc, tau_i, tau_d)
        if math.isinf(ti):
            kp, ki = kc, 0.0
        else:
            kp, ki = kc * (1.0 + td / ti), kc / ti
        return cls(kp=kp, ki=ki, kd=kc * td, form="series", rule=rule, tau_f=tau_f)

    # -- the settings in the stated form --------------------------------------------------
    def settings(self) -> tuple[float, float, float]:
        """``(Kc, tau_i, tau_d)`` in :attr:`form` (``(kp, ki, kd)`` when parallel).

        Raises
        ------
        ConfigurationError
            When the controller has no such representation (ideal and series need
            ``kp != 0``; series also needs ``tau_i >= 4 tau_d`` in the ideal settings).
        """
        if self.form == "parallel":
            return (self.kp, self.ki, self.kd)
        if self.kp == 0.0:
            raise ConfigurationError(
                f"the {self.form} form needs kp != 0, got kp=0.0 (ki={self.ki}, kd={self.kd})"
            )
        kc = self.kp
        ti = math.inf if self.ki == 0.0 else self.kp / self.ki
        td = self.kd / self.kp
        if self.form == "ideal" or td == 0.0 or math.isinf(ti):
            return (kc, ti, td)
        ratio = 4.0 * td / ti
        if ratio > 1.0 or ti < 0.0:
            raise ConfigurationError(
                "the series form needs tau_i >= 4 tau_d (ideal settings), got "
                f"tau_i={ti!r} s, tau_d={td!r} s"
            )
        root = math.sqrt(1.0 - ratio)
        return (kc * (1.0 + root) / 2.0, ti * (1.0 + root) / 2.0, ti * (1.0 - root) / 2.0)

    @property
    def kc(self) -> float:
        """Controller gain ``Kc`` of :attr:`form` (``kp`` when parallel)."""
        return self.settings()[0]

    @property
    def tau_i(self) -> float:
        """Integral time in s of :attr:`form` (``inf`` without integral action).

        For the parallel form it is ``kp / ki``, the ideal-form integral time.
        """
        if self.form == "parallel":
            return math.inf if self.ki == 0.0 else self.kp / self.ki
        return self.settings()[1]

    @property
    def tau_d(self) -> float:
        """Derivative time in s of :attr:`form` (``kd / kp`` when parallel)."""
        if self.form == "parallel":
            if self.kp == 0.0:
                raise ConfigurationError("tau_d = kd / kp needs kp != 0, got kp=0.0")
            return self.kd / self.kp
        return self.settings()[2]

    def to_form(self, form: Form) -> PIDGains:
        """The same controller reported in another form (checked to exist there).

        Parameters
        ----------
        form : Form
            ``"parallel"``, ``"ideal"`` or ``"series"``.

        Returns
        -------
        PIDGains
            The gains in that form.

        Raises
        ------
        ParameterError
            An unknown form.
        ConfigurationError
            The controller has no representation in it (:meth:`settings`).
        """
        target = PIDGains(self.kp, self.ki, self.kd, _check_form(form), self.rule, self.tau_f)
        target.settings()
        return target

    # -- the controller as a transfer function ---------------------------------------------
    def to_tf(self) -> control.TransferFunction:
        """The controller ``(kd s^2 + kp s + ki) / (s (tau_f s + 1))``, cancelled.

        A PD without filter is improper (``kd s + kp``); python-control keeps it as a
        transfer function, usable in ``control.feedback`` with a strictly proper plant.
        """
        import control
        if self.ki == 0.0:
            num = [self.kd, self.kp] if self.kd != 0.0 else [self.kp]
            den = [self.tau_f, 1.0] if self.tau_f > 0.0 else [1.0]
        else:
            num = [self.kd, self.kp, self.ki]
            den = [self.tau_f, 1.0, 0.0] if self.tau_f > 0.0 else [1.0, 0.0]
        return control.tf(num, den)

    def as_dict(self) -> dict[str, object]:
        """The gains for JSON: parallel coefficients, form, settings in that form, rule."""
        out: dict[str, object] = {
            "kp": self.kp, "ki": self.ki, "kd": self.kd, "form": self.form,
            "rule": self.rule,
        }
        if self.form != "parallel":
            kc, ti, td = self.settings()
            out.update(kc=kc, tau_i_s=None if math.isinf(ti) else ti, tau_d_s=td)
        if self.tau_f > 0.0:
            out["tau_f_s"] = self.tau_f
        return out


def _require_tau_i(tau_i: object) -> float:
    if isinstance(tau_i, bool) or not isinstance(tau_i, int | float) or math.isnan(tau_i):
        raise ParameterError(f"tau_i must be > 0 s or inf, got {tau_i!r}")
    if tau_i <= 0.0:
        raise ParameterError(f"tau_i must be > 0 s or inf, got {float(tau_i)!r}")
    return float(tau_i)
