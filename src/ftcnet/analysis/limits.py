"""How far the paper's reconfiguration can go: the best eps of the healthy loops.

The paper accommodates a loss of effectiveness by retuning only the IMC filter constant
``eps`` of the healthy actuators (Fig. 7 steps 5-7, eq. 27). This module computes, on the
linear loops and with python-control, the best that any such ``eps`` can do, so that a
run's J can be read against a bound rather than against hope.

The loops are the paper's IMC-PD (10) around ``k / (s (tau s + 1))`` with the derivative
on the error, no saturation, no payload and no synchronisation term (28):

* healthy, design = plant: ``T_h = 1 / (eps_h s + 1)`` exactly;
* faulty, designed on the nominal ``(k, tau)`` with ``eps`` but acting on
  ``(k', tau')``: ``T_f = (tau s + 1) / (g eps tau' s^2 + (g eps + tau) s + 1)`` with
  ``g = k / k'``.

With ``eps_h = g eps`` the two loops have the same ramp lag, and what is left is
``T_f - T_h = g eps (tau - tau') s^2 / ((...)(g eps s + 1))``: the reference's
acceleration drives it, and no ``eps_h`` removes it. A resistance fault of DESIGN.md §3
changes ``tau`` (``tau`` is proportional to R) and leaves ``k`` (``k = 1/Ke`` without
friction), so ``g = 1`` and the whole mismatch is of that kind. :func:`eps_match` finds
the best ``eps_h`` by a bounded scalar minimisation of the two-loop J of (29) (scipy's
Brent method, the golden-section search with parabolic steps), and
:func:`paper_fault_bounds` does it for the resistance faults of a shipped scenario::

    python -m ftcnet.analysis.limits [scenario]
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize_scalar

from ftcnet.checks import require_finite, require_positive
from ftcnet.errors import ParameterError, ScenarioError
from ftcnet.imc import IntegratingLag
from ftcnet.imc.rules import paper_pd

if TYPE_CHECKING:  # pragma: no cover
    from ftcnet.sim.scenario import Scenario

__all__ = ["EpsMatch", "eps_match", "main", "paper_fault_bounds", "pd_closed_loop"]


def pd_closed_loop(
    plant: IntegratingLag, design: IntegratingLag, eps_s: float
) -> control.TransferFunction:
    """The closed loop ``y / r`` of the IMC-PD (10) designed on ``design`` around ``plant``.

    Derivative on the error, unit feedback, no saturation. With ``plant == design`` it
    is ``1 / (eps s + 1)`` (cancellation of the plant pole, exact in the coefficients).

    Parameters
    ----------
    plant:
        The actuation subsystem the controller acts on, ``k' / (s (tau' s + 1))``.
    design:
        The model the gains are computed from, ``k / (s (tau s + 1))``.
    eps_s:
        The IMC filter constant, s, > 0.
    """
    gains = paper_pd(design, eps_s)
    # (kd s + kp) k' / (s (tau' s + 1)) closed with unit feedback: the polynomials by
    # hand, since control.feedback keeps the common factor of a perfect model as two
    # near-cancelling roots
    num = [gains.kd * plant.k, gains.kp * plant.k]
    den = [plant.tau, 1.0 + gains.kd * plant.k, gains.kp * plant.k]
    return control.tf(num, den)


@dataclass(frozen=True)
class EpsMatch:
    """The best retuning of a healthy loop against a faulty one (:func:`eps_match`).

    Attributes
    ----------
    eps_s:
        The faulty loop's eps (and the healthy loops' before the retuning), s.
    best_eps_s:
        The healthy loops' eps that minimises the two-loop J, s.
    J_same_mm:
        Two-loop J of (29) with the healthy eps unchanged (no reconfiguration), mm.
    J_best_mm:
        Two-loop J with ``best_eps_s``: the floor of the paper's strategy, mm.
    label:
        What was matched (a fault's label).
    """

    eps_s: float
    best_eps_s: float
    J_same_mm: float
    J_best_mm: float
    label: str = ""

    @property
    def reduction_pct(self) -> float:
        """How much the best eps lowers J against no reconfiguration, percent."""
        return 100.0 * (self.J_same_mm - self.J_best_mm) / self.J_same_mm

    def to_dict(self) -> dict[str, Any]:
        """The fields and ``reduction_pct``, JSON-ready."""
        return {**dataclasses.asdict(self), "reduction_pct": self.reduction_pct}


def _response(
    loop: control.TransferFunction, t: NDArray[np.float64], r: NDArray[np.float64]
) -> NDArray[np.float64]:
    # deviations from the first reference value, the loops at rest there
    out = control.forced_response(loop, t, r - r[0]).outputs
    return np.asarray(out, dtype=float)


def eps_match(
    faulty: IntegratingLag,
    healthy: IntegratingLag,
    eps_s: float,
    t_s: ArrayLike,
    r_mm: ArrayLike,
    *,
    window_s: tuple[float, float] | None = None,
    bounds_s: tuple[float, float] = (0.2, 20.0),
    label: str = "",
) -> EpsMatch:
    """The best eps of a healthy loop against a faulty one, and the J it leaves.

    The faulty loop is the IMC-PD (10) designed on ``healthy`` with ``eps_s`` and acting
    on ``faulty``; the healthy loop is the same design with ``eps_h`` on its own model.
    J is the mean of ``|y_f - y_h|`` over ``window_s`` (eq. 29 for one faulty and any
    number of identical healthy loops).

    Parameters
    ----------
    faulty, healthy:
        The faulty subsystem as it is now, and the nominal model (the design of both).
    eps_s:
        The eps of the faulty loop (unchanged by the paper's strategy), s.
    t_s, r_mm:
        An evenly spaced time grid, s, and the reference on it, mm.
    window_s:
        ``(start, end)`` of the evaluation, s; ``None`` for the whole grid.
    bounds_s:
        The search interval of ``eps_h``, s (both > 0).
    label:
        Carried into the result.

    Raises
    ------
    ParameterError
        A non-positive eps or bound, a grid of fewer than 2 points, mismatched lengths,
        a NaN, or an empty window.
    """
    eps = require_positive("eps_s", eps_s, "s", "eps_match")
    lo = require_positive("bounds_s[0]", bounds_s[0], "s", "eps_match")
    hi = require_positive("bounds_s[1]", bounds_s[1], "s", "eps_match")
    if not lo < hi:
        raise ParameterError(f"bounds_s must be increasing, got {bounds_s!r}")
    t = np.asarray(t_s, dtype=float)
    r = np.asarray(r_mm, dtype=float)
    if t.ndim != 1 or t.size < 2 or r.shape != t.shape:
        raise ParameterError(
            f"t_s and r_mm must be 1-D of the same length >= 2, got {t.shape} and {r.shape}"
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(r))):
        raise ParameterError("t_s and r_mm must be finite (a NaN or inf is in them)")
    mask = np.ones(t.size, dtype=bool)
    if window_s is not None:
        w0 = require_finite("window_s[0]", window_s[0], "s")
        w1 = require_finite("window_s[1]", window_s[1], "s")
        mask = (t >= w0) & (t < w1)
        if not mask.any():
            raise ParameterError(f"window_s={window_s!r} holds no point of t_s")
    y_f = _response(pd_closed_loop(faulty, healthy, eps), t, r)

    def cost(eps_h: float) -> float:
        y_h = _response(pd_closed_loop(healthy, healthy, eps_h), t, r)
        return float(np.mean(np.abs(y_f - y_h)[mask]))

    best = minimize_scalar(cost, bounds=(lo, hi), method="bounded", options={"xatol": 1e-3})
    return EpsMatch(
        eps_s=eps,
        best_eps_s=float(best.x),
        J_same_mm=cost(eps),
        J_best_mm=float(best.fun),
        label=label,
    )


def paper_fault_bounds(scenario: Scenario | str = "paper_fault_paper") -> list[EpsMatch]:
    """:func:`eps_match` for each resistance fault of a scenario, in its window.

    The nominal model is the design winch's (``WinchParams`` with the scenario's
    external resistor, no spread); the faulty one is the same winch with the fault's
    circuit resistance. The faulty loop runs with the fault from the start (the periodic
    regime the scenario's windows measure), over the scenario's duration and control
    period, and J is taken in the window that holds the fault's onset + 5 s (the Table 2
    windows 35-65 s and 100-130 s), or from the onset to the fault's end.
    """
    from ftcnet.plant import WinchParams
    from ftcnet.sim.scenario import load_scenario

    sc = load_scenario(scenario) if isinstance(scenario, str) else scenario
    faults = [f for f in sc.faults if f.kind == "resistance"]
    if not faults:
        raise ScenarioError(f"{sc.name}: faults: has no resistance fault to bound")
    winch = WinchParams(external_resistance_ohm=sc.plant.external_resistor_ohm)
    phys = winch.physics()
    nominal = phys.model()
    t = np.arange(round(sc.duration_s / sc.period_s) + 1, dtype=float) * sc.period_s
    profile = sc.reference.to_profile(sc.duration_s)
    r = np.array([profile.value_mm(x) for x in t.tolist()], dtype=float)
    out = []
    for f in faults:
        assert f.resistance_ohm is not None  # the schema requires it for "resistance"
        faulty = dataclasses.replace(phys, resistance_ohm=f.resistance_ohm).model()
        window = _window_of(sc, f.onset_s, f.end_s)
        eps = sc.actuators[f.actuator - 1].eps_s
        label = f.label or f"resistance {f.resistance_ohm} ohm"
        out.append(eps_match(faulty, nominal, eps, t, r, window_s=window, label=label))
    return out


def _window_of(sc: Scenario, onset_s: float, end_s: float | None) -> tuple[float, float]:
    for w in sc.windows:
        if w.start_s <= onset_s + 5.0 < w.end_s:
            return (w.start_s, w.end_s)
    return (onset_s, end_s if end_s is not None else sc.duration_s)


def main(argv: Sequence[str] | None = None) -> int:
    """Print the bounds of :func:`paper_fault_bounds` for a scenario (default the paper's)."""
    args = list(sys.argv[1:] if argv is None else argv)
    name = args[0] if args else "paper_fault_paper"
    for m in paper_fault_bounds(name):
        print(
            f"{m.label}: J {m.J_same_mm:.2f} mm with eps {m.eps_s:g} s unchanged; "
            f"best eps of the healthy loops {m.best_eps_s:.3f} s leaves J "
            f"{m.J_best_mm:.2f} mm ({m.reduction_pct:.1f} % lower)"
        )
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
