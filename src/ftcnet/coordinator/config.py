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
    delta_mm:
        Bound of (25) and detection threshold of Fig. 7 step 2, mm.
    strategy:
        ``"none"``: detect, isolate, classify and log only. ``"paper"``: Fig. 7 —
        lock-in-place holds every node at the stuck position, loss of effectiveness
        runs the RECONFIGURE iteration of steps 5-7, float and hard-over stop the
        healthy nodes and raise an alarm. ``"local"``: the nodes retune themselves;
        the coordinator only monitors and logs. ``"combined"``: local retuning first;
        the paper's iteration if the deviation persists for ``local_grace_s``, and the
        paper's total-failure responses.
    period_s:
        Control period, s (one :meth:`Coordinator.start_cycle` per period).
    confirm_cycles:
        Cycles the spread must exceed delta before a detection.
    resync_s:
        How long the spread must stay within delta to count as re-synchronised, s
        (ends an episode with a ``recovery`` event and re-arms the detection).
    isolation_wait_s:
        After a detection, how long to wait for conclusive condition data (a
        supervisor's report, a stuck or runaway rope, an identified model off the
        nominal, an outlying E_i) before isolating the position outlier, s.
    unknown_wait_s:
        After an isolation on the position alone (class UNKNOWN), how long to wait for
        conclusive evidence before responding as to a loss of effectiveness, s.
    evaluation_period_s:
        Fig. 7 step 7: time each RECONFIGURE iteration is given before the deviation
        is checked again, s.
    max_iterations:
        Iteration bound of step 7 (1..15: the CMD ``iteration`` signal is 4 bits).
    repeat:
        ``"resync"`` (the paper's step 7 read literally): an episode of iterations ends
        when the spread is back within delta, or at the bound. ``"receding"`` (Fig. 7
        repeated with fresh condition data, as the shipped ``paper_fault_paper``;
        strategy ``"paper"``, ``max_iterations >= 2``): a node's own loss-of-effectiveness
        report starts the procedure, and an episode on that report goes on every
        ``evaluation_period_s`` until the node reports health again (the nodes then
        solve (27) from the loops' current state: ``NodeConfig.retune_from="state"``).
    local_grace_s:
        ``combined`` only: how long the nodes' own retuning is given before the
        paper's iteration starts, s.
    nominal_k_mm_s_v, nominal_tau_s:
        The nominal actuation model k / (s (tau s + 1)) the condition data are
        compared with.
    node_models:
        The nominal (k, tau) of each node 1..n in that order (each node's design
        model), or None for ``(nominal_k_mm_s_v, nominal_tau_s)`` for every node.
    model_tolerance:
        Relative deviation of an identified k or tau from the nominal that counts as
        evidence of loss of effectiveness.
    perf_tolerance:
        Relative deviation of a node's E_i from the median of the others' that counts
        as evidence.
    min_confidence_pct:
        Identification confidence below which condition data are not used.
    stuck_speed_mm_s, drive_v, stuck_s:
        Lock-in-place evidence from STATUS: |velocity| below ``stuck_speed_mm_s``
        while |voltage| is above ``drive_v`` for ``stuck_s``.
    runaway_speed_mm_s, hardover_speed_mm_s, runaway_s:
        Float / hard-over evidence from STATUS: moving faster than
        ``runaway_speed_mm_s`` against a drive above ``drive_v`` for ``runaway_s``;
        hard-over at or above ``hardover_speed_mm_s``, float below.
    status_timeout_s:
        A node whose STATUS has not arrived for this long raises an alarm, s.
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
        for name in ("isolation_wait_s", "unknown_wait_s", "local_grace_s"):
            object.__setattr__(self, name, require_nonnegative(name, getattr(self, name), "s", w))
        object.__setattr__(
            self,
            "min_confidence_pct",
            require_in_range("min_confidence_pct", self.min_confidence_pct, 0.0, 100.0, "%", w),
        )
        require_int_in_range("confirm_cycles", self.confirm_cycles, 1, 10_000, w)
        require_int_in_range("max_iterations", self.max_iterations, 1, 15, w)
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

        # the physical ranges of the values a scenario sets (docs/design.md §17.1)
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
        """The nominal ``(k_mm_s_v, tau_s)`` of node ``node`` (1-based)."""
        if self.node_models is not None and 1 <= node <= len(self.node_models):
            return self.node_models[node - 1]
        return self.nominal_k_mm_s_v, self.nominal_tau_s

    def cycles(self, duration_s: float) -> int:
        """A duration as a whole number of control periods (at least 1)."""
        return max(1, round(duration_s / self.period_s))

    @classmethod
    def from_mapping(
        cls, values: Mapping[str, Any], where: str = "coordinator"
    ) -> CoordinatorConfig:
        """Build from a mapping, rejecting unknown keys with a message naming them.

        Keys of the scenario's ``[coordinator]`` table that belong to the nodes
        (``w1``, ``w2``, ``rho_s``, ``cond_every``) are ignored here.
        """
        fields = {f.name for f in dataclasses.fields(cls)}
        node_keys = {"w1", "w2", "rho_s", "cond_every"}
        unknown = set(values) - fields - node_keys
        if unknown:
            raise ParameterError(
                f"{where}: unknown key(s) {sorted(unknown)}; allowed: {sorted(fields)}"
            )
        return cls(**{k: v for k, v in values.items() if k in fields})
