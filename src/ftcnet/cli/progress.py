"""Progress of a long command on stderr: simulated time done, and the time left.

:class:`ProgressDisplay` is what ``run``, ``reproduce`` and ``bound`` show while they
work, and what further long commands (campaigns, the rig) can reuse: one or more tasks,
each with a total in its own unit (simulated seconds for a run), drawn by rich when
stderr is a terminal and not ``--quiet``; otherwise every call is a no-op, so that a
pipe, a log file or a test sees the summary alone.

Examples
--------
>>> with ProgressDisplay("run paper_normal", enabled=False) as progress:
...     update = progress.task("paper_normal", total=150.0)
...     update(75.0)            # simulated seconds done
...     update(150.0)
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from types import TracebackType
from typing import IO, Any

__all__ = ["ProgressDisplay", "progress_enabled"]


def progress_enabled(args: Any, stream: IO[str] | None = None) -> bool:
    """Whether a command should draw progress: stderr is a terminal and not ``--quiet``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments (``quiet`` is read if present).
    stream : file or None
        The stream progress goes to (default ``sys.stderr``).
    """
    if getattr(args, "quiet", False):
        return False
    s = sys.stderr if stream is None else stream
    isatty = getattr(s, "isatty", None)
    return bool(isatty is not None and isatty())


class ProgressDisplay:
    """Progress bars of one command, with simulated time and the estimated time left.

    Parameters
    ----------
    title : str
        What the command does (shown in the first line of a multi-task display).
    enabled : bool
        Draw the bars (see :func:`progress_enabled`); False makes every call a no-op.
    stream : file or None
        Where to draw (default ``sys.stderr``); rich is imported only when enabled.
    unit : str
        The unit of the tasks' totals, shown after the numbers (``"s"``: simulated
        seconds).
    force_terminal : bool
        Draw as on a terminal even if ``stream`` is not one (for tests).
    overall : bool
        Show a bar for the sum of the tasks above them (several runs in one command).
    """

    def __init__(
        self,
        title: str,
        *,
        enabled: bool = True,
        stream: IO[str] | None = None,
        unit: str = "s",
        force_terminal: bool = False,
        overall: bool = False,
    ) -> None:
        self.title = title
        self.enabled = bool(enabled)
        self.unit = unit
        self._stream = stream
        self._force = force_terminal
        self._progress: Any = None
        self._overall: Any = None
        self._want_overall = bool(overall)

    def __enter__(self) -> ProgressDisplay:
        if not self.enabled:
            return self
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            Progress,
            TaskProgressColumn,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        console = Console(
            file=self._stream if self._stream is not None else sys.stderr,
            force_terminal=self._force or None,
        )
        self._progress = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            TaskProgressColumn(),
            TextColumn("{task.completed:.1f}/{task.total:.1f} " + self.unit + " simulated"),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=console,
            transient=True,
        )
        self._progress.__enter__()
        if self._want_overall:
            self._overall = self._progress.add_task(self.title, total=0.0)
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._progress is not None:
            self._progress.__exit__(exc_type, exc, tb)
            self._progress = None

    def task(self, name: str, total: float) -> Callable[[float], None]:
        """Add a task of ``total`` units; return ``update(done)`` setting its progress.

        With ``overall`` the title's bar above the tasks shows their sum.
        """
        if self._progress is None:
            return _ignore
        p = self._progress
        task_id = p.add_task(f"  {name}" if self._overall is not None else name,
                             total=float(total))
        overall = self._overall
        if overall is not None:
            p.update(overall, total=(p.tasks[self._index(overall)].total or 0.0) + total)

        def update(done: float) -> None:
            step = float(done) - p.tasks[self._index(task_id)].completed
            p.update(task_id, completed=float(done))
            if overall is not None:
                p.advance(overall, step)

        return update

    def _index(self, task_id: Any) -> int:
        for i, t in enumerate(self._progress.tasks):
            if t.id == task_id:
                return i
        raise KeyError(task_id)


def _ignore(done: float) -> None:
    """The update of a disabled display."""
