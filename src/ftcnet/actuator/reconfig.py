"""The reconfiguration module: retuning of the IMC filter constant.

- :func:`golden_section` minimises a unimodal function on a closed interval, never
  evaluating outside it (why not scipy's: docs/design.md §7.4).
- :func:`predict_loop` simulates one closed loop (the node's IMC-PD law, exact ZOH
  discretisation of ``k/(s(tau s+1))`` plus a speed offset, saturation) over a horizon.
- :func:`retune_cost` is ``J(eps_k)`` of eq. (27) by prediction (docs/design.md §7.4):
  ``w1 |E_k - E_j| + w2 mean|y_k - y_j|`` over the horizon rho, the healthy loop under
  the candidate eps, the faulty loop with node j's identified ``(k, tau)`` and its eps
  in use, both from their current outputs under the current reference.
- :func:`solve_eps` runs the golden-section search of Fig. 7 step 5 on it.
- :func:`local_retune` is the local strategy: gains from the node's own identified
  model, if the prediction says the loop keeps its authority (no saturation).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Final

from ftcnet.actuator.controller import imc_pd_gains, retune_gains
from ftcnet.checks import require_finite, require_positive
from ftcnet.errors import ReconfigurationError

__all__ = [
    "Bumpless",
    "GoldenResult",
    "LoopModel",
    "Prediction",
    "golden_section",
    "local_retune",
    "predict_loop",
    "retune_cost",
    "solve_eps",
]

_INVPHI: Final = (math.sqrt(5.0) - 1.0) / 2.0  # 1/phi = 0.618...


@dataclass(frozen=True, slots=True)
class GoldenResult:
    """Result of :func:`golden_section`: the minimiser, its value, evaluations,
    iterations, and the spread (largest minus smallest value seen: 0 for a flat cost)."""

    x: float
    fun: float
    nfev: int
    nit: int
    spread: float = 0.0


def golden_section(
    f: Callable[[float], float],
    lower: float,
    upper: float,
    *,
    xtol: float = 1e-4,
    maxiter: int = 200,
) -> GoldenResult:
    """Minimise ``f`` on ``[lower, upper]`` by golden-section search.

    Every evaluation lies in the closed interval. The bracket shrinks by 1/phi per
    iteration, one new evaluation each, until it is shorter than ``xtol``; the ends are
    evaluated too, and the best point seen is returned (so a minimum at an end of the
    interval, as for a monotonic cost, is found exactly).

    Parameters
    ----------
    f : Callable[[float], float]
        The cost; must return a finite float.
    lower, upper : float
        The interval, ``lower < upper`` (finite).
    xtol : float
        Absolute tolerance on the minimiser (> 0).
    maxiter : int
        Iteration bound.

    Raises
    ------
    ReconfigurationError
        The interval is empty or the cost is not finite.
    """
    a = require_finite("lower", lower)
    b = require_finite("upper", upper)
    tol = require_positive("xtol", xtol)
    if not a < b:
        raise ReconfigurationError(f"golden_section needs lower < upper, got [{a!r}, {b!r}]")
    nfev = 0
    worst = -math.inf

    def ev(x: float) -> float:
        nonlocal nfev, worst
        nfev += 1
        fx = f(x)
        if not math.isfinite(fx):
            raise ReconfigurationError(f"the cost is not finite at {x!r}: {fx!r}")
        if fx > worst:
            worst = fx
        return fx

    best_x, best_f = a, ev(a)
    fb = ev(b)
    if fb < best_f:
        best_x, best_f = b, fb
    c = b - _INVPHI * (b - a)
    d = a + _INVPHI * (b - a)
    fc, fd = ev(c), ev(d)
    nit = 0
    while b - a > tol and nit < maxiter:
        nit += 1
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - _INVPHI * (b - a)
            fc = ev(c)
        else:
            a, c, fc = c, d, fd
            d = a + _INVPHI * (b - a)
            fd = ev(d)
    for x, fx in ((c, fc), (d, fd)):
        if fx < best_f:
            best_x, best_f = x, fx
    return GoldenResult(best_x, best_f, nfev, nit, worst - best_f)


@dataclass(frozen=True, slots=True)
class LoopModel:
    """One closed loop for :func:`predict_loop`.

    ``k`` (mm/s per V), ``tau_s`` and the speed offset ``c_mm_s`` of the plant; the
    law's gains ``kp`` (V/mm), ``kd`` (V s/mm).
    """

    k: float
    tau_s: float
    c_mm_s: float
    kp: float
    kd: float


@dataclass(frozen=True, slots=True)
class Prediction:
    """Predicted outputs (mm, one per step after the start), the performance index over
    the horizon (mm s), the largest unsaturated voltage magnitude (V), and the loop's
    state ``(x, v, r_f)`` after the last step (None for a prediction made elsewhere)."""

    y_mm: list[float]
    e_index_mm_s: float
    u_peak_v: float
    final: tuple[float, float, float] | None = None


@dataclass(frozen=True, slots=True)
class Bumpless:
    """A controller's bumpless-transfer state for :func:`retune_cost`.

    Its offset ``offset_v`` and gains ``kp``, ``kd`` now, the last error ``e_mm`` and
    its derivative ``de_mm_s``, and the offset's decay per prediction step. New gains
    leave the offset ``offset_v + (kp - kp') e + (kd - kd') de``
    (:meth:`ftcnet.actuator.controller.LocalController.set_gains`).
    """

    offset_v: float
    kp: float
    kd: float
    e_mm: float
    de_mm_s: float
    decay: float

    def offset_after(self, kp: float, kd: float) -> float:
        """The offset just after a change to ``(kp, kd)``, V.

        Parameters
        ----------
        kp : float
            The new proportional gain, V/mm.
        kd : float
            The new derivative gain, V s/mm.

        Returns
        -------
        float
            The offset, V.
        """
        return self.offset_v + (self.kp - kp) * self.e_mm + (self.kd - kd) * self.de_mm_s


def predict_loop(
    loop: LoopModel,
    *,
    r_mm: float | Sequence[float],
    y0_mm: float,
    v0_mm_s: float,
    rf0_mm: float,
    horizon_s: float,
    step_s: float,
    u_max_v: float,
    derivative: str,
    ref_filter_s: float,
    offset_v: float = 0.0,
    offset_decay: float = 1.0,
) -> Prediction:
    """Simulate the IMC-PD loop over the horizon.

    ``r_mm`` is a constant reference (the horizon sets the number of steps) or one
    reference value per step (its length sets it). The plant is advanced exactly under
    a zero-order hold of length ``step_s``: with ``a = exp(-h/tau)`` and ``s = k u + c``,
    ``v' = a v + (1 - a) s`` and ``x' = x + s h + (v - s) tau (1 - a)``. The law is the controller's
    (:class:`ftcnet.actuator.controller.LocalController`) without the peers' term;
    ``offset_v`` is its bumpless-transfer offset at the start, multiplied by
    ``offset_decay`` every step (``exp(-step_s / bumpless_s)``).

    Parameters
    ----------
    loop : LoopModel
        The plant and the gains.
    r_mm : float | Sequence[float]
        The reference, mm: a constant, or one value per step (at least one).
    y0_mm : float
        The output at the start, mm.
    v0_mm_s : float
        The rope speed at the start, mm/s.
    rf0_mm : float
        The prefiltered reference at the start, mm (``"prefiltered"`` only).
    horizon_s : float
        The horizon, s (with a constant reference: ``round(horizon_s / step_s)`` steps,
        at least one).
    step_s : float
        The step, s, > 0.
    u_max_v : float
        The voltage limit, V: the law's voltage is saturated to ``+-u_max_v``.
    derivative : str
        ``"prefiltered"`` (the derivative on the prefiltered reference's error) or
        anything else (on the measurement only).
    ref_filter_s : float
        The reference prefilter's time constant, s, > 0 (``"prefiltered"`` only).
    offset_v : float, optional
        The bumpless-transfer offset at the start, V (default 0.0).
    offset_decay : float, optional
        The offset's factor per step (default 1.0).

    Returns
    -------
    Prediction
        The outputs, the performance index, the peak voltage and the final state.

    Raises
    ------
    ReconfigurationError
        ``r_mm`` is an empty sequence.
    """
    h = step_s
    refs = _references(r_mm, horizon_s, h)
    ys, e_index, u_peak, final = _predict(
        loop.k, loop.tau_s, loop.c_mm_s, loop.kp, loop.kd, refs, y0_mm, v0_mm_s, rf0_mm, h,
        u_max_v, derivative == "prefiltered", ref_filter_s, offset_v, offset_decay,
    )
    return Prediction(ys, e_index, u_peak, final)


def _references(r_mm: float | Sequence[float], horizon_s: float, step_s: float) -> list[float]:
    """The reference of every prediction step: a constant one over the horizon, or the
    values given (their number sets the steps)."""
    if isinstance(r_mm, int | float):
        return [float(r_mm)] * max(1, round(horizon_s / step_s))
    refs = [float(r) for r in r_mm]
    if not refs:
        raise ReconfigurationError("r_mm must hold at least one reference value")
    return refs


def _predict(
    k: float, tau_s: float, c: float, kp: float, kd: float, refs: list[float],
    y0_mm: float, v0_mm_s: float, rf0_mm: float, h: float, u_max_v: float, pre: bool,
    ref_filter_s: float, offset_v: float, offset_decay: float,
    against: list[float] | None = None,
) -> tuple[list[float], float, float, tuple[float, float, float]]:
    """:func:`predict_loop`'s loop: outputs, E over the horizon, peak |u|, final state.

    Positional floats and a list of references: the golden section calls it about 20
    times per retuning, and the compiled build unboxes every local here. With
    ``against`` (another prediction's outputs, as long as ``refs``) the list holds
    ``|y - against|`` per step instead of ``y`` (the cost's terms, without a second
    pass over both lists).
    """
    a = math.exp(-h / tau_s)
    one_a = 1.0 - a
    lag = tau_s * one_a
    alpha = 1.0 - math.exp(-h / ref_filter_s) if pre else 1.0
    inv_tr = 1.0 / ref_filter_s if pre else 0.0
    x, v, rf = y0_mm, v0_mm_s, rf0_mm if pre else refs[0]
    ys: list[float] = []
    append = ys.append
    e_sum = 0.0
    u_peak = 0.0
    u_min_v = -u_max_v
    b = offset_v
    i = 0
    for r in refs:
        if pre:
            dr = r - rf
            u = kp * (rf - x) + kd * (dr * inv_tr - v)
            rf += alpha * dr
        else:
            u = kp * (r - x) - kd * v
        if b:  # 0.0 (no gain change to carry) leaves u as it is
            u += b
            b *= offset_decay
        if u > u_peak:  # u_peak = max |u| (from 0.0: the sign of a zero never enters)
            u_peak = u
        elif -u > u_peak:
            u_peak = -u
        if u > u_max_v:
            u = u_max_v
        elif u < u_min_v:
            u = u_min_v
        s = k * u + c
        x += s * h + (v - s) * lag
        v = a * v + one_a * s
        if against is None:
            append(x)
        else:
            append(abs(x - against[i]))
            i += 1
        e_sum += abs(r - x)
    return ys, e_sum * h, u_peak, (x, v, rf)


def _abs_diff_sum(ya: list[float], yb: list[float]) -> float:
    """sum |ya - yb|, correctly rounded (fsum: the same sum whatever the terms' order)."""
    if len(ya) != len(yb):
        raise ValueError(f"the predictions must have one length, got {len(ya)} and {len(yb)}")
    return math.fsum([abs(p - q) for p, q in zip(ya, yb, strict=True)])


def retune_cost(
    eps_s: float,
    *,
    own: LoopModel,
    faulty: Prediction,
    design_k: float,
    design_tau_s: float,
    w1: float,
    w2: float,
    bumpless: Bumpless | None = None,
    **loop_args: Any,
) -> float:
    """``J(eps_k)`` of eq. (27) by prediction.

    ``own`` gives the healthy node's plant (its gains are replaced by those of eq. (10)
    for the candidate ``eps_s`` and the design model ``design_k``, ``design_tau_s``);
    ``faulty`` is the prediction of node j's loop (independent of ``eps_s``);
    ``bumpless``, this node's controller now, adds the bumpless offset the new gains
    would leave; ``loop_args`` are the keyword arguments of :func:`predict_loop`.

    Parameters
    ----------
    eps_s : float
        The candidate IMC filter time constant, s, > 0.
    own : LoopModel
        This (healthy) node's loop; only its plant is used.
    faulty : Prediction
        The prediction of the faulty node j's loop.
    design_k : float
        The design model's velocity gain, mm/s per V, > 0.
    design_tau_s : float
        The design model's time constant, s, > 0.
    w1 : float
        The weight of ``|E_k - E_j|``, the difference of the performance indices (mm s).
    w2 : float
        The weight of the mean ``|y_k - y_j|`` over the horizon (mm).
    bumpless : Bumpless | None, optional
        This node's controller now; None (the default) predicts without an offset.
    **loop_args : Any
        The other keyword arguments of :func:`predict_loop` (``r_mm``, ``y0_mm``, ...).

    Returns
    -------
    float
        ``J(eps_s)``.
    """
    kp, kd = imc_pd_gains(design_k, design_tau_s, eps_s)
    loop = LoopModel(own.k, own.tau_s, own.c_mm_s, kp, kd)
    if bumpless is not None:  # the offset the change to (kp, kd) leaves, decaying
        loop_args = {**loop_args, "offset_v": bumpless.offset_after(kp, kd),
                     "offset_decay": bumpless.decay}
    pk = predict_loop(loop, **loop_args)
    dev = _abs_diff_sum(pk.y_mm, faulty.y_mm)
    return w1 * abs(pk.e_index_mm_s - faulty.e_index_mm_s) + w2 * dev / len(pk.y_mm)


def solve_eps(
    *,
    lower_s: float,
    upper_s: float,
    own: LoopModel,
    faulty: LoopModel,
    design_k: float,
    design_tau_s: float,
    w1: float,
    w2: float,
    r_mm: float | Sequence[float],
    own_state: tuple[float, float, float],
    faulty_state: tuple[float, float, float],
    horizon_s: float,
    step_s: float,
    u_max_v: float,
    derivative: str,
    ref_filter_s: float,
    xtol: float = 1e-3,
    bumpless: Bumpless | None = None,
    keep_s: float | None = None,
    dead_band: float = 0.0,
    move_weight: float = 0.0,
) -> GoldenResult:
    """Solve (27) for the healthy node's eps on ``[lower_s, upper_s]`` (Fig. 7 step 5).

    ``own_state`` and ``faulty_state`` are ``(y_mm, v_mm_s, r_f_mm)`` now;
    ``bumpless`` as for :func:`retune_cost`. ``keep_s`` (the eps in use) is returned
    instead of the optimum unless the optimum's J is lower than ``keep_s``'s by more
    than ``dead_band`` (a fraction) of it: a dead band around the objective, so that a
    nearly flat J does not move the gains. ``move_weight`` (with ``keep_s``) adds
    ``move_weight J(keep_s) ln(eps / keep_s)^2`` to the cost searched: move
    suppression.

    Parameters
    ----------
    lower_s : float
        The lower bound of the search, s, > 0.
    upper_s : float
        The upper bound, s, > ``lower_s``.
    own : LoopModel
        This (healthy) node's loop; only its plant is used.
    faulty : LoopModel
        The faulty node j's loop (plant and gains).
    design_k : float
        The design model's velocity gain, mm/s per V, > 0.
    design_tau_s : float
        The design model's time constant, s, > 0.
    w1 : float
        The weight of ``|E_k - E_j|``, the difference of the performance indices (mm s).
    w2 : float
        The weight of the mean ``|y_k - y_j|`` over the horizon (mm).
    r_mm : float | Sequence[float]
        The reference, mm, as for :func:`predict_loop`.
    own_state : tuple[float, float, float]
        This node's ``(y_mm, v_mm_s, r_f_mm)`` now.
    faulty_state : tuple[float, float, float]
        Node j's ``(y_mm, v_mm_s, r_f_mm)`` now.
    horizon_s : float
        The prediction horizon, s.
    step_s : float
        The prediction step, s, > 0.
    u_max_v : float
        The voltage limit, V.
    derivative : str
        Where the derivative acts, as for :func:`predict_loop`.
    ref_filter_s : float
        The reference prefilter's time constant, s.
    xtol : float, optional
        The golden section's tolerance on eps, s (default 1e-3).
    bumpless : Bumpless | None, optional
        This node's controller now, as for :func:`retune_cost` (default None).
    keep_s : float | None, optional
        The eps in use, s; None (the default): no dead band, no move suppression.
    dead_band : float, optional
        The dead band, a fraction of ``J(keep_s)`` (default 0.0).
    move_weight : float, optional
        The move-suppression weight, >= 0 (default 0.0: none).

    Returns
    -------
    GoldenResult
        The eps chosen (``x``, s) and its cost.
    """
    common: dict[str, Any] = {
        "r_mm": r_mm,
        "horizon_s": horizon_s,
        "step_s": step_s,
        "u_max_v": u_max_v,
        "derivative": derivative,
        "ref_filter_s": ref_filter_s,
    }
    fy, fv, frf = faulty_state
    fpred = predict_loop(faulty, y0_mm=fy, v0_mm_s=fv, rf0_mm=frf, **common)
    oy, ov, orf = own_state
    # retune_cost for every candidate, on _predict's positional path: a prediction
    # with the references once as a list, no keyword dicts per evaluation
    refs = _references(r_mm, horizon_s, step_s)  # fpred's: as many steps
    fys, fe = fpred.y_mm, fpred.e_index_mm_s
    pre = derivative == "prefiltered"
    k, tau, c = own.k, own.tau_s, own.c_mm_s

    def cost(eps: float) -> float:
        kp, kd = imc_pd_gains(design_k, design_tau_s, eps)
        if bumpless is None:
            off, decay = 0.0, 1.0
        else:
            off, decay = bumpless.offset_after(kp, kd), bumpless.decay
        dev, e_index, _u, _final = _predict(
            k, tau, c, kp, kd, refs, oy, ov, orf, step_s, u_max_v, pre, ref_filter_s,
            off, decay, fys,
        )
        # fsum is correctly rounded: retune_cost's sum of the same terms
        return w1 * abs(e_index - fe) + w2 * math.fsum(dev) / len(dev)

    if keep_s is None:
        return golden_section(cost, lower_s, upper_s, xtol=xtol)
    f_keep = cost(keep_s)
    if move_weight > 0.0:
        # move suppression (as in model predictive control): a change of ln eps costs
        # move_weight (ln eps/eps_in_use)^2 of the J the eps in use predicts
        w_move = move_weight * f_keep
        ln_keep = math.log(keep_s)

        def penalised(eps: float) -> float:
            return cost(eps) + w_move * (math.log(eps) - ln_keep) ** 2

        res = golden_section(penalised, lower_s, upper_s, xtol=xtol)
    else:
        res = golden_section(cost, lower_s, upper_s, xtol=xtol)
    if keep_s == res.x:
        return res
    if f_keep - res.fun <= dead_band * f_keep:
        return GoldenResult(keep_s, f_keep, res.nfev + 1, res.nit,
                            max(res.spread, abs(f_keep - res.fun)))
    return res


def local_retune(
    *,
    k_hat: float,
    tau_hat_s: float,
    c_mm_s: float,
    eps_s: float,
    nominal_tau_s: float,
    probe_step_mm: float,
    horizon_s: float,
    step_s: float,
    u_max_v: float,
    derivative: str,
    ref_filter_s: float,
) -> tuple[float, float] | None:
    """The local strategy: gains restoring the nominal closed loop, or None.

    The gains are :func:`~ftcnet.actuator.controller.retune_gains` for the identified
    model; the node has the authority if the retuned loop, predicted on the identified
    plant for a reference step of ``probe_step_mm`` from rest, needs no more than
    ``u_max_v`` (no saturation). Otherwise None: retuning itself cannot restore the
    nominal response, and the paper's strategy (the others slow down) is what is left.

    Parameters
    ----------
    k_hat : float
        The identified velocity gain, mm/s per V, > 0.
    tau_hat_s : float
        The identified time constant, s, > 0.
    c_mm_s : float
        The identified speed offset, mm/s.
    eps_s : float
        The IMC filter time constant, s, > 0.
    nominal_tau_s : float
        The nominal time constant, s, > 0.
    probe_step_mm : float
        The reference step of the authority check, mm.
    horizon_s : float
        The check's prediction horizon, s.
    step_s : float
        The prediction step, s, > 0.
    u_max_v : float
        The voltage limit, V.
    derivative : str
        ``"prefiltered"`` or ``"measurement"``.
    ref_filter_s : float
        The reference prefilter's time constant, s.

    Returns
    -------
    tuple[float, float] | None
        ``(kp, kd)`` (V/mm, V s/mm), or None without the authority.

    Raises
    ------
    ParameterError
        A model number or ``eps_s`` is not finite and > 0.
    """
    kp, kd = retune_gains(
        k_hat, tau_hat_s, eps_s, derivative=derivative, nominal_tau_s=nominal_tau_s
    )
    pred = predict_loop(
        LoopModel(k_hat, tau_hat_s, c_mm_s, kp, kd),
        r_mm=probe_step_mm, y0_mm=0.0, v0_mm_s=0.0, rf0_mm=0.0, horizon_s=horizon_s,
        step_s=step_s, u_max_v=u_max_v, derivative=derivative, ref_filter_s=ref_filter_s,
    )
    if pred.u_peak_v > u_max_v:
        return None
    return kp, kd
