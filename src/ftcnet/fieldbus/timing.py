"""CAN frame timing and worst-case response-time analysis.

Frame lengths (CAN 2.0A, ISO 11898-1), as Davis, Burns, Bril and Lukkien (2007),
"Controller Area Network (CAN) schedulability analysis: Refuted, revisited and
revised", Real-Time Systems 35:239-272, count them: ``g = 34`` bits of SOF, identifier,
control field and CRC plus ``8 s`` data bits are subject to bit stuffing; 13 bits
(CRC delimiter, ACK slot and delimiter, 7-bit EOF and the 3-bit interframe space) are
not. Unstuffed a frame has ``47 + 8 s`` bits (111 for 8 bytes); the worst case adds
``floor((g + 8 s - 1) / 4)`` stuff bits (135 bits for 8 bytes), eq. (3) there.

:func:`stuffed_frame_bits` counts the stuff bits of an actual frame exactly (the bit
stream including its CRC-15), table driven: per data byte one CRC-15 lookup and one
lookup in a table of the stuffing state machine (last bit, run length), in one
straight-line function per DLC.

:func:`response_time_analysis` is the revised analysis of Davis et al. (2007) §4,
eqs. (12)-(15): non-preemptive fixed priority (lower id first) with blocking by the
longest lower-priority frame, the busy period, and every instance in it. Times are
computed in integer nanoseconds so the ceiling functions are exact.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from ftcnet.checks import require_int_in_range, require_nonnegative, require_positive
from ftcnet.errors import ConfigurationError

__all__ = [
    "RtaMessage",
    "RtaReport",
    "RtaResult",
    "bit_time_s",
    "crc15_can",
    "frame_bits",
    "response_time_analysis",
    "stuffed_frame_bits",
    "worst_case_frame_bits",
]

#: Bits subject to stuffing besides the data (SOF 1, id 11, RTR, IDE, r0, DLC 4, CRC 15).
STUFFED_OVERHEAD_BITS = 34
#: Bits not subject to stuffing (CRC delimiter 1, ACK 2, EOF 7, interframe space 3).
UNSTUFFED_TAIL_BITS = 13


def bit_time_s(bitrate_bps: float) -> float:
    """Duration of one bit in seconds."""
    return 1.0 / require_positive("bitrate_bps", bitrate_bps, "bit/s")


def frame_bits(dlc: int) -> int:
    """Bits of a standard data frame before stuffing: ``47 + 8 dlc`` (111 for 8 bytes)."""
    dlc = require_int_in_range("dlc", dlc, 0, 8)
    return STUFFED_OVERHEAD_BITS + 8 * dlc + UNSTUFFED_TAIL_BITS


def worst_case_frame_bits(dlc: int) -> int:
    """Bits of a standard data frame with worst-case stuffing (Davis et al. eq. 3).

    ``34 + 8 s + 13 + floor((34 + 8 s - 1) / 4)``: 135 for 8 bytes, 55 for none.
    """
    dlc = require_int_in_range("dlc", dlc, 0, 8)
    g = STUFFED_OVERHEAD_BITS + 8 * dlc
    return g + UNSTUFFED_TAIL_BITS + (g - 1) // 4


# --- CRC-15 (CAN) and stuffing tables ------------------------------------------------

_CRC15_POLY = 0x4599


def _make_crc15_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 7
        for _ in range(8):
            crc = ((crc << 1) ^ _CRC15_POLY) if crc & 0x4000 else (crc << 1)
            crc &= 0x7FFF
        table.append(crc)
    return tuple(table)


_CRC15_TABLE = _make_crc15_table()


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
    """CRC-15/CAN (poly 0x4599, init 0) of whole bytes; ``b"123456789"`` gives 0x059E."""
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


_STUFF8 = _make_stuff_table(8)
_STUFF7 = _make_stuff_table(7)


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
# zero bytes XOR, per byte i, _CRC15_AT[n - 1 - i][data[i]]: the register that byte
# alone leaves when followed by n - 1 - i zero bytes. No step waits for the previous one.
def _make_crc15_at() -> tuple[tuple[int, ...], ...]:
    rows = [tuple(_crc15_byte(0, b) for b in range(256))]
    for _ in range(7):
        rows.append(tuple(_crc15_byte(c, 0) for c in rows[-1]))
    return tuple(rows)


_CRC15_AT = _make_crc15_at()
# The stuffing tables re-coded for the unrolled counters: entry (next state << 12) | stuff
# bits, so ``entry >> 4`` is the next state already shifted for the next 8-bit index
# and ``entry >> 5`` for the 7-bit one (the count, < 16, falls off either way).
_STUFF8_NEXT = tuple(((e >> 4) << 12) | (e & 15) for e in _STUFF8)
_STUFF7_NEXT = tuple(((e >> 4) << 12) | (e & 15) for e in _STUFF7)
#: (id << 4 | dlc) -> (header register advanced over dlc zero bytes, header state << 8,
#: 47 + 8 dlc + header stuff bits); filled on first use (at most 2048 * 9 entries).
_HEADS: dict[int, tuple[int, int, int]] = {}


def _head(arbitration_id: int, dlc: int) -> tuple[int, int, int]:
    crc, state, n = _header(arbitration_id, dlc)
    for _ in range(dlc):
        crc = _crc15_byte(crc, 0)
    h = (crc, state << 8, 47 + 8 * dlc + n)
    if 0 <= arbitration_id <= 0x7FF:  # a bounded table: only the 11-bit ids are kept
        _HEADS[(arbitration_id << 4) | dlc] = h
    return h


def _make_counters() -> tuple[Callable[[int, bytes | bytearray], int], ...]:
    """One straight-line exact counter per DLC (0..8), generated and compiled once.

    The same table lookups as the byte loop of :func:`_stuffed_frame_bits_loop`, the
    loop, the header call and the CRC chain taken out (tested equal on random frames).
    """
    ns: dict[str, Any] = {"HEADS": _HEADS, "head": _head, "S8": _STUFF8_NEXT,
                          "S7": _STUFF7_NEXT}
    ns.update({f"Z{k}": row for k, row in enumerate(_CRC15_AT)})
    src = []
    for n in range(9):
        lines = [f"def bits{n}(aid, d):",
                 f"    h = HEADS.get((aid << 4) | {n})",
                 "    if h is None:",
                 f"        h = head(aid, {n})",
                 "    c, e, k = h"]
        if n:
            names = [f"b{i}" for i in range(n)]
            lines.append(f"    {', '.join(names)}, = d")
            lines.append("    c ^= " + " ^ ".join(f"Z{n - 1 - i}[b{i}]" for i in range(n)))
            lines.append("    e = S8[e | b0]")
            lines.append("    k += e & 15")
            for i in range(1, n):
                lines.append(f"    e = S8[(e >> 4) | b{i}]")
                lines.append("    k += e & 15")
            lines.append("    e = S7[(e >> 5) | (c >> 8)]")
        else:
            lines.append("    e = S7[(e >> 1) | (c >> 8)]")
        lines.append("    k += e & 15")
        lines.append("    return k + (S8[(e >> 4) | (c & 255)] & 15)")
        src.append("\n".join(lines))
    exec(compile("\n\n".join(src) + "\n", "<ftcnet stuffed bits>", "exec"), ns)
    return tuple(ns[f"bits{n}"] for n in range(9))


#: The exact counter of each DLC: ``STUFFED_BITS_BY_DLC[len(data)](id, data)`` is
#: ``stuffed_frame_bits(id, data)`` without the length dispatch (the buses' hot path).
STUFFED_BITS_BY_DLC = _make_counters()


def stuffed_frame_bits(arbitration_id: int, data: bytes | bytearray) -> int:
    """Exact bit length of a standard data frame on the wire, stuff bits included.

    Includes the 3-bit interframe space (as the worst-case formula does), so back to
    back frames each take exactly this many bit times.
    """
    try:
        count = STUFFED_BITS_BY_DLC[len(data)]
    except IndexError:  # more than 8 bytes: no unrolled counter, the loop as before
        return _stuffed_frame_bits_loop(arbitration_id, data)
    return count(arbitration_id, data)


def _stuffed_frame_bits_loop(arbitration_id: int, data: bytes | bytearray) -> int:
    """The byte loop the unrolled counters replace (and any length)."""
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


# --- response-time analysis ---------------------------------------------------------


@dataclass(frozen=True)
class RtaMessage:
    """A message for the analysis: its id (priority), size, period, deadline, jitter.

    ``period_s`` is the minimum inter-arrival time for sporadic messages.
    ``transmission_s`` overrides the worst-case frame time C_m computed from the DLC
    (for textbook examples with given C_m).
    """

    name: str
    arbitration_id: int
    dlc: int
    period_s: float
    deadline_s: float
    jitter_s: float = 0.0
    transmission_s: float | None = None


@dataclass(frozen=True)
class RtaResult:
    """Worst-case response time of one message (Davis et al. 2007, eq. 15)."""

    name: str
    arbitration_id: int
    transmission_s: float
    blocking_s: float
    busy_period_s: float
    instances: int
    response_s: float
    deadline_s: float

    @property
    def schedulable(self) -> bool:
        """True when the worst-case response time meets the deadline."""
        return self.response_s <= self.deadline_s


@dataclass(frozen=True)
class RtaReport:
    """Results of every message, in priority order, and the bus utilisation."""

    bitrate_bps: float
    results: tuple[RtaResult, ...]
    utilisation: float

    @property
    def schedulable(self) -> bool:
        """True when every message meets its deadline."""
        return all(r.schedulable for r in self.results)


def _ns(x_s: float) -> int:
    return round(x_s * 1e9)


def _ceil_div(a: int, b: int) -> int:
    return -(-a // b)


def response_time_analysis(
    messages: Sequence[RtaMessage], bitrate_bps: float = 500_000.0, *, max_iterations: int = 100_000
) -> RtaReport:
    """Worst-case response times by the revised CAN analysis of Davis et al. (2007).

    Parameters
    ----------
    messages:
        The message set; ids must be distinct (the id is the priority).
    bitrate_bps:
        Bus bitrate.
    max_iterations:
        Bound on fixed-point iterations; a busy period that does not close (total
        utilisation >= 1) gives an infinite response time.

    Returns
    -------
    RtaReport
        Per message: C_m (worst-case stuffing), blocking B_m, busy period t_m, number of
        instances Q_m, and R_m = max_q (J_m + w_m(q) - q T_m + C_m).
    """
    rate = require_positive("bitrate_bps", bitrate_bps, "bit/s")
    msgs = sorted(messages, key=lambda m: m.arbitration_id)
    ids = [m.arbitration_id for m in msgs]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise ConfigurationError(
            f"arbitration ids must be distinct, got duplicates {[hex(i) for i in dup]}"
        )
    for m in msgs:
        require_int_in_range(f"{m.name}.arbitration_id", m.arbitration_id, 0, 0x7FF)
        require_positive(f"{m.name}.period_s", m.period_s, "s")
        require_positive(f"{m.name}.deadline_s", m.deadline_s, "s")
        require_nonnegative(f"{m.name}.jitter_s", m.jitter_s, "s")
    tau = 1e9 / rate  # bit time in ns (exact for 500 kbit/s: 2000)
    tau_ns = round(tau)
    c = [
        round(worst_case_frame_bits(m.dlc) * tau)
        if m.transmission_s is None
        else _ns(require_positive(f"{m.name}.transmission_s", m.transmission_s, "s"))
        for m in msgs
    ]
    t = [_ns(m.period_s) for m in msgs]
    j = [_ns(m.jitter_s) for m in msgs]
    util = sum(ci / ti for ci, ti in zip(c, t, strict=True))
    results = []
    for i, m in enumerate(msgs):
        b = max(c[i + 1 :], default=0)
        hep_util = sum(c[k] / t[k] for k in range(i + 1))
        inf = math.inf
        busy: float = inf
        q_count = 0
        response: float = inf
        if hep_util < 1.0:
            tb = c[i]
            for _ in range(max_iterations):
                nxt = b + sum(_ceil_div(tb + j[k], t[k]) * c[k] for k in range(i + 1))
                if nxt == tb:
                    break
                tb = nxt
            else:
                tb = -1
            if tb >= 0:
                busy = tb / 1e9
                q_count = _ceil_div(tb + j[i], t[i])
                worst = 0
                w = b
                for q in range(q_count):
                    w = max(w, b + q * c[i])
                    for _ in range(max_iterations):
                        nxt = b + q * c[i] + sum(
                            _ceil_div(w + j[k] + tau_ns, t[k]) * c[k] for k in range(i)
                        )
                        if nxt == w:
                            break
                        w = nxt
                    worst = max(worst, j[i] + w - q * t[i] + c[i])
                response = worst / 1e9
        results.append(
            RtaResult(
                name=m.name,
                arbitration_id=m.arbitration_id,
                transmission_s=c[i] / 1e9,
                blocking_s=b / 1e9,
                busy_period_s=busy,
                instances=q_count,
                response_s=response,
                deadline_s=m.deadline_s,
            )
        )
    return RtaReport(bitrate_bps=rate, results=tuple(results), utilisation=util)
