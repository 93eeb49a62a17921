"""Bad input to the rig's commands: exit 2, one line naming it, nothing left running.

Every check runs before a process starts or a port is bound; the tests run the
command line in this process (``ftcnet.cli.main``) and look at this process's
children in /proc before and after.
"""

from __future__ import annotations

import os
import socket
from pathlib import Path

import pytest

from ftcnet.cli import main

SHORT = ["--set", "duration_s=1", "--set", "windows=[]"]


def children() -> set[int]:
    me = str(os.getpid())
    out = set()
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if stat.rsplit(")", 1)[1].split()[1] == me:
                out.add(int(d.name))
    return out


def one_line_exit_2(argv, capsys, *needles):
    before = children()
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err
    for n in needles:
        assert n in err, err
    assert children() <= before  # nothing started, nothing left
    return err


@pytest.mark.parametrize("cmd", [["hil"], ["node", "--id", "1"], ["coordinator"]])
def test_unknown_bus_spec(cmd, capsys):
    one_line_exit_2([cmd[0], "paper_normal", *SHORT, *cmd[1:], "--bus", "warp:9"], capsys,
                    "--bus", "warp")


def test_port_in_use(capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        one_line_exit_2(["hil", "paper_normal", *SHORT, "--port", str(port)], capsys,
                        f"--port {port}", "in use")


def test_node_id_not_in_scenario(capsys):
    one_line_exit_2(["node", "paper_normal", *SHORT, "--id", "4", "--bus",
                     "remote:ws://127.0.0.1:9/"], capsys, "--id 4", "no node 4")
    one_line_exit_2(["hil", "paper_normal", *SHORT, "--driver", "5=simulated"], capsys,
                    "no node 5")


def test_driver_no_plugin_provides(capsys):
    one_line_exit_2(["node", "paper_normal", *SHORT, "--id", "1", "--driver", "dac9000",
                     "--bus", "remote:ws://127.0.0.1:9/"], capsys, "dac9000", "ftcnet.drivers")
    one_line_exit_2(["hil", "paper_normal", *SHORT, "--driver", "2=dac9000"], capsys,
                    "dac9000", "ftcnet.drivers")


@pytest.mark.parametrize("speed", ["-1", "nan", "inf"])
def test_bad_speed(speed, capsys):
    one_line_exit_2(["hil", "paper_normal", *SHORT, "--speed", speed], capsys, "--speed")


def test_node_needs_the_server_url(capsys):
    one_line_exit_2(["node", "paper_normal", *SHORT, "--id", "1", "--bus", "remote"], capsys,
                    "remote:ws://")
