"""The fault-handling procedure of Fig. 7 as a decision class, apart from the frames.

:class:`Procedure` takes the condition data the coordinator holds (one
:class:`~ftcnet.coordinator.view.NodeView` per node, the rope lengths, the nodes' own
fault reports) and returns what the CMD frames must say (a :class:`Directive`); it never
sees a frame and calls nothing of :class:`~ftcnet.coordinator.coordinator.Coordinator`,
which wraps it. Its place in the procedure is its :class:`Phase`: ``MONITORING`` (Fig. 7
steps 1-2), ``ISOLATING`` (step 3), ``LOCAL_WAIT`` (``combined``: the nodes retune
themselves first), ``RECONFIGURING`` (steps 5-7: CMD RECONFIGURE, one iteration per
``evaluation_period_s``), and the final ``HOLDING`` and ``STOPPED`` (the total-failure
responses); everything else about the current fault episode is one :class:`Episode`
record. The phases and the reasoning: docs/design.md §6.5, §7.5, §7.6, §17 and §17.7;
the CMD contract: docs/interfaces.md.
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
from ftcnet.strategy import lead_over_slowest

__all__ = ["Directive", "Episode", "Phase", "Procedure"]

_RUN: Final = int(Mode.RUN)
_RECONFIGURE: Final = int(Mode.RECONFIGURE)
_HOLD: Final = int(Mode.HOLD)
_SAFE_STOP: Final = int(Mode.SAFE_STOP)
# A total failure (a rope locked in place, floating or running away): the CMDs of mode
# SAFE_STOP, every rope on its brake, before the hold at the faulty rope's length. The
# healthy ropes run on at up to the ramp's speed, and their drives stop them only with
# the winch's time constant (at -12 V from 56 mm/s, about 42 mm), so a hold by control
# alone overshot the faulty rope by up to 63 mm; the brakes stop them where they are.
# Five CMDs: on a bus losing 10 % of the frames, where a CMD needs its frame and its
# SecOC PDU (19 % of the pairs lost), a node misses all five once in about 4,000
# responses and is then held by control alone, as before (docs/design.md §17, "Every
# rope on its brake first").
_BRAKE_CYCLES: Final = 5
_HEALTHY: Final = int(FaultClass.HEALTHY)
_LOE_VALUE: Final = int(FaultClass.LOSS_OF_EFFECTIVENESS)
_TOTAL_FAILURE_VALUES: Final = frozenset(
    int(c) for c in (FaultClass.LOCK_IN_PLACE, FaultClass.FLOAT, FaultClass.HARD_OVER)
)

#: While stronger evidence than the diagnosis's may come, it is looked for every this
#: many cycles.
_RECHECK_CYCLES: Final = 10

#: Strength of the isolation rules (ftcnet.coordinator.isolation, strongest last).
_RANK = {"position": 0, "performance": 1, "model": 2, "status": 3, "supervisor": 4,
         "watchdog": 5}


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
    faults : dict[int, Isolation]
        The diagnosed faulty actuators: node (1-based) -> its latest
        :class:`~ftcnet.coordinator.isolation.Isolation`. Latched after an episode
        ends, until a fault clears.
    primary : int
        The node under accommodation (the latest isolation), 0 when none.
    t_detect_s : float
        Time of the latest detection (``-inf`` before the first).
    t_start_s : float
        Time the current RECONFIGURE episode started (its first iteration).
    iteration : int
        The current RECONFIGURE iteration (0 outside an iteration).
    receding : bool
        The episode repeats as a receding horizon: its diagnosis rests on the faulty
        node's own report (supervisor evidence) and the configured repeat is
        ``"receding"``.
    announce : bool
        The next CMD opens a RECONFIGURE episode: it carries iteration 0.
    awaiting_class : bool
        Isolated on the position alone (class UNKNOWN): the response waits for
        conclusive evidence or the deadline.
    node_report : bool
        A node's own loss-of-effectiveness report (EMCY) asks for the procedure to start
        without waiting for the spread (consumed by the next cycle).
    escalation : bool
        The node under accommodation reported a total failure (consumed by the next
        cycle).
    new_reports : set[int]
        Nodes outside :attr:`faults` that reported a fault of their own while another
        is diagnosed (a second fault; consumed by the next cycle).
    reclass : set[int]
        Nodes in :attr:`faults` that reported another fault class than recorded
        (consumed by the next cycle while every rope is stopped, where the total-failure
        tests that would reclassify them do not run).
    lost : set[int]
        Nodes the watchdog found silent (consumed by the next cycle; a lost node stays
        in :attr:`faults` with evidence ``"watchdog"``).
    detected : bool
        Whether the current excursion above delta has been confirmed as a fault (a
        ``detection`` logged): an excursion that no condition data explain is the
        control objective missed, not a fault.
    t_desync_s : float
        Start of the current excursion of the spread above delta.
    track : int
        The node whose rope the hold of a total failure follows (0: a fixed hold).
    segment : int
        The piece of the reference profile of the latest iteration.
    """

    __slots__ = (
        "announce",
        "awaiting_class",
        "detected",
        "escalation",
        "faults",
        "iteration",
        "lost",
        "new_reports",
        "node_report",
        "primary",
        "receding",
        "reclass",
        "segment",
        "t_desync_s",
        "t_detect_s",
        "t_start_s",
        "track",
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
        self.new_reports: set[int] = set()
        self.reclass: set[int] = set()
        self.lost: set[int] = set()
        self.detected = False
        self.t_desync_s = -math.inf
        self.track = 0
        self.segment = -1

    @property
    def diagnosis(self) -> Isolation | None:
        """The diagnosis of the node under accommodation, ``None`` before the first."""
        return self.faults.get(self.primary) if self.primary else None

    def diagnose(self, iso: Isolation, replaces: int = 0) -> None:
        """Make ``iso`` the diagnosis of the node under accommodation; ``replaces``: the
        node of a wrong earlier isolation, dropped.

        Parameters
        ----------
        iso : Isolation
            The isolation.
        replaces : int, optional
            The node of a wrong earlier isolation, 1-based; 0 (the default) for none.
        """
        if replaces and replaces != iso.node:
            self.faults.pop(replaces, None)
        self.faults[iso.node] = iso
        self.primary = iso.node

    def add(self, iso: Isolation) -> None:
        """Record another faulty actuator beside the one under accommodation.

        Parameters
        ----------
        iso : Isolation
            The isolation of the other faulty actuator.
        """
        self.faults[iso.node] = iso
        if not self.primary:
            self.primary = iso.node

    def clear(self, node: int) -> None:
        """Node ``node``'s fault cleared; the next diagnosed node (if any) becomes the
        one under accommodation.

        Parameters
        ----------
        node : int
            The node whose fault cleared, 1-based.
        """
        self.faults.pop(node, None)
        if self.primary == node or not self.faults:
            self.primary = next(iter(self.faults), 0)

    @property
    def mask(self) -> int:
        """The diagnosed faulty nodes as a bit mask (bit n-1 for node n)."""
        m = 0
        for n in self.faults:
            m |= 1 << (n - 1)
        return m

    def end(self) -> None:
        """The episode ends (the diagnoses stay latched)."""
        self.receding = False
        self.awaiting_class = False
        self.detected = False
        self.iteration = 0

    def __repr__(self) -> str:
        return (f"Episode(primary={self.primary}, faults={sorted(self.faults)}, "
                f"iteration={self.iteration})")


class Directive:
    """What every node's CMD must say this cycle (mutable, reused every cycle).

    Attributes
    ----------
    mode : int
        CMD mode (plain int of :class:`~ftcnet.fieldbus.enums.Mode`).
    hold_mm : list[float] or None
        Per-node references of a hold or safe stop, mm; ``None`` while the nodes follow
        the reference profile.
    faulty_node, fault_class, iteration : int
        The CMD signals of the same names (plain ints): the node under accommodation.
    faulty_mask : int
        Every diagnosed faulty node, bit n-1 for node n (CMD ``faulty_mask``): a node
        in it is never retuned as a healthy one.
    sto_mask, brake_mask : int
        The nodes whose drive is cut (CMD ``sto``) and whose winch brake is engaged
        (CMD ``brake``), bit n-1 for node n.
    rate : float
        How fast the reference profile advances, in s of profile per s (1: as
        planned; below 1 while a faulty actuator cannot follow: the others slow to
        it).
    follow_mm : list[float]
        Per node, the shift of its reference that holds a healthy node to an actuator
        that lost effectiveness (``follow_band``, ``follow_gain``, ``follow_max``;
        :meth:`Procedure._follow`), mm; 0.0 for the others.
    follow_mask : int
        The nodes whose reference is shifted (bit n-1 for node n).
    """

    __slots__ = ("brake_mask", "fault_class", "faulty_mask", "faulty_node",
                 "follow_mask", "follow_mm", "hold_mm", "iteration", "mode", "rate",
                 "sto_mask")

    def __init__(self) -> None:
        self.mode: int = _RUN
        self.hold_mm: list[float] | None = None
        self.faulty_node = 0
        self.fault_class: int = _HEALTHY
        self.iteration = 0
        self.faulty_mask = 0
        self.sto_mask = 0
        self.brake_mask = 0
        self.rate = 1.0
        self.follow_mm: list[float] = []
        self.follow_mask = 0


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
        self.sto_mask = 0
        self.brake_mask = 0
        self.directive = Directive()
        self._views: Sequence[NodeView] = ()
        self._t_phase = -math.inf
        self._phase_cycles = 0
        self._brakes_left = 0  # CMDs of SAFE_STOP before a total failure's hold
        self._strategy = config.strategy
        self._eval_cycles = config.cycles(config.evaluation_period_s)
        self._receding = config.repeat == "receding"  # (strategy "paper" only: config)
        self._unknown_deadline_s = config.isolation_wait_s + config.unknown_wait_s
        # an excursion without condition data (no supervisor report, no total failure
        # in STATUS, no identified model off the nominal) is a fault only beyond this
        self._weak_mm = config.weak_evidence_factor * config.delta_mm
        self._stuck_speed = config.stuck_speed_mm_s
        self._stuck_n = config.cycles(config.stuck_s)
        self._track_from = 0.0
        self._track_limit = config.track_limit_mm
        self._run_n = config.cycles(config.runaway_s)
        self._peer_moving = config.peer_moving * config.stuck_speed_mm_s
        self._drive_v = config.drive_v
        self._runaway_speed = config.runaway_speed_mm_s
        # the reference governor (strategies that reconfigure: paper, combined; under
        # local it was tried and slows the ramps a node needs to diagnose an
        # intermittent fault's re-onset, docs/design.md §17)
        self._governed = config.strategy in ("paper", "combined")
        self._per_segment = config.retune_every == "segment"
        self._segment = 0
        self._rate = 1.0
        self._t_saturated = -math.inf
        self._sat_v = config.saturation_v
        self._gov_hold_s = config.governor_hold_s
        self._gov_lo_mm = config.governor_slow * config.delta_mm
        self._gov_hi_mm = config.governor_stop * config.delta_mm
        self._gov_slew = config.period_s / config.governor_slew_s
        self._gov_spread = config.governor_on_spread
        # the follow band (strategy combined): half its width, mm
        self._follow_mm = (config.follow_band * config.delta_mm
                           if config.strategy == "combined" else 0.0)
        self._follow_gain = config.follow_gain
        self._follow_cap = config.follow_max * config.delta_mm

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

        Parameters
        ----------
        node : int
            The node, 1-based.
        fault_class : int
            The :class:`~ftcnet.fieldbus.enums.FaultClass` value it announced.
        """
        ep = self.episode
        if self._receding and fault_class == _LOE_VALUE and self.phase is _MONITORING:
            ep.node_report = True
        if (fault_class in _TOTAL_FAILURE_VALUES and node == ep.primary
                and (self.phase is _RECONFIGURING or self.phase is _LOCAL_WAIT)):
            ep.escalation = True
        if (fault_class != _HEALTHY and ep.primary and node != ep.primary
                and node not in ep.faults):
            ep.new_reports.add(node)  # a second fault, on another node
        known = ep.faults.get(node)
        if (known is not None and fault_class != _HEALTHY
                and fault_class != int(known.fault_class)):
            ep.reclass.add(node)

    def _known_length(self, v: NodeView) -> float:
        """The rope's filtered length, else its last measured one, else the hold in
        force (a hold is never NaN: a CMD reference must be a length)."""
        for y in (v.length_f_mm, v.length_mm):
            if math.isfinite(y):
                return y
        return self.hold_mm[v.node - 1]

    def lost(self, node: int) -> None:
        """The watchdog found node ``node`` silent: it is failed (next :meth:`decide`).

        Parameters
        ----------
        node : int
            The node, 1-based.
        """
        if node not in self.episode.faults or (
                self.episode.faults[node].evidence != "watchdog"):
            self.episode.lost.add(node)

    # ------------------------------------------------------------------ decision
    def decide(self, t_s: float, views: Sequence[NodeView],
               y_mm: Sequence[float] | None, segment: int = 0,
               reference_mm: float = math.nan) -> Directive:
        """Advance the procedure to ``t_s`` and return the commands it gives.

        Parameters
        ----------
        t_s : float
            Time of the cycle, s.
        views : sequence of NodeView
            The condition data of every node, in node order.
        y_mm : sequence of float or None
            The rope lengths of the cycle, mm; ``None`` until every node has reported.
        segment : int
            Which piece of the reference profile (ramp, hold) the nodes follow.
        reference_mm : float
            The reference the nodes follow, mm (NaN: unknown; the peer test of a
            runaway then stays off).
        """
        self._views = views
        self._segment = segment
        self._r_mm = reference_mm
        ep = self.episode
        edge = 0
        if y_mm is not None:
            edge = self.monitor.update(y_mm)
        if y_mm is not None and len(views) >= 3:
            self._peer_tests(views)
        if ep.lost:
            self._lost(t_s)
        if ep.new_reports:
            self._second_faults(t_s)
        if self.phase is not _STOPPED and y_mm is not None:
            ep.reclass.clear()  # the total-failure tests and _revise reclassify
            self._total_failures(t_s, views)
        elif ep.reclass:
            self._reclassify(t_s)
        phase = self.phase
        self._phase_cycles += 1
        if phase is _MONITORING:
            if ep.node_report or (self._receding and self._loe_reported()):
                ep.node_report = False
                self._detect(t_s)
            elif edge == DETECTED:
                self._desync(t_s)
                self._look_for_evidence(t_s)
            elif (not self.monitor.synchronised and self._revisable
                  and self._phase_cycles % _RECHECK_CYCLES == 0):
                self._revise(t_s)
        elif phase is _ISOLATING:
            if edge == RESYNCED:
                if ep.detected:
                    self._recover(t_s, transient=True)
                else:
                    self._end_episode()  # the objective missed for a while: no fault
            elif ep.awaiting_class:
                # isolated on the position only: wait for conclusive evidence
                if self._phase_cycles % _RECHECK_CYCLES == 0:
                    self._revise(t_s)
                if ep.awaiting_class and t_s - ep.t_detect_s >= self._unknown_deadline_s:
                    ep.awaiting_class = False
                    self._respond(t_s, self.diagnosis)  # type: ignore[arg-type]
            else:
                self._look_for_evidence(t_s)
        elif phase is _LOCAL_WAIT or phase is _RECONFIGURING:
            if ep.escalation:
                ep.escalation = False
                self._revise(t_s, escalate=True)  # to HOLDING / STOPPED
            elif self._revisable and self._phase_cycles % _RECHECK_CYCLES == 0:
                self._revise(t_s)  # may switch to HOLDING / STOPPED
            d = self.diagnosis
            if (self.phase is _RECONFIGURING and not ep.receding and self._receding
                    and d is not None and d.evidence == "supervisor"):
                # the node's own report arrived after a detection on weaker evidence:
                # the episode now lasts as long as that report
                ep.receding = True
                ep.t_start_s = t_s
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
            if ep.track and math.isfinite(views[ep.track - 1].length_f_mm):
                # the faulty rope coming to rest (brake, cut drive): every rope to it,
                # within track_limit_mm of where the response started (a rope that
                # does not stop never drags the others along; a length not known, NaN,
                # keeps the hold where it is)
                y = views[ep.track - 1].length_f_mm
                lo = self._track_from - self._track_limit
                hi = self._track_from + self._track_limit
                safe = lo if y < lo else (hi if y > hi else y)
                hold = self.hold_mm
                for i in range(self.n_nodes):
                    hold[i] = safe
            if edge == RESYNCED and self.phase is _HOLDING:
                self.events.record(
                    t_s, EventKind.RECOVERY, self._faulty, self._fault_class,
                    deviation_mm=self.monitor.deviation_mm,
                    after_s=t_s - ep.t_detect_s, action="hold",
                )
        if self._governed:
            self._govern(t_s)
        if self._follow_mm > 0.0:
            self._follow()
        return self._direct()

    def _follow(self) -> None:
        """The follow band (strategy ``combined``): synchronised to the slowest at the
        reference level.

        For every actuator ``f`` diagnosed with, or reporting, a loss of effectiveness,
        a healthy node ``i`` further than the band ``b = follow_band delta`` from it,
        ``lead = |y_i - y_f| - b > 0`` (filtered lengths), has its reference shifted
        towards it by ``follow_gain lead``, at most ``follow_max delta`` (the largest
        over the faulty actuators): a proportional outer loop around the node's closed
        loop ``1/((eps s + 1)(T_r s + 1))`` (docs/design.md §17.6).
        """
        d = self.directive
        n = self.n_nodes
        sh = d.follow_mm
        if len(sh) != n:
            sh = d.follow_mm = [0.0] * n
        if not (self.phase is _HOLDING or self.phase is _STOPPED):
            views = self._views
            ep = self.episode
            b = self._follow_mm
            g = self._follow_gain
            cap = self._follow_cap
            mask = 0
            slow: list[float] = []
            for v in views:
                iso = ep.faults.get(v.node)
                if iso is not None:
                    if iso.total_failure:
                        continue
                elif not (v.health == _LOE_VALUE and v.emcy_class == _LOE_VALUE):
                    continue
                y = v.length_f_mm
                if y == y:
                    slow.append(y)
                    mask |= 1 << (v.node - 1)
            if slow:
                shifted = 0
                for i, v in enumerate(views):
                    s_i = 0.0
                    y = v.length_f_mm
                    if not (mask >> i) & 1 and y == y:
                        for y_f in slow:
                            gap = y - y_f
                            lead = (gap if gap > 0.0 else -gap) - b
                            if lead > 0.0 and g * lead > abs(s_i):
                                step = g * lead if g * lead < cap else cap
                                s_i = -step if gap > 0.0 else step
                    sh[i] = s_i
                    if s_i != 0.0:
                        shifted |= 1 << i
                d.follow_mask = shifted
                return
        for i in range(n):
            sh[i] = 0.0
        d.follow_mask = 0

    def _govern(self, t_s: float) -> None:
        """Synchronised to the slowest actuator: while an actuator diagnosed with, or
        reporting (EMCY and COND), a loss of effectiveness drives at its saturation, or
        (``governor_on_spread``) while
        such an actuator is known at all, the reference advances slower, down to a
        stop as the spread goes from ``governor_slow`` to ``governor_stop`` times
        delta; it returns to full speed (slew-limited) when the spread is back below
        ``governor_slow`` delta, or the actuator back inside its range for
        ``governor_hold_s`` (saturation alone)."""
        ep = self.episode
        target = 1.0
        if not (self.phase is _HOLDING or self.phase is _STOPPED):
            views = self._views
            known = False
            for iso_node, iso in ep.faults.items():
                if iso.total_failure:
                    continue
                known = True
                if abs(views[iso_node - 1].voltage_v) >= self._sat_v:
                    self._t_saturated = t_s
            for v in views:
                # a node's own loss-of-effectiveness report counts before (and without)
                # a diagnosis: local and combined diagnose only on the spread, which a
                # saturated drive pushes past delta meanwhile. (Any saturated drive,
                # reported or not, was tried: it slows the ramps that let a node
                # diagnose a fault's re-onset, docs/design.md §17.)
                if v.health == _LOE_VALUE and v.emcy_class == _LOE_VALUE:
                    known = True
                    if abs(v.voltage_v) >= self._sat_v:
                        self._t_saturated = t_s
            if (known and self._gov_spread) or t_s - self._t_saturated <= self._gov_hold_s:
                sp = self.monitor.deviation_mm
                lo = self._gov_lo_mm
                hi = self._gov_hi_mm
                if not math.isfinite(sp):
                    # a spread not known yet (a rope without a STATUS so far, as on a
                    # rig whose nodes start late): the rate stays where it is (a NaN
                    # rate would make the CMD reference NaN)
                    target = self._rate
                else:
                    target = 1.0 if sp <= lo else (0.0 if sp >= hi
                                                   else (hi - sp) / (hi - lo))
        r = self._rate
        step = self._gov_slew
        if target > r + step:
            r += step
        elif target < r - step:
            r -= step
        else:
            r = target
        self._rate = r

    def _direct(self) -> Directive:
        d = self.directive
        phase = self.phase
        diag = self.diagnosis
        d.faulty_node = diag.node if diag is not None else 0
        d.fault_class = int(diag.fault_class) if diag is not None else _HEALTHY
        d.sto_mask = self.sto_mask
        d.brake_mask = self.brake_mask
        if phase is _HOLDING or phase is _STOPPED:
            if self._brakes_left > 0:
                # a total failure's response: every rope on its brake first, for
                # _BRAKE_CYCLES CMDs, then held by control
                self._brakes_left -= 1
                d.mode = _SAFE_STOP
            else:
                d.mode = _HOLD
            d.hold_mm = self.hold_mm
            d.iteration = 0
            d.faulty_mask = self.episode.mask
            d.rate = 1.0
            return d
        d.faulty_mask = self.episode.mask
        d.hold_mm = None
        d.rate = self._rate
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
        self._brakes_left = 0

    def _eps(self) -> list[float]:
        return [v.eps_s for v in self._views]

    def _total_failures(self, t_s: float, views: Sequence[NodeView]) -> None:
        """A total failure is answered as soon as the condition data show it (a node's
        report, the STATUS and peer tests), without waiting for the spread: the
        synchronisation term of the healthy nodes follows a runaway rope, so the spread
        may stay within delta while every rope is dragged along."""
        ep = self.episode
        stuck_n = self._stuck_n
        run_n = self._run_n
        # while every rope is held, only the nodes' own reports count (the STATUS
        # tests would read the hold's own transients as runaways)
        held = self.phase is _HOLDING
        for v in views:
            fc = v.emcy_class
            if not (fc in _TOTAL_FAILURE_VALUES or v.health in _TOTAL_FAILURE_VALUES
                    or (not held and (v.stuck_cycles >= stuck_n or v.still_cycles >= stuck_n
                                      or v.outrun_cycles >= run_n))):
                # (the runaway test alone, a rope moving against its drive, also fits
                # a sluggish loop braking after a loss of effectiveness: it decides only
                # once a detection has been confirmed, in isolate)
                continue
            node = v.node
            known = ep.faults.get(node)
            if known is not None and (known.total_failure or known.evidence == "watchdog"):
                continue
            iso = isolate([v], self.config, allow_weak=False)
            if iso is None or not iso.total_failure or (held and iso.evidence != "supervisor"):
                continue
            if self.phase is _HOLDING and iso.fault_class == FaultClass.LOCK_IN_PLACE:
                continue  # already held
            if not ep.detected:
                self._detect(t_s)
            old = known
            ep.diagnose(iso)
            ep.awaiting_class = False
            self.events.record(
                t_s, EventKind.ISOLATION, node, iso.fault_class,
                evidence=iso.evidence, score=iso.score,
                after_detection_s=t_s - ep.t_detect_s, faulty_nodes=sorted(ep.faults),
            )
            if old is not None:
                self._log_class(t_s, iso, reclassified_from=old.fault_class.name,
                                previous_evidence=old.evidence)
            else:
                self._log_class(t_s, iso)
            self._respond_total(t_s, iso)
            return

    def _waits_for_peers(self, views: Sequence[NodeView], i: int) -> bool:
        """Whether node ``i``'s rope is ahead of the slowest rope by delta or more along
        its own way to the reference, ``sign(r - y)``: where the lead band of the nodes'
        synchronisation law (eq. 28, ``Paper28Sync``, the same
        :func:`ftcnet.strategy.lead_over_slowest`) holds it at its load feedforward (at
        most 0.25 u_max, drive_v at the defaults) until the others come up. Standing
        still there is the law's doing, not evidence of a lock. Healthy nodes were
        isolated as locked in place so under the paper strategy (envelope draws: seed
        16219, node 1 leading by 54 mm while node 3's resistance fault was
        accommodated; seed 13625, node 1 at a reference that had turned while the slow
        ropes still rose)."""
        y = views[i].length_mm
        e = self._r_mm - y
        if not (e > 0.0 or e < 0.0):  # at the reference, or none known (NaN)
            return False
        d = 1.0 if e > 0.0 else -1.0
        return lead_over_slowest(d, y, [w.length_mm for w in views]) >= self.monitor.delta_mm

    def _peer_tests(self, views: Sequence[NodeView]) -> None:
        """Count, per node, the cycles its rope stood still while every peer moved the
        same way (at ``peer_moving`` x the stuck speed or more), and those it moved
        faster than every peer by more than the runaway speed without being driven
        that way: lock-in-place, float and hard-over evidence that does not wait for
        the node's voltage to build up. Not counted while every rope is held (the
        hold's own transients)."""
        hold = self.phase is _HOLDING or self.phase is _STOPPED
        still = self._stuck_speed
        moving = self._peer_moving
        runaway = self._runaway_speed
        r = self._r_mm
        far = self.monitor.delta_mm
        n = len(views)
        for i in range(n):
            v = views[i]
            if hold:
                v.still_cycles = 0
                v.outrun_cycles = 0
                continue
            lo = math.inf
            hi = -math.inf
            fastest = 0.0
            for j in range(n):
                if j != i:
                    w = views[j].velocity_mm_s
                    lo = w if w < lo else lo
                    hi = w if w > hi else hi
                    fastest = max(fastest, abs(w))
            vi = v.velocity_mm_s
            if -still < vi < still and (lo >= moving or hi <= -moving) and not (
                    -self._drive_v <= v.voltage_v <= self._drive_v
                    and self._waits_for_peers(views, i)):
                v.still_cycles += 1
            else:
                v.still_cycles = 0
            away = (v.length_f_mm - r) * vi  # > 0: moving away from the reference
            if (abs(vi) > fastest + runaway and vi * v.voltage_v <= 0.0 and away > 0.0
                    and abs(v.length_f_mm - r) > far):
                # faster than every peer, not driven that way (a rope catching up after
                # a loss of effectiveness is), and running away from the reference
                # beyond delta (a loop braking onto its reference moves towards it)
                v.outrun_cycles += 1
            else:
                v.outrun_cycles = 0

    def _second_faults(self, t_s: float) -> None:
        """Nodes that reported a fault of their own while another is diagnosed: each is
        isolated on its report and tracked beside it (a total failure gets its
        response)."""
        ep = self.episode
        nodes = sorted(ep.new_reports)
        ep.new_reports.clear()
        for node in nodes:
            if node in ep.faults:
                continue
            iso = isolate([self._views[node - 1]], self.config, allow_weak=False)
            if iso is None or iso.evidence != "supervisor":
                continue
            ep.add(iso)
            self.events.record(
                t_s, EventKind.ISOLATION, iso.node, iso.fault_class,
                evidence=iso.evidence, score=iso.score,
                after_detection_s=t_s - ep.t_detect_s, faulty_nodes=sorted(ep.faults),
            )
            self._log_class(t_s, iso)
            if iso.total_failure and self.phase is not _STOPPED:
                ep.diagnose(iso)
                self._respond_total(t_s, iso)

    def _reclassify(self, t_s: float) -> None:
        """Every rope stopped: a tracked node whose report now says another class (a
        float first reported as a loss of effectiveness: the residual's alarm comes a
        window before the open circuit's persistence) is classified again on it, and
        a float or a hard-over gets its drive cut and braked (CMD ``sto``, ``brake``),
        as :meth:`_respond_total` does; the crane stays stopped."""
        ep = self.episode
        nodes = sorted(ep.reclass)
        ep.reclass.clear()
        for node in nodes:
            known = ep.faults.get(node)
            if known is None or known.evidence == "watchdog":
                continue
            iso = isolate([self._views[node - 1]], self.config, allow_weak=False)
            if iso is None or iso.evidence != "supervisor" or iso.fault_class == known.fault_class:
                continue
            ep.faults[node] = iso
            self._log_class(t_s, iso)
            if iso.fault_class in (FaultClass.FLOAT, FaultClass.HARD_OVER):
                self._cut_and_brake(node)

    def _lost(self, t_s: float) -> None:
        """Nodes the watchdog found silent: failed (never judged on their last, stale
        STATUS); every other rope is held at the failed rope's last length."""
        ep = self.episode
        nodes = sorted(ep.lost)
        ep.lost.clear()
        for node in nodes:
            v = self._views[node - 1]
            iso = Isolation(node, FaultClass.UNKNOWN, "watchdog", float(v.silent_cycles))
            if not ep.detected:
                self._detect(t_s)
            ep.diagnose(iso)
            ep.awaiting_class = False
            self.events.record(
                t_s, EventKind.ISOLATION, node, iso.fault_class, evidence="watchdog",
                score=iso.score, after_detection_s=t_s - ep.t_detect_s,
                faulty_nodes=sorted(ep.faults),
            )
            self._log_class(t_s, iso, reason="node silent")
            safe = self._known_length(v)
            self.hold_mm = [safe] * self.n_nodes
            ep.track = 0  # its last length: nothing fresher will come
            self.events.record(
                t_s, EventKind.RECONFIGURATION, node, iso.fault_class,
                action="hold", safe_reference_mm=safe, eps_s=self._eps(),
                deviation_mm=self.monitor.deviation_mm, reason="watchdog",
            )
            self.events.record(
                t_s, EventKind.ALARM, node, iso.fault_class,
                reason=f"node silent for {v.silent_cycles} cycles: failed; the others "
                "held at its last length",
            )
            self._set_phase(Phase.HOLDING, t_s)

    def _look_for_evidence(self, t_s: float) -> None:
        """Fig. 7 step 3 during an excursion: isolate on the condition data; the
        performance index and the position count only beyond ``weak_evidence_factor``
        delta (or once a node's report has confirmed a fault)."""
        ep = self.episode
        weak = ep.detected or self.monitor.peak_mm > self._weak_mm
        start = ep.t_detect_s if ep.detected else ep.t_desync_s
        iso = isolate(
            self._views,
            self.config,
            allow_fallback=weak and t_s - start >= self.config.isolation_wait_s,
            allow_weak=weak,
            exclude=self._other_faults(),
        )
        if iso is not None:
            if not ep.detected:
                self._detect(t_s)
            self._isolated(t_s, iso)

    def _desync(self, t_s: float) -> None:
        """The spread left delta: look for the condition data that explain it."""
        ep = self.episode
        ep.t_desync_s = t_s
        ep.detected = False
        self._set_phase(Phase.ISOLATING, t_s)

    def _other_faults(self) -> set[int]:
        """Diagnosed nodes other than the one under accommodation (not isolated again)."""
        ep = self.episode
        return {n for n in ep.faults if n != ep.primary}

    def _loe_reported(self) -> bool:
        """Whether a node reports a loss of effectiveness (its standing EMCY, not
        contradicted by its COND)."""
        for v in self._views:
            if v.emcy_class == _LOE_VALUE and v.health != _HEALTHY:
                return True  # (a later COND saying HEALTHY outweighs a lost EMCY)
        return False

    def _detect(self, t_s: float) -> None:
        m = self.monitor
        self.episode.t_detect_s = t_s
        self.episode.detected = True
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
        # every other node that stands by a fault report of its own is tracked beside
        # it, in the same cycle: a fault on another node that came while no episode
        # was open (the first fault accommodated, its episode over) is otherwise never
        # isolated, the new episode naming only one of the two reporting nodes
        # (envelope draw two_faults, seed 13625)
        for v in self._views:
            if v.node != iso.node and v.node not in ep.faults:
                ep.new_reports.add(v.node)
        if iso.fault_class == FaultClass.UNKNOWN:
            ep.awaiting_class = True  # respond once the class is known, or at the deadline
        else:
            self._respond(t_s, iso)
        if ep.new_reports and self.episode is ep:
            self._second_faults(t_s)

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
        iso = isolate(self._views, self.config, exclude=self._other_faults())
        if iso is None or old is None:
            return
        worse = escalate and iso.node == old.node and iso.total_failure and (
            not old.total_failure)
        if _RANK[iso.evidence] <= _RANK[old.evidence] and not worse:
            return
        final = self.phase is Phase.HOLDING or self.phase is Phase.STOPPED
        if final and (iso.node != old.node or not iso.total_failure):
            return  # a hold or stop is only revised for the same node's total failure
        ep.diagnose(iso, replaces=old.node)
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
        """The safety response to a total failure, under every strategy (the strategy
        chooses how a loss of effectiveness is accommodated, never whether a runaway
        rope is stopped): the faulty drive is made safe (hard-over: safe torque off and
        the winch brake; float: the brake), and every rope is held at the faulty rope's
        length, followed as it comes to rest (lock-in-place: the stuck length)."""
        views = self._views
        ep = self.episode
        j = iso.node
        ep.track = j
        bit = 1 << (j - 1)
        safe = self._known_length(views[j - 1])
        self._track_from = safe
        self.hold_mm = [safe] * self.n_nodes
        if iso.fault_class == FaultClass.LOCK_IN_PLACE:
            self.events.record(
                t_s, EventKind.RECONFIGURATION, j, iso.fault_class,
                action="hold", safe_reference_mm=safe, eps_s=self._eps(),
                deviation_mm=self.monitor.deviation_mm, brakes_s=_BRAKE_CYCLES
                * self.config.period_s,
            )
            self._set_phase(Phase.HOLDING, t_s)
            self._brakes_left = _BRAKE_CYCLES
            return
        self._cut_and_brake(j)
        healthy = [w.node for w in views if w.node != j]
        self.events.record(
            t_s, EventKind.SAFE_STOP, j, iso.fault_class,
            stopped=healthy, length_mm=[w.length_f_mm for w in views],
            safe_reference_mm=safe, safe_torque_off=bool(self.sto_mask & bit),
            brake=True, brakes_s=_BRAKE_CYCLES * self.config.period_s,
        )
        self.events.record(
            t_s, EventKind.ALARM, j, iso.fault_class,
            reason=f"total failure ({iso.fault_class.name}): drive made safe, every "
            "rope held at its length",
        )
        self._set_phase(Phase.STOPPED, t_s)
        self._brakes_left = _BRAKE_CYCLES

    def _cut_and_brake(self, node: int) -> None:
        """Make ``node``'s drive safe in the next CMDs: safe torque off and the winch
        brake, for a float and a hard-over alike (one may be taken for the other at
        first; a cut drive does not hurt a floating winch)."""
        bit = 1 << (node - 1)
        self.sto_mask |= bit
        self.brake_mask |= bit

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
            if self._per_segment and self._segment == ep.segment:
                # smooth gains: one retuning per piece of the reference (the healthy
                # eps then changes once per ramp or hold, not every period)
                self._phase_cycles = 0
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
        ep.segment = self._segment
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
            # frames name no faulty node and the nodes return to their own eps (or the
            # next diagnosed node's episode starts)
            ep.clear(self._faulty)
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
