"""Running a campaign's plan on dask.distributed, storing rows as they finish.

:func:`run_campaign` plans the spec (every run validated first), skips the runs already
stored when resuming, submits the rest to a Dask cluster (a LocalCluster of worker
processes, or an existing cluster by its scheduler's address, checked by
:func:`check_address`; :class:`PrepareWorker` gives every worker its
:class:`RunProcess`, where its runs compute, the engine imported) and
writes the finished rows in batches (:class:`ftcnet.campaign.store.CampaignStore`) of
``batch_size`` rows or ``flush_s`` seconds, and at the end; it returns a
:class:`CampaignOutcome`. :func:`run_serial` runs a plan in this process. Only what
:func:`ftcnet.campaign.worker.run_one` returns is stored: a run that raised is stored as
its error row, a run the cluster lost is not (``--resume`` runs it again) and the
session then ends with a :class:`CampaignError` naming how many were lost. Batches,
losses and workers in detail: docs/design.md §14.3, §14.4.
"""

from __future__ import annotations

import contextlib
import logging
import os
import queue
import signal
import threading
import time
import uuid
from collections import Counter
from collections.abc import Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

from distributed import WorkerPlugin

from ftcnet import __version__
from ftcnet.campaign.spec import CampaignError, CampaignSpec, PlannedRun
from ftcnet.campaign.store import CampaignStore, stored_keys
from ftcnet.campaign.worker import prepare, run_one, worker_info
from ftcnet.progress import CampaignProgress
from ftcnet.workers import worker_pool

__all__ = [
    "RUN_EXECUTOR", "WORKER_CONFIG", "CampaignOutcome", "PrepareWorker", "RunProcess",
    "check_address", "run_campaign", "run_serial",
]

#: The Dask settings of a LocalCluster of campaign workers: its worker processes (each
#: nanny hands them to the processes it spawns) and, in this process, its scheduler and
#: nannies. A run is seconds of CPU-bound Python in the worker's one task thread, which
#: shares the GIL with the worker's event loop in the main thread. With Dask's defaults
#: that loop took about 8 % of a core during the runs (the statistical profiler's stack
#: sample every 10 ms most of it, then the 20 ms event-loop tick and the 100 ms memory
#: and 500 ms system monitors), the scheduler and nannies about 6 % of another, and the
#: runs took 24-65 % longer than in a plain process pool; with these, about 1 % each
#: (docs/design.md §14.3). The memory limit is still enforced, once a second. The
#: workers are not daemonic, so that each may have its :class:`RunProcess`, where its
#: runs now compute with a GIL of their own. Workers of an existing cluster
#: (``--scheduler``) are the cluster's: start them with the same settings (README,
#: Campaigns).
WORKER_CONFIG: dict[str, Any] = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.daemon": False,
}


@dataclass
class CampaignOutcome:
    """What one ``campaign run`` session did.

    Attributes
    ----------
    planned : int
        Runs in the plan.
    skipped : int
        Runs already stored (``--resume``), not run again.
    ran : int
        Runs finished in this session (stored).
    failed : int
        Of those, runs that raised (stored with their error).
    wall_s : float
        Wall time of the session, s (planning excluded).
    simulated_s : float
        Simulated seconds of the runs of this session.
    workers : int
        Workers of the cluster.
    batches : int
        Batch files written.
    worker_rss_bytes : list of int
        Resident memory of each worker at the end.
    worker_peak_rss_bytes : list of int
        Peak resident memory of each worker process.
    worker_cpu_s : list of float
        CPU time of each worker process itself from the session's first look at it to
        the end (its event loop: messages, heartbeats, monitors; the runs in its run
        process not included), s.
    worker_compiled : list of bool
        Whether each worker ran the compiled build's engine (``FTCNET_COMPILE=1``).
    start_s : float
        Of ``wall_s``, the time to start (or reach) the cluster and its workers.
    scheduler : str
        The scheduler's address.
    """

    planned: int = 0
    skipped: int = 0
    ran: int = 0
    failed: int = 0
    wall_s: float = 0.0
    simulated_s: float = 0.0
    workers: int = 0
    batches: int = 0
    worker_rss_bytes: list[int] = field(default_factory=list)
    worker_peak_rss_bytes: list[int] = field(default_factory=list)
    worker_cpu_s: list[float] = field(default_factory=list)
    worker_compiled: list[bool] = field(default_factory=list)
    start_s: float = 0.0
    scheduler: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return dict(self.__dict__)


class _Batcher:
    """Rows waiting to be written: at ``batch_size`` rows or ``flush_s`` s after the first."""

    def __init__(self, store: CampaignStore, batch_size: int, flush_s: float) -> None:
        self.store = store
        self.batch_size = batch_size
        self.flush_s = flush_s
        self.rows: list[dict[str, Any]] = []
        self.first_at = 0.0
        self.written = 0

    def add(self, row: dict[str, Any]) -> None:
        if not self.rows:
            self.first_at = time.monotonic()
        self.rows.append(row)
        if len(self.rows) >= self.batch_size:
            self.flush()
        else:
            self.flush_if_due()

    def wait_s(self) -> float | None:
        """How long the loop may wait for the next run before a flush is due (None: forever)."""
        if not self.rows:
            return None
        return max(0.0, self.first_at + self.flush_s - time.monotonic())

    def flush_if_due(self) -> None:
        if self.rows and time.monotonic() - self.first_at >= self.flush_s:
            self.flush()

    def flush(self) -> None:
        if self.rows:
            self.store.write_batch(self.rows)
            self.written += 1
            self.rows = []


_DONE = object()


def _completed(futures: list[Any], out: queue.Queue[Any]) -> None:
    """Put each future on ``out`` as it completes (a thread: the main one waits with a timeout)."""
    from distributed import as_completed

    try:
        for fut in as_completed(futures):
            out.put(fut)
    finally:
        out.put(_DONE)


def _lost(fut: Any) -> str | None:
    """Why the cluster lost a completed future's run (None: it returned its row)."""
    if fut.status == "finished":
        return None
    if fut.status == "cancelled":
        return "cancelled"
    try:
        exc = fut.exception()
    except Exception as e:  # a lost scheduler while asking
        return type(e).__name__
    return type(exc).__name__


def run_serial(runs: Sequence[PlannedRun]) -> list[dict[str, Any]]:
    """Run a plan in this process, one run after the other (the benchmark's reference).

    Parameters
    ----------
    runs : Sequence[PlannedRun]
        The runs.

    Returns
    -------
    list[dict[str, Any]]
        Their rows, in order (:func:`ftcnet.campaign.worker.run_one`).
    """
    return [run_one(r.payload()) for r in runs]


def _client(
    workers: int | None, scheduler: str | None, connect_timeout_s: float = 20.0
) -> tuple[Any, Any]:
    from distributed import Client, LocalCluster

    if scheduler is not None:
        check_address(scheduler)
        try:
            client = Client(scheduler, timeout=f"{connect_timeout_s}s")
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise CampaignError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
        return client, None
    import copy

    import dask

    n = workers if workers is not None else len(os.sched_getaffinity(0))
    # The workers' config, a deep copy handed to every nanny (`config=`), which sets it in
    # each worker process it spawns, the first and any restart or later one (a nanny
    # otherwise keeps a shallow copy of the global config, whose nested values a
    # `dask.config.set` block puts back as it ends). The scheduler and the nannies live
    # in this process and read their ticks and monitors as they start, in the block.
    with dask.config.set(WORKER_CONFIG):
        worker_config = copy.deepcopy(dask.config.config)
        # on this machine only (127.0.0.1), the HTTP server on a free port
        cluster = LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
            dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR,
            config=worker_config,
        )
    try:
        return Client(cluster), cluster
    except BaseException:
        cluster.close()
        raise


def check_address(scheduler: str) -> None:
    """Check a scheduler address's form (``tcp://HOST:PORT``) without connecting.

    Parameters
    ----------
    scheduler : str
        The address given.

    Raises
    ------
    CampaignError
        Not an address of a scheme dask.distributed knows, or no port.
    """
    from distributed.comm import get_address_host_port

    try:
        get_address_host_port(scheduler)
    except (ValueError, TypeError) as exc:
        raise CampaignError(
            f"--scheduler {scheduler!r}: not a scheduler address ({exc}); "
            "expected tcp://HOST:PORT"
        ) from None


def _check_workers(client: Any, scheduler: str | None) -> dict[str, Any]:
    try:
        client.wait_for_workers(1, timeout=30)
    except TimeoutError:
        where = f"--scheduler {scheduler}" if scheduler is not None else "local cluster"
        raise CampaignError(f"{where}: no worker connected in 30 s") from None
    info: dict[str, Any] = client.run(worker_info)
    for addr, i in info.items():
        if i["ftcnet_version"] != __version__:
            raise CampaignError(
                f"worker {addr} runs ftcnet {i['ftcnet_version']}, this is {__version__}: "
                "install the same version on every worker"
            )
    # the imports a run needs, on every worker: those there now and those that join
    # the cluster later (a plugin's setup runs on each worker as it registers)
    client.register_plugin(PrepareWorker(), name="ftcnet-prepare")
    return info


#: The name of the executor that runs a campaign's runs on every worker: one spawned
#: process of the worker's (:class:`RunProcess`), installed by :class:`PrepareWorker`.
RUN_EXECUTOR = "ftcnet-run"


class RunProcess(Executor):
    """One spawned process of a Dask worker's, where the worker's runs compute.

    A run is seconds of CPU-bound Python. In the worker's own task thread it shares the
    GIL with the worker's event loop (heartbeats, monitors, the messages of every
    task), which the run then waits for; in a process of its own it holds its own GIL,
    as in one process alone, and the worker's loop waits on a pipe. Dask runs a task
    in such an executor when the task's ``executor`` annotation names it
    (``Worker.executors``; docs/design.md §14.3). The process dies with its worker
    (:func:`ftcnet.workers.worker_pool`), and one that died (the OOM killer, a kill)
    is replaced at the next submission: its run fails with ``BrokenProcessPool``, a run
    the cluster lost (not stored; ``--resume`` runs it again).
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._pool: ProcessPoolExecutor | None = None

    def _start(self) -> ProcessPoolExecutor:
        import multiprocessing

        return worker_pool(1, initializer=prepare, mp_context=multiprocessing.get_context("spawn"))

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future[Any]:
        """Run ``fn(*args, **kwargs)`` in the process (a new one if it died).

        Parameters
        ----------
        fn : callable
            A picklable callable (Dask's ``_run_task_simple`` with the task).
        *args : Any
            Its positional arguments, picklable.
        **kwargs : Any
            Its keyword arguments, picklable.

        Returns
        -------
        concurrent.futures.Future
            Its result.
        """
        with self._lock:
            if self._pool is None:
                self._pool = self._start()
            try:
                return self._pool.submit(fn, *args, **kwargs)
            except BrokenProcessPool:  # the process died: a new one for this run
                self._pool.shutdown(wait=False)
                self._pool = self._start()
                return self._pool.submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Stop the process.

        Parameters
        ----------
        wait : bool
            Wait for it to end.
        cancel_futures : bool
            Cancel the runs not yet started.
        """
        with self._lock:
            pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=wait, cancel_futures=cancel_futures)


class PrepareWorker(WorkerPlugin):
    """A Dask worker plugin: every worker gets its :class:`RunProcess`, started and prepared.

    Registered once per session (:meth:`distributed.Client.register_plugin`), its
    :meth:`setup` runs on the workers already there and on each worker that joins the
    cluster later: it installs the worker's run process as the executor
    :data:`RUN_EXECUTOR` and starts it with the imports a run needs
    (:func:`ftcnet.campaign.worker.prepare`), so that no worker's first run carries
    them into its ``wall_s``.
    """

    async def setup(self, worker: Any) -> None:
        """Start the worker's run process and import what a run needs in it.

        Parameters
        ----------
        worker : distributed.Worker
            The worker the plugin is registered on.
        """
        import asyncio
        import multiprocessing

        if multiprocessing.current_process().daemon:
            # a daemonic worker (Dask's default, `distributed.worker.daemon`) may not
            # have children: its runs compute in its own task thread
            worker.executors[RUN_EXECUTOR] = worker.executors["default"]
            prepare()
            return
        executor = worker.executors.get(RUN_EXECUTOR)
        if not isinstance(executor, RunProcess):
            executor = RunProcess()
            worker.executors[RUN_EXECUTOR] = executor
        await asyncio.get_running_loop().run_in_executor(executor, prepare)

    def teardown(self, worker: Any) -> None:
        """Stop the worker's run process.

        Parameters
        ----------
        worker : distributed.Worker
            The worker the plugin is removed from.
        """
        executor = worker.executors.pop(RUN_EXECUTOR, None)
        if isinstance(executor, RunProcess):
            executor.shutdown(wait=False, cancel_futures=True)


def run_campaign(
    spec: CampaignSpec,
    out: str | os.PathLike[str],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    batch_size: int = 16,
    flush_s: float = 5.0,
    progress: bool = True,
    plan: Sequence[PlannedRun] | None = None,
    connect_timeout_s: float = 20.0,
) -> CampaignOutcome:
    """Run (or resume) a campaign into the folder ``out``.

    Parameters
    ----------
    spec : CampaignSpec
        The campaign.
    out : str or os.PathLike
        The campaign folder.
    workers : int, optional
        Worker processes of the LocalCluster (default: the number of cores); ignored
        with ``scheduler``.
    scheduler : str, optional
        Address of an existing cluster's scheduler (``tcp://host:port``).
    resume : bool
        Skip the runs already stored in ``out`` (by key).
    batch_size : int
        A batch is written when it holds this many rows ...
    flush_s : float
        ... or this many seconds after its first row finished, whatever happens next.
    progress : bool
        Report progress on stderr.
    plan : Sequence[PlannedRun] | None
        ``spec.plan()`` if already computed.
    connect_timeout_s : float
        How long to try to reach ``scheduler``, s.

    Raises
    ------
    CampaignError
        A bad spec (before anything runs), a folder of another campaign, version or
        spec text, a malformed scheduler address, a cluster that cannot be reached or
        runs another ftcnet version; runs the cluster lost (after the rows stored).
    """
    if batch_size < 1:
        raise CampaignError(f"--batch must be >= 1, got {batch_size}")
    if not flush_s >= 0.0:
        raise CampaignError(f"--flush must be >= 0 s, got {flush_s}")
    if workers is not None and workers < 1:
        raise CampaignError(f"--workers must be >= 1, got {workers}")
    if scheduler is not None:
        check_address(scheduler)
    runs = list(plan) if plan is not None else spec.plan()
    store = CampaignStore(out)
    # the folder is checked now and written only once the cluster is there: a cluster
    # that cannot be reached leaves no folder behind
    store.check(spec.name, spec.text, resume=resume)
    done = stored_keys(out) if resume and store.runs.is_dir() else set()
    todo = [r for r in runs if r.key not in done]
    outcome = CampaignOutcome(planned=len(runs), skipped=len(runs) - len(todo))
    keys = [r.key for r in runs]
    if not todo:
        store.open(spec.name, spec.text, keys, resume=resume)
        return outcome
    with contextlib.ExitStack() as stack:
        if threading.current_thread() is threading.main_thread():
            # a plain `kill` (SIGTERM) ends the session like Ctrl-C: the batch is written
            old = signal.signal(signal.SIGTERM, _interrupt)
            stack.callback(signal.signal, signal.SIGTERM, old)
        start = time.perf_counter()
        client, cluster = _client(workers, scheduler, connect_timeout_s)
        if cluster is not None:
            stack.callback(cluster.close)
        stack.callback(client.close)
        info = _check_workers(client, scheduler)
        outcome.start_s = time.perf_counter() - start
        store.open(spec.name, spec.text, keys, resume=resume)
        _run(client, store, todo, outcome, info, batch_size, flush_s, progress, start)
    return outcome


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def _run(
    client: Any, store: CampaignStore, todo: list[PlannedRun], outcome: CampaignOutcome,
    info: dict[str, Any], batch_size: int, flush_s: float, progress: bool, start: float,
) -> None:
    outcome.workers = len(info)
    outcome.scheduler = str(client.scheduler.address)
    token = uuid.uuid4().hex[:8]
    payloads = {f"ftcnet-run-{token}-{r.index}": r.payload() for r in todo}
    import dask

    with dask.annotate(executor=RUN_EXECUTOR):  # each worker's RunProcess computes them
        futures = client.map(run_one, list(payloads.values()), key=list(payloads), pure=False)
    completed: queue.Queue[Any] = queue.Queue()
    threading.Thread(target=_completed, args=(futures, completed), daemon=True,
                     name="ftcnet-campaign-completed").start()
    batcher = _Batcher(store, batch_size, flush_s)
    bar = CampaignProgress(len(todo), enabled=progress)
    lost: Counter[str] = Counter()
    try:
        while True:
            try:
                fut = completed.get(timeout=batcher.wait_s())
            except queue.Empty:  # no run finished: the waiting rows are due
                batcher.flush_if_due()
                continue
            if fut is _DONE:
                break
            payloads.pop(fut.key, None)
            why = _lost(fut)
            if why is not None:  # the cluster's fault, not the run's: not stored
                lost[why] += 1
                fut.release()
                if why == "cancelled":  # the client lost its scheduler: stop now
                    break
                continue
            row = fut.result()  # run_one returns the row of a run that raised
            fut.release()
            batcher.add(row)
            outcome.ran += 1
            outcome.failed += 0 if row["ok"] else 1
            outcome.simulated_s += row["simulated_s"] or 0.0
            bar.update(bool(row["ok"]), row["simulated_s"])
    finally:
        batcher.flush()
        bar.close()
        outcome.batches = batcher.written
    outcome.wall_s = time.perf_counter() - start
    if lost:
        n = len(todo) - outcome.ran
        why = ", ".join(f"{k} x{v}" for k, v in sorted(lost.items()))
        raise CampaignError(
            f"{n} of {len(todo)} runs not stored: the cluster lost them ({why}; scheduler "
            f"{outcome.scheduler}); {outcome.ran} stored; --resume runs the rest"
        )
    end = client.run(worker_info)
    end_info = list(end.values())
    outcome.worker_rss_bytes = [int(i["rss_bytes"]) for i in end_info]
    outcome.worker_peak_rss_bytes = [int(i["peak_rss_bytes"]) for i in end_info]
    # a worker that joined later (or was restarted) counts from its own start
    outcome.worker_cpu_s = [float(i["cpu_s"]) - float(info.get(a, {}).get("cpu_s", 0.0))
                            for a, i in end.items()]
    outcome.worker_compiled = [bool(i["compiled"]) for i in end_info]
