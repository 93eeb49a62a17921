"""The events of a run as lines a person can follow: repeated events grouped.

The receding-horizon strategy logs one ``reconfiguration`` every evaluation period
while a diagnosis stands (470 in ``paper_fault_paper``); printed one per line they
bury the onsets and diagnoses. :func:`event_lines` prints a run of three or more
consecutive events of the same kind, node, class and action as one line with their
count, time span and the range of every filter constant that changed::

    230 retunings of node 1 LOSS_OF_EFFECTIVENESS 32.71-89.96 s: eps2 0.2-8.0 s, ...

and every other event on its own line with its main data (the deviation at a
detection, the node's fault code at a diagnosis, the eps of a single retuning).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

__all__ = ["event_lines"]

#: Runs shorter than this are printed event by event.
GROUP_MIN = 3

_PLURAL = {
    ("reconfiguration", "retune"): "retunings",
    ("reconfiguration", "hold"): "holds",
    ("alarm", None): "alarms",
    ("diagnosis", None): "diagnoses",
    ("detection", None): "detections",
    ("recovery", None): "recoveries",
    ("safe_stop", None): "safe stops",
}


def _get(e: Any, name: str) -> Any:
    if isinstance(e, Mapping):
        return e.get(name)
    return getattr(e, name, None)


def _fault_class(e: Any) -> str | None:
    fc = _get(e, "fault_class")
    if fc is None:
        return None
    name = getattr(fc, "name", None)
    if isinstance(name, str):
        return name
    if isinstance(fc, int):
        from ftcnet.fieldbus.enums import FaultClass

        try:
            return FaultClass(fc).name
        except ValueError:
            return str(fc)
    return str(fc)


def _key(e: Any) -> tuple[Any, ...]:
    data = _get(e, "data") or {}
    return (_get(e, "kind"), _get(e, "node") or None, _fault_class(e), data.get("action"))


def _who(e: Any) -> str:
    node = _get(e, "node")
    fc = _fault_class(e)
    return (f" node {node}" if node else "") + (f" {fc}" if fc else "")


def _eps_ranges(group: Sequence[Any]) -> str:
    rows = [list(d["eps_s"]) for d in ((_get(e, "data") or {}) for e in group)
            if isinstance(d.get("eps_s"), list | tuple)]
    if not rows or len({len(r) for r in rows}) != 1:
        return ""
    parts = []
    for i in range(len(rows[0])):
        vals = [float(r[i]) for r in rows if r[i] is not None and r[i] == r[i]]
        if vals and max(vals) > min(vals):
            parts.append(f"eps{i + 1} {min(vals):.1f}-{max(vals):.1f} s")
    if not parts:
        return "eps " + ", ".join(_eps(v) for v in rows[0]) + " s"
    return ", ".join(parts)


def _eps(v: Any) -> str:
    """One eps of a reconfiguration event: ``"-"`` where not known (None, NaN)."""
    if v is None:
        return "-"
    x = float(v)
    return f"{x:.3g}" if x == x else "-"


def _detail(e: Any) -> str:
    d = _get(e, "data") or {}
    kind = _get(e, "kind")
    out = []
    if kind == "fault_onset" and d.get("label"):
        out.append(str(d["label"]) + (f" ({d['kind']})" if d.get("kind") else ""))
    if kind == "diagnosis":
        out.append("the node's own diagnosis (EMCY)")
    if kind == "detection" and d.get("deviation_mm") is not None:
        out.append(f"deviation {float(d['deviation_mm']):.1f} mm")
    if kind in ("reconfiguration",) and d.get("action"):
        out.append(str(d["action"]))
        if isinstance(d.get("eps_s"), list | tuple):
            # a node whose eps is not known yet (no COND so far: NaN, None in JSON)
            out.append("eps " + ", ".join(_eps(v) for v in d["eps_s"]) + " s")
    if kind == "alarm" and d.get("reason"):
        out.append(str(d["reason"]))
    if kind == "isolation" and d.get("evidence"):
        out.append(f"from {d['evidence']}")
    return (": " + ", ".join(out)) if out else ""


def event_lines(events: Iterable[Any], *, indent: str = "  ") -> list[str]:
    """Lines for the events of a run, repeated ones grouped (module docstring).

    Parameters
    ----------
    events : iterable of EventRecord or dict
        The run's events in time order (``Result.events``, or their ``to_dict()``).
    indent : str
        Put before every line.

    Returns
    -------
    list[str]
        One line per event (or per group of events).
    """
    evs = list(events)
    lines: list[str] = []
    i = 0
    while i < len(evs):
        j = i + 1
        while j < len(evs) and _key(evs[j]) == _key(evs[i]):
            j += 1
        group = evs[i:j]
        first = group[0]
        if len(group) >= GROUP_MIN:
            kind, _, _, action = _key(first)
            noun = _PLURAL.get((kind, action)) or _PLURAL.get((kind, None)) or f"{kind} events"
            t0, t1 = float(_get(first, "t_s")), float(_get(group[-1], "t_s"))
            eps = _eps_ranges(group) if kind == "reconfiguration" else ""
            lines.append(
                f"{indent}{t0:8.2f} s  {len(group)} {noun}{_who(first)} "
                f"{t0:.2f}-{t1:.2f} s" + (f": {eps}" if eps else "")
            )
        else:
            for e in group:
                lines.append(
                    f"{indent}{float(_get(e, 't_s')):8.2f} s  {_get(e, 'kind')}{_who(e)}"
                    f"{_detail(e)}"
                )
        i = j
    return lines
