"""Configuration of one smart actuator node (:class:`NodeConfig`): its values, their
rules and defaults, and the admissible interval of eps they give.

Lengths are in mm and speeds in mm/s (the winch's design model and the bus signals);
everything else is SI. Field names carry the unit and follow the scenario's keys
(``ftcnet.sim.wiring`` builds a NodeConfig from a scenario).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

from ftcnet.checks import (
    require_in_range,
    require_int_in_range,
    require_nonnegative,
    require_positive,
)
from ftcnet.errors import ConfigurationError, ParameterError, TuningError
from ftcnet.strategy import DELTA_MM, MAX_ITERATIONS, PERIOD_S, STRATEGIES

if TYPE_CHECKING:
    from ftcnet.imc import EpsInterval

__all__ = ["DERIVATIVES", "STRATEGIES", "SYNC_LAWS", "NodeConfig"]

#: Synchronisation laws of eq. (28): the reconstruction of docs/design.md §7.3, a plain
#: cross-coupled term, none.
SYNC_LAWS = ("paper28", "cross", "none")
#: Where the derivative of the IMC-PD law acts (see :mod:`ftcnet.actuator.controller`).
DERIVATIVES = ("prefiltered", "measurement")
RETUNE_FROM = ("rest", "state")


#: Longest time constant of a design model or of its uncertainty interval, s.
_TAU_MAX_S = 1000.0

#: Physical ranges of the NodeConfig values a scenario sets: (name, low, high, unit).
#: The nominal design (k = 9.43 mm/s/V, tau = 4 s, eps = 3 s) lies well inside each.
_SCENARIO_RANGES: tuple[tuple[str, float, float, str], ...] = (
    ("model_k_mm_s_v", 0.01, 1000.0, "mm/s/V"),  # 1000x either side of the winch's 9.43
    ("model_tau_s", 1e-4, _TAU_MAX_S, "s"),  # and >= period_s (below)
    ("eps_s", 1e-4, 1000.0, "s"),
    ("eps_max_s", 1e-4, 1000.0, "s"),
    ("kf", 0.0, 10.0, "V/mm"),  # 10 V/mm saturates the 12 V drive at 1.2 mm
    ("ref_filter_s", 0.0, 1000.0, "s"),
    ("w1", 0.0, 1e6, ""),
    ("w2", 0.0, 1e6, ""),
    ("rho_s", 1e-4, 120.0, "s"),  # and >= one period and one prediction step (below)
    ("u_max_v", 1e-3, 48.0, "V"),  # the supply: small DC-motor drives stay <= 48 V
)


@dataclass(frozen=True, kw_only=True)
class NodeConfig:
    """Everything a :class:`~ftcnet.actuator.SmartActuator` needs besides its driver.

    Attributes
    ----------
    model_k_mm_s_v, model_tau_s : float
        The node's nominal design model k / (s (tau s + 1)) (eq. 8), k in mm/s per V.
    model_resistance_ohm : float
        Nominal armature circuit resistance, ohm (prior of the resistance estimate).
    eps_s : float
        IMC filter constant in use at start, s.
    noise_ratio : float
        N of eqs. (14)-(15), in [10, 20], bounds eps from below: eps >= tau / N.
    eps_max_s : float
        Upper end of the retuning search interval (the slowest closed loop accepted), s.
    tau_range_s : tuple[float, float] | None
        Interval of true time constants the design must stay robustly stable for
        (eqs. 11-13), or None for the interval spanned by the nominal and the
        identified time constant at reconfiguration.
    period_s : float
        Control period, s.
    u_max_v : float
        Output saturation of the controller, V (the supply).
    derivative : Literal["prefiltered", "measurement"]
        Where the D term acts: on the error to a first-order prefiltered reference
        (time constant ``ref_filter_s``), or on the measurement only
        (docs/design.md §7.3).
    ref_filter_s : float
        Time constant of the reference prefilter, s (> 0 for ``"prefiltered"``).
    bumpless_s : float
        Time constant with which the bumpless-transfer offset of a gain change decays, s.
    load_feedforward : bool
        Add ``-c/k`` of the identified speed offset ``c`` and gain ``k``
        (:class:`~ftcnet.actuator.diagnosis.VelocityIdentifier`) to the law once the
        identification is confident (docs/design.md §8). Needs the encoder.
    resistance_model : bool
        Local strategy: while the identifier re-identifies after a plant change, retune
        from the resistance estimate, ``tau = model_tau_s R_hat / model_resistance_ohm``,
        ``k = model_k_mm_s_v`` (docs/design.md §7.1). Needs the current measurement.
    retune_interval_s : float
        Local strategy: the shortest time between two retunings for the same plant
        change (the first after a change is immediate), s (docs/design.md §18.6).
    sync_law : Literal["paper28", "cross", "none"]
        Synchronisation term of eq. (28).
    kf, delta_mm : float
        The synchronisation gain of eq. (28), V/mm, and the synchronisation bound
        delta of eq. (25), mm.
    strategy : Literal["none", "paper", "local", "combined"]
        ``"none"``, ``"paper"`` (retune for the faulty peer on RECONFIGURE commands),
        ``"local"`` (retune itself from its own identified model when degraded) or
        ``"combined"`` (both).
    w1, w2, rho_s : float
        Weights of eq. (27) and the window of the performance index (26), also the
        prediction horizon of the retuning, s.
    max_iterations : int
        Iteration bound of Fig. 7 step 7: RECONFIGURE commands with a higher iteration
        number are ignored.
    probe_step_mm : float
        Reference step used by the predictions (retuning, local authority check) when
        the loops are at rest at the reference, mm.
    prediction_step_s : float
        Integration step of the predictions (exact ZOH discretisation), s; rounded to a
        whole number of control periods.
    replay_s : float
        The retuning of (27) predicts both loops over the reference of the last
        ``replay_s`` seconds (or a probe step when the reference did not move), s.
    retune_from : Literal["rest", "state"]
        The predictions of (27) start from rest over the replayed reference, or from
        the loops' current state over the next ``rho_s`` (docs/design.md §7.4).
    eps_rate_per_s : float
        Receding retuning (``retune_from = "state"``) only: the search of (27) is
        confined to ``[eps / f, eps f]`` around the eps in use, ``f = exp(eps_rate_per_s
        dt)``, ``dt`` the time since the last retuning, 1/s (0: the whole admissible
        interval; docs/design.md §17).
    eps_dead_band : float
        Receding retuning only: the eps in use is kept unless the optimum's predicted J
        of (27) is lower than the eps in use's by more than this fraction of it, [0, 1).
    eps_move_weight : float
        Receding retuning only: weight ``w`` of the move penalty
        ``w J(eps in use) ln(eps / eps in use)^2`` added to the J searched.
    eps_floor : float
        Receding retuning only: the lower end of the search as a fraction of the
        nominal eps (0: none).
    cond_every, heartbeat_every : int
        A COND (HEARTBEAT) frame is sent every this many cycles.
    stale_cycles : int
        A peer whose STATUS has not arrived for this many cycles is stale and ignored.
    n_nodes : int
        Number of nodes on the bus (1..n_nodes are valid node numbers).
    rls_window_s, rls_forgetting, rls_min_dv_mm_s : float
        Identification: length of the decimation window, forgetting factor per window
        update, and the excitation threshold (the change of speed over a window below
        which the window is not used).
    ke_v_s_rad, rope_mm_per_rad : float
        Back-EMF constant of the motor (V s/rad, Table 1) for the resistance estimate,
        and rope length per motor revolution angle (drum radius / gear ratio, mm/rad)
        to turn the encoder angle into rope motion.
    res_forgetting, res_min_current_a : float
        Resistance estimate: forgetting factor per cycle, and the current below which a
        sample is not used.
    loe_enter, loe_exit : float
        Supervisor: relative deviation of the identified tau (or k) from the nominal at
        which loss of effectiveness is declared, and below which it is cleared.
    r_enter, r_exit, gain_enter, gain_exit : float
        Supervisor, electrical evidence (with a current measurement): the relative
        deviation of the circuit resistance estimate from ``model_resistance_ohm``, and
        of the effectiveness ``gamma = ke_v_s_rad / Ke_hat`` from 1, at which loss of
        effectiveness is declared and below which it is cleared (docs/design.md §18.2).
    electrical_persistence_s, electrical_recovery_s : float
        How long the electrical indication of a loss of effectiveness (of its end)
        must persist before the class changes, s (docs/design.md §18.2).
    hard_over_persistence_s : float
        How long a hard-over or float indication must persist before the class
        changes (the node then cuts the drive: safe torque off and the brake), s
        (docs/design.md §18.3).
    fast_total_s : float
        The sample-by-sample float and hard-over tests: their indication must hold
        for this long, s (a leaky count), and the class changes without waiting for
        the window to close (docs/design.md §18.8).
    cmd_timeout_cycles : int
        The watchdog: cycles without a SYNC or an accepted CMD after which the node
        goes to its safe state (brake, 0 V) and reports it (EMCY 0x8130;
        docs/design.md §18.4).
    cmd_stale_cycles : int
        Cycles without an accepted CMD while SYNCs arrive (the command stale, the
        coordinator alive) after which the node goes to the same safe state
        (docs/design.md §19.5).
    emcy_copies : int
        Each EMCY is sent again with the next this many COND frames (the same class,
        code and node state; the coordinator takes a copy as one frame): a lost EMCY
        is not a lost diagnosis (docs/design.md §19.6).
    own_clock : bool
        A period whose SYNC was lost runs its cycle on the node's own clock, at the
        period's start, while the coordinator was heard within ``cmd_timeout_cycles``
        (a drive's local clock, which SYNC only aligns); False: no SYNC, no cycle (the
        voltage held, the next sample spanning 2T), as the HIL rig's node process runs
        (docs/design.md §19.6).
    min_confidence_pct : float
        Identification confidence needed before the supervisor uses the estimates.
    persistence_s, recovery_s : float
        How long a fault indication must persist before the class changes, and how long
        the healthy indication must persist before it changes back.
    stall_voltage_v, stall_speed_mm_s : float
        Total-failure tests: a command above ``stall_voltage_v`` is "driving"; a rope
        speed below ``stall_speed_mm_s`` is "still".
    float_current_a : float
        A mean current magnitude below this over a window is "no current" (an open
        driver), A (docs/design.md §7.7).
    sensor_noise_mm : float
        Rms noise of the rope-length sensor, mm, for the speed observer used where
        there is no encoder (the IR sensor: 1-6 mm over its range).
    """

    model_k_mm_s_v: float = 9.43
    model_tau_s: float = 4.0
    model_resistance_ohm: float = 15.5
    eps_s: float = 1.0
    noise_ratio: float = 20.0
    eps_max_s: float = 8.0
    tau_range_s: tuple[float, float] | None = None
    period_s: float = PERIOD_S
    u_max_v: float = 12.0
    derivative: Literal["prefiltered", "measurement"] = "prefiltered"
    ref_filter_s: float = 1.0
    bumpless_s: float = 0.5
    load_feedforward: bool = True
    resistance_model: bool = True
    sync_law: Literal["paper28", "cross", "none"] = "paper28"
    kf: float = 0.0
    delta_mm: float = DELTA_MM
    strategy: Literal["none", "paper", "local", "combined"] = "paper"
    w1: float = 1.0
    w2: float = 1.0
    rho_s: float = 5.0
    max_iterations: int = MAX_ITERATIONS
    probe_step_mm: float = 10.0
    retune_interval_s: float = 1.0
    prediction_step_s: float = 0.05
    replay_s: float = 20.0
    retune_from: Literal["rest", "state"] = "rest"
    eps_rate_per_s: float = 0.0
    eps_dead_band: float = 0.0
    eps_move_weight: float = 0.0
    eps_floor: float = 0.0
    cond_every: int = 10
    heartbeat_every: int = 10
    stale_cycles: int = 5
    n_nodes: int = 3
    rls_window_s: float = 0.3
    rls_forgetting: float = 0.95
    rls_min_dv_mm_s: float = 0.5
    ke_v_s_rad: float = 0.01767
    rope_mm_per_rad: float = 10.0 / 60.0
    res_forgetting: float = 0.995
    res_min_current_a: float = 0.05
    loe_enter: float = 0.25
    loe_exit: float = 0.12
    r_enter: float = 0.05
    r_exit: float = 0.03
    gain_enter: float = 0.06
    gain_exit: float = 0.04
    electrical_persistence_s: float = 0.6
    electrical_recovery_s: float = 0.6
    hard_over_persistence_s: float = 0.3
    fast_total_s: float = 0.15
    cmd_timeout_cycles: int = 3
    cmd_stale_cycles: int = 10
    emcy_copies: int = 5
    own_clock: bool = True
    min_confidence_pct: float = 50.0
    persistence_s: float = 1.0
    recovery_s: float = 3.0
    stall_voltage_v: float = 3.0
    stall_speed_mm_s: float = 1.0
    float_current_a: float = 0.005
    sensor_noise_mm: float = 3.0
    #: The admissible interval of eps for the nominal model (derived, not a parameter).
    eps_interval: EpsInterval = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        w = "NodeConfig"
        for name, unit in (
            ("model_k_mm_s_v", "mm/s/V"),
            ("model_tau_s", "s"),
            ("model_resistance_ohm", "ohm"),
            ("probe_step_mm", "mm"),
            ("prediction_step_s", "s"),
            ("replay_s", "s"),
            ("eps_s", "s"),
            ("eps_max_s", "s"),
            ("period_s", "s"),
            ("u_max_v", "V"),
            ("bumpless_s", "s"),
            ("delta_mm", "mm"),
            ("rho_s", "s"),
            ("rls_window_s", "s"),
            ("ke_v_s_rad", "V s/rad"),
            ("rope_mm_per_rad", "mm/rad"),
            ("persistence_s", "s"),
            ("recovery_s", "s"),
            ("electrical_persistence_s", "s"),
            ("electrical_recovery_s", "s"),
            ("hard_over_persistence_s", "s"),
            ("fast_total_s", "s"),
            ("stall_voltage_v", "V"),
            ("stall_speed_mm_s", "mm/s"),
            ("float_current_a", "A"),
            ("sensor_noise_mm", "mm"),
        ):
            object.__setattr__(self, name, require_positive(name, getattr(self, name), unit, w))
        for name, unit in (
            ("kf", "V/mm"),
            ("w1", ""),
            ("w2", ""),
            ("ref_filter_s", "s"),
            ("rls_min_dv_mm_s", "mm/s"),
            ("res_min_current_a", "A"),
            ("eps_rate_per_s", "1/s"),
            ("eps_move_weight", ""),
            ("eps_floor", ""),
            ("retune_interval_s", "s"),
        ):
            object.__setattr__(
                self, name, require_nonnegative(name, getattr(self, name), unit, w)
            )
        object.__setattr__(
            self, "noise_ratio", require_in_range("noise_ratio", self.noise_ratio, 10.0, 20.0,
                                                  "", w)
        )
        object.__setattr__(self, "eps_dead_band", require_in_range(
            "eps_dead_band", self.eps_dead_band, 0.0, 1.0, "", w, high_open=True))
        for name in ("rls_forgetting", "res_forgetting"):
            object.__setattr__(
                self, name, require_in_range(name, getattr(self, name), 0.5, 1.0, "", w)
            )
        for name in ("loe_enter", "loe_exit", "r_enter", "r_exit", "gain_enter", "gain_exit"):
            object.__setattr__(
                self, name, require_in_range(name, getattr(self, name), 0.0, 1.0, "", w,
                                             low_open=True, high_open=True)
            )
        object.__setattr__(
            self, "min_confidence_pct",
            require_in_range("min_confidence_pct", self.min_confidence_pct, 0.0, 100.0, "%", w),
        )
        for name, lo, hi in (
            ("max_iterations", 1, 15),
            ("cond_every", 1, 10_000),
            ("heartbeat_every", 1, 10_000),
            ("stale_cycles", 1, 10_000),
            ("cmd_timeout_cycles", 1, 10_000),
            ("cmd_stale_cycles", 1, 10_000),
            ("emcy_copies", 0, 1_000),
            ("n_nodes", 1, 15),
        ):
            require_int_in_range(name, getattr(self, name), lo, hi, w)
        if not isinstance(self.own_clock, bool):
            raise ParameterError(f"own_clock must be True or False, got {self.own_clock!r} ({w})")
        for name, allowed in (
            ("sync_law", SYNC_LAWS),
            ("strategy", STRATEGIES),
            ("derivative", DERIVATIVES),
            ("retune_from", RETUNE_FROM),
        ):
            value = getattr(self, name)
            if value not in allowed:
                raise ParameterError(f"{name} must be one of {allowed}, got {value!r} ({w})")
        if self.derivative == "prefiltered" and self.ref_filter_s <= 0.0:
            raise ConfigurationError(
                f"ref_filter_s must be > 0 s with derivative='prefiltered', "
                f"got {self.ref_filter_s!r} ({w})"
            )
        if self.loe_exit >= self.loe_enter:
            raise ConfigurationError(
                f"loe_exit must be < loe_enter ({self.loe_enter!r}) for hysteresis, "
                f"got {self.loe_exit!r} ({w})"
            )
        for enter, exit_ in (("r_enter", "r_exit"), ("gain_enter", "gain_exit")):
            if getattr(self, exit_) >= getattr(self, enter):
                raise ConfigurationError(
                    f"{exit_} must be < {enter} ({getattr(self, enter)!r}) for hysteresis, "
                    f"got {getattr(self, exit_)!r} ({w})"
                )
        if self.rls_window_s < 2.0 * self.period_s:
            raise ConfigurationError(
                f"rls_window_s must be >= 2 control periods ({2.0 * self.period_s!r} s), "
                f"got {self.rls_window_s!r} ({w})"
            )
        # the physical ranges of the values a scenario sets (docs/design.md §19.1): a
        # design model, a filter constant or a horizon beyond them is no design, and the
        # products of the retuning (k eps, rho / period) leave floating point
        for name, low, high, unit in _SCENARIO_RANGES:
            require_in_range(name, getattr(self, name), low, high, unit, w)
        if self.model_tau_s < self.period_s:
            raise ConfigurationError(
                f"model_tau_s must be >= period_s ({self.period_s!r} s): a lag shorter "
                f"than a control period is not resolved, got {self.model_tau_s!r} ({w})"
            )
        horizon_min = max(self.period_s, self.prediction_step_s)
        if self.rho_s < horizon_min:
            raise ConfigurationError(
                f"rho_s must be >= {horizon_min!r} s (a control period and a prediction "
                f"step), got {self.rho_s!r} ({w})"
            )
        if self.tau_range_s is not None:
            lo_t, hi_t = self.tau_range_s
            lo_t = require_in_range("tau_range_s[0]", lo_t, self.period_s, _TAU_MAX_S, "s", w)
            hi_t = require_in_range("tau_range_s[1]", hi_t, self.period_s, _TAU_MAX_S, "s", w)
            if hi_t < lo_t:
                raise ConfigurationError(
                    f"tau_range_s must be (low, high) with low <= high, got "
                    f"{self.tau_range_s!r} ({w})"
                )
            object.__setattr__(self, "tau_range_s", (lo_t, hi_t))
        object.__setattr__(self, "eps_interval", self._admissible_interval())

    def _admissible_interval(self) -> EpsInterval:
        """The admissible interval of eps (``ftcnet.imc.admissible_eps``); eps_s in it."""
        from ftcnet.imc import IntegratingLag, ParameterIntervals, admissible_eps

        w = "NodeConfig"
        nominal = IntegratingLag(k=self.model_k_mm_s_v, tau=self.model_tau_s)
        unc = None if self.tau_range_s is None else ParameterIntervals(tau=self.tau_range_s)
        try:
            iv = admissible_eps(
                nominal, noise_ratio=self.noise_ratio, uncertainty=unc, eps_max=self.eps_max_s
            )
        except TuningError as exc:
            raise ConfigurationError(f"eps_s has no admissible interval: {exc} ({w})") from exc
        if not iv.contains(self.eps_s):
            raise ConfigurationError(
                f"eps_s must lie in the admissible interval [{iv.lower:.6g}, {iv.upper:.6g}] s "
                f"({iv.lower_reason}; {iv.upper_reason}), got {self.eps_s!r} ({w})"
            )
        return iv

    @property
    def window_cycles(self) -> int:
        """Cycles per identification window (``rls_window_s / period_s``, rounded)."""
        return max(2, round(self.rls_window_s / self.period_s))

    @property
    def prediction_cycles(self) -> int:
        """Control periods per prediction step (at least 1)."""
        return max(1, round(self.prediction_step_s / self.period_s))

    @property
    def rho_cycles(self) -> int:
        """Cycles in the performance-index window rho (at least 1)."""
        return max(1, round(self.rho_s / self.period_s))

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> NodeConfig:
        """Build a config from a mapping, rejecting unknown keys by name.

        Parameters
        ----------
        values : Mapping[str, Any]
            Field name to value, for any of the init fields of :class:`NodeConfig` (the
            others keep their defaults).

        Returns
        -------
        NodeConfig
            The config, validated.

        Raises
        ------
        ConfigurationError
            If ``values`` holds a key that is not a field of :class:`NodeConfig`, or
            values that contradict each other.
        ParameterError
            A value out of its range.
        """
        known = {f.name for f in dataclasses.fields(cls) if f.init}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ConfigurationError(
                f"unknown NodeConfig field(s) {unknown}; known fields: {sorted(known)}"
            )
        return cls(**dict(values))

    def replace(self, **changes: Any) -> NodeConfig:
        """A copy with ``changes`` applied (validated; unknown names rejected).

        Parameters
        ----------
        **changes : Any
            Field name to its new value, for init fields of :class:`NodeConfig`.

        Returns
        -------
        NodeConfig
            The copy, validated.

        Raises
        ------
        ConfigurationError
            A name of ``changes`` is not a field, or values that contradict each other.
        ParameterError
            A value out of its range.
        """
        merged = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}
        unknown = sorted(set(changes) - set(merged))
        if unknown:
            raise ConfigurationError(f"unknown NodeConfig field(s) {unknown}")
        merged.update(changes)
        return NodeConfig(**merged)
