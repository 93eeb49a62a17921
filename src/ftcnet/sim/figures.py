"""Figures of a run that show the method: responses, deviation, retuning, diagnosis.

:func:`method_figure` draws, sharing the time axis, (a) the reference and every rope
length; (b) the deviation ``max_i y_i - min_i y_i`` (the summand of J, eq. 29) with the
threshold delta of (25), each scoring window shaded and labelled with its J (when the
run was scored), the fault onsets, the node's own diagnosis (its EMCY) and the
coordinator's detection as two markers at the deviation of that instant, and the
recoveries; (c) every node's IMC filter constant eps, with a tick per coordinator
iteration; (d) the faulty node's k_hat, tau_hat, R_hat and E_i (26), the nominal values
dotted; (e) optionally every node's control voltage. ``Result.plot()`` is this figure;
:func:`save_figure` writes it as PNG, PDF and SVG, each atomically. Built on
:class:`matplotlib.figure.Figure` with the Agg canvas: nothing touches pyplot's global
state and no display is needed. Why these panels, and where it lives: docs/design.md §16.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ftcnet.strategy import DELTA_MM

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from ftcnet.sim.result import Result

__all__ = ["FIGURE_FORMATS", "faulty_node", "figure_writers", "method_figure", "save_figure"]

#: The formats :func:`save_figure` writes: a raster for viewing, two vector formats for
#: papers (PDF) and the web (SVG).
FIGURE_FORMATS: tuple[str, ...] = ("png", "pdf", "svg")

_DIAG = {"marker": "D", "color": "C4", "ms": 6, "ls": "none", "mec": "k", "mew": 0.5}
_DETECT = {"marker": "v", "color": "C1", "ms": 8, "ls": "none", "mec": "k", "mew": 0.5}
_RECOVER = {"marker": "^", "color": "C2", "ms": 7, "ls": "none", "mec": "k", "mew": 0.5}
_CLEARED = {"marker": "D", "color": "none", "ms": 6, "ls": "none", "mec": "C4", "mew": 1.2}


#: Lines longer than this are drawn from their per-bucket minima and maxima (a 150 s run
#: has 15,000 samples per trace against some 1,000 pixels of width: every extreme is
#: kept, the drawing is several times faster).
MAX_POINTS = 4000


def _thin(t: np.ndarray, v: np.ndarray, max_points: int = MAX_POINTS) -> tuple[
        np.ndarray, np.ndarray]:
    """``(t, v)`` reduced to the minimum and maximum of each of ``max_points / 2``
    buckets, in time order (unchanged when short enough)."""
    n = len(v)
    if n <= max_points:
        return t, v
    size = -(-n // (max_points // 2))  # samples per bucket, rounded up
    m = n // size * size
    block = np.asarray(v[:m], dtype=float).reshape(-1, size)
    filled = np.where(np.isfinite(block), block, np.nan)
    ok = np.isfinite(filled).any(axis=1)
    lo = np.where(ok, np.argmin(np.where(np.isnan(filled), np.inf, filled), axis=1), 0)
    hi = np.where(ok, np.argmax(np.where(np.isnan(filled), -np.inf, filled), axis=1), 0)
    base = np.arange(block.shape[0]) * size
    keep = np.unique(np.concatenate((base + lo, base + hi, np.arange(m, n), [n - 1])))
    return t[keep], v[keep]


def _steps(t: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A piecewise-constant trace as its change points (exact for ``where="post"``)."""
    if len(v) < 3:
        return t, v
    change = np.flatnonzero(np.diff(v) != 0) + 1
    keep = np.unique(np.concatenate(([0], change, [len(v) - 1])))
    return t[keep], v[keep]


def faulty_node(result: Result) -> int | None:
    """The node of the run's first fault onset, or None for a fault-free run.

    Parameters
    ----------
    result : Result
        The run.

    Returns
    -------
    int | None
        The node, 1-based, or None.
    """
    for e in result.events:
        if e.kind == "fault_onset" and e.node:
            return int(e.node)
    return None


def _at(t: np.ndarray, values: np.ndarray, x: float) -> float:
    """The value of a trace at time ``x`` (the last sample at or before it)."""
    i = int(np.searchsorted(t, x, side="right")) - 1
    return float(values[max(0, min(i, len(values) - 1))])


def _window_list(result: Result, windows: Sequence[Any] | None) -> list[dict[str, Any]]:
    """The scoring windows to shade: given, else the metrics', with J when known."""
    metric_windows = {w["name"]: w for w in result.metrics.get("windows", [])}
    if windows is None:
        return [dict(w) for w in metric_windows.values()]
    out = []
    for w in windows:
        if isinstance(w, dict):
            d = dict(w)
        else:
            name, start, end = w
            d = {"name": name, "start_s": start, "end_s": end}
        m = metric_windows.get(d["name"])
        if m is not None and "J_mm" not in d:
            d["J_mm"] = m["J_mm"]
        out.append(d)
    return out


def method_figure(
    result: Result,
    *,
    title: str | None = None,
    delta_mm: float | None = None,
    windows: Sequence[Any] | None = None,
    voltages: bool = False,
    node: int | None = None,
) -> Figure:
    """The run's figure with the method in it (module docstring, panels a-e).

    Parameters
    ----------
    result : Result
        The run; scored (``Result.metrics``) for the J of each window.
    title : str or None
        Figure title (default: the scenario name).
    delta_mm : float or None
        The threshold drawn on (b) (default: the scenario's, else 25 mm).
    windows : sequence or None
        Scoring windows to shade, as ``(name, start_s, end_s)`` or dicts with those
        keys (and ``J_mm``); default every window of ``result.metrics``. An empty
        sequence shades none.
    voltages : bool
        Add panel (e), the control voltages.
    node : int or None
        The node of panel (d) (default: the faulty one; none in a fault-free run).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if delta_mm is None:
        delta_mm = float(result.scenario.get("coordinator", {}).get("delta_mm", DELTA_MM))
    t = result.t_s
    y = result.lengths_mm()
    r = result.references_mm()
    dev = result.deviation_mm()
    n = y.shape[1]
    focus = faulty_node(result) if node is None else int(node)
    if focus is not None and f"k_hat{focus}_mm_s_v" not in result.traces:
        focus = None
    heights = [3.0, 2.2, 1.6]
    if focus is not None:
        heights += [1.0, 1.0, 1.0, 1.0]
    if voltages:
        heights.append(1.6)
    fig = Figure(figsize=(9.5, 2.0 + 1.55 * sum(heights) / 1.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(heights), 1, sharex=True, gridspec_kw={"height_ratios": heights})
    ax_a, ax_b, ax_c = axes[0], axes[1], axes[2]

    # (a) responses
    ax_a.plot(*_thin(t, r[:, 0]), color="0.3", lw=1.0, ls="--", label="reference")
    for i in range(n):
        ax_a.plot(*_thin(t, y[:, i]), lw=1.1, color=f"C{i}", label=f"actuator {i + 1}")
    ax_a.set_ylabel("rope length [mm]")
    ax_a.set_title("(a) responses", loc="left", fontsize=10)
    ax_a.legend(loc="upper right", fontsize=8, ncol=n + 1)

    # (b) deviation, threshold, scoring windows with J, diagnosis and detection
    ax_b.plot(*_thin(t, dev), color="C3", lw=1.0, label="deviation max - min")
    ax_b.axhline(delta_mm, color="k", lw=0.8, ls=":", label=f"delta = {delta_mm:g} mm")
    # room above the curve for the windows' labels and the legend (top 45 % of the panel)
    top = max(3.4 * delta_mm, float(np.nanmax(dev)) * 1.9 if len(dev) else 1.0)
    ax_b.set_ylim(0.0, top)
    for k, w in enumerate(_window_list(result, windows)):
        ax_b.axvspan(w["start_s"], w["end_s"], color="0.88", lw=0, zorder=0,
                     label="scoring window" if k == 0 else None)
        text = f"scoring window {w['name']}\n{w['start_s']:g}-{w['end_s']:g} s"
        if w.get("J_mm") is not None:
            text += f", J = {float(w['J_mm']):.3f} mm"
        ax_b.text(0.5 * (w["start_s"] + w["end_s"]), top * 0.97, text, ha="center",
                  va="top", fontsize=7.5, color="0.15")
    ax_b.set_ylabel("deviation [mm]")
    ax_b.set_title("(b) deviation among the actuators (J of eq. 29 = its mean over a "
                   "window)", loc="left", fontsize=10)

    onsets = [e for e in result.events if e.kind == "fault_onset"]
    for k, e in enumerate(onsets):
        for ax in axes:
            ax.axvline(e.t_s, color="C3", ls="--", lw=0.9,
                       label="fault onset" if (k == 0 and ax is ax_b) else None)
    seen: set[str] = set()

    def mark(kind: str, x: float, yv: float, style: dict[str, Any], label: str) -> None:
        ax_b.plot([x], [yv], label=None if kind in seen else label, zorder=5, **style)
        seen.add(kind)

    for e in result.events:
        if e.kind == "diagnosis":
            healthy = e.fault_class == 0
            fc = getattr(e.fault_class, "name", None) or _class_name(e.fault_class)
            if healthy:
                mark("cleared", e.t_s, _at(t, dev, e.t_s), _CLEARED,
                     "node reports HEALTHY again (EMCY)")
            else:
                mark("diag", e.t_s, _at(t, dev, e.t_s), _DIAG,
                     f"node's own diagnosis (EMCY{', ' + fc if fc else ''})")
        elif e.kind == "detection":
            yv = e.data.get("deviation_mm")
            yv = _at(t, dev, e.t_s) if yv is None else float(yv)
            mark("det", e.t_s, yv, _DETECT, "coordinator detection, at the deviation it measured")
        elif e.kind == "recovery":
            yv = e.data.get("deviation_mm")
            yv = _at(t, dev, e.t_s) if yv is None else float(yv)
            mark("rec", e.t_s, yv, _RECOVER, "coordinator: recovery")
        elif e.kind == "safe_stop" or (
            e.kind == "reconfiguration" and e.data.get("action") == "hold"
        ):
            what = "safe stop" if e.kind == "safe_stop" else "hold (lock-in-place)"
            ax_b.axvline(e.t_s, color="C2", ls=":", lw=1.2,
                         label=None if what in seen else what)
            seen.add(what)
    # below the windows' labels (top 15 % of the panel), above delta in the usual case
    ax_b.legend(loc="upper left", bbox_to_anchor=(0.0, 0.84), fontsize=7.5, ncol=3,
                framealpha=0.9)

    # (c) eps of every node, ticks at the coordinator's retuning iterations
    for i in range(n):
        col = f"eps{i + 1}_s"
        if col in result.traces:
            ax_c.step(*_steps(t, result.traces[col]), where="post", lw=1.1,
                      color=f"C{i}", label=f"eps{i + 1}")
    retunes = [e.t_s for e in result.events
               if e.kind == "reconfiguration" and e.data.get("action") == "retune"]
    if retunes:
        ax_c.plot(retunes, np.zeros(len(retunes)), marker="|", ls="none", color="C2", ms=6,
                  label=f"coordinator iteration ({len(retunes)})")
    ax_c.set_ylim(bottom=-0.3)
    ax_c.set_ylabel("eps [s]")
    ax_c.set_title("(c) IMC filter constants (retuning)", loc="left", fontsize=10)
    if ax_c.get_legend_handles_labels()[0]:
        ax_c.legend(loc="upper left", fontsize=7.5, ncol=n + 1)

    # (d) the faulty node's estimates
    if focus is not None:
        spec = _actuator_spec(result, focus)
        rows = [
            (f"k_hat{focus}_mm_s_v", "k_hat\n[mm/(s V)]", spec.get("model_k_mm_s_v")),
            (f"tau_hat{focus}_s", "tau_hat [s]", spec.get("model_tau_s")),
            (f"r_hat{focus}_ohm", "R_hat [ohm]", None),
            (f"perf{focus}_mm_s", "E_i [mm s]", None),
        ]
        for k, (col, label, nominal) in enumerate(rows):
            ax = axes[3 + k]
            vals = result.traces.get(col)
            if vals is not None and np.isfinite(vals).any():
                ax.plot(*_thin(t, vals), color=f"C{focus - 1}", lw=1.0)
                if nominal is not None:
                    ax.axhline(float(nominal), color="0.4", ls=":", lw=0.8)
            else:
                ax.text(0.5, 0.5, "not measured", transform=ax.transAxes, ha="center",
                        va="center", fontsize=8, color="0.4")
            ax.set_ylabel(label, fontsize=8)
            for e in result.events:
                if e.kind == "diagnosis" and e.node == focus and e.fault_class != 0:
                    ax.axvline(e.t_s, **{"color": "C4", "lw": 0.8, "ls": "-."})
        axes[3].set_title(
            f"(d) node {focus}'s own identification (RLS) and performance index E_i (26); "
            "nominal dotted, its diagnoses dash-dotted", loc="left", fontsize=10)

    # (e) control voltages
    if voltages:
        ax_e = axes[-1]
        for i in range(n):
            col = f"u{i + 1}_v"
            if col in result.traces:
                ax_e.plot(*_thin(t, result.traces[col]), lw=0.7, color=f"C{i}",
                          label=f"u{i + 1}")
        ax_e.set_ylabel("voltage [V]")
        ax_e.set_title("(e) control voltages", loc="left", fontsize=10)
        if ax_e.get_legend_handles_labels()[0]:
            ax_e.legend(loc="upper right", fontsize=7.5, ncol=n)
        else:
            ax_e.text(0.5, 0.5, "no voltages in the traces", transform=ax_e.transAxes,
                      ha="center", va="center", fontsize=8, color="0.4")

    axes[-1].set_xlabel("time [s]")
    axes[-1].set_xlim(float(t[0]), float(t[-1]) if len(t) > 1 else float(t[0]) + 1.0)
    fig.suptitle(title or result.scenario_name)
    return fig


def _class_name(fc: Any) -> str | None:
    if fc is None:
        return None
    try:
        from ftcnet.fieldbus.enums import FaultClass

        return FaultClass(int(fc)).name
    except (ValueError, TypeError):
        return str(fc)


def _actuator_spec(result: Result, node: int) -> dict[str, Any]:
    for a in result.scenario.get("actuators", []):
        if a.get("node") == node:
            return dict(a)
    return {}


def figure_writers(
    fig: Any, stem: str, *, formats: Sequence[str] = FIGURE_FORMATS, dpi: int = 110
) -> dict[str, Callable[[Path], None]]:
    """Writers ``{name: f(path)}`` of ``fig`` in every format, for a folder written as one
    unit (``Result.write(extra_files=...)``): ``stem.png``, ``stem.pdf``, ``stem.svg``.

    Parameters
    ----------
    fig : Any
        A matplotlib figure (its layout is frozen first).
    stem : str
        The files' name without suffix.
    formats : Sequence[str], optional
        The formats, matplotlib's names (default :data:`FIGURE_FORMATS`).
    dpi : int, optional
        The resolution of raster formats, dots per inch (default 110).

    Returns
    -------
    dict[str, Callable[[Path], None]]
        File name to its writer.
    """

    _freeze_layout(fig)

    def writer(fmt: str) -> Callable[[Path], None]:
        def write(path: Path) -> None:
            # SVG and PDF without the date, so the same run gives the same files
            meta: dict[str, Any] = {"Date": None} if fmt in ("svg", "pdf") else {}
            if fmt == "pdf":
                meta = {"CreationDate": None}
            fig.savefig(path, format=fmt, dpi=dpi, metadata=meta or None)

        return write

    return {f"{stem}.{fmt}": writer(fmt) for fmt in formats}


def _freeze_layout(fig: Any) -> None:
    """Run the constrained layout once and keep it, so that saving in three formats does
    not lay the figure out three times (most of the cost of saving a 7-panel figure)."""
    engine = fig.get_layout_engine()
    if engine is not None and type(engine).__name__ == "ConstrainedLayoutEngine":
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        if not isinstance(fig.canvas, FigureCanvasAgg):
            FigureCanvasAgg(fig)
        fig.canvas.draw()  # lays out (and draws once) at the figure's own dpi
        fig.set_layout_engine("none")


def save_figure(
    fig: Any, folder: str | Path, stem: str, *, formats: Sequence[str] = FIGURE_FORMATS,
    dpi: int = 110,
) -> list[Path]:
    """Save ``fig`` as ``folder/stem.<fmt>`` for each format, each atomically; the paths.

    Parameters
    ----------
    fig : Any
        A matplotlib figure.
    folder : str | Path
        The folder, existing.
    stem : str
        The files' name without suffix.
    formats : Sequence[str], optional
        The formats, matplotlib's names (default :data:`FIGURE_FORMATS`).
    dpi : int, optional
        The resolution of raster formats, dots per inch (default 110).

    Returns
    -------
    list[Path]
        The files written, in the order of ``formats``.
    """
    from ftcnet.atomic import atomic_with

    out = []
    for name, write in figure_writers(fig, stem, formats=formats, dpi=dpi).items():
        path = Path(folder) / name
        atomic_with(path, write)
        out.append(path)
    return out

