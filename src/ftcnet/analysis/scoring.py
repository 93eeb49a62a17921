"""The summary metrics of one run, computed from its :class:`~ftcnet.sim.result.Result`.

The engine (layer 4) returns traces and events only; the metrics of a run belong to
this layer (docs/design.md §2). :func:`score` computes what ``ftcnet run`` reports and
``summary.json`` holds; the command line, the paper reproduction and the benchmarks
call it and attach the result as ``Result.metrics``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ftcnet.analysis import metrics as m

if TYPE_CHECKING:  # pragma: no cover
    from ftcnet.sim.result import Result
    from ftcnet.sim.scenario import Scenario

__all__ = ["score", "scored"]


def score(result: Result, scenario: Scenario) -> dict[str, Any]:
    """The metrics of a run for its summary.

    ``J_mm`` (eq. 29) and ``max_deviation_mm`` over the whole run; per scenario window
    the same; per fault the detection delay, isolation correctness and time to
    re-synchronise (deviation back under delta); the tracking IAE of each rope; the
    number of false detections.

    Parameters
    ----------
    result : Result
        The run.
    scenario : Scenario
        The scenario it ran (its windows, faults, delta and actuators).

    Returns
    -------
    dict[str, Any]
        ``J_mm``, ``max_deviation_mm``, ``windows``, ``faults``, ``false_detections``
        and ``tracking_iae_mm_s``.
    """
    t = result.t_s
    y = result.lengths_mm()
    delta = scenario.coordinator.delta_mm
    n = result.n_nodes
    tr = result.traces
    u = np.column_stack([tr[f"u{i}_v"] for i in range(1, n + 1)])
    eps = np.column_stack([tr[f"eps{i}_s"] for i in range(1, n + 1)])
    # the healthy nodes' gains (those of no fault of the scenario) and their admissible
    # intervals [tau / N, eps_max] (eq. 15 and the node's upper bound)
    faulty = {f.actuator for f in scenario.faults}
    specs = {a.node: a for a in scenario.actuators}
    healthy = [i for i in range(1, n + 1) if i not in faulty and i in specs]
    lo = [specs[i].model_tau_s / specs[i].noise_ratio for i in healthy]
    hi = [specs[i].eps_max_s for i in healthy]
    eps_h = eps[:, [i - 1 for i in healthy]]
    windows = []
    for w in scenario.windows:
        a, b = w.start_s, w.end_s
        windows.append({
            "name": w.name,
            "start_s": a,
            "end_s": b,
            "J_mm": m.sync_index_mm(y, t, a, b),
            "max_deviation_mm": m.max_deviation_mm(y, t, a, b),
            "eps_changes": m.gain_changes(eps_h, t, a, b) if healthy else 0,
            "eps_at_bound_pct": m.time_at_bound_pct(eps_h, lo, hi, t, a, b)
            if healthy else 0.0,
            "voltage_tv_v": m.total_variation(u, t, a, b),
        })
    onsets = sorted(f.onset_s for f in scenario.faults)
    faults = []
    for score_ in m.detection_scores(result.events):
        nxt = next((o for o in onsets if o > score_.onset_s), None)
        d = score_.to_dict()
        d["resync_s"] = m.time_to_resync_s(t, y, score_.onset_s, delta, end_s=nxt)
        faults.append(d)
    r = result.references_mm()
    # a node's reference is NaN in its trace until its first CMD arrives (the first
    # SYNC lost on a lossy bus, say): each node's tracking error counts from its first
    # reference, and is None for a node that never had two
    iae: list[float | None] = []
    for i in range(r.shape[1]):
        have = np.flatnonzero(np.isfinite(r[:, i]))
        i0 = int(have[0]) if have.size else r.shape[0]
        if r.shape[0] - i0 < 2:
            iae.append(None)
            continue
        iae.append(float(m.tracking_iae(t[i0:], r[i0:, i], y[i0:, i:i + 1])[0]))
    return {
        "J_mm": m.sync_index_mm(y),
        "max_deviation_mm": m.max_deviation_mm(y),
        "windows": windows,
        "faults": faults,
        "false_detections": len(m.false_detections(result.events)),
        "tracking_iae_mm_s": iae,
    }


def scored(result: Result, scenario: Scenario) -> Result:
    """Attach :func:`score` to ``result.metrics`` and return ``result``.

    Parameters
    ----------
    result : Result
        The run; its ``metrics`` are replaced.
    scenario : Scenario
        The scenario it ran.

    Returns
    -------
    Result
        ``result`` itself.
    """
    result.metrics = score(result, scenario)
    return result
