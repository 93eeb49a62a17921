"""Closed-loop analysis of a design: step response, IAE, overshoot, settling time.

The loop is the unity-feedback loop ``T = G C / (1 + G C)`` of a process model (dead
time by Padé) and a controller given as :class:`~ftcnet.imc.gains.PIDGains` or as a
python-control transfer function; the step response comes from
``control.step_response`` on a time grid long enough for the slowest closed-loop pole
to decay.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ftcnet.checks import require_in_range, require_positive
from ftcnet.errors import ParameterError, TuningError
from ftcnet.imc.gains import PIDGains
from ftcnet.imc.models import ProcessModel

if TYPE_CHECKING:
    import control

__all__ = ["StepMetrics", "closed_loop", "step_metrics"]


@dataclass(frozen=True)
class StepMetrics:
    """Figures of the closed-loop response to a unit reference step.

    Attributes
    ----------
    iae : float
        Integral of the absolute error ``|1 - y(t)|`` in s (over the simulated horizon).
    overshoot_pct : float
        ``100 (max y - y_final) / y_final``, 0 when ``y`` never exceeds ``y_final``.
    settling_time_s : float
        The last time ``|y - y_final|`` exceeds ``band * |y_final|``.
    rise_time_s : float
        Time from 10 % to 90 % of ``y_final``.
    final_value : float
        ``y_final``, the static gain of the closed loop.
    peak : float
        ``max y``.
    t_final_s : float
        The simulated horizon.
    """

    iae: float
    overshoot_pct: float
    settling_time_s: float
    rise_time_s: float
    final_value: float
    peak: float
    t_final_s: float

    def as_dict(self) -> dict[str, float | None]:
        """The figures for JSON (``None`` for a figure that is not finite)."""
        out = {
            "iae_s": self.iae, "overshoot_pct": self.overshoot_pct,
            "settling_time_s": self.settling_time_s, "rise_time_s": self.rise_time_s,
            "final_value": self.final_value, "peak": self.peak, "t_final_s": self.t_final_s,
        }
        return {k: (v if math.isfinite(v) else None) for k, v in out.items()}


def closed_loop(
    plant: ProcessModel | control.TransferFunction,
    controller: PIDGains | control.TransferFunction,
    *,
    pade_order: int = 1,
) -> control.TransferFunction:
    """The complementary sensitivity ``G C / (1 + G C)`` with unity feedback.

    Parameters
    ----------
    plant : ProcessModel | control.TransferFunction
        A process model (dead time by a Padé approximation of ``pade_order``) or a
        transfer function.
    controller : PIDGains | control.TransferFunction
        PID gains (``to_tf``) or a transfer function (an improper PD is accepted when
        the loop is proper).
    pade_order : int
        Order of the Padé approximation of the dead time.

    Returns
    -------
    control.TransferFunction
        Reduced by ``control.minreal``.
    """
    import control
    if isinstance(plant, ProcessModel):
        g = plant.to_tf(pade_order=pade_order)
    elif isinstance(plant, control.TransferFunction):
        g = plant
    else:
        raise ParameterError(
            f"plant must be a process model or control.TransferFunction, got "
            f"{type(plant).__name__}"
        )
    if isinstance(controller, PIDGains):
        c = controller.to_tf()
    elif isinstance(controller, control.TransferFunction):
        c = controller
    else:
        raise ParameterError(
            f"controller must be PIDGains or control.TransferFunction, got "
            f"{type(controller).__name__}"
        )
    loop = g * c
    num = np.asarray(loop.num[0][0], dtype=float)
    den = np.asarray(loop.den[0][0], dtype=float)
    num = np.trim_zeros(num, "f")
    den = np.trim_zeros(den, "f")
    if num.size > den.size:
        raise ParameterError("the loop G C is improper: the closed loop has no step response")
    t = control.tf(num.tolist(), np.polyadd(den, num).tolist())
    return control.minreal(t, verbose=False)


def step_metrics(
    system: control.TransferFunction,
    *,
    t_final_s: float | None = None,
    points: int = 5001,
    band: float = 0.02,
) -> StepMetrics:
    """Step-response figures of a stable closed loop.

    Parameters
    ----------
    system : control.TransferFunction
        The closed loop (reference to output), stable and proper.
    t_final_s : float | None
        Horizon in s; by default ``15 / min |Re p|`` over its poles (the slowest mode
        decays by ``e^-15``).
    points : int
        Points of the time grid (>= 101), raised (up to 200 001) so that the fastest
        pole has 20 samples per time constant; the IAE is integrated by the
        trapezoidal rule.
    band : float
        Settling band as a fraction of the final value, in (0, 0.5).

    Returns
    -------
    StepMetrics

    Raises
    ------
    TuningError
        If the closed loop is not stable.
    """
    import control
    if not isinstance(system, control.TransferFunction):
        raise ParameterError(f"system must be a control.TransferFunction, got {system!r}")
    if isinstance(points, bool) or not isinstance(points, int) or points < 101:
        raise ParameterError(f"points must be an integer >= 101, got {points!r}")
    b = require_in_range("band", band, 0.0, 0.5, low_open=True, high_open=True)
    poles = np.atleast_1d(system.poles())
    if poles.size and np.any(poles.real >= 0.0):
        raise TuningError(
            "the closed loop is not stable: pole "
            f"{poles[poles.real >= 0][0]:.4g} in the closed right half-plane"
        )
    if t_final_s is None:
        slowest = float(np.min(-poles.real)) if poles.size else 1.0
        horizon = 15.0 / slowest
    else:
        horizon = require_positive("t_final_s", t_final_s, "s")
    if poles.size:
        # resolve the fastest mode with >= 20 samples per time constant (capped)
        fastest = float(np.max(np.abs(poles)))
        samples = 20.0 * horizon * fastest
        if not (math.isfinite(horizon) and math.isfinite(samples)):
            raise TuningError(
                f"the closed loop's time scales (poles from {np.min(np.abs(poles)):.3g} to "
                f"{fastest:.3g} rad/s) exceed floating point: no step figures"
            )
        points = int(min(max(points, math.ceil(samples) + 1), 200_001))
    t = np.linspace(0.0, horizon, points)
    with np.errstate(all="ignore"):  # a failure is the non-finite response below
        resp = control.step_response(system, T=t)
    y = np.asarray(resp.outputs, dtype=float).reshape(t.shape)
    if not np.all(np.isfinite(y)):
        raise TuningError(
            "the closed loop's step response is not finite in floating point (time "
            f"scales over {horizon:.3g} s): no step figures"
        )
    y_final = float(np.real(control.dcgain(system)))
    return _metrics(t, y, y_final, b, horizon)


def _metrics(t: npt.NDArray[np.float64], y: npt.NDArray[np.float64], y_final: float,
             band: float, horizon: float) -> StepMetrics:
    err = np.abs(1.0 - y)
    iae = float(np.sum(0.5 * (err[1:] + err[:-1]) * np.diff(t)))
    peak = float(np.max(y))
    if y_final == 0.0 or not math.isfinite(y_final):
        raise TuningError(f"the closed loop has static gain {y_final!r}: no step figures")
    overshoot = max(0.0, 100.0 * (peak - y_final) / abs(y_final))
    outside = np.flatnonzero(np.abs(y - y_final) > band * abs(y_final))
    settling = float(t[outside[-1] + 1]) if outside.size and outside[-1] + 1 < t.size else (
        float(t[-1]) if outside.size else 0.0
    )
    frac = y / y_final
    i10 = np.flatnonzero(frac >= 0.1)
    i90 = np.flatnonzero(frac >= 0.9)
    rise = float(t[i90[0]] - t[i10[0]]) if i10.size and i90.size else math.inf
    return StepMetrics(
        iae=iae, overshoot_pct=overshoot, settling_time_s=settling, rise_time_s=rise,
        final_value=y_final, peak=peak, t_final_s=horizon,
    )
