"""Figures of a run, in the layout of the paper's Figs. 9-11 and with the method in it.

The figure is :func:`ftcnet.sim.figures.method_figure` (responses; deviation with delta,
the scoring windows and their J, the node's own diagnosis and the coordinator's
detection at the deviation they saw; every node's eps; the faulty node's k_hat,
tau_hat, R_hat and E_i; optionally the voltages). It needs nothing of this layer, so it
lives beside :class:`~ftcnet.sim.result.Result` (``Result.plot()`` draws it); this
module keeps the names the command line and the paper reproduction use.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from ftcnet.sim.figures import (
    FIGURE_FORMATS,
    faulty_node,
    figure_writers,
    method_figure,
    save_figure,
)

__all__ = [
    "FIGURE_FORMATS",
    "faulty_node",
    "figure_writers",
    "method_figure",
    "png_writer",
    "response_figure",
    "save_figure",
    "save_png",
]

#: The figure of a run (the name the first releases used).
response_figure = method_figure


def save_png(fig: Any, path: Any, *, dpi: int = 110) -> None:
    """Save a figure as PNG only, atomically (temporary name, then rename).

    Parameters
    ----------
    fig : Any
        A matplotlib figure.
    path : Any
        The file to write (str or path-like).
    dpi : int, optional
        The resolution, dots per inch (default 110).
    """
    from ftcnet.atomic import atomic_with

    atomic_with(path, lambda p: fig.savefig(p, format="png", dpi=dpi))


def png_writer(fig: Any, *, dpi: int = 110) -> Callable[[Path], None]:
    """A writer ``f(path)`` saving ``fig`` as PNG, for ``Result.write(extra_files=...)``.

    Parameters
    ----------
    fig : Any
        A matplotlib figure.
    dpi : int, optional
        The resolution, dots per inch (default 110).

    Returns
    -------
    Callable[[Path], None]
        The writer.
    """

    def write(path: Path) -> None:
        fig.savefig(path, format="png", dpi=dpi)

    return write
