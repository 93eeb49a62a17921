"""The control coordinator of Figs. 4a and 7: the frame protocol around the procedure.

Each control period the engine (or the HIL runner) calls :meth:`Coordinator.start_cycle`,
which checks the nodes' silence, lets the decision class
(:class:`~ftcnet.coordinator.procedure.Procedure`, the Fig. 7 procedure) decide on the
latest condition data, and returns the SYNC frame and one CMD frame per node. Frames from
the nodes go to :meth:`Coordinator.handle`, which updates the coordinator's view of each
node (:class:`~ftcnet.coordinator.view.NodeView`).
"""

from __future__ import annotations

import math
from typing import Any, Final

from ftcnet.checks import require_int_in_range
from ftcnet.coordinator.config import CoordinatorConfig
from ftcnet.coordinator.events import EventKind, EventLog
from ftcnet.coordinator.isolation import Isolation
from ftcnet.coordinator.monitor import SyncMonitor
from ftcnet.coordinator.procedure import Episode, Phase, Procedure
from ftcnet.coordinator.reference import ReferenceProfile
from ftcnet.coordinator.view import NodeView
from ftcnet.errors import CodecError, ConfigurationError, ParameterError
from ftcnet.fieldbus.codec import Codec
from ftcnet.fieldbus.e2e import E2EReceiver, E2ESender
from ftcnet.fieldbus.enums import FaultClass, Mode, NodeState
from ftcnet.fieldbus.frame import Frame
from ftcnet.fieldbus.frame import new_tuple as _new

__all__ = ["Command", "Coordinator", "Phase"]

_HEALTHY: Final = int(FaultClass.HEALTHY)
_RUN: Final = int(Mode.RUN)
_OPERATIONAL: Final = int(NodeState.OPERATIONAL)
_STOPPED_STATE: Final = int(NodeState.STOPPED)
_FAULT_CLASS_VALUES: Final = frozenset(int(c) for c in FaultClass)


def _state_name(state: int) -> str:
    try:
        return NodeState(state).name
    except ValueError:
        return str(state)




class Command:
    """The content of one node's CMD frame (mutable, reused every cycle).

    Attributes
    ----------
    reference_mm : float
        The reference rope length, mm.
    mode, faulty_node, fault_class, iteration, faulty_mask, sto, brake : int
        The other CMD signals (docs/interfaces.md); ``mode`` and ``fault_class`` are the
        plain int values of :class:`~ftcnet.fieldbus.enums.Mode` and
        :class:`~ftcnet.fieldbus.enums.FaultClass` (equal to the members; plain ints
        take the codec's fast path).
    changed : bool
        Whether the signals changed since the last CMD frame was encoded (an unchanged
        frame is only re-protected: new alive counter and CRC).
    """

    __slots__ = ("brake", "changed", "fault_class", "faulty_mask", "faulty_node",
                 "iteration", "mode", "reference_mm", "sto")

    def __init__(self) -> None:
        self.reference_mm = 0.0
        self.mode: int = _RUN
        self.faulty_node = 0
        self.fault_class: int = _HEALTHY
        self.iteration = 0
        self.faulty_mask = 0
        self.sto = 0
        self.brake = 0
        self.changed = True

    def set(self, reference_mm: float, mode: int, faulty_node: int, fault_class: int,
            iteration: int, faulty_mask: int = 0, sto: int = 0, brake: int = 0) -> None:
        """Set the signals; ``changed`` records whether any differs from before.

        Parameters
        ----------
        reference_mm : float
            The reference rope length, mm.
        mode : int
            The :class:`~ftcnet.fieldbus.enums.Mode` value.
        faulty_node : int
            The node under accommodation, 1-based; 0 for none.
        fault_class : int
            Its :class:`~ftcnet.fieldbus.enums.FaultClass` value.
        iteration : int
            The reconfiguration iteration, 0 .. 15 (0 outside one).
        faulty_mask : int, optional
            Every diagnosed faulty node, bit n-1 for node n (default 0).
        sto : int, optional
            1 cuts this node's drive (safe torque off); default 0.
        brake : int, optional
            1 engages this node's winch brake; default 0.
        """
        if (reference_mm != self.reference_mm or mode != self.mode
                or faulty_node != self.faulty_node or fault_class != self.fault_class
                or iteration != self.iteration or faulty_mask != self.faulty_mask
                or sto != self.sto or brake != self.brake):
            self.reference_mm = reference_mm
            self.mode = mode
            self.faulty_node = faulty_node
            self.fault_class = fault_class
            self.iteration = iteration
            self.faulty_mask = faulty_mask
            self.sto = sto
            self.brake = brake
            self.changed = True

    def as_tuple(self) -> tuple[float, int, int, int, int]:
        """``(reference_mm, mode, faulty_node, fault_class, iteration)``."""
        return (self.reference_mm, self.mode, self.faulty_node, self.fault_class,
                self.iteration)


class Coordinator:
    """The control coordinator: reference, SYNC and CMD producer, Fig. 7 procedure.

    Parameters
    ----------
    config : CoordinatorConfig
        Thresholds, strategy and timings (:class:`CoordinatorConfig`), fixed for the
        coordinator's life (it keeps values of it as attributes).
    reference : ReferenceProfile
        The reference rope length r(t) for every node.
    codec : Codec or None
        The fieldbus codec (``ftcnet.fieldbus.Codec``) used to encode SYNC/CMD and
        decode the nodes' frames; ``None`` runs the logic without frames
        (:meth:`step`, :meth:`observe_status`, :meth:`observe_condition`).
    n_nodes : int
        Number of nodes, 1..15 (node numbers 1..n_nodes).

    Attributes
    ----------
    events : EventLog
        The time-stamped :class:`~ftcnet.coordinator.events.EventLog`.
    views : list[NodeView]
        One :class:`NodeView` per node, in node order.
    commands : list[Command]
        One :class:`Command` per node: the content of the last CMD frames.
    procedure : Procedure
        The decisions of Fig. 7 (:class:`~ftcnet.coordinator.procedure.Procedure`);
        ``monitor``, ``phase``, ``episode``, ``diagnosis`` and ``iteration`` are its.
    cycle : int
        Number of SYNC frames sent (the SYNC ``cycle`` signal, mod 2**32).
    frames_rejected : int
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
        self._filter_s: float = config.length_filter_s
        self.reference = reference
        self.codec = codec
        self.events = EventLog()
        self.views = [NodeView(i + 1) for i in range(self.n_nodes)]
        self.commands = [Command() for _ in range(self.n_nodes)]
        self.procedure = Procedure(config, self.events, self.n_nodes)
        self.cycle = 0
        self.frames_rejected = 0
        self._y = [math.nan] * self.n_nodes
        self._timeout_cycles = config.cycles(config.status_timeout_s)
        # the frames of each node, valid or not: its signs of life (the watchdog)
        self._life: dict[int, NodeView] = {}
        #: the raw frames reach :meth:`observe` (a SecOC stack in front): :meth:`handle`
        #: then leaves the signs of life and the foreign ids to it
        self.observes_raw = False
        # frames with an id of no message of the database, this cycle; and cycles in a
        # row with more than babble_frames of them (the babbling-idiot test)
        self._known_ids: frozenset[int] = frozenset()
        self._foreign = 0
        self._foreign_cycles = 0
        self._foreign_min_id = 0x800  # the highest-priority unexpected id of the cycle
        self._last_id = 0x7FF  # the lowest-priority id of the database
        self._suspects = 0  # nodes silent for watchdog_cycles, not heard since
        # every rope in a safe stop for good (latched): a node silent for the status
        # timeout, a node lost (node_lost), a babbler above the schedule (bus_babbling)
        self._stopped_for_good = False
        #: Nodes on their own watchdog's brake (node state STOPPED in their last EMCY or
        #: HEARTBEAT): every rope stops with them, the reference paused, until each is
        #: OPERATIONAL again (docs/design.md §19.5).
        self.stopped_nodes = 0
        #: Pauses started for a node on its watchdog's brake.
        self.watchdog_pauses = 0
        # a pause lasts at least the status timeout (10 cycles): every node has then had
        # its SAFE_STOP (lost 10 times in a row: 0.19^10 at 10 % loss), every rope is
        # on its brake, and all resume from rest together
        self._pause_dwell_s = self._timeout_cycles * config.period_s
        self._pause_end_s = -math.inf
        # the reference's rate while a node is silent: down to 0 and back to 1 by at
        # most period / governor_slew_s a cycle (a sudden stop of the reference looks
        # like a runaway to the nodes' own diagnosis: the rope moves against the drive)
        self._silence_rate = 1.0
        self._silence_slew = config.period_s / config.governor_slew_s
        #: Holds the watchdog started on a silent node (each released or latched).
        self.watchdog_holds = 0
        # silent this many cycles: failed for good (the status timeout, at least
        # watchdog_cycles)
        self._watchdog_cycles = config.watchdog_cycles
        self._latch_cycles = max(self._watchdog_cycles, self._timeout_cycles)
        self._babble_frames = config.babble_frames
        self._reported = False
        self._ref_lag_s = 0.0
        self._t_last = -math.inf
        self._r_last = math.nan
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
        self._sync_id = -1
        self._sent_ids: frozenset[int] = frozenset()
        if codec is None:
            return
        self._e2e_receiver = E2EReceiver(codec)
        self._sync_id = codec.arbitration_id("SYNC")
        specs = [codec.spec("CMD", i + 1) for i in range(self.n_nodes)]
        self._cmd_ids = [s.arbitration_id for s in specs]
        # the frames the coordinator sends, not consumed when they come back
        self._sent_ids = frozenset({self._sync_id, *self._cmd_ids})
        # a node's frames and, with SecOC, their cryptographic PDUs (SEC<message>)
        for name in ("STATUS", "COND", "EMCY", "HEARTBEAT", "SECSTATUS", "SECCOND",
                     "SECEMCY", "SECHEARTBEAT"):
            for i in range(self.n_nodes):
                try:
                    self._life[codec.arbitration_id(name, i + 1)] = self.views[i]
                except CodecError:  # a database without the message: no sign of it
                    pass
        self._known_ids = frozenset(s.arbitration_id for s in codec.specs)
        self._last_id = max(self._known_ids)
        # the CMD reference's range (ftcnet.dbc): references are clipped to it
        ref = specs[0].signal("reference_mm")
        self._ref_lo, self._ref_hi = float(ref.minimum), float(ref.maximum)
        # SYNC as one unsigned counter at bit 0 (ftcnet.dbc) is packed directly: the
        # codec's bytes (tested) at a fraction of the cost; another layout is encoded
        sync = codec.spec("SYNC")
        (cyc,) = sync.signals if len(sync.signals) == 1 else (None,)
        self._sync_packed = cyc is not None and (
            cyc.name == "cycle" and cyc.start == 0 and not cyc.signed and cyc.scale == 1
            and cyc.offset == 0 and cyc.minimum == 0 and cyc.maximum == (1 << cyc.length) - 1
        )
        self._sync_dlc = sync.dlc
        self._sync_mask = (1 << cyc.length) - 1 if cyc is not None else 0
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

        Parameters
        ----------
        t_s : float
            The cycle's time, s.

        Returns
        -------
        list[Frame]
            SYNC, then CMD_1 .. CMD_n (E2E-protected), to send in that order.

        Raises
        ------
        ParameterError
            The coordinator has no codec.
        """
        codec = self.codec
        rx = self._e2e_receiver
        if codec is None or rx is None:
            raise ParameterError("start_cycle needs a codec; use step() without frames")
        self.step(t_s)
        rx.new_cycle()
        sender = self._e2e_sender
        # (new_tuple: Frame(...) without the NamedTuple's Python-level __new__)
        if self._sync_packed:
            payload = (self.cycle & self._sync_mask).to_bytes(self._sync_dlc, "little")
            out = [_new(Frame, (self._sync_id, payload, 0.0))]
        else:
            out = [codec.encode("SYNC", None, {"cycle": self.cycle & self._sync_mask})]
        sig = self._cmd_signals
        last = self._last_cmd
        ids = self._cmd_ids
        shared_key: tuple[float, int, int, int, int, int, int, int] | None = None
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
                r = self._ref_lo if r < self._ref_lo else (self._ref_hi if r > self._ref_hi else r)
                key = (r, c.mode, c.faulty_node, c.fault_class, c.iteration,
                       c.faulty_mask, c.sto, c.brake)
                if key == shared_key:
                    # the previous node's encoding with this node's id, counter and CRC
                    fr = sender.protect(_new(Frame, (ids[i], shared_data, 0.0)))
                else:
                    sig["reference_mm"] = r
                    sig["mode"] = c.mode
                    sig["faulty_node"] = c.faulty_node
                    sig["fault_class"] = c.fault_class
                    sig["iteration"] = c.iteration
                    sig["faulty_mask"] = c.faulty_mask
                    sig["sto"] = c.sto
                    sig["brake"] = c.brake
                    fr = codec.encode("CMD", i + 1, sig, e2e=sender)
                    if self._cmd_shared:
                        shared_key, shared_data = key, fr.data
                c.changed = False
            last[i] = fr
            out.append(fr)
        self.cycle += 1
        return out

    def observe(self, frame: Frame) -> None:
        """See a frame as it is on the bus, before any authentication (SecOC).

        Behind a SecOC stack (:class:`ftcnet.fieldbus.secoc.SecureEndpoint`) the
        coordinator receives only verified frames, so a corrupted frame would look like
        silence and a babbler's foreign ids would never arrive: the stack shows every
        raw frame here first (its ``observer``), and :meth:`handle` no longer counts
        them (``observes_raw``). A frame with one of a node's ids, or of their
        cryptographic PDUs, is a sign of life (a CiA 301 heartbeat consumer does not
        authenticate either: docs/design.md §19.5 says what a forger can do with it);
        an id of no message in the database is a foreign one for the babble check.

        Parameters
        ----------
        frame : Frame
            A frame received from the bus, as it is.
        """
        aid = frame.arbitration_id
        if aid in self._sent_ids:
            return
        life = self._life.get(aid)
        if life is not None:
            life.heard = True
        elif aid not in self._known_ids:
            self._foreign += 1
            if aid < self._foreign_min_id:
                self._foreign_min_id = aid

    def handle(self, frame: Frame, t_s: float) -> None:
        """Consume a frame from a node: STATUS, COND, EMCY or HEARTBEAT.

        Frames the coordinator does not use (SYNC, CMD, unknown ids) are ignored;
        frames that fail decoding or E2E protection are counted in
        ``frames_rejected`` and dropped.

        Parameters
        ----------
        frame : Frame
            The frame received.
        t_s : float
            The time it was received, s.

        Raises
        ------
        ParameterError
            The coordinator has no codec.
        """
        aid = frame.arbitration_id
        if aid in self._sent_ids:
            return
        rx = self._e2e_receiver
        if rx is None:
            raise ParameterError("handle needs a codec; use observe_status() without frames")
        life = self._life.get(aid)
        if not self.observes_raw:
            # a sign of life, whether or not the frame is valid; a foreign id counted
            self.observe(frame)
        if life is None and aid not in self._known_ids:
            return  # an unexpected id (a babbler's, a foreign device's)
        decoded = rx.receive_shared(frame)  # the codec's payload: read, never changed
        if decoded is None:
            self.frames_rejected += 1
            if life is not None:
                life.rejected += 1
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
        """Record node ``node``'s STATUS (the decoded signals).

        Parameters
        ----------
        node : int
            The node, 1-based.
        t_s : float
            The time the STATUS was received, s.
        length_mm : float
            The rope length measured, mm.
        velocity_mm_s : float
            The rope speed, mm/s.
        voltage_v : float
            The motor voltage applied, V.
        perf_index_mm_s : float
            The node's performance index, mm s.
        """
        v = self.views[node - 1]
        v.update_status(t_s, float(length_mm), float(velocity_mm_s), float(voltage_v),
                        float(perf_index_mm_s), self._stuck_speed_mm_s,
                        self._runaway_speed_mm_s, self._drive_v, self._filter_s)
        self._y[node - 1] = v.length_f_mm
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
        """Record node ``node``'s COND (the decoded condition data).

        Parameters
        ----------
        node : int
            The node, 1-based.
        t_s : float
            The time the COND was received, s.
        k_mm_s_v : float
            The identified velocity gain, mm/s per V.
        tau_s : float
            The identified time constant, s.
        resistance_ohm : float
            The estimated circuit resistance, ohm.
        confidence_pct : float
            The identification's confidence, %.
        health : int
            The node's :class:`~ftcnet.fieldbus.enums.FaultClass` value.
        eps_s : float
            The IMC filter time constant the node runs, s.
        """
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

        Parameters
        ----------
        node : int
            The node, 1-based.
        t_s : float
            The time the EMCY was received, s.
        fault_code : int
            The EMCY's fault code (CiA 301 style, the repeat count in its low nibble).
        fault_class : int
            The :class:`~ftcnet.fieldbus.enums.FaultClass` value announced.
        node_state : int
            The node's :class:`~ftcnet.fieldbus.enums.NodeState` value.
        """
        v = self.views[node - 1]
        fc = int(fault_class)
        new = None if fc == FaultClass.HEALTHY else fc
        code = int(fault_code)
        if new != v.emcy_class or (new is not None and code != v.emcy_code):
            # the node's own diagnosis may start the procedure, or escalate it
            self.procedure.report(node, fc)
            cls = FaultClass(fc) if fc in _FAULT_CLASS_VALUES else FaultClass.UNKNOWN
            self.events.record(t_s, EventKind.DIAGNOSIS, node, cls,
                               fault_code=int(fault_code), node_state=int(node_state))
        v.emcy_class = new
        v.emcy_code = int(fault_code)
        self._node_state(v, t_s, int(node_state))

    def observe_heartbeat(self, node: int, t_s: float, node_state: int) -> None:
        """Record node ``node``'s HEARTBEAT; leaving OPERATIONAL raises an alarm.

        Parameters
        ----------
        node : int
            The node, 1-based.
        t_s : float
            The time the HEARTBEAT was received, s.
        node_state : int
            The node's :class:`~ftcnet.fieldbus.enums.NodeState` value.
        """
        v = self.views[node - 1]
        state = int(node_state)
        if v.node_state == _OPERATIONAL and state != _OPERATIONAL and state != _STOPPED_STATE:
            # (STOPPED, the node's watchdog: _node_state's alarm)
            self.events.record(
                t_s, EventKind.ALARM, node, None,
                reason=f"node left OPERATIONAL ({_state_name(state)})",
            )
        self._node_state(v, t_s, state)

    def _node_state(self, v: NodeView, t_s: float, state: int) -> None:
        """Take node ``v``'s state; one on its watchdog's brake pauses every rope.

        A node in STOPPED holds its rope on its brake (its watchdog: no SYNC or CMD for
        its 3 cycles, on a lossy bus about once in 21,000 cycles): the rope lost its
        speed, which the winch takes about its time constant to regain. Driving on, the
        others would pull 65 mm ahead of it, a spread the fault diagnosis then blames on
        it. So every rope is stopped (SAFE_STOP, the reference paused) until each such
        node is OPERATIONAL again, for at least the status timeout (so every node has
        had its SAFE_STOP), and all resume from rest together.
        """
        was = v.node_state == _STOPPED_STATE
        now = state == _STOPPED_STATE
        v.node_state = state
        if was == now:
            return
        if now:
            self.stopped_nodes += 1
            if self.stopped_nodes == 1:
                self.watchdog_pauses += 1
                self._pause_end_s = t_s + self._pause_dwell_s
            self.events.record(
                t_s, EventKind.ALARM, v.node, None,
                reason="node left OPERATIONAL (STOPPED): on its watchdog's brake, every "
                       "rope stopped until it is OPERATIONAL again",
            )
        else:
            self.stopped_nodes -= 1
            self.events.record(
                t_s, EventKind.ALARM, v.node, None,
                reason=f"node {_state_name(state)} again after its watchdog's stop"
                       + (": the ropes resume" if self.stopped_nodes == 0 else ""),
            )

    # ------------------------------------------------------------------ procedure
    def step(self, t_s: float) -> None:
        """Advance the procedure of Fig. 7 to ``t_s`` and update :attr:`commands`.

        Parameters
        ----------
        t_s : float
            The cycle's time, s.
        """
        self._check_silence(t_s)
        y = self._y if (self._reported or self._all_reported()) else None
        ref = self.reference
        d = self.procedure.decide(t_s, self.views, y, ref.segment, self._r_last)
        faulty = d.faulty_node
        fclass = d.fault_class
        mode = d.mode
        paused = self.stopped_nodes > 0 or t_s < self._pause_end_s
        if self._stopped_for_good or paused:
            # a node silent for the status timeout or lost, or a babbler above the
            # schedule: every rope in a safe stop for good (SAFE_STOP: on its brake, the
            # procedure's hold as the reference); or a node on its watchdog's brake:
            # every rope on its brake until it is back (_node_state)
            mode = int(Mode.SAFE_STOP)
        hold = d.hold_mm
        mask = d.faulty_mask
        sto = d.sto_mask
        brake = d.brake_mask
        if hold is not None:
            for i, (c, r) in enumerate(zip(self.commands, hold, strict=True)):
                if not math.isfinite(r):
                    r = self._fallback_reference(t_s)
                c.set(r, mode, faulty, fclass, 0, mask, (sto >> i) & 1, (brake >> i) & 1)
            return
        rate = d.rate
        if not 0.0 <= rate <= 1.0:
            rate = 1.0  # (a NaN rate: never a NaN reference)
        w = self._silence_rate
        if paused:
            w = 0.0  # every rope on its brake: the profile waits for them (from rest)
        elif self._suspects:
            # a node silent for watchdog_cycles: the reference slows to a stop
            w = max(0.0, w - self._silence_slew)
        elif w < 1.0:
            w = min(1.0, w + self._silence_slew)
        self._silence_rate = w
        if w < rate:
            rate = w
        if rate != 1.0:
            # the reference governor: the profile advances at ``rate``; it keeps the
            # time it has lost (the profile resumes from where it slowed)
            self._ref_lag_s += (1.0 - rate) * (t_s - self._t_last if self._t_last > -math.inf
                                               else 0.0)
        self._t_last = t_s
        if paused:
            self._rewind(t_s)  # the profile set back to the braked ropes
        if not math.isfinite(self._ref_lag_s):
            self._ref_lag_s = 0.0
        r = self.reference.value_mm(t_s - self._ref_lag_s)
        if not math.isfinite(r):
            r = self._fallback_reference(t_s)
        self._r_last = r
        it = d.iteration
        fmask = d.follow_mask
        shift = d.follow_mm
        for i, c in enumerate(self.commands):
            # the others slow to the slowest (follow_band, Procedure._follow)
            ri = r + shift[i] if fmask and (fmask >> i) & 1 else r
            c.set(ri, mode, faulty, fclass, it, mask, (sto >> i) & 1, (brake >> i) & 1)

    def _rewind(self, t_s: float) -> None:
        """Move the reference governor to the braked ropes (a watchdog's pause).

        The ropes stop on their brakes a ramp's lag behind the reference ((eps + T_r)
        times the rate: about 240 mm at 60 mm/s). Resumed from there, every loop
        starts from rest against that error, and a retuned faulty winch saturates
        where the nominal ones do not. So while they stand, the profile is set back
        (the governor's lag grows) to the last time it stood at the leading rope: the
        longest when the reference is above every rope, the shortest when below, so
        that no rope is sent back (:meth:`ReferenceProfile.time_at_mm`, within the
        profile's monotone stretch). Where the profile moves towards the ropes instead
        (it turned while they still ran the other way), it is moved ahead to the time
        it has passed the last of them (:meth:`ReferenceProfile.time_ahead_mm`): the
        ropes are already there. A reference among the ropes stays. The restart is
        then a ramp's start from rest at the ropes, as at the run's start, and each
        node restarts its prefilter at its rope (docs/design.md §19.5).
        """
        lo = math.inf
        hi = -math.inf
        for y in self._y:
            if not y - y == 0.0:
                return  # a rope not measured yet (NaN, inf): nothing to move to
            lo = min(lo, y)
            hi = max(hi, y)
        ref = self.reference
        now = t_s - self._ref_lag_s
        r = ref.value_mm(now)
        if r > hi:
            back, ahead = hi, lo
        elif r < lo:
            back, ahead = lo, hi
        else:
            return
        tau = ref.time_at_mm(now, back)
        if tau == now:
            tau = ref.time_ahead_mm(now, ahead)
        if tau != now:
            self._ref_lag_s = t_s - tau

    def _check_silence(self, t_s: float) -> None:
        limit = self._timeout_cycles
        self._check_babble(t_s)
        for v in self.views:
            if v.heard or v.fresh:
                v.heard = False
                if v.suspect:
                    v.suspect = False
                    self._suspects -= 1
                    self.events.record(
                        t_s, EventKind.ALARM, v.node, None,
                        reason=f"node heard again after {v.silent_cycles} silent cycles: "
                               "the reference released",
                    )
                v.silent_cycles = 0
            elif v.t_status_s > -math.inf:
                v.silent_cycles += 1
                if v.silent_cycles == self._watchdog_cycles:
                    # treated as failed at once: the reference slows to a stop (step),
                    # the ropes come to rest near its last length; released when it
                    # is heard again (frames lost three times in a row on a lossy bus)
                    v.suspect = True
                    self._suspects += 1
                    self.watchdog_holds += 1
                    self.events.record(
                        t_s, EventKind.ALARM, v.node, FaultClass.UNKNOWN,
                        reason=f"node silent for {v.silent_cycles} cycles: the reference "
                               "stopping",
                        last_status_s=v.t_status_s,
                    )
                if v.silent_cycles == self._latch_cycles:
                    self.procedure.lost(v.node)
                    self._stopped_for_good = True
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

    def _check_babble(self, t_s: float) -> None:
        """The babbling-idiot test of the last cycle's frames (``babble_frames``)."""
        n = self._watchdog_cycles
        most = self._babble_frames
        count = self._foreign
        top = self._foreign_min_id
        self._foreign = 0
        self._foreign_min_id = 0x800
        self._foreign_cycles = self._foreign_cycles + 1 if count > most else 0
        if self._foreign_cycles == n:
            self.bus_babbling(t_s, count, top)
        for v in self.views:
            bad = v.rejected
            v.rejected = 0
            v.babble_cycles = v.babble_cycles + 1 if bad > most else 0
            if v.babble_cycles == n:
                # a node flooding its own ids: failed as a silent one (its frames
                # meaningless), the others held at its last length
                self.events.record(
                    t_s, EventKind.ALARM, v.node, FaultClass.UNKNOWN,
                    reason=f"node babbling: {bad} invalid frames with its ids in a cycle, "
                           f"{n} cycles in a row",
                )
                self.procedure.lost(v.node)

    def bus_babbling(self, t_s: float, frames: int, top_id: int = 0) -> None:
        """A participant floods the bus with ids of no message (``frames`` in the last
        cycle, for ``watchdog_cycles`` cycles; ``top_id`` the highest-priority of them);
        the sender is unknown (CAN frames carry none). An alarm always. With an id of
        higher priority than a message of the schedule, the bus's timing is no longer
        the schedule's (the flood preempts it): a safe stop of every node at its last
        length, the procedure ends in ``STOPPED``. With ids below the whole schedule,
        the flood only blocks each scheduled frame by at most one frame (the blocking
        term of the response-time analysis, which already counts it): the alarm alone.

        Parameters
        ----------
        t_s : float
            The time of the finding, s.
        frames : int
            The frames with unexpected ids in the last cycle.
        top_id : int, optional
            The highest-priority (lowest) of their ids (default 0).
        """
        preempts = top_id < self._last_id
        self.events.record(
            t_s, EventKind.ALARM, 0, FaultClass.UNKNOWN,
            reason=f"bus babbling: {frames} frames with unexpected ids in a cycle, "
                   f"{self._watchdog_cycles} cycles in a row, the highest-priority "
                   f"0x{top_id:03X} ({'above' if preempts else 'below'} the schedule)",
        )
        if preempts:
            self._stop_for_good(t_s, 0, "bus babbling")

    def _stop_for_good(self, t_s: float, node: int, reason: str,
                       isolation: Isolation | None = None) -> None:
        """Every rope in a safe stop at its last length, to the end (``node_lost``,
        ``bus_babbling``): SAFE_STOP from now on (:meth:`step`), the procedure ended in
        ``STOPPED`` with the ropes' lengths as its hold, unless it had stopped already
        (its hold stands). ``node`` (0: none) is the failed one, left out of the
        ``safe_stop`` event's ``stopped``; ``isolation`` its diagnosis."""
        self._stopped_for_good = True
        proc = self.procedure
        if proc.phase is Phase.STOPPED:
            return
        if isolation is not None:
            proc.episode.diagnose(isolation)
        # each rope's last length (a rope not heard of yet: the last reference sent)
        hold = [w.length_mm if math.isfinite(w.length_mm) else self._fallback_reference(t_s)
                for w in self.views]
        proc.hold_mm = hold
        proc.phase = Phase.STOPPED
        self.events.record(
            t_s, EventKind.SAFE_STOP, node, FaultClass.UNKNOWN,
            stopped=[w.node for w in self.views if w.node != node],
            length_mm=list(hold), reason=reason,
        )
        for c, r in zip(self.commands, hold, strict=True):
            c.set(r, int(Mode.SAFE_STOP), node, int(FaultClass.UNKNOWN), 0)

    # ------------------------------------------------------------------ queries
    @property
    def monitor(self) -> SyncMonitor:
        """The synchronisation monitor of (25) (:attr:`Procedure.monitor`)."""
        return self.procedure.monitor

    @property
    def phase(self) -> Phase:
        """Where the procedure of Fig. 7 is (:attr:`Procedure.phase`)."""
        return self.procedure.phase

    @property
    def episode(self) -> Episode:
        """The record of the current fault episode (:attr:`Procedure.episode`)."""
        return self.procedure.episode

    @property
    def diagnosis(self) -> Isolation | None:
        """The diagnosis of the node under accommodation (latched), ``None`` before one."""
        return self.procedure.diagnosis

    @property
    def iteration(self) -> int:
        """The current RECONFIGURE iteration (0 outside an iteration)."""
        return self.procedure.iteration

    def command(self, node: int) -> tuple[float, int, int, int, int]:
        """The last command of node ``node`` (1-based), see :meth:`Command.as_tuple`.

        Parameters
        ----------
        node : int
            The node, 1-based.

        Returns
        -------
        tuple[float, int, int, int, int]
            ``(reference_mm, mode, faulty_node, fault_class, iteration)``.
        """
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

    def _fallback_reference(self, t_s: float) -> float:
        """A CMD reference is a length, never NaN: the last reference sent, else the
        profile's value now (a rig whose nodes have not all reported yet gives the
        procedure lengths it does not know)."""
        r = self._r_last
        if math.isfinite(r):
            return r
        r = self.reference.value_mm(t_s)
        return r if math.isfinite(r) else self._ref_lo

    def node_lost(self, node: int, t_s: float, cycles: int) -> None:
        """Node ``node`` is gone (no STATUS for ``cycles`` cycles: its process, board
        or cable): a failed actuator whose rope position is unknown.

        Logs an ``alarm`` and a ``safe_stop`` of the others at their last lengths
        (diagnosis: the node, class UNKNOWN, status evidence); the procedure ends in
        ``STOPPED`` and the commands become SAFE_STOP. A HIL coordinator process calls
        it; the lockstep engine never loses a node.

        Parameters
        ----------
        node : int
            The node lost, 1 .. ``n_nodes``.
        t_s : float
            The time it was found lost, s.
        cycles : int
            The cycles without its STATUS.

        Raises
        ------
        ParameterError
            ``node`` is out of range.
        """
        require_int_in_range("node", node, 1, self.n_nodes)
        v = self.views[node - 1]
        self.events.record(
            t_s, EventKind.ALARM, node, FaultClass.UNKNOWN,
            reason=f"node lost: no STATUS for {cycles} cycles, rope position unknown",
            last_status_s=v.t_status_s if v.t_status_s > -math.inf else None,
        )
        self._stop_for_good(t_s, node, "node lost",
                            Isolation(node, FaultClass.UNKNOWN, "status", float(cycles)))
