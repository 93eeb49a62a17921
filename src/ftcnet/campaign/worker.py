"""What a worker does with one run: validate, simulate, score, flatten into one row.

:func:`run_one` is the function the Dask workers call (and the one-process
benchmark): it takes a plan entry's payload (:meth:`PlannedRun.payload`), runs the
lockstep engine (:func:`ftcnet.sim.engine.run`), scores the result
(:func:`ftcnet.analysis.score`: J and maximum spread per window, detection, isolation
and class per fault) and returns one row of :data:`ftcnet.campaign.store.SCHEMA`. A
run that raises returns its row with ``ok = False`` and the error's class and message:
the campaign goes on. Nothing here reads the wall clock but the row's ``wall_s``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ftcnet import __version__

__all__ = ["above_s", "bus_columns", "error_row", "prepare", "run_one", "worker_info"]


def _base_row(payload: Mapping[str, Any]) -> dict[str, Any]:
    sc = payload["scenario"]
    faults = sc.get("faults", [])
    onsets = [float(f["onset_s"]) for f in faults]
    return {
        "key": payload["key"],
        "baseline_key": payload.get("baseline_key"),
        "case": payload["case"],
        "index": int(payload["index"]),
        "point": int(payload.get("point", 0)),
        "replicate": int(payload.get("replicate", 0)),
        "ftcnet_version": __version__,
        "params": json.dumps(payload.get("params", {}), sort_keys=True, allow_nan=False),
        "scenario": json.dumps(sc, sort_keys=True, allow_nan=False),
        "seed": int(sc.get("seed", 0)),
        "strategy": str(sc.get("coordinator", {}).get("strategy", "")),
        "repeat": str(sc.get("coordinator", {}).get("repeat", "")),
        "delta_mm": float(sc.get("coordinator", {}).get("delta_mm", math.nan)),
        "reference_kind": str(sc.get("reference", {}).get("kind", "")),
        "duration_s": float(sc.get("duration_s", math.nan)),
        "n_faults": len(faults),
        "fault_kinds": "+".join(str(f["kind"]) for f in faults),
        "first_onset_s": min(onsets) if onsets else None,
        "ok": False,
        "error_class": None,
        "error_message": None,
        "wall_s": None,
        "simulated_s": None,
        "windows": [],
        "faults": [],
        "tracking_iae_mm_s": [],
    }


def error_row(
    payload: Mapping[str, Any], exc: BaseException, wall_s: float | None
) -> dict[str, Any]:
    """The row of a run that raised (or whose worker was lost).

    Parameters
    ----------
    payload : Mapping[str, Any]
        The run's payload (:meth:`PlannedRun.payload`).
    exc : BaseException
        What it raised.
    wall_s : float | None
        Its wall time until then, s.

    Returns
    -------
    dict[str, Any]
        The row, ``ok`` False.
    """
    row = _base_row(payload)
    row["error_class"] = type(exc).__name__
    row["error_message"] = " ".join(str(exc).split())[:2000]
    row["wall_s"] = wall_s
    return row


def bus_columns(bus: Any) -> dict[str, Any]:
    """A run's bus statistics as row columns: ``bus_<name>`` for each statistic.

    Parameters
    ----------
    bus : ftcnet.sim.result.BusSummary | None
        The run's bus statistics (``Result.bus``); None: none (no columns).

    Returns
    -------
    dict[str, Any]
        ``{"bus_frames": ..., "bus_dropped": ..., "bus_load_pct_mean": ..., ...}``: every
        field of the summary (a column of :data:`ftcnet.campaign.store.SCHEMA`).
    """
    if bus is None:
        return {}
    return {f"bus_{f.name}": getattr(bus, f.name) for f in dataclasses.fields(bus)}


def above_s(t_s: np.ndarray, spread_mm: np.ndarray, delta_mm: float, period_s: float,
            start_s: float | None = None, end_s: float | None = None) -> float:
    """Time with the spread above ``delta_mm`` in ``[start_s, end_s)``, s (samples x period).

    Parameters
    ----------
    t_s : np.ndarray
        Sample times, s.
    spread_mm : np.ndarray
        The spread of the rope lengths at each sample, mm.
    delta_mm : float
        The threshold, mm.
    period_s : float
        The sampling period, s.
    start_s, end_s : float | None
        The window; None leaves that side open.

    Returns
    -------
    float
        The time, s.
    """
    mask = spread_mm > delta_mm
    if start_s is not None:
        mask &= t_s >= start_s
    if end_s is not None:
        mask &= t_s < end_s
    return float(np.count_nonzero(mask)) * period_s


def _isolated_s(events: Sequence[Any], score: Mapping[str, Any], t1: float) -> float | None:
    """When the isolation of a fault's score was made (its event's time)."""
    if score.get("isolated_by") == "node":
        return score.get("diagnosed_s")
    if score.get("isolated_by") != "coordinator":
        return None
    t0 = float(score["onset_s"])
    node = score.get("isolated_node")
    for e in events:  # the isolation of the node the score names (two faults may share an onset)
        if e.kind == "isolation" and e.node == node and t0 <= e.t_s < t1:
            return float(e.t_s)
    return None


def _faults(
    scenario: Any, result: Any, scores: Sequence[Mapping[str, Any]]
) -> list[dict[str, Any]]:
    specs = sorted(enumerate(scenario.faults), key=lambda p: p[1].onset_s)
    onsets = sorted(float(f.onset_s) for f in scenario.faults)
    out = []
    used: set[int] = set()
    for s in scores:
        i, f = next(
            ((i, f) for i, f in specs
             if i not in used and f.onset_s == s["onset_s"] and f.actuator == s["node"]),
            (None, None),
        )
        if i is None or f is None:  # pragma: no cover - every onset event has its spec
            continue
        used.add(i)
        t1 = next((o for o in onsets if o > s["onset_s"]), math.inf)
        iso_s = _isolated_s(result.events, s, t1)
        resync = s.get("resync_s")
        out.append({
            "index": i,
            "kind": f.kind,
            "actuator": f.actuator,
            "onset_s": f.onset_s,
            "end_s": f.end_s,
            "resistance_ohm": f.resistance_ohm,
            "gamma": f.gamma,
            "direction": f.direction,
            "viscous_factor": f.viscous_factor,
            "fault_class": None if s["fault_class"] is None else str(s["fault_class"]),
            "detected": s["detected_s"] is not None,
            "detected_s": s["detected_s"],
            "delay_s": s["delay_s"],
            "detected_by": s["detected_by"],
            "diagnosed_s": s["diagnosed_s"],
            "isolated_node": s["isolated_node"],
            "isolation_correct": s["isolation_correct"],
            "isolated_s": iso_s,
            "isolation_delay_s": None if iso_s is None else iso_s - f.onset_s,
            "isolated_by": s["isolated_by"],
            "classified_as": None if s["classified_as"] is None else str(s["classified_as"]),
            "classification_correct": s["classification_correct"],
            "classified_s": s["classified_s"],
            "classified_by": s["classified_by"],
            "resync_s": None if resync is None else float(resync),
            "wrong_isolations": int(s["wrong_isolations"]),
        })
    return out


def run_one(payload: Mapping[str, Any]) -> dict[str, Any]:
    """Run one planned scenario and return its row (never raises for a run's failure).

    Parameters
    ----------
    payload : Mapping[str, Any]
        A plan entry's payload (:meth:`PlannedRun.payload`).

    Returns
    -------
    dict[str, Any]
        Its row of :data:`ftcnet.campaign.store.SCHEMA`.
    """
    start = time.perf_counter()
    try:
        from ftcnet.analysis import metrics as m
        from ftcnet.analysis.scoring import score
        from ftcnet.sim.engine import run
        from ftcnet.sim.scenario import Scenario

        scenario = Scenario.from_mapping(payload["scenario"], f"run {payload['key']}")
        result = run(scenario)
        metrics = score(result, scenario)
        row = _base_row(payload)
        t = result.t_s
        y = result.lengths_mm()
        spread = m.deviation_mm(y)
        delta = scenario.coordinator.delta_mm
        period = scenario.period_s
        onset = row["first_onset_s"]
        row.update({
            "ok": True,
            "simulated_s": float(result.simulated_s),
            "J_mm": float(metrics["J_mm"]),
            "max_deviation_mm": float(metrics["max_deviation_mm"]),
            "above_delta_s": above_s(t, spread, delta, period),
            "above_delta_frac": float(np.mean(spread > delta)),
            "above_delta_after_onset_s": (
                None if onset is None else above_s(t, spread, delta, period, start_s=onset)
            ),
            "max_deviation_after_onset_mm": (
                None if onset is None or not np.any(t >= onset)
                else float(np.max(spread[t >= onset]))
            ),
            "detections": sum(1 for e in result.events if e.kind == "detection"),
            "false_detections": int(metrics["false_detections"]),
            "exposure_s": float(result.simulated_s if onset is None else onset),
            "tracking_iae_mm_s": [
                math.nan if v is None else float(v) for v in metrics["tracking_iae_mm_s"]
            ],
            "windows": [
                {**w, "above_delta_s": above_s(t, spread, delta, period, w["start_s"], w["end_s"])}
                for w in metrics["windows"]
            ],
            "faults": _faults(scenario, result, metrics["faults"]),
            **bus_columns(getattr(result, "bus", None)),
        })
    except Exception as exc:  # stored with the run: the campaign goes on
        return error_row(payload, exc, time.perf_counter() - start)
    row["wall_s"] = time.perf_counter() - start
    return row


def _peak_rss_bytes(pid: int) -> int | None:
    """The peak resident memory of a process of this machine (Linux's VmHWM), or None."""
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024  # kB
    except (OSError, ValueError, IndexError):
        pass
    return None


def worker_info() -> dict[str, Any]:
    """What a worker process runs and holds (called on every worker).

    A campaign worker computes its runs in a process of its own
    (:class:`ftcnet.campaign.runner.RunProcess`): the memory figures are the worker's
    and its child processes' together.

    Returns
    -------
    dict[str, Any]
        ``ftcnet_version``; ``compiled``: whether the engine this interpreter imports
        (the worker's and its run process's) is the compiled build's, an extension
        module (``FTCNET_COMPILE=1``); ``rss_bytes``: the resident memory of the worker
        and its children; ``peak_rss_bytes``: the sum of their peak resident memories
        (a child's where the system tells it: Linux's ``/proc``, else its current);
        ``cpu_s``: the CPU time (user + system) of the worker process itself, its
        event loop's and task threads', its children's not included.
    """
    import importlib.util
    import os
    import resource

    import psutil

    me = psutil.Process(os.getpid())
    times = me.cpu_times()
    rss = me.memory_info().rss
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # KiB on Linux
    for child in me.children(recursive=True):
        try:
            now = child.memory_info().rss
        except psutil.Error:  # ended meanwhile
            continue
        rss += now
        child_peak = _peak_rss_bytes(child.pid)
        peak += now if child_peak is None else max(child_peak, now)
    spec = importlib.util.find_spec("ftcnet.sim.engine")
    origin = "" if spec is None or spec.origin is None else spec.origin
    return {"ftcnet_version": __version__, "compiled": origin.endswith((".so", ".pyd")),
            "rss_bytes": int(rss), "peak_rss_bytes": int(peak),
            "cpu_s": float(times.user + times.system)}


def prepare() -> None:
    """Import what a run needs (python-control, scipy, the engine) once per process.

    Run in every worker's run process as it starts
    (:class:`ftcnet.campaign.runner.PrepareWorker`, also on a worker that joins the
    cluster later), so that the first run of a worker
    does not carry seconds of imports into its ``wall_s``.
    """
    import ftcnet.analysis.scoring
    import ftcnet.imc
    import ftcnet.sim.engine  # noqa: F401
