"""The smart actuator as a bus participant (Fig. 4b): :class:`SmartActuator`.

One object per node. The engine (or the HIL runner) hands it every frame it receives
with :meth:`SmartActuator.handle`; the node answers with the frames it sends: on SYNC
one control cycle (sample the driver, diagnose, supervise, apply the voltage; STATUS,
COND, HEARTBEAT, EMCY), on its own CMD the command (E2E-checked) and the retuning of
(27), on the peers' STATUS and COND its peer table. Modes: RUN, RECONFIGURE, HOLD,
SAFE_STOP. The decisions are apart from the frames:
:class:`~ftcnet.actuator.measurement.Measurement`,
:class:`~ftcnet.actuator.supervisor.Supervisor` and
:class:`~ftcnet.actuator.accommodation.LocalAccommodation`; the node adds the safety
outputs (:attr:`SmartActuator.safe_state`) and the watchdog (:meth:`SmartActuator.tick`).
Frames, modes and bad readings: docs/design.md §4 and §4.1; the decisions: §18.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any, Final

from ftcnet.actuator.accommodation import LocalAccommodation
from ftcnet.actuator.config import NodeConfig
from ftcnet.actuator.controller import LocalController, imc_pd_gains, make_sync_law
from ftcnet.actuator.diagnosis import (
    PerformanceIndex,
    ResistanceEstimator,
    SpeedObserver,
    VelocityIdentifier,
)
from ftcnet.actuator.driver import ActuatorDriver, SafetyOutputs
from ftcnet.actuator.measurement import Measurement
from ftcnet.actuator.reconfig import Bumpless, LoopModel, solve_eps
from ftcnet.actuator.supervisor import TOTAL_FAILURES, Supervisor
from ftcnet.checks import clip as _clip
from ftcnet.errors import CodecError, ConfigurationError, ParameterError
from ftcnet.fieldbus.codec import Codec
from ftcnet.fieldbus.e2e import E2EReceiver, E2ESender
from ftcnet.fieldbus.enums import FaultClass, Mode, NodeState
from ftcnet.fieldbus.frame import Frame
from ftcnet.imc import IntegratingLag, paper_pd

__all__ = ["FAULT_CODES", "LOE_CODES", "TRACE_FIELDS", "WATCHDOG_CODE", "PeerData", "SmartActuator"]

#: The signals of :meth:`SmartActuator.trace_row`, in :meth:`SmartActuator.trace_into`'s
#: order.
TRACE_FIELDS: Final = ("r", "y", "u", "eps", "k_hat", "tau_hat", "R_hat", "E", "health")

#: EMCY ``fault_code`` per health class (CiA 301 error-code groups: 0x0000 no error,
#: 0x2300 output current, 0x5000 device hardware, 0x7300 sensor / position, 0x8100
#: monitoring).
FAULT_CODES: dict[FaultClass, int] = {
    FaultClass.HEALTHY: 0x0000,
    FaultClass.LOSS_OF_EFFECTIVENESS: 0x8110,
    FaultClass.LOCK_IN_PLACE: 0x7320,
    FaultClass.FLOAT: 0x2310,
    FaultClass.HARD_OVER: 0x5010,
    FaultClass.UNKNOWN: 0x1000,
}

#: EMCY ``fault_code`` of a loss of effectiveness per kind
#: (:data:`ftcnet.actuator.measurement.LOE_KINDS`), and of the watchdog (CiA 301 0x8130:
#: life guard / heartbeat error: no CMD or SYNC for ``cmd_timeout_cycles``).
LOE_CODES: dict[str, int] = {"resistance": 0x8110, "gain": 0x8120, "mechanical": 0x8140}
WATCHDOG_CODE: Final = 0x8130

_COUNTERS = (
    "cmd_accepted",
    "cmd_extrapolated",
    "cmd_rejected",
    "cmd_unknown_node",
    "peer_rejected",
    "malformed",
    "sensor_rejected",
    "current_rejected",
    "encoder_rejected",
    "reconfigurations",
    "reconfig_skipped",
    "local_retunes",
    "emcy_repeats",
    "emcy_resent",
    "sync_ignored",
    "sync_gaps",
    "own_clock_cycles",
    "watchdog_trips",
)


@dataclass(slots=True)
class PeerData:
    """The latest accepted data of one peer node."""

    length_mm: float = math.nan
    velocity_mm_s: float = 0.0
    voltage_v: float = 0.0
    perf_index_mm_s: float = 0.0
    k_mm_s_v: float = math.nan
    tau_s: float = math.nan
    resistance_ohm: float = math.nan
    confidence_pct: float = 0.0
    health: FaultClass = FaultClass.HEALTHY
    eps_s: float = math.nan
    has_status: bool = False
    has_cond: bool = False
    #: a COND has once reported a confident identification (``min_confidence_pct``)
    was_confident: bool = False


# enum members as module constants: ``Mode.SAFE_STOP`` is a class-attribute lookup
# through the enum's descriptor (about 0.13 us on CPython 3.11), a global is not
_SAFE_STOP: Final = Mode.SAFE_STOP
_STOPPED: Final = NodeState.STOPPED
_RECONFIGURE: Final = Mode.RECONFIGURE
_HARD_OVER: Final = FaultClass.HARD_OVER
_FLOAT: Final = FaultClass.FLOAT
_HEALTHY: Final = FaultClass.HEALTHY
_LOSS_OF_EFFECTIVENESS: Final = FaultClass.LOSS_OF_EFFECTIVENESS
_NAN: Final = math.nan


class SmartActuator:
    """One smart actuator node: local controller, diagnosis, supervisor, reconfiguration.

    Parameters
    ----------
    node_id : int
        Node number, 1..``config.n_nodes``.
    driver : ActuatorDriver
        The hardware (:class:`~ftcnet.actuator.driver.ActuatorDriver`).
    config : NodeConfig
        The node's configuration, fixed for the node's life (it keeps values of it as
        attributes: make a new node for another configuration).
    codec : Codec
        The message codec (:class:`ftcnet.fieldbus.Codec`).
    """

    def __init__(
        self, node_id: int, driver: ActuatorDriver, config: NodeConfig, codec: Codec
    ) -> None:
        if not isinstance(config, NodeConfig):
            raise ParameterError(f"config must be a NodeConfig, got {type(config).__name__}")
        n = config.n_nodes
        if isinstance(node_id, bool) or not isinstance(node_id, int) or not 1 <= node_id <= n:
            raise ParameterError(f"node_id must be an integer in [1, {n}], got {node_id!r}")
        if not isinstance(driver, ActuatorDriver):
            raise ParameterError(f"driver must implement ActuatorDriver, got {driver!r}")
        if not isinstance(codec, Codec):
            raise ParameterError(f"codec must be an ftcnet.fieldbus.Codec, got {codec!r}")
        self.node_id = node_id
        self.driver = driver
        self.config = c = config
        self.codec = codec
        self._T = c.period_s
        # ids
        try:
            self._sync_id = codec.arbitration_id("SYNC")
            self._cmd_id = codec.arbitration_id("CMD", node_id)
            self._status_ids = {
                codec.arbitration_id("STATUS", m): m for m in range(1, n + 1) if m != node_id
            }
            self._cond_ids = {
                codec.arbitration_id("COND", m): m for m in range(1, n + 1) if m != node_id
            }
        except CodecError as exc:
            raise ConfigurationError(
                f"the codec has no messages for node {node_id} of {n}: {exc}"
            ) from exc
        self._e2e_tx = E2ESender()
        self._rx = E2EReceiver(codec, stale_after_cycles=c.stale_cycles)
        self.peers: dict[int, PeerData] = {m: PeerData() for m in self._status_ids.values()}
        self._peer_status_id = {m: aid for aid, m in self._status_ids.items()}
        # design
        self.nominal = IntegratingLag(k=c.model_k_mm_s_v, tau=c.model_tau_s)
        self.eps_interval = c.eps_interval  # (NodeConfig checks eps_s against it)
        self.eps_s = c.eps_s
        kp, kd = self._nominal_gains(c.eps_s)
        self.controller = LocalController(
            kp=kp, kd=kd, period_s=c.period_s, u_max_v=c.u_max_v, derivative=c.derivative,
            ref_filter_s=c.ref_filter_s, bumpless_s=c.bumpless_s,
            sync=make_sync_law(c.sync_law, c.kf, c.delta_mm),
        )
        #: what the node knows about its plant (identification, R, performance index)
        self.measurement = Measurement(c)
        self.supervisor = Supervisor(c)
        #: the local retuning decisions
        self.accommodation = LocalAccommodation(c)
        self.counters: dict[str, int] = dict.fromkeys(_COUNTERS, 0)
        # command state
        self.reference_mm: float | None = None
        # the last accepted CMD's reference and its change per cycle: a cycle whose CMD
        # was lost runs on the reference extrapolated at that rate (a ramp goes on)
        self._cmd_ref: float | None = None
        self._cmd_step = 0.0
        self.mode = Mode.RUN
        self.faulty_node = 0
        self.fault_class = FaultClass.HEALTHY
        self.own_fault = 0  # this node is in the CMD's faulty_mask
        self.cmd_sto = False  # the CMD's safe torque off, latched
        self.cmd_brake = False  # the CMD's winch brake, latched
        self._iteration_done = 0
        self._t_retune: float | None = None  # time of the last receding retuning
        self._stop_ref: float | None = None
        # a watchdog trip: its time, and how long a CMD that does not acknowledge it (a
        # SAFE_STOP) leaves the node on its brake (cmd_stale_cycles periods)
        self._t_trip = -math.inf
        self._ack_s = (config.cmd_stale_cycles - 0.5) * config.period_s
        # measurement state
        self.cycle = 0
        self._started = False
        self.y_mm = math.nan
        self.v_mm_s = 0.0
        self.u_v = 0.0
        self.current_a: float | None = None
        self._theta_prev: float | None = None
        self._t_last: float | None = None  # time of the last cycle (its SYNC)
        # the longest gap between cycles taken as one sample by the diagnosis (_cycle)
        self._gap_max = 0.25 * c.window_cycles * c.period_s
        self._x_enc: float | None = None
        self._bad_sensor = 0
        self.observer = SpeedObserver(
            period_s=c.period_s, k=c.model_k_mm_s_v, tau_s=c.model_tau_s,
            noise_mm=c.sensor_noise_mm,
        )
        self.health = FaultClass.HEALTHY
        self.state = NodeState.OPERATIONAL
        # a repeated EMCY of the class (a new fault of it): pending after a plant change
        # under LoE, sent once the new plant is seen off nominal (_new_plant_faulty)
        self._repeat_pending = False
        self._class_at = -(10**9)  # the cycle of the last change of class
        self._same_change = round(3.0 / c.period_s)
        self._repeat_from = 0
        self._emcy_seq = 0
        # the last EMCY's signals, the copies of it still to send, and its cycle
        self._emcy_last: dict[str, Any] = {}
        self._emcy_left = 0
        self._emcy_cycle = -1
        self._emcy_copies = c.emcy_copies
        self._own_clock = c.own_clock
        self.last_reconfig: dict[str, Any] | None = None
        # the safe state: (safe torque off, brake) applied, and why (safe_state)
        self._safety = (False, False)
        self._safe_reason = ""
        self._has_safety = isinstance(driver, SafetyOutputs)
        # the safe state was on when the last cycle ended: the period just ended ran
        # (in part) on the brake or without drive, so its sample is not the plant's
        self._held_prev = False
        self._cmd_age = -1  # cycles since the last accepted CMD (-1: none yet)
        # the last time the coordinator was heard (a SYNC or an accepted CMD), s
        self._t_alive: float | None = None
        self._loe_kind = "mechanical"
        self._pred_dec = c.prediction_cycles
        self._ref_hist: deque[float] = deque(
            maxlen=max(2, round(c.replay_s / (self._pred_dec * c.period_s)))
        )
        # frame plumbing, bound once: the peers' rows by the id of their STATUS / COND
        # (in node order: the law sees the peers' lengths in that order), every id of
        # the database, the driver's reads, the output periods
        self._status_rows = {aid: self.peers[m] for aid, m in self._status_ids.items()}
        self._cond_rows = {aid: self.peers[m] for aid, m in self._cond_ids.items()}
        self._peer_rows = tuple(
            (self._peer_status_id[m], self.peers[m]) for m in sorted(self.peers)
        )
        self._known_ids = frozenset(s.arbitration_id for s in codec.specs)
        self._read_encoder = driver.read_encoder_rad
        self._read_length = driver.read_length_mm
        self._read_current = driver.read_current_a
        self._apply_voltage = driver.apply_voltage
        self._rope_mm_per_rad = c.rope_mm_per_rad
        self._cond_every = c.cond_every
        self._heartbeat_every = c.heartbeat_every
        # read for every CMD: attributes of the node (compiled, native ones), not of the
        # configuration (a frozen dataclass)
        self._n_nodes = c.n_nodes
        self._eps_nominal = c.eps_s
        self._status_signals: dict[str, float] = {}
        # the ranges of the STATUS and COND signals (ftcnet.dbc): the values sent are
        # clipped to them
        ranges = {
            sig.name: (float(sig.minimum), float(sig.maximum))
            for base in ("STATUS", "COND") for sig in codec.spec(base, node_id).signals
        }
        self._length_lo, self._length_hi = ranges["length_mm"]
        self._speed_lo, self._speed_hi = ranges["velocity_mm_s"]
        self._voltage_lo, self._voltage_hi = ranges["voltage_v"]
        self._perf_lo, self._perf_hi = ranges["perf_index_mm_s"]
        self._cond_ranges = ranges

    @property
    def ident(self) -> VelocityIdentifier:
        """The identification of ``(tau, k, c)`` (:attr:`measurement`'s)."""
        return self.measurement.ident

    @property
    def resistance(self) -> ResistanceEstimator:
        """The resistance estimate (:attr:`measurement`'s)."""
        return self.measurement.resistance

    @property
    def perf(self) -> PerformanceIndex:
        """The performance index of eq. (26) (:attr:`measurement`'s)."""
        return self.measurement.perf

    @property
    def local_gains(self) -> tuple[float, float, float] | None:
        """``(kp, kd, kd_ref)`` of the local retuning in use, None for the nominal
        gains (:attr:`LocalAccommodation.gains`)."""
        return self.accommodation.gains

    # ------------------------------------------------------------------ frames
    def handle(self, frame: Frame, t_s: float) -> list[Frame]:
        """Consume one received frame; return the frames to send (possibly none).

        Parameters
        ----------
        frame : Frame
            A frame from the bus (any id: frames not meant for this node are ignored,
            ids outside the database counted as malformed).
        t_s : float
            Simulated (or real) time of the cycle, s; stamped on the frames sent.

        Returns
        -------
        list[Frame]
            On SYNC: STATUS, and COND / HEARTBEAT when due, EMCY on a health change
            or a new fault of the class (EMCY first). Otherwise empty.
        """
        aid = frame.arbitration_id
        if aid == self._sync_id:
            self._t_alive = t_s
            t_last = self._t_last
            if t_last is not None and t_s - t_last < 0.5 * self._T:
                # a second SYNC for the same instant (one the bus held back, then the
                # next): this instant's cycle has run, and another would sample the
                # same plant and see a rope that stopped
                self.counters["sync_ignored"] += 1
                return []
            return self._cycle(t_s)
        if aid == self._cmd_id:
            # the period's CMD before its SYNC (SYNC is sent first: it was lost): the
            # node's own clock has run the cycle at the period's start by now, with the
            # command it had (the order of a period with its SYNC). A CMD sent before
            # the period (held back to the last window) says nothing of this SYNC.
            # (the cheap tests first: with its SYNC, this period's cycle has run)
            outs = (self._own_clock_cycle(t_s)
                    if self._t_last != t_s and frame.timestamp >= t_s
                    and self._own_clock_due(t_s) else [])
            if self._on_cmd(frame):
                self._t_alive = t_s
            return outs
        p = self._status_rows.get(aid)
        if p is not None:
            self._on_status(p, frame)
            return []
        p = self._cond_rows.get(aid)
        if p is not None:
            self._on_cond(p, frame)
            return []
        if aid not in self._known_ids:
            self.counters["malformed"] += 1
        return []  # a known frame not meant for this node

    def hold_cycle(self, t_s: float) -> list[Frame]:
        """One control cycle on the node's own clock, its time trigger (SYNC) lost.

        The node holds its length (its safe state): it enters ``SAFE_STOP`` at the
        length measured last, as a SAFE_STOP command would, and runs the cycle of a
        SYNC at ``t_s``. A HIL node process calls it when SYNC has stopped (its
        watchdog), until it exits.

        Parameters
        ----------
        t_s : float
            The time of the cycle on the node's clock, s.

        Returns
        -------
        list[Frame]
            The frames of the cycle to send.
        """
        if self.mode != _SAFE_STOP:
            self._stop_ref = self.y_mm if math.isfinite(self.y_mm) else self.reference_mm
            self.mode = _SAFE_STOP
        return self._cycle(t_s)

    def _on_cmd(self, frame: Frame) -> bool:
        """Take a CMD; True when it was accepted."""
        d = self._rx.receive_shared(frame)  # the codec's payload: read, never changed
        if d is None:
            self.counters["cmd_rejected"] += 1
            return False
        s = d.signals
        fn = s["faulty_node"]
        if fn > self._n_nodes:
            self.counters["cmd_unknown_node"] += 1
            self.counters["cmd_rejected"] += 1
            return False
        self.counters["cmd_accepted"] += 1
        gap = self._cmd_age  # cycles since the last accepted CMD (1 on a clean bus)
        self._cmd_age = 0
        ref = s["reference_mm"]
        mode = s["mode"]  # decoded as Mode (the codec returns enum members)
        last = self._cmd_ref
        self._cmd_step = ((ref - last) / gap if last is not None and 1 <= gap
                          <= self.config.cmd_stale_cycles and mode == self.mode else 0.0)
        self._cmd_ref = ref
        if mode == _SAFE_STOP and self.mode != _SAFE_STOP:
            self._stop_ref = self.y_mm if math.isfinite(self.y_mm) else self.reference_mm
            if self._safety == (False, False) and self._has_safety:
                # the rope on its brake; a driver without a brake output (no
                # SafetyOutputs) keeps its loop on: it holds the length by control,
                # never at 0 V, where the payload would lower the rope
                self._set_safety(False, True, "safe_stop")
        elif mode != _SAFE_STOP:
            if self._safe_reason == "safe_stop":
                self._set_safety(False, False, "")  # released: the control holds it
            if self.mode == _SAFE_STOP and math.isfinite(self.y_mm):
                # the loop from rest at the rope, its prefilter there too: the
                # coordinator moved the reference to the braked ropes in a watchdog's
                # pause (its _rewind), so the restart is a ramp's start, as at the
                # run's start; a reference it could not move (a step) is then a step
                # from rest through the prefilter. Every node alike: a choice made on
                # each node's noisy length made them restart differently (§19.5)
                self.controller.reset(self.y_mm, self.y_mm)
        # every node the coordinator diagnosed faulty (CMD faulty_mask): a faulty node
        # is never retuned as if it were healthy (with the nominal model), only on its
        # own confident identification
        own_fault = (s["faulty_mask"] >> (self.node_id - 1)) & 1
        self.own_fault = own_fault
        sto = bool(s["sto"])
        brake = bool(s["brake"])
        if (sto and not self.cmd_sto) or (brake and not self.cmd_brake):
            # the coordinator cuts this node's drive / engages its winch brake: latched
            # (a safe state is left by a reset, never by a later CMD)
            self.cmd_sto = self.cmd_sto or sto
            self.cmd_brake = self.cmd_brake or brake
            self._set_safety(self.cmd_sto or self._safety[0],
                             self.cmd_brake or self._safety[1], "cmd")
        if self.eps_s != self._eps_nominal and fn != self.faulty_node and (
                fn == 0 or fn == self.node_id):
            # the episode is over, or this node is now the faulty one (its eps retuned
            # for another must not stay): nominal tuning again
            self._set_eps(self._eps_nominal)
        self.reference_mm = ref
        self.mode = mode
        self.faulty_node = fn
        self.fault_class = s["fault_class"]
        it = s["iteration"]
        if mode == _RECONFIGURE and it != self._iteration_done:
            self._iteration_done = it
            if (
                self.config.strategy in ("paper", "combined")
                and fn not in (0, self.node_id)
                and (not own_fault
                     or self.ident.confidence_pct() >= self.config.min_confidence_pct)
                and 1 <= it <= self.config.max_iterations
            ):
                self._reconfigure(fn, it)
        return True

    def _on_status(self, p: PeerData, frame: Frame) -> None:
        d = self._rx.receive_shared(frame)  # the codec's payload: read, never changed
        if d is None:
            self.counters["peer_rejected"] += 1
            return
        s = d.signals
        p.length_mm = s["length_mm"]
        p.velocity_mm_s = s["velocity_mm_s"]
        p.voltage_v = s["voltage_v"]
        p.perf_index_mm_s = s["perf_index_mm_s"]
        p.has_status = True

    def _on_cond(self, p: PeerData, frame: Frame) -> None:
        try:
            d = self.codec.decode_shared(frame)  # the codec's payload: never changed
        except CodecError:
            self.counters["peer_rejected"] += 1
            return
        if d.crc_ok is False:  # codec.decode's E2EError: for a DBC that protects COND
            self.counters["peer_rejected"] += 1
            return
        s = d.signals
        p.k_mm_s_v = float(s["k_mm_s_v"])
        p.tau_s = float(s["tau_s"])
        p.resistance_ohm = float(s["resistance_ohm"])
        p.confidence_pct = conf = float(s["confidence_pct"])
        if conf >= self.config.min_confidence_pct:
            p.was_confident = True
        h = s["health"]  # decoded as FaultClass
        p.health = h if type(h) is FaultClass else FaultClass(int(h))
        p.eps_s = float(s["eps_s"])
        p.has_cond = True

    def fresh_peers(self) -> list[int]:
        """Peers whose STATUS is fresh (accepted within ``stale_cycles``)."""
        rx = self._rx
        return [
            m for m, aid in self._peer_status_id.items()
            if self.peers[m].has_status and not rx.is_stale(aid)
        ]

    def _fresh_lengths(self) -> list[float]:
        """The fresh peers' lengths, mm, in node order (:meth:`fresh_peers`)."""
        rx = self._rx  # rx.is_stale called on rx: compiled, a native call
        out = []
        for aid, p in self._peer_rows:
            if p.has_status and not rx.is_stale(aid):
                out.append(p.length_mm)
        return out

    # ------------------------------------------------------------------ the cycle
    def _sample(self, T: float) -> tuple[float, float, float | None, float | None]:
        """Read the driver: (y, v, current, omega) with non-finite readings rejected;
        ``T`` is the time since the last sample, s."""
        rope = self._rope_mm_per_rad
        th = self._read_encoder()
        omega: float | None = None
        dx_enc: float | None = None
        if th is not None:
            if th - th == 0.0:  # finite
                th_prev = self._theta_prev
                if th_prev is not None:
                    omega = (th - th_prev) / T
                    dx_enc = omega * T * rope
                self._theta_prev = th
                self._x_enc = th * rope
            else:
                self.counters["encoder_rejected"] += 1
                self._theta_prev = None
                self._x_enc = None
        y = self._read_length()
        if type(y) is not float:  # an int, a numpy float, or not a number at all
            y = float(y) if isinstance(y, float | int) else math.nan
        good = y - y == 0.0  # finite
        if good:
            self._bad_sensor = 0
        else:
            self.counters["sensor_rejected"] += 1
            self._bad_sensor += 1
            last = self.y_mm
            if dx_enc is not None and math.isfinite(last):
                y = last + dx_enc
            else:
                y = last
        if dx_enc is not None:
            v = dx_enc / T
        elif self._x_enc is None and th is not None:
            v = 0.0  # the encoder just failed or restarted: no speed this cycle
            self.observer.update(y if good else None, self.u_v, round(T / self._T))
        else:
            v = self.observer.update(y if good else None, self.u_v, round(T / self._T))
        cur = self._read_current()
        if cur is not None and not cur - cur == 0.0:  # inf, NaN
            self.counters["current_rejected"] += 1
            cur = None
        return y, v, cur, omega

    def _cycle(self, t_s: float) -> list[Frame]:
        c = self.config
        self._rx.new_cycle()
        t_last = self._t_last
        self._t_last = t_s
        dt = self._T
        periods = 1
        outage = False
        if t_last is not None and t_s - t_last > 1.5 * dt:
            # a lost or late SYNC: this sample spans the elapsed time (2T, 3T) under the
            # voltage held all through it; the speed, the identifier and the supervisor
            # take it with its length (their docstrings). An outage longer than a
            # quarter of a diagnosis window is not a lost frame but a silent
            # coordinator: one sample would stand for much of a window, and the
            # partial windows are dropped instead.
            dt = t_s - t_last
            periods = round(dt / self._T)  # the performance index's periods
            if dt > self._gap_max:
                outage = True  # the supervisor's new window starts with the next sample
                self.measurement.ident.reset_window()
                self.supervisor.discard_window()
            self.counters["sync_gaps"] += 1
        y, v, cur, omega = self._sample(dt)
        u_prev = self.u_v
        # on the brake or without drive for any part of the period just ended: the
        # rope's motion is the brake's, not the answer of the plant to u_prev (the brake
        # takes the speed at once under the voltage of the period before). A held node
        # does not diagnose: its identification and windows would see a gain of 0 (a
        # healthy rope held for 100 s after another's total failure was classified as
        # a loss of effectiveness, envelope draws). The open windows are dropped on
        # the way in; diagnosis starts again with the first free period.
        held = self._held_prev or self._safety != (False, False)
        if held and not self._held_prev:
            self.measurement.ident.reset_window()
            self.supervisor.discard_window()
        wd = self._watchdog_cycle(t_s)
        missed = self._cmd_age - 1  # CMDs lost since the last accepted one
        if missed >= 1 and self._cmd_ref is not None and self._cmd_step != 0.0:
            # a lost CMD: the reference goes on at the last CMDs' rate (dead reckoning
            # of the profile, as the coordinator's next CMD would have it) until the
            # watchdog's cmd_stale_cycles
            self.reference_mm = self._cmd_ref + self._cmd_step * missed
            self.counters["cmd_extrapolated"] += 1
        self.y_mm, self.v_mm_s, self.current_a = y, v, cur
        frames: list[Frame] = []
        if not y - y == 0.0:  # nothing valid measured yet (y is a float: inf or NaN)
            self._apply(0.0)
            return self._outputs(t_s, frames)
        if self.reference_mm is None:
            self.reference_mm = y  # no command yet: hold where the rope is
        if not self._started:
            # the prefilter starts at the rope, so a first reference is a step from it
            self.controller.reset(y, y)
            self._started = True
        sup = self.supervisor
        meas = self.measurement
        ident = meas.ident
        acc = self.accommodation
        x_enc = self._x_enc
        cyc = self.cycle
        # --- local diagnosis
        # identification needs the encoder's clean motion; the sensor's length (1-6 mm
        # noise) would bury the change of speed over a window; none under a total failure
        ff, changed = meas.identify(
            x_enc if sup.state not in TOTAL_FAILURES and not held else None, u_prev, dt
        )
        if ff:
            self.controller.feedforward_v = meas.feedforward_v
        if changed:
            if self.health == _LOSS_OF_EFFECTIVENESS and (
                    cyc - self._class_at > self._same_change):
                # the plant changed again under a diagnosed loss of effectiveness: a new
                # fault of the class (fault type 2 after type 1), or the fault clearing;
                # Measurement.off_nominal tells them apart from the new plant (below).
                # (An identifier reset within 3 s after the change of class is that
                # change: the residual reports a fault before the identifier sees it.)
                self._repeat_pending = True
                self._repeat_from = cyc + 20  # two settling checks of R_hat after it
            if acc.reset():
                # the plant changed under the local retuning: back to the nominal gains
                # until the new model is identified with confidence
                self._set_eps(self.eps_s)
        if cur is not None and omega is not None and sup.state != _HARD_OVER and not held:
            meas.update_resistance(u_prev, cur, omega)
        if cyc % 10 == 0:  # the resistance estimate has settled (2 % in 10 cycles)
            meas.check_settled()
        r = self.reference_mm
        meas.perf.update(abs(r - y), periods)
        if cyc % self._pred_dec == 0:
            self._ref_hist.append(r)
        r_th = meas.resistance.theta  # (R, Ke)
        # the supervisor in its two halves: the identified model (and what only the
        # window's classification reads) is looked up when a window closes
        has_cur = cur is not None
        if not (outage or held) and sup.add_sample(u_prev, v, cur, omega, dt, r_th[0],
                                                   r_th[1]):
            th = ident.theta  # (tau, k, c): ident.tau_s, ident.k, ident.offset_mm_s
            # a model identified before the last change of class (no reset since)
            # is the plant before it: no evidence
            resid = meas.residual
            if sup.close_window(th[1], th[0], meas.confidence_pct(),
                                th[2] if ident.updates else 0.0, x_enc is None,
                                meas.electrical(has_cur),
                                (resid.alarm, resid.window_mean()) if has_cur else None):
                self.health = health = sup.state
                # the residual's reference follows the estimate while healthy only;
                # healthy again, its alarm is cleared (a re-onset is seen as the first)
                resid.tracking = health == _HEALTHY
                if health == _HEALTHY:
                    if resid.back_at_reference:
                        # the plant is back at the healthy reference (the fault
                        # cleared): so is the estimate. Left to converge back on its
                        # own, it crept up from the fault's value through the few
                        # accelerations that excite R, froze at a standstill 15 % off
                        # and was read as settled: a new resistance fault 1.6 s before
                        # the fault came back, which then went unseen (an
                        # intermittent 0.52x fault, envelope draw seed 13651)
                        meas.restart_at_reference()
                    resid.rearm()
                if sup.electrical_evidence:
                    meas.mark_change()
                self._emcy_seq = 0  # a new class: its base code
                self._class_at = cyc
                self._repeat_pending = False
                if health == _LOSS_OF_EFFECTIVENESS:
                    self._loe_kind = meas.fault_kind(has_cur)
                frames.append(self._emcy(t_s))
                if acc.on_health(health):
                    self._set_eps(self.eps_s)
                if health == _HARD_OVER:
                    # cut the drive (the contactor: honoured whatever the driver's
                    # output does) and hold the rope
                    self._set_safety(True, True, "hard_over")
                elif health == _FLOAT:
                    self._set_safety(True, True, "float")
            if sup.state == _HEALTHY:
                meas.note_healthy()
        if self._repeat_pending and cyc >= self._repeat_from:
            # the residual back at the healthy reference: the plant change was the
            # fault clearing (the estimate, still on its way back, is not a new fault)
            if meas.off_nominal(has_cur) and not meas.residual.back_at_reference:
                self._repeat_pending = False
                self._loe_kind = meas.fault_kind(has_cur)
                self._emcy_seq += 1
                frames.append(self._emcy(t_s))
                self.counters["emcy_repeats"] += 1
        if self.health == _LOSS_OF_EFFECTIVENESS and cyc % 10 == 0:
            kind = meas.fault_kind(has_cur)
            if kind != self._loe_kind and kind != "mechanical" and (
                    not self._repeat_pending and meas.off_nominal(has_cur)):
                # the kind became clear (a gain fault needs the rope at speed): say so
                self._loe_kind = kind
                self._emcy_seq += 1
                frames.append(self._emcy(t_s))
        gains = acc.decide(self.health, meas, has_cur, self.eps_s)
        if gains is not None:
            self.controller.set_gains(*gains)
            self.counters["local_retunes"] += 1
        # --- control
        if self.mode == _SAFE_STOP:
            r = self._stop_ref if self._stop_ref is not None else y
            peers: list[float] = []
        else:
            peers = self._fresh_lengths()
        if wd is not None:
            frames.append(wd)
        if self._safety != (False, False):
            u = 0.0  # the safe state: the drive cut or the rope on its brake
        elif x_enc is None and self._bad_sensor >= c.stale_cycles:
            u = 0.0  # blind: neither the sensor nor an encoder
        else:
            u = self.controller.step(r, y, v, peers)
        self._apply(u)
        self._held_prev = self._safety != (False, False)
        return self._outputs(t_s, frames)

    def _apply(self, u: float) -> None:
        self.u_v = u
        self._apply_voltage(u)

    def _outputs(self, t_s: float, frames: list[Frame]) -> list[Frame]:
        n = self.node_id
        codec = self.codec
        cyc = self.cycle
        self.cycle = cyc + 1
        # the STATUS signals' ranges; out of range (rare) or non-finite through _clip
        y = self.y_mm
        lo, hi = self._length_lo, self._length_hi
        if not lo <= y <= hi:
            y = _clip(y, lo, hi) if y - y == 0.0 else lo
        v = self.v_mm_s
        lo, hi = self._speed_lo, self._speed_hi
        if not lo <= v <= hi:
            v = _clip(v, lo, hi)
        u = self.u_v
        lo, hi = self._voltage_lo, self._voltage_hi
        if not lo <= u <= hi:
            u = _clip(u, lo, hi)
        e = self.perf.value
        lo, hi = self._perf_lo, self._perf_hi
        if not lo <= e <= hi:
            e = _clip(e, lo, hi)
        # one dict of the STATUS signals, its values replaced every cycle (the codec
        # keeps nothing of it): no dict made and freed per cycle
        if self._emcy_left and cyc % self._cond_every == 0 and self._emcy_cycle != cyc:
            # the last EMCY again (its class, code and state), with the COND: the
            # coordinator takes a copy of the EMCY it has as the same frame twice
            self._emcy_left -= 1
            self.counters["emcy_resent"] += 1
            frames.append(codec.encode("EMCY", n, self._emcy_last, timestamp=t_s))
        sig = self._status_signals
        sig["length_mm"] = y
        sig["velocity_mm_s"] = v
        sig["voltage_v"] = u
        sig["perf_index_mm_s"] = e
        frames.append(codec.encode("STATUS", n, sig, e2e=self._e2e_tx, timestamp=t_s))
        if cyc % self._cond_every == 0:
            r = self._cond_ranges
            frames.append(codec.encode("COND", n, {
                "k_mm_s_v": _clip(self.ident.k, *r["k_mm_s_v"]),
                "tau_s": _clip(self.ident.tau_s, *r["tau_s"]),
                "resistance_ohm": (
                    _clip(self.resistance.r_ohm, *r["resistance_ohm"])
                    if self.current_a is not None
                    else 0.0  # no current measurement: no estimate
                ),
                "confidence_pct": round(_clip(self.ident.confidence_pct(),
                                              *r["confidence_pct"])),
                "health": self.health,
                "eps_s": _clip(self.eps_s, *r["eps_s"]),
            }, timestamp=t_s))
        if cyc % self._heartbeat_every == 0 or self.state is _STOPPED:
            # (every cycle on the watchdog's brake: the coordinator must learn of it)
            frames.append(codec.encode("HEARTBEAT", n, {"node_state": self.state},
                                       timestamp=t_s))
        return frames

    def _emcy(self, t_s: float, code: int | None = None) -> Frame:
        # a repeat of the class (a new fault of it) adds its count, modulo 16, to the
        # code's low nibble: consecutive EMCYs of a class then differ in their code, so
        # the coordinator logs a repeat and not a duplicated frame
        if code is None:
            h = self.health
            base = LOE_CODES[self._loe_kind] if h == _LOSS_OF_EFFECTIVENESS else FAULT_CODES[h]
            code = base + (self._emcy_seq & 0xF)
        sig = {"fault_code": code, "fault_class": self.health, "node_state": self.state}
        # sent again with the next emcy_copies CONDs: an EMCY is an event, sent once
        # by CiA 301, and one lost on a lossy bus (19 % of frame pairs with SecOC at
        # 10 % loss) left the coordinator without the node's diagnosis for good
        # (docs/design.md §19.6)
        self._emcy_last = sig
        self._emcy_left = self._emcy_copies
        self._emcy_cycle = self.cycle
        return self.codec.encode("EMCY", self.node_id, sig, timestamp=t_s)

    # ------------------------------------------------------------------ safe state
    @property
    def safe_state(self) -> tuple[bool, bool, str]:
        """``(safe_torque_off, brake, reason)``: the safety outputs the node applies
        and why (``""`` none, ``"hard_over"``, ``"float"``, ``"safe_stop"`` (the
        coordinator's SAFE_STOP), ``"watchdog"``)."""
        return self._safety[0], self._safety[1], self._safe_reason

    @property
    def achievable_speed_mm_s(self) -> float:
        """The steady rope speed this winch reaches at the supply, mm/s (its best known
        gain times ``u_max_v``; 0 in a safe state): what the others must slow to."""
        if self._safety != (False, False):
            return 0.0
        return self.measurement.achievable_speed_mm_s(
            self.config.u_max_v, self.current_a is not None)

    def _set_safety(self, sto: bool, brake: bool, reason: str) -> None:
        if (sto, brake) == self._safety:
            return
        self._safety = (sto, brake)
        self._safe_reason = reason if (sto or brake) else ""
        if self._has_safety:
            self.driver.set_safety(safe_torque_off=sto, brake=brake)  # type: ignore[attr-defined]
        self._apply(0.0)

    def _watchdog_cycle(self, t_s: float) -> Frame | None:
        """Count the cycles without an accepted CMD; at ``cmd_stale_cycles`` (the SYNCs
        arrive: the coordinator is alive, its command to this node stale) go to the
        safe state (the brake holds the length, 0 V) and report it (EMCY 0x8130, node
        state STOPPED, then a HEARTBEAT every cycle); a CMD that acknowledges it (mode
        SAFE_STOP: the coordinator stops the others too), or any CMD after
        ``cmd_stale_cycles`` periods, resumes. The coordinator unheard (neither SYNC
        nor CMD) for ``cmd_timeout_cycles``: :meth:`tick`."""
        age = self._cmd_age
        if age < 0:
            return None  # no CMD yet: the node holds where it is (reference_mm)
        if age == 0 and self._safe_reason == "watchdog":
            if self.mode != _SAFE_STOP and t_s - self._t_trip < self._ack_s:
                # not acknowledged: the coordinator has not stopped the others yet (it
                # may not know, the trip's EMCY lost); it learns from the HEARTBEATs
                # in STOPPED, so the node waits, up to cmd_stale_cycles periods
                self._cmd_age = 1
                return None
            if self.mode == _SAFE_STOP and self._has_safety:
                self._safe_reason = "safe_stop"  # on the brake still, as commanded
            else:
                self._set_safety(False, False, "")
            self.state = NodeState.OPERATIONAL
            if math.isfinite(self.y_mm):
                # the loop from rest at the braked rope, the prefilter where it was:
                # restarted at the rope, mid-ramp, the node lost the ramp's lag (65 mm
                # behind after a 2-cycle trip on a lossy bus) and set off a false alarm
                self.controller.reset(self.y_mm, self.controller.r_f)
            return self._emcy(t_s)
        self._cmd_age = age + 1
        limit = max(self.config.cmd_timeout_cycles, self.config.cmd_stale_cycles)
        if age == limit and self._safety == (False, False):
            return self._trip(t_s)
        return None

    def _trip(self, t_s: float) -> Frame:
        if self._cmd_age == 0:
            # the last CMD came before the trip (after its SYNC): only a CMD after it
            # releases the safe state (_watchdog_cycle), not the next cycle
            self._cmd_age = 1
        self.counters["watchdog_trips"] += 1
        self._t_trip = t_s
        self._set_safety(False, True, "watchdog")
        self.state = NodeState.STOPPED
        return self._emcy(t_s, WATCHDOG_CODE)

    def tick(self, t_s: float) -> list[Frame]:
        """The node's own timer, once a period after the frames of the period were
        handled, whatever the bus brought (a CiA 301 consumer of the coordinator's
        frames, and a heartbeat producer on its own clock).

        - The coordinator heard in this period (its SYNC ran the cycle): nothing.
        - No SYNC in this period but the coordinator heard less than
          ``cmd_timeout_cycles`` periods ago (a SYNC or an accepted CMD): the node
          sends a HEARTBEAT on its own clock, a sign of life for the coordinator's
          watchdog in a period without its STATUS.
        - Neither SYNC nor CMD for ``cmd_timeout_cycles`` periods: the safe state (the
          brake holds the length, 0 V), reported by one EMCY 0x8130 (node state
          STOPPED); a CMD again resumes (:meth:`_watchdog_cycle`). In that safe state
          the node sends a HEARTBEAT (STOPPED) every period without a SYNC.

        Parameters
        ----------
        t_s : float
            The time now on the node's clock, s: the period's start (its SYNC's time when
            one came).

        Returns
        -------
        list[Frame]
            The frames to send (none, a HEARTBEAT or the EMCY).
        """
        t_alive = self._t_alive
        if t_alive is None or self._t_last == t_s:
            return []
        if self._own_clock_due(t_s):
            return self._own_clock_cycle(t_s)
        if self._safety != (False, False):
            if self._safe_reason == "watchdog":
                # the heartbeat producer runs on in STOPPED (CiA 301): the coordinator
                # learns of the trip even if its EMCY was lost, and stops the others
                return [self.codec.encode("HEARTBEAT", self.node_id,
                                          {"node_state": self.state}, timestamp=t_s)]
            return []
        if t_s - t_alive < (self.config.cmd_timeout_cycles - 0.5) * self._T:
            return [self.codec.encode("HEARTBEAT", self.node_id, {"node_state": self.state},
                                      timestamp=t_s)]
        return [self._trip(t_s)]

    def _own_clock_due(self, t_s: float) -> bool:
        """Whether the cycle of the period starting at ``t_s`` is the node's own clock's:
        its SYNC has not come, a cycle ran in the period before, the coordinator was
        heard within ``cmd_timeout_cycles`` and the node is not on its watchdog's
        brake."""
        t_last = self._t_last
        t_alive = self._t_alive
        return (
            self._own_clock and t_last is not None and t_alive is not None
            and 0.5 * self._T < t_s - t_last < 1.5 * self._T
            and t_s - t_alive < (self.config.cmd_timeout_cycles - 0.5) * self._T
            and self._safe_reason != "watchdog"
        )

    def _own_clock_cycle(self, t_s: float) -> list[Frame]:
        """The cycle of a period whose SYNC was lost, on the node's own clock."""
        self.counters["own_clock_cycles"] += 1
        return self._cycle(t_s)

    # ------------------------------------------------------------------ strategies
    def _nominal_gains(self, eps: float) -> tuple[float, float]:
        """kp, kd of eq. (10) for the nominal model, by :func:`ftcnet.imc.paper_pd`."""
        g = paper_pd(self.nominal, eps)
        return g.kp, g.kd

    def _set_eps(self, eps: float) -> None:
        self.eps_s = eps
        if self.accommodation.gains is None:
            kp, kd = self._nominal_gains(eps)
            self.controller.set_gains(kp, kd)

    def _reconfigure(self, j: int, iteration: int) -> None:
        """Fig. 7 steps 5-6 for faulty node ``j``: solve (27), apply the new eps.

        The healthy loop (this node's identified model when confident, else the nominal
        one) with the candidate eps and the faulty loop with node j's identified
        ``(k, tau)`` from its COND frames and its eps in use are predicted:

        - ``retune_from="rest"``: both from rest over the reference of the last
          ``replay_s`` seconds (a probe step of ``probe_step_mm`` if it did not move).
          Starting both from the same state makes J measure how differently the loops
          respond, not where they happen to be; from their current outputs a one-off
          optimum jumps between the ends of the interval as one or the other leads.
        - ``retune_from="state"``: from where both are now (this node's length, speed
          and prefiltered reference; node j's length and speed from its STATUS) over
          the next ``rho_s``, the reference extrapolated at its current speed: the
          receding horizon, solved again every iteration; only once node j's
          identification has been confident (``min_confidence_pct``).

        A flat J (no information) keeps the current eps.
        """
        c = self.config
        p = self.peers.get(j)
        if p is None or not (p.has_status and p.has_cond) or not (
            math.isfinite(p.k_mm_s_v) and p.k_mm_s_v > 0.0 and p.tau_s > 0.0
        ):
            self.counters["reconfig_skipped"] += 1
            return
        h = self._pred_dec * c.period_s
        hist = self._ref_hist
        if c.retune_from == "state":
            if not p.was_confident or self._rx.is_stale(self._peer_status_id[j]):
                # from the loops' current state, a guessed model of node j would steer
                # this node towards wherever node j happens to be: no retuning before
                # node j's identification has once been confident (never without an
                # encoder; its re-identification after a new fault is used as it goes),
                # nor on a stale STATUS of node j (a frozen length)
                self.counters["reconfig_skipped"] += 1
                return
            r_now = self.reference_mm if self.reference_mm is not None else self.y_mm
            # the last two references only (not a copy of the whole history: this runs
            # every 0.25 s on every healthy node)
            slope = (hist[-1] - hist[-2]) / h if len(hist) >= 2 else 0.0
            refs = [r_now + slope * h * q for q in range(1, max(1, round(c.rho_s / h)) + 1)]
            ctl = self.controller
            rf = ctl.r_f if c.derivative == "prefiltered" else r_now
            own_state = (self.y_mm, self.v_mm_s, rf)
            faulty_state = (p.length_mm, p.velocity_mm_s, rf)
            # the new gains act through the bumpless offset they leave (decaying with
            # bumpless_s): a prediction without it overrates a change every 0.5 s
            bumpless = Bumpless(ctl.offset_v, ctl.kp, ctl.kd, ctl.e, ctl.de,
                                math.exp(-h / c.bumpless_s))
        else:
            refs = list(hist)
            if not refs:
                refs = [self.reference_mm if self.reference_mm is not None else 0.0]
            if max(refs) - min(refs) < 0.2 * c.delta_mm:
                r0 = refs[-1]
                refs = [r0] + [r0 + c.probe_step_mm] * (self._ref_hist.maxlen or 2)
            r0 = refs[0]
            own_state = faulty_state = (r0, 0.0, r0)
            bumpless = None
        eps_j = p.eps_s if math.isfinite(p.eps_s) and p.eps_s > 0.0 else c.eps_s
        kp_j, kd_j = imc_pd_gains(c.model_k_mm_s_v, c.model_tau_s, eps_j)
        own_conf = self.ident.confidence_pct() >= c.min_confidence_pct
        own = LoopModel(
            self.ident.k if own_conf else c.model_k_mm_s_v,
            self.ident.tau_s if own_conf else c.model_tau_s,
            0.0, 0.0, 0.0,
        )
        faulty = LoopModel(p.k_mm_s_v, p.tau_s, 0.0, kp_j, kd_j)
        iv = self.eps_interval
        lo = iv.clip(iv.lower)
        hi = iv.upper
        keep: float | None = None
        if c.retune_from == "state" and (c.eps_rate_per_s > 0.0 or c.eps_dead_band > 0.0
                                         or c.eps_move_weight > 0.0 or c.eps_floor > 0.0):
            # smooth gains (docs/design.md §17): the receding search is confined to a
            # trust region around the eps in use, ln eps moving at most eps_rate_per_s
            # per s, and a dead band keeps the eps in use on a nearly flat J
            t_now = self._t_last if self._t_last is not None else 0.0
            if c.eps_rate_per_s > 0.0:
                dt = c.rho_s if self._t_retune is None else min(t_now - self._t_retune,
                                                                c.rho_s)
                f = math.exp(c.eps_rate_per_s * max(dt, c.period_s))
                lo = max(lo, self.eps_s / f)
                hi = min(hi, self.eps_s * f)
            self._t_retune = t_now
        if c.retune_from == "state" and c.eps_floor > 0.0:
            # the voltage noise of the prefiltered IMC-PD loop is kp = 1 / (k eps) times
            # the sensor's: eps >= eps_floor * nominal eps bounds it at 1/eps_floor x
            lo = max(lo, c.eps_floor * self._eps_nominal)
            if not lo < hi:
                self.counters["reconfig_skipped"] += 1
                return
            if lo <= self.eps_s <= hi:
                keep = self.eps_s
            if not lo < hi:
                self.counters["reconfig_skipped"] += 1
                return
        res = solve_eps(
            lower_s=lo, upper_s=hi, own=own, faulty=faulty, design_k=c.model_k_mm_s_v,
            design_tau_s=c.model_tau_s, w1=c.w1, w2=c.w2, r_mm=refs,
            own_state=own_state, faulty_state=faulty_state, horizon_s=c.rho_s,
            step_s=h, u_max_v=c.u_max_v, derivative=c.derivative,
            ref_filter_s=c.ref_filter_s, bumpless=bumpless, keep_s=keep,
            dead_band=c.eps_dead_band, move_weight=c.eps_move_weight,
        )
        self.last_reconfig = {
            "iteration": iteration, "faulty_node": j, "eps_s": res.x, "cost": res.fun,
            "nfev": res.nfev, "interval_s": (lo, hi), "flat": False,
        }
        if res.spread <= 1e-9 * (1.0 + abs(res.fun)):
            self.last_reconfig["flat"] = True
            self.counters["reconfig_skipped"] += 1
            return
        self._set_eps(res.x)
        self.counters["reconfigurations"] += 1

    # ------------------------------------------------------------------ traces
    def trace_row(self) -> dict[str, float]:
        """The node's signals for the engine's traces (after the last cycle).

        ``r`` (mm), ``y`` (measured, mm), ``u`` (V), ``eps`` (s), ``k_hat`` (mm/s/V),
        ``tau_hat`` (s), ``R_hat`` (ohm), ``E`` (mm s), ``health`` (FaultClass value).
        """
        row: list[float] = []
        self.trace_into(row)
        return dict(zip(TRACE_FIELDS, row, strict=True))

    def trace_into(self, out: list[float]) -> None:
        """Append the values of :meth:`trace_row` to ``out``, in :data:`TRACE_FIELDS`
        order (the engine records every cycle so: one flat list, no dict per row).

        Parameters
        ----------
        out : list[float]
            The list to extend, by ``len(TRACE_FIELDS)`` values.
        """
        th = self.ident.theta  # (tau, k, c)
        r = self.reference_mm
        out.extend((
            _NAN if r is None else r,
            self.y_mm,
            self.u_v,
            self.eps_s,
            th[1],
            th[0],
            self.resistance.theta[0] if self.current_a is not None else _NAN,
            self.perf.value,
            float(self.health),  # IntEnum: int.__float__, the value
        ))
