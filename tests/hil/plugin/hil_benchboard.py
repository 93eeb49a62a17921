"""A test driver plugin: a bench motor board behind a register interface.

The board of a real rig drives the motor through a PWM H-bridge (the command is a
duty cycle in [-1, 1] of the supply) and counts the encoder in a quadrature counter
register; the rope sensor comes through the board too. On this bench the motor and
rope behind the board are the scenario's winch model (``DriverContext.simulated()``).
ftcnet finds it by name, ``benchboard``, through the entry-point group
``ftcnet.drivers`` (the test writes the distribution's ``entry_points.txt``); nothing
in ftcnet imports this module.
"""

from __future__ import annotations

from typing import Any


class BenchBoard:
    """The board: PWM duty cycle out, encoder counter and rope sensor in."""

    def __init__(self, winch: Any, supply_v: float, counts_per_rev: int = 2048) -> None:
        import math

        self.winch = winch
        self.supply_v = float(supply_v)
        self.rad_per_count = 2.0 * math.pi / (4 * counts_per_rev)  # quadrature
        self.duty = 0.0
        self.counter = 0
        self.writes = 0

    # the board's registers
    def write_duty(self, duty: float) -> None:
        self.duty = max(-1.0, min(1.0, duty))
        self.writes += 1
        self.winch.apply_voltage(self.duty * self.supply_v)  # the H-bridge

    def read_counter(self) -> int | None:
        rad = self.winch.read_encoder_rad()
        if rad is None:
            return None
        self.counter = round(rad / self.rad_per_count)
        return self.counter

    # the ActuatorDriver protocol on top of them
    def apply_voltage(self, volts: float) -> None:
        self.write_duty(volts / self.supply_v)

    def read_length_mm(self) -> float:
        return self.winch.read_length_mm()

    def read_current_a(self) -> float | None:
        return self.winch.read_current_a()

    def read_encoder_rad(self) -> float | None:
        n = self.read_counter()
        return None if n is None else n * self.rad_per_count

    # the rig's hooks: the bench's motor moves per SYNC; the truth for the traces
    def sync(self, t_s: float) -> None:
        self.winch.sync(t_s)

    def true_length_mm(self) -> float:
        return self.winch.true_length_mm()

    def close(self) -> None:
        self.write_duty(0.0)


def make_driver(context: Any) -> BenchBoard:
    """The entry point: ``benchboard = hil_benchboard:make_driver``."""
    return BenchBoard(context.simulated(), context.scenario.plant.supply_v)
