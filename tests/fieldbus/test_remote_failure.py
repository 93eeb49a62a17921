"""The remote bus fails cleanly: a python-can-remote server killed or frozen by the test.

The server is a real ``can_remote`` process on a free 127.0.0.1 port (the OS picks
it); the test kills it (SIGKILL) or freezes it (SIGSTOP) and reads what the client
sees. A killed server is a :class:`BusError` naming the endpoint, and the python-can
buses are closed with it, so nothing is reported again at interpreter exit; a frozen
one is a :class:`BusTimeoutError` after ``receive_timeout_s`` and never holds
``shutdown`` for more than 2 s (the issue's bound, measured with the monotonic clock
around the call, no sleep).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator

import pytest

from ftcnet.errors import BusError, BusTimeoutError
from ftcnet.fieldbus import Codec, PythonCanBus
from ftcnet.fieldbus.pycan import SHUTDOWN_TIMEOUT_S

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="SIGSTOP/SIGKILL")

_SERVER_SCRIPT = (
    "import sys, uuid\n"
    "from can_remote import RemoteServer\n"
    "s = RemoteServer('127.0.0.1', 0, channel=f'fail-{uuid.uuid4()}', interface='virtual')\n"
    "print(s.server_port, flush=True)\n"
    "s.serve_forever()\n"
)


@pytest.fixture()
def server() -> Iterator[tuple[subprocess.Popen[str], str]]:
    proc = subprocess.Popen([sys.executable, "-c", _SERVER_SCRIPT],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()  # listening once it prints its port
        if not line.strip().isdigit():
            pytest.fail(f"remote server did not start: {line!r}")
        yield proc, f"ws://127.0.0.1:{int(line)}/"
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGCONT)
            proc.kill()
        proc.wait(10)


def _wait_stopped(pid: int, timeout_s: float = 10.0) -> None:
    """Return once the kernel reports process ``pid`` stopped (state ``T`` in
    /proc/pid/stat). SIGSTOP is delivered asynchronously: a server still running on the
    other core relayed one more frame, and the timeout the test expects did not come
    (once, under the suite's load). A wait on the state, bounded, not a sleep."""
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        try:
            with open(f"/proc/{pid}/stat") as fh:
                state = fh.read().rsplit(")", 1)[1].split()[0]
        except FileNotFoundError:
            return  # no /proc (not Linux): SIGSTOP as sent
        if state in ("T", "t"):
            return
        os.sched_yield()
    pytest.fail(f"process {pid} not stopped {timeout_s:g} s after SIGSTOP")


def _one_cycle(bus: PythonCanBus, ep_send: object, codec: Codec, cycle: int) -> None:
    ep_send.send(codec.encode("SYNC", None, {"cycle": cycle}))  # type: ignore[attr-defined]
    bus.transmit_window(cycle * 0.01)


def test_killed_server_is_a_bus_error(server):
    proc, url = server
    codec = Codec()
    bus = PythonCanBus("remote", url, receive_timeout_s=5.0)
    coord = bus.endpoint("coordinator")
    node = bus.endpoint("node1", accept=[0x080])
    _one_cycle(bus, coord, codec, 0)
    assert node.recv() is not None  # the link works before the kill
    proc.kill()
    proc.wait(10)
    with pytest.raises(BusError) as info:
        for c in range(1, 100):  # the first send or receive that meets the closed socket
            _one_cycle(bus, coord, codec, c)
    assert not isinstance(info.value, BusTimeoutError)  # a lost link, not a slow one
    assert "endpoint" in str(info.value)
    assert "\n" not in str(info.value)
    # every python-can bus of the adapter was closed with the link: later calls are a
    # BusError too, and shutdown has nothing left to wait for
    with pytest.raises(BusError):
        node.recv_wait(0.0)
    t0 = time.monotonic()
    bus.shutdown()
    assert time.monotonic() - t0 < 0.5


_CLIENT_SCRIPT = r"""
import sys
from ftcnet.errors import BusError
from ftcnet.fieldbus import Codec, PythonCanBus
codec = Codec()
bus = PythonCanBus("remote", sys.argv[1], receive_timeout_s=5.0)
coord = bus.endpoint("coordinator")
nodes = [bus.endpoint(f"node{i}", accept=[0x080]) for i in (1, 2, 3)]
try:
    for c in range(10**9):
        coord.send(codec.encode("SYNC", None, {"cycle": c % 65536}))
        bus.transmit_window(c * 0.01)
        if c == 0:
            print("ready", flush=True)
            sys.stdin.readline()  # the test kills the server, then answers
except BusError as exc:
    sys.stderr.write(f"{type(exc).__name__}: {exc}\n")
    sys.exit(1)
# no shutdown: interpreter exit must not report the dead buses again
"""


def test_killed_server_leaves_no_noise_at_exit(server):
    proc, url = server
    client = subprocess.Popen([sys.executable, "-c", _CLIENT_SCRIPT, url],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    try:
        assert client.stdout is not None and client.stdin is not None
        assert client.stdout.readline().strip() == "ready"
        proc.kill()
        proc.wait(10)
        client.stdin.write("go\n")
        client.stdin.flush()
        _, err = client.communicate(timeout=30)
    finally:
        if client.poll() is None:
            client.kill()
            client.wait(10)
    assert client.returncode == 1
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("BusError: ")
    assert "Exception ignored" not in err and "Traceback" not in err


def test_frozen_server_times_out_and_shutdown_is_bounded(server):
    proc, url = server
    codec = Codec()
    bus = PythonCanBus("remote", url, receive_timeout_s=0.3)
    coord = bus.endpoint("coordinator")
    nodes = [bus.endpoint(f"node{i}", accept=[0x080]) for i in (1, 2, 3)]
    _one_cycle(bus, coord, codec, 0)
    assert all(n.recv() is not None for n in nodes)
    os.kill(proc.pid, signal.SIGSTOP)
    _wait_stopped(proc.pid)
    with pytest.raises(BusTimeoutError):
        _one_cycle(bus, coord, codec, 1)  # nobody relays the frame any more
    t0 = time.monotonic()
    bus.shutdown()
    elapsed = time.monotonic() - t0
    assert SHUTDOWN_TIMEOUT_S <= 2.0
    assert elapsed < 2.0, f"shutdown took {elapsed:.2f} s with a frozen server"


def test_shutdown_of_a_live_server_is_acknowledged(server):
    """The bounded close still completes the websocket handshake with a live server:
    well within the bound, and the server keeps serving new clients."""
    _, url = server
    codec = Codec()
    for _ in range(2):
        bus = PythonCanBus("remote", url, receive_timeout_s=5.0)
        coord = bus.endpoint("coordinator")
        node = bus.endpoint("node1", accept=[0x080])
        _one_cycle(bus, coord, codec, 0)
        assert node.recv() is not None
        t0 = time.monotonic()
        bus.shutdown()
        assert time.monotonic() - t0 < SHUTDOWN_TIMEOUT_S
