"""The fault-handling procedure of Fig. 7 as a decision class, apart from the frames.

:class:`Procedure` takes the condition data the coordinator holds (one
:class:`~ftcnet.coordinator.view.NodeView` per node, the rope lengths, the nodes' own
fault reports) and returns what the CMD frames must say (a :class:`Directive`). It
never sees a frame and calls nothing of the protocol class
(:class:`~ftcnet.coordinator.coordinator.Coordinator`), which wraps it. Where it is in
the procedure is its :class:`Phase`; everything else about the current fault episode is
in one :class:`Episode` record (the faulty actuators and their diagnoses, the times, the
iteration, the requests the nodes' reports raise).

The procedure (states of :class:`Phase`):

- ``MONITORING``: Fig. 7 steps 1-2. A detection (the spread above delta for
  ``confirm_cycles``) logs ``detection`` and moves to ``ISOLATING``.
- ``ISOLATING``: step 3, :func:`~ftcnet.coordinator.isolation.isolate` each cycle until
  the evidence is conclusive (or, after ``isolation_wait_s``, the position outlier);
  logs ``isolation`` and ``classification`` and responds per strategy. A diagnosis on
  the position alone (class UNKNOWN) is logged at once, but the response waits for
  conclusive evidence for up to ``unknown_wait_s`` more, then treats it as a loss of
  effectiveness (retuning for a node in hard-over would only detune the healthy ones):

  ======================  ==================  ===========================================
  class                   strategy            response
  ======================  ==================  ===========================================
  lock-in-place           paper, combined     HOLD: every node gets the stuck rope's
                                              length as reference and mode HOLD (step 4)
  float, hard-over        paper, combined     SAFE_STOP to every node, ``alarm``
  loss of eff., unknown   paper               RECONFIGURE iterations (steps 5-7)
  loss of eff., unknown   combined            wait ``local_grace_s`` for the nodes' own
                                              retuning, then RECONFIGURE iterations
  any                     none, local         log only (total failures raise ``alarm``)
  ======================  ==================  ===========================================

- ``LOCAL_WAIT`` (``combined``): mode RUN while the nodes retune themselves; after
  ``local_grace_s`` without re-synchronisation, the paper's iteration starts.
- ``RECONFIGURING``: CMD mode RECONFIGURE with the faulty node, its class and the
  iteration number (1, 2, ...). The first cycle of an episode carries iteration 0
  (no retuning: it tells the nodes a new episode starts, so that the iteration 1 that
  follows is new to them even if the previous episode also ended at 1). Each
  iteration is given ``evaluation_period_s``; when the spread has stayed within delta
  for ``resync_s`` the episode ends (``recovery``), otherwise the next iteration
  starts, up to ``max_iterations`` (then ``alarm``).
  With ``repeat="receding"`` (our reading of Fig. 7, run "at sample time k" with fresh
  condition data: the shipped ``paper_fault_paper``; ``"resync"`` is the literal
  reading, one episode per excursion, ``paper_fault_oneoff``) the iterations
  go on every ``evaluation_period_s`` for as long as the diagnosis stands, without an
  end on re-synchronisation or an iteration bound (the number cycles 1..
  ``max_iterations``), and the nodes solve (27) from where the loops are now over the
  next ``rho`` (a receding horizon; strategy ``paper`` only). A node's own
  loss-of-effectiveness report (EMCY) starts the procedure in ``MONITORING`` without
  waiting for the spread to reach delta. An episode whose diagnosis rests on that
  report (supervisor evidence) repeats until the node reports HEALTHY again (its EMCY,
  or a later COND: ``recovery`` with ``cleared``; the diagnosis is dropped, so the nodes
  return to their configured eps); one on weaker evidence ends as the paper's does.
  In either repeat, a total failure the node under accommodation reports switches to
  its response (HOLD or SAFE_STOP).
- ``HOLDING`` and ``STOPPED`` are final.

A diagnosis is revisited every 10 cycles (during an episode, in the final phases, and
while the excursion lasts) until it rests on the strongest evidence, a supervisor's
report: stronger evidence with another verdict logs a new ``classification`` (data
``reclassified_from``, ``previous_evidence``), and a total failure switches to its
response (a hold becomes a stop for float or hard-over; a stop stays a stop).

Re-synchronisation in ``MONITORING``/``ISOLATING``/``LOCAL_WAIT`` also ends an episode
with ``recovery``. After an episode the diagnosis stays latched in the CMD frames
(``faulty_node``, ``fault_class``, mode RUN) and the next excursion above delta is a new
detection.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from enum import StrEnum
from typing import Any, Final

from ftcnet.coordinator.config import CoordinatorConfig
from ftcnet.coordinator.events import EventKind, EventLog
from ftcnet.coordinator.isolation import Isolation, isolate
from ftcnet.coordinator.monitor import DETECTED, RESYNCED, SyncMonitor
from ftcnet.coordinator.view import NodeView
from ftcnet.fieldbus.enums import FaultClass, Mode

__all__ = ["Directive", "Episode", "Phase", "Procedure"]

_RUN: Final = int(Mode.RUN)
_RECONFIGURE: Final = int(Mode.RECONFIGURE)
_SAFE_STOP: Final = int(Mode.SAFE_STOP)
_HOLD: Final = int(Mode.HOLD)
_HEALTHY: Final = int(FaultClass.HEALTHY)
_LOE_VALUE: Final = int(FaultClass.LOSS_OF_EFFECTIVENESS)
_TOTAL_FAILURE_VALUES: Final = frozenset(
    int(c) for c in (FaultClass.LOCK_IN_PLACE, FaultClass.FLOAT, FaultClass.HARD_OVER)
)

#: While stronger evidence than the diagnosis's may come, it is looked for every this
#: many cycles.
_RECHECK_CYCLES: Final = 10

#: Strength of the isolation rules (ftcnet.coordinator.isolation, strongest last).
_RANK = {"position": 0, "performance": 1, "model": 2, "status": 3, "supervisor": 4}


class Phase(StrEnum):
    """Where the coordinator is in the procedure of Fig. 7."""

    MONITORING = "monitoring"
    ISOLATING = "isolating"
    LOCAL_WAIT = "local_wait"
    RECONFIGURING = "reconfiguring"
    HOLDING = "holding"
    STOPPED = "stopped"


# The members as plain module constants for the per-cycle code (decide): reading a
# member off the Enum class costs a metaclass lookup, ~70 ns, every time.
_MONITORING: Final = Phase.MONITORING
_ISOLATING: Final = Phase.ISOLATING
_LOCAL_WAIT: Final = Phase.LOCAL_WAIT
_RECONFIGURING: Final = Phase.RECONFIGURING
_HOLDING: Final = Phase.HOLDING
_STOPPED: Final = Phase.STOPPED


class Episode:
    """The record of the current fault episode (what the procedure knows beyond its phase).

    Attributes
    ----------
    faults:
        The diagnosed faulty actuators: node (1-based) -> its latest
        :class:`~ftcnet.coordinator.isolation.Isolation`. Latched after an episode
        ends, until a fault clears.
    primary:
        The node under accommodation (the latest isolation), 0 when none.
    t_detect_s:
        Time of the latest detection (``-inf`` before the first).
    t_start_s:
        Time the current RECONFIGURE episode started (its first iteration).
    iteration:
        The current RECONFIGURE iteration (0 outside an iteration).
    receding:
        The episode repeats as a receding horizon: its diagnosis rests on the faulty
        node's own report (supervisor evidence) and the configured repeat is
        ``"receding"``.
    announce:
        The next CMD opens a RECONFIGURE episode: it carries iteration 0.
    awaiting_class:
        Isolated on the position alone (class UNKNOWN): the response waits for
        conclusive evidence or the deadline.
    node_report:
        A node's own loss-of-effectiveness report (EMCY) asks for the procedure to start
        without waiting for the spread (consumed by the next cycle).
    escalation:
        The node under accommodation reported a total failure (consumed by the next
        cycle).
    """

    __slots__ = (
        "announce",
        "awaiting_class",
        "escalation",
        "faults",
        "iteration",
        "node_report",
        "primary",
        "receding",
        "t_detect_s",
        "t_start_s",
    )

    def __init__(self) -> None:
        self.faults: dict[int, Isolation] = {}
        self.primary = 0
        self.t_detect_s = -math.inf
        self.t_start_s = -math.inf
        self.iteration = 0
        self.receding = False
        self.announce = False
        self.awaiting_class = False
        self.node_report = False
        self.escalation = False

    @property
    def diagnosis(self) -> Isolation | None:
        """The diagnosis of the node under accommodation, ``None`` before the first."""
        return self.faults.get(self.primary) if self.primary else None

    def diagnose(self, iso: Isolation) -> None:
        """Make ``iso`` the diagnosis of the node under accommodation."""
        self.faults.clear()
        self.faults[iso.node] = iso
        self.primary = iso.node

    def clear_diagnosis(self) -> None:
        """The fault cleared: no faulty node any more."""
        self.faults.clear()
        self.primary = 0

    def end(self) -> None:
        """The episode ends (the diagnoses stay latched)."""
        self.receding = False
        self.awaiting_class = False
        self.iteration = 0

    def __repr__(self) -> str:
        return (f"Episode(primary={self.primary}, faults={sorted(self.faults)}, "
                f"iteration={self.iteration})")


class Directive:
    """What every node's CMD must say this cycle (mutable, reused every cycle).

    Attributes
    ----------
    mode:
        CMD mode (plain int of :class:`~ftcnet.fieldbus.enums.Mode`).
    hold_mm:
        Per-node references of a hold or safe stop, mm; ``None`` while the nodes follow
        the reference profile.
    faulty_node, fault_class, iteration:
        The CMD signals of the same names (plain ints).
    """

    __slots__ = ("fault_class", "faulty_node", "hold_mm", "iteration", "mode")

    def __init__(self) -> None:
        self.mode: int = _RUN
        self.hold_mm: list[float] | None = None
        self.faulty_node = 0
        self.fault_class: int = _HEALTHY
        self.iteration = 0


class Procedure:
    """The decisions of Fig. 7: detection, isolation, classification and response.

    Parameters
    ----------
    config : CoordinatorConfig
        Thresholds, strategy and timings.
    events : EventLog
        Where every decision is logged.
    n_nodes : int
        Number of nodes (node numbers 1..n_nodes).

    Attributes
    ----------
    monitor : SyncMonitor
        The synchronisation check (25).
    phase : Phase
        Where the procedure is.
    episode : Episode
        The record of the current episode.
    hold_mm : list of float
        The references of the current hold or safe stop, mm.
    directive : Directive
        The latest decision (:meth:`decide` returns it).
    """

    def __init__(self, config: CoordinatorConfig, events: EventLog, n_nodes: int) -> None:
        self.config = config
        self.events = events
        self.n_nodes = n_nodes
        self.monitor = SyncMonitor(
            config.delta_mm,
            confirm_cycles=config.confirm_cycles,
            resync_cycles=config.cycles(config.resync_s),
        )
        self.phase = Phase.MONITORING
        self.episode = Episode()
        self.hold_mm: list[float] = [0.0] * n_nodes
        self.directive = Directive()
        self._views: Sequence[NodeView] = ()
        self._t_phase = -math.inf
        self._phase_cycles = 0
        self._strategy = config.strategy
        self._eval_cycles = config.cycles(config.evaluation_period_s)
        self._receding = config.repeat == "receding"  # (strategy "paper" only: config)
        self._unknown_deadline_s = config.isolation_wait_s + config.unknown_wait_s

    # ------------------------------------------------------------------ inputs
    @property
    def diagnosis(self) -> Isolation | None:
        """The diagnosis of the node under accommodation (latched), or ``None``."""
        return self.episode.diagnosis

    @property
    def iteration(self) -> int:
        """The current RECONFIGURE iteration (0 outside an iteration)."""
        return self.episode.iteration

    def report(self, node: int, fault_class: int) -> None:
        """Node ``node`` announced a new verdict ``fault_class`` (its EMCY).

        A loss-of-effectiveness report starts the procedure without waiting for the
        spread (repeat ``"receding"``); a total failure of the node under accommodation
        switches to its response. Both take effect at the next :meth:`decide`.
        """
        ep = self.episode
        if self._receding and fault_class == _LOE_VALUE and self.phase is _MONITORING:
            ep.node_report = True
        if (fault_class in _TOTAL_FAILURE_VALUES and node == ep.primary
                and (self.phase is _RECONFIGURING or self.phase is _LOCAL_WAIT)):
            ep.escalation = True

    # ------------------------------------------------------------------ decision
    def decide(self, t_s: float, views: Sequence[NodeView],
               y_mm: Sequence[float] | None) -> Directive:
        """Advance the procedure to ``t_s`` and return the commands it gives.

        Parameters
        ----------
        t_s : float
            Time of the cycle, s.
        views : sequence of NodeView
            The condition data of every node, in node order.
        y_mm : sequence of float or None
            The rope lengths of the cycle, mm; ``None`` until every node has reported.
        """
        self._views = views
        ep = self.episode
        edge = 0
        if y_mm is not None:
            edge = self.monitor.update(y_mm)
        phase = self.phase
        self._phase_cycles += 1
        if phase is _MONITORING:
            if edge == DETECTED or ep.node_report:
                ep.node_report = False
                self._detect(t_s)
            elif (not self.monitor.synchronised and self._revisable
                  and self._phase_cycles % _RECHECK_CYCLES == 0):
                self._revise(t_s)
        elif phase is _ISOLATING:
            if edge == RESYNCED:
                self._recover(t_s, transient=True)
            elif ep.awaiting_class:
                # isolated on the position only: wait for conclusive evidence
                if self._phase_cycles % _RECHECK_CYCLES == 0:
                    self._revise(t_s)
                if ep.awaiting_class and t_s - ep.t_detect_s >= self._unknown_deadline_s:
                    ep.awaiting_class = False
                    self._respond(t_s, self.diagnosis)  # type: ignore[arg-type]
            else:
                iso = isolate(
                    views,
                    self.config,
                    allow_fallback=t_s - ep.t_detect_s >= self.config.isolation_wait_s,
                )
                if iso is not None:
                    self._isolated(t_s, iso)
        elif phase is _LOCAL_WAIT or phase is _RECONFIGURING:
            if ep.escalation:
                ep.escalation = False
                self._revise(t_s, escalate=True)  # to HOLDING / STOPPED
            elif self._revisable and self._phase_cycles % _RECHECK_CYCLES == 0:
                self._revise(t_s)  # may switch to HOLDING / STOPPED
            if self.phase is _LOCAL_WAIT:
                if edge == RESYNCED:
                    self._recover(t_s)
                elif t_s - self._t_phase >= self.config.local_grace_s:
                    self._start_iteration(t_s, 1)
            elif self.phase is _RECONFIGURING:
                if edge == RESYNCED and not ep.receding:
                    self._recover(t_s)
                elif self._phase_cycles >= self._eval_cycles:
                    self._next_iteration(t_s)
        elif phase is _HOLDING or phase is _STOPPED:
            if self._revisable and self._phase_cycles % _RECHECK_CYCLES == 0:
                self._revise(t_s)
            if edge == RESYNCED and self.phase is _HOLDING:
                self.events.record(
                    t_s, EventKind.RECOVERY, self._faulty, self._fault_class,
                    deviation_mm=self.monitor.deviation_mm,
                    after_s=t_s - ep.t_detect_s, action="hold",
                )
        return self._direct()

    def _direct(self) -> Directive:
        d = self.directive
        phase = self.phase
        diag = self.diagnosis
        d.faulty_node = diag.node if diag is not None else 0
        d.fault_class = int(diag.fault_class) if diag is not None else _HEALTHY
        if phase is _HOLDING or phase is _STOPPED:
            d.mode = _HOLD if phase is _HOLDING else _SAFE_STOP
            d.hold_mm = self.hold_mm
            d.iteration = 0
            return d
        d.hold_mm = None
        if phase is _RECONFIGURING:
            d.mode = _RECONFIGURE
            ep = self.episode
            if ep.announce:  # first cycle of an episode: iteration 0 announces it
                ep.announce = False
                d.iteration = 0
            else:
                d.iteration = ep.iteration
        else:
            d.mode = _RUN
            d.iteration = 0
        return d

    # ------------------------------------------------------------------ steps
    @property
    def _faulty(self) -> int:
        d = self.diagnosis
        return d.node if d is not None else 0

    @property
    def _fault_class(self) -> FaultClass | None:
        d = self.diagnosis
        return d.fault_class if d is not None else None

    def _set_phase(self, phase: Phase, t_s: float) -> None:
        self.phase = phase
        self._t_phase = t_s
        self._phase_cycles = 0

    def _eps(self) -> list[float]:
        return [v.eps_s for v in self._views]

    def _detect(self, t_s: float) -> None:
        m = self.monitor
        self.episode.t_detect_s = t_s
        self.events.record(
            t_s, EventKind.DETECTION, 0, None,
            deviation_mm=m.deviation_mm, delta_mm=m.delta_mm,
            highest=m.i_max + 1, lowest=m.i_min + 1,
        )
        self._set_phase(Phase.ISOLATING, t_s)

    def _isolated(self, t_s: float, iso: Isolation) -> None:
        ep = self.episode
        ep.diagnose(iso)
        self.events.record(
            t_s, EventKind.ISOLATION, iso.node, iso.fault_class,
            evidence=iso.evidence, score=iso.score, after_detection_s=t_s - ep.t_detect_s,
        )
        self._log_class(t_s, iso)
        if iso.fault_class == FaultClass.UNKNOWN:
            ep.awaiting_class = True  # respond once the class is known, or at the deadline
            return
        self._respond(t_s, iso)

    def _respond(self, t_s: float, iso: Isolation) -> None:
        """Fig. 7 steps 4-5 for the strategy; UNKNOWN is answered as LoE."""
        strategy = self._strategy
        if iso.total_failure:
            self._respond_total(t_s, iso)
        elif strategy == "paper":
            self._start_iteration(t_s, 1)
        elif strategy == "combined":
            self._set_phase(Phase.LOCAL_WAIT, t_s)
        else:
            self._set_phase(Phase.MONITORING, t_s)

    def _log_class(self, t_s: float, iso: Isolation, **extra: Any) -> None:
        views = self._views
        v = views[iso.node - 1]
        self.events.record(
            t_s, EventKind.CLASSIFICATION, iso.node, iso.fault_class,
            evidence=iso.evidence, k_mm_s_v=v.k_mm_s_v, tau_s=v.tau_s,
            resistance_ohm=v.resistance_ohm, confidence_pct=v.confidence_pct,
            perf_index_mm_s=[w.perf_index_mm_s for w in views], **extra,
        )

    @property
    def _revisable(self) -> bool:
        d = self.diagnosis
        return d is not None and _RANK[d.evidence] < _RANK["supervisor"]

    def _revise(self, t_s: float, escalate: bool = False) -> None:
        """Use stronger evidence when it arrives (a supervisor's report after a status
        test, conclusive condition data after the position outlier): log a new
        ``classification`` (and ``isolation`` if the node changes) and switch to the
        response a total failure needs. ``escalate``: the node being accommodated
        reported a total failure, evidence as strong as the diagnosis's."""
        ep = self.episode
        old = self.diagnosis
        iso = isolate(self._views, self.config)
        if iso is None or old is None:
            return
        worse = escalate and iso.node == old.node and iso.total_failure and (
            not old.total_failure)
        if _RANK[iso.evidence] <= _RANK[old.evidence] and not worse:
            return
        final = self.phase is Phase.HOLDING or self.phase is Phase.STOPPED
        if final and (iso.node != old.node or not iso.total_failure):
            return  # a hold or stop is only revised for the same node's total failure
        ep.diagnose(iso)
        if iso.node == old.node and iso.fault_class == old.fault_class:
            return  # same verdict, stronger evidence
        if iso.node != old.node:
            self.events.record(
                t_s, EventKind.ISOLATION, iso.node, iso.fault_class,
                evidence=iso.evidence, score=iso.score,
                after_detection_s=t_s - ep.t_detect_s, replaces_node=old.node,
            )
        self._log_class(t_s, iso, reclassified_from=old.fault_class.name,
                        previous_evidence=old.evidence)
        if ep.awaiting_class:
            ep.awaiting_class = False
            self._respond(t_s, iso)
            return
        if not iso.total_failure:
            return
        if self.phase is Phase.STOPPED:
            return
        if self.phase is Phase.HOLDING and iso.fault_class == FaultClass.LOCK_IN_PLACE:
            return
        self._respond_total(t_s, iso)

    def _respond_total(self, t_s: float, iso: Isolation) -> None:
        strategy = self._strategy
        views = self._views
        if strategy not in ("paper", "combined"):
            self.events.record(
                t_s, EventKind.ALARM, iso.node, iso.fault_class,
                reason=f"total failure ({iso.fault_class.name}); strategy "
                f"{strategy!r} does not respond",
            )
            self._set_phase(Phase.MONITORING, t_s)
        elif iso.fault_class == FaultClass.LOCK_IN_PLACE:
            safe = views[iso.node - 1].length_mm
            self.hold_mm = [safe] * self.n_nodes
            self.events.record(
                t_s, EventKind.RECONFIGURATION, iso.node, iso.fault_class,
                action="hold", safe_reference_mm=safe, eps_s=self._eps(),
                deviation_mm=self.monitor.deviation_mm,
            )
            self._set_phase(Phase.HOLDING, t_s)
        else:
            self.hold_mm = [w.length_mm for w in views]
            healthy = [w.node for w in views if w.node != iso.node]
            self.events.record(
                t_s, EventKind.SAFE_STOP, iso.node, iso.fault_class,
                stopped=healthy, length_mm=list(self.hold_mm),
            )
            self.events.record(
                t_s, EventKind.ALARM, iso.node, iso.fault_class,
                reason=f"total failure ({iso.fault_class.name}): healthy actuators "
                "stopped",
            )
            self._set_phase(Phase.STOPPED, t_s)

    def _next_iteration(self, t_s: float) -> None:
        ep = self.episode
        if ep.receding:
            # no bound and no end on re-synchronisation: the episode lasts while the
            # faulty node reports its fault; the iteration number cycles
            # 1..max_iterations (a new number is what makes the nodes solve again), and
            # only the episode's first iteration is announced with iteration 0
            if self._reports_healthy(self._faulty):
                self._recover(t_s, cleared=True)
                return
            self._start_iteration(t_s, ep.iteration % self.config.max_iterations + 1)
            ep.announce = False
            return
        if ep.iteration < self.config.max_iterations:
            self._start_iteration(t_s, ep.iteration + 1)
            return
        self.events.record(
            t_s, EventKind.ALARM, self._faulty, self._fault_class,
            reason="iteration bound reached without re-synchronisation",
            iterations=ep.iteration,
            deviation_mm=self.monitor.deviation_mm,
        )
        self._end_episode()

    def _start_iteration(self, t_s: float, iteration: int) -> None:
        ep = self.episode
        if ep.iteration == 0:  # a new episode
            d = self.diagnosis
            ep.receding = self._receding and d is not None and d.evidence == "supervisor"
            ep.t_start_s = t_s
        ep.iteration = iteration
        ep.announce = iteration == 1
        self.events.record(
            t_s, EventKind.RECONFIGURATION, self._faulty, self._fault_class,
            action="retune", iteration=iteration, eps_s=self._eps(),
            deviation_mm=self.monitor.deviation_mm,
        )
        self._set_phase(Phase.RECONFIGURING, t_s)

    def _recover(self, t_s: float, transient: bool = False, cleared: bool = False) -> None:
        ep = self.episode
        data: dict[str, Any] = {
            "deviation_mm": self.monitor.deviation_mm,
            "peak_mm": self.monitor.peak_mm,
            "after_s": t_s - ep.t_detect_s,
            "eps_s": self._eps(),
            "iterations": ep.iteration,
        }
        if transient:
            data["transient"] = True
        if cleared:
            data["cleared"] = True
        self.events.record(t_s, EventKind.RECOVERY, self._faulty, self._fault_class, **data)
        if cleared:
            # the fault is gone, not accommodated: no diagnosis to latch, so the CMD
            # frames name no faulty node and the nodes return to their own eps
            ep.clear_diagnosis()
        self._end_episode()

    def _reports_healthy(self, node: int) -> bool:
        """Node ``node``'s own reports say it is healthy again: its last EMCY was
        HEALTHY, or a COND received since the episode started says so (COND repeats
        every 100 ms: a lost EMCY does not keep an episode alive)."""
        v = self._views[node - 1]
        if v.emcy_class is None:
            return True
        return v.health == _HEALTHY and (
            v.t_cond_s > self.episode.t_start_s + 2.0 * self.config.period_s)

    def _end_episode(self) -> None:
        self.episode.end()
        self.phase = Phase.MONITORING
        self._phase_cycles = 0
