"""Progress of a campaign on stderr: a rich progress bar on a terminal, lines otherwise.

Both show runs done and failed, the estimated time to go and the simulated seconds per
wall second. The plain form (a log file, a CI job) prints one line every
``every_s`` seconds of wall time and a last one at the end.
"""

from __future__ import annotations

import sys
import time
from typing import IO, Any

__all__ = ["Progress"]


class Progress:
    """Report a campaign's progress.

    Parameters
    ----------
    total : int
        Runs to do in this session.
    stream : file, optional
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
        if self.enabled and getattr(self.stream, "isatty", lambda: False)():
            from rich.console import Console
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
                console=Console(file=self.stream), transient=False,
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
        """Count one finished run."""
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
