"""Actuator drivers as plugins: the ``ftcnet.drivers`` entry-point group.

A node of the rig drives its hardware through an
:class:`~ftcnet.actuator.ActuatorDriver` chosen by name (``ftcnet node --driver NAME``,
``ftcnet hil --driver N=NAME``) among the entry points of the group ``ftcnet.drivers``
(:func:`available_drivers`, :func:`load_driver_factory`, :func:`make_driver`). A package
for a real board declares, in its ``pyproject.toml``::

    [project.entry-points."ftcnet.drivers"]
    myboard = "my_package.driver:make_driver"

The entry point is a factory ``make_driver(context: DriverContext) -> ActuatorDriver``;
its optional hooks: docs/design.md §15.7. The built-in ``simulated``
(:class:`SimulatedWinch`) is one rope of the scenario's crane, spread and faults included.
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from ftcnet.errors import InputError

if TYPE_CHECKING:
    from ftcnet.actuator import ActuatorDriver, SimulatedDriver
    from ftcnet.plant import Crane
    from ftcnet.sim.scenario import Scenario

__all__ = [
    "BUILTIN_DRIVER",
    "ENTRY_POINT_GROUP",
    "DriverContext",
    "SimulatedWinch",
    "available_drivers",
    "load_driver_factory",
    "make_driver",
    "simulated_driver",
]

#: The entry-point group drivers are registered in.
ENTRY_POINT_GROUP = "ftcnet.drivers"
#: The name of the built-in simulated winch.
BUILTIN_DRIVER = "simulated"


class SimulatedWinch:
    """The simulated winch of one node: a :class:`~ftcnet.actuator.SimulatedDriver` on
    the node's rope of its own copy of the scenario's crane, advanced one period per SYNC.

    The crane's winches are independent (one state block each, the payload a constant
    torque on each), so a process that simulates one rope of its own crane (same seed,
    same faults) follows that rope as the lockstep engine's shared crane does.

    Parameters
    ----------
    driver : SimulatedDriver
        The sensor, encoder and current reads of winch ``driver.index``.
    crane : Crane
        The plant the driver reads.
    period_s : float
        The control period, s.
    """

    def __init__(self, driver: SimulatedDriver, crane: Crane, period_s: float) -> None:
        self.driver = driver
        self.crane = crane
        self.index = driver.index
        self.period_s = float(period_s)
        self._volts = [0.0] * crane.n
        # the crane's steps start at k T exactly, as the engine's (np.arange(n) * T):
        # a clock summed step by step drifts by ulps, and a fault at 4.0 s would then
        # start a step late (the crane compares its onset exactly)
        self._k = round(float(crane.t_s) / self.period_s)

    # the ActuatorDriver protocol
    def apply_voltage(self, volts: float) -> None:
        """Hold ``volts`` until the next SYNC (the crane saturates it).

        Parameters
        ----------
        volts : float
            The motor voltage, V, finite.

        Raises
        ------
        ParameterError
            ``volts`` is not a finite number.
        """
        self.driver.apply_voltage(volts)

    def read_length_mm(self) -> float:
        """The sensor's compensated rope length, mm."""
        return self.driver.read_length_mm()

    def set_safety(self, *, safe_torque_off: bool, brake: bool) -> None:
        """The winch's safe-torque-off contactor and holding brake (the
        :class:`~ftcnet.actuator.SafetyOutputs` protocol), honoured by this process's
        crane from its next step, as the lockstep engine's crane honours them.

        Parameters
        ----------
        safe_torque_off : bool
            Open the contactor between the driver and the motor.
        brake : bool
            Engage the holding brake.
        """
        self.driver.set_safety(safe_torque_off=safe_torque_off, brake=brake)

    def read_current_a(self) -> float | None:
        """The armature current, A, or None."""
        return self.driver.read_current_a()

    def read_encoder_rad(self) -> float | None:
        """The motor angle, rad, or None."""
        return self.driver.read_encoder_rad()

    # the rig's hooks
    def sync(self, t_s: float) -> None:
        """Advance the crane to ``t_s`` in whole periods under the held voltage.

        A lost SYNC leaves a gap: the rope moves through it under the voltage held, as
        the lockstep engine's crane does every period whatever the node received.

        Parameters
        ----------
        t_s : float
            The SYNC's time on the scenario's clock, s (rounded to whole periods).
        """
        T = self.period_s
        v = self._volts
        while (self._k + 1) * T < t_s + 0.5 * T:
            v[self.index] = self.driver.voltage_v
            self.crane.step(self._k * T, T, v)
            self._k += 1

    def true_length_mm(self) -> float:
        """The true rope length now, mm (what the lockstep engine's traces record)."""
        return float(self.crane.length_mm[self.index])

    def close(self) -> None:
        """0 V: the winch is left unpowered."""
        self.driver.apply_voltage(0.0)


@dataclass
class DriverContext:
    """What a driver factory is given.

    Attributes
    ----------
    scenario : Scenario
        The validated scenario of the rig.
    node_id : int
        The node (1-based).
    period_s : float
        The control period, s.
    options : dict of str to str
        ``--driver-option KEY=VALUE`` strings of the command line.
    simulated : callable
        ``simulated() -> SimulatedWinch``: the node's simulated winch (the built-in
        driver), for a plugin that emulates hardware on the scenario's plant.
    """

    scenario: Scenario
    node_id: int
    period_s: float
    simulated: Callable[[], SimulatedWinch]
    options: Mapping[str, str] = field(default_factory=dict)


def simulated_driver(context: DriverContext) -> SimulatedWinch:
    """The built-in driver's factory (entry point ``simulated``): the node's winch.

    Parameters
    ----------
    context : DriverContext
        What the node's driver is built for.

    Returns
    -------
    SimulatedWinch
        The node's simulated winch.
    """
    return context.simulated()


def _entry_points() -> dict[str, importlib.metadata.EntryPoint]:
    return {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}


def available_drivers() -> list[str]:
    """The names of every driver: the built-in one and the installed plugins."""
    return sorted({BUILTIN_DRIVER, *_entry_points()})


def load_driver_factory(name: str) -> Callable[[DriverContext], Any]:
    """The factory of driver ``name``; InputError if no plugin provides it.

    The built-in ``simulated`` is found without installation metadata too (a source
    tree on ``sys.path``); a plugin of that name replaces it.

    Parameters
    ----------
    name : str
        The driver's name (an entry point of the ``ftcnet.drivers`` group).

    Returns
    -------
    Callable[[DriverContext], Any]
        The factory.

    Raises
    ------
    InputError
        No plugin of that name, one that cannot be loaded, or one that is not callable.
    """
    eps = _entry_points()
    ep = eps.get(name)
    if ep is None:
        if name == BUILTIN_DRIVER:
            return simulated_driver
        raise InputError(
            f"--driver {name!r}: no plugin of the entry-point group {ENTRY_POINT_GROUP!r} "
            f"provides it (available: {', '.join(available_drivers())})"
        )
    try:
        factory = ep.load()
    except Exception as exc:  # a broken plugin: name it, whatever it raised
        raise InputError(
            f"--driver {name!r}: cannot load plugin {ep.value!r}: {type(exc).__name__}: {exc}"
        ) from None
    if not callable(factory):
        raise InputError(f"--driver {name!r}: plugin {ep.value!r} is not callable")
    return factory


def make_driver(name: str, context: DriverContext) -> ActuatorDriver:
    """Build driver ``name`` for ``context``; InputError if it is not a driver.

    Parameters
    ----------
    name : str
        The driver's name (an entry point of the ``ftcnet.drivers`` group).
    context : DriverContext
        What the driver is built for.

    Returns
    -------
    ActuatorDriver
        The driver.

    Raises
    ------
    InputError
        As :func:`load_driver_factory`, or the factory returned no
        :class:`~ftcnet.actuator.ActuatorDriver`.
    """
    from ftcnet.actuator import ActuatorDriver

    drv = load_driver_factory(name)(context)
    if not isinstance(drv, ActuatorDriver):
        raise InputError(
            f"--driver {name!r}: the plugin returned {type(drv).__name__}, which does not "
            "implement ActuatorDriver (apply_voltage, read_length_mm, read_current_a, "
            "read_encoder_rad)"
        )
    return drv
