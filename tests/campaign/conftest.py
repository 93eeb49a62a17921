"""Shared pieces of the campaign tests: small specs on short runs, a real Dask cluster.

The specs run the paper's reference for a few seconds (a run takes a fraction of a
second), so a campaign of eight runs takes seconds. The external cluster is a real
``dask scheduler`` and ``dask worker`` started as processes on 127.0.0.1 (free ports)
and stopped after the module's tests.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from ftcnet.campaign.runner import WORKER_CONFIG

#: A campaign of 8 runs of 4 s: two fault-free seeds, two drawn resistance faults and
#: their fault-free twins, one run whose two loss-of-effectiveness faults overlap on
#: actuator 1 (valid for the schema, refused by the plant when the engine is built:
#: it raises in the worker) and its twin.
SMALL_SPEC = """
name = "small"
scenario = "paper_normal"
seed = 5

[set]
duration_s = 4.0
windows = [{ name = "after", start_s = 2.5, end_s = 4.0 }]

[[cases]]
name = "fault_free"
[cases.axes]
seed = [1, 2]

[[cases]]
name = "resistance"
count = 2
[cases.draws]
seed = { integers = [100, 199] }
"faults.0" = { choice = [{ kind = "resistance", resistance_ohm = { uniform = [7.75, 46.5] } }] }
"faults.0.actuator" = { integers = [1, 3] }
"faults.0.onset_s" = { uniform = [1.5, 2.5] }

[[cases]]
name = "overlap"
[cases.set]
seed = 7
faults = [
    { kind = "loss_of_effectiveness", actuator = 1, onset_s = 1.0, gamma = 0.5 },
    { kind = "loss_of_effectiveness", actuator = 1, onset_s = 2.0, gamma = 0.7 },
]
"""


def write_spec(folder: Path, text: str = SMALL_SPEC, name: str = "small.toml") -> Path:
    """Write a spec file into ``folder`` and return its path."""
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _stop(proc: subprocess.Popen[bytes]) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)


def _env_of(config: dict[str, object]) -> dict[str, str]:
    """Dask's environment variables for dotted config keys (DASK_A__B_C for a.b-c)."""
    return {
        "DASK_" + "__".join(part.upper().replace("-", "_") for part in key.split(".")):
        str(value) for key, value in config.items()
    }


@contextlib.contextmanager
def external_cluster() -> Iterator[tuple[str, subprocess.Popen[bytes]]]:
    """A real ``dask scheduler`` and one ``dask worker`` process, stopped after.

    Yields the scheduler's address and its process.
    """
    dask = str(Path(sys.executable).parent / "dask")
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    sched = subprocess.Popen(
        [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        start_new_session=True, **quiet,  # type: ignore[call-overload]
    )
    worker = None
    try:
        # started as the README tells a user to start a worker of their own cluster:
        # with the LocalCluster's settings, a non-daemonic worker among them, so that
        # its runs compute in a process of its own (ftcnet.campaign.runner.RunProcess)
        env = {**os.environ, **_env_of(WORKER_CONFIG)}
        worker = subprocess.Popen(
            [dask, "worker", address, "--nworkers", "1", "--nthreads", "1",
             "--host", "127.0.0.1", "--no-dashboard"],
            start_new_session=True, env=env, **quiet,  # type: ignore[call-overload]
        )
        from distributed import Client

        with Client(address, timeout="60s") as client:
            client.wait_for_workers(1, timeout=120)
        yield address, sched
    finally:
        if worker is not None:
            _stop(worker)
        _stop(sched)


@pytest.fixture(scope="module")
def dask_cluster() -> Iterator[str]:
    """A real ``dask scheduler`` and one ``dask worker`` process; yields the address."""
    with external_cluster() as (address, _):
        yield address
