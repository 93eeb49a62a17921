"""Worker processes die with their parent (issue item 3).

The parent is a real process: ``ftcnet reproduce`` (which runs its scenarios in a
pool of 2 workers), or a small script with a :func:`worker_pool`; the test finds its
worker processes in /proc, SIGKILLs the parent (no cleanup of its own runs) and waits
on a pidfd of each worker until the kernel reports its exit, with a 20 s bound. A
worker that outlived its parent would be an orphan blocked on its task pipe forever
(two of them were, before).
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ftcnet.workers import ORPHAN_EXIT_CODE, worker_pool

pytestmark = pytest.mark.skipif(
    not hasattr(os, "pidfd_open") or not Path("/proc/self/stat").exists(),
    reason="Linux /proc and pidfd",
)


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        ppid = int(stat[stat.rindex(")") + 2 :].split()[1])
        if ppid == pid:
            out.append(int(d.name))
    return out


def _wait_children(pid: int, n: int, proc: subprocess.Popen[str]) -> list[int]:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        kids = _children(pid)
        if len(kids) >= n:
            return kids
        if proc.poll() is not None:
            pytest.fail(f"parent exited ({proc.returncode}) before starting {n} workers")
        select.select([], [], [], 0.02)  # waiting for the other process to fork
    pytest.fail(f"no {n} workers of {pid} within 60 s")


def _assert_all_exit(pids: list[int], timeout_s: float = 20.0) -> None:
    fds = []
    for pid in pids:
        try:
            fds.append(os.pidfd_open(pid))
        except ProcessLookupError:
            continue  # already gone
    try:
        deadline = time.monotonic() + timeout_s
        pending = list(fds)
        while pending and (left := deadline - time.monotonic()) > 0:
            ready, _, _ = select.select(pending, [], [], left)
            pending = [fd for fd in pending if fd not in ready]
        assert not pending, f"{len(pending)} worker(s) outlived their parent"
    finally:
        for fd in fds:
            os.close(fd)


_POOL_SCRIPT = r"""
import threading
from ftcnet.workers import worker_pool
def block(_):
    threading.Event().wait()  # a task that never ends
with worker_pool(2) as pool:
    futures = [pool.submit(block, i) for i in range(2)]
    print("started", flush=True)
    futures[0].result()
"""


def test_pool_workers_die_with_a_killed_parent():
    proc = subprocess.Popen([sys.executable, "-c", _POOL_SCRIPT],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "started"
        workers = _wait_children(proc.pid, 2, proc)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
        _assert_all_exit(workers)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)


def test_reproduce_workers_die_with_a_killed_parent(tmp_path):
    proc = subprocess.Popen(
        [sys.executable, "-m", "ftcnet", "reproduce", "--no-figures",
         "--out", str(tmp_path / "out")],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, text=True,
    )
    try:
        workers = _wait_children(proc.pid, 2, proc)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
        _assert_all_exit(workers)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)


def test_a_worker_of_a_dead_parent_exits_at_once():
    """The parent died before the watch began: the worker ends with ORPHAN_EXIT_CODE."""
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait(10)
    code = subprocess.run(
        [sys.executable, "-c",
         f"from ftcnet.workers import die_with_parent\ndie_with_parent({gone.pid})\n"
         "import sys; sys.exit(0)"],
        timeout=30, check=False,
    ).returncode
    assert code == ORPHAN_EXIT_CODE


def test_pool_still_computes():
    with worker_pool(2) as pool:
        assert sorted(pool.map(abs, [-3, 2, -1])) == [1, 2, 3]
