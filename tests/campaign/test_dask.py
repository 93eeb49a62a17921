"""Campaigns on real Dask clusters: a LocalCluster of 2 worker processes, an external
``dask scheduler`` / ``dask worker`` used by address, and a campaign killed with SIGKILL
then resumed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import psutil
import pytest

from ftcnet.campaign.runner import run_campaign
from ftcnet.campaign.spec import CampaignError, load_campaign
from ftcnet.campaign.store import read_runs
from ftcnet.cli import main

from .conftest import external_cluster, write_spec

#: Columns that depend on the machine, not on the run.
TIMING = ("wall_s",)


def _rows(folder: Path) -> dict[str, dict[str, Any]]:
    return {
        r["key"]: {k: v for k, v in r.items() if k not in TIMING}
        for r in read_runs(folder).to_pylist()
    }


def test_two_workers_and_an_external_cluster_give_the_same_table(
    tmp_path: Path, dask_cluster: str, capsys: pytest.CaptureFixture[str]
) -> None:
    spec_path = write_spec(tmp_path)
    spec = load_campaign(spec_path)
    plan = spec.plan()
    assert len(plan) == 8
    a = run_campaign(spec, tmp_path / "a", workers=2, progress=False, plan=plan)
    assert (a.workers, a.planned, a.ran, a.failed) == (2, 8, 8, 1)
    import ftcnet.sim.engine

    # the workers run the build this process imports (they inherit its environment)
    here = str(ftcnet.sim.engine.__file__).endswith((".so", ".pyd"))
    assert a.worker_compiled == [here, here]
    # the same spec on the external cluster (one worker), from the command line
    rc = main(["campaign", "run", str(spec_path), "--out", str(tmp_path / "b"),
               "--scheduler", dask_cluster, "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["workers"] == 1 and out["ran"] == 8 and out["failed"] == 1
    assert out["scheduler"] == dask_cluster
    ra, rb = _rows(tmp_path / "a"), _rows(tmp_path / "b")
    assert set(ra) == {p.key for p in plan}
    assert ra == rb  # every value of every row, whatever the number of workers
    # the run that raised is stored with its error, the others went on
    (bad,) = [r for r in ra.values() if not r["ok"]]
    assert bad["case"] == "overlap" and bad["error_class"] == "FaultError"
    assert "overlaps" in bad["error_message"]
    assert sum(r["ok"] for r in ra.values()) == 7


SLOW_SPEC = """
name = "killed"
scenario = "paper_normal"
seed = 1
[set]
duration_s = 15.0
windows = []
[axes]
seed = { integers = [1, 10] }
"""


def _session_processes(sid: int) -> list[psutil.Process]:
    out = []
    for p in psutil.process_iter():
        try:
            if os.getsid(p.pid) == sid:
                out.append(p)
        except (ProcessLookupError, psutil.NoSuchProcess, PermissionError):
            continue
    return out


@pytest.mark.slow  # about 15 s alone, 35 s on the shared machine: two cluster starts
def test_resume_after_sigkill_keeps_every_row_and_runs_only_the_rest(
    tmp_path: Path, dask_cluster: str, capsys: pytest.CaptureFixture[str]
) -> None:
    spec_path = write_spec(tmp_path, SLOW_SPEC, "killed.toml")
    out = tmp_path / "out"
    ftcnet = str(Path(sys.executable).parent / "ftcnet")
    proc = subprocess.Popen(
        [ftcnet, "campaign", "run", str(spec_path), "--out", str(out), "--workers", "1",
         "--batch", "1"],
        start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 180.0
        while not list((out / "runs").glob("part-*.parquet")):  # the first stored batch
            assert proc.poll() is None, "the campaign ended before a batch was stored"
            assert time.monotonic() < deadline, "no batch stored in 180 s"
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the campaign and its cluster's processes
        proc.wait(timeout=30)
    psutil.wait_procs(_session_processes(proc.pid), timeout=30)
    assert _session_processes(proc.pid) == []  # no orphan worker
    before = _rows(out)
    assert 1 <= len(before) < 10
    rc = main(["campaign", "run", str(spec_path), "--out", str(out), "--resume",
               "--scheduler", dask_cluster, "--json"])
    data = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert data["skipped"] == len(before) and data["ran"] == 10 - len(before)
    after = _rows(out)
    assert set(after) == {p.key for p in load_campaign(spec_path).plan()}
    assert all(after[k] == v for k, v in before.items())  # stored rows kept as they were
    # resuming a complete campaign runs nothing; without --resume the folder is refused
    rc = main(["campaign", "run", str(spec_path), "--out", str(out), "--resume",
               "--scheduler", dask_cluster, "--json"])
    assert rc == 0 and json.loads(capsys.readouterr().out)["ran"] == 0
    assert main(["campaign", "run", str(spec_path), "--out", str(out), "--workers", "1"]) == 2
    assert "use --resume" in capsys.readouterr().err


@pytest.mark.parametrize("address", ["foo", "tcp://127.0.0.1:port", "nosuch://h:1"])
def test_a_malformed_scheduler_address_exits_2_before_anything(
    tmp_path: Path, address: str, capsys: pytest.CaptureFixture[str]
) -> None:
    spec_path = write_spec(tmp_path)
    rc = main(["campaign", "run", str(spec_path), "--out", str(tmp_path / "o"),
               "--scheduler", address])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err and "not a scheduler address" in err
    assert not (tmp_path / "o").exists()  # no folder left behind


FLUSH_SPEC = """
name = "flush"
scenario = "paper_normal"
seed = 1
[set]
windows = []
[[cases]]
name = "short"
[cases.set]
duration_s = 1.0
[[cases]]
name = "long"
[cases.set]
duration_s = 150.0
"""


def test_a_finished_row_is_on_disk_within_the_flush_interval(tmp_path: Path) -> None:
    # a batch of 100 rows never fills: the short run's row must be written 0.2 s after
    # it finished, while the long run (seconds of wall time) is still running
    spec_path = write_spec(tmp_path, FLUSH_SPEC, "flush.toml")
    out = tmp_path / "out"
    ftcnet = str(Path(sys.executable).parent / "ftcnet")
    proc = subprocess.Popen(
        [ftcnet, "campaign", "run", str(spec_path), "--out", str(out), "--workers", "1",
         "--batch", "100", "--flush", "0.2"],
        start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 180.0
        while not (parts := list((out / "runs").glob("part-*.parquet"))):
            assert proc.poll() is None, "the campaign ended before a batch was stored"
            assert time.monotonic() < deadline, "no batch stored in 180 s"
            time.sleep(0.02)
        assert proc.poll() is None  # the long run is still running
        assert [r["case"] for r in read_runs(out).to_pylist()] == ["short"]
        assert len(parts) == 1
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    psutil.wait_procs(_session_processes(proc.pid), timeout=30)


@pytest.mark.slow  # two cluster starts and a lost scheduler: about 20-40 s
def test_runs_lost_with_the_scheduler_are_not_stored_and_resume_runs_them(
    tmp_path: Path, dask_cluster: str
) -> None:
    spec_path = write_spec(tmp_path, SLOW_SPEC, "killed.toml")
    spec = load_campaign(spec_path)
    out = tmp_path / "out"

    def kill_scheduler_after_first_batch(sched: subprocess.Popen[bytes]) -> None:
        deadline = time.monotonic() + 180.0
        while not list((out / "runs").glob("part-*.parquet")) and time.monotonic() < deadline:
            time.sleep(0.02)
        os.killpg(sched.pid, signal.SIGKILL)

    with external_cluster() as (address, sched):
        killer = threading.Thread(target=kill_scheduler_after_first_batch, args=(sched,))
        killer.start()
        try:
            with pytest.raises(CampaignError, match="the cluster lost them"):
                run_campaign(spec, out, scheduler=address, batch_size=1, flush_s=0.0,
                             progress=False)
        finally:
            killer.join()
    before = read_runs(out).to_pylist()
    assert 1 <= len(before) < 10
    assert all(r["ok"] for r in before)  # no cancelled future stored as a failed run
    again = run_campaign(spec, out, scheduler=dask_cluster, resume=True, progress=False)
    assert (again.skipped, again.ran, again.failed) == (len(before), 10 - len(before), 0)
    assert set(_rows(out)) == {p.key for p in spec.plan()}


def test_an_unreachable_scheduler_leaves_no_folder_behind(tmp_path: Path) -> None:
    from .conftest import free_port

    spec = load_campaign(write_spec(tmp_path))
    out = tmp_path / "o"
    address = f"tcp://127.0.0.1:{free_port()}"  # nothing listens there
    with pytest.raises(CampaignError, match="cannot connect"):
        run_campaign(spec, out, scheduler=address, progress=False, connect_timeout_s=1.0)
    assert not out.exists()
    # nor does it write into an empty folder that was already there
    out.mkdir()
    with pytest.raises(CampaignError, match="cannot connect"):
        run_campaign(spec, out, scheduler=address, progress=False, connect_timeout_s=1.0)
    assert list(out.iterdir()) == []


def _engine_imported() -> bool:
    return "ftcnet.sim.engine" in sys.modules


def test_a_worker_that_joins_late_is_prepared_as_the_others() -> None:
    # Dask's own LocalCluster: daemonic workers, which may not have children, compute
    # the runs in their own task thread and import the engine themselves
    from distributed import Client, LocalCluster

    from ftcnet.campaign.runner import _check_workers

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as cluster, Client(cluster) as client:
        client.wait_for_workers(1, timeout=120)
        assert list(client.run(_engine_imported).values()) == [False]  # a fresh worker
        _check_workers(client, None)
        assert list(client.run(_engine_imported).values()) == [True]
        cluster.scale(2)
        client.wait_for_workers(2, timeout=120)
        assert list(client.run(_engine_imported).values()) == [True, True]


def _periodic_ms(dask_worker: Any) -> dict[str, float]:
    return {k: float(pc.callback_time) for k, pc in dask_worker.periodic_callbacks.items()}


def test_the_local_cluster_workers_run_without_the_profiler_and_with_slow_monitors() -> None:
    # what the LocalCluster's nanny hands its worker processes, read off the running
    # workers' own periodic callbacks (Dask's defaults: a profile sample every 10 ms,
    # a tick every 20 ms, the memory monitor every 100 ms, the system monitor 500 ms),
    # also on a worker the cluster adds later and on workers restarted by their nanny
    from ftcnet.campaign.runner import WORKER_CONFIG, _client

    client, cluster = _client(1, None)
    try:
        client.wait_for_workers(1, timeout=120)
        (periodic,) = client.run(_periodic_ms).values()
        cluster.scale(2)  # a worker the nanny spawns later gets the same
        client.wait_for_workers(2, timeout=120)
        later = list(client.run(_periodic_ms).values())
        client.restart()  # every worker process spawned again by its nanny
        client.wait_for_workers(2, timeout=120)
        later += list(client.run(_periodic_ms).values())
    finally:
        client.close()
        cluster.close()
    assert WORKER_CONFIG["distributed.worker.profile.enabled"] is False
    for p in [periodic, *later]:
        assert "profile" not in p and "profile-cycle" not in p
        assert p["tick"] == 1000.0
        assert p["memory_monitor"] == 1000.0
        assert p["monitor"] == 5000.0
        assert p["heartbeat"] > 0.0  # the scheduler still hears from it


def _where() -> tuple[int, int, bool]:
    """This process's id, its parent's, and whether it has imported the engine."""
    return os.getpid(), os.getppid(), _engine_imported()


def _die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def test_the_runs_compute_in_a_process_of_each_worker_s_own() -> None:
    # the campaign's LocalCluster: each worker has its RunProcess, a child started and
    # prepared before the first run, which the runs' annotation sends them to; the
    # worker's own process (event loop) never imports the engine
    from concurrent.futures.process import BrokenProcessPool

    import dask

    from ftcnet.campaign.runner import RUN_EXECUTOR, _check_workers, _client, _lost

    client, cluster = _client(2, None)
    try:
        _check_workers(client, None)
        workers: dict[str, int] = client.run(os.getpid)
        with dask.annotate(executor=RUN_EXECUTOR):
            futs = {a: client.submit(_where, pure=False, workers=[a]) for a in workers}
        where = {a: f.result(timeout=60) for a, f in futs.items()}
        for a, (pid, ppid, engine) in where.items():
            assert pid != workers[a] and ppid == workers[a] and engine
        assert list(client.run(_engine_imported).values()) == [False, False]
        # a run process that dies (the OOM killer, a kill): its run is lost, not stored
        # (BrokenProcessPool), and the worker's next run gets a new process
        a = next(iter(workers))
        with dask.annotate(executor=RUN_EXECUTOR):
            dead = client.submit(_die, pure=False, workers=[a])
        with pytest.raises(BrokenProcessPool):
            dead.result(timeout=60)
        assert _lost(dead) == "BrokenProcessPool"
        with dask.annotate(executor=RUN_EXECUTOR):
            pid, ppid, _ = client.submit(_where, pure=False, workers=[a]).result(timeout=60)
        assert ppid == workers[a] and pid != where[a][0]
        # the run process dies with its worker (a SIGKILL runs no cleanup)
        child = psutil.Process(pid)
        os.kill(workers[a], signal.SIGKILL)
        gone, alive = psutil.wait_procs([child], timeout=30)
        assert gone and not alive
    finally:
        client.close()
        cluster.close()
