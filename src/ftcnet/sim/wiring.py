"""The wiring of a scenario into the parts: each part's configuration, derived once.

Every value of a :class:`~ftcnet.sim.scenario.Scenario` reaches the part that uses it
through one function of this module, which builds that part's configuration; the
configuration class (:class:`~ftcnet.actuator.NodeConfig`,
:class:`~ftcnet.coordinator.CoordinatorConfig`, :class:`~ftcnet.plant.CraneParams`)
holds the rules. The engine builds a whole run with these functions; a process that
runs one part (a HIL node, the coordinator alone) builds that part with the same ones:
:func:`node_config`, :func:`coordinator_config`, :func:`run_seeds`, :func:`build_crane`,
:func:`driver_for`, :func:`bus_options`. :func:`check` is the scenario's validation of
every derived configuration, with errors that name the file and the key
(docs/design.md, "Configuration").
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ftcnet.errors import InputError, ScenarioError

if TYPE_CHECKING:
    from ftcnet.actuator import NodeConfig, SimulatedDriver
    from ftcnet.coordinator import CoordinatorConfig
    from ftcnet.plant import Crane, CraneParams
    from ftcnet.plant.faults import Fault
    from ftcnet.sim.scenario import FaultSpec, Scenario

__all__ = [
    "RunSeeds",
    "build_crane",
    "bus_options",
    "check",
    "coordinator_config",
    "crane_params",
    "driver_for",
    "node_config",
    "plant_fault",
    "run_seeds",
]

#: The ``[[actuators]]`` keys that are NodeConfig fields of the same name.
_ACTUATOR_KEYS = (
    "model_k_mm_s_v", "model_tau_s", "eps_s", "noise_ratio", "eps_max_s", "tau_range_s",
    "sync_law", "kf", "derivative", "ref_filter_s",
)
#: The ``[coordinator]`` keys that are NodeConfig fields of the same name.
_NODE_COORDINATOR_KEYS = (
    "delta_mm", "w1", "w2", "rho_s", "max_iterations", "cond_every", "eps_rate_per_s",
    "eps_dead_band", "eps_move_weight", "eps_floor",
)
#: The ``[coordinator]`` keys that are CoordinatorConfig fields of the same name (set
#: only when the scenario gives them: None leaves the config's default).
_COORDINATOR_KEYS = (
    "delta_mm", "max_iterations", "repeat", "confirm_cycles", "resync_s",
    "isolation_wait_s", "evaluation_period_s", "local_grace_s", "model_tolerance",
    "watchdog_cycles", "length_filter_s", "governor_slew_s", "governor_on_spread",
    "follow_band", "follow_gain", "follow_max",
)


def _node_index(scenario: Scenario, node: int) -> int:
    for i, a in enumerate(scenario.actuators):
        if a.node == node:
            return i
    raise ScenarioError(f"node {node!r}: the scenario has no such actuator")


def _node_values(scenario: Scenario, node: int) -> dict[str, Any]:
    spec = scenario.actuators[_node_index(scenario, node)]
    cc = scenario.coordinator
    values: dict[str, Any] = {k: getattr(spec, k) for k in _ACTUATOR_KEYS}
    values.update({k: getattr(cc, k) for k in _NODE_COORDINATOR_KEYS})
    values.update(
        period_s=scenario.period_s,
        u_max_v=scenario.plant.supply_v,
        strategy=cc.strategy.value,
        retune_from="state" if cc.repeat == "receding" else "rest",
        n_nodes=len(scenario.actuators),
    )
    return values


def node_config(scenario: Scenario, node: int) -> NodeConfig:
    """The configuration of node ``node`` (1-based) of a scenario.

    Parameters
    ----------
    scenario : Scenario
        The validated scenario.
    node : int
        The node number (its ``[[actuators]]`` entry's ``node``).

    Returns
    -------
    NodeConfig
        The actuator's own keys, the ``[coordinator]`` keys the nodes use (delta, the
        strategy, eq. 26-27's ``w1``, ``w2``, ``rho_s``, the iteration bound,
        ``cond_every``; ``repeat = "receding"`` as ``retune_from = "state"``), the
        control period, the supply as the output limit and the number of nodes.

    Raises
    ------
    ParameterError, ConfigurationError
        A value the configuration's rules refuse (:func:`check` names its key).
    """
    from ftcnet.actuator.config import NodeConfig

    return NodeConfig(**_node_values(scenario, node))


def _coordinator_values(scenario: Scenario) -> dict[str, Any]:
    cc = scenario.coordinator
    values: dict[str, Any] = {"period_s": scenario.period_s, "strategy": cc.strategy.value}
    for k in _COORDINATOR_KEYS:
        v = getattr(cc, k)
        if v is not None:
            values[k] = v
    # the nominal models the condition data are compared with: the nodes' design models
    specs = sorted(scenario.actuators, key=lambda a: a.node)
    values["nominal_k_mm_s_v"] = specs[0].model_k_mm_s_v
    values["nominal_tau_s"] = specs[0].model_tau_s
    values["node_models"] = tuple((a.model_k_mm_s_v, a.model_tau_s) for a in specs)
    return values


def coordinator_config(scenario: Scenario) -> CoordinatorConfig:
    """The configuration of the coordinator of a scenario.

    Parameters
    ----------
    scenario : Scenario
        The validated scenario.

    Returns
    -------
    CoordinatorConfig
        The ``[coordinator]`` keys it uses (those omitted keep the config's defaults),
        the control period, and each node's design model as its nominal model.
    """
    from ftcnet.coordinator.config import CoordinatorConfig

    return CoordinatorConfig(**_coordinator_values(scenario))


def crane_params(scenario: Scenario) -> CraneParams:
    """The crane's parameters of a scenario (``[plant]``, the number of actuators).

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    CraneParams
        The parameters.
    """
    from ftcnet.plant import CraneParams, WinchParams

    return CraneParams(
        winch=WinchParams(
            external_resistance_ohm=scenario.plant.external_resistor_ohm,
            supply_v=scenario.plant.supply_v,
        ),
        n=len(scenario.actuators),
        spread=scenario.plant.spread_pct / 100.0,
    )


@dataclass(frozen=True, slots=True)
class RunSeeds:
    """The seeds of every random stream of a run, derived from the scenario's seed.

    Attributes
    ----------
    plant : int
        The crane's manufacturing spread.
    bus : int
        The bus's fault injection.
    sensors : tuple of int
        Each node's rope sensor noise (node order).
    drivers : tuple of int
        Each node's driver (current sensor noise, node order).
    """

    plant: int
    bus: int
    sensors: tuple[int, ...]
    drivers: tuple[int, ...]


def run_seeds(scenario: Scenario) -> RunSeeds:
    """Spawn the run's seeds from ``scenario.seed`` (:class:`numpy.random.SeedSequence`).

    The same scenario seed gives the same seeds, in every process that asks.

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    RunSeeds
        The seeds.
    """
    import numpy as np

    n = len(scenario.actuators)
    seqs = np.random.SeedSequence(scenario.seed).spawn(3 + 2 * n)
    plant, bus, _spare = (int(s.generate_state(1)[0]) for s in seqs[:3])
    nodes = [int(s.generate_state(1)[0]) for s in seqs[3:]]
    return RunSeeds(plant, bus, tuple(nodes[:n]), tuple(nodes[n:]))


def plant_fault(f: FaultSpec) -> Fault:
    """The :mod:`ftcnet.plant.faults` object of one ``[[faults]]`` entry.

    Parameters
    ----------
    f : FaultSpec
        The entry.

    Returns
    -------
    Fault
        The fault.
    """
    from ftcnet.plant import faults as pf

    a, on, end = f.actuator, f.onset_s, f.end_s
    if f.kind == "resistance":
        assert f.resistance_ohm is not None  # the schema requires it
        return pf.ResistanceChange(a, on, end, resistance_ohm=f.resistance_ohm)
    if f.kind == "loss_of_effectiveness":
        assert f.gamma is not None
        return pf.LossOfEffectiveness(a, on, end, gamma=f.gamma)
    if f.kind == "lock_in_place":
        return pf.LockInPlace(a, on, end)
    if f.kind == "float":
        return pf.Float(a, on, end)
    if f.kind == "hard_over":
        return pf.HardOver(a, on, end, direction=f.direction or 1)
    return pf.FrictionIncrease(
        a, on, end,
        viscous_factor=1.0 if f.viscous_factor is None else f.viscous_factor,
        coulomb_nm=0.0 if f.coulomb_nm is None else f.coulomb_nm,
    )


def build_crane(scenario: Scenario, seeds: RunSeeds) -> Crane:
    """The crane of a scenario at its initial lengths, with the scenario's faults.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    seeds : RunSeeds
        The run's seeds (:func:`run_seeds`).

    Returns
    -------
    Crane
        The crane.
    """
    import numpy as np

    from ftcnet.plant import Crane

    crane = Crane(crane_params(scenario), seed=seeds.plant)
    crane.reset(length_mm=np.asarray(scenario.plant.initial_length_mm, dtype=float))
    for f in scenario.faults:
        crane.add_fault(plant_fault(f))
    return crane


def driver_for(scenario: Scenario, node: int, crane: Crane, seeds: RunSeeds) -> SimulatedDriver:
    """The simulated driver of node ``node`` on ``crane`` (``[sensor]``, its seeds).

    Parameters
    ----------
    scenario : Scenario
        The validated scenario.
    node : int
        The node number; the driver acts on winch ``node - 1`` in node order.
    crane : Crane
        The plant (:func:`build_crane`).
    seeds : RunSeeds
        The run's seeds (:func:`run_seeds`).

    Returns
    -------
    SimulatedDriver
    """
    from ftcnet.actuator import SimulatedDriver
    from ftcnet.plant.sensor import Compensation, IRSensor

    idx = sorted(a.node for a in scenario.actuators).index(node)
    sc = scenario.sensor
    sensor = IRSensor(noise_v=sc.noise_v, seed=seeds.sensors[idx])
    comp = Compensation.calibrate(sensor) if sc.compensate else None
    return SimulatedDriver(
        crane,
        index=idx,
        sensor=sensor,
        compensation=comp,
        measure_current=sc.measure_current,
        encoder=sc.encoder,
        seed=seeds.drivers[idx],
    )


def bus_options(scenario: Scenario, seeds: RunSeeds) -> dict[str, Any]:
    """The keywords of a bus of the scenario (``[bus]``, the period, the bus seed).

    ``bitrate``, ``seed``, ``drop_prob``, ``corrupt_prob``, ``delay_prob``,
    ``period_s`` and, with ``[[bus.faults]]`` rules, ``faults``: what
    :class:`ftcnet.fieldbus.LockstepBus` takes.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    seeds : RunSeeds
        The run's seeds (:func:`run_seeds`).

    Returns
    -------
    dict[str, Any]
        The keywords.
    """
    b = scenario.bus
    extra: dict[str, Any] = {}
    if b.faults:  # (only then: a bus factory without the keyword still works)
        extra["faults"] = [f.to_fault() for f in b.faults]
    return {
        **extra,
        "bitrate": b.bitrate,
        "seed": seeds.bus,
        "drop_prob": b.drop_prob,
        "corrupt_prob": b.corrupt_prob,
        "delay_prob": b.delay_prob,
        "period_s": scenario.period_s,
    }


# ---------------------------------------------------------------------------------------
# The scenario's check of every derived configuration

#: A rule's message starts with the name it is about: ``delta_mm must be > 0 mm, ...``.
_LEADING_NAME = re.compile(r"^(?P<name>[a-z][a-z0-9_]*)(?:\[\d+\])?(?P<sep>[: =])\s*")
_WHERE = re.compile(r"\s*\((?:NodeConfig|CoordinatorConfig)\)$")

#: NodeConfig / CoordinatorConfig fields that come from a scenario key of another name.
_NODE_KEY_OF = {
    "period_s": "period_s",
    "u_max_v": "plant.supply_v",
    "strategy": "coordinator.strategy",
    "retune_from": "coordinator.repeat",
    "n_nodes": "actuators",
    **{k: f"coordinator.{k}" for k in _NODE_COORDINATOR_KEYS},
}
_COORDINATOR_KEY_OF = {
    "period_s": "period_s",
    "nominal_k_mm_s_v": "actuators[0].model_k_mm_s_v",
    "nominal_tau_s": "actuators[0].model_tau_s",
    "node_models": "actuators",
}


#: Configuration fields the scenario does not set whose rules involve a key it does.
_DERIVED_KEY_OF = {"rls_window_s": "period_s"}


def _scenario_error(exc: InputError, source: str, key_of: dict[str, str], default: str) -> str:
    text = _WHERE.sub("", " ".join(str(exc).split()))
    m = _LEADING_NAME.match(text)
    if m is None:
        return f"{source}: {default}: {text}"
    name = m.group("name")
    if name in key_of:
        rule = text if m.group("sep") == "=" else text[m.end():]  # "repeat='x' needs"
        return f"{source}: {key_of[name]}: {rule}"
    # a derived value's rule (not a scenario key): name the key it follows from
    return f"{source}: {_DERIVED_KEY_OF.get(name, default)}: {text}"


def check(scenario: Scenario, source: str) -> None:
    """Build every part's configuration of ``scenario``; name the key of a refused value.

    Parameters
    ----------
    scenario : Scenario
        A scenario whose types and keys are valid.
    source : str
        The file name used in the message.

    Raises
    ------
    ScenarioError
        ``"<source>: <key>: <rule>, got <value>"`` for the first value a configuration
        refuses (e.g. ``x.toml: coordinator.delta_mm: must be > 0 mm, got -1.0``).
    """
    for i, a in enumerate(scenario.actuators):
        prefix = f"actuators[{i}]"
        key_of = {k: f"{prefix}.{k}" for k in _ACTUATOR_KEYS} | _NODE_KEY_OF
        try:
            node_config(scenario, a.node)
        except InputError as exc:
            raise ScenarioError(_scenario_error(exc, source, key_of, prefix)) from None
    key_of = {k: f"coordinator.{k}" for k in _COORDINATOR_KEYS} | _COORDINATOR_KEY_OF
    try:
        coordinator_config(scenario)
    except InputError as exc:
        raise ScenarioError(_scenario_error(exc, source, key_of, "coordinator")) from None


#: The crane's fault group of each scenario fault kind (``Fault.group`` of the
#: ftcnet.plant.faults class that plant_fault builds; tests/sim/test_scenario_ranges.py
#: checks the two agree). Kept here so that ``ftcnet validate`` need not import the
#: plant (it imports python-control).
FAULT_GROUPS: dict[str, str] = {
    "loss_of_effectiveness": "voltage", "hard_over": "voltage",
    "lock_in_place": "mechanism", "float": "mechanism",
    "resistance": "resistance", "friction": "friction",
}


def check_fault_overlaps(scenario: Scenario, source: str) -> None:
    """Refuse faults of one group that act at once on one actuator (the crane would).

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    source : str
        Where it came from, for the messages.

    Raises
    ------
    ScenarioError
        Naming the later of the two faults.
    """
    seen: list[tuple[int, Any]] = []
    for i, f in enumerate(scenario.faults):
        end = math.inf if f.end_s is None else f.end_s
        for j, g in seen:
            g_end = math.inf if g.end_s is None else g.end_s
            if (g.actuator == f.actuator and FAULT_GROUPS[g.kind] == FAULT_GROUPS[f.kind]
                    and f.onset_s < g_end and g.onset_s < end):
                raise ScenarioError(
                    f"{source}: faults[{i}]: must not act at once with faults[{j}] (two "
                    f"{FAULT_GROUPS[f.kind]} faults on actuator {f.actuator}), got onset_s "
                    f"{f.onset_s!r} s within [{g.onset_s!r}, {g_end!r}) s"
                )
        seen.append((i, f))
