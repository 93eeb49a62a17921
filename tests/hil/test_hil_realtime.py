"""Real-time scheduling of the rig's processes (``--rt-priority``, SCHED_FIFO).

The priority range is the kernel's (``os.sched_get_priority_min/max``); what a process
runs under is read back from the kernel (``os.sched_getscheduler`` of its pid), not
from the part's own word. Where this machine may not use SCHED_FIFO (neither root nor
CAP_SYS_NICE) the same commands must refuse at once with exit 2 and one line naming
the option: each test asserts whichever of the two the kernel allows.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from test_hil_cli import SHORT, one_line_exit_2

from ftcnet.errors import InputError
from ftcnet.hil.process import check_rt_priority, scheduling

pytestmark = pytest.mark.skipif(not hasattr(os, "SCHED_FIFO"), reason="no SCHED_FIFO here")


def _allowed() -> bool:
    """Whether this process may use SCHED_FIFO (tried in a child, never here)."""
    code = "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))"
    return subprocess.run([sys.executable, "-c", code], capture_output=True).returncode == 0


@pytest.mark.parametrize("bad", [0, 100, -3, True, 2.5])
def test_a_priority_outside_the_kernels_range_is_refused(bad):
    lo = os.sched_get_priority_min(os.SCHED_FIFO)
    hi = os.sched_get_priority_max(os.SCHED_FIFO)
    assert (lo, hi) == (1, 99)  # Linux
    with pytest.raises(InputError, match=r"--rt-priority must be an integer in 1\.\.99"):
        check_rt_priority(bad)
    assert check_rt_priority(None) is None
    assert check_rt_priority(hi) == hi


URL = ["--bus", "remote:ws://127.0.0.1:9/"]


@pytest.mark.parametrize("cmd", [["hil"], ["node", "--id", "1", *URL], ["coordinator", *URL]])
def test_every_rig_command_refuses_a_bad_priority(cmd, capsys):
    one_line_exit_2([cmd[0], "paper_normal", *SHORT, *cmd[1:], "--rt-priority", "0"], capsys,
                    "--rt-priority", "1..99")


def test_the_part_runs_under_the_policy_the_kernel_reports():
    code = ("import os, json; from ftcnet.hil.process import set_realtime, scheduling; "
            "set_realtime(7); print(json.dumps(scheduling(0)))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if _allowed():
        assert p.returncode == 0, p.stderr
        assert json.loads(p.stdout) == {"policy": "SCHED_FIFO", "rt_priority": 7}
    else:
        assert "--rt-priority 7: this process may not use SCHED_FIFO" in p.stderr
    assert scheduling(os.getpid())["policy"] == "SCHED_OTHER"  # this process untouched


def test_every_process_of_the_rig_runs_under_sched_fifo(tmp_path):
    out = tmp_path / "out"
    p = subprocess.run(
        [sys.executable, "-m", "ftcnet", "hil", "paper_normal", *SHORT, "--speed", "0",
         "--status-wait", "30", "--can-log", "asc", "--rt-priority", "3", "--out", str(out),
         "--json"], capture_output=True, text=True, timeout=300)
    if not _allowed():
        assert p.returncode == 2
        assert p.stderr.count("\n") == 1 and "--rt-priority 3" in p.stderr
        return
    assert p.returncode == 0, p.stderr
    procs = json.loads((out / "summary.json").read_text())["hil"]["processes"]
    assert set(procs) == {"server", "listener", "node1", "node2", "node3", "coordinator"}
    for name, info in procs.items():
        assert info["scheduling"] == {"policy": "SCHED_FIFO", "rt_priority": 3}, name
    assert scheduling(os.getpid())["policy"] == "SCHED_OTHER"  # the caller untouched
