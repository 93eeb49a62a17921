"""The E2E CRC and the sender's alive counters (AUTOSAR E2E profile 1 style).

Layout (fixed by ``ftcnet.dbc``): byte 0 is the CRC, the low nibble of byte 1 the alive
counter (0..14; 15 is invalid, as in profile 1). The CRC is CRC-8 SAE J1850
(polynomial 0x1D, initial value 0xFF, final XOR 0xFF; check value 0x4B for the ASCII
string ``"123456789"``) over the data id, low byte then high byte (profile 1
"both" data-id mode), followed by every payload byte except the CRC byte. The data id
is the frame's arbitration id, so a frame of one message cannot pass as another. The
receiver's checks are :mod:`ftcnet.fieldbus.e2e`.
"""

from __future__ import annotations

from typing import Final

from ftcnet.errors import CodecError
from ftcnet.fieldbus.frame import Frame
from ftcnet.fieldbus.frame import new_tuple as _new

__all__ = [
    "ALIVE_MODULUS",
    "CRC8_J1850_TABLE",
    "E2ESender",
    "crc8_sae_j1850",
    "crc_data_id",
    "e2e_crc",
]


#: Alive counter values run 0..14 and wrap (profile 1: 15 is not a valid counter).
ALIVE_MODULUS: Final = 15


def _make_crc8_table(poly: int) -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ poly) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


#: CRC-8 SAE J1850 (poly 0x1D, MSB first) by byte. A 256-entry table turns the eight
#: shift/xor steps per byte into one lookup, the cheapest pure-Python form. crccheck
#: (installed with cantools) computes the same value bit by bit in Python: ~10 us for
#: a 9-byte frame against ~0.4 us here (measured), which matters at ~1e5 protected
#: frames per simulated scenario. The tests check both agree.
CRC8_J1850_TABLE: Final[tuple[int, ...]] = _make_crc8_table(0x1D)


def crc8_sae_j1850(data: bytes | bytearray, init: int = 0xFF, xor_out: int = 0xFF) -> int:
    """CRC-8 SAE J1850 of ``data``.

    Parameters
    ----------
    data : bytes | bytearray
        Bytes to protect.
    init, xor_out : int
        Start value and final XOR (both 0xFF for SAE J1850 and AUTOSAR
        ``Crc_CalculateCRC8``).

    Returns
    -------
    int
        The CRC, 0..255. ``crc8_sae_j1850(b"123456789") == 0x4B``.
    """
    t = CRC8_J1850_TABLE
    crc = init
    for b in data:
        crc = t[crc ^ b]
    return crc ^ xor_out


def e2e_crc(data_id: int, payload: bytes | bytearray) -> int:
    """The E2E CRC of a frame: over data id (low, high byte) and ``payload[1:]``.

    Parameters
    ----------
    data_id : int
        The data id (the frame's arbitration id), 0 .. 0xFFFF.
    payload : bytes | bytearray
        The data bytes; byte 0, where the CRC goes, is not read.

    Returns
    -------
    int
        The CRC-8 (SAE J1850), 0 .. 255.
    """
    if len(payload) < 2:  # no byte 1: the data id alone
        return crc_data_id(data_id) ^ 0xFF
    return _crc_with_byte1(data_id, payload[1], payload)


def crc_data_id(data_id: int) -> int:
    """The CRC register after the data id's two bytes (low, high): where every E2E CRC
    of that id starts (the generated CRCs take it as ``c0``).

    Parameters
    ----------
    data_id : int
        The data id (the frame's arbitration id), 0 .. 0xFFFF.

    Returns
    -------
    int
        The CRC register, 0 .. 255.
    """
    t = CRC8_J1850_TABLE
    return t[t[0xFF ^ (data_id & 0xFF)] ^ ((data_id >> 8) & 0xFF)]


def _crc_with_byte1(data_id: int, byte1: int, payload: bytes | bytearray) -> int:
    """:func:`e2e_crc` with ``byte1`` in place of ``payload[1]``: the CRC of a payload
    whose alive counter is about to change, without building that payload first."""
    t = CRC8_J1850_TABLE
    crc = t[crc_data_id(data_id) ^ byte1]
    for i in range(2, len(payload)):  # compiled, machine reads of the bytes
        crc = t[crc ^ payload[i]]
    return crc ^ 0xFF


class E2ESender:
    """Alive counters of one sender, one per data id (arbitration id).

    ``Codec.encode(..., e2e=sender)`` draws the next counter and fills in the CRC;
    :meth:`protect` does the same for an already encoded frame.
    """

    __slots__ = ("_counters",)

    def __init__(self) -> None:
        self._counters: dict[int, int] = {}

    def next_counter(self, arbitration_id: int) -> int:
        """Advance and return the alive counter for ``arbitration_id`` (first is 0).

        Parameters
        ----------
        arbitration_id : int
            The sender's id.

        Returns
        -------
        int
            The counter, 0 .. 14 (``ALIVE_MODULUS - 1``), then 0 again.
        """
        c = self._counters.get(arbitration_id, -1) + 1
        if c >= ALIVE_MODULUS:
            c = 0
        self._counters[arbitration_id] = c
        return c

    def counter(self, arbitration_id: int) -> int | None:
        """The last counter sent for ``arbitration_id``, None before the first.

        Parameters
        ----------
        arbitration_id : int
            The sender's id.

        Returns
        -------
        int | None
            The counter, 0 .. 14, or None.
        """
        return self._counters.get(arbitration_id)

    def protect(self, frame: Frame) -> Frame:
        """Return ``frame`` with the next alive counter and a fresh CRC.

        Parameters
        ----------
        frame : Frame
            The frame, at least 2 data bytes (byte 0 the CRC, the low nibble of byte 1 the
            counter, both replaced).

        Returns
        -------
        Frame
            The protected frame (same id and timestamp).

        Raises
        ------
        CodecError
            The frame has fewer than 2 data bytes.
        """
        if len(frame.data) < 2:
            raise CodecError(
                f"frame 0x{frame.arbitration_id:03X} must have >= 2 data bytes for E2E, "
                f"got {len(frame.data)}"
            )
        aid, data, stamp = frame
        b1 = (data[1] & 0xF0) | self.next_counter(aid)
        head = (_crc_with_byte1(aid, b1, data) | (b1 << 8)).to_bytes(2, "little")
        return _new(Frame, (aid, head + data[2:], stamp))
