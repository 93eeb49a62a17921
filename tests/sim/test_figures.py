"""The method's figure: what each panel draws, and the thinning of long traces."""

from __future__ import annotations

import numpy as np

from ftcnet.sim.figures import _steps, _thin, faulty_node, method_figure
from ftcnet.sim.result import BusSummary, EventRecord, Result


def test_thin_keeps_every_buckets_extremes_and_the_ends() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(15_000) * 0.01
    v = np.cumsum(rng.normal(0.0, 1.0, t.size))
    v[500:520] = np.nan
    tt, vv = _thin(t, v, max_points=1000)
    assert len(tt) <= 1000 + 2 and tt[0] == t[0] and tt[-1] == t[-1]
    assert np.all(np.diff(tt) > 0)
    assert np.nanmax(vv) == np.nanmax(v) and np.nanmin(vv) == np.nanmin(v)
    # every kept point is a sample of the trace
    idx = np.searchsorted(t, tt)
    np.testing.assert_array_equal(v[idx], vv)
    short = np.arange(10.0)
    assert _thin(short, short)[0] is short


def test_steps_are_exact_for_a_piecewise_constant_trace() -> None:
    t = np.arange(100) * 0.1
    v = np.where(t < 3.0, 3.0, np.where(t < 6.0, 0.2, 8.0))
    x, y = _steps(t, v)
    assert len(x) == 4  # start, two changes, end
    np.testing.assert_array_equal(y[np.searchsorted(x, t, side="right") - 1], v)


def _result() -> Result:
    n = 300
    t = np.arange(n) * 0.01
    dev = np.linspace(0.0, 30.0, n)
    traces = {"t_s": t}
    for k in (1, 2, 3):
        traces[f"r{k}_mm"] = np.full(n, 400.0)
        traces[f"y{k}_mm"] = 400.0 + (dev if k == 1 else np.zeros(n))
        traces[f"eps{k}_s"] = np.full(n, 3.0)
        for col in ("k_hat{k}_mm_s_v", "tau_hat{k}_s", "r_hat{k}_ohm", "perf{k}_mm_s"):
            traces[col.format(k=k)] = np.full(n, 1.0)
    events = [
        EventRecord(1.0, "fault_onset", 2, 1, {}),
        EventRecord(1.5, "diagnosis", 2, 1, {}),
        EventRecord(2.0, "detection", 0, None, {"deviation_mm": 26.0}),
    ]
    return Result(
        scenario_name="unit", traces=traces, events=events,
        bus=BusSummary(0, 0, 0, 0, 0.0, 0.0), simulated_s=3.0,
        metrics={"windows": [{"name": "w", "start_s": 0.5, "end_s": 2.5, "J_mm": 12.345}]},
        scenario={"coordinator": {"delta_mm": 25.0},
                  "actuators": [{"node": 2, "model_k_mm_s_v": 9.43, "model_tau_s": 4.0}]},
    )


def test_markers_sit_at_the_deviation_and_windows_show_their_j() -> None:
    res = _result()
    assert faulty_node(res) == 2
    fig = method_figure(res, voltages=True)
    # (a), (b), (c), four estimate panels of the faulty node, (e)
    assert len(fig.axes) == 8
    ax_b = fig.axes[1]
    diag = [ln for ln in ax_b.get_lines() if ln.get_marker() == "D"]
    det = [ln for ln in ax_b.get_lines() if ln.get_marker() == "v"]
    dev = res.deviation_mm()
    # the node's diagnosis at the deviation the run had at 1.5 s, the coordinator's
    # detection at the deviation it measured (its event), neither at delta
    assert list(diag[0].get_xydata()[0]) == [1.5, dev[150]]
    assert list(det[0].get_xydata()[0]) == [2.0, 26.0]
    texts = [t.get_text() for t in ax_b.texts]
    assert any("scoring window w" in s and "J = 12.345 mm" in s for s in texts)
    assert "node 2" in fig.axes[3].get_title(loc="left")
