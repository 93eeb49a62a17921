"""Where the CPU goes when campaign runs execute in a Dask worker, against a process pool.

Run from the repository root::

    .venv/bin/python benchmarks/bench_dask_worker.py [--runs 4] [--repeat 3]

Each pass runs the same ``--runs`` paper runs (those of ``bench_campaign.py``) three
ways, one worker process each, and reads the operating system's CPU accounting
(``psutil``) of every thread:

- ``pool``: a spawned :class:`concurrent.futures.ProcessPoolExecutor` of one process;
  its process CPU;
- ``dask defaults``: a LocalCluster of one worker with Dask's own settings;
- ``campaign thread``: the LocalCluster ``ftcnet campaign run`` starts
  (:data:`ftcnet.campaign.runner.WORKER_CONFIG`), the runs in the worker's task thread
  (as before the run process);
- ``campaign``: the same with the runs in the worker's run process
  (:class:`ftcnet.campaign.runner.RunProcess`), as ``ftcnet campaign run`` does.

For the Dask ways it prints the CPU of the runs (the worker's task thread, or its run
process), of the worker's other threads (the event loop in the main thread: profiler,
ticks, monitors, heartbeats) and of this process (scheduler, nannies, client), and the
runs' wall time.
The passes take the three ways in a rotating order, because this machine's speed drifts
by some 25 % between identical passes; the summary gives, over the passes, the median
CPU beside the runs as a share of the runs' own CPU (the cost Dask adds on the cores),
and the median ratio of the Dask runs' wall time to the pool's of the same pass.

Timings are figures to read, not assertions: nothing here fails on a slow machine.
"""

from __future__ import annotations

import argparse
import logging
import multiprocessing
import os
import statistics
import sys
import time
import tomllib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_campaign import _spec_text  # the same runs as the campaign benchmark


def _threads_cpu() -> dict[str, float]:
    """CPU seconds (user + system) of each thread of this process, by thread name."""
    import threading

    import psutil

    names = {t.native_id: t.name for t in threading.enumerate()}
    return {names.get(t.id, str(t.id)): t.user_time + t.system_time
            for t in psutil.Process().threads()}


def _pool(payloads: list[dict[str, Any]]) -> dict[str, float]:
    from ftcnet.campaign.worker import prepare, run_one

    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"),
                             initializer=prepare) as ex:
        c0 = ex.submit(time.process_time).result()
        t0 = time.perf_counter()
        rows = list(ex.map(run_one, payloads))
        wall = time.perf_counter() - t0
        c1 = ex.submit(time.process_time).result()
    assert all(r["ok"] for r in rows), "a run failed"
    return {"wall": wall, "runs_cpu": c1 - c0}


def _children_cpu() -> float:
    """CPU seconds (user + system) of this process's children (a worker's run process)."""
    import psutil

    total = 0.0
    for c in psutil.Process().children(recursive=True):
        try:
            t = c.cpu_times()
        except psutil.Error:
            continue
        total += t.user + t.system
    return total


def _dask(payloads: list[dict[str, Any]], campaign: bool,
          run_process: bool = False) -> dict[str, float]:
    import contextlib

    import dask
    import psutil
    from distributed import Client, LocalCluster

    from ftcnet.campaign.runner import RUN_EXECUTOR, _check_workers, _client
    from ftcnet.campaign.worker import prepare, run_one

    if campaign or run_process:
        client, cluster = _client(1, None)
    else:
        cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address="127.0.0.1:0",
                               silence_logs=logging.ERROR)
        client = Client(cluster)
    try:
        client.wait_for_workers(1, timeout=120)
        if run_process:  # as `ftcnet campaign run`: the worker's RunProcess computes
            _check_workers(client, None)
        else:  # in the worker's task thread
            client.run(prepare)
        me = psutil.Process()
        (before,) = client.run(_threads_cpu).values()
        (child0,) = client.run(_children_cpu).values()
        c0 = me.cpu_times()
        t0 = time.perf_counter()
        where = (dask.annotate(executor=RUN_EXECUTOR) if run_process
                 else contextlib.nullcontext())
        with where:
            futures = client.map(run_one, payloads, pure=False)
        rows = client.gather(futures)
        wall = time.perf_counter() - t0
        c1 = me.cpu_times()
        (after,) = client.run(_threads_cpu).values()
        (child1,) = client.run(_children_cpu).values()
    finally:
        client.close()
        cluster.close()
    assert all(r["ok"] for r in rows), "a run failed"
    delta = {k: v - before.get(k, 0.0) for k, v in after.items()}
    task = sum(v for k, v in delta.items() if "Dask-Default-Threads" in k)
    if run_process:  # the runs in the child; the task thread only waits
        return {"wall": wall, "runs_cpu": child1 - child0, "loop_cpu": sum(delta.values()),
                "here_cpu": (c1.user + c1.system) - (c0.user + c0.system)}
    return {"wall": wall, "runs_cpu": task, "loop_cpu": sum(delta.values()) - task,
            "here_cpu": (c1.user + c1.system) - (c0.user + c0.system)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=4, help="runs of 150 s a way and pass")
    ap.add_argument("--repeat", type=int, default=3, help="passes")
    args = ap.parse_args()
    if args.runs < 1 or args.repeat < 1:
        ap.error("--runs and --repeat must be >= 1")

    from ftcnet.campaign.spec import parse_campaign

    text = _spec_text(args.runs, 150.0)
    spec = parse_campaign(tomllib.loads(text), "bench", text=text)
    payloads = [p.payload() for p in spec.plan()[: args.runs]]
    # the pool's process as Dask's nanny starts its workers: one BLAS thread
    os.environ.update({k: "1" for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS",
                                        "OPENBLAS_NUM_THREADS")})
    import ftcnet.sim.engine

    compiled = str(ftcnet.sim.engine.__file__).endswith((".so", ".pyd"))
    print(f"{args.runs} runs of 150 s a way, {args.repeat} passes, "
          f"{'compiled' if compiled else 'pure'} build, {os.cpu_count()} cores "
          f"(load average {os.getloadavg()[0]:.1f})")
    ways = ["pool", "dask defaults", "campaign thread", "campaign"]
    beside: dict[str, list[float]] = {w: [] for w in ways[1:]}
    ratio: dict[str, list[float]] = {w: [] for w in ways[1:]}
    for k in range(args.repeat):
        order = ways[k % len(ways):] + ways[: k % len(ways)]
        got: dict[str, dict[str, float]] = {}
        for way in order:
            got[way] = (_pool(payloads) if way == "pool"
                        else _dask(payloads, campaign=way != "dask defaults",
                                   run_process=way == "campaign"))
        p = got["pool"]
        print(f"pass {k + 1} ({', '.join(order)}): pool {p['wall']:.1f} s wall, "
              f"{p['runs_cpu']:.2f} s CPU")
        for way in ways[1:]:
            g = got[way]
            share = (g["loop_cpu"] + g["here_cpu"]) / g["runs_cpu"]
            beside[way].append(share)
            ratio[way].append(g["wall"] / p["wall"])
            print(f"  {way:13s} {g['wall']:.1f} s wall ({100.0 * (g['wall'] / p['wall'] - 1):+.1f}"
                  f" % against the pool); CPU: runs {g['runs_cpu']:.2f} s, worker's other "
                  f"threads {g['loop_cpu']:.2f} s, scheduler + nanny + client "
                  f"{g['here_cpu']:.2f} s ({100.0 * share:.1f} % beside the runs)")
    print(f"load average at the end {os.getloadavg()[0]:.1f}")
    for way in ways[1:]:
        print(f"{way}: CPU beside the runs, median {100.0 * statistics.median(beside[way]):.1f} %; "
              f"runs' wall against the pool, median "
              f"{100.0 * (statistics.median(ratio[way]) - 1.0):+.1f} %")


if __name__ == "__main__":
    main()
