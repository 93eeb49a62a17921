"""The rig's parts, built from the scenario exactly as the lockstep engine builds them.

One place builds what a rig process runs: a node (its configuration, its driver) or the
coordinator (its configuration, its reference), through the functions of
:mod:`ftcnet.sim.wiring` the lockstep engine builds a run with (the run's seeds, the
crane, the node's simulated driver, each part's configuration). A node in its own
process then has the same configuration, the same sensor noise stream and the same
manufacturing spread as the node of the same number in lockstep: the rig differs from
lockstep only in timing.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ftcnet.errors import InputError
from ftcnet.hil.drivers import DriverContext, SimulatedWinch, make_driver

if TYPE_CHECKING:
    from ftcnet.actuator import SmartActuator
    from ftcnet.coordinator import Coordinator
    from ftcnet.fieldbus import Codec
    from ftcnet.sim.scenario import Scenario

__all__ = ["CoordinatorParts", "NodeParts", "build_coordinator", "build_node", "node_ids"]


def node_ids(scenario: Scenario) -> list[int]:
    """The scenario's node numbers, in order.

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    list[int]
        The node numbers, 1-based, ascending.
    """
    return sorted(a.node for a in scenario.actuators)


def check_node_id(scenario: Scenario, node_id: int) -> int:
    """``node_id`` if the scenario has that node; InputError naming it otherwise.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    node_id : int
        The node number asked for (``--id``).

    Returns
    -------
    int
        ``node_id``.

    Raises
    ------
    InputError
        The scenario has no such node.
    """
    ids = node_ids(scenario)
    if node_id not in ids:
        raise InputError(
            f"--id {node_id}: scenario {scenario.name!r} has no node {node_id} "
            f"(its nodes: {', '.join(map(str, ids))})"
        )
    return node_id


@dataclass
class NodeParts:
    """What a node process runs.

    Attributes
    ----------
    node : SmartActuator
        The smart actuator, driving ``driver``.
    driver : Any
        Its :class:`~ftcnet.actuator.ActuatorDriver` (with the rig's optional hooks).
    codec : Codec
        The message codec.
    """

    node: SmartActuator
    driver: Any
    codec: Codec


@dataclass
class CoordinatorParts:
    """What the coordinator process runs.

    Attributes
    ----------
    coordinator : Coordinator
        The control coordinator with its reference generator.
    codec : Codec
        The message codec.
    """

    coordinator: Coordinator
    codec: Codec


def build_node(
    scenario: Scenario, node_id: int, driver: str = "simulated",
    options: Mapping[str, str] | None = None,
) -> NodeParts:
    """The node ``node_id`` of ``scenario`` on driver ``driver`` (a plugin name).

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    node_id : int
        The node number, one of the scenario's.
    driver : str, optional
        The driver plugin's name (default ``"simulated"``).
    options : Mapping[str, str] | None, optional
        The driver's options (``--driver-option``); None (the default): none.

    Returns
    -------
    NodeParts
        The node, its driver and its codec.

    Raises
    ------
    InputError
        No such node, or a driver that cannot be made.
    """
    from ftcnet.actuator import SmartActuator
    from ftcnet.fieldbus import Codec
    from ftcnet.sim import wiring

    check_node_id(scenario, node_id)
    codec = Codec()

    def simulated() -> SimulatedWinch:
        # the node's own copy of the crane (its rope is independent of the others)
        seeds = wiring.run_seeds(scenario)
        crane = wiring.build_crane(scenario, seeds)
        return SimulatedWinch(wiring.driver_for(scenario, node_id, crane, seeds), crane,
                              scenario.period_s)

    ctx = DriverContext(scenario=scenario, node_id=node_id, period_s=scenario.period_s,
                        simulated=simulated, options=dict(options or {}))
    drv = make_driver(driver, ctx)
    node = SmartActuator(node_id=node_id, driver=drv,
                         config=wiring.node_config(scenario, node_id), codec=codec)
    return NodeParts(node=node, driver=drv, codec=codec)


def build_coordinator(scenario: Scenario) -> CoordinatorParts:
    """The coordinator of ``scenario`` with its reference.

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    CoordinatorParts
        The coordinator and its codec.
    """
    from ftcnet.coordinator import Coordinator
    from ftcnet.fieldbus import Codec
    from ftcnet.sim import wiring

    codec = Codec()
    coordinator = Coordinator(
        wiring.coordinator_config(scenario), scenario.reference.to_profile(scenario.duration_s),
        codec=codec, n_nodes=len(scenario.actuators),
    )
    return CoordinatorParts(coordinator=coordinator, codec=codec)
