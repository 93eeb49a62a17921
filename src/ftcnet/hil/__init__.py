"""The HIL rig: every part in its own OS process on a real python-can transport.

``ftcnet hil`` (:func:`ftcnet.hil.rig.run_rig`) starts one process per node
(``ftcnet node``, :mod:`ftcnet.hil.node_runner`), one for the coordinator with its
reference generator (``ftcnet coordinator``, :mod:`ftcnet.hil.coordinator_runner`), a
CAN listener (:mod:`ftcnet.hil.listener`) and, for ``--bus remote``, a python-can-remote
server (:mod:`ftcnet.hil.server`). Every control datum crosses between them as a CAN
frame; the rig's own control channel (start, ready, stop, the results files of each
part) is the process, its standard output and a work folder. Time is the coordinator's
SYNC, released on absolute deadlines of the monotonic clock (:mod:`ftcnet.hil.timing`
records how well). Drivers are plugins of the entry-point group ``ftcnet.drivers``
(:mod:`ftcnet.hil.drivers`). Design: docs/design.md §15.
"""

from ftcnet.hil.busspec import BusSpec, parse_bus
from ftcnet.hil.drivers import ENTRY_POINT_GROUP, DriverContext, SimulatedWinch
from ftcnet.hil.timing import TimingRecord

__all__ = [
    "ENTRY_POINT_GROUP",
    "BusSpec",
    "DriverContext",
    "SimulatedWinch",
    "TimingRecord",
    "parse_bus",
]
