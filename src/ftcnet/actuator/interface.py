"""The protocol a smart actuator drives its hardware through.

Apart from :mod:`ftcnet.actuator.driver` (which re-exports it, as does
:mod:`ftcnet.actuator`) so that a compiled build can compile the simulated driver and
leave this class interpreted: mypyc compiles no ``runtime_checkable`` Protocol.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

__all__ = ["ActuatorDriver", "SafetyOutputs"]


@runtime_checkable
class ActuatorDriver(Protocol):
    """What a :class:`~ftcnet.actuator.SmartActuator` needs from its hardware."""

    def apply_voltage(self, volts: float) -> None:
        """Command the motor voltage, V (held until the next call).

        Parameters
        ----------
        volts : float
            The motor voltage, V.
        """
        ...

    def read_length_mm(self) -> float:
        """The rope length from the compensated sensor, mm (may be non-finite on a fault)."""
        ...

    def read_current_a(self) -> float | None:
        """The armature current, A; None where it is not measured."""
        ...

    def read_encoder_rad(self) -> float | None:
        """The motor shaft angle from the encoder, rad; None without an encoder."""
        ...


@runtime_checkable
class SafetyOutputs(Protocol):
    """The safety outputs of a driver that has them (optional: a node uses them where
    its driver implements this protocol).

    ``safe_torque_off`` opens a contactor between the driver and the motor (IEC
    61800-5-2's STO: no torque, whatever the driver's output stage does); ``brake``
    engages the winch's holding brake.
    """

    def set_safety(self, *, safe_torque_off: bool, brake: bool) -> None:
        """Set the safety outputs (held until the next call).

        Parameters
        ----------
        safe_torque_off : bool
            True removes the motor's torque (safe torque off).
        brake : bool
            True engages the holding brake.
        """
        ...
