"""The time-triggered schedule: which frames go in which control cycle.

Every cycle the coordinator sends SYNC and CMD_1..n and every node its STATUS_n;
COND_n goes every ``cond_every`` cycles and HEARTBEAT_n every ``heartbeat_every``
cycles, each at its cycle offset (heartbeats by default half a period after the
condition data, so the two bursts do not share a cycle). EMCY_n is event-triggered:
the analysis treats it as sporadic with one frame per cycle at most.

Cycle ``c`` is the one opened by the SYNC frame with ``cycle == c`` (the first is 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ftcnet.checks import require_int_in_range, require_nonnegative, require_positive
from ftcnet.errors import ConfigurationError
from ftcnet.fieldbus.database import message_specs
from ftcnet.fieldbus.timing import (
    RtaMessage,
    RtaReport,
    frame_bits,
    response_time_analysis,
    worst_case_frame_bits,
)

__all__ = ["Schedule", "ScheduleLoad", "ScheduledMessage"]

#: Base identifiers (docs/design.md §5); node n adds n.
BASE_IDS: dict[str, int] = {
    "SYNC": 0x080,
    "EMCY": 0x080,
    "CMD": 0x100,
    "STATUS": 0x180,
    "COND": 0x200,
    "HEARTBEAT": 0x700,
}


@dataclass(frozen=True)
class ScheduledMessage:
    """One message of the schedule.

    Attributes
    ----------
    name : str
        DBC-style name (``STATUS_2``).
    base : str
        Base name (``STATUS``).
    node : int or None
        The node (None for SYNC).
    arbitration_id, dlc : int
        Identifier and payload bytes.
    sender : str
        ``"coordinator"`` or ``"node n"``.
    every : int
        Cycles between frames; 0 for the event-triggered EMCY.
    offset : int
        Cycle offset: sent in cycle c when ``c % every == offset``.
    """

    name: str
    base: str
    node: int | None
    arbitration_id: int
    dlc: int
    sender: str
    every: int
    offset: int

    def due(self, cycle: int) -> bool:
        """True when this message is sent in ``cycle``.

        Parameters
        ----------
        cycle : int
            The cycle's number (0 the first).

        Returns
        -------
        bool
            ``every > 0`` and ``cycle % every == offset``.
        """
        return self.every > 0 and cycle % self.every == self.offset


@dataclass(frozen=True)
class ScheduleLoad:
    """Bus load over one hyperperiod of the schedule.

    ``mean_pct`` and ``peak_pct`` are busy time over cycle time in percent;
    ``peak_cycle`` is the first cycle (within the hyperperiod) with the peak.
    """

    bitrate_bps: float
    mean_pct: float
    peak_pct: float
    peak_cycle: int
    per_cycle_pct: tuple[float, ...]


class Schedule:
    """A time-triggered schedule of the fieldbus.

    Parameters
    ----------
    messages : tuple[ScheduledMessage, ...]
        The scheduled messages.
    period_s : float
        Control period (cycle length).
    n_nodes : int
        Number of smart actuators.
    """

    def __init__(
        self, messages: tuple[ScheduledMessage, ...], period_s: float, n_nodes: int
    ) -> None:
        self.period_s = require_positive("period_s", period_s, "s")
        self.n_nodes = require_int_in_range("n_nodes", n_nodes, 1, 127)
        self.messages = tuple(sorted(messages, key=lambda m: m.arbitration_id))
        ids = [m.arbitration_id for m in self.messages]
        if len(set(ids)) != len(ids):
            raise ConfigurationError(f"schedule ids must be distinct, got {ids}")
        self._by_key = {(m.base, m.node): m for m in self.messages}
        self._cyclic = tuple(m for m in self.messages if m.every > 0)

    @classmethod
    def default(
        cls,
        n_nodes: int = 3,
        period_s: float = 0.01,
        cond_every: int = 10,
        heartbeat_every: int = 10,
        *,
        cond_offset: int = 0,
        heartbeat_offset: int | None = None,
        dbc_path: str | Path | None = None,
        secoc: bool = False,
    ) -> Schedule:
        """The schedule of docs/design.md §5 for ``n_nodes`` actuators.

        Parameters
        ----------
        n_nodes : int
            Number of smart actuators, 1..127 (the DBC defines nodes 1..3; larger
            schedules can be analysed but not encoded).
        period_s : float
            Control period; SYNC, CMD and STATUS go every cycle.
        cond_every, heartbeat_every : int
            Cycles between COND frames and between HEARTBEAT frames (10 = 100 ms).
        cond_offset : int
            Cycle offset of the COND frames.
        heartbeat_offset : int or None
            Cycle offset of the HEARTBEAT frames; None: ``heartbeat_every // 2``.
        dbc_path : str | Path | None
            DBC for the payload lengths; the package's by default.
        secoc : bool
            Add each message's SecOC cryptographic PDU (``SEC<name>``, its id + 0x10,
            sent right after it: docs/design.md §20).
        """
        n = require_int_in_range("n_nodes", n_nodes, 1, 127)
        require_positive("period_s", period_s, "s")
        ce = require_int_in_range("cond_every", cond_every, 1, 1_000_000)
        he = require_int_in_range("heartbeat_every", heartbeat_every, 1, 1_000_000)
        co = require_int_in_range("cond_offset", cond_offset, 0, ce - 1)
        ho = he // 2 if heartbeat_offset is None else heartbeat_offset
        ho = require_int_in_range("heartbeat_offset", ho, 0, he - 1)
        dlc = {s.base: s.dlc for s in reversed(message_specs(dbc_path))}
        msgs = [ScheduledMessage("SYNC", "SYNC", None, BASE_IDS["SYNC"], dlc["SYNC"],
                                 "coordinator", 1, 0)]
        for i in range(1, n + 1):
            node = f"node {i}"
            msgs += [
                ScheduledMessage(f"EMCY_{i}", "EMCY", i, BASE_IDS["EMCY"] + i, dlc["EMCY"],
                                 node, 0, 0),
                ScheduledMessage(f"CMD_{i}", "CMD", i, BASE_IDS["CMD"] + i, dlc["CMD"],
                                 "coordinator", 1, 0),
                ScheduledMessage(f"STATUS_{i}", "STATUS", i, BASE_IDS["STATUS"] + i,
                                 dlc["STATUS"], node, 1, 0),
                ScheduledMessage(f"COND_{i}", "COND", i, BASE_IDS["COND"] + i, dlc["COND"],
                                 node, ce, co),
                ScheduledMessage(f"HEARTBEAT_{i}", "HEARTBEAT", i, BASE_IDS["HEARTBEAT"] + i,
                                 dlc["HEARTBEAT"], node, he, ho),
            ]
        if secoc:
            from ftcnet.fieldbus.secoc import SEC_DLC, SEC_ID_OFFSET

            msgs += [ScheduledMessage(f"SEC{m.name}", f"SEC{m.base}", m.node,
                                      m.arbitration_id + SEC_ID_OFFSET, SEC_DLC, m.sender,
                                      m.every, m.offset) for m in msgs]
            msgs.sort(key=lambda m: m.arbitration_id)
        return cls(tuple(msgs), period_s, n)

    # --- queries --------------------------------------------------------------------
    def message(self, base: str, node: int | None = None) -> ScheduledMessage:
        """The scheduled message ``base`` of ``node``.

        Parameters
        ----------
        base : str
            The message's base name (``"STATUS"``).
        node : int | None, optional
            The node, 1-based; None (the default) for a broadcast message.

        Returns
        -------
        ScheduledMessage
            The message.

        Raises
        ------
        ConfigurationError
            The schedule has no such message.
        """
        m = self._by_key.get((base, node))
        if m is None:
            raise ConfigurationError(
                f"message must be in the schedule, got {base!r} for node {node!r}"
            )
        return m

    def is_due(self, base: str, cycle: int, node: int | None = None) -> bool:
        """True when ``base`` (of ``node``) is sent in ``cycle``.

        Per-node messages have the same cycle for every node, so ``node`` may be
        omitted for them.

        Parameters
        ----------
        base : str
            The message's base name.
        cycle : int
            The cycle's number (0 the first).
        node : int | None, optional
            The node, 1-based; None (the default): the broadcast SYNC, or node 1.

        Returns
        -------
        bool
            Whether it is sent in ``cycle``.

        Raises
        ------
        ConfigurationError
            The schedule has no such message.
        """
        if node is None and base != "SYNC":
            node = 1
        return self.message(base, node).due(cycle)

    def due(self, cycle: int) -> tuple[ScheduledMessage, ...]:
        """The cyclic messages of ``cycle``, in arbitration order.

        Parameters
        ----------
        cycle : int
            The cycle's number (0 the first).

        Returns
        -------
        tuple[ScheduledMessage, ...]
            The messages.
        """
        return tuple(m for m in self._cyclic if m.due(cycle))

    @property
    def hyperperiod_cycles(self) -> int:
        """Cycles after which the pattern repeats (lcm of the periods)."""
        return math.lcm(*(m.every for m in self._cyclic))

    # --- timing ---------------------------------------------------------------------
    def cycle_bits(self, cycle: int, *, worst_case: bool = True) -> int:
        """Bits the frames of ``cycle`` occupy: worst-case stuffing, or no stuffing.

        Parameters
        ----------
        cycle : int
            The cycle's number (0 the first).
        worst_case : bool, optional
            Count worst-case stuffing (the default, True), or none.

        Returns
        -------
        int
            The bits, the 3-bit interframe space of each frame included.
        """
        if worst_case:
            return sum(worst_case_frame_bits(m.dlc) for m in self.due(cycle))
        return sum(frame_bits(m.dlc) for m in self.due(cycle))

    def load(self, bitrate_bps: float = 500_000.0, *, worst_case: bool = True) -> ScheduleLoad:
        """Bus load per cycle over one hyperperiod (worst-case stuffing by default).

        Parameters
        ----------
        bitrate_bps : float, optional
            The bit rate, bit/s, > 0 (default 500 000).
        worst_case : bool, optional
            Count worst-case stuffing (the default, True), or none.

        Returns
        -------
        ScheduleLoad
            The mean and peak load, %, the peak's cycle and the load of each cycle.

        Raises
        ------
        ParameterError
            ``bitrate_bps`` is not finite and > 0.
        """
        rate = require_positive("bitrate_bps", bitrate_bps, "bit/s")
        per = []
        for c in range(self.hyperperiod_cycles):
            bits = self.cycle_bits(c, worst_case=worst_case)
            per.append(100.0 * bits / rate / self.period_s)
        peak = max(per)
        return ScheduleLoad(rate, sum(per) / len(per), peak, per.index(peak), tuple(per))

    def rta_messages(
        self, *, node_jitter_s: float = 0.0, deadline_s: float | None = None
    ) -> list[RtaMessage]:
        """The schedule as a message set for the response-time analysis.

        Cyclic messages have period ``every * period_s``; EMCY one period (at most
        one per cycle). Every deadline is one control period unless ``deadline_s``
        is given (a frame must arrive within the cycle it was queued in). Frames the
        nodes send get release jitter ``node_jitter_s`` (their computation time
        after SYNC).

        Parameters
        ----------
        node_jitter_s : float, optional
            The release jitter of the nodes' frames, s, >= 0 (default 0.0).
        deadline_s : float | None, optional
            Every message's deadline, s, > 0; None (the default) is one control period.

        Returns
        -------
        list[RtaMessage]
            One per message of the schedule, in its order.

        Raises
        ------
        ParameterError
            ``node_jitter_s`` or ``deadline_s`` out of its range.
        """
        jit = require_nonnegative("node_jitter_s", node_jitter_s, "s")
        d = self.period_s if deadline_s is None else require_positive(
            "deadline_s", deadline_s, "s"
        )
        return [
            RtaMessage(
                name=m.name,
                arbitration_id=m.arbitration_id,
                dlc=m.dlc,
                period_s=max(m.every, 1) * self.period_s,
                deadline_s=d,
                jitter_s=jit if m.sender != "coordinator" else 0.0,
            )
            for m in self.messages
        ]

    def analyze(
        self,
        bitrate_bps: float = 500_000.0,
        *,
        node_jitter_s: float = 0.0,
        deadline_s: float | None = None,
    ) -> RtaReport:
        """Worst-case response times of every message (Davis et al. 2007).

        Parameters
        ----------
        bitrate_bps : float, optional
            The bit rate, bit/s, > 0 (default 500 000).
        node_jitter_s : float, optional
            The release jitter of the nodes' frames, s, >= 0 (default 0.0).
        deadline_s : float | None, optional
            Every message's deadline, s, > 0; None (the default) is one control period.

        Returns
        -------
        RtaReport
            The response time of each message, in priority order, and the bus utilisation.

        Raises
        ------
        ParameterError
            An argument out of its range.
        """
        return response_time_analysis(
            self.rta_messages(node_jitter_s=node_jitter_s, deadline_s=deadline_s),
            bitrate_bps,
        )
