"""End-to-end protection of CMD and STATUS frames (AUTOSAR E2E profile 1 style).

Layout (fixed by ``ftcnet.dbc``): byte 0 is the CRC, the low nibble of byte 1 the alive
counter (0..14; 15 is invalid, as in profile 1). The CRC is CRC-8 SAE J1850
(polynomial 0x1D, initial value 0xFF, final XOR 0xFF; check value 0x4B for the ASCII
string ``"123456789"``) over the data id, low byte then high byte (profile 1
"both" data-id mode), followed by every payload byte except the CRC byte. The data id
is the frame's arbitration id, so a frame of one message cannot pass as another.

The receiver (:class:`E2EReceiver`) rejects a bad CRC, rejects a repeated counter
(no new data), counts skipped counter values (lost frames) and marks a sender stale
after a configurable number of cycles without an accepted frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING

from ftcnet.checks import require_int_in_range
from ftcnet.errors import CodecError
from ftcnet.fieldbus.crc import (
    ALIVE_MODULUS,
    CRC8_J1850_TABLE,
    E2ESender,
    crc8_sae_j1850,
    e2e_crc,
)
from ftcnet.fieldbus.frame import Frame

if TYPE_CHECKING:
    from ftcnet.fieldbus.codec import Codec, Decoded, DecodedPayload

__all__ = [
    "ALIVE_MODULUS",
    "CRC8_J1850_TABLE",
    "E2ECounters",
    "E2EReceiver",
    "E2ESender",
    "E2EStatus",
    "crc8_sae_j1850",
    "e2e_crc",
]


class E2EStatus(IntEnum):
    """Result of checking one frame (after AUTOSAR E2E_P01CheckStatusType)."""

    OK = 0
    INITIAL = 1
    OK_SOME_LOST = 2
    REPEATED = 3
    WRONG_CRC = 4
    MALFORMED = 5
    UNPROTECTED = 6


#: Statuses whose frame carries new, valid data.
ACCEPTED = frozenset({E2EStatus.OK, E2EStatus.INITIAL, E2EStatus.OK_SOME_LOST,
                      E2EStatus.UNPROTECTED})


@dataclass(frozen=True)
class E2ECounters:
    """What a receiver has seen so far.

    Attributes
    ----------
    accepted : int
        Frames passed on as data.
    crc_errors : int
        Frames rejected for a bad CRC.
    repeated : int
        Frames rejected because their counter repeated the previous one.
    lost : int
        Counter values skipped between accepted frames (frames lost on the way).
    malformed : int
        Frames rejected by the codec: unknown id, wrong length, value out of range,
        invalid counter.
    """

    accepted: int = 0
    crc_errors: int = 0
    repeated: int = 0
    lost: int = 0
    malformed: int = 0

    @property
    def rejected(self) -> int:
        """All frames not passed on as data."""
        return self.crc_errors + self.repeated + self.malformed


class _Sender:
    """What an :class:`E2EReceiver` keeps of one sender (one data id)."""

    # a class with slots, not two dicts by id: compiled (mypyc), native int attributes
    __slots__ = ("last", "stamp")

    def __init__(self) -> None:
        #: the last counter that passed the CRC, -1 before the first
        self.last = -1
        #: the receiver's cycle count at the last accepted frame, -1 before the first
        self.stamp = -1


class E2EReceiver:
    """Checks frames of any number of senders; the consumer side of E2E protection.

    Parameters
    ----------
    codec : Codec | None
        Used by :meth:`receive` to decode; not needed for :meth:`check`.
    stale_after_cycles : int
        A sender's data is stale once this many cycles (calls of :meth:`new_cycle`)
        passed without an accepted frame from it, and before its first one.
    protected_ids : frozenset[int] | None
        Arbitration ids to check with CRC and counter; by default those of the
        codec's E2E messages (CMD, STATUS), or every id passed to :meth:`check`
        when there is no codec.
    """

    def __init__(
        self,
        codec: Codec | None = None,
        *,
        stale_after_cycles: int = 3,
        protected_ids: frozenset[int] | None = None,
    ) -> None:
        self.stale_after_cycles = require_int_in_range(
            "stale_after_cycles", stale_after_cycles, 1, 1_000_000
        )
        self._codec = codec
        if protected_ids is None and codec is not None:
            protected_ids = codec.e2e_ids
        self._protected = protected_ids
        # freshness by cycle stamps, so that new_cycle is O(1) (it runs for every
        # receiver every cycle): _closed counts the calls of new_cycle, a sender's
        # stamp is _closed at its last accepted frame; the cycle of that frame is closed
        # by the next new_cycle, so missed = max(0, _closed - stamp - 1)
        self._closed = 0
        # one record per sender (its last counter and stamp): one lookup per frame
        self._senders: dict[int, _Sender] = {}
        self._accepted = 0
        self._crc = 0
        self._repeated = 0
        self._lost = 0
        self._malformed = 0

    # --- counters -------------------------------------------------------------------
    @property
    def counters(self) -> E2ECounters:
        """Snapshot of the counts so far."""
        return E2ECounters(self._accepted, self._crc, self._repeated, self._lost,
                           self._malformed)

    def count_malformed(self) -> None:
        """Count one frame rejected before the E2E check (by the codec)."""
        self._malformed += 1

    # --- freshness ------------------------------------------------------------------
    def new_cycle(self) -> None:
        """Close a cycle: every sender without an accepted frame in it missed one."""
        self._closed += 1

    def _missed(self, arbitration_id: int) -> int | None:
        st = self._senders.get(arbitration_id)
        if st is None or st.stamp < 0:
            return None
        m = self._closed - st.stamp - 1
        return m if m > 0 else 0

    def missed_cycles(self, arbitration_id: int) -> int | None:
        """Cycles since the last accepted frame of ``arbitration_id`` (None: never).

        Parameters
        ----------
        arbitration_id : int
            The sender's id.

        Returns
        -------
        int | None
            The cycles closed since, or None.
        """
        return self._missed(arbitration_id)

    def is_stale(self, arbitration_id: int) -> bool:
        """True before the first accepted frame and after ``stale_after_cycles`` misses.

        Parameters
        ----------
        arbitration_id : int
            The sender's id.

        Returns
        -------
        bool
            Whether that sender's data must not be used.
        """
        st = self._senders.get(arbitration_id)
        return st is None or st.stamp < 0 or (
            self._closed - st.stamp - 1 >= self.stale_after_cycles
        )

    def _sender(self, arbitration_id: int) -> _Sender:
        st = self._senders.get(arbitration_id)
        if st is None:
            st = self._senders[arbitration_id] = _Sender()
        return st

    def _fresh(self, arbitration_id: int) -> None:
        self._sender(arbitration_id).stamp = self._closed
        self._accepted += 1

    # --- checking -------------------------------------------------------------------
    def check(self, frame: Frame) -> E2EStatus:
        """Check CRC and counter of ``frame``, update counts and freshness.

        Frames of unprotected ids return ``UNPROTECTED`` and count as fresh data.

        Parameters
        ----------
        frame : Frame
            The frame received.

        Returns
        -------
        E2EStatus
            The verdict (``MALFORMED`` for a protected frame of fewer than 2 bytes).
        """
        aid = frame.arbitration_id
        if self._protected is not None and aid not in self._protected:
            self._fresh(aid)
            return E2EStatus.UNPROTECTED
        data = frame.data
        if len(data) < 2:
            self._malformed += 1
            return E2EStatus.MALFORMED
        return self._check(aid, data[1] & 0x0F, e2e_crc(aid, data) == data[0])

    def _check(self, aid: int, counter: int, crc_ok: bool) -> E2EStatus:
        if counter >= ALIVE_MODULUS:
            self._malformed += 1
            return E2EStatus.MALFORMED
        if not crc_ok:
            self._crc += 1
            return E2EStatus.WRONG_CRC
        st = self._sender(aid)
        last = st.last
        st.last = counter
        if last < 0 or self.is_stale(aid):
            self._fresh(aid)
            return E2EStatus.INITIAL
        delta = (counter - last) % ALIVE_MODULUS
        if delta == 0:
            self._repeated += 1
            return E2EStatus.REPEATED
        st.stamp = self._closed
        self._accepted += 1
        if delta == 1:
            return E2EStatus.OK
        self._lost += delta - 1
        return E2EStatus.OK_SOME_LOST

    def receive(self, frame: Frame) -> Decoded | None:
        """Decode ``frame`` and check it; None (counted) when it must not be used.

        This is the consumer's path: it never raises for a bad frame from the bus.

        Parameters
        ----------
        frame : Frame
            The frame received.

        Returns
        -------
        Decoded | None
            The decoded frame (its own copy of the signals), or None.

        Raises
        ------
        CodecError
            The receiver has no codec.
        """
        p = self.receive_shared(frame)
        if p is None:
            return None
        return p.decoded(frame.timestamp)

    def receive_shared(self, frame: Frame) -> DecodedPayload | None:
        """:meth:`receive` without a copy: the codec's shared decoded payload.

        The counts and freshness are those of :meth:`receive`. The payload, its
        ``signals`` included, is the codec's own (:meth:`Codec.decode_shared`): read
        it, never change it. The engine's nodes and coordinator take this path: a
        STATUS reaches three receivers, and each would otherwise copy its signals.

        Parameters
        ----------
        frame : Frame
            The frame received.

        Returns
        -------
        DecodedPayload | None
            The shared payload, or None when the frame must not be used (counted).

        Raises
        ------
        CodecError
            The receiver has no codec.
        """
        codec = self._codec
        if codec is None:
            raise CodecError("E2EReceiver needs a codec to decode frames, got codec=None")
        aid, data, _stamp = frame
        try:
            payload = codec.decode_shared(frame)
        except CodecError:
            self._malformed += 1
            return None
        crc_ok = payload.crc_ok
        if crc_ok is None:
            self._fresh(aid)
            return payload
        counter = data[1] & 0x0F
        if not crc_ok or counter >= ALIVE_MODULUS:
            self._check(aid, counter, crc_ok)  # counts the rejection
            return None
        # the rest of _check, inline: the same counts without building a status
        st = self._sender(aid)
        last = st.last
        st.last = counter
        if last >= 0 and st.stamp >= 0 and (
                self._closed - st.stamp - 1 < self.stale_after_cycles):
            delta = (counter - last) % ALIVE_MODULUS
            if delta == 0:
                self._repeated += 1
                return None
            if delta != 1:
                self._lost += delta - 1
        st.stamp = self._closed
        self._accepted += 1
        return payload
