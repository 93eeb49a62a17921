"""The bit stream of a CAN 2.0A data frame: its CRC-15 and its stuff bits, by tables.

The tables and the header step of the exact frame-length counters
(:data:`ftcnet.fieldbus.timing.STUFFED_BITS_BY_DLC`, generated into
:mod:`ftcnet.fieldbus._stuffing_generated` by :mod:`ftcnet.fieldbus.generate`) and the
byte loop they unroll (:func:`stuffed_frame_bits_loop`). Bit stuffing (ISO 11898-1):
after five equal bits a complementary bit is inserted, from SOF to the end of the CRC.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Final

__all__ = ["crc15_can", "stuffed_frame_bits_loop"]

_CRC15_POLY: Final = 0x4599


def _make_crc15_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 7
        for _ in range(8):
            crc = ((crc << 1) ^ _CRC15_POLY) if crc & 0x4000 else (crc << 1)
            crc &= 0x7FFF
        table.append(crc)
    return tuple(table)


_CRC15_TABLE: Final = _make_crc15_table()


def _crc15_bits(crc: int, value: int, nbits: int) -> int:
    for i in range(nbits - 1, -1, -1):
        bit = (value >> i) & 1
        fb = ((crc >> 14) & 1) ^ bit
        crc = (crc << 1) & 0x7FFF
        if fb:
            crc ^= _CRC15_POLY
    return crc


def _crc15_byte(crc: int, byte: int) -> int:
    """One byte of CRC-15/CAN: the register after ``byte`` (table-driven)."""
    return ((crc << 8) & 0x7FFF) ^ _CRC15_TABLE[((crc >> 7) ^ byte) & 0xFF]


def crc15_can(data: bytes | bytearray) -> int:
    """CRC-15/CAN (poly 0x4599, init 0) of whole bytes; ``b"123456789"`` gives 0x059E.

    Parameters
    ----------
    data : bytes | bytearray
        The bytes, MSB first.

    Returns
    -------
    int
        The CRC, 0 .. 0x7FFF.
    """
    crc = 0
    for b in data:
        crc = _crc15_byte(crc, b)
    return crc


# Stuffing state: last bit value v and run length r (1..5) -> index v * 5 + r - 1.
def _stuff_step(state: int, bit: int) -> tuple[int, int]:
    v, k = divmod(state, 5)  # run so far: k + 1 bits of value v
    if bit != v:
        return bit * 5, 0
    if k == 3:  # fifth equal bit: a complementary stuff bit starts a new run of 1
        return (1 - v) * 5, 1
    return v * 5 + k + 1, 0


def _stuff_bits(state: int, value: int, nbits: int) -> tuple[int, int]:
    n = 0
    for i in range(nbits - 1, -1, -1):
        state, s = _stuff_step(state, (value >> i) & 1)
        n += s
    return state, n


def _make_stuff_table(nbits: int) -> tuple[int, ...]:
    """Entry ``(state << nbits) | value`` -> ``(next state << 4) | stuff bits``.

    Built one bit longer at a time (value ``2 v + bit`` is value ``v`` then ``bit``):
    one step per entry instead of ``nbits`` (the same entries as :func:`_stuff_bits`).
    """
    rows = [[(state, 0)] for state in range(10)]  # per state: the 0-bit value
    for _ in range(nbits):
        rows = [
            [(st2, n + s) for st, n in row for st2, s in (_stuff_step(st, 0), _stuff_step(st, 1))]
            for row in rows
        ]
    return tuple((st << 4) | n for row in rows for st, n in row)


_STUFF8: Final = _make_stuff_table(8)
_STUFF7: Final = _make_stuff_table(7)


@lru_cache(maxsize=4096)
def _header(arbitration_id: int, dlc: int) -> tuple[int, int, int]:
    """CRC register, stuffing state and stuff count after SOF, id, RTR, IDE, r0, DLC."""
    # SOF (0), 11-bit id, RTR=0, IDE=0, r0=0, 4-bit DLC: 19 bits, MSB first
    value = (arbitration_id << 7) | dlc
    crc = _crc15_bits(0, value, 19)
    state, n = _stuff_bits(0, value & ((1 << 18) - 1), 18)  # SOF is bit 19: run (0, 1)
    return crc, state, n


# The CRC-15 register update is linear over GF(2) in (register, input bits), so the
# register after the header and n data bytes is the header's register advanced over n
# zero bytes XOR, per byte i, CRC15_AT[n - 1 - i][data[i]]: the register that byte
# alone leaves when followed by n - 1 - i zero bytes. No step waits for the previous one.
def _make_crc15_at() -> tuple[tuple[int, ...], ...]:
    rows = [tuple(_crc15_byte(0, b) for b in range(256))]
    for _ in range(7):
        rows.append(tuple(_crc15_byte(c, 0) for c in rows[-1]))
    return tuple(rows)


CRC15_AT: Final = _make_crc15_at()
# The stuffing tables re-coded for the unrolled counters: entry (next state << 12) | stuff
# bits, so ``entry >> 4`` is the next state already shifted for the next 8-bit index
# and ``entry >> 5`` for the 7-bit one (the count, < 16, falls off either way).
STUFF8_NEXT: Final = tuple(((e >> 4) << 12) | (e & 15) for e in _STUFF8)
STUFF7_NEXT: Final = tuple(((e >> 4) << 12) | (e & 15) for e in _STUFF7)
#: (id << 4 | dlc) -> (header register advanced over dlc zero bytes, header state << 8,
#: 47 + 8 dlc + header stuff bits); filled on first use (at most 2048 * 9 entries).
HEADS: Final[dict[int, tuple[int, int, int]]] = {}


def head(arbitration_id: int, dlc: int) -> tuple[int, int, int]:
    """The :data:`HEADS` entry of ``(arbitration_id, dlc)``, computed and kept.

    Parameters
    ----------
    arbitration_id : int
        The frame's arbitration id (only 11-bit ids, 0 .. 0x7FF, are kept).
    dlc : int
        Its number of data bytes, 0 .. 8.

    Returns
    -------
    tuple[int, int, int]
        ``(crc, state << 8, bits)``: the CRC-15 register after the header and ``dlc``
        zero bytes, the stuffing state after the header and the frame's bits so far
        (``47 + 8 dlc`` and the header's stuff bits).
    """
    crc, state, n = _header(arbitration_id, dlc)
    for _ in range(dlc):
        crc = _crc15_byte(crc, 0)
    h = (crc, state << 8, 47 + 8 * dlc + n)
    if 0 <= arbitration_id <= 0x7FF:  # a bounded table: only the 11-bit ids are kept
        HEADS[(arbitration_id << 4) | dlc] = h
    return h


def stuffed_frame_bits_loop(arbitration_id: int, data: bytes | bytearray) -> int:
    """The byte loop the unrolled counters replace (and any length).

    Parameters
    ----------
    arbitration_id : int
        The 11-bit arbitration id, 0 .. 0x7FF.
    data : bytes | bytearray
        The data bytes (any number).

    Returns
    -------
    int
        The frame's length in bits: ``47 + 8 len(data)`` and the stuff bits.
    """
    n_data = len(data)
    crc, state, stuffs = _header(arbitration_id, n_data)
    t = _CRC15_TABLE
    s8 = _STUFF8
    for b in data:
        crc = ((crc << 8) & 0x7FFF) ^ t[((crc >> 7) ^ b) & 0xFF]
        e = s8[(state << 8) | b]
        state = e >> 4
        stuffs += e & 15
    e = _STUFF7[(state << 7) | (crc >> 8)]
    stuffs += e & 15
    e = s8[((e >> 4) << 8) | (crc & 0xFF)]
    stuffs += e & 15
    return 47 + 8 * n_data + stuffs
