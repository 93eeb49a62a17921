"""Enumerations carried in fieldbus signals (docs/interfaces.md, ftcnet.fieldbus).

The numeric values are part of the wire format: they are the raw values of the
``fault_class``/``health``, ``mode`` and ``node_state`` signals of ``ftcnet.dbc``.
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ["FaultClass", "Mode", "NodeState"]


class FaultClass(IntEnum):
    """Class of an actuator fault (docs/design.md §6.3, eqs. 16-18)."""

    HEALTHY = 0
    LOSS_OF_EFFECTIVENESS = 1
    LOCK_IN_PLACE = 2
    FLOAT = 3
    HARD_OVER = 4
    UNKNOWN = 7


class Mode(IntEnum):
    """Operating mode the coordinator commands in CMD_n."""

    RUN = 0
    RECONFIGURE = 1
    SAFE_STOP = 2
    HOLD = 3


class NodeState(IntEnum):
    """Node state, with the CANopen NMT heartbeat values (CiA 301)."""

    BOOT = 0
    STOPPED = 4
    OPERATIONAL = 5
    PRE_OPERATIONAL = 127
