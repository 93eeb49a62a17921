"""CAN frame timing and worst-case response-time analysis.

Frame lengths of CAN 2.0A (ISO 11898-1) as Davis, Burns, Bril and Lukkien (2007),
"Controller Area Network (CAN) schedulability analysis: Refuted, revisited and
revised", Real-Time Systems 35:239-272, count them: :func:`frame_bits` unstuffed,
:func:`worst_case_frame_bits` with the worst-case stuff bits of their eq. (3),
:func:`stuffed_frame_bits` an actual frame's bits counted exactly (table driven,
:mod:`ftcnet.fieldbus.bitstuffing`); :func:`bit_time_s`. :func:`response_time_analysis`
(:class:`RtaMessage`, :class:`RtaResult`, :class:`RtaReport`) is the revised analysis of
Davis et al. (2007) §4, eqs. (12)-(15): non-preemptive fixed priority (lower id first)
with blocking by the longest lower-priority frame, the busy period, and every
instance in it, in integer nanoseconds so the ceiling functions are exact. The bit
counts: docs/design.md §5.1.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ftcnet.checks import require_int_in_range, require_nonnegative, require_positive
from ftcnet.errors import ConfigurationError
from ftcnet.fieldbus._generated_stuffing import BY_DLC
from ftcnet.fieldbus.bitstuffing import crc15_can
from ftcnet.fieldbus.bitstuffing import stuffed_frame_bits_loop as _stuffed_frame_bits_loop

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
    """Duration of one bit in seconds.

    Parameters
    ----------
    bitrate_bps : float
        The bit rate, bit/s, > 0.

    Returns
    -------
    float
        ``1 / bitrate_bps``, s.

    Raises
    ------
    ParameterError
        ``bitrate_bps`` is not finite and > 0.
    """
    return 1.0 / require_positive("bitrate_bps", bitrate_bps, "bit/s")


def frame_bits(dlc: int) -> int:
    """Bits of a standard data frame before stuffing: ``47 + 8 dlc`` (111 for 8 bytes).

    Parameters
    ----------
    dlc : int
        The number of data bytes, 0 .. 8.

    Returns
    -------
    int
        The bits.

    Raises
    ------
    ParameterError
        ``dlc`` is not an int in 0 .. 8.
    """
    dlc = require_int_in_range("dlc", dlc, 0, 8)
    return STUFFED_OVERHEAD_BITS + 8 * dlc + UNSTUFFED_TAIL_BITS


def worst_case_frame_bits(dlc: int) -> int:
    """Bits of a standard data frame with worst-case stuffing (Davis et al. eq. 3).

    ``34 + 8 s + 13 + floor((34 + 8 s - 1) / 4)``: 135 for 8 bytes, 55 for none.

    Parameters
    ----------
    dlc : int
        The number of data bytes ``s``, 0 .. 8.

    Returns
    -------
    int
        The bits.

    Raises
    ------
    ParameterError
        ``dlc`` is not an int in 0 .. 8.
    """
    dlc = require_int_in_range("dlc", dlc, 0, 8)
    g = STUFFED_OVERHEAD_BITS + 8 * dlc
    return g + UNSTUFFED_TAIL_BITS + (g - 1) // 4


#: The exact counter of each DLC: ``STUFFED_BITS_BY_DLC[len(data)](id, data)`` is
#: ``stuffed_frame_bits(id, data)`` without the length dispatch (the buses' hot path).
STUFFED_BITS_BY_DLC = BY_DLC


def stuffed_frame_bits(arbitration_id: int, data: bytes | bytearray) -> int:
    """Exact bit length of a standard data frame on the wire, stuff bits included.

    Includes the 3-bit interframe space (as the worst-case formula does), so back to
    back frames each take exactly this many bit times.

    Parameters
    ----------
    arbitration_id : int
        The 11-bit arbitration id, 0 .. 0x7FF.
    data : bytes | bytearray
        The data bytes (0 .. 8; more are counted by the byte loop).

    Returns
    -------
    int
        The bits.
    """
    try:
        count = STUFFED_BITS_BY_DLC[len(data)]
    except IndexError:  # more than 8 bytes: no unrolled counter, the loop as before
        return _stuffed_frame_bits_loop(arbitration_id, data)
    return count(arbitration_id, data)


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
    messages : Sequence[RtaMessage]
        The message set; ids must be distinct (the id is the priority).
    bitrate_bps : float
        Bus bitrate.
    max_iterations : int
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
