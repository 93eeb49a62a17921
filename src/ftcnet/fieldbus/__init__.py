"""The CAN fieldbus: message database, codec, E2E protection, schedule, buses, timing.

Layer 2 of ftcnet (docs/design.md §2, §4; docs/interfaces.md). The same producers and
consumers run on the simulated-time :class:`LockstepBus` and, through
:class:`PythonCanBus`, on any python-can bus (virtual, remote, socketcan, hardware).

>>> from ftcnet.fieldbus import Codec, LockstepBus, Schedule
>>> codec = Codec()
>>> round(Schedule.default(n_nodes=3).load(500_000).mean_pct, 1)
19.3
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ftcnet.fieldbus.bus import BusStats, Endpoint, FieldBus
from ftcnet.fieldbus.codec import Codec, Decoded
from ftcnet.fieldbus.database import DBC_PATH, MessageSpec, SignalSpec, message_specs
from ftcnet.fieldbus.e2e import (
    E2ECounters,
    E2EReceiver,
    E2ESender,
    E2EStatus,
    crc8_sae_j1850,
    e2e_crc,
)
from ftcnet.fieldbus.enums import FaultClass, Mode, NodeState
from ftcnet.fieldbus.faults import BusFault
from ftcnet.fieldbus.frame import Frame
from ftcnet.fieldbus.lockstep import LockstepBus
from ftcnet.fieldbus.schedule import Schedule, ScheduledMessage, ScheduleLoad
from ftcnet.fieldbus.timing import (
    RtaMessage,
    RtaReport,
    RtaResult,
    frame_bits,
    response_time_analysis,
    stuffed_frame_bits,
    worst_case_frame_bits,
)

if TYPE_CHECKING:
    from ftcnet.fieldbus.pycan import PythonCanBus

__all__ = [
    "DBC_PATH",
    "BusFault",
    "BusStats",
    "Codec",
    "Decoded",
    "E2ECounters",
    "E2EReceiver",
    "E2ESender",
    "E2EStatus",
    "Endpoint",
    "FaultClass",
    "FieldBus",
    "Frame",
    "LockstepBus",
    "MessageSpec",
    "Mode",
    "NodeState",
    "PythonCanBus",
    "RtaMessage",
    "RtaReport",
    "RtaResult",
    "Schedule",
    "ScheduleLoad",
    "ScheduledMessage",
    "SignalSpec",
    "crc8_sae_j1850",
    "e2e_crc",
    "frame_bits",
    "message_specs",
    "response_time_analysis",
    "stuffed_frame_bits",
    "worst_case_frame_bits",
]


def __getattr__(name: str) -> Any:
    # python-can is imported only when the adapter is used (it costs ~0.2 s).
    if name == "PythonCanBus":
        from ftcnet.fieldbus.pycan import PythonCanBus

        return PythonCanBus
    raise AttributeError(f"module 'ftcnet.fieldbus' has no attribute {name!r}")
