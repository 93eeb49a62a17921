"""Hardware faults of a winch: the fault model (16)-(18) as physical events.

The loss of effectiveness and the total failures (``alpha = 1``): :class:`LossOfEffectiveness`
(the applied voltage is ``gamma`` times the saturated command), :class:`LockInPlace` (a
brake holds the drum; the stalled motor still draws current), :class:`Float` (the driver
or a clutch opens: no current, no torque, the payload runs the rope down against the
drum's viscous friction) and :class:`HardOver` (the driver at ``+supply``, ``-supply``
or a given stuck voltage whatever the command). The physical faults the paper injects:
:class:`ResistanceChange` (the circuit resistance becomes ``resistance_ohm``: fault
types 1 and 2 are :data:`FAULT_TYPE_1_OHM` and :data:`FAULT_TYPE_2_OHM`) and
:class:`FrictionIncrease` (viscous friction times ``viscous_factor`` plus a Coulomb
``coulomb_nm``: a dry bearing, a dragging brake). Every fault names its actuator
(1-based), onset and optional end (active on ``onset_s <= t < end_s``); faults of one
``group`` may not overlap on one actuator. docs/design.md §6.3, §7.1 and §7.9.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from ftcnet.checks import (
    require_finite,
    require_in_range,
    require_nonnegative,
    require_positive,
)
from ftcnet.errors import FaultError, ParameterError

__all__ = [
    "FAULT_TYPE_1_OHM",
    "FAULT_TYPE_2_OHM",
    "Fault",
    "Float",
    "FrictionIncrease",
    "HardOver",
    "LockInPlace",
    "LossOfEffectiveness",
    "ResistanceChange",
]

#: Circuit resistance of the paper's fault type 1 (external resistor bypassed), ohm.
FAULT_TYPE_1_OHM = 8.0
#: Circuit resistance of the paper's fault type 2 (a second resistor added), ohm.
FAULT_TYPE_2_OHM = 23.0


@dataclass(frozen=True, slots=True)
class Fault:
    """Common fields of every fault.

    Parameters
    ----------
    actuator : int
        Which actuator, 1-based (1..n of the crane).
    onset_s : float
        Onset time, s (>= 0).
    end_s : float | None
        End time, s (> onset), or ``None`` for a permanent fault.
    """

    group: ClassVar[str] = ""

    actuator: int
    onset_s: float
    end_s: float | None = None

    def __post_init__(self) -> None:
        name = type(self).__name__
        if name == "Fault":
            raise FaultError("Fault is abstract; use one of ftcnet.plant.faults' fault types")
        a = self.actuator
        if isinstance(a, bool) or not isinstance(a, int) or a < 1:
            raise FaultError(f"{name}.actuator must be an integer >= 1 (1-based), got {a!r}")
        onset = self._field("onset_s", require_nonnegative, "s")
        if self.end_s is not None:
            end = self._field("end_s", require_finite, "s")
            if end <= onset:
                raise FaultError(
                    f"{name}.end_s must be > onset_s={onset!r} s, got {end!r} s"
                )

    def _field(self, field_name: str, check: object, unit: str, *args: float, **kw: bool) -> float:
        """Validate one field with a ``ftcnet.checks`` function, store it as a float."""
        name = type(self).__name__
        try:
            v = check(f"{name}.{field_name}", getattr(self, field_name), *args, unit, **kw)  # type: ignore[operator]
        except ParameterError as exc:
            raise FaultError(str(exc)) from exc
        object.__setattr__(self, field_name, v)
        return float(v)

    @property
    def index(self) -> int:
        """The actuator's 0-based index."""
        return self.actuator - 1

    def active(self, t_s: float) -> bool:
        """Whether the fault is active at ``t_s`` (``onset_s <= t_s < end_s``).

        Parameters
        ----------
        t_s : float
            The time, s.

        Returns
        -------
        bool
            Whether it is active.
        """
        return self.onset_s <= t_s and (self.end_s is None or t_s < self.end_s)

    @property
    def end_or_inf_s(self) -> float:
        """End time, ``inf`` for a permanent fault."""
        return math.inf if self.end_s is None else self.end_s


@dataclass(frozen=True, slots=True)
class LossOfEffectiveness(Fault):
    """Applied voltage ``gamma`` times the saturated command, ``gamma in (0, 1)``."""

    group: ClassVar[str] = "voltage"
    gamma: float = 0.5

    def __post_init__(self) -> None:
        Fault.__post_init__(self)
        self._field("gamma", require_in_range, "", 0.0, 1.0, low_open=True, high_open=True)


@dataclass(frozen=True, slots=True)
class HardOver(Fault):
    """The driver output sticks at a voltage whatever the command.

    Parameters
    ----------
    direction : int
        +1: ``+supply`` (pays rope out at full speed); -1: ``-supply`` (hauls in).
    voltage_v : float | None
        The stuck voltage, V, instead of ``direction * supply`` (eq. 18's
        ``u_stuck``); its magnitude must not exceed the supply (checked when the fault is
        added to a crane) and its sign must agree with ``direction``.
    """

    group: ClassVar[str] = "voltage"
    direction: int = 1
    voltage_v: float | None = None

    def __post_init__(self) -> None:
        Fault.__post_init__(self)
        d = self.direction
        if isinstance(d, bool) or d not in (1, -1):
            raise FaultError(f"HardOver.direction must be +1 or -1, got {d!r}")
        if self.voltage_v is not None:
            v = self._field("voltage_v", require_finite, "V")
            if v * d < 0.0:
                raise FaultError(
                    f"HardOver.voltage_v={v!r} V disagrees with direction={d!r}; "
                    "give direction=-1 for a negative stuck voltage"
                )

    def stuck_voltage_v(self, supply_v: float) -> float:
        """The applied voltage while active, V.

        Parameters
        ----------
        supply_v : float
            The supply voltage, V (used when the fault gives no ``voltage_v``).

        Returns
        -------
        float
            ``voltage_v``, else ``direction * supply_v``.
        """
        return self.direction * supply_v if self.voltage_v is None else self.voltage_v


@dataclass(frozen=True, slots=True)
class LockInPlace(Fault):
    """A brake holds the drum: the rope stays at its length at the onset."""

    group: ClassVar[str] = "mechanism"

    def __post_init__(self) -> None:
        Fault.__post_init__(self)


@dataclass(frozen=True, slots=True)
class Float(Fault):
    """The driver opens: no current, no torque; the payload runs the rope down."""

    group: ClassVar[str] = "mechanism"

    def __post_init__(self) -> None:
        Fault.__post_init__(self)


@dataclass(frozen=True, slots=True)
class ResistanceChange(Fault):
    """The circuit resistance (motor plus series resistor) becomes ``resistance_ohm``.

    Parameters
    ----------
    resistance_ohm : float
        The faulty circuit resistance, ohm (> 0): 8.0 for the paper's fault type 1,
        23.0 for type 2; any positive value is allowed.
    """

    group: ClassVar[str] = "resistance"
    resistance_ohm: float = FAULT_TYPE_1_OHM

    def __post_init__(self) -> None:
        Fault.__post_init__(self)
        self._field("resistance_ohm", require_positive, "ohm")


@dataclass(frozen=True, slots=True)
class FrictionIncrease(Fault):
    """More friction: viscous friction times ``viscous_factor``, plus ``coulomb_nm``.

    Parameters
    ----------
    viscous_factor : float
        Multiplies the total viscous friction at the motor shaft (>= 1).
    coulomb_nm : float
        Coulomb friction added at the motor shaft, N m (>= 0). Dry friction makes the
        plant nonlinear: the crane then integrates in substeps.
    """

    group: ClassVar[str] = "friction"
    viscous_factor: float = 1.0
    coulomb_nm: float = 0.0

    def __post_init__(self) -> None:
        Fault.__post_init__(self)
        f = self._field("viscous_factor", require_finite, "")
        if f < 1.0:
            raise FaultError(f"FrictionIncrease.viscous_factor must be >= 1, got {f!r}")
        self._field("coulomb_nm", require_nonnegative, "N m")
