"""Helpers of the rig tests: transports, the plugin's folder, the rig as a process."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

PLUGIN_DIR = Path(__file__).resolve().parent / "plugin"
VCAN = "vcan0"


def vcan_available() -> bool:
    """Whether the kernel has the ``vcan0`` SocketCAN interface up."""
    return Path(f"/sys/class/net/{VCAN}").exists()


#: Transports the rig tests run on: remote always, socketcan where vcan0 exists.
TRANSPORTS = [
    "remote",
    pytest.param(f"socketcan:{VCAN}", marks=pytest.mark.skipif(
        not vcan_available(),
        reason=f"no {VCAN} SocketCAN interface in this kernel (modprobe vcan; "
        f"ip link add dev {VCAN} type vcan; ip link set up {VCAN}): the remote bus "
        "carries these tests")),
]


def child_env(plugin_path: str | None = None) -> dict[str, str]:
    env = dict(os.environ)
    if plugin_path:
        env["PYTHONPATH"] = os.pathsep.join(
            [plugin_path, *filter(None, [env.get("PYTHONPATH")])])
    return env


def alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie does not)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def wait_for(pred: Any, timeout_s: float, what: str) -> None:
    """Poll ``pred`` (I/O of other processes) until true; fail naming ``what``."""
    end = time.monotonic() + timeout_s
    while not pred():
        if time.monotonic() > end:
            pytest.fail(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.05)


class RigProc:
    """A running ``ftcnet hil`` process and its work folder."""

    def __init__(self, args: list[str], work: Path, env: dict[str, str],
                 preexec_fn: Callable[[], Any] | None = None) -> None:
        self.work = work
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "ftcnet", "hil", *args, "--work", str(work)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
            preexec_fn=preexec_fn,
        )

    def pids(self, timeout_s: float = 180.0) -> dict[str, int]:
        """The rig's processes once all are up (``rig.json``)."""
        path = self.work / "rig.json"
        wait_for(lambda: path.exists() or self.proc.poll() is not None, timeout_s,
                 "the rig's processes to come up")
        if not path.exists():
            _out, err = self.proc.communicate()
            pytest.fail(f"ftcnet hil ended before it was up: {err}")
        return dict(json.loads(path.read_text())["pids"])

    def rows(self, node: int) -> int:
        """Cycles node ``node`` has recorded (its trace file, flushed every 10)."""
        p = self.work / f"node{node}.trace"
        return p.stat().st_size // (8 * 12) if p.exists() else 0

    def finish(self, timeout_s: float = 180.0) -> tuple[int, str, str]:
        out, err = self.proc.communicate(timeout=timeout_s)
        return self.proc.returncode, out, err

    def kill_all(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)
        path = self.work / "rig.json"
        if path.exists():
            for pid in json.loads(path.read_text())["pids"].values():
                if alive(pid):
                    with contextlib.suppress(ProcessLookupError):
                        os.kill(pid, signal.SIGKILL)


