"""Isolation of the faulty actuator and classification of its fault (Fig. 7 step 3).

After the synchronisation monitor has detected max |y_i - y_j| > delta, :func:`isolate`
names the faulty node from the condition data, with the strongest evidence available,
in this order: **supervisor** (a node's own fault report: EMCY, or a COND health),
**status** (a total failure seen in the STATUS stream: lock-in-place, hard-over,
float), **model** (an identified time constant or gain off the nominal: loss of
effectiveness), **performance** (a performance index E_i of (26) off the others'
median: loss of effectiveness) and, only once the caller allows a fallback,
**position** (the rope farthest from the others' median, class UNKNOWN). It is a pure
function of the node views and the configuration. The tests behind each kind of
evidence: docs/design.md §7.6.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass

from ftcnet.coordinator.config import CoordinatorConfig
from ftcnet.coordinator.view import NodeView
from ftcnet.fieldbus.enums import FaultClass

__all__ = ["Isolation", "isolate"]

_TOTAL = (FaultClass.LOCK_IN_PLACE, FaultClass.FLOAT, FaultClass.HARD_OVER)


@dataclass(frozen=True, slots=True)
class Isolation:
    """The outcome of Fig. 7 step 3.

    Attributes
    ----------
    node : int
        The faulty node, 1-based.
    fault_class : FaultClass
        Its class.
    evidence : str
        Which rule decided: ``"supervisor"``, ``"status"``, ``"model"``,
        ``"performance"`` or ``"position"``.
    score : float
        The rule's measure for the chosen node (confidence in %, cycles, relative
        deviation, or mm).
    """

    node: int
    fault_class: FaultClass
    evidence: str
    score: float

    @property
    def total_failure(self) -> bool:
        """Whether the class is lock-in-place, float or hard-over."""
        return self.fault_class in _TOTAL


def _median(values: list[float]) -> float:
    s = sorted(values)
    n = len(s)
    if n == 0:
        return math.nan
    mid = n // 2
    return s[mid] if n % 2 else 0.5 * (s[mid - 1] + s[mid])


def _off_median(views: Sequence[NodeView], node: int) -> float:
    """How far node ``node``'s filtered rope length is from the median of the others',
    mm (0 when a length is not known)."""
    own = [v.length_f_mm for v in views if v.node == node]
    others = [v.length_f_mm for v in views if v.node != node and math.isfinite(v.length_f_mm)]
    if not own or not math.isfinite(own[0]) or not others:
        return 0.0
    return abs(own[0] - _median(others))


def _fault_class(value: int | None) -> FaultClass | None:
    if value is None:
        return None
    try:
        return FaultClass(int(value))
    except ValueError:
        return FaultClass.UNKNOWN


def isolate(
    views: Sequence[NodeView],
    config: CoordinatorConfig,
    *,
    allow_fallback: bool = False,
    allow_weak: bool = True,
    exclude: Collection[int] = (),
) -> Isolation | None:
    """Name the faulty node and its class from the nodes' views, or return ``None``.

    Parameters
    ----------
    views : Sequence[NodeView]
        One :class:`NodeView` per node, in node order.
    config : CoordinatorConfig
        Tolerances and thresholds (:class:`CoordinatorConfig`).
    allow_fallback : bool
        Whether rule 5 (position outlier, class UNKNOWN) may decide when no stronger
        evidence exists.
    allow_weak : bool
        Whether rule 4 (performance index) may decide.
    exclude : Collection[int]
        Nodes not to consider (already diagnosed with another fault, or lost).

    Returns
    -------
    Isolation or None
        ``None`` when the evidence is not conclusive (yet).
    """
    # 1. supervisor reports
    every = views
    if exclude:
        views = [v for v in views if v.node not in exclude]
    best: Isolation | None = None
    best_off = -math.inf
    for v in views:
        fc = _fault_class(v.emcy_class)
        conf = 100.0
        if fc is None or fc in (FaultClass.HEALTHY, FaultClass.UNKNOWN):
            fc = _fault_class(v.health)
            conf = v.confidence_pct
            if fc in _TOTAL:
                # stall and runaway tests do not rest on the identification
                conf = max(conf, config.min_confidence_pct)
            elif conf < config.min_confidence_pct:
                continue
        if fc is None or fc in (FaultClass.HEALTHY, FaultClass.UNKNOWN):
            continue
        if best is None or conf > best.score:
            best = Isolation(v.node, fc, "supervisor", conf)
            best_off = -math.inf
        elif conf == best.score:
            # two nodes report a fault as confidently (an EMCY each: a second fault
            # while the first node still reports its own): the one whose rope is off
            # the others' is the one the spread came from. By the node order, node 2
            # with its accommodated resistance fault was isolated for node 3's new one
            # (envelope draw two_faults, seed 15126: rope 3 the highest at 108.8 s).
            if best_off == -math.inf:
                best_off = _off_median(every, best.node)
            off = _off_median(every, v.node)
            if off > best_off:
                best, best_off = Isolation(v.node, fc, "supervisor", conf), off
    if best is not None:
        return best

    # 2. total failure from the STATUS stream
    stuck_n = config.cycles(config.stuck_s)
    run_n = config.cycles(config.runaway_s)
    for v in views:
        if v.runaway_cycles >= run_n or v.outrun_cycles >= run_n:
            fc = (
                FaultClass.HARD_OVER
                if abs(v.velocity_mm_s) >= config.hardover_speed_mm_s
                else FaultClass.FLOAT
            )
            cand = Isolation(v.node, fc, "status",
                             float(max(v.runaway_cycles, v.outrun_cycles)))
        elif v.stuck_cycles >= stuck_n or v.still_cycles >= stuck_n:
            cand = Isolation(v.node, FaultClass.LOCK_IN_PLACE, "status",
                             float(max(v.stuck_cycles, v.still_cycles)))
        else:
            continue
        if best is None or cand.score > best.score:
            best = cand
    if best is not None:
        return best

    # 3. identified model off the nominal
    for v in views:
        if not (v.confidence_pct >= config.min_confidence_pct and math.isfinite(v.tau_s)
                and math.isfinite(v.k_mm_s_v)):
            continue
        k_nominal, tau_nominal = config.nominal(v.node)
        dev = max(
            abs(v.tau_s / tau_nominal - 1.0),
            abs(v.k_mm_s_v / k_nominal - 1.0),
        )
        if dev > config.model_tolerance and (best is None or dev > best.score):
            best = Isolation(v.node, FaultClass.LOSS_OF_EFFECTIVENESS, "model", dev)
    if best is not None:
        return best

    # 4. performance index off the others'
    n = len(views)
    if n >= 3 and allow_weak:
        for i, v in enumerate(views):
            others = [views[j].perf_index_mm_s for j in range(n) if j != i]
            ref = _median(others)
            spread = max(abs(ref), 1e-9)
            dev = abs(v.perf_index_mm_s - ref) / spread
            if ref > 0.0 and dev > config.perf_tolerance and (best is None or dev > best.score):
                best = Isolation(v.node, FaultClass.LOSS_OF_EFFECTIVENESS, "performance", dev)
        if best is not None:
            return best

    # 5. position outlier
    if allow_fallback and n >= 2:
        for i, v in enumerate(views):
            others = [views[j].length_f_mm for j in range(n) if j != i]
            dist = abs(v.length_f_mm - _median(others))
            if math.isfinite(dist) and (best is None or dist > best.score):
                best = Isolation(v.node, FaultClass.UNKNOWN, "position", dist)
    return best
