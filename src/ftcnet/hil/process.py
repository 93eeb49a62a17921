"""What every rig process shares: its signals, its ready line, its checked options.

Also the real-time scheduling of a part (:func:`set_realtime`, ``--rt-priority``): the
Linux ``SCHED_FIFO`` policy a rig's processes run under so that a frame's arrival wakes
its receiver before any ordinary process (docs/design.md §15.9).
"""

from __future__ import annotations

import contextlib
import gc
import math
import os
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from types import FrameType

from ftcnet.errors import InputError

__all__ = [
    "check_realtime_allowed",
    "check_rt_priority",
    "check_speed",
    "key_values",
    "part_signals",
    "realtime",
    "say",
    "scheduling",
    "set_realtime",
    "settle_heap",
]

#: The environment variables that set the BLAS libraries' thread count (read when numpy
#: loads them).
BLAS_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")



def check_speed(speed: float) -> float:
    """``speed`` if it is a finite number >= 0; InputError naming it otherwise.

    Parameters
    ----------
    speed : float
        The ``--speed`` value: 1 real time, 0 as fast as the parts allow.

    Returns
    -------
    float
        ``speed`` as a float.

    Raises
    ------
    InputError
        ``speed`` is not a finite number >= 0.
    """
    if not isinstance(speed, int | float) or not math.isfinite(speed) or speed < 0:
        raise InputError(f"--speed must be a finite number >= 0 (0: as fast as the parts "
                         f"allow), got {speed!r}")
    return float(speed)


def check_rt_priority(priority: int | None) -> int | None:
    """``priority`` if it is None or a SCHED_FIFO priority this system has.

    Parameters
    ----------
    priority : int or None
        The ``--rt-priority`` value; None for the ordinary scheduler.

    Returns
    -------
    int or None
        ``priority``.

    Raises
    ------
    InputError
        Not an integer in the policy's range, or a system without ``SCHED_FIFO``.
    """
    if priority is None:
        return None
    if not hasattr(os, "sched_setscheduler") or not hasattr(os, "SCHED_FIFO"):
        raise InputError("--rt-priority needs the SCHED_FIFO policy of Linux; this "
                         "system has none")
    lo = os.sched_get_priority_min(os.SCHED_FIFO)
    hi = os.sched_get_priority_max(os.SCHED_FIFO)
    if isinstance(priority, bool) or not isinstance(priority, int) or not lo <= priority <= hi:
        raise InputError(f"--rt-priority must be an integer in {lo}..{hi} (SCHED_FIFO), "
                         f"got {priority!r}")
    return priority


def set_realtime(priority: int | None) -> None:
    """Put the calling thread under ``SCHED_FIFO`` at ``priority`` (None: leave it).

    Called first thing in a part, before it starts a thread: the threads it starts
    later, and the processes it forks, inherit the policy.

    Parameters
    ----------
    priority : int or None
        1..99 (:func:`check_rt_priority`); None changes nothing.

    Raises
    ------
    InputError
        A bad priority, or a process not allowed to use the policy (neither root nor
        ``CAP_SYS_NICE``, or an ``RLIMIT_RTPRIO`` below ``priority``).
    """
    prio = check_rt_priority(priority)
    if prio is None:
        return
    if "numpy" not in sys.modules:
        # one BLAS thread: OpenBLAS's idle workers spin, and spinning threads under
        # SCHED_FIFO take the cores from every other part (docs/design.md §15.9)
        for var in BLAS_THREAD_VARS:
            os.environ.setdefault(var, "1")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
    except PermissionError:
        raise InputError(f"--rt-priority {priority}: this process may not use SCHED_FIFO "
                         "(run as root, give the interpreter CAP_SYS_NICE, or raise "
                         "RLIMIT_RTPRIO)") from None


@contextlib.contextmanager
def realtime(priority: int | None) -> Iterator[None]:
    """The calling thread under ``SCHED_FIFO`` at ``priority`` while the block runs,
    its own policy put back after (None: nothing changes).

    Threads started inside the block inherit the policy (the rig's ``--bus virtual``
    parts).

    Parameters
    ----------
    priority : int or None
        As for :func:`set_realtime`.

    Raises
    ------
    InputError
        As :func:`set_realtime` would.
    """
    if check_rt_priority(priority) is None:
        yield
        return
    saved = (os.sched_getscheduler(0), os.sched_getparam(0))
    set_realtime(priority)
    try:
        yield
    finally:
        os.sched_setscheduler(0, *saved)


def check_realtime_allowed(priority: int | None) -> None:
    """Raise now if ``priority`` could not be set in a part (the rig's early check):
    tries it on the calling thread (:func:`realtime`).

    Parameters
    ----------
    priority : int or None
        As for :func:`set_realtime`.

    Raises
    ------
    InputError
        As :func:`set_realtime` would.
    """
    with realtime(priority):
        pass


def settle_heap() -> None:
    """Collect the garbage of start-up, then freeze what is left (:func:`gc.freeze`).

    A part holds some million objects once it is up (numpy, scipy, the scenario, its
    parts); the collector's full collection, triggered by a count of allocations and so
    at the same cycle in every node, scanned them all and paused each node for some
    100 ms, three cycles and more without a STATUS. Frozen objects are never scanned:
    the pauses are those of what the run itself allocates (docs/design.md §15.9).
    """
    gc.collect()
    gc.freeze()


def scheduling(pid: int) -> dict[str, object] | None:
    """The scheduling policy and real-time priority the kernel gives process ``pid``.

    Parameters
    ----------
    pid : int
        A live process.

    Returns
    -------
    dict or None
        ``{"policy": "SCHED_FIFO" | "SCHED_OTHER" | ..., "rt_priority": int}``; None
        where the system cannot tell (no such process, no ``sched_getscheduler``).
    """
    if not hasattr(os, "sched_getscheduler"):
        return None
    try:
        policy = os.sched_getscheduler(pid)
        prio = os.sched_getparam(pid).sched_priority
    except OSError:
        return None
    names = {getattr(os, n): n for n in ("SCHED_OTHER", "SCHED_FIFO", "SCHED_RR",
                                          "SCHED_BATCH", "SCHED_IDLE") if hasattr(os, n)}
    return {"policy": names.get(policy, str(policy)), "rt_priority": prio}


def key_values(items: Sequence[str], option: str) -> dict[str, str]:
    """``KEY=VALUE`` strings as a dict; InputError naming the option otherwise.

    Parameters
    ----------
    items : Sequence[str]
        The ``KEY=VALUE`` strings (keys and values stripped).
    option : str
        The option's name, for the message.

    Returns
    -------
    dict[str, str]
        Value by key (the last of a key given twice).

    Raises
    ------
    InputError
        An item without ``=`` or with an empty key.
    """
    out: dict[str, str] = {}
    for it in items:
        key, sep, value = it.partition("=")
        if not sep or not key.strip():
            raise InputError(f"{option} must be KEY=VALUE, got {it!r}")
        out[key.strip()] = value.strip()
    return out


def part_signals() -> threading.Event:
    """An event SIGTERM and SIGINT set (a part ends its run cleanly on either)."""
    stop = threading.Event()

    def _stop(_sig: int, _frame: FrameType | None) -> None:
        stop.set()

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _stop)
        signal.signal(signal.SIGINT, _stop)
    return stop


def say(line: str, quiet: bool = False) -> None:
    """Print a part's status line: stdout (the rig reads it), stderr with ``--json``.

    Parameters
    ----------
    line : str
        The line, without its newline.
    quiet : bool, optional
        Write to stderr instead (``--json``); default False.
    """
    stream = sys.stderr if quiet else sys.stdout
    stream.write(line + "\n")
    stream.flush()
