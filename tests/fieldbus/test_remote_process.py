"""A node in another process over python-can-remote (the cross-process bus of
docs/design.md §5): the same codec and E2E code on both sides of a process boundary.

The server runs in a subprocess (conftest.py); the node runs in a second subprocess
and answers each SYNC with a STATUS whose length is 100 mm + the cycle number. The
waits are for I/O from the other process, bounded by a timeout, not for simulated
behaviour.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from ftcnet.fieldbus import Codec, E2EReceiver, PythonCanBus, stuffed_frame_bits

NODE_SCRIPT = r"""
import sys
from ftcnet.fieldbus import Codec, E2ESender, PythonCanBus
url = sys.argv[1]
codec = Codec()
tx = E2ESender()
with PythonCanBus("remote", url) as bus:
    ep = bus.endpoint("node1", accept=[0x080])
    print("ready", flush=True)
    done = 0
    while done < 3:
        f = ep.recv_wait(20.0)
        if f is None:
            sys.exit("no SYNC")
        c = codec.decode(f).signals["cycle"]
        ep.send(codec.encode("STATUS", 1, {"length_mm": 100.0 + c, "velocity_mm_s": 0.0,
                                           "voltage_v": 0.0, "perf_index_mm_s": c}, e2e=tx))
        bus.transmit_window(c * 0.01 + 0.001)
        done += 1
"""


def test_node_in_another_process(remote_server_process):
    url = remote_server_process
    node = subprocess.Popen([sys.executable, "-c", NODE_SCRIPT, url],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert node.stdout is not None
        assert node.stdout.readline().strip() == "ready"
        codec = Codec()
        rx = E2EReceiver(codec)
        got = []
        with PythonCanBus("remote", url) as bus:
            coord = bus.endpoint("coordinator", accept=[0x181])
            for c in range(3):
                coord.send(codec.encode("SYNC", None, {"cycle": c}))
                bus.transmit_window(c * 0.01)
                f = coord.recv_wait(20.0)
                assert f is not None, "no STATUS from the node process"
                d = rx.receive(f)
                assert d is not None
                bits = stuffed_frame_bits(f.arbitration_id, f.data)
                got.append((d.signals["length_mm"], d.signals["alive"],
                            f.timestamp - (c * 0.01 + 0.001 + (bits - 3) * 2e-6)))
        assert [(g[0], g[1]) for g in got] == [(100.0, 0), (101.0, 1), (102.0, 2)]
        # the node stamped its frames in its own simulated time, 1 ms into each cycle,
        # plus the frame's bit time at 500 kbit/s; remote keeps the timestamp
        assert [g[2] for g in got] == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
        assert node.wait(20) == 0
    finally:
        if node.poll() is None:
            node.kill()
        node.wait(10)
