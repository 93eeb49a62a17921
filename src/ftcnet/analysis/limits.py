"""What retuning eps alone can do against a resistance fault (the paper's strategy).

The paper accommodates a loss of effectiveness by retuning only the IMC filter constant
``eps`` of the healthy actuators (Fig. 7 steps 5-7, eq. 27). This module computes, on the
linear loops and with python-control, how much of a fault's deviation the best such
``eps`` removes: the relative reduction of the two-loop J of (29). The loops
(:func:`pd_closed_loop`) are the paper's IMC-PD (10) around ``k / (s (tau s + 1))``, as
the nodes run them, without saturation, payload or the synchronisation term (28).
:func:`eps_match` (:class:`EpsMatch`) finds the best constant ``eps_h`` by a bounded
scalar minimisation (scipy's Brent method), :func:`paper_fault_bounds` does it for the
resistance faults of a scenario (``ftcnet bound [SCENARIO] [--json]``), and
:func:`receding_match` / :func:`paper_fault_receding` (:class:`RecedingMatch`) re-choose
the eps every ``period_s`` over ``horizon_s`` as the receding nodes do (``ftcnet bound
--receding``). The closed loops and why no constant eps matches: docs/design.md §7.10.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize_scalar

from ftcnet.actuator.reconfig import LoopModel, predict_loop
from ftcnet.checks import require_finite, require_positive
from ftcnet.errors import ParameterError, ScenarioError
from ftcnet.imc import IntegratingLag
from ftcnet.imc.rules import paper_pd

if TYPE_CHECKING:  # pragma: no cover
    from ftcnet.sim.scenario import Scenario

__all__ = [
    "EpsMatch",
    "RecedingMatch",
    "eps_match",
    "paper_fault_bounds",
    "paper_fault_receding",
    "pd_closed_loop",
    "receding_match",
]


def pd_closed_loop(
    plant: IntegratingLag, design: IntegratingLag, eps_s: float, *, derivative: str = "error"
) -> control.TransferFunction:
    """The closed loop ``y / r`` of the IMC-PD (10) designed on ``design`` around ``plant``.

    Unit feedback, no saturation. ``derivative="error"``: ``u = kp e + kd de/dt`` (the
    nodes' "prefiltered" law, from the prefiltered reference); with ``plant == design``
    the loop is ``1 / (eps s + 1)`` (the cancellation is exact in the coefficients).
    ``derivative="measurement"``: ``u = kp e - kd dy/dt``.

    Parameters
    ----------
    plant : IntegratingLag
        The actuation subsystem the controller acts on, ``k' / (s (tau' s + 1))``.
    design : IntegratingLag
        The model the gains are computed from, ``k / (s (tau s + 1))``.
    eps_s : float
        The IMC filter constant, s, > 0.
    derivative : str
        ``"error"`` or ``"measurement"``.
    """
    if derivative not in ("error", "measurement"):
        raise ParameterError(
            f"derivative must be 'error' or 'measurement', got {derivative!r}"
        )
    gains = paper_pd(design, eps_s)
    # (kd s + kp) k' / (s (tau' s + 1)) closed with unit feedback: the polynomials by
    # hand, since control.feedback keeps the common factor of a perfect model as two
    # near-cancelling roots
    num = [gains.kd * plant.k, gains.kp * plant.k] if derivative == "error" else [
        gains.kp * plant.k]
    den = [plant.tau, 1.0 + gains.kd * plant.k, gains.kp * plant.k]
    return control.tf(num, den)


@dataclass(frozen=True)
class EpsMatch:
    """The best retuning of a healthy loop against a faulty one (:func:`eps_match`).

    Attributes
    ----------
    eps_s : float
        The faulty loop's eps (and the healthy loops' before the retuning), s.
    best_eps_s : float
        The healthy loops' eps that minimises the two-loop J, s.
    J_same_mm : float
        Two-loop J of (29) with the healthy eps unchanged (no reconfiguration), mm.
    J_best_mm : float
        Two-loop J with ``best_eps_s`` (never above ``J_same_mm``), mm.
    label : str
        What was matched (a fault's label).
    """

    eps_s: float
    best_eps_s: float
    J_same_mm: float
    J_best_mm: float
    label: str = ""

    @property
    def reduction_pct(self) -> float:
        """How much the best eps lowers J against no reconfiguration, percent (0 when
        there is no deviation to lower)."""
        return _reduction_pct(self.J_same_mm, self.J_best_mm)

    def to_dict(self) -> dict[str, Any]:
        """The fields and ``reduction_pct``, JSON-ready."""
        return {**dataclasses.asdict(self), "reduction_pct": self.reduction_pct}


def _grid(t_s: ArrayLike, r_mm: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A time grid and the reference on it, checked: 1-D, one length >= 2, finite."""
    t = np.asarray(t_s, dtype=float)
    r = np.asarray(r_mm, dtype=float)
    if t.ndim != 1 or t.size < 2 or r.shape != t.shape:
        raise ParameterError(
            f"t_s and r_mm must be 1-D of the same length >= 2, got {t.shape} and {r.shape}"
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(r))):
        raise ParameterError("t_s and r_mm must be finite (a NaN or inf is in them)")
    return t, r


def _reduction_pct(same_mm: float, left_mm: float) -> float:
    """How much ``left_mm`` is below ``same_mm``, percent (0 with nothing to lower)."""
    return 0.0 if same_mm <= 0.0 else 100.0 * (same_mm - left_mm) / same_mm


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
    design: IntegratingLag | None = None,
    derivative: str = "error",
    label: str = "",
) -> EpsMatch:
    """The best eps of a healthy loop against a faulty one, and the J it leaves.

    The faulty loop is the IMC-PD (10) designed on ``design`` with ``eps_s`` and acting
    on ``faulty``; the healthy loop is the same design with ``eps_h`` acting on
    ``healthy``.
    J is the mean of ``|y_f - y_h|`` over ``window_s`` (eq. 29 for one faulty and any
    number of identical healthy loops).

    Parameters
    ----------
    faulty, healthy : IntegratingLag
        The faulty subsystem as it is now, and a healthy one.
    eps_s : float
        The eps of the faulty loop (unchanged by the paper's strategy), s.
    t_s, r_mm : ArrayLike
        An evenly spaced time grid, s, and the reference on it, mm.
    window_s : tuple[float, float] | None
        ``(start, end)`` of the evaluation, s; ``None`` for the whole grid.
    bounds_s : tuple[float, float]
        The search interval of ``eps_h``, s (both > 0).
    design : IntegratingLag | None
        The model the nodes' gains come from; ``None`` for ``healthy``.
    derivative : str
        The law's derivative, as :func:`pd_closed_loop`.
    label : str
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
    t, r = _grid(t_s, r_mm)
    mask = np.ones(t.size, dtype=bool)
    if window_s is not None:
        w0 = require_finite("window_s[0]", window_s[0], "s")
        w1 = require_finite("window_s[1]", window_s[1], "s")
        mask = (t >= w0) & (t < w1)
        if not mask.any():
            raise ParameterError(f"window_s={window_s!r} holds no point of t_s")
    model = healthy if design is None else design
    y_f = _response(pd_closed_loop(faulty, model, eps, derivative=derivative), t, r)

    def cost(eps_h: float) -> float:
        y_h = _response(pd_closed_loop(healthy, model, eps_h, derivative=derivative), t, r)
        return float(np.mean(np.abs(y_f - y_h)[mask]))

    best = minimize_scalar(cost, bounds=(lo, hi), method="bounded", options={"xatol": 1e-3})
    same = cost(eps)
    best_eps, best_j = float(best.x), float(best.fun)
    if same <= best_j:  # the search's end point is no better than leaving eps alone
        best_eps, best_j = eps, same
    return EpsMatch(
        eps_s=eps, best_eps_s=best_eps, J_same_mm=same, J_best_mm=best_j, label=label
    )


def paper_fault_bounds(scenario: Scenario | str = "paper_fault_paper") -> list[EpsMatch]:
    """:func:`eps_match` for each resistance fault of a scenario, in its window.

    The loops are the scenario's: the faulty actuator's eps, the nodes' design model
    (``model_k_mm_s_v``, ``model_tau_s``), their derivative mode (with the prefilter
    ``ref_filter_s`` on the reference for ``"prefiltered"``), the design winch's
    physics (``WinchParams`` with the scenario's external resistor, no spread) as the
    healthy plant and the same winch with the fault's circuit resistance as the faulty
    one. The faulty loop runs with the fault from the start (the periodic regime the
    scenario's windows measure), over the scenario's duration and control period, and J
    is taken in the window that holds the fault's onset + 5 s (the Table 2 windows
    35-65 s and 100-130 s), or from the onset to the fault's end.

    Parameters
    ----------
    scenario : Scenario | str, optional
        A scenario, or the name or file of one (default ``"paper_fault_paper"``).

    Returns
    -------
    list[EpsMatch]
        One per resistance fault, in the scenario's order.

    Raises
    ------
    ScenarioError
        The scenario has no resistance fault.
    """
    out = []
    for fl in _fault_loops(scenario):
        ref = fl.r
        if fl.spec.derivative == "prefiltered":  # both loops see r / (T_r s + 1)
            ref = _response(control.tf([1.0], [fl.spec.ref_filter_s, 1.0]), fl.t, fl.r) + fl.r[0]
        out.append(eps_match(
            fl.faulty, fl.healthy, fl.spec.eps_s, fl.t, ref, window_s=fl.window,
            design=fl.design, derivative=fl.derivative, label=fl.label,
        ))
    return out


def paper_fault_receding(
    scenario: Scenario | str = "paper_fault_paper",
    *,
    period_s: float | None = None,
    horizon_s: float | None = None,
    preview: bool = False,
    progress: Callable[[str, float, float], object] | None = None,
) -> list[RecedingMatch]:
    """:func:`receding_match` for each resistance fault of a scenario, in its window.

    The loops as :func:`paper_fault_bounds` has them; the eps interval is the nodes'
    (``model_tau_s / noise_ratio`` to ``eps_max_s``, default 8 s), the period and the
    horizon the scenario's ``coordinator.evaluation_period_s`` and ``rho_s`` when it
    repeats as a receding horizon, else 0.25 s and 2.5 s (``paper_fault_paper``'s),
    unless given. ``progress(label, done_s, total_s)`` reports each fault's search
    (:func:`receding_match`).

    Parameters
    ----------
    scenario : Scenario | str, optional
        A scenario, or the name or file of one (default ``"paper_fault_paper"``).
    period_s : float | None, optional
        The period of the eps search, s; None (the default) as said above.
    horizon_s : float | None, optional
        The prediction horizon, s; None (the default) as said above.
    preview : bool, optional
        Predict under the reference itself, not its extrapolation (default False).
    progress : Callable[[str, float, float], object] | None, optional
        Called as ``progress(label, done_s, total_s)``; None (the default): no report.

    Returns
    -------
    list[RecedingMatch]
        One per resistance fault, in the scenario's order.

    Raises
    ------
    ScenarioError
        The scenario has no resistance fault.
    """
    from ftcnet.sim.scenario import load_scenario

    sc = load_scenario(scenario) if isinstance(scenario, str) else scenario
    cc = sc.coordinator
    receding = cc.repeat == "receding"
    per = period_s if period_s is not None else (
        cc.evaluation_period_s if receding and cc.evaluation_period_s else 0.25)
    hor = horizon_s if horizon_s is not None else (cc.rho_s if receding else 2.5)
    out = []
    for fl in _fault_loops(sc):
        spec = fl.spec
        upper = spec.eps_max_s if spec.eps_max_s is not None else 8.0
        out.append(receding_match(
            fl.faulty, fl.healthy, spec.eps_s, fl.t, fl.r, window_s=fl.window,
            period_s=per, horizon_s=hor,
            bounds_s=(spec.model_tau_s / spec.noise_ratio, upper), design=fl.design,
            derivative=fl.derivative, ref_filter_s=spec.ref_filter_s, preview=preview,
            label=fl.label,
            progress=None if progress is None else functools.partial(progress, fl.label),
        ))
    return out


@dataclass(frozen=True)
class _FaultLoops:
    spec: Any  # the faulty actuator's ActuatorSpec
    design: IntegratingLag
    faulty: IntegratingLag
    healthy: IntegratingLag
    t: NDArray[np.float64]
    r: NDArray[np.float64]
    window: tuple[float, float]
    derivative: str
    label: str


def _fault_loops(scenario: Scenario | str) -> list[_FaultLoops]:
    """The linear loops of each resistance fault of a scenario (paper_fault_bounds)."""
    from ftcnet.plant import WinchParams
    from ftcnet.sim.scenario import load_scenario

    sc = load_scenario(scenario) if isinstance(scenario, str) else scenario
    faults = [f for f in sc.faults if f.kind == "resistance"]
    if not faults:
        raise ScenarioError(f"{sc.name}: faults: has no resistance fault to bound")
    winch = WinchParams(external_resistance_ohm=sc.plant.external_resistor_ohm)
    phys = winch.physics()
    t = np.arange(round(sc.duration_s / sc.period_s) + 1, dtype=float) * sc.period_s
    profile = sc.reference.to_profile(sc.duration_s)
    r = np.array([profile.value_mm(x) for x in t.tolist()], dtype=float)
    by_node = {a.node: a for a in sc.actuators}
    out = []
    for f in faults:
        assert f.resistance_ohm is not None  # the schema requires it for "resistance"
        spec = by_node[f.actuator]
        out.append(_FaultLoops(
            spec=spec, design=IntegratingLag(k=spec.model_k_mm_s_v, tau=spec.model_tau_s),
            faulty=dataclasses.replace(phys, resistance_ohm=f.resistance_ohm).model(),
            healthy=phys.model(), t=t, r=r, window=_window_of(sc, f.onset_s, f.end_s),
            derivative="error" if spec.derivative == "prefiltered" else "measurement",
            label=f.label or f"resistance {f.resistance_ohm} ohm",
        ))
    return out


def _window_of(sc: Scenario, onset_s: float, end_s: float | None) -> tuple[float, float]:
    for w in sc.windows:
        if w.start_s <= onset_s + 5.0 < w.end_s:
            return (w.start_s, w.end_s)
    return (onset_s, end_s if end_s is not None else sc.duration_s)


@dataclass(frozen=True)
class RecedingMatch:
    """What re-choosing the healthy loops' eps every period leaves (:func:`receding_match`).

    Attributes
    ----------
    eps_s : float
        The faulty loop's eps (and the healthy loops' with no reconfiguration), s.
    period_s, horizon_s : float
        How often eps is chosen again, and the prediction horizon of each choice, s.
    J_same_mm : float
        Two-loop J of (29) with the healthy eps unchanged, mm.
    J_receding_mm : float
        Two-loop J with the eps chosen every period, mm.
    eps_range_s : tuple[float, float]
        The smallest and largest eps chosen in the window, s.
    preview : bool
        Whether each choice saw the reference ahead (else: extrapolated at its current
        speed, as a node does).
    label : str
        What was matched (a fault's label).
    """

    eps_s: float
    period_s: float
    horizon_s: float
    J_same_mm: float
    J_receding_mm: float
    eps_range_s: tuple[float, float]
    preview: bool = False
    label: str = ""

    @property
    def reduction_pct(self) -> float:
        """How much the varying eps lowers J against no reconfiguration, percent."""
        return _reduction_pct(self.J_same_mm, self.J_receding_mm)

    def to_dict(self) -> dict[str, Any]:
        """The fields and ``reduction_pct``, JSON-ready."""
        d = {**dataclasses.asdict(self), "reduction_pct": self.reduction_pct}
        d["eps_range_s"] = list(self.eps_range_s)
        return d


def _loop(plant: IntegratingLag, design: IntegratingLag, eps_s: float) -> LoopModel:
    gains = paper_pd(design, eps_s)
    return LoopModel(plant.k, plant.tau, 0.0, gains.kp, gains.kd)


def _simulate(
    loop: LoopModel, z: tuple[float, float, float], r: NDArray[np.float64], h: float,
    derivative: str, ref_filter_s: float,
) -> tuple[NDArray[np.float64], tuple[float, float, float]]:
    """The outputs after each period under ``r`` (one value per period) and the last
    state ``(x, v, r_f)``: the nodes' own prediction of their loop
    (:func:`ftcnet.actuator.reconfig.predict_loop`: their law each period, the plant
    exact under a zero-order hold of the voltage), without saturation."""
    if r.size == 0:
        return np.empty(0), z
    pred = predict_loop(
        loop, r_mm=r.tolist(), y0_mm=z[0], v0_mm_s=z[1], rf0_mm=z[2], horizon_s=r.size * h,
        step_s=h, u_max_v=math.inf,
        derivative="prefiltered" if derivative == "error" else "measurement",
        ref_filter_s=ref_filter_s,
    )
    assert pred.final is not None  # predict_loop always gives it
    return np.array(pred.y_mm, dtype=np.float64), pred.final


def receding_match(
    faulty: IntegratingLag,
    healthy: IntegratingLag,
    eps_s: float,
    t_s: ArrayLike,
    r_mm: ArrayLike,
    *,
    window_s: tuple[float, float],
    period_s: float = 0.25,
    horizon_s: float = 2.5,
    bounds_s: tuple[float, float] = (0.2, 8.0),
    design: IntegratingLag | None = None,
    derivative: str = "error",
    ref_filter_s: float = 1.0,
    preview: bool = False,
    label: str = "",
    progress: Callable[[float, float], object] | None = None,
) -> RecedingMatch:
    """The healthy loop's eps chosen again every ``period_s`` against the faulty loop.

    Both loops are the IMC-PD (10) on ``design`` (the healthy one acting on
    ``healthy``, the faulty one on ``faulty`` with ``eps_s`` throughout) as the nodes
    run it on the grid's period, with the reference prefilter ``1 / (T_r s + 1)`` and
    no saturation. From ``window_s[0] - horizon_s`` on, every ``period_s`` the
    healthy eps minimises the mean predicted ``|y_f - y_h|`` over the next
    ``horizon_s`` (scipy's bounded Brent search on ``bounds_s``), both predictions from
    the loops' current state under the reference extrapolated at its current speed
    (``preview``: the reference itself); J of (29) is then taken over ``window_s``.
    ``progress(done_s, total_s)``, if given, is called after every period with the
    simulated seconds searched so far (for a progress display).

    Parameters
    ----------
    faulty, healthy : IntegratingLag
        The faulty subsystem as it is now, and a healthy one.
    eps_s : float
        The eps of the faulty loop, s, > 0.
    t_s, r_mm : ArrayLike
        An evenly spaced time grid, s (at least 2 points), and the reference on it, mm;
        1-D, finite.
    window_s : tuple[float, float]
        ``(start, end)`` of J's evaluation, s; must hold a point of the grid.
    period_s : float, optional
        How often the healthy eps is chosen again, s, > 0 (default 0.25).
    horizon_s : float, optional
        The prediction horizon of each choice, s, > 0 (default 2.5).
    bounds_s : tuple[float, float], optional
        The search interval of the healthy eps, s, ``0 < low < high`` (default
        ``(0.2, 8.0)``).
    design : IntegratingLag | None, optional
        The model the nodes' gains come from; None (the default) for ``healthy``.
    derivative : str, optional
        ``"error"`` (the default) or ``"measurement"``, as :func:`pd_closed_loop`.
    ref_filter_s : float, optional
        The reference prefilter's time constant ``T_r``, s, > 0 (default 1.0).
    preview : bool, optional
        Predict under the reference itself, not its extrapolation (default False).
    label : str, optional
        Carried into the result (default ``""``).
    progress : Callable[[float, float], object] | None, optional
        Called as ``progress(done_s, total_s)`` after every period; None (the default):
        no report.

    Returns
    -------
    RecedingMatch
        The eps chosen over time and the J they leave.

    Raises
    ------
    ParameterError
        A non-positive eps, period, horizon or bound, a bad grid, or a window outside it.
    """
    eps = require_positive("eps_s", eps_s, "s", "receding_match")
    per = require_positive("period_s", period_s, "s", "receding_match")
    hor = require_positive("horizon_s", horizon_s, "s", "receding_match")
    lo = require_positive("bounds_s[0]", bounds_s[0], "s", "receding_match")
    hi = require_positive("bounds_s[1]", bounds_s[1], "s", "receding_match")
    tr = require_positive("ref_filter_s", ref_filter_s, "s", "receding_match")
    if not lo < hi:
        raise ParameterError(f"bounds_s must be increasing, got {bounds_s!r}")
    if derivative not in ("error", "measurement"):
        raise ParameterError(
            f"derivative must be 'error' or 'measurement', got {derivative!r}"
        )
    t, r = _grid(t_s, r_mm)
    h = float(t[1] - t[0])
    mask = (t >= window_s[0]) & (t < window_s[1])
    if not mask.any():
        raise ParameterError(f"window_s={window_s!r} holds no point of t_s")
    model = healthy if design is None else design
    n_per = max(1, round(per / h))
    n_hor = max(1, round(hor / h))
    z0 = (float(r[0]), 0.0, float(r[0]))
    lf, ls = _loop(faulty, model, eps), _loop(healthy, model, eps)

    def sim(loop: LoopModel, z: tuple[float, float, float], rr: NDArray[np.float64]) -> tuple[
            NDArray[np.float64], tuple[float, float, float]]:
        return _simulate(loop, z, rr, h, derivative, tr)

    # y[i] is the output at t[i]: the state after i periods under r[0..i-1]
    y_f = np.concatenate(([r[0]], sim(lf, z0, r[:-1])[0]))
    y_same = np.concatenate(([r[0]], sim(ls, z0, r[:-1])[0]))
    start = int(np.searchsorted(t, window_s[0] - hor))
    last = int(np.flatnonzero(mask)[-1])
    y_h = y_same.copy()
    # the states at `start`: both loops from rest with eps unchanged until then
    zf = sim(lf, z0, r[:start])[1]
    zh = sim(ls, z0, r[:start])[1]
    chosen: list[float] = []
    i = start
    while i < last:
        n = min(n_hor, r.size - 1 - i)
        if preview:
            ahead = r[i:i + n]
        else:
            slope = (r[i] - r[i - 1]) / h if i > 0 else 0.0
            ahead = r[i] + slope * h * np.arange(n)
        pf = sim(lf, zf, ahead)[0]

        def cost(e: float, pf: NDArray[np.float64] = pf, zs: tuple[float, float, float] = zh,
                 ahead: NDArray[np.float64] = ahead) -> float:
            return float(np.mean(np.abs(pf - sim(_loop(healthy, model, e), zs, ahead)[0])))

        best = minimize_scalar(cost, bounds=(lo, hi), method="bounded",
                               options={"xatol": 1e-2})
        e_h = float(best.x)
        if cost(eps) <= float(best.fun):  # no better than leaving eps alone
            e_h = eps
        chosen.append(e_h)
        m = min(n_per, last - i)
        seg, zh = sim(_loop(healthy, model, e_h), zh, r[i:i + m])
        y_h[i + 1:i + m + 1] = seg
        zf = sim(lf, zf, r[i:i + m])[1]
        i += m
        if progress is not None:
            progress((i - start) * h, (last - start) * h)
    same = float(np.mean(np.abs(y_f - y_same)[mask]))
    rec = float(np.mean(np.abs(y_f - y_h)[mask]))
    return RecedingMatch(
        eps_s=eps, period_s=per, horizon_s=hor, J_same_mm=same, J_receding_mm=rec,
        eps_range_s=(min(chosen, default=eps), max(chosen, default=eps)),
        preview=preview, label=label,
    )
