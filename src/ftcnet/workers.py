"""Worker processes that die with the process that started them.

A ``ProcessPoolExecutor`` worker waits for its next task on a pipe whose write end
it inherited itself (fork), so when the parent is killed (SIGKILL: no cleanup runs)
the worker never sees the end of the pipe and waits forever, an orphan. Every
worker that :func:`worker_pool` starts runs :func:`die_with_parent` first: a daemon
thread that waits on a pidfd of the parent (Linux >= 5.3, ``os.pidfd_open``) and
ends the worker with ``os._exit`` when the parent is gone; the kernel reports the
parent's death, nothing polls. Where there is no pidfd (other systems), the thread
checks ``os.getppid()`` once a second instead.

This module is layer 1 (it imports nothing of ftcnet).
"""

from __future__ import annotations

import contextlib
import os
import select
import threading
from concurrent.futures import ProcessPoolExecutor
from typing import Any

__all__ = ["ORPHAN_EXIT_CODE", "die_with_parent", "worker_pool"]

#: The exit status of a worker whose parent died (EX_SOFTWARE of sysexits.h).
ORPHAN_EXIT_CODE = 70


def _watch_pidfd(fd: int) -> None:
    with contextlib.suppress(OSError, ValueError):
        select.select([fd], [], [])  # readable once the process has exited
    os._exit(ORPHAN_EXIT_CODE)


def _watch_ppid(ppid: int) -> None:
    stop = threading.Event()
    while os.getppid() == ppid:  # an orphan is adopted: its parent pid changes
        stop.wait(1.0)
    os._exit(ORPHAN_EXIT_CODE)


def die_with_parent(parent_pid: int) -> None:
    """End this process (exit code :data:`ORPHAN_EXIT_CODE`) when ``parent_pid`` exits.

    Parameters
    ----------
    parent_pid : int
        The process whose death ends this one (the pool's owner).
    """
    pidfd_open = getattr(os, "pidfd_open", None)
    if pidfd_open is not None:
        try:
            fd = pidfd_open(parent_pid)
        except ProcessLookupError:  # gone before the watch began
            os._exit(ORPHAN_EXIT_CODE)
        except OSError:  # no pidfd in this kernel (ENOSYS), not permitted
            pass
        else:
            threading.Thread(target=_watch_pidfd, args=(fd,), daemon=True,
                             name="ftcnet-parent-watch").start()
            return
    threading.Thread(target=_watch_ppid, args=(os.getppid(),), daemon=True,
                     name="ftcnet-parent-watch").start()


def _start_worker(parent_pid: int, initializer: Any, initargs: tuple[Any, ...]) -> None:
    die_with_parent(parent_pid)
    if initializer is not None:
        initializer(*initargs)


def worker_pool(
    max_workers: int, initializer: Any = None, initargs: tuple[Any, ...] = (),
    mp_context: Any = None,
) -> ProcessPoolExecutor:
    """A process pool whose workers die with this process (:func:`die_with_parent`).

    Parameters
    ----------
    max_workers : int
        Number of worker processes.
    initializer : callable or None
        Called as ``initializer(*initargs)`` in each worker after the parent watch
        starts (as ``ProcessPoolExecutor``'s own ``initializer``).
    initargs : tuple
        Its arguments.
    mp_context : multiprocessing.context.BaseContext or None
        How the workers start (``ProcessPoolExecutor``'s own ``mp_context``; None: the
        platform's default). A process with threads of its own (a Dask worker's event
        loop) spawns them: a fork copies locks other threads may hold.
    """
    return ProcessPoolExecutor(
        max_workers=max_workers, mp_context=mp_context, initializer=_start_worker,
        initargs=(os.getpid(), initializer, initargs),
    )
