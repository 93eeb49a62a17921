"""The lockstep bus: simulated time, no threads, CAN arbitration and bit timing.

Each ``transmit_window`` appends the queued frames, in arbitration order and stamped
with their end-of-frame time, to every other endpoint's receive queue: one
:class:`~ftcnet.fieldbus.frame.Frame` per delivered frame, shared by the receivers.

>>> from ftcnet.fieldbus import LockstepBus, Frame
>>> bus = LockstepBus(bitrate=500_000)
>>> a, b = bus.endpoint("a"), bus.endpoint("b")
>>> a.send(Frame(0x181, bytes(8)))
>>> bus.transmit_window(0.0) > 0.0
True
>>> b.recv().arbitration_id
385
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

from ftcnet._mypyc import mypyc_attr
from ftcnet.fieldbus.bus import FieldBus
from ftcnet.fieldbus.frame import Frame

__all__ = ["LockstepBus"]


@mypyc_attr(allow_interpreted_subclasses=True)  # a compiled build: subclasses allowed
class LockstepBus(FieldBus):
    """The simulated-time bus (see :class:`~ftcnet.fieldbus.bus.FieldBus` for the
    parameters: ``bitrate``, ``period_s``, ``seed``, ``faults``, ``drop_prob``,
    ``corrupt_prob``, ``delay_prob``, ``stuffing``)."""

    _others: list[tuple[tuple[deque[Frame], frozenset[int] | None], ...]]
    #: (sender index << 11 | id) -> the receive queues' ``append``, built on first use.
    _routes: dict[int, tuple[Callable[[Frame], None], ...]]

    def _endpoints_changed(self) -> None:
        eps = self._endpoints
        self._others = [tuple((e._rx, e.accept) for e in eps if e is not src) for src in eps]
        self._routes = {}

    def _deliver(self, src: int, frame: Frame) -> None:
        aid = frame.arbitration_id
        route = self._routes.get((src << 11) | aid)  # an int key: no tuple per frame
        if route is None:
            route = tuple(
                q.append for q, accept in self._others[src] if accept is None or aid in accept
            )
            self._routes[(src << 11) | aid] = route
        for append in route:
            append(frame)
