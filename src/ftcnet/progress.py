"""Progress of a long command on stderr: rich on a terminal, nothing or plain lines otherwise.

:class:`ProgressDisplay` is what ``run``, ``reproduce`` and ``bound`` show: tasks with a
total in their own unit (simulated seconds for a run), drawn by rich when stderr is a
terminal (:func:`is_terminal`) and not ``--quiet``, else every call is a no-op.
:class:`CampaignProgress` is what ``campaign run`` shows: runs done and failed, the time
to go and the simulated seconds per wall second, as a rich bar on a terminal, off one a
plain line every ``every_s`` seconds of wall time and one at the end. rich is imported
only when a bar is drawn (docs/design.md §16).

>>> with ProgressDisplay("run paper_normal", enabled=False) as progress:
...     update = progress.task("paper_normal", total=150.0)
...     update(150.0)           # simulated seconds done
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from types import TracebackType
from typing import IO, Any

__all__ = ["CampaignProgress", "ProgressDisplay", "is_terminal", "progress_enabled"]


def is_terminal(stream: IO[str] | None = None) -> bool:
    """Whether ``stream`` (default ``sys.stderr``) is a terminal.

    Parameters
    ----------
    stream : IO[str] | None
        The stream progress goes to; one without ``isatty`` is not a terminal.

    Returns
    -------
    bool
        True if ``stream.isatty()`` says so.
    """
    s = sys.stderr if stream is None else stream
    isatty = getattr(s, "isatty", None)
    return bool(isatty is not None and isatty())


def _console(stream: IO[str] | None, force_terminal: bool = False) -> Any:
    """rich's console on ``stream`` (default ``sys.stderr``)."""
    from rich.console import Console

    return Console(file=stream if stream is not None else sys.stderr,
                   force_terminal=force_terminal or None)


def progress_enabled(args: Any, stream: IO[str] | None = None) -> bool:
    """Whether a command should draw progress: stderr is a terminal and not ``--quiet``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments (``quiet`` is read if present).
    stream : IO[str] | None
        The stream progress goes to (default ``sys.stderr``).

    Returns
    -------
    bool
        True if progress should be drawn.
    """
    if getattr(args, "quiet", False):
        return False
    return is_terminal(stream)


class ProgressDisplay:
    """Progress bars of one command, with simulated time and the estimated time left.

    Parameters
    ----------
    title : str
        What the command does (shown in the first line of a multi-task display).
    enabled : bool
        Draw the bars (see :func:`progress_enabled`); False makes every call a no-op.
    stream : IO[str] | None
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
        from rich.progress import (
            BarColumn,
            Progress,
            TaskProgressColumn,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        console = _console(self._stream, self._force)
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

        Parameters
        ----------
        name : str
            The task's label.
        total : float
            The task's total, in the display's unit.

        Returns
        -------
        Callable[[float], None]
            ``update(done)``: set the units done (a no-op when the display is off).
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


class CampaignProgress:
    """Report a campaign's progress.

    Parameters
    ----------
    total : int
        Runs to do in this session.
    stream : IO[str] | None
        Where to write (default ``sys.stderr``).
    every_s : float
        Interval of the plain lines, s of wall time.
    enabled : bool
        False: report nothing (for library use and tests).
    """

    def __init__(
        self, total: int, stream: IO[str] | None = None, every_s: float = 10.0,
        enabled: bool = True,
    ) -> None:
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.every_s = every_s
        self.enabled = enabled and total > 0
        self.done = 0
        self.failed = 0
        self.simulated_s = 0.0
        self._start = time.perf_counter()
        self._last = self._start
        self._rich: Any = None
        self._task: Any = None
        if self.enabled and is_terminal(self.stream):
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                TextColumn,
                TimeRemainingColumn,
            )
            from rich.progress import Progress as RichProgress

            self._rich = RichProgress(
                TextColumn("campaign"), BarColumn(), MofNCompleteColumn(),
                TextColumn("{task.fields[failed]} failed"), TimeRemainingColumn(),
                TextColumn("{task.fields[speed]}"),
                console=_console(self.stream), transient=False,
            )
            self._task = self._rich.add_task("runs", total=total, failed=0, speed="")
            self._rich.start()

    def _speed(self) -> str:
        wall = max(time.perf_counter() - self._start, 1e-9)
        return f"{self.simulated_s / wall:.0f} sim-s/s"

    def _eta(self) -> str:
        if self.done == 0:
            return "?"
        wall = time.perf_counter() - self._start
        left = wall / self.done * (self.total - self.done)
        return f"{left:.0f} s"

    def line(self) -> str:
        """The plain progress line."""
        wall = time.perf_counter() - self._start
        return (
            f"campaign: {self.done}/{self.total} runs done, {self.failed} failed, "
            f"{wall:.0f} s elapsed, ETA {self._eta()}, {self._speed()}"
        )

    def update(self, ok: bool, simulated_s: float | None) -> None:
        """Count one finished run.

        Parameters
        ----------
        ok : bool
            The run finished without an error.
        simulated_s : float | None
            Its simulated seconds (None: not known, counted as 0).
        """
        self.done += 1
        self.failed += 0 if ok else 1
        self.simulated_s += simulated_s or 0.0
        if not self.enabled:
            return
        if self._rich is not None:
            self._rich.update(self._task, completed=self.done, failed=self.failed,
                              speed=self._speed())
            return
        now = time.perf_counter()
        if now - self._last >= self.every_s:
            self._last = now
            self.stream.write(self.line() + "\n")
            self.stream.flush()

    def close(self) -> None:
        """Finish the display (the last plain line)."""
        if not self.enabled:
            return
        if self._rich is not None:
            self._rich.stop()
            return
        self.stream.write(self.line() + "\n")
        self.stream.flush()
