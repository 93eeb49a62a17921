"""Configuration of the control coordinator (:class:`CoordinatorConfig`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

from ftcnet.checks import (
    require_in_range,
    require_int_in_range,
    require_nonnegative,
    require_positive,
)
from ftcnet.errors import ConfigurationError, ParameterError
from ftcnet.strategy import DELTA_MM, MAX_ITERATIONS, PERIOD_S, STRATEGIES

__all__ = ["REPEATS", "STRATEGIES", "CoordinatorConfig"]

REPEATS = ("resync", "receding")


@dataclass(frozen=True, kw_only=True, slots=True)
class CoordinatorConfig:
    """Everything the :class:`~ftcnet.coordinator.Coordinator` decides with.

    Attributes
    ----------
    delta_mm : float
        Bound of (25) and detection threshold of Fig. 7 step 2, mm.
    strategy : str
        ``"none"``, ``"paper"``, ``"local"`` or ``"combined"`` (docs/design.md §8).
    period_s : float
        Control period, s (one :meth:`Coordinator.start_cycle` per period).
    confirm_cycles : int
        Cycles the spread must exceed delta before a detection.
    resync_s : float
        How long the spread must stay within delta to count as re-synchronised, s
        (ends an episode with a ``recovery`` event and re-arms the detection).
    isolation_wait_s : float
        After a detection, how long to wait for conclusive condition data (a
        supervisor's report, a stuck or runaway rope, an identified model off the
        nominal, an outlying E_i) before isolating the position outlier, s.
    unknown_wait_s : float
        After an isolation on the position alone (class UNKNOWN), how long to wait for
        conclusive evidence before responding as to a loss of effectiveness, s.
    evaluation_period_s : float
        Fig. 7 step 7: time each RECONFIGURE iteration is given before the deviation
        is checked again, s.
    max_iterations : int
        Iteration bound of step 7 (1..15: the CMD ``iteration`` signal is 4 bits).
    repeat : Literal["resync", "receding"]
        How often Fig. 7 runs: one episode per excursion above delta, or every
        ``evaluation_period_s`` while the diagnosis stands (strategy ``"paper"``,
        ``max_iterations >= 2``; docs/design.md §7.5).
    retune_every : Literal["period", "segment"]
        ``"period"`` (default): a receding episode retunes every
        ``evaluation_period_s``; ``"segment"``: once per piece of the reference profile
        (ramp, hold), at least ``evaluation_period_s`` after the last retuning.
    local_grace_s : float
        ``combined`` only: how long the nodes' own retuning is given before the
        paper's iteration starts, s.
    nominal_k_mm_s_v, nominal_tau_s : float
        The nominal actuation model k / (s (tau s + 1)) the condition data are
        compared with.
    node_models : tuple[tuple[float, float], ...] | None
        The nominal (k, tau) of each node 1..n in that order (each node's design
        model), or None for ``(nominal_k_mm_s_v, nominal_tau_s)`` for every node.
    model_tolerance : float
        Relative deviation of an identified k or tau from the nominal that counts as
        evidence of loss of effectiveness.
    perf_tolerance : float
        Relative deviation of a node's E_i from the median of the others' that counts
        as evidence.
    min_confidence_pct : float
        Identification confidence below which condition data are not used.
    stuck_speed_mm_s, drive_v, stuck_s : float
        Lock-in-place evidence from STATUS: |velocity| below ``stuck_speed_mm_s``
        while |voltage| is above ``drive_v`` for ``stuck_s``.
    track_limit_mm : float
        After a total failure every rope is held at the faulty rope's length as it
        comes to rest, within this distance of its length at the response, mm.
    peer_moving : float
        The peer test of lock-in-place: the rope below ``stuck_speed_mm_s`` while the
        median of its peers moves at ``peer_moving`` times that or more, for
        ``stuck_s`` (float / hard-over: faster than the peers' median by
        ``runaway_speed_mm_s``, for ``runaway_s``).
    runaway_speed_mm_s, hardover_speed_mm_s, runaway_s : float
        Float / hard-over evidence from STATUS: moving faster than
        ``runaway_speed_mm_s`` against a drive above ``drive_v`` for ``runaway_s``;
        hard-over at or above ``hardover_speed_mm_s``, float below.
    status_timeout_s : float
        A node whose STATUS has not arrived for this long raises an alarm, s.
    weak_evidence_factor : float
        An excursion of the spread that no condition data explain (no supervisor
        report, no total failure in STATUS, no identified model off the nominal) counts
        as a fault, isolated on the performance index or the position, only beyond this
        many times ``delta_mm``.
    watchdog_cycles : int
        The watchdog (a CiA 301 heartbeat consumer): a node from which no frame at all
        (any of its ids, one failing its E2E check too) has arrived for this many
        cycles after its first STATUS is treated as failed, and the reference slows to
        a stop (its rate down by 1 per ``governor_slew_s``); still silent at
        ``status_timeout_s`` it is failed for good: isolated, every rope in SAFE_STOP
        (docs/design.md §19.5).
    babble_frames : int
        The babbling-idiot test: more frames than this in one cycle for
        ``watchdog_cycles`` cycles in a row, with an id of no message of the database
        (unexpected ids) or with a node's id but failing its E2E check (that node's
        ids), is a babbling participant: an alarm, and a safe stop where its ids
        preempt the schedule (a node babbling on its own ids is failed, as a silent
        one; docs/design.md §19.5).
    saturation_v, governor_slow, governor_stop, governor_hold_s, governor_slew_s : float
        The reference governor (strategies ``paper`` and ``combined``): while a node diagnosed
        with (or reporting) a loss of effectiveness reports a voltage of at least
        ``saturation_v`` (it cannot follow), the reference advances slower, at full
        speed up to a spread of ``governor_slow`` delta and stopped from
        ``governor_stop`` delta; back to full speed ``governor_hold_s`` after the last
        saturated STATUS, the rate changing by at most 1 per ``governor_slew_s``.
    governor_on_spread : bool
        The governor acts on the spread whenever a loss-of-effectiveness fault is
        diagnosed or reported, not only while the faulty drive saturates
        (docs/design.md §17).
    follow_band, follow_gain, follow_max : float
        Strategy ``combined``: a healthy node further than ``follow_band`` times
        ``delta_mm`` from an actuator diagnosed with, or reporting, a loss of
        effectiveness has its reference shifted towards it by ``follow_gain`` times
        the excess, at most ``follow_max`` times ``delta_mm``: synchronised to the
        slowest actuator at the reference level (docs/design.md §17.6).
        ``follow_band = 0``: off.
    length_filter_s : float
        Time constant of the coordinator's filter of each rope length (STATUS length
        corrected by its velocity), s; the synchronisation check (25) and every
        decision use the filtered lengths (0: the measured ones).
    """

    delta_mm: float = DELTA_MM
    strategy: str = "paper"
    period_s: float = PERIOD_S
    confirm_cycles: int = 3
    resync_s: float = 1.0
    isolation_wait_s: float = 1.0
    unknown_wait_s: float = 4.0
    evaluation_period_s: float = 5.0
    max_iterations: int = MAX_ITERATIONS
    repeat: Literal["resync", "receding"] = "resync"
    retune_every: Literal["period", "segment"] = "period"
    local_grace_s: float = 5.0
    nominal_k_mm_s_v: float = 9.43
    nominal_tau_s: float = 4.0
    model_tolerance: float = 0.25
    perf_tolerance: float = 0.5
    min_confidence_pct: float = 50.0
    stuck_speed_mm_s: float = 1.0
    drive_v: float = 3.0
    stuck_s: float = 0.3
    runaway_speed_mm_s: float = 20.0
    hardover_speed_mm_s: float = 80.0
    runaway_s: float = 0.3
    status_timeout_s: float = 0.1
    node_models: tuple[tuple[float, float], ...] | None = None
    length_filter_s: float = 0.2
    weak_evidence_factor: float = 2.0
    watchdog_cycles: int = 3
    babble_frames: int = 4
    peer_moving: float = 10.0
    track_limit_mm: float = 60.0
    saturation_v: float = 11.4
    governor_slow: float = 0.3
    governor_stop: float = 0.7
    governor_hold_s: float = 0.5
    governor_slew_s: float = 1.0
    governor_on_spread: bool = False
    follow_band: float = 0.05
    follow_gain: float = 15.0
    follow_max: float = 4.0

    def __post_init__(self) -> None:
        w = "CoordinatorConfig"
        strategy = str(getattr(self.strategy, "value", self.strategy))
        if strategy not in STRATEGIES:
            raise ParameterError(
                f"strategy must be one of {list(STRATEGIES)}, got {self.strategy!r} ({w})"
            )
        object.__setattr__(self, "strategy", strategy)
        for name, unit in (
            ("delta_mm", "mm"),
            ("period_s", "s"),
            ("resync_s", "s"),
            ("evaluation_period_s", "s"),
            ("nominal_k_mm_s_v", "mm/s/V"),
            ("nominal_tau_s", "s"),
            ("model_tolerance", ""),
            ("perf_tolerance", ""),
            ("stuck_speed_mm_s", "mm/s"),
            ("drive_v", "V"),
            ("stuck_s", "s"),
            ("runaway_speed_mm_s", "mm/s"),
            ("hardover_speed_mm_s", "mm/s"),
            ("runaway_s", "s"),
            ("status_timeout_s", "s"),
        ):
            object.__setattr__(self, name, require_positive(name, getattr(self, name), unit, w))
        for name in ("isolation_wait_s", "unknown_wait_s", "local_grace_s",
                     "length_filter_s"):
            object.__setattr__(self, name, require_nonnegative(name, getattr(self, name), "s", w))
        object.__setattr__(
            self,
            "min_confidence_pct",
            require_in_range("min_confidence_pct", self.min_confidence_pct, 0.0, 100.0, "%", w),
        )
        require_int_in_range("confirm_cycles", self.confirm_cycles, 1, 10_000, w)
        require_int_in_range("max_iterations", self.max_iterations, 1, 15, w)
        require_int_in_range("watchdog_cycles", self.watchdog_cycles, 1, 10_000, w)
        require_int_in_range("babble_frames", self.babble_frames, 1, 100_000, w)
        object.__setattr__(self, "track_limit_mm", require_nonnegative(
            "track_limit_mm", self.track_limit_mm, "mm", w))
        object.__setattr__(self, "peer_moving", require_in_range(
            "peer_moving", self.peer_moving, 1.0, 1000.0, "", w))
        for name in ("saturation_v", "governor_hold_s", "governor_slew_s"):
            object.__setattr__(self, name, require_positive(name, getattr(self, name),
                                                            "V" if name[0] == "s" else "s", w))
        object.__setattr__(self, "follow_band", require_in_range(
            "follow_band", self.follow_band, 0.0, 1.0, "", w))
        object.__setattr__(self, "follow_gain", require_in_range(
            "follow_gain", self.follow_gain, 0.0, 100.0, "", w))
        object.__setattr__(self, "follow_max", require_in_range(
            "follow_max", self.follow_max, 0.0, 10.0, "", w))
        object.__setattr__(self, "governor_slow", require_in_range(
            "governor_slow", self.governor_slow, 0.0, 1.0, "", w))
        object.__setattr__(self, "governor_stop", require_in_range(
            "governor_stop", self.governor_stop, 0.0, 1.0, "", w, low_open=True))
        if self.governor_stop <= self.governor_slow:
            raise ConfigurationError(
                f"governor_stop must be > governor_slow ({self.governor_slow!r}), got "
                f"{self.governor_stop!r} ({w})")
        object.__setattr__(self, "weak_evidence_factor", require_in_range(
            "weak_evidence_factor", self.weak_evidence_factor, 1.0, 100.0, "", w))
        if self.retune_every not in ("period", "segment"):
            raise ParameterError(
                f"retune_every must be 'period' or 'segment', got {self.retune_every!r} "
                f"({w})"
            )
        if self.repeat not in REPEATS:
            raise ParameterError(
                f"repeat must be one of {list(REPEATS)}, got {self.repeat!r} ({w})"
            )
        if self.repeat == "receding" and strategy != "paper":
            raise ConfigurationError(
                f"repeat='receding' needs strategy 'paper', got {strategy!r} ({w})"
            )
        if self.repeat == "receding" and self.max_iterations < 2:
            # the nodes solve again on a new iteration number, and the number cycles
            # 1..max_iterations: with 1 it never changes
            raise ConfigurationError(
                f"repeat='receding' needs max_iterations >= 2, got {self.max_iterations!r} "
                f"({w})"
            )
        if self.hardover_speed_mm_s <= self.runaway_speed_mm_s:
            raise ConfigurationError(
                f"hardover_speed_mm_s must be > runaway_speed_mm_s "
                f"({self.runaway_speed_mm_s!r} mm/s), got {self.hardover_speed_mm_s!r} ({w})"
            )
        if self.resync_s < self.period_s:
            raise ConfigurationError(
                f"resync_s must be >= period_s ({self.period_s!r} s), got {self.resync_s!r} "
                f"({w})"
            )

        # the physical ranges of the values a scenario sets (docs/design.md §19.1)
        object.__setattr__(
            self, "delta_mm", require_in_range("delta_mm", self.delta_mm, 0.1, 1300.0, "mm", w)
        )  # a spread of ropes in [200, 1500] mm never exceeds 1300 mm
        for name in ("resync_s", "isolation_wait_s", "unknown_wait_s", "evaluation_period_s",
                     "local_grace_s"):
            require_in_range(name, getattr(self, name), 0.0, 86_400.0, "s", w)
        require_in_range("model_tolerance", self.model_tolerance, 0.0, 100.0, "", w)

        if self.node_models is not None:
            models = []
            for i, (k, tau) in enumerate(self.node_models):
                models.append((
                    require_positive(f"node_models[{i}] k", k, "mm/s/V", w),
                    require_positive(f"node_models[{i}] tau", tau, "s", w),
                ))
            object.__setattr__(self, "node_models", tuple(models))

    def nominal(self, node: int) -> tuple[float, float]:
        """The nominal ``(k_mm_s_v, tau_s)`` of node ``node`` (1-based).

        Parameters
        ----------
        node : int
            The node, 1-based; one outside ``node_models`` (or without them) gets the shared
            nominal model.

        Returns
        -------
        tuple[float, float]
            ``(k, tau)``: mm/s per V and s.
        """
        if self.node_models is not None and 1 <= node <= len(self.node_models):
            return self.node_models[node - 1]
        return self.nominal_k_mm_s_v, self.nominal_tau_s

    def cycles(self, duration_s: float) -> int:
        """A duration as a whole number of control periods (at least 1).

        Parameters
        ----------
        duration_s : float
            The duration, s.

        Returns
        -------
        int
            ``round(duration_s / period_s)``, at least 1.
        """
        return max(1, round(duration_s / self.period_s))

    @classmethod
    def from_mapping(
        cls, values: Mapping[str, Any], where: str = "coordinator"
    ) -> CoordinatorConfig:
        """Build from a mapping, rejecting unknown keys with a message naming them.

        Keys of the scenario's ``[coordinator]`` table that belong to the nodes
        (``w1``, ``w2``, ``rho_s``, ``cond_every``) are ignored here.

        Parameters
        ----------
        values : Mapping[str, Any]
            Field name to value (the scenario's ``[coordinator]`` table).
        where : str, optional
            What the table is, for the message (default ``"coordinator"``).

        Returns
        -------
        CoordinatorConfig
            The config, validated.

        Raises
        ------
        ParameterError
            A key is neither a field nor a node key, or a value is invalid.
        """
        fields = {f.name for f in dataclasses.fields(cls)}
        node_keys = {"w1", "w2", "rho_s", "cond_every"}
        unknown = set(values) - fields - node_keys
        if unknown:
            raise ParameterError(
                f"{where}: unknown key(s) {sorted(unknown)}; allowed: {sorted(fields)}"
            )
        return cls(**{k: v for k, v in values.items() if k in fields})
