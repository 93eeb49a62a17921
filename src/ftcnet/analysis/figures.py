"""Figures of a run, in the layout of the paper's Figs. 9-11.

Each figure has two panels: (a) the reference and the three rope lengths, (b) the
deviation max_i y_i - min_i y_i with the threshold delta of (25). Fault onsets are
marked with dashed vertical lines, reconfiguration events (retuning iterations, the
lock-in-place hold, safe stops) with dotted ones (a run of them less than 2 s apart, as
the receding horizon's iterations, with one shaded span), and detections with triangles
on (b).

Figures are built on :class:`matplotlib.figure.Figure` with the Agg canvas, so nothing
touches pyplot's global state and no display is needed.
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

__all__ = ["png_writer", "response_figure", "save_png"]

_EVENT_LINES = {"reconfiguration", "safe_stop"}
_DENSE_GAP_S = 2.0


def _runs(times: Sequence[float], gap: float = _DENSE_GAP_S) -> list[list[float]]:
    """Sorted times split where two neighbours are ``gap`` or more apart."""
    runs: list[list[float]] = []
    for x in times:
        if runs and x - runs[-1][-1] < gap:
            runs[-1].append(x)
        else:
            runs.append([x])
    return runs


def response_figure(
    result: Result,
    *,
    title: str | None = None,
    delta_mm: float | None = None,
    windows: Sequence[tuple[str, float, float]] = (),
) -> Figure:
    """Responses (a) and deviation (b) of one run.

    Parameters
    ----------
    result:
        The run (:class:`ftcnet.sim.result.Result`).
    title:
        Figure title (default: the scenario name).
    delta_mm:
        The threshold drawn on (b) (default: the scenario's, else 25 mm).
    windows:
        Scoring windows (name, start_s, end_s) shaded on (b).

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

    fig = Figure(figsize=(9.0, 6.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax_a, ax_b = fig.subplots(2, 1, sharex=True)
    ax_a.plot(t, r[:, 0], color="0.3", lw=1.0, ls="--", label="reference")
    for i in range(y.shape[1]):
        ax_a.plot(t, y[:, i], lw=1.1, label=f"actuator {i + 1}")
    ax_a.set_ylabel("rope length [mm]")
    ax_a.set_title("(a) responses", loc="left", fontsize=10)
    ax_a.legend(loc="best", fontsize=8, ncol=4)

    ax_b.plot(t, dev, color="C3", lw=1.0, label="max - min")
    ax_b.axhline(delta_mm, color="k", lw=0.8, ls=":", label=f"delta = {delta_mm:g} mm")
    for name, start, end in windows:
        ax_b.axvspan(start, end, color="0.85", alpha=0.5, lw=0)
        ax_b.text(start, ax_b.get_ylim()[1] * 0.0, f" {name}", fontsize=7, va="bottom")
    ax_b.set_ylabel("deviation [mm]")
    ax_b.set_xlabel("time [s]")
    ax_b.set_title("(b) deviation among the actuators", loc="left", fontsize=10)

    marked: set[str] = set()
    for e in result.events:
        if e.kind == "fault_onset":
            lab = None if "onset" in marked else "fault onset"
            marked.add("onset")
            for ax in (ax_a, ax_b):
                ax.axvline(e.t_s, color="C3", ls="--", lw=0.9, label=lab if ax is ax_b else None)
        elif e.kind == "detection":
            lab = None if "det" in marked else "detection"
            marked.add("det")
            ax_b.plot([e.t_s], [delta_mm], marker="v", color="C1", ms=6, ls="none", label=lab)
    # a dotted line per reconfiguration event; a run of them closer than
    # _DENSE_GAP_S (the receding horizon's iterations) as one shaded span
    for run in _runs(sorted(e.t_s for e in result.events if e.kind in _EVENT_LINES)):
        lab = None if "reconf" in marked else "reconfiguration"
        marked.add("reconf")
        if len(run) >= 3:
            ax_b.axvspan(run[0], run[-1], color="C2", alpha=0.12, lw=0, label=lab)
        else:
            for k, x in enumerate(run):
                ax_b.axvline(x, color="C2", ls=":", lw=0.8, label=lab if k == 0 else None)
    ax_b.legend(loc="upper right", fontsize=8)
    ax_b.set_xlim(float(t[0]), float(t[-1]) if len(t) > 1 else float(t[0]) + 1.0)
    top = float(np.max(dev)) * 1.1 if len(dev) else 1.0
    ax_b.set_ylim(bottom=0.0, top=max(2.2 * delta_mm, top))
    fig.suptitle(title or result.scenario_name)
    return fig


def save_png(fig: Any, path: Any, *, dpi: int = 110) -> None:
    """Save a figure as PNG, atomically (temporary name, then rename)."""
    from ftcnet.atomic import atomic_with

    atomic_with(path, lambda p: fig.savefig(p, format="png", dpi=dpi))


def png_writer(fig: Any, *, dpi: int = 110) -> Callable[[Path], None]:
    """A writer ``f(path)`` saving ``fig`` as PNG, for ``Result.write(extra_files=...)``."""

    def write(path: Path) -> None:
        fig.savefig(path, format="png", dpi=dpi)

    return write
