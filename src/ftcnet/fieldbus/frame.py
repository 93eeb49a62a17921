"""The CAN frame as the fieldbus moves it: a light, immutable value.

A :class:`Frame` is a :class:`typing.NamedTuple`, so creating one costs about as much
as creating a tuple, it is hashable and compares by value. The lockstep bus creates
exactly one new ``Frame`` per delivered frame (the copy stamped with its end-of-frame
time), shared by every receiver.
"""

from __future__ import annotations

from typing import Final, NamedTuple

__all__ = ["Frame", "new_tuple"]


class Frame(NamedTuple):
    """A CAN 2.0A data frame.

    Attributes
    ----------
    arbitration_id : int
        11-bit identifier (0..0x7FF); a lower value wins arbitration.
    data : bytes
        Payload, 0 to 8 bytes. The DLC is ``len(data)``.
    timestamp : float
        Time in seconds: for a received frame the end of its transmission (simulated
        time on the lockstep bus); for a frame to send, ignored by the buses.
    """

    arbitration_id: int
    data: bytes
    timestamp: float = 0.0

    @property
    def dlc(self) -> int:
        """Data length code (number of payload bytes)."""
        return len(self.data)

    def __repr__(self) -> str:
        return (
            f"Frame(0x{self.arbitration_id:03X}, {self.data.hex(' ') or '-'}, "
            f"t={self.timestamp:.6f})"
        )


#: ``new_tuple(Frame, (id, data, t))`` is what ``Frame(id, data, t)`` does, without the
#: NamedTuple's Python-level ``__new__`` (about 0.3 us a frame): the fieldbus's hot
#: paths (bus, codec, E2E) build their frames and decoded values so.
new_tuple: Final = tuple.__new__
