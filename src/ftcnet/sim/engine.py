"""The lockstep engine: plant, drivers, nodes, coordinator and bus in simulated time.

One :class:`Engine` is one wiring of the objects the HIL runner also uses: a
:class:`ftcnet.plant.Crane` behind one :class:`ftcnet.actuator.SimulatedDriver` per
winch, three :class:`ftcnet.actuator.SmartActuator` nodes, the
:class:`ftcnet.coordinator.Coordinator` and a :class:`ftcnet.fieldbus.LockstepBus`;
:meth:`Engine.step` runs one control period (docs/design.md §4; docs/interfaces.md,
"One control cycle"), in which each node also runs its own timer
(:meth:`ftcnet.actuator.SmartActuator.tick`: its watchdog of the coordinator, and a
HEARTBEAT in a period without SYNC). :func:`run` runs a scenario and returns its
:class:`~ftcnet.sim.result.Result`; :func:`fault_onset_events` lists the faults'
onsets as events. Nothing reads the wall clock but :func:`run`'s own duration, and
every random stream comes from the scenario's seed: docs/design.md §9.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ftcnet.errors import FtcError, SimulationError
from ftcnet.sim.result import BusSummary, EventRecord, Result
from ftcnet.sim.scenario import Scenario

if TYPE_CHECKING:
    from ftcnet.actuator import SimulatedDriver, SmartActuator
    from ftcnet.fieldbus import Endpoint, FieldBus
    from ftcnet.fieldbus.secoc import SecureEndpoint

__all__ = ["TRACE_NODE_FIELDS", "Engine", "fault_onset_events", "run"]

#: Per-node trace columns (``SmartActuator.trace_row`` name -> column), recorded with
#: ``SmartActuator.trace_into``; a name the node does not record is NaN.
TRACE_NODE_FIELDS: dict[str, str] = {
    "r": "r{n}_mm",
    "y": "ym{n}_mm",
    "u": "u{n}_v",
    "eps": "eps{n}_s",
    "k_hat": "k_hat{n}_mm_s_v",
    "tau_hat": "tau_hat{n}_s",
    "R_hat": "r_hat{n}_ohm",
    "E": "perf{n}_mm_s",
    "health": "health{n}",
}

_FAULT_CLASS_OF_KIND = {
    "resistance": "LOSS_OF_EFFECTIVENESS",
    "loss_of_effectiveness": "LOSS_OF_EFFECTIVENESS",
    "friction": "LOSS_OF_EFFECTIVENESS",
    "lock_in_place": "LOCK_IN_PLACE",
    "float": "FLOAT",
    "hard_over": "HARD_OVER",
}


class Engine:
    """Plant, drivers, nodes, coordinator and lockstep bus of one scenario.

    Parameters
    ----------
    scenario : Scenario
        The validated scenario.
    keep_can_log : bool | None
        Keep every frame for a CAN log (default: when the scenario's
        ``outputs.can_log`` asks for one).
    acceptance_filters : bool
        Give each node's endpoint the acceptance filter of what the node consumes
        (SYNC, its CMD, the peers' STATUS and COND), as a CAN controller's filters
        would; the frames it would ignore are then never delivered. False delivers
        every frame to every node (same traces, slower).
    bus_factory : Callable[..., FieldBus] | None
        Builds the bus from the scenario's bus keywords (``bitrate``, ``seed``,
        ``drop_prob``, ``corrupt_prob``, ``delay_prob``, ``period_s``); default
        :class:`ftcnet.fieldbus.LockstepBus`. Pass e.g.
        ``functools.partial(PythonCanBus, "virtual", "chan")`` to move the same
        frames through python-can (the caller then shuts that bus down).

    Examples
    --------
    >>> from ftcnet.sim import load_scenario
    >>> eng = Engine(load_scenario("paper_normal"))   # doctest: +SKIP
    >>> result = eng.run()                            # doctest: +SKIP
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        keep_can_log: bool | None = None,
        acceptance_filters: bool = True,
        bus_factory: Callable[..., FieldBus] | None = None,
    ) -> None:
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
        self.scenario = scenario
        self.acceptance_filters = bool(acceptance_filters)
        self._bus_factory = bus_factory
        self.period_s = scenario.period_s
        self.n = len(scenario.actuators)
        if keep_can_log is None:
            keep_can_log = scenario.outputs.can_log != "none"
        self.keep_can_log = keep_can_log
        self._build()
        self._cycle = 0

    # -- wiring --------------------------------------------------------------------------

    def _build(self) -> None:
        from ftcnet.actuator import SmartActuator
        from ftcnet.coordinator import Coordinator
        from ftcnet.fieldbus import Codec, LockstepBus
        from ftcnet.sim import wiring

        sc = self.scenario
        seeds = wiring.run_seeds(sc)
        self.codec = Codec()
        self.crane = wiring.build_crane(sc, seeds)
        self.bus = (self._bus_factory or LockstepBus)(**wiring.bus_options(sc, seeds))
        self.can_log: list[tuple[float, int, bytes]] | None = None
        if self.keep_can_log:
            log: list[tuple[float, int, bytes]] = []
            self.can_log = log

            def _record(frame: Any, _sender: str) -> None:
                log.append((float(frame.timestamp), int(frame.arbitration_id), bytes(frame.data)))

            self.bus.add_listener(_record)
        # (an Endpoint, or the SecureEndpoint wrapping it: ftcnet.sim.attacks.install;
        # typed as either, so that the compiled build accepts both)
        self.coord_ep: Endpoint | SecureEndpoint = self.bus.endpoint("coordinator")
        reference = sc.reference.to_profile(sc.duration_s)
        self.reference = reference
        self.coordinator = Coordinator(
            wiring.coordinator_config(sc), reference, codec=self.codec, n_nodes=self.n
        )

        self.drivers: list[SimulatedDriver] = []
        self.nodes: list[SmartActuator] = []
        self.node_eps: list[Endpoint | SecureEndpoint] = []
        for node in sorted(a.node for a in sc.actuators):
            driver = wiring.driver_for(sc, node, self.crane, seeds)
            self.drivers.append(driver)
            self.nodes.append(
                SmartActuator(
                    node_id=node, driver=driver, config=wiring.node_config(sc, node),
                    codec=self.codec,
                )
            )
            self.node_eps.append(
                self.bus.endpoint(f"node{node}", accept=self._node_accept(node))
            )
        # (node, its endpoint), for the cycle loop
        self._node_io: list[tuple[SmartActuator, Endpoint | SecureEndpoint]] = list(
            zip(self.nodes, self.node_eps, strict=True))
        # SecOC endpoints and the attacker of [bus.secoc] / [[bus.attacks]] (§20)
        from ftcnet.sim import attacks

        self.attacker: attacks.Attacker | None = None
        attacks.install(self)

    def _node_accept(self, node: int) -> list[int] | None:
        """The ids node ``node`` consumes (SmartActuator.handle), None without filters."""
        if not self.acceptance_filters:
            return None
        codec = self.codec
        peers = [m for m in codec.nodes if m != node]
        ids = [
            codec.arbitration_id("SYNC"),
            codec.arbitration_id("CMD", node),
            *(codec.arbitration_id("STATUS", m) for m in peers),
            *(codec.arbitration_id("COND", m) for m in peers),
        ]
        if self.scenario.bus.secoc is not None:  # and their cryptographic PDUs
            from ftcnet.fieldbus.secoc import SEC_ID_OFFSET

            ids += [i + SEC_ID_OFFSET for i in ids]
        return ids

    # -- running -------------------------------------------------------------------------

    def step(self, t_s: float) -> None:
        """Run one control period starting at simulated time ``t_s``.

        Parameters
        ----------
        t_s : float
            The period's start, s.
        """
        # (methods called on their objects, not bound to locals: compiled, native calls)
        bus = self.bus
        coord_ep = self.coord_ep
        coordinator = self.coordinator
        attacker = self.attacker
        if attacker is not None:
            attacker.inject(t_s, 0)
        coord_ep.send_all(coordinator.start_cycle(t_s))
        bus.transmit_window(t_s)
        if attacker is not None:
            attacker.inject(t_s, 1)
        # a node's frames are only queued here (the bus sends them in the next window),
        # so sending each as it is returned is the same as sending them after the loop
        for node, ep in self._node_io:
            for rx in ep.drain():
                for o in node.handle(rx, t_s):
                    ep.send(o)
            # the node's own timer: its watchdog of the coordinator (SYNC / CMD)
            for o in node.tick(t_s):
                ep.send(o)
        bus.transmit_window(t_s)
        for rx in coord_ep.drain():
            coordinator.handle(rx, t_s)
        self.crane.step(t_s, self.period_s, self._applied_voltages())

    def _applied_voltages(self) -> list[float]:
        # the drivers hold floats (SimulatedDriver.apply_voltage); the crane takes a list
        return [d.voltage_v for d in self.drivers]

    def run(
        self,
        progress: Callable[[float, float], object] | None = None,
        progress_every_s: float = 1.0,
    ) -> Result:
        """Run the whole scenario and return its :class:`Result` (traces, events, bus).

        The summary metrics are computed from it by :func:`ftcnet.analysis.score`.

        Parameters
        ----------
        progress : callable or None
            Called as ``progress(done_s, total_s)`` with the simulated seconds done
            and the scenario's duration, after every ``progress_every_s`` simulated
            seconds and at the end (for a progress display). None: not called, and the
            loop is the same as without the parameter.
        progress_every_s : float
            Simulated seconds between two calls of ``progress``.
        """
        from ftcnet.actuator.node import TRACE_FIELDS

        sc = self.scenario
        n_cycles = sc.n_cycles
        t_arr = np.arange(n_cycles, dtype=float) * self.period_s
        # every cycle's values appended to flat lists of floats (no dict or array per
        # cycle), converted once at the end: the true lengths, and each node's
        # TRACE_FIELDS by its trace_into
        lengths: list[float] = []
        flat: list[list[float]] = [[] for _ in self.nodes]
        node_rows = list(zip(self.nodes, flat, strict=True))
        crane = self.crane
        times = t_arr.tolist()
        # without a progress hook the cycles are one chunk (the loop below runs once);
        # with one, chunks of about progress_every_s simulated seconds, the hook called
        # after each: its cost is one call per chunk, none per cycle
        chunk = n_cycles if progress is None else max(
            1, round(progress_every_s / self.period_s))
        for lo in range(0, n_cycles, max(chunk, 1)):
            for t in times[lo:lo + chunk]:
                try:
                    # True rope lengths at the sample instant, then the cycle. (Methods
                    # called on their objects, not bound to locals: compiled, native
                    # calls.)
                    crane.lengths_mm_into(lengths)
                    self.step(t)
                except FtcError:
                    raise
                except Exception as exc:  # carry the simulated time into the report
                    raise SimulationError(
                        f"{type(exc).__name__}: {exc}", t_s=t, scenario=sc.name
                    ) from exc
                for node, f in node_rows:
                    node.trace_into(f)
            if progress is not None:
                progress(min(lo + chunk, n_cycles) * self.period_s, sc.duration_s)
        cols: dict[str, np.ndarray] = {"t_s": t_arr}
        # np.fromiter: the same float64 values as np.array of the list, without its
        # search for nested sequences
        y = np.fromiter(lengths, dtype=float, count=len(lengths)).reshape(n_cycles, self.n)
        position = {name: j for j, name in enumerate(TRACE_FIELDS)}
        for k in range(self.n):
            cols[f"y{k + 1}_mm"] = np.ascontiguousarray(y[:, k])
            values = flat[k]
            full = np.fromiter(values, dtype=float, count=len(values))
            full = full.reshape(n_cycles, len(TRACE_FIELDS))
            for name, tmpl in TRACE_NODE_FIELDS.items():
                j = position.get(name)
                # a field trace_into does not record has no value: NaN
                col = np.full(n_cycles, np.nan) if j is None else full[:, j]
                cols[tmpl.format(n=k + 1)] = np.ascontiguousarray(col)
        return self._result(cols)

    # -- result --------------------------------------------------------------------------

    def _events(self) -> list[EventRecord]:
        from ftcnet.fieldbus.enums import FaultClass
        from ftcnet.sim.attacks import security_events

        events = fault_onset_events(self.scenario)
        events += security_events(self)
        for e in self.coordinator.events:
            fc = None if e.fault_class is None else FaultClass(int(e.fault_class))
            events.append(EventRecord(float(e.t_s), str(e.kind), int(e.node), fc, dict(e.data)))
        events.sort(key=lambda e: e.t_s)  # stable: onsets first at equal times
        return events

    def _bus_summary(self) -> BusSummary:
        from ftcnet.sim.attacks import security_counts

        st = self.bus.stats
        load = np.asarray(st.load_pct_per_cycle, dtype=float)
        return BusSummary(
            frames=int(st.frames),
            dropped=int(st.dropped),
            crc_errors=int(st.crc_errors),
            overruns=int(st.overruns),
            load_pct_mean=float(load.mean()) if load.size else 0.0,
            load_pct_max=float(load.max()) if load.size else 0.0,
            security=security_counts(self),
        )

    def _result(self, cols: dict[str, np.ndarray]) -> Result:
        sc = self.scenario
        res = Result(
            scenario_name=sc.name,
            traces=cols,
            events=self._events(),
            bus=self._bus_summary(),
            simulated_s=sc.n_cycles * sc.period_s,
            scenario=sc.model_dump(mode="json"),
            can_log=self.can_log,
            can_log_format="asc" if sc.outputs.can_log == "none" else sc.outputs.can_log,
        )
        return res  # the metrics are layer 5's: ftcnet.analysis.score(res, sc)


def fault_onset_events(scenario: Scenario) -> list[EventRecord]:
    """The ``fault_onset`` event of each of the scenario's faults (for scoring).

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    list[EventRecord]
        One per fault, in the scenario's order.
    """
    from ftcnet.fieldbus.enums import FaultClass

    return [
        EventRecord(
            f.onset_s, "fault_onset", f.actuator,
            FaultClass[_FAULT_CLASS_OF_KIND[f.kind]],
            {"kind": f.kind, "label": f.label},
        )
        for f in scenario.faults
    ]


def run(
    scenario: Scenario,
    *,
    keep_can_log: bool | None = None,
    progress: Callable[[float, float], object] | None = None,
) -> Result:
    """Build an :class:`Engine` for ``scenario``, run it, and time it.

    Parameters
    ----------
    scenario : Scenario
        The validated scenario.
    keep_can_log : bool or None
        Keep the frames for a CAN log (default: as the scenario's ``outputs.can_log``).
    progress : callable or None
        ``progress(done_s, total_s)`` after every simulated second
        (:meth:`Engine.run`).

    Returns
    -------
    Result
        With ``wall_s`` (the run's wall-clock duration) and ``started_unix_s`` (the
        wall-clock time it started, the absolute start of its CAN log) set.
    """
    started = time.time()
    start = time.perf_counter()
    engine = Engine(scenario, keep_can_log=keep_can_log)
    result = engine.run(progress)
    result.wall_s = time.perf_counter() - start
    result.started_unix_s = started
    return result
