"""Performance metrics of a synchronised multi-actuator run.

Pure functions on arrays (and on the event log), in the units of their inputs (rope
lengths in mm and times in s give J in mm, IAE in mm s): :func:`deviation_mm` (the
per-sample spread max_i y_i - min_i y_i), :func:`sync_index_mm` (J of eq. (29), the mean
spread over a window), :func:`max_deviation_mm`, :func:`tracking_iae`,
:func:`time_to_resync_s` (how long after a fault until the spread stays below delta),
:func:`detection_scores` and :func:`false_detections` (detection delay and isolation
correctness from an event log: a fault counts as detected at the earlier of the
coordinator's detection and a node's own diagnosis, and the score says which;
:class:`DetectionScore`), :func:`change_pct`, and :func:`gain_changes`,
:func:`time_at_bound_pct`, :func:`total_variation` (how smooth the gains and the
voltages are). Windows (:func:`window_mask`) are half-open, ``start_s <= t < end_s``,
as Table 2's are read; ``None`` leaves that side open.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftcnet.errors import ParameterError
from ftcnet.strategy import DELTA_MM

__all__ = [
    "DetectionScore",
    "change_pct",
    "detection_scores",
    "deviation_mm",
    "false_detections",
    "gain_changes",
    "max_deviation_mm",
    "sync_index_mm",
    "time_at_bound_pct",
    "time_to_resync_s",
    "total_variation",
    "tracking_iae",
    "window_mask",
]


def _outputs(y: ArrayLike, name: str = "y_mm") -> NDArray[np.float64]:
    arr = np.asarray(y, dtype=float)
    if arr.ndim != 2 or arr.shape[1] < 1:
        raise ParameterError(
            f"{name} must be a 2-D array (samples, outputs), got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite, got {int(np.sum(~np.isfinite(arr)))} "
                             "non-finite values")
    return arr


def _times(t: ArrayLike, n: int, name: str = "t_s") -> NDArray[np.float64]:
    arr = np.asarray(t, dtype=float)
    if arr.ndim != 1 or arr.shape[0] != n:
        raise ParameterError(f"{name} must be a 1-D array of {n} times, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite")
    if n > 1 and np.any(np.diff(arr) <= 0.0):
        raise ParameterError(f"{name} must be strictly increasing")
    return arr


def window_mask(
    t_s: ArrayLike, start_s: float | None = None, end_s: float | None = None
) -> NDArray[np.bool_]:
    """Boolean mask of the samples with ``start_s <= t < end_s``.

    Parameters
    ----------
    t_s : ArrayLike
        Sample times, s (1-D, strictly increasing).
    start_s, end_s : float | None
        Window bounds, s; ``None`` leaves that side open. ``end_s`` must exceed
        ``start_s``.
    """
    t = np.asarray(t_s, dtype=float)
    if t.ndim != 1:
        raise ParameterError(f"t_s must be a 1-D array of times, got shape {t.shape}")
    t = _times(t, t.shape[0])
    if start_s is not None and end_s is not None and not end_s > start_s:
        raise ParameterError(
            f"end_s must be > start_s, got start_s={start_s!r}, end_s={end_s!r}"
        )
    mask = np.ones(t.shape[0], dtype=bool)
    if start_s is not None:
        mask &= t >= start_s
    if end_s is not None:
        mask &= t < end_s
    return mask


def _windowed(
    y_mm: ArrayLike, t_s: ArrayLike | None, start_s: float | None, end_s: float | None
) -> NDArray[np.float64]:
    y = _outputs(y_mm)
    if t_s is None:
        if start_s is not None or end_s is not None:
            raise ParameterError("t_s is required when start_s or end_s is given")
        sel = y
    else:
        sel = y[window_mask(_times(t_s, y.shape[0]), start_s, end_s)]
    if sel.shape[0] == 0:
        raise ParameterError(
            f"the window [{start_s}, {end_s}) s holds no samples"
        )
    return sel


def deviation_mm(y_mm: ArrayLike) -> NDArray[np.float64]:
    """Per-sample spread of the outputs, max_i y_i - min_i y_i.

    Parameters
    ----------
    y_mm : ArrayLike
        Outputs, shape (samples, outputs), mm.

    Returns
    -------
    ndarray
        Shape (samples,), mm; the left side of (25) maximised over the pairs i, j.
    """
    y = _outputs(y_mm)
    return np.asarray(y.max(axis=1) - y.min(axis=1), dtype=float)


def sync_index_mm(
    y_mm: ArrayLike,
    t_s: ArrayLike | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
) -> float:
    """J of eq. (29): the mean over the window's samples of |y_f(i) - y_s(i)|.

    Parameters
    ----------
    y_mm : ArrayLike
        Outputs (rope lengths), shape (samples, outputs), mm.
    t_s : ArrayLike | None
        Sample times, s; needed only with a window.
    start_s, end_s : float | None
        The window, ``start_s <= t < end_s``.

    Returns
    -------
    float
        J in mm.
    """
    sel = _windowed(y_mm, t_s, start_s, end_s)
    return float(np.mean(sel.max(axis=1) - sel.min(axis=1)))


def gain_changes(
    eps_s: ArrayLike,
    t_s: ArrayLike | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
) -> int:
    """How many times the gains change in a window: samples whose eps differs from the
    previous sample's, summed over the columns.

    Parameters
    ----------
    eps_s : array_like
        Filter constants, shape (samples, nodes), s.
    t_s : array_like, optional
        Sample times, s; needed only with a window.
    start_s, end_s : float, optional
        The window, ``start_s <= t < end_s``.
    """
    sel = _windowed(eps_s, t_s, start_s, end_s)
    if sel.shape[0] < 2:
        return 0
    return int(np.count_nonzero(np.diff(sel, axis=0)))


def time_at_bound_pct(
    eps_s: ArrayLike,
    lower_s: ArrayLike,
    upper_s: ArrayLike,
    t_s: ArrayLike | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
    rel: float = 1e-3,
) -> float:
    """Share of the samples (over every column) whose eps sits at a bound of its
    admissible interval (within ``rel`` of it), in percent.

    Parameters
    ----------
    eps_s : array_like
        Filter constants, shape (samples, nodes), s.
    lower_s, upper_s : array_like
        Each column's admissible interval, s (scalars or one value per column).
    t_s : ArrayLike | None
        As :func:`gain_changes`.
    start_s, end_s : float | None
        As :func:`gain_changes`.
    rel : float
        Relative tolerance of "at the bound".
    """
    sel = _windowed(eps_s, t_s, start_s, end_s)
    lo = np.broadcast_to(np.asarray(lower_s, dtype=float), sel.shape[1:])
    hi = np.broadcast_to(np.asarray(upper_s, dtype=float), sel.shape[1:])
    at = (sel <= lo * (1.0 + rel)) | (sel >= hi * (1.0 - rel))
    return float(100.0 * np.mean(at))


def total_variation(
    u: ArrayLike,
    t_s: ArrayLike | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
) -> float:
    """Total variation sum_k |u[k+1] - u[k]| in a window, summed over the columns (a
    control voltage's in V).

    Parameters
    ----------
    u : ArrayLike
        Samples, shape (samples, columns), finite.
    t_s : ArrayLike | None, optional
        Sample times, s; needed only with a window (default None).
    start_s, end_s : float | None, optional
        The window, ``start_s <= t < end_s``, s (default None: unbounded).

    Returns
    -------
    float
        The total variation, in the unit of ``u``; 0.0 for fewer than two samples.

    Raises
    ------
    ParameterError
        ``u`` not 2-D and finite, a window without ``t_s``, or one that holds no sample.
    """
    sel = _windowed(u, t_s, start_s, end_s)
    if sel.shape[0] < 2:
        return 0.0
    return float(np.abs(np.diff(sel, axis=0)).sum())


def max_deviation_mm(
    y_mm: ArrayLike,
    t_s: ArrayLike | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
) -> float:
    """The largest spread max_i y_i - min_i y_i over the window's samples, mm.

    Parameters
    ----------
    y_mm : ArrayLike
        Outputs (rope lengths), shape (samples, outputs), mm, finite.
    t_s : ArrayLike | None, optional
        Sample times, s; needed only with a window (default None).
    start_s, end_s : float | None, optional
        The window, ``start_s <= t < end_s``, s (default None: unbounded).

    Returns
    -------
    float
        The largest spread, mm.

    Raises
    ------
    ParameterError
        ``y_mm`` not 2-D and finite, a window without ``t_s``, or one that holds no
        sample.
    """
    sel = _windowed(y_mm, t_s, start_s, end_s)
    return float(np.max(sel.max(axis=1) - sel.min(axis=1)))


def tracking_iae(
    t_s: ArrayLike,
    r_mm: ArrayLike,
    y_mm: ArrayLike,
    start_s: float | None = None,
    end_s: float | None = None,
) -> NDArray[np.float64]:
    """Integrated absolute tracking error of each output, by the trapezoidal rule.

    Parameters
    ----------
    t_s : ArrayLike
        Sample times, s.
    r_mm : ArrayLike
        References, shape (samples,) (one for all) or (samples, outputs), mm.
    y_mm : ArrayLike
        Outputs, shape (samples, outputs), mm.
    start_s, end_s : float | None
        The window, ``start_s <= t < end_s``; at least two samples must fall in it.

    Returns
    -------
    ndarray
        Shape (outputs,): integral of |r_i - y_i| dt over the window, mm s.
    """
    y = _outputs(y_mm)
    t = _times(t_s, y.shape[0])
    r = np.asarray(r_mm, dtype=float)
    if r.ndim == 1:
        r = r[:, None]
    if r.ndim != 2 or r.shape[0] != y.shape[0] or r.shape[1] not in (1, y.shape[1]):
        raise ParameterError(
            f"r_mm must have shape ({y.shape[0]},) or {y.shape}, got {np.shape(r_mm)}"
        )
    if not np.all(np.isfinite(r)):
        raise ParameterError("r_mm must be finite")
    mask = window_mask(t, start_s, end_s)
    if int(mask.sum()) < 2:
        raise ParameterError(
            f"the window [{start_s}, {end_s}) s must hold at least 2 samples for an "
            f"integral, got {int(mask.sum())}"
        )
    e = np.abs(r[mask] - y[mask])
    tw = t[mask]
    return np.asarray(
        np.sum(0.5 * (e[1:] + e[:-1]) * np.diff(tw)[:, None], axis=0), dtype=float
    )


def time_to_resync_s(
    t_s: ArrayLike,
    y_mm: ArrayLike,
    fault_s: float,
    delta_mm: float = DELTA_MM,
    end_s: float | None = None,
) -> float:
    """Time from a fault until the spread stays below ``delta_mm`` to the window's end.

    The re-synchronisation time is the first sample time t* >= ``fault_s`` such that
    max_i y_i - min_i y_i < ``delta_mm`` at every sample in ``[t*, end_s)``. The result
    is t* - ``fault_s``: 0 when the spread never reached delta after the fault,
    ``inf`` when it is still at or above delta at the window's last sample.

    Parameters
    ----------
    t_s : ArrayLike
        Sample times, s.
    y_mm : ArrayLike
        Outputs, shape (samples, outputs), mm.
    fault_s : float
        Fault onset, s.
    delta_mm : float
        The synchronisation bound of (25), mm (> 0).
    end_s : float | None
        End of the window (exclusive), for instance the next fault's onset; ``None``
        for the end of the record.
    """
    if not (math.isfinite(delta_mm) and delta_mm > 0.0):
        raise ParameterError(f"delta_mm must be > 0 mm, got {delta_mm!r}")
    if not math.isfinite(fault_s):
        raise ParameterError(f"fault_s must be a finite time in s, got {fault_s!r}")
    y = _outputs(y_mm)
    t = _times(t_s, y.shape[0])
    mask = window_mask(t, fault_s, end_s)
    if not mask.any():
        raise ParameterError(f"no samples at or after fault_s={fault_s!r} s")
    tw = t[mask]
    dev = y[mask].max(axis=1) - y[mask].min(axis=1)
    bad = np.flatnonzero(dev >= delta_mm)
    if bad.size == 0:
        return 0.0
    last_bad = int(bad[-1])
    if last_bad == tw.shape[0] - 1:
        return math.inf
    return float(tw[last_bad + 1] - fault_s)


def change_pct(value: float, reference: float) -> float:
    """Relative change of ``value`` against ``reference``, in percent.

    Table 2 of the paper: J = 29.709 against 10.2718 is +189.2 %.

    Parameters
    ----------
    value : float
        The new value.
    reference : float
        The value it is compared with; finite and nonzero.

    Returns
    -------
    float
        ``100 (value - reference) / |reference|``, %.

    Raises
    ------
    ParameterError
        ``reference`` is zero or not finite.
    """
    if not (math.isfinite(reference) and reference != 0.0):
        raise ParameterError(f"reference must be finite and nonzero, got {reference!r}")
    return 100.0 * (float(value) - reference) / abs(reference)


@dataclass(frozen=True, slots=True)
class DetectionScore:
    """How the coordinator and the nodes answered one fault onset.

    Attributes
    ----------
    onset_s : float
        The fault's onset, s.
    node : int
        The faulty node of the scenario (1-based).
    fault_class : int | None
        The scenario's fault class, if the onset event carries one.
    detected_s : float | None
        The earlier of the coordinator's first detection and a node's first diagnosis
        of a fault (a class other than HEALTHY) after the onset (and before the next
        onset), or ``None`` if neither came.
    delay_s : float | None
        ``detected_s - onset_s``, or ``None``.
    isolated_node : int | None
        The node named by the coordinator's first isolation after the onset; without
        one, the node of that first diagnosis (it isolated itself); or ``None``.
    isolation_correct : bool | None
        Whether ``isolated_node == node``; ``None`` when nothing was isolated (a fault
        that never desynchronised the crane nor was diagnosed, or a missed one).
    classified_as : int | None
        The class the coordinator settled on for this fault: that of the last
        classification before the next onset (the coordinator revises a verdict when
        stronger evidence arrives); without coordinator classifications, the class the
        nodes' diagnoses settled on in the same way; ``None`` without either.
    classified_s : float | None
        When that settled class was first logged (the start of the final run of
        verdicts of that class), or ``None``.
    classification_correct : bool | None
        Whether ``classified_as`` equals ``fault_class``; ``None`` when the onset
        carries no class.
    detected_by, isolated_by, classified_by : str | None
        Who gave ``detected_s``, ``isolated_node`` and ``classified_as``:
        ``"coordinator"`` or ``"node"`` (the coordinator wins a tie), ``None`` when
        the value is ``None``.
    diagnosed_s : float | None
        Time of the first node diagnosis of a fault in the interval, or ``None``.
    wrong_isolations : int
        The coordinator's isolations in the interval of a node that no onset so far
        concerns (a healthy node declared faulty; 0 in a clean episode).
    """

    onset_s: float
    node: int
    fault_class: int | None
    detected_s: float | None
    delay_s: float | None
    isolated_node: int | None
    isolation_correct: bool | None
    classified_as: int | None
    classified_s: float | None
    classification_correct: bool | None
    detected_by: str | None = None
    isolated_by: str | None = None
    classified_by: str | None = None
    diagnosed_s: float | None = None
    wrong_isolations: int = 0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the score."""
        return {
            "onset_s": self.onset_s,
            "node": self.node,
            "fault_class": _enum_name(self.fault_class),
            "detected_s": self.detected_s,
            "delay_s": self.delay_s,
            "isolated_node": self.isolated_node,
            "isolation_correct": self.isolation_correct,
            "classified_as": _enum_name(self.classified_as),
            "classified_s": self.classified_s,
            "classification_correct": self.classification_correct,
            "detected_by": self.detected_by,
            "isolated_by": self.isolated_by,
            "classified_by": self.classified_by,
            "diagnosed_s": self.diagnosed_s,
            "wrong_isolations": self.wrong_isolations,
        }


def _enum_name(v: int | None) -> str | int | None:
    if v is None:
        return None
    return getattr(v, "name", None) or int(v)


def _class_key(fc: Any) -> int | None:
    return None if fc is None else int(fc)


def _kind(e: Any) -> str:
    return str(e.kind)


def _is_fault_diagnosis(e: Any) -> bool:
    """A node's diagnosis of a fault: a ``diagnosis`` event whose class is not HEALTHY."""
    return _kind(e) == "diagnosis" and e.fault_class is not None and int(e.fault_class) != 0


def _settled(verdicts: list[Any]) -> Any | None:
    """The first event of the final run of one class among ``verdicts`` (time order)."""
    cls = None
    for e in verdicts:
        if cls is None or _class_key(e.fault_class) != _class_key(cls.fault_class):
            cls = e
    return cls


def detection_scores(
    events: Iterable[Any], onset_kind: str = "fault_onset"
) -> list[DetectionScore]:
    """Score detection delay and isolation for each fault onset in an event log.

    For each event of kind ``onset_kind`` (in time order) the events at or after the
    onset and before the next onset are attributed to it: the first ``detection``, the
    first ``diagnosis`` of a fault by a node (its EMCY: a class other than HEALTHY) and
    the first ``isolation`` of the onset's node (a second fault, isolated inside the
    episode of the first, has no ``detection`` of its own), whichever is earliest, give
    the detection time; the first ``isolation``
    gives the isolated node (the onset's node where the same decision isolated several,
    it among them; else the diagnosing node); the ``classification`` events
    of the onset's node give the settled class (else that node's diagnoses do): what
    the coordinator concluded about another node is not this fault's class (a healthy
    node isolated later in the episode is counted in ``wrong_isolations``).

    Parameters
    ----------
    events : Iterable[Any]
        Objects with ``t_s``, ``kind``, ``node`` and ``fault_class`` attributes
        (:class:`ftcnet.coordinator.Event`).
    onset_kind : str
        The kind of the scenario's onset events.

    Returns
    -------
    list[DetectionScore]
        One per onset, in time order.

    Examples
    --------
    A node that diagnoses itself 2.7 s after the onset, while the crane never
    desynchronises (the local strategy):

    >>> from ftcnet.coordinator import Event
    >>> (s,) = detection_scores([Event(30.0, "fault_onset", 1, 1),
    ...                          Event(32.7, "diagnosis", 1, 1)])
    >>> round(s.delay_s, 3), s.detected_by, s.isolated_node, s.classification_correct
    (2.7, 'node', 1, True)
    """
    evs = sorted(events, key=lambda e: float(e.t_s))
    onsets = [e for e in evs if _kind(e) == onset_kind]
    scores: list[DetectionScore] = []
    for i, on in enumerate(onsets):
        t0 = float(on.t_s)
        t1 = float(onsets[i + 1].t_s) if i + 1 < len(onsets) else math.inf
        inside = [e for e in evs if t0 <= float(e.t_s) < t1]

        def first(kind: str, inside: list[Any] = inside) -> Any | None:
            return next((e for e in inside if _kind(e) == kind), None)

        diagnoses = [e for e in inside if _is_fault_diagnosis(e)]
        diag = diagnoses[0] if diagnoses else None
        det, det_by = first("detection"), "coordinator"
        if diag is not None and (det is None or float(diag.t_s) < float(det.t_s)):
            det, det_by = diag, "node"
        own = next((e for e in inside if _kind(e) == "isolation"
                    and int(e.node) == int(on.node)), None)
        if own is not None and (det is None or float(own.t_s) < float(det.t_s)):
            det, det_by = own, "coordinator"
        iso, iso_by = first("isolation"), "coordinator"
        if iso is not None and own is not None and float(own.t_s) == float(iso.t_s):
            iso = own  # the decision named several faulty nodes, this onset's among them
        if iso is None:
            iso, iso_by = diag, "node"
        node = int(on.node)
        cls, cls_by = _settled([e for e in inside if _kind(e) == "classification"
                                and int(e.node) == node]), "coordinator"
        if cls is None:
            cls, cls_by = _settled([e for e in diagnoses if int(e.node) == node]), "node"
        concerned = {int(o.node) for o in onsets[: i + 1]}
        wrong = sum(1 for e in inside
                    if _kind(e) == "isolation" and int(e.node) not in concerned)
        fc = on.fault_class
        cls_fc = cls.fault_class if cls is not None else None
        scores.append(
            DetectionScore(
                onset_s=t0,
                node=int(on.node),
                fault_class=fc,
                detected_s=float(det.t_s) if det is not None else None,
                delay_s=float(det.t_s) - t0 if det is not None else None,
                isolated_node=int(iso.node) if iso is not None else None,
                isolation_correct=None if iso is None else int(iso.node) == int(on.node),
                classified_as=cls_fc,
                classified_s=float(cls.t_s) if cls is not None else None,
                classification_correct=(
                    None if fc is None else (cls_fc is not None and int(cls_fc) == int(fc))
                ),
                detected_by=det_by if det is not None else None,
                isolated_by=iso_by if iso is not None else None,
                classified_by=cls_by if cls is not None else None,
                diagnosed_s=float(diag.t_s) if diag is not None else None,
                wrong_isolations=wrong,
            )
        )
    return scores


def false_detections(
    events: Iterable[Any], onset_kind: str = "fault_onset"
) -> list[Any]:
    """Detections that no fault explains: those before the first onset.

    Both the coordinator's detections and the nodes' diagnoses of a fault (a
    ``diagnosis`` event whose class is not HEALTHY) count, as they do in
    :func:`detection_scores`. In a fault-free run every one is false. Returns the
    offending events.

    Parameters
    ----------
    events : Iterable[Any]
        The run's events (``kind`` and ``t_s`` each; a diagnosis its ``fault_class``).
    onset_kind : str, optional
        The kind of a fault's onset event (default ``"fault_onset"``).

    Returns
    -------
    list[Any]
        The false detections, in time order.
    """
    evs = sorted(events, key=lambda e: float(e.t_s))
    first_onset = next((float(e.t_s) for e in evs if _kind(e) == onset_kind), math.inf)
    return [
        e for e in evs
        if (_kind(e) == "detection" or _is_fault_diagnosis(e)) and float(e.t_s) < first_onset
    ]
