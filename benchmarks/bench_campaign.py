"""Campaign speed: N runs of the 150 s paper scenarios on Dask against one process.

Run from the repository root::

    .venv/bin/python benchmarks/bench_campaign.py --runs 1000 [--workers 2]
        [--duration 150] [--no-serial] [--pool] [--repeat K]
    .venv/bin/python benchmarks/bench_campaign.py --runs 1000 --simultaneous

The campaign cycles through the paper's normal run and its fault run (fault type 1 at
30 s, type 2 at 90 s on actuator 1; at 20 % and 60 % of a shorter run) under the
strategies none, paper (Fig. 7 repeated) and local, on seeds 1, 2, ... (``--duration``
shortens every run). It is run twice:

- in this process, one run after the other (:func:`ftcnet.campaign.runner.run_serial`);
- with ``--pool``, in a plain :class:`concurrent.futures.ProcessPoolExecutor` of
  ``--workers`` processes (spawned, one BLAS thread each, as Dask's nanny starts its
  workers), nothing stored: the same parallelism without Dask, so that the cost of
  sharing the cores is told apart from the cost of Dask;
- with ``ftcnet campaign run`` machinery on a LocalCluster of ``--workers`` processes,
  storing every row in a temporary campaign folder.

With ``--simultaneous`` (the Dask overhead's own measurement) only two passes run, at
the same time, one core each: the one process (a spawned process of its own) and a
campaign of 1 worker. Both meet the same machine, so this machine's drift between
passes and whatever else runs cancel out of the ratio of their wall times; the side
that finishes first keeps its core loaded, untimed, until the other is done. Printed
beside the ratio: the CPU of Dask's processes beside the runs (scheduler, nanny and
client in this process; the worker's event loop), which either core pays.

With ``--repeat K`` the pool and Dask passes run K times, the pool first in the odd
passes and Dask first in the even ones (the one-process pass once, first): this
machine's speed drifts by some 25 % between identical passes and may favour whichever
runs first, so one pair says little; the ratio of each pair and their median do.

Printed: the wall time and runs per second of both; the cluster's start-up; the Dask
overhead, i.e. the campaign's wall time (start-up excluded) times the workers against
the one-process wall time (target <= 5 %; with 1 worker this is the pure cost of
scheduling, transfer and storage, with 2 workers it also holds the cores' contention);
with ``--pool``, the campaign's wall time against the pool's (start-ups excluded from
both); the runs' own compute time summed in the workers against the same
in one process; Dask's own share, the campaign's wall time (start-up excluded) times the
workers against the runs' compute time in the workers (scheduling, transfer, storage
and idle workers, whatever the machine's load); and each worker's resident and peak
memory.

The build is the one the interpreter imports, in this process and in the workers (they
inherit the environment): the default install, or the compiled one (``FTCNET_COMPILE=1
pip install .`` into another environment, or ``PYTHONPATH`` pointing at a source tree
built with ``FTCNET_COMPILE=1 python setup.py build_ext --inplace``); the first line
says which, and the Dask line which the workers ran. The peak resident memory of this
process after the one-process pass is printed beside the workers'.

Timings are figures to read, not assertions: nothing here fails on a slow machine.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from typing import Any


def _spec_text(runs: int, duration_s: float) -> str:
    per_case = -(-runs // 4)
    t1, t2 = 0.2 * duration_s, 0.6 * duration_s  # 30 s and 90 s of the 150 s runs
    faults = (
        f'[{{ kind = "resistance", actuator = 1, onset_s = {t1}, end_s = {t2}, '
        f'resistance_ohm = 8.0 }}, {{ kind = "resistance", actuator = 1, onset_s = {t2}, '
        'resistance_ohm = 23.0 }]'
    )
    windows = "windows = []" if duration_s < 150.0 else ""
    return f"""
name = "bench"
scenario = "paper_normal"
seed = 1
baselines = false
[set]
duration_s = {duration_s}
{windows}
[axes]
seed = {{ integers = [1, {per_case}] }}
[[cases]]
name = "normal"
[[cases]]
name = "none"
[cases.set]
faults = {faults}
[[cases]]
name = "paper"
[cases.set]
faults = {faults}
"coordinator.strategy" = "paper"
"coordinator.repeat" = "receding"
"coordinator.w1" = 0.0
"coordinator.evaluation_period_s" = 0.25
"coordinator.rho_s" = 2.5
[[cases]]
name = "local"
[cases.set]
faults = {faults}
"coordinator.strategy" = "local"
"""


def _pool_pass(plan: list, workers: int) -> tuple[float, float]:
    """Run a plan in a plain process pool and return its start-up and run wall times.

    Parameters
    ----------
    plan : list of ftcnet.campaign.spec.PlannedRun
        The runs.
    workers : int
        Processes of the pool.

    Returns
    -------
    tuple of float
        The wall time in s of the pool's start (its processes spawned and prepared), and
        from there to its last run's end.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from ftcnet.campaign.worker import prepare, run_one

    threads = {k: "1" for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    saved = {k: os.environ.get(k) for k in threads}
    os.environ.update(threads)  # read by the spawned processes only: numpy is loaded here
    try:
        t0 = time.perf_counter()
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                 initializer=prepare) as pool:
            for f in [pool.submit(os.getpid) for _ in range(workers)]:
                f.result()  # every process started and prepared
            t1 = time.perf_counter()
            rows = list(pool.map(run_one, [p.payload() for p in plan]))
        wall = time.perf_counter() - t1
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    failed = sum(not r["ok"] for r in rows)
    if failed:
        print(f"process pool: {failed} runs failed")
    return t1 - t0, wall


def _one_process_side(payloads: list, ready: Any, go: Any, stop: Any, out: Any) -> None:
    """The one-process side of ``--simultaneous``: a spawned process of its own.

    It prepares, says it is ready, waits for ``go``, runs every payload one after the
    other (timed), puts its wall time, its CPU time and its runs' summed ``wall_s`` on
    ``out``, then goes on running the payloads again, untimed, until ``stop``: the
    machine stays as loaded as it was until the other side has finished too.
    """
    from ftcnet.campaign.worker import prepare, run_one

    prepare()
    ready.set()
    go.wait()
    c0, t0 = time.process_time(), time.perf_counter()
    rows = [run_one(p) for p in payloads]
    wall = time.perf_counter() - t0
    out.put((wall, time.process_time() - c0, sum(r["wall_s"] for r in rows),
             sum(not r["ok"] for r in rows)))
    k = 0
    while not stop.is_set():  # filler, untimed
        run_one(payloads[k % len(payloads)])
        k += 1


def _simultaneous_pass(spec: object, plan: list) -> None:
    """One process and a campaign of 1 worker over the same runs at the same time.

    Each has one of the 2 cores, so both meet the same machine: its drift between
    passes (some 25 % here) and whatever else runs cancel out of their ratio. The
    side that finishes first goes on loading its core, untimed, until the other is
    done. Dask's processes beside the runs (scheduler, nanny and client in this
    process; the worker's event loop) take CPU from either core; their CPU is printed
    beside the wall ratio, as a share of the one-process pass.

    Parameters
    ----------
    spec : ftcnet.campaign.spec.CampaignSpec
        The campaign.
    plan : list of ftcnet.campaign.spec.PlannedRun
        Its runs.
    """
    import multiprocessing

    from ftcnet.campaign.worker import prepare, run_one

    ctx = multiprocessing.get_context("spawn")
    ready, go, stop, out = ctx.Event(), ctx.Event(), ctx.Event(), ctx.Queue()
    payloads = [p.payload() for p in plan]
    side = ctx.Process(target=_one_process_side, args=(payloads, ready, go, stop, out),
                       name="ftcnet-bench-one-process")
    side.start()
    try:
        ready.wait()
        prepare()
        c0 = time.process_time()
        go.set()
        o, total, compute = _dask_pass(spec, plan, 1)
        here_cpu = time.process_time() - c0
        k = 0
        while out.empty():  # the one process is not done: keep this core loaded
            run_one(payloads[k % len(payloads)])
            k += 1
        one_wall, one_cpu, one_compute, one_failed = out.get()
    finally:
        stop.set()
        side.join(30.0)
        if side.is_alive():
            side.kill()
    n = len(plan)
    sim_s = sum(p.scenario["duration_s"] for p in plan)
    worker_cpu = sum(o.worker_cpu_s)
    beside = 100.0 * (here_cpu + worker_cpu) / one_wall
    runs_wall = total - o.start_s
    print(f"at the same time, each on one core: one process {one_wall:.1f} s wall "
          f"({n / one_wall:.3f} runs/s, {sim_s / one_wall:.0f} simulated s per s, CPU "
          f"{one_cpu:.1f} s, {one_failed} failed); Dask, 1 worker, {total:.1f} s wall in "
          f"all, cluster start {o.start_s:.1f} s, runs {runs_wall:.1f} s "
          f"({n / runs_wall:.3f} runs/s), {o.failed} failed, {o.batches} batch files")
    print(f"  the runs' own compute: {compute:.1f} s in the worker's run process, "
          f"{one_compute:.1f} s in the one process "
          f"({100.0 * (compute / one_compute - 1.0):+.1f} %)")
    print(f"  Dask's CPU beside the runs: {here_cpu:.1f} s in this process (scheduler, "
          f"nanny, client; the cluster's start included) + {worker_cpu:.1f} s in the "
          f"worker (event loop, during the runs) = {beside:.1f} % of the one process's "
          f"wall")
    print(f"dask overhead against the same runs in one process, at the same time: "
          f"{100.0 * (runs_wall - one_wall) / one_wall:+.1f} % wall, cluster start "
          f"excluded (target <= 5 %); {100.0 * (total - one_wall) / one_wall:+.1f} % "
          f"with it")
    mib = 1024.0 * 1024.0
    print("worker memory (the worker and its run process): " + ", ".join(
        f"{r / mib:.0f} MiB resident ({pk / mib:.0f} MiB peak)"
        for r, pk in zip(o.worker_rss_bytes, o.worker_peak_rss_bytes, strict=True)))


def _dask_pass(spec: object, plan: list, workers: int) -> tuple:
    """Run a plan with ``ftcnet campaign run`` machinery into a temporary folder.

    Parameters
    ----------
    spec : ftcnet.campaign.spec.CampaignSpec
        The campaign.
    plan : list of ftcnet.campaign.spec.PlannedRun
        Its runs.
    workers : int
        Worker processes of the LocalCluster.

    Returns
    -------
    tuple
        The :class:`ftcnet.campaign.runner.CampaignOutcome`, the session's wall time in s
        and the runs' compute time summed from the stored rows (``wall_s``), s.
    """
    from ftcnet.campaign.runner import run_campaign
    from ftcnet.campaign.store import read_runs

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench"
        t0 = time.perf_counter()
        o = run_campaign(spec, out, workers=workers, progress=False, plan=plan)
        total = time.perf_counter() - t0
        compute = sum(read_runs(out).column("wall_s").to_pylist())
    return o, total, compute


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000, help="runs (rounded up to 4 cases)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--duration", type=float, default=150.0, help="simulated s per run")
    ap.add_argument("--no-serial", action="store_true", help="skip the one-process pass")
    ap.add_argument("--pool", action="store_true",
                    help="also run the plan in a plain process pool of --workers processes")
    ap.add_argument("--simultaneous", action="store_true",
                    help="only the one process and a 1-worker campaign at the same time, "
                         "one core each (the other options but --runs/--duration ignored)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="passes of the pool (with --pool) and Dask in turn; with --pool "
                         "the ratio pair by pair and its median")
    args = ap.parse_args()
    if args.repeat < 1:
        ap.error(f"--repeat must be >= 1, got {args.repeat}")

    import tomllib

    from ftcnet.campaign.runner import run_serial
    from ftcnet.campaign.spec import parse_campaign
    from ftcnet.campaign.worker import prepare

    text = _spec_text(args.runs, args.duration)
    spec = parse_campaign(tomllib.loads(text), "bench", text=text)
    plan = spec.plan()
    plan = plan[: args.runs] if len(plan) > args.runs else plan
    n = len(plan)
    sim_s = sum(p.scenario["duration_s"] for p in plan)
    import ftcnet.sim.engine

    compiled = str(ftcnet.sim.engine.__file__).endswith((".so", ".pyd"))
    print(f"campaign: {n} runs of {args.duration:g} s ({sim_s / 3600:.2f} h simulated), "
          f"{args.workers} workers, {os.cpu_count()} cores, "
          f"{'compiled' if compiled else 'pure'} build (load average "
          f"{os.getloadavg()[0]:.1f})")
    if args.simultaneous:
        _simultaneous_pass(spec, plan)
        print(f"load average at the end {os.getloadavg()[0]:.1f}")
        return

    serial_wall = None
    serial_compute = None
    if not args.no_serial:
        prepare()  # the imports, as on the workers before the campaign starts
        t0 = time.perf_counter()
        rows = run_serial(plan)
        serial_wall = time.perf_counter() - t0
        serial_compute = sum(r["wall_s"] for r in rows)
        failed = sum(not r["ok"] for r in rows)
        import resource

        peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB
        print(f"one process: {serial_wall:.1f} s wall, {n / serial_wall:.3f} runs/s, "
              f"{sim_s / serial_wall:.0f} simulated s per s ({failed} failed), "
              f"peak memory {peak_mib:.0f} MiB")

    ratios: list[float] = []
    for k in range(args.repeat):
        if args.repeat > 1:
            print(f"pass {k + 1} of {args.repeat}:")
        pool_wall = None
        dask_first = k % 2 == 1  # A B, B A, ...: neither always runs on a warmer machine
        if dask_first:
            o, total, compute = _dask_pass(spec, plan, args.workers)
        if args.pool:
            pool_start, pool_wall = _pool_pass(plan, args.workers)
            print(f"process pool ({args.workers} processes, no Dask): start {pool_start:.1f} s, "
                  f"runs {pool_wall:.1f} s, {n / pool_wall:.3f} runs/s, "
                  f"{sim_s / pool_wall:.0f} simulated s per s")
        if not dask_first:
            o, total, compute = _dask_pass(spec, plan, args.workers)
        run_wall = o.wall_s - o.start_s
        builds = sorted({"compiled" if c else "pure" for c in o.worker_compiled})
        print(f"dask ({o.workers} workers, {'+'.join(builds)} build): {total:.1f} s wall in "
              f"all, cluster start "
              f"{o.start_s:.1f} s, runs {run_wall:.1f} s: {n / total:.3f} runs/s "
              f"({n / run_wall:.3f} runs/s after the start), "
              f"{sim_s / run_wall:.0f} simulated s per s, {o.failed} failed, "
              f"{o.batches} batch files")
        if serial_wall is not None and serial_compute is not None:
            over = 100.0 * (run_wall * o.workers - serial_wall) / serial_wall
            over_start = 100.0 * (o.wall_s * o.workers - serial_wall) / serial_wall
            print(f"dask overhead against one process: {over:+.1f} % (workers x wall, "
                  f"start-up excluded; {over_start:+.1f} % with it; target <= 5 %)")
            extra = 100.0 * (compute / serial_compute - 1.0)
            print(f"  the runs' own compute time: {compute:.1f} s in the workers, "
                  f"{serial_compute:.1f} s in one process ({extra:+.1f} %)")
            print(f"  speed-up over one process: {serial_wall / run_wall:.2f}x on "
                  f"{o.workers} workers")
        if pool_wall is not None:
            ratios.append(run_wall / pool_wall)
            print(f"dask overhead against a process pool of the same size: "
                  f"{100.0 * (run_wall - pool_wall) / pool_wall:+.1f} % (start-ups excluded)")
        share = 100.0 * (run_wall * o.workers - compute) / compute
        print(f"dask's own share (workers x wall against the runs' compute in the workers): "
              f"{share:+.1f} %")
    if len(ratios) > 1:
        import statistics

        print("dask against the pool, pair by pair: "
              + ", ".join(f"{100.0 * (r - 1.0):+.1f} %" for r in ratios)
              + f"; median {100.0 * (statistics.median(ratios) - 1.0):+.1f} % (target <= 5 %)")
    mib = 1024.0 * 1024.0
    print(f"load average at the end {os.getloadavg()[0]:.1f}")
    print("worker memory: " + ", ".join(
        f"{r / mib:.0f} MiB resident ({p / mib:.0f} MiB peak)"
        for r, p in zip(o.worker_rss_bytes, o.worker_peak_rss_bytes, strict=True)
    ))


if __name__ == "__main__":
    main()
