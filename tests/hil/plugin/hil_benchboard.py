"""A test driver plugin: a bench motor board behind a register interface.

The board of a real rig takes the motor voltage as a signed 16-bit DAC code (full
scale the supply) and reports the rope sensor and the encoder through its own
registers; on this bench the motor and rope behind the board are the scenario's winch
model (``DriverContext.simulated()``). ftcnet finds it by name, ``benchboard``,
through the entry-point group ``ftcnet.drivers`` (the test writes the distribution's
``entry_points.txt``); nothing in ftcnet imports this module.
"""

from __future__ import annotations

from typing import Any

#: DAC codes of the full scale, one sign (signed 16 bit).
DAC_FULL_SCALE = 32767


class BenchBoard:
    """The board: DAC-quantised voltage, register reads of the winch behind it."""

    def __init__(self, winch: Any, supply_v: float) -> None:
        self.winch = winch
        self.supply_v = float(supply_v)
        self.dac_code = 0
        self.writes = 0

    def apply_voltage(self, volts: float) -> None:
        code = round(volts / self.supply_v * DAC_FULL_SCALE)
        self.dac_code = max(-DAC_FULL_SCALE, min(DAC_FULL_SCALE, code))
        self.writes += 1
        self.winch.apply_voltage(self.dac_code * self.supply_v / DAC_FULL_SCALE)

    def read_length_mm(self) -> float:
        return self.winch.read_length_mm()

    def read_current_a(self) -> float | None:
        return self.winch.read_current_a()

    def read_encoder_rad(self) -> float | None:
        return self.winch.read_encoder_rad()

    # the rig's hooks: the bench's motor moves per SYNC, the truth for the traces
    def sync(self, t_s: float) -> None:
        self.winch.sync(t_s)

    def true_length_mm(self) -> float:
        return self.winch.true_length_mm()

    def close(self) -> None:
        self.apply_voltage(0.0)


def make_driver(context: Any) -> BenchBoard:
    """The entry point: ``benchboard = hil_benchboard:make_driver``."""
    return BenchBoard(context.simulated(), context.scenario.plant.supply_v)
