"""Seeded fault injection on the fieldbus: drop, corrupt, delay, silence, babble.

A :class:`BusFault` says what happens, to whose frames, when, and with which
probability. The bus draws from one seeded :class:`random.Random` and only when a rule
matches a frame, so the same seed and traffic give the same faults on every backend.
Effects, per matching frame: ``drop`` (sent, it occupies the bus, but no receiver gets
it); ``corrupt`` (one random data bit inverted and the frame delivered: a corruption
the CAN CRC did not catch, which the receivers' E2E or range check must reject);
``delay`` (held back to the next transmit window, once); ``silence`` (the sender's
transmitter is off); ``babble`` (the sender floods ``babble_id`` with random 8-byte
payloads, ``count`` a window or at ``rate_hz``). :data:`FAULT_KINDS` lists them,
:data:`MAX_BABBLE_RATE_HZ` bounds the rate. The babbler in detail: docs/design.md §5.1
and §19.5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from ftcnet.checks import require_in_range, require_int_in_range, require_nonnegative
from ftcnet.errors import ParameterError

__all__ = ["FAULT_KINDS", "MAX_BABBLE_RATE_HZ", "BusFault", "FaultKind"]

FaultKind = Literal["drop", "corrupt", "delay", "silence", "babble"]
FAULT_KINDS: tuple[str, ...] = ("drop", "corrupt", "delay", "silence", "babble")
#: Most frames per second a CAN 2.0A bus carries: 1 Mbit/s over the shortest frame
#: (47 bits, no data, no stuff bits).
MAX_BABBLE_RATE_HZ: float = 1_000_000 / 47


@dataclass(frozen=True)
class BusFault:
    """One fault-injection rule.

    Parameters
    ----------
    kind : FaultKind
        ``drop``, ``corrupt``, ``delay``, ``silence`` or ``babble``.
    probability : float
        Chance per matching frame (per window for babble), in [0, 1].
    sender : str | None
        Endpoint name whose frames are affected (the babbler for babble); None for
        every sender (not allowed for babble).
    arbitration_ids : frozenset[int] | None
        Only frames with these ids; None for all.
    start_s, end_s : float
        Active for windows starting in [start_s, end_s).
    babble_id, count : int
        The babbler's identifier and frames per window.
    rate_hz : float | None
        The babbler's frame rate, frames per second (instead of ``count``); at most
        what the fastest bus carries (1 Mbit/s over the 47-bit shortest frame, about
        21,277 frames/s).
    """

    kind: FaultKind
    probability: float = 1.0
    sender: str | None = None
    arbitration_ids: frozenset[int] | None = None
    start_s: float = 0.0
    end_s: float = math.inf
    babble_id: int = 0x000
    count: int = 1
    rate_hz: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ParameterError(f"kind must be one of {FAULT_KINDS}, got {self.kind!r}")
        require_in_range("probability", self.probability, 0.0, 1.0)
        require_nonnegative("start_s", self.start_s, "s")
        if not (self.end_s > self.start_s):
            raise ParameterError(
                f"end_s must be > start_s = {self.start_s} s, got {self.end_s!r}"
            )
        require_int_in_range("babble_id", self.babble_id, 0, 0x7FF)
        require_int_in_range("count", self.count, 1, 10_000)
        if self.rate_hz is not None:
            require_in_range("rate_hz", self.rate_hz, 1e-6, MAX_BABBLE_RATE_HZ)
        if self.kind == "babble" and self.sender is None:
            raise ParameterError("sender must name the babbling endpoint, got None")
        if self.arbitration_ids is not None:
            ids = frozenset(self.arbitration_ids)
            for i in ids:
                require_int_in_range("arbitration_ids[]", i, 0, 0x7FF)
            object.__setattr__(self, "arbitration_ids", ids)

    def active(self, t_s: float) -> bool:
        """True for a window starting at ``t_s``.

        Parameters
        ----------
        t_s : float
            The window's start, s.

        Returns
        -------
        bool
            Whether ``start_s <= t_s < end_s``.
        """
        return self.start_s <= t_s < self.end_s

    def matches(self, sender: str, arbitration_id: int) -> bool:
        """True when the rule applies to a frame of ``sender`` with ``arbitration_id``.

        Parameters
        ----------
        sender : str
            The sending endpoint's name.
        arbitration_id : int
            The frame's id.

        Returns
        -------
        bool
            Whether the rule's sender (if any) and ids (if any) include the frame's.
        """
        if self.sender is not None and sender != self.sender:
            return False
        return self.arbitration_ids is None or arbitration_id in self.arbitration_ids
