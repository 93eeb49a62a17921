"""Scenario files: the pydantic schema, TOML loading and ``--set`` overrides.

A scenario is one TOML file (stdlib :mod:`tomllib`) describing one run of the crane
(:class:`Scenario`): duration and control period, seed, the plant and its
manufacturing spread, the sensors, the three smart actuators, the faults, the
reference profile, the coordinator, the bus, the outputs and the scoring windows.
Unknown keys are errors; every error is a :class:`ftcnet.errors.ScenarioError` whose
one-line message names the file, the key and the rule. Overrides
(``--set coordinator.delta_mm=30``) are applied to the parsed table before validation;
the value is parsed as a TOML value (``30``, ``"paper"``, ``[1, 2]``, ``true``), a bare
word that is not valid TOML is taken as a string, and list items are addressed by
index (``faults.0.onset_s=40`` or ``faults[0].onset_s=40``). docs/design.md §3, §11,
§19.1.
"""

from __future__ import annotations

import copy
import math
import re
import sys
import tomllib
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    Strict,
    ValidationError,
    model_validator,
)

from ftcnet.actuator.config import NodeConfig
from ftcnet.coordinator.config import CoordinatorConfig
from ftcnet.errors import InputError, ScenarioError
from ftcnet.sim.input_limits import (
    check_override,
    check_toml_text,
    loads_toml,
    read_scenario_text,
)
from ftcnet.strategy import PERIOD_S, Strategy

__all__ = [
    "ActuatorSpec",
    "BusFaultSpec",
    "BusSender",
    "BusSpec",
    "CoordinatorSpec",
    "FaultSpec",
    "OutputSpec",
    "PlantSpec",
    "ReferenceSpec",
    "Scenario",
    "SensorSpec",
    "Strategy",
    "WindowSpec",
    "apply_overrides",
    "load_scenario",
    "parse_override",
    "resolve_scenario_path",
    "resolve_shipped",
    "shipped",
    "shipped_scenarios",
]

#: Number of winches of the crane (``ftcnet.plant.Crane.n``).
N_ACTUATORS = 3
#: Most control cycles of a run: a day at 1 ms (the bus schedule needs about 1 ms).
_MAX_CYCLES = 86_400_000.0


class _Strict(BaseModel):
    """Base of every scenario table: unknown keys are errors, values are not coerced,
    floats must be finite (NaN and infinities are refused with that rule, not with
    whichever bound check happens to fail first).

    pydantic's strict mode: a number field takes a TOML integer or float, never a
    string (``"3.0"``) or a boolean (``true``); an integer field never a float; a
    boolean field only ``true``/``false``. The pairs (TOML arrays of two numbers) and
    the strategy name are validated with ``Strict(False)`` on the container only: a
    TOML array is a list, not a tuple, and the strategy a string, not the enum; their
    items are still strict.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


def _integer_not_bool(v: Any) -> Any:
    """Refuse what a Literal of integers would take by equality (``true``, ``1.0``)."""
    if isinstance(v, bool) or not isinstance(v, int):
        raise ValueError(f"must be the integer 1 or -1, got {v!r}")
    return v


#: A pair of numbers from a TOML array (its items strict).
_Pair = Annotated[tuple[float, float], Strict(False)]


def _node_default(name: str) -> Any:
    """The default of a NodeConfig field: the scenario's default of the same key."""
    return NodeConfig.__dataclass_fields__[name].default


def _coordinator_default(name: str) -> Any:
    """The default of a CoordinatorConfig field: the scenario's default of the key."""
    return CoordinatorConfig.__dataclass_fields__[name].default


def _finite(name: str, v: float) -> float:
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v!r}")
    return v


class PlantSpec(_Strict):
    """The crane: manufacturing spread and initial state.

    Attributes
    ----------
    spread_pct : Annotated[float, Field(ge=0.0, le=20.0)]
        Half-width (percent) of the seeded, uniform manufacturing spread of R, Kt = Ke
        and J of each winch (``ftcnet.plant.CraneParams.spread`` times 100).
    initial_length_mm : list[Annotated[float, Field(ge=200.0, le=1500.0)]]
        Initial rope lengths, one per actuator (at rest).
    external_resistor_ohm : Annotated[float, Field(ge=0.0)]
        Series resistor of every motor in normal operation (the paper's 7.5 ohm).
    supply_v : Annotated[float, Field(gt=0.0)]
        Supply voltage: the drivers saturate at +- this.
    """

    spread_pct: Annotated[float, Field(ge=0.0, le=20.0)] = 3.0
    initial_length_mm: list[Annotated[float, Field(ge=200.0, le=1500.0)]] = Field(
        default_factory=lambda: [400.0, 400.0, 400.0]
    )
    # the winch's design lag (4 s) needs the motor's electrical damping: with much more
    # than 200 ohm in series the rotor alone is slower (WinchParams refuses 1 kohm);
    # small DC-motor drives stay <= 48 V
    external_resistor_ohm: Annotated[float, Field(ge=0.0, le=200.0)] = 7.5
    supply_v: Annotated[float, Field(gt=0.0, le=48.0)] = 12.0

    @model_validator(mode="after")
    def _check(self) -> PlantSpec:
        if len(self.initial_length_mm) != N_ACTUATORS:
            raise ValueError(
                f"initial_length_mm must have {N_ACTUATORS} values, "
                f"got {len(self.initial_length_mm)}"
            )
        return self


class SensorSpec(_Strict):
    """The rope-length sensors and the other measurements of each node."""

    noise_v: Annotated[float, Field(ge=0.0, le=1.0)] = 0.003
    compensate: bool = True
    measure_current: bool = True
    encoder: bool = True


class ActuatorSpec(_Strict):
    """One smart actuator (node) and its local controller.

    Attributes
    ----------
    node : Annotated[int, Field(ge=1, le=N_ACTUATORS)]
        Node number, 1..3.
    eps_s : float
        IMC filter constant in use at the start, seconds. Must lie in the admissible
        interval of :func:`ftcnet.imc.admissible_eps` for the nominal model.
    noise_ratio : float
        N of eq. (14)-(15), in [10, 20]: the high-to-low frequency gain bound of the
        controller; it gives the lower bound eps >= tau / N.
    eps_max_s : float
        The slowest closed loop accepted (upper bound of the interval), s.
    model_k_mm_s_v, model_tau_s : float
        The node's design model k / (s (tau s + 1)) (eq. 8): k in mm/s per V, tau in s.
    tau_range_s : tuple[float, float] | None
        The interval of true time constants the design must stay robustly stable for
        (eq. 11-13), or None for a perfect model.
    kf : float
        Gain of the synchronisation term ``kf (y_f - y_i)`` of eq. (28), V/mm.
    sync_law : Literal["paper28", "cross", "none"]
        ``"paper28"`` (the reconstruction of eq. 28), ``"cross"`` (cross-coupled term
        only) or ``"none"``.
    derivative : Literal["prefiltered", "measurement"]
        Where the D term of eq. (9) acts (``ftcnet.actuator.controller``):
        ``"prefiltered"`` (on the error to a first-order prefiltered reference) or
        ``"measurement"`` (on the measured speed only).
    ref_filter_s : float
        Time constant of that first-order reference prefilter, s.
    """

    node: Annotated[int, Field(ge=1, le=N_ACTUATORS)]
    eps_s: float = _node_default("eps_s")
    noise_ratio: float = _node_default("noise_ratio")
    eps_max_s: float = _node_default("eps_max_s")
    model_k_mm_s_v: float = _node_default("model_k_mm_s_v")
    model_tau_s: float = _node_default("model_tau_s")
    tau_range_s: _Pair | None = _node_default("tau_range_s")
    kf: float = _node_default("kf")
    sync_law: Literal["paper28", "cross", "none"] = _node_default("sync_law")
    derivative: Literal["prefiltered", "measurement"] = _node_default("derivative")
    ref_filter_s: float = _node_default("ref_filter_s")


class FaultSpec(_Strict):
    """One fault of the hardware (``ftcnet.plant.faults``).

    ``kind`` selects the fault and which of the value fields apply:
    ``resistance`` (``resistance_ohm``: the circuit resistance while active; the
    paper's fault type 1 is 8.0 ohm, type 2 23.0 ohm), ``loss_of_effectiveness``
    (``gamma`` in (0, 1): eq. 16-18), ``lock_in_place``, ``float``, ``hard_over``
    (``direction``: +1 pays rope out, -1 hauls in; default +1) and ``friction``
    (``viscous_factor`` >= 1 and/or ``coulomb_nm`` >= 0). The fault is active on
    ``onset_s <= t < end_s`` (``end_s`` omitted: to the end of the run).
    """

    kind: Literal[
        "resistance", "loss_of_effectiveness", "lock_in_place", "float", "hard_over", "friction"
    ]
    actuator: Annotated[int, Field(ge=1)]
    onset_s: Annotated[float, Field(ge=0.0)]
    end_s: Annotated[float, Field(gt=0.0)] | None = None
    # the circuit of the winch: its winding alone is 8 ohm (fault type 1), the normal
    # circuit 15.5 ohm; 0.1 ohm a short of the wiring, 10 kohm as good as open (float)
    resistance_ohm: Annotated[float, Field(ge=0.1, le=10_000.0)] | None = None
    gamma: Annotated[float, Field(gt=0.0, lt=1.0)] | None = None
    direction: Annotated[Literal[1, -1], BeforeValidator(_integer_not_bool)] | None = None
    # the motor's stall torque is about 0.014 N m (Kt 12 V / 15.5 ohm): 1 N m of dry
    # friction, or 1000 times the viscous friction, locks the winch already
    viscous_factor: Annotated[float, Field(ge=1.0, le=1000.0)] | None = None
    coulomb_nm: Annotated[float, Field(ge=0.0, le=1.0)] | None = None
    label: str = ""

    @model_validator(mode="after")
    def _check(self) -> FaultSpec:
        needs = {
            "resistance": ("resistance_ohm",),
            "loss_of_effectiveness": ("gamma",),
            "friction": ("viscous_factor", "coulomb_nm"),
        }
        allowed = {
            "resistance": {"resistance_ohm"},
            "loss_of_effectiveness": {"gamma"},
            "lock_in_place": set(),
            "float": set(),
            "hard_over": {"direction"},
            "friction": {"viscous_factor", "coulomb_nm"},
        }[self.kind]
        need = needs.get(self.kind)
        if need is not None and all(getattr(self, n) is None for n in need):
            raise ValueError(f"a {self.kind} fault needs {' or '.join(need)}")
        for extra in ("resistance_ohm", "gamma", "direction", "viscous_factor", "coulomb_nm"):
            if extra not in allowed and getattr(self, extra) is not None:
                raise ValueError(f"{extra} does not apply to a {self.kind} fault")
        if self.end_s is not None and self.end_s <= self.onset_s:
            raise ValueError(
                f"end_s must be > onset_s ({self.onset_s!r} s), got {self.end_s!r}"
            )
        return self


class ReferenceSpec(_Strict):
    """The reference rope length, the same for every actuator.

    ``kind``:

    - ``steps``: ``points`` = [[t_s, length_mm], ...]; the reference jumps to each
      length at its time and holds it.
    - ``ramps``: the same points, joined linearly (held before the first and after the
      last).
    - ``table``: like ``ramps`` (a table of points, linear interpolation).
    - ``square``: between ``low_mm`` and ``high_mm`` with ``period_s``, starting low at
      ``start_s``, each edge a ramp of ``rate_mm_s`` (0 = a step).

    ``rate_mm_s`` > 0 also limits the slope of ``steps`` (a rate-limited step).
    """

    kind: Literal["steps", "ramps", "square", "table"] = "steps"
    points: list[_Pair] = Field(default_factory=list)
    low_mm: Annotated[float, Field(ge=200.0, le=1500.0)] = 400.0
    high_mm: Annotated[float, Field(ge=200.0, le=1500.0)] = 800.0
    # a square wave faster than 0.1 s is far beyond the winches (60 mm/s); the number
    # of its edges over the run is bounded by the profile (200,000)
    period_s: Annotated[float, Field(ge=0.1, le=86_400.0)] = 60.0
    start_s: Annotated[float, Field(ge=0.0)] = 0.0
    rate_mm_s: Annotated[float, Field(ge=0.0, le=1e6)] = 0.0

    @model_validator(mode="after")
    def _check(self) -> ReferenceSpec:
        if self.kind in ("steps", "ramps", "table"):
            if not self.points:
                raise ValueError(f"a {self.kind} reference needs at least one point")
            last = -math.inf
            for i, (t, length) in enumerate(self.points):
                _finite(f"points[{i}] time", t)
                if t < 0.0:
                    raise ValueError(f"points[{i}] time must be >= 0 s, got {t!r}")
                if t < last:
                    raise ValueError(
                        f"points times must be non-decreasing, got {t!r} after {last!r}"
                    )
                if not 200.0 <= length <= 1500.0:
                    raise ValueError(
                        f"points[{i}] length must be in [200, 1500] mm, got {length!r}"
                    )
                last = t
        elif self.high_mm <= self.low_mm:
            raise ValueError(f"high_mm must be > low_mm ({self.low_mm!r}), got {self.high_mm!r}")
        return self

    def to_profile(self, duration_s: float, where: str = "reference") -> Any:
        """Build the :class:`ftcnet.coordinator.reference.ReferenceProfile`.

        Parameters
        ----------
        duration_s : float
            The scenario's duration, s, > 0.
        where : str, optional
            What the table is, for the messages (default ``"reference"``).

        Returns
        -------
        Any
            The ``ReferenceProfile``.

        Raises
        ------
        ParameterError
            A spec the profile cannot be built from.
        """
        from ftcnet.coordinator.reference import ReferenceProfile

        return ReferenceProfile.from_spec(self, duration_s, where=where)


class CoordinatorSpec(_Strict):
    """The control coordinator: threshold, strategy and the retuning of eq. (27).

    ``delta_mm``, ``strategy``, ``max_iterations``, ``repeat`` and the optional timings
    (``confirm_cycles``, ``resync_s``, ``isolation_wait_s``, ``evaluation_period_s``,
    ``local_grace_s``, ``model_tolerance``, ``watchdog_cycles``, ``length_filter_s``,
    ``governor_slew_s``, ``governor_on_spread``, ``follow_band``, ``follow_gain``, ``follow_max``;
    omitted: the defaults of ``ftcnet.coordinator.CoordinatorConfig``) configure the
    coordinator; ``delta_mm``, ``strategy``, ``w1``, ``w2``, ``rho_s`` (eq. 26-27),
    ``max_iterations``, ``cond_every`` and ``repeat`` (``"receding"``: ``retune_from =
    "state"``) the nodes (``ftcnet.sim.wiring``; the readings of ``repeat``:
    docs/design.md §7.5).
    """

    delta_mm: float = _coordinator_default("delta_mm")
    strategy: Annotated[Strategy, Strict(False)] = Strategy(_coordinator_default("strategy"))
    w1: float = _node_default("w1")
    w2: float = _node_default("w2")
    rho_s: float = _node_default("rho_s")
    max_iterations: int = _coordinator_default("max_iterations")
    repeat: Literal["resync", "receding"] = _coordinator_default("repeat")
    cond_every: int = _node_default("cond_every")
    eps_rate_per_s: float = _node_default("eps_rate_per_s")
    eps_dead_band: float = _node_default("eps_dead_band")
    eps_move_weight: float = _node_default("eps_move_weight")
    eps_floor: float = _node_default("eps_floor")
    confirm_cycles: int | None = None
    resync_s: float | None = None
    isolation_wait_s: float | None = None
    evaluation_period_s: float | None = None
    local_grace_s: float | None = None
    model_tolerance: float | None = None
    watchdog_cycles: int | None = None
    length_filter_s: float | None = None
    follow_band: float | None = None
    follow_gain: float | None = None
    follow_max: float | None = None
    governor_slew_s: float | None = None
    governor_on_spread: bool | None = None


#: The bus endpoints a ``[[bus.faults]]`` rule may name.
BusSender = Literal["coordinator", "node1", "node2", "node3"]


class BusFaultSpec(_Strict):
    """One ``[[bus.faults]]`` rule: a participant's failure on the bus from ``start_s``.

    ``silence``: ``sender`` stops transmitting (a node: its process, board or cable; the
    coordinator: every SYNC and CMD). ``babble``: ``sender`` floods ``babble_id`` at
    ``rate_hz`` frames per second (random payloads; a low id starves the others, the
    bus saturates). ``drop``, ``corrupt``, ``delay``: the frames of ``sender`` (every
    sender if omitted), of ``ids`` if given, with ``probability``
    (:class:`ftcnet.fieldbus.BusFault`).

    Attributes
    ----------
    kind : Literal["silence", "babble", "drop", "corrupt", "delay"]
        What happens.
    sender : BusSender | None
        ``"coordinator"`` or ``"node1"`` .. ``"node3"``; required for silence and babble.
    start_s : float
        From this simulated time, s (before the run's end).
    end_s : float | None
        Until this time, s (None: to the end).
    probability : float
        Chance per matching frame (per window for a babble), in [0, 1].
    ids : list[int] | None
        Only frames with these 11-bit identifiers (None: all).
    babble_id : int
        The babbler's identifier, 0..0x7FF (0: wins every arbitration).
    rate_hz : float
        The babbler's rate, frames/s, up to what a 1 Mbit/s bus carries (about
        21,277/s: 47-bit frames).
    """

    kind: Literal["silence", "babble", "drop", "corrupt", "delay"]
    sender: BusSender | None = None
    start_s: Annotated[float, Field(ge=0.0, le=86_400.0)] = 0.0
    end_s: Annotated[float, Field(gt=0.0, le=86_400.0)] | None = None
    probability: Annotated[float, Field(ge=0.0, le=1.0)] = 1.0
    ids: list[Annotated[int, Field(ge=0, le=0x7FF)]] | None = None
    babble_id: Annotated[int, Field(ge=0, le=0x7FF)] = 0
    rate_hz: Annotated[float, Field(gt=0.0, le=1_000_000 / 47)] = 1000.0

    @model_validator(mode="after")
    def _check(self) -> BusFaultSpec:
        if self.kind in ("silence", "babble") and self.sender is None:
            raise ValueError(f"sender must name the {self.kind} endpoint "
                             "(coordinator, node1, node2 or node3), got none")
        if self.end_s is not None and self.end_s <= self.start_s:
            raise ValueError(f"end_s must be > start_s ({self.start_s!r} s), "
                             f"got {self.end_s!r}")
        return self

    def to_fault(self) -> Any:
        """The :class:`ftcnet.fieldbus.BusFault` of this rule."""
        from ftcnet.fieldbus.faults import BusFault

        return BusFault(
            self.kind, probability=self.probability, sender=self.sender,
            arbitration_ids=None if self.ids is None else frozenset(self.ids),
            start_s=self.start_s, end_s=math.inf if self.end_s is None else self.end_s,
            babble_id=self.babble_id,
            rate_hz=self.rate_hz if self.kind == "babble" else None,
        )


class SecOCSpec(_Strict):
    """Authenticated frames (docs/design.md §20): the rig's key file.

    A relative ``key_file`` is relative to the scenario file's folder; the environment
    variable ``FTCNET_SECOC_KEY_FILE`` overrides it.
    """

    key_file: Annotated[str, Field(min_length=1, max_length=4096)]


class AttackSpec(_Strict):
    """One attack on the bus (``[[bus.attacks]]``, :mod:`ftcnet.sim.attacks`).

    ``kind``: ``forge`` (the last genuine frame of ``message`` with ``signals``
    changed, alive counter + 1 and a valid E2E CRC), ``replay`` (the genuine frames of
    ``message`` and their cryptographic PDUs as seen ``lag_s`` earlier), ``flood``
    (``rate`` forged frames a cycle), ``counter-steal`` (the last genuine payload with
    the E2E counter and the freshness ``skip`` values ahead, sent before the genuine
    frame). ``mac``: ``random`` adds a cryptographic PDU with the expected truncated
    freshness, a correct message link and a random MAC; ``none`` sends no PDU.
    """

    kind: Literal["forge", "replay", "flood", "counter-steal"]
    message: Annotated[str, Field(min_length=1, max_length=40)]
    start_s: Annotated[float, Field(ge=0.0)]
    end_s: Annotated[float, Field(gt=0.0)]
    signals: dict[str, float] = Field(default_factory=dict, max_length=16)
    mac: Literal["random", "none"] = "random"
    rate: Annotated[int, Field(ge=1, le=100)] = 1
    lag_s: Annotated[float, Field(gt=0.0, le=3600.0)] = 1.0
    skip: Annotated[int, Field(ge=1, le=14)] = 1

    @model_validator(mode="after")
    def _check(self) -> AttackSpec:
        if self.end_s <= self.start_s:
            raise ValueError(f"end_s must be > start_s ({self.start_s!r} s), got {self.end_s!r}")
        return self


class BusSpec(_Strict):
    """The CAN bus and its seeded fault injection (``faults``: ``[[bus.faults]]``
    rules, :class:`BusFaultSpec`)."""

    # CAN 2.0 (ISO 11898): 10 kbit/s .. 1 Mbit/s
    bitrate: Annotated[int, Field(ge=10_000, le=1_000_000)] = 500_000
    drop_prob: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0
    corrupt_prob: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0
    delay_prob: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0
    faults: Annotated[list[BusFaultSpec], Field(max_length=64)] = Field(default_factory=list)
    # SecOC and attacks (docs/design.md §20; ftcnet.sim.attacks)
    secoc: SecOCSpec | None = None
    attacks: list[AttackSpec] = Field(default_factory=list, max_length=64)


class OutputSpec(_Strict):
    """What a run writes into its results folder."""

    traces: bool = True
    events: bool = True
    can_log: Literal["none", "asc", "blf", "mf4"] = "none"
    figures: bool = False


class WindowSpec(_Strict):
    """A scoring window for the metrics (Table 2 uses 30 s windows)."""

    name: Annotated[str, Field(min_length=1)]
    start_s: Annotated[float, Field(ge=0.0)]
    end_s: Annotated[float, Field(gt=0.0)]

    @model_validator(mode="after")
    def _check(self) -> WindowSpec:
        if self.end_s <= self.start_s:
            raise ValueError(f"end_s must be > start_s ({self.start_s!r} s), got {self.end_s!r}")
        return self


class Scenario(_Strict):
    """One run of the crane, as read from a scenario file.

    Use :func:`load_scenario` to read a file; :meth:`from_mapping` validates an
    in-memory table (with the same error messages).
    """

    name: Annotated[str, Field(min_length=1, max_length=200)]
    description: str = ""
    duration_s: Annotated[float, Field(gt=0.0, le=86_400.0)]
    period_s: Annotated[float, Field(gt=0.0, le=1.0)] = PERIOD_S
    seed: Annotated[int, Field(ge=0, le=2**64 - 1)] = 0
    plant: PlantSpec = Field(default_factory=PlantSpec)
    sensor: SensorSpec = Field(default_factory=SensorSpec)
    actuators: list[ActuatorSpec] = Field(
        default_factory=lambda: [ActuatorSpec(node=i) for i in range(1, N_ACTUATORS + 1)]
    )
    faults: list[FaultSpec] = Field(default_factory=list)
    reference: ReferenceSpec
    coordinator: CoordinatorSpec = Field(default_factory=CoordinatorSpec)
    bus: BusSpec = Field(default_factory=BusSpec)
    outputs: OutputSpec = Field(default_factory=OutputSpec)
    windows: list[WindowSpec] = Field(default_factory=list)
    _notes: list[str] = PrivateAttr(default_factory=list)

    @property
    def notes(self) -> list[str]:
        """How :func:`load_scenario` adjusted the scenario to a shortened run (scoring
        windows clipped or dropped, faults dropped), one sentence each."""
        return list(self._notes)

    @model_validator(mode="after")
    def _check(self) -> Scenario:
        nodes = [a.node for a in self.actuators]
        if sorted(nodes) != list(range(1, N_ACTUATORS + 1)):
            raise ValueError(
                f"actuators must list nodes 1..{N_ACTUATORS} once each, got {nodes}"
            )
        ratio = self.duration_s / self.period_s
        if not ratio <= _MAX_CYCLES:  # a subnormal period_s: no whole number to round to
            raise ValueError(
                f"duration_s / period_s must be at most {_MAX_CYCLES:g} cycles, got "
                f"{ratio:g} (duration_s {self.duration_s!r} s, period_s {self.period_s!r} s)"
            )
        if abs(ratio - round(ratio)) > 1e-6 * max(1.0, ratio):
            raise ValueError(
                f"duration_s must be a whole number of period_s ({self.period_s!r} s), "
                f"got {self.duration_s!r}"
            )
        return self

    @property
    def n_cycles(self) -> int:
        """Number of control periods in the run."""
        return round(self.duration_s / self.period_s)

    def actuator(self, node: int) -> ActuatorSpec:
        """The specification of node ``node`` (1-based).

        Parameters
        ----------
        node : int
            The node, 1-based.

        Returns
        -------
        ActuatorSpec
            Its ``[[actuators]]`` entry.

        Raises
        ------
        KeyError
            The scenario has no such node.
        """
        for a in self.actuators:
            if a.node == node:
                return a
        raise KeyError(node)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = "<scenario>") -> Scenario:
        """Validate a parsed table, raising :class:`ScenarioError` naming ``source``.

        Parameters
        ----------
        data : Mapping[str, Any]
            The parsed scenario table.
        source : str, optional
            Where it came from, for the messages (default ``"<scenario>"``).

        Returns
        -------
        Scenario
            The scenario.

        Raises
        ------
        ScenarioError
            A value the schema refuses, or a rule across fields broken.
        """
        try:
            scenario = cls.model_validate(dict(data))
        except ValidationError as exc:
            raise ScenarioError(_describe(exc, source)) from None
        _check_semantics(scenario, source)
        return scenario


# ---------------------------------------------------------------------------------------
# Cross-field rules that need the whole scenario (and other packages)


def _check_semantics(s: Scenario, source: str) -> None:
    for i, f in enumerate(s.faults):
        key = f"faults[{i}]"
        if f.actuator > N_ACTUATORS:
            raise ScenarioError(
                f"{source}: {key}.actuator: must name an actuator of the scenario "
                f"(1..{N_ACTUATORS}), got {f.actuator}"
            )
        last = (s.n_cycles - 1) * s.period_s  # the last sample of the run
        if f.onset_s > last:
            raise ScenarioError(
                f"{source}: {key}.onset_s: must be <= the last sample of the run, "
                f"duration_s - period_s ({last!r} s): a fault must act for at least "
                f"one control period, got {f.onset_s!r}"
            )
    for i, w in enumerate(s.windows):
        if w.end_s > s.duration_s:
            raise ScenarioError(
                f"{source}: windows[{i}].end_s: must be <= duration_s ({s.duration_s!r} s), "
                f"got {w.end_s!r}"
            )
    for i, bf in enumerate(s.bus.faults):
        if bf.start_s >= s.duration_s:
            raise ScenarioError(
                f"{source}: bus.faults[{i}].start_s: must be < duration_s "
                f"({s.duration_s!r} s): a bus fault must act in the run, got {bf.start_s!r}"
            )
    names = [w.name for w in s.windows]
    if len(set(names)) != len(names):
        raise ScenarioError(f"{source}: windows: names must be unique, got {names}")
    from ftcnet.sim import wiring

    wiring.check(s, source)
    from ftcnet.errors import ParameterError

    try:
        profile = s.reference.to_profile(s.duration_s)
    except ParameterError as exc:
        raise ScenarioError(f"{source}: reference: {exc}") from None
    _, values = profile.knots
    lo, hi = float(min(values)), float(max(values))
    if lo < 200.0 or hi > 1500.0:
        raise ScenarioError(
            f"{source}: reference: must stay in the rope range [200, 1500] mm, "
            f"got values from {lo!r} to {hi!r}"
        )
    _check_schedule(s, source)
    from ftcnet.sim import attacks

    attacks.check(s, source)


def _check_schedule(s: Scenario, source: str) -> None:
    """The bus schedule must fit the control period at the bitrate (worst-case stuffing).

    The lockstep bus would otherwise still deliver every frame and only count overruns.
    """
    from ftcnet.fieldbus.schedule import Schedule

    sched = Schedule.default(
        n_nodes=len(s.actuators), period_s=s.period_s, cond_every=s.coordinator.cond_every,
        secoc=s.bus.secoc is not None,
    )
    load = sched.load(float(s.bus.bitrate))
    if load.peak_pct > 100.0:
        need_ms = load.peak_pct / 100.0 * s.period_s * 1e3
        raise ScenarioError(
            f"{source}: bus.bitrate: the schedule must fit in one period: it needs "
            f"{need_ms:.3g} ms per {s.period_s * 1e3:g} ms cycle (worst-case stuffing) at "
            f"{s.bus.bitrate / 1000:g} kbit/s, got bitrate {s.bus.bitrate} and period_s "
            f"{s.period_s!r}"
        )


def admissible_interval(a: ActuatorSpec) -> Any:
    """The admissible interval of eps for an actuator's design model.

    Parameters
    ----------
    a : ActuatorSpec
        The actuator's specification.

    Returns
    -------
    ftcnet.imc.EpsInterval
        ``NodeConfig.eps_interval`` of a node with the actuator's keys.
    """
    values = {k: getattr(a, k) for k in (
        "model_k_mm_s_v", "model_tau_s", "noise_ratio", "eps_max_s", "tau_range_s"
    )}
    return NodeConfig(**values, eps_s=a.eps_s).eps_interval


def _loc(loc: Sequence[int | str]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + part
    return out


def _describe(exc: ValidationError, source: str) -> str:
    """One line for the first error of a pydantic ValidationError."""
    err = exc.errors(include_url=False)[0]
    loc = [p for p in err["loc"] if not (isinstance(p, str) and p.startswith("function-"))]
    key = _loc(loc) or "<top level>"
    kind = err["type"]
    value = err.get("input")
    if kind == "extra_forbidden":
        rule = "unknown key" + _did_you_mean(loc)
    elif kind == "missing":
        rule = "required key is missing"
    elif kind == "value_error":
        rule = str(err["msg"]).removeprefix("Value error, ")
        return f"{source}: {key}: {rule}"
    else:
        ctx = err.get("ctx", {})
        bounds = {
            "greater_than": f"must be > {ctx.get('gt')}",
            "greater_than_equal": f"must be >= {ctx.get('ge')}",
            "less_than": f"must be < {ctx.get('lt')}",
            "less_than_equal": f"must be <= {ctx.get('le')}",
            "finite_number": "must be a finite number",
            "float_type": "must be a number (a TOML integer or float, not a string or a "
                          "boolean)",
            "int_type": "must be an integer (not a float, a string or a boolean)",
            "bool_type": "must be true or false",
            "string_type": "must be a string",
            "list_type": "must be an array",
            "tuple_type": "must be an array",
            "model_type": "must be a table",
            "dict_type": "must be a table",
        }
        rule = bounds.get(kind, str(err["msg"]).lower())
    return f"{source}: {key}: {rule}, got {value!r}"


def _did_you_mean(loc: Sequence[int | str]) -> str:
    """``" (did you mean 'coordinator.delta_mm'?)"`` for an unknown key at ``loc``."""
    import difflib
    import typing

    model: Any = Scenario
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        info = getattr(model, "model_fields", {}).get(part)
        if info is None:
            return ""
        ann = info.annotation
        for arg in (ann, *typing.get_args(ann)):  # list[ActuatorSpec], Spec | None
            if isinstance(arg, type) and issubclass(arg, BaseModel):
                model = arg
                break
        else:
            return ""
    last = loc[-1] if loc else None
    if not isinstance(last, str):
        return ""
    keys = list(getattr(model, "model_fields", {}))
    close = difflib.get_close_matches(last, keys, n=1, cutoff=0.5)
    if not close:
        return ""
    prefix = _loc(loc[:-1])
    names = [f"{prefix}.{c}" if prefix else c for c in close]
    return " (did you mean " + " or ".join(repr(n) for n in names) + "?)"


# ---------------------------------------------------------------------------------------
# Overrides

_INDEX = re.compile(r"\[(\d+)\]")


def parse_override(text: str) -> tuple[list[str | int], Any]:
    """Split ``key.path=value`` into the key path and the TOML-parsed value.

    Parameters
    ----------
    text : str
        The ``--set`` argument; a value that is no TOML is taken as a string.

    Returns
    -------
    tuple[list[str | int], Any]
        The key path (list indices as ints) and the value.

    Raises
    ------
    ScenarioError
        If there is no ``=`` or the key path is empty.
    """
    if "=" not in text:
        raise ScenarioError(f"--set {text!r}: must be key.path=value")
    key, raw = text.split("=", 1)
    key = _INDEX.sub(r".\1", key.strip())
    parts = [p for p in key.split(".")]
    if not key or any(p == "" for p in parts):
        raise ScenarioError(f"--set {text!r}: key path must be non-empty names separated by dots")
    check_override(text, len(parts))
    path: list[str | int] = [int(p) if p.isdigit() and len(p) < 10 else p for p in parts]
    raw = raw.strip()
    value_text = f"v = {raw}"
    check_toml_text(value_text, f"--set {key}")  # nesting: refused, not a string
    try:
        value = tomllib.loads(value_text)["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    except ValueError:  # an integer over Python's digit limit: a number, not a word
        raise ScenarioError(
            f"--set {key}: an integer of more than {sys.get_int_max_str_digits()} digits"
        ) from None
    return path, value


def apply_overrides(data: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Return a deep copy of ``data`` with each ``key.path=value`` override set.

    Parameters
    ----------
    data : dict[str, Any]
        The parsed scenario table (not changed).
    overrides : Sequence[str]
        ``key.path=value`` strings, applied in order (a missing table is created; a list
        index one past the end appends).

    Returns
    -------
    dict[str, Any]
        The new table.

    Raises
    ------
    ScenarioError
        A bad override, a path through a value that is no table, or a list index beyond
        the end.
    """
    out = copy.deepcopy(data)
    for text in overrides:
        path, value = parse_override(text)
        node: Any = out
        for depth, part in enumerate(path[:-1]):
            nxt = path[depth + 1]
            if isinstance(part, int):
                if not isinstance(node, list) or part >= len(node):
                    raise ScenarioError(
                        f"--set {text!r}: {_loc(path[: depth + 1])}: no such list item"
                    )
                node = node[part]
            else:
                if not isinstance(node, dict):
                    raise ScenarioError(f"--set {text!r}: {_loc(path[:depth])}: is not a table")
                if part not in node:
                    node[part] = [] if isinstance(nxt, int) else {}
                node = node[part]
        last = path[-1]
        if isinstance(last, int):
            if not isinstance(node, list) or last > len(node):
                raise ScenarioError(f"--set {text!r}: {_loc(path)}: no such list item")
            if last == len(node):
                node.append(value)
            else:
                node[last] = value
        else:
            if not isinstance(node, dict):
                raise ScenarioError(f"--set {text!r}: {_loc(path[:-1])}: is not a table")
            node[last] = value
    return out


# ---------------------------------------------------------------------------------------
# Files


def shipped(subfolder: str = "") -> dict[str, Path]:
    """The TOML files shipped in the package's ``scenarios/`` folder (or a subfolder).

    Parameters
    ----------
    subfolder : str
        A folder inside ``scenarios/`` (``"campaigns"``), or ``""`` for the scenarios.

    Returns
    -------
    dict[str, Path]
        The files by name (file stem), sorted.
    """
    root = resources.files("ftcnet") / "scenarios"
    if subfolder:
        root = root / subfolder
    out: dict[str, Path] = {}
    try:
        for entry in root.iterdir():
            if entry.name.endswith(".toml"):
                out[entry.name.removesuffix(".toml")] = Path(str(entry))
    except (FileNotFoundError, NotADirectoryError):
        pass
    return dict(sorted(out.items()))


def resolve_shipped(
    name_or_path: str | Path, subfolder: str = "", *, what: str = "scenario",
    error: type[InputError] = ScenarioError,
) -> Path:
    """A file: an existing path, or the name of a file of :func:`shipped` ``(subfolder)``.

    Parameters
    ----------
    name_or_path : str or Path
        A path, or a shipped name (with or without ``.toml``).
    subfolder : str
        See :func:`shipped`.
    what : str
        What the file is, for the message (``"scenario"``, ``"campaign"``).
    error : type of InputError
        The error raised when neither exists.

    Raises
    ------
    InputError
        (``error``) If neither exists; the message lists the shipped names.
    """
    p = Path(name_or_path)
    if p.is_file():
        return p
    files = shipped(subfolder)
    stem = p.name.removesuffix(".toml")
    if stem in files and not p.exists():
        return files[stem]
    raise error(
        f"{name_or_path}: no such {what} file or shipped {what} "
        f"(shipped: {', '.join(files) or 'none'})"
    )


def shipped_scenarios() -> dict[str, Path]:
    """The scenarios shipped inside the package, by name (file stem)."""
    return shipped()


def resolve_scenario_path(name_or_path: str | Path) -> Path:
    """A scenario file: an existing path, or the name of a shipped scenario.

    Parameters
    ----------
    name_or_path : str | Path
        A path, or the name of a shipped scenario (with or without ``.toml``).

    Returns
    -------
    Path
        The file.

    Raises
    ------
    ScenarioError
        If neither exists.
    """
    return resolve_shipped(name_or_path)


def load_scenario(
    name_or_path: str | Path, overrides: Sequence[str] = (), *, source: str | None = None
) -> Scenario:
    """Read, override and validate a scenario file.

    Parameters
    ----------
    name_or_path : str | Path
        A TOML file, or the name of a shipped scenario (``paper_normal``).
    overrides : Sequence[str]
        ``key.path=value`` strings applied before validation.
    source : str | None
        The name used in error messages (default: the path as given).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Unknown key, bad value, missing field, unreadable or malformed file; the
        message names the file, the key and the rule.
    """
    path = resolve_scenario_path(name_or_path)
    src = source or str(name_or_path)
    # size, nesting and key depth limited before tomllib parses (sim.input_limits)
    data = loads_toml(read_scenario_text(path, src), src)
    data = apply_overrides(data, overrides)
    _resolve_key_file(data, path)
    notes: list[str] = []
    if any(parse_override(o)[0] == ["duration_s"] for o in overrides):
        notes = _fit_to_duration(data)
    scenario = Scenario.from_mapping(data, src)
    scenario._notes = notes
    return scenario


def _resolve_key_file(data: dict[str, Any], path: Path) -> None:
    """Make a relative ``bus.secoc.key_file`` relative to the scenario file's folder."""
    bus = data.get("bus")
    sec = bus.get("secoc") if isinstance(bus, dict) else None
    kf = sec.get("key_file") if isinstance(sec, dict) else None
    if isinstance(kf, str) and kf and len(kf) <= 4096 and not Path(kf).is_absolute():
        near = Path(path).resolve().parent / kf
        try:
            found = near.exists()
        except (OSError, ValueError):  # too long, a NUL byte: validation reports it
            found = False
        if found and isinstance(sec, dict):  # else as written (attacks.key_path looks on)
            sec["key_file"] = str(near)


def _fit_to_duration(data: dict[str, Any]) -> list[str]:
    """Clip or drop the scoring windows, and drop the faults, past a shortened run's end.

    Called when ``--set duration_s=...`` shortens a run: a window that starts at or
    after the end is dropped, one that ends after it is clipped to it; a fault whose
    onset is at or after the end is dropped (it would never act). Works on the raw
    table in place (before validation; values of the wrong type are left for the
    schema to report); returns a note per change.
    """
    duration = data.get("duration_s")
    if isinstance(duration, bool) or not isinstance(duration, int | float):
        return []
    d = float(duration)
    notes: list[str] = []
    windows = data.get("windows")
    if isinstance(windows, list):
        kept = []
        for w in windows:
            if not isinstance(w, dict):
                kept.append(w)
                continue
            start, end, name = w.get("start_s"), w.get("end_s"), w.get("name", "?")
            if isinstance(start, int | float) and not isinstance(start, bool) and start >= d:
                notes.append(f"scoring window {name} ({start:g}-{end:g} s) dropped: the run "
                             f"ends at {d:g} s")
                continue
            if isinstance(end, int | float) and not isinstance(end, bool) and end > d:
                notes.append(f"scoring window {name} clipped to {start:g}-{d:g} s (was "
                             f"{start:g}-{end:g} s): the run ends at {d:g} s")
                w = {**w, "end_s": d}
            kept.append(w)
        data["windows"] = kept
    faults = data.get("faults")
    if isinstance(faults, list):
        kept_f = []
        for f in faults:
            onset = f.get("onset_s") if isinstance(f, dict) else None
            if isinstance(onset, int | float) and not isinstance(onset, bool) and onset >= d:
                label = f.get("label") or f.get("kind", "fault")
                notes.append(f"{label} at {onset:g} s dropped: the run ends at {d:g} s")
                continue
            kept_f.append(f)
        data["faults"] = kept_f
    return notes
