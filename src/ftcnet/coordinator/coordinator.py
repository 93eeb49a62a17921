"""The control coordinator of Figs. 4a and 7.

Each control period the engine (or the HIL runner) calls :meth:`Coordinator.start_cycle`,
which checks synchronisation (25) on the latest statuses, advances the fault-handling
procedure of Fig. 7, and returns the SYNC frame and one CMD frame per node. Frames from
the nodes go to :meth:`Coordinator.handle`, which updates the coordinator's view of each
node (:class:`~ftcnet.coordinator.view.NodeView`).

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
from enum import StrEnum
from typing import Any, Final

from ftcnet.checks import require_int_in_range
from ftcnet.coordinator.config import CoordinatorConfig
from ftcnet.coordinator.events import EventKind, EventLog
from ftcnet.coordinator.isolation import Isolation, isolate
from ftcnet.coordinator.monitor import DETECTED, RESYNCED, SyncMonitor
from ftcnet.coordinator.reference import ReferenceProfile
from ftcnet.coordinator.view import NodeView
from ftcnet.errors import ConfigurationError, ParameterError
from ftcnet.fieldbus.codec import Codec
from ftcnet.fieldbus.e2e import E2EReceiver, E2ESender
from ftcnet.fieldbus.enums import FaultClass, Mode, NodeState
from ftcnet.fieldbus.frame import Frame
from ftcnet.fieldbus.frame import new_tuple as _new

__all__ = ["Command", "Coordinator", "Phase"]

_RUN: Final = int(Mode.RUN)
_RECONFIGURE: Final = int(Mode.RECONFIGURE)
_SAFE_STOP: Final = int(Mode.SAFE_STOP)
_HOLD: Final = int(Mode.HOLD)
_HEALTHY: Final = int(FaultClass.HEALTHY)
_LOE_VALUE: Final = int(FaultClass.LOSS_OF_EFFECTIVENESS)
_TOTAL_FAILURE_VALUES: Final = frozenset(
    int(c) for c in (FaultClass.LOCK_IN_PLACE, FaultClass.FLOAT, FaultClass.HARD_OVER)
)
_OPERATIONAL: Final = int(NodeState.OPERATIONAL)
_FAULT_CLASS_VALUES: Final = frozenset(int(c) for c in FaultClass)


def _state_name(state: int) -> str:
    try:
        return NodeState(state).name
    except ValueError:
        return str(state)


#: While stronger evidence than the diagnosis's may come, it is looked for every this
#: many cycles.
_RECHECK_CYCLES: Final = 10

#: Strength of the isolation rules (ftcnet.coordinator.isolation, strongest last).
_RANK = {"position": 0, "performance": 1, "model": 2, "status": 3, "supervisor": 4}

#: Largest reference the CMD signal carries, mm (ftcnet.dbc: reference_mm in [0, 2000]).
_REF_MAX_MM: Final = 2000.0


class Phase(StrEnum):
    """Where the coordinator is in the procedure of Fig. 7."""

    MONITORING = "monitoring"
    ISOLATING = "isolating"
    LOCAL_WAIT = "local_wait"
    RECONFIGURING = "reconfiguring"
    HOLDING = "holding"
    STOPPED = "stopped"


# The members as plain module constants for the per-cycle code (step, _fill_commands):
# reading a member off the Enum class costs a metaclass lookup, ~70 ns, every time.
_MONITORING: Final = Phase.MONITORING
_ISOLATING: Final = Phase.ISOLATING
_LOCAL_WAIT: Final = Phase.LOCAL_WAIT
_RECONFIGURING: Final = Phase.RECONFIGURING
_HOLDING: Final = Phase.HOLDING
_STOPPED: Final = Phase.STOPPED


class Command:
    """The content of one node's CMD frame (mutable, reused every cycle).

    Attributes
    ----------
    reference_mm, mode, faulty_node, fault_class, iteration:
        The CMD signals (docs/interfaces.md); ``mode`` and ``fault_class`` are the
        plain int values of :class:`~ftcnet.fieldbus.enums.Mode` and
        :class:`~ftcnet.fieldbus.enums.FaultClass` (equal to the members; plain ints
        take the codec's fast path).
    changed:
        Whether the signals changed since the last CMD frame was encoded (an unchanged
        frame is only re-protected: new alive counter and CRC).
    """

    __slots__ = ("changed", "fault_class", "faulty_node", "iteration", "mode", "reference_mm")

    def __init__(self) -> None:
        self.reference_mm = 0.0
        self.mode: int = _RUN
        self.faulty_node = 0
        self.fault_class: int = _HEALTHY
        self.iteration = 0
        self.changed = True

    def set(self, reference_mm: float, mode: int, faulty_node: int, fault_class: int,
            iteration: int) -> None:
        """Set the signals; ``changed`` records whether any differs from before."""
        if (reference_mm != self.reference_mm or mode != self.mode
                or faulty_node != self.faulty_node or fault_class != self.fault_class
                or iteration != self.iteration):
            self.reference_mm = reference_mm
            self.mode = mode
            self.faulty_node = faulty_node
            self.fault_class = fault_class
            self.iteration = iteration
            self.changed = True

    def as_tuple(self) -> tuple[float, int, int, int, int]:
        """``(reference_mm, mode, faulty_node, fault_class, iteration)``."""
        return (self.reference_mm, self.mode, self.faulty_node, self.fault_class,
                self.iteration)


class Coordinator:
    """The control coordinator: reference, SYNC and CMD producer, Fig. 7 procedure.

    Parameters
    ----------
    config:
        Thresholds, strategy and timings (:class:`CoordinatorConfig`), fixed for the
        coordinator's life (it keeps values of it as attributes).
    reference:
        The reference rope length r(t) for every node.
    codec:
        The fieldbus codec (``ftcnet.fieldbus.Codec``) used to encode SYNC/CMD and
        decode the nodes' frames; ``None`` runs the logic without frames
        (:meth:`step`, :meth:`observe_status`, :meth:`observe_condition`).
    n_nodes:
        Number of nodes, 1..15 (node numbers 1..n_nodes).

    Attributes
    ----------
    events:
        The time-stamped :class:`~ftcnet.coordinator.events.EventLog`.
    views:
        One :class:`NodeView` per node, in node order.
    commands:
        One :class:`Command` per node: the content of the last CMD frames.
    monitor:
        The :class:`~ftcnet.coordinator.monitor.SyncMonitor`.
    phase:
        The current :class:`Phase`.
    diagnosis:
        The latest :class:`~ftcnet.coordinator.isolation.Isolation` (latched), or
        ``None`` before the first.
    iteration:
        The current RECONFIGURE iteration (0 outside an iteration).
    cycle:
        Number of SYNC frames sent (the SYNC ``cycle`` signal, mod 2**32).
    frames_rejected:
        Frames from the nodes dropped by decoding or E2E protection.
    """

    def __init__(
        self,
        # "| Any": a compiled build (mypyc) would check these types itself, with a
        # TypeError, before the checks below that name the parameter
        config: CoordinatorConfig | Any,
        reference: ReferenceProfile | Any,
        codec: Codec | None = None,
        n_nodes: int = 3,
    ) -> None:
        if not isinstance(config, CoordinatorConfig):
            raise ParameterError(
                f"config must be a CoordinatorConfig, got {type(config).__name__}"
            )
        if not isinstance(reference, ReferenceProfile):
            raise ParameterError(
                f"reference must be a ReferenceProfile, got {type(reference).__name__}"
            )
        self.n_nodes = require_int_in_range("n_nodes", n_nodes, 1, 15)
        nodes = getattr(codec, "nodes", None)
        if nodes is not None and not set(range(1, self.n_nodes + 1)) <= set(nodes):
            raise ConfigurationError(
                f"n_nodes must be at most the message database's nodes {list(nodes)}, "
                f"got {n_nodes}"
            )
        self.config = config
        # read for every STATUS: attributes of the coordinator (compiled, native ones),
        # not of the configuration (a frozen dataclass)
        self._stuck_speed_mm_s: float = config.stuck_speed_mm_s
        self._runaway_speed_mm_s: float = config.runaway_speed_mm_s
        self._drive_v: float = config.drive_v
        self.reference = reference
        self.codec = codec
        self.events = EventLog()
        self.views = [NodeView(i + 1) for i in range(self.n_nodes)]
        self.commands = [Command() for _ in range(self.n_nodes)]
        self.monitor = SyncMonitor(
            config.delta_mm,
            confirm_cycles=config.confirm_cycles,
            resync_cycles=config.cycles(config.resync_s),
        )
        self.phase = Phase.MONITORING
        self.cycle = 0
        self.diagnosis: Isolation | None = None
        self.iteration = 0
        self.frames_rejected = 0
        self._y = [math.nan] * self.n_nodes
        self._t_detect = -math.inf
        self._t_phase = -math.inf
        self._hold_mm: list[float] = [0.0] * self.n_nodes
        self._strategy = config.strategy
        self._eval_cycles = config.cycles(config.evaluation_period_s)
        self._receding = config.repeat == "receding"  # (strategy "paper" only: config)
        self._early = False
        # the current episode repeats as a receding horizon: the diagnosis rests on the
        # faulty node's own report (supervisor evidence); set when the episode starts
        self._rh = False
        self._t_episode = -math.inf
        self._escalate = False
        self._phase_cycles = 0
        self._timeout_cycles = config.cycles(config.status_timeout_s)
        self._reported = False
        self._arm = False
        self._pending = False
        self._unknown_deadline_s = config.isolation_wait_s + config.unknown_wait_s
        self._init_frames()

    def _all_reported(self) -> bool:
        self._reported = all(not math.isnan(v) for v in self._y)
        return self._reported

    # ------------------------------------------------------------------ frames
    def _init_frames(self) -> None:
        codec = self.codec
        self._e2e_sender = E2ESender()
        self._e2e_receiver: E2EReceiver | None = None
        self._cmd_signals: dict[str, Any] = {}
        self._last_cmd: list[Frame | None] = [None] * self.n_nodes
        # per node: the re-protected successor of each CMD frame of the current hold
        self._next_cmd: list[dict[bytes, Frame]] = [{} for _ in range(self.n_nodes)]
        self._cmd_ids: list[int] = []
        self._cmd_shared = False
        self._sync_id = 0x080
        if codec is None:
            return
        self._e2e_receiver = E2EReceiver(codec)
        self._sync_id = codec.arbitration_id("SYNC")
        specs = [codec.spec("CMD", i + 1) for i in range(self.n_nodes)]
        self._cmd_ids = [s.arbitration_id for s in specs]
        # CMD_1..n with one layout (ftcnet.dbc): the same signals give the same bytes
        # but for the E2E ones (CRC in byte 0, alive counter in the low nibble of byte
        # 1, checked by the codec), so one encoding, re-protected, serves every node
        self._cmd_shared = all(
            s.e2e and s.dlc == specs[0].dlc and s.signals == specs[0].signals for s in specs
        )

    def start_cycle(self, t_s: float) -> list[Frame]:
        """Open the control cycle at ``t_s``: SYNC, then CMD_1..n.

        The commands are decided from the statuses received so far (those of the
        previous cycle), see :meth:`step`.
        """
        codec = self.codec
        rx = self._e2e_receiver
        if codec is None or rx is None:
            raise ParameterError("start_cycle needs a codec; use step() without frames")
        self.step(t_s)
        rx.new_cycle()
        sender = self._e2e_sender
        # SYNC is one unsigned 32-bit little-endian counter at bit 0 (ftcnet.dbc);
        # packing it directly gives the codec's bytes (tested) at a fraction of the cost.
        # (new_tuple: Frame(...) without the NamedTuple's Python-level __new__)
        out = [_new(Frame, (self._sync_id, (self.cycle & 0xFFFFFFFF).to_bytes(4, "little"), 0.0))]
        sig = self._cmd_signals
        last = self._last_cmd
        ids = self._cmd_ids
        shared_key: tuple[float, int, int, int, int] | None = None
        shared_data = b""
        for i, c in enumerate(self.commands):
            prev = last[i]
            if prev is not None and not c.changed:
                # same signals as last cycle: only the alive counter and CRC change.
                # The coordinator's own sender gives CMD_i's counters and every CMD_i
                # frame passes through last[i], so prev's bytes determine the next
                # counter and the re-protected frame: a hold repeats 15 frames.
                successors = self._next_cmd[i]
                nxt = successors.get(prev.data)
                if nxt is None:
                    nxt = successors[prev.data] = sender.protect(prev)
                else:
                    sender.next_counter(ids[i])  # the counter protect() would draw
                fr = nxt
            else:
                self._next_cmd[i].clear()
                r = c.reference_mm
                r = 0.0 if r < 0.0 else (_REF_MAX_MM if r > _REF_MAX_MM else r)
                key = (r, c.mode, c.faulty_node, c.fault_class, c.iteration)
                if key == shared_key:
                    # the previous node's encoding with this node's id, counter and CRC
                    fr = sender.protect(_new(Frame, (ids[i], shared_data, 0.0)))
                else:
                    sig["reference_mm"] = r
                    sig["mode"] = c.mode
                    sig["faulty_node"] = c.faulty_node
                    sig["fault_class"] = c.fault_class
                    sig["iteration"] = c.iteration
                    fr = codec.encode("CMD", i + 1, sig, e2e=sender)
                    if self._cmd_shared:
                        shared_key, shared_data = key, fr.data
                c.changed = False
            last[i] = fr
            out.append(fr)
        self.cycle += 1
        return out

    def handle(self, frame: Frame, t_s: float) -> None:
        """Consume a frame from a node: STATUS, COND, EMCY or HEARTBEAT.

        Frames the coordinator does not use (SYNC, CMD, unknown ids) are ignored;
        frames that fail decoding or E2E protection are counted in
        ``frames_rejected`` and dropped.
        """
        aid = frame.arbitration_id
        if aid < 0x081 or (0x100 <= aid < 0x180):
            return
        rx = self._e2e_receiver
        if rx is None:
            raise ParameterError("handle needs a codec; use observe_status() without frames")
        decoded = rx.receive_shared(frame)  # the codec's payload: read, never changed
        if decoded is None:
            self.frames_rejected += 1
            return
        name = decoded.name
        node = decoded.node
        sig = decoded.signals
        if node is None or not 1 <= node <= self.n_nodes:
            return
        if name == "STATUS":
            self.observe_status(
                node,
                t_s,
                sig["length_mm"],
                sig["velocity_mm_s"],
                sig["voltage_v"],
                sig["perf_index_mm_s"],
            )
        elif name == "COND":
            self.observe_condition(
                node,
                t_s,
                sig["k_mm_s_v"],
                sig["tau_s"],
                sig["resistance_ohm"],
                sig["confidence_pct"],
                sig["health"],
                sig["eps_s"],
            )
        elif name == "EMCY":
            self.observe_emergency(node, t_s, sig["fault_code"], sig["fault_class"],
                                   sig["node_state"])
        elif name == "HEARTBEAT":
            self.observe_heartbeat(node, t_s, sig["node_state"])

    # ------------------------------------------------------------------ inputs
    def observe_status(
        self,
        node: int,
        t_s: float,
        length_mm: float,
        velocity_mm_s: float,
        voltage_v: float,
        perf_index_mm_s: float,
    ) -> None:
        """Record node ``node``'s STATUS (the decoded signals)."""
        v = self.views[node - 1]
        v.update_status(t_s, float(length_mm), float(velocity_mm_s), float(voltage_v),
                        float(perf_index_mm_s), self._stuck_speed_mm_s,
                        self._runaway_speed_mm_s, self._drive_v)
        self._y[node - 1] = v.length_mm
        if v.silent:
            v.silent = False
            self.events.record(t_s, EventKind.ALARM, node, None, reason="status resumed")

    def observe_condition(
        self,
        node: int,
        t_s: float,
        k_mm_s_v: float,
        tau_s: float,
        resistance_ohm: float,
        confidence_pct: float,
        health: int,
        eps_s: float,
    ) -> None:
        """Record node ``node``'s COND (the decoded condition data)."""
        self.views[node - 1].update_condition(
            t_s, float(k_mm_s_v), float(tau_s), float(resistance_ohm),
            float(confidence_pct), int(health), float(eps_s)
        )

    def observe_emergency(
        self, node: int, t_s: float, fault_code: int, fault_class: int, node_state: int
    ) -> None:
        """Record node ``node``'s EMCY; a cleared class (HEALTHY) clears the view's.

        An EMCY that announces a class other than the node's previous one (none before
        the first), or the same fault class with another fault code, is logged as a
        ``diagnosis`` event: the node's own verdict, with its fault code and state (a
        class outside :class:`FaultClass` as UNKNOWN). A node repeats the EMCY of its
        class, with the repeat's count in the code's low nibble, when it sees a new
        fault of that class (fault type 2 after type 1): that fault's detection. The
        same frame twice (a device re-sending it) logs once.
        """
        v = self.views[node - 1]
        fc = int(fault_class)
        new = None if fc == FaultClass.HEALTHY else fc
        code = int(fault_code)
        if new != v.emcy_class or (new is not None and code != v.emcy_code):
            if self._receding and fc == _LOE_VALUE and self.phase is _MONITORING:
                self._early = True  # the node's own diagnosis starts the procedure
            if (fc in _TOTAL_FAILURE_VALUES and node == self._faulty
                    and (self.phase is _RECONFIGURING or self.phase is _LOCAL_WAIT)):
                self._escalate = True  # the node being accommodated failed totally
            cls = FaultClass(fc) if fc in _FAULT_CLASS_VALUES else FaultClass.UNKNOWN
            self.events.record(t_s, EventKind.DIAGNOSIS, node, cls,
                               fault_code=int(fault_code), node_state=int(node_state))
        v.emcy_class = new
        v.emcy_code = int(fault_code)
        v.node_state = int(node_state)

    def observe_heartbeat(self, node: int, t_s: float, node_state: int) -> None:
        """Record node ``node``'s HEARTBEAT; leaving OPERATIONAL raises an alarm."""
        v = self.views[node - 1]
        state = int(node_state)
        if v.node_state == _OPERATIONAL and state != _OPERATIONAL:
            self.events.record(
                t_s, EventKind.ALARM, node, None,
                reason=f"node left OPERATIONAL ({_state_name(state)})",
            )
        v.node_state = state

    # ------------------------------------------------------------------ procedure
    def step(self, t_s: float) -> None:
        """Advance the procedure of Fig. 7 to ``t_s`` and update :attr:`commands`."""
        self._check_silence(t_s)
        y = self._y
        edge = 0
        if self._reported or self._all_reported():
            edge = self.monitor.update(y)
        phase = self.phase
        self._phase_cycles += 1
        if phase is _MONITORING:
            if edge == DETECTED or self._early:
                self._early = False
                self._detect(t_s)
            elif (not self.monitor.synchronised and self._revisable
                  and self._phase_cycles % _RECHECK_CYCLES == 0):
                self._revise(t_s)
        elif phase is _ISOLATING:
            if edge == RESYNCED:
                self._recover(t_s, transient=True)
            elif self._pending:
                # isolated on the position only: wait for conclusive evidence
                if self._phase_cycles % _RECHECK_CYCLES == 0:
                    self._revise(t_s)
                if self._pending and t_s - self._t_detect >= self._unknown_deadline_s:
                    self._pending = False
                    self._respond(t_s, self.diagnosis)  # type: ignore[arg-type]
            else:
                iso = isolate(
                    self.views,
                    self.config,
                    allow_fallback=t_s - self._t_detect >= self.config.isolation_wait_s,
                )
                if iso is not None:
                    self._isolated(t_s, iso)
        elif phase is _LOCAL_WAIT or phase is _RECONFIGURING:
            if self._escalate:
                self._escalate = False
                self._revise(t_s, escalate=True)  # to HOLDING / STOPPED
            elif self._revisable and self._phase_cycles % _RECHECK_CYCLES == 0:
                self._revise(t_s)  # may switch to HOLDING / STOPPED
            if self.phase is _LOCAL_WAIT:
                if edge == RESYNCED:
                    self._recover(t_s)
                elif t_s - self._t_phase >= self.config.local_grace_s:
                    self._start_iteration(t_s, 1)
            elif self.phase is _RECONFIGURING:
                if edge == RESYNCED and not self._rh:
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
                    after_s=t_s - self._t_detect, action="hold",
                )
        self._fill_commands(t_s)

    @property
    def _faulty(self) -> int:
        return self.diagnosis.node if self.diagnosis is not None else 0

    @property
    def _fault_class(self) -> FaultClass | None:
        return self.diagnosis.fault_class if self.diagnosis is not None else None

    def _set_phase(self, phase: Phase, t_s: float) -> None:
        self.phase = phase
        self._t_phase = t_s
        self._phase_cycles = 0

    def _eps(self) -> list[float]:
        return [v.eps_s for v in self.views]

    def _detect(self, t_s: float) -> None:
        m = self.monitor
        self._t_detect = t_s
        self.events.record(
            t_s, EventKind.DETECTION, 0, None,
            deviation_mm=m.deviation_mm, delta_mm=m.delta_mm,
            highest=m.i_max + 1, lowest=m.i_min + 1,
        )
        self._set_phase(Phase.ISOLATING, t_s)

    def _isolated(self, t_s: float, iso: Isolation) -> None:
        self.diagnosis = iso
        self.events.record(
            t_s, EventKind.ISOLATION, iso.node, iso.fault_class,
            evidence=iso.evidence, score=iso.score, after_detection_s=t_s - self._t_detect,
        )
        self._log_class(t_s, iso)
        if iso.fault_class == FaultClass.UNKNOWN:
            self._pending = True  # respond once the class is known, or at the deadline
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
        v = self.views[iso.node - 1]
        self.events.record(
            t_s, EventKind.CLASSIFICATION, iso.node, iso.fault_class,
            evidence=iso.evidence, k_mm_s_v=v.k_mm_s_v, tau_s=v.tau_s,
            resistance_ohm=v.resistance_ohm, confidence_pct=v.confidence_pct,
            perf_index_mm_s=[w.perf_index_mm_s for w in self.views], **extra,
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
        old = self.diagnosis
        iso = isolate(self.views, self.config)
        if iso is None or old is None:
            return
        worse = escalate and iso.node == old.node and iso.total_failure and (
            not old.total_failure)
        if _RANK[iso.evidence] <= _RANK[old.evidence] and not worse:
            return
        final = self.phase is Phase.HOLDING or self.phase is Phase.STOPPED
        if final and (iso.node != old.node or not iso.total_failure):
            return  # a hold or stop is only revised for the same node's total failure
        self.diagnosis = iso
        if iso.node == old.node and iso.fault_class == old.fault_class:
            return  # same verdict, stronger evidence
        if iso.node != old.node:
            self.events.record(
                t_s, EventKind.ISOLATION, iso.node, iso.fault_class,
                evidence=iso.evidence, score=iso.score,
                after_detection_s=t_s - self._t_detect, replaces_node=old.node,
            )
        self._log_class(t_s, iso, reclassified_from=old.fault_class.name,
                        previous_evidence=old.evidence)
        if self._pending:
            self._pending = False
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
        if strategy not in ("paper", "combined"):
            self.events.record(
                t_s, EventKind.ALARM, iso.node, iso.fault_class,
                reason=f"total failure ({iso.fault_class.name}); strategy "
                f"{strategy!r} does not respond",
            )
            self._set_phase(Phase.MONITORING, t_s)
        elif iso.fault_class == FaultClass.LOCK_IN_PLACE:
            safe = self.views[iso.node - 1].length_mm
            self._hold_mm = [safe] * self.n_nodes
            self.events.record(
                t_s, EventKind.RECONFIGURATION, iso.node, iso.fault_class,
                action="hold", safe_reference_mm=safe, eps_s=self._eps(),
                deviation_mm=self.monitor.deviation_mm,
            )
            self._set_phase(Phase.HOLDING, t_s)
        else:
            self._hold_mm = [w.length_mm for w in self.views]
            healthy = [w.node for w in self.views if w.node != iso.node]
            self.events.record(
                t_s, EventKind.SAFE_STOP, iso.node, iso.fault_class,
                stopped=healthy, length_mm=list(self._hold_mm),
            )
            self.events.record(
                t_s, EventKind.ALARM, iso.node, iso.fault_class,
                reason=f"total failure ({iso.fault_class.name}): healthy actuators "
                "stopped",
            )
            self._set_phase(Phase.STOPPED, t_s)

    def _next_iteration(self, t_s: float) -> None:
        if self._rh:
            # no bound and no end on re-synchronisation: the episode lasts while the
            # faulty node reports its fault; the iteration number cycles
            # 1..max_iterations (a new number is what makes the nodes solve again), and
            # only the episode's first iteration is announced with iteration 0
            if self._reports_healthy(self._faulty, t_s):
                self._recover(t_s, cleared=True)
                return
            self._start_iteration(t_s, self.iteration % self.config.max_iterations + 1)
            self._arm = False
            return
        if self.iteration < self.config.max_iterations:
            self._start_iteration(t_s, self.iteration + 1)
            return
        self.events.record(
            t_s, EventKind.ALARM, self._faulty, self._fault_class,
            reason="iteration bound reached without re-synchronisation",
            iterations=self.iteration,
            deviation_mm=self.monitor.deviation_mm,
        )
        self._end_episode()

    def _start_iteration(self, t_s: float, iteration: int) -> None:
        if self.iteration == 0:  # a new episode
            d = self.diagnosis
            self._rh = self._receding and d is not None and d.evidence == "supervisor"
            self._t_episode = t_s
        self.iteration = iteration
        self._arm = iteration == 1
        self.events.record(
            t_s, EventKind.RECONFIGURATION, self._faulty, self._fault_class,
            action="retune", iteration=iteration, eps_s=self._eps(),
            deviation_mm=self.monitor.deviation_mm,
        )
        self._set_phase(Phase.RECONFIGURING, t_s)

    def _recover(self, t_s: float, transient: bool = False, cleared: bool = False) -> None:
        data: dict[str, Any] = {
            "deviation_mm": self.monitor.deviation_mm,
            "peak_mm": self.monitor.peak_mm,
            "after_s": t_s - self._t_detect,
            "eps_s": self._eps(),
            "iterations": self.iteration,
        }
        if transient:
            data["transient"] = True
        if cleared:
            data["cleared"] = True
        self.events.record(t_s, EventKind.RECOVERY, self._faulty, self._fault_class, **data)
        if cleared:
            # the fault is gone, not accommodated: no diagnosis to latch, so the CMD
            # frames name no faulty node and the nodes return to their own eps
            self.diagnosis = None
        self._end_episode()

    def _reports_healthy(self, node: int, t_s: float) -> bool:
        """Node ``node``'s own reports say it is healthy again: its last EMCY was
        HEALTHY, or a COND received since the episode started says so (COND repeats
        every 100 ms: a lost EMCY does not keep an episode alive)."""
        v = self.views[node - 1]
        if v.emcy_class is None:
            return True
        return v.health == _HEALTHY and (
            v.t_cond_s > self._t_episode + 2.0 * self.config.period_s)

    def _end_episode(self) -> None:
        self._rh = False
        self._pending = False
        self.iteration = 0
        self.phase = Phase.MONITORING
        self._phase_cycles = 0

    def _check_silence(self, t_s: float) -> None:
        limit = self._timeout_cycles
        for v in self.views:
            if v.fresh:
                v.fresh = False
                v.missed_cycles = 0
                continue
            v.missed_cycles += 1
            if not v.silent and v.missed_cycles >= limit:
                v.silent = True
                self.events.record(
                    t_s, EventKind.ALARM, v.node, None,
                    reason="status timeout",
                    last_status_s=v.t_status_s if v.t_status_s > -math.inf else None,
                )

    def _fill_commands(self, t_s: float) -> None:
        phase = self.phase
        diag = self.diagnosis
        faulty = diag.node if diag is not None else 0
        fclass = int(diag.fault_class) if diag is not None else _HEALTHY
        if phase is _HOLDING or phase is _STOPPED:
            mode = _HOLD if phase is _HOLDING else _SAFE_STOP
            for c, r in zip(self.commands, self._hold_mm, strict=True):
                c.set(r, mode, faulty, fclass, 0)
            return
        r = self.reference.value_mm(t_s)
        if phase is _RECONFIGURING:
            mode = _RECONFIGURE
            if self._arm:  # first cycle of an episode: iteration 0 announces it
                self._arm = False
                it = 0
            else:
                it = self.iteration
        else:
            mode = _RUN
            it = 0
        for c in self.commands:
            c.set(r, mode, faulty, fclass, it)

    # ------------------------------------------------------------------ queries
    def node_lost(self, node: int, t_s: float, cycles: int) -> None:
        """Node ``node`` is gone (no STATUS for ``cycles`` cycles: its process, board
        or cable): a failed actuator whose rope position is unknown.

        Logs an ``alarm`` and a ``safe_stop`` of the others at their last lengths
        (diagnosis: the node, class UNKNOWN, status evidence) and ends in ``STOPPED``.
        A HIL coordinator process calls it; the lockstep engine never loses a node.
        """
        require_int_in_range("node", node, 1, self.n_nodes)
        v = self.views[node - 1]
        self.events.record(
            t_s, EventKind.ALARM, node, FaultClass.UNKNOWN,
            reason=f"node lost: no STATUS for {cycles} cycles, rope position unknown",
            last_status_s=v.t_status_s if v.t_status_s > -math.inf else None,
        )
        if self.phase is Phase.STOPPED:
            return
        self.diagnosis = Isolation(node, FaultClass.UNKNOWN, "status", float(cycles))
        self._pending = False
        self._hold_mm = [w.length_mm for w in self.views]
        self.events.record(
            t_s, EventKind.SAFE_STOP, node, FaultClass.UNKNOWN,
            stopped=[w.node for w in self.views if w.node != node],
            length_mm=list(self._hold_mm), reason="node lost",
        )
        self._set_phase(Phase.STOPPED, t_s)
        self._fill_commands(t_s)

    def command(self, node: int) -> tuple[float, int, int, int, int]:
        """The last command of node ``node`` (1-based), see :meth:`Command.as_tuple`."""
        return self.commands[node - 1].as_tuple()

    @property
    def deviation_mm(self) -> float:
        """The spread max y - min y of the last checked cycle, mm."""
        return self.monitor.deviation_mm

    def summary(self) -> dict[str, Any]:
        """A JSON-ready summary: phase, diagnosis, iteration, rejected frames."""
        d = self.diagnosis
        return {
            "phase": str(self.phase),
            "faulty_node": d.node if d is not None else 0,
            "fault_class": d.fault_class.name if d is not None else None,
            "evidence": d.evidence if d is not None else None,
            "iteration": self.iteration,
            "frames_rejected": self.frames_rejected,
        }
