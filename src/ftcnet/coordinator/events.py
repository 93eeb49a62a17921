"""The coordinator's time-stamped event log.

Every decision of the control coordinator is recorded as an :class:`Event`: when the
synchronisation monitor detects a deviation, which node it isolates and how it
classifies the fault, each reconfiguration iteration with the filter constants in use,
the recovery, safe stops and alarms. The engine adds the scenario's fault onsets
(``kind="fault_onset"``) to the same log so that metrics can score detection delay and
isolation correctness (:mod:`ftcnet.analysis.metrics`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from ftcnet.errors import ParameterError

__all__ = ["Event", "EventKind", "EventLog"]


class EventKind(StrEnum):
    """The kinds of event the coordinator and the engine record."""

    FAULT_ONSET = "fault_onset"
    """A fault of the scenario starts (added by the engine, for scoring)."""
    DETECTION = "detection"
    """The synchronisation monitor found max |y_i - y_j| > delta (Fig. 7 step 2)."""
    ISOLATION = "isolation"
    """The faulty node was isolated from the condition data (Fig. 7 step 3)."""
    CLASSIFICATION = "classification"
    """The fault of the isolated node was classified (Fig. 7 step 3)."""
    RECONFIGURATION = "reconfiguration"
    """A response was commanded: a retuning iteration, or the hold of lock-in-place."""
    RECOVERY = "recovery"
    """The deviation came back below delta and stayed there."""
    SAFE_STOP = "safe_stop"
    """The healthy actuators were commanded to stop."""
    ALARM = "alarm"
    """Something needs an operator: total failure, exhausted iterations, a silent node."""
    DIAGNOSIS = "diagnosis"
    """A node's EMCY announced a new class: the node's own diagnosis (HEALTHY when it
    clears), with ``fault_code`` and ``node_state``."""


@dataclass(frozen=True, slots=True)
class Event:
    """One entry of the log.

    Attributes
    ----------
    t_s : float
        Simulated time of the event, in seconds.
    kind : str
        What happened (an :class:`EventKind` value; plain strings are accepted too).
    node : int
        The node concerned, 1-based; 0 when the event concerns the whole system.
    fault_class : int | None
        The fault class (``ftcnet.fieldbus.enums.FaultClass`` value) concerned, or
        ``None``.
    data : Mapping[str, Any]
        Further facts: deviation in mm, filter constants, iteration, evidence, reason.
    """

    t_s: float
    kind: str
    node: int = 0
    fault_class: int | None = None
    data: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-ready dict: ``t_s``, ``kind``, ``node``, ``fault_class``, ``data``.

        ``fault_class`` is the enum's name (``"LOSS_OF_EFFECTIVENESS"``) when it is an
        enum, its integer value otherwise, ``None`` when absent.
        """
        fc: str | int | None
        if self.fault_class is None:
            fc = None
        else:
            fc = getattr(self.fault_class, "name", None) or int(self.fault_class)
        return {
            "t_s": float(self.t_s),
            "kind": str(self.kind),
            "node": int(self.node),
            "fault_class": fc,
            "data": _jsonable(self.data),
        }


def _jsonable(value: Any) -> Any:
    """Turn tuples, numpy scalars and enums in ``value`` into JSON-ready types."""
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    name = getattr(value, "name", None)
    if isinstance(name, str) and hasattr(value, "value"):
        return name
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float) or hasattr(value, "__float__"):
        v = float(value)
        return v if math.isfinite(v) else None
    return str(value)


class EventLog(list[Event]):
    """A list of :class:`Event` with the few queries the metrics and reports need.

    It is a plain ``list`` so the engine can ``append`` fault onsets to it.
    """

    def record(
        self,
        t_s: float,
        kind: str,
        node: int = 0,
        fault_class: int | None = None,
        **data: Any,
    ) -> Event:
        """Append a new event and return it.

        Parameters
        ----------
        t_s : float
            The event's time, s, finite.
        kind : str
            Its kind (an :class:`EventKind` value).
        node : int, optional
            The node it concerns, 1-based; 0 (the default) for none or all.
        fault_class : int | None, optional
            The fault class it concerns; None (the default) for none.
        **data : Any
            The event's other fields (``reason``, ``length_mm``, ...).

        Returns
        -------
        Event
            The event appended.

        Raises
        ------
        ParameterError
            ``t_s`` is not finite.
        """
        if not math.isfinite(t_s):
            raise ParameterError(f"t_s must be a finite time in s, got {t_s!r}")
        ev = Event(float(t_s), str(kind), int(node), fault_class, data)
        self.append(ev)
        return ev

    def of_kind(self, *kinds: str) -> list[Event]:
        """Return the events whose kind is one of ``kinds``, in log order.

        Parameters
        ----------
        *kinds : str
            The kinds wanted.

        Returns
        -------
        list[Event]
            The events of those kinds.
        """
        wanted = {str(k) for k in kinds}
        return [e for e in self if str(e.kind) in wanted]

    def first(self, kind: str, after_s: float = -math.inf) -> Event | None:
        """Return the first event of ``kind`` at or after ``after_s``, or ``None``.

        Parameters
        ----------
        kind : str
            The kind wanted.
        after_s : float, optional
            The earliest time, s (default ``-inf``).

        Returns
        -------
        Event | None
            The event, or None.
        """
        for e in self:
            if str(e.kind) == str(kind) and e.t_s >= after_s:
                return e
        return None

    def to_dicts(self) -> list[dict[str, Any]]:
        """Return every event as a JSON-ready dict, sorted by time (stable)."""
        return [e.to_dict() for e in sorted(self, key=lambda e: e.t_s)]

    @classmethod
    def from_events(cls, events: Iterable[Event]) -> EventLog:
        """Build a log from any iterable of events.

        Parameters
        ----------
        events : Iterable[Event]
            The events, in log order.

        Returns
        -------
        EventLog
            The log.
        """
        return cls(events)
