"""``ftcnet hil``: start the rig's processes, watch them, gather one run's results.

:func:`run_rig` (options :class:`RigOptions`, checked by :func:`check_options`) starts,
in this order, the python-can-remote server (``--bus remote``), the CAN listener (when
a CAN log is asked for), one ``ftcnet node`` process per node and the ``ftcnet
coordinator`` process, each in its own session; the coordinator releases its first
SYNC once every part printed its ready line. The run ends when the coordinator ends:
a node that dies is the coordinator's to notice, the coordinator dying is the nodes'
(their watchdog), the bus server dying ends every part with a bus error and the
results gathered so far are written, marked incomplete. The parts' files are assembled
into one :class:`HilResult` (the results of ``ftcnet run`` plus a ``hil`` block and
``timing.parquet``). With ``--bus virtual`` the same runners run as threads of this
process. Processes, stops and results in detail: docs/design.md §15.1, §15.2, §15.6.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from ftcnet.errors import BusError, InputError
from ftcnet.hil.busspec import BusSpec, port_free
from ftcnet.hil.drivers import BUILTIN_DRIVER, load_driver_factory
from ftcnet.hil.parts import check_node_id, node_ids
from ftcnet.hil.process import (
    BLAS_THREAD_VARS,
    check_realtime_allowed,
    realtime,
    scheduling,
)
from ftcnet.hil.timing import TimingRecord, percentiles
from ftcnet.sim.result import BusSummary, EventRecord, Result

__all__ = ["HilResult", "RigOptions", "run_rig"]

#: Wall seconds a part may take to come up (imports and the engine's wiring, on a
#: loaded machine).
READY_TIMEOUT_S = 120.0
#: Wall seconds between SIGTERM and SIGKILL when the rig stops its processes.
KILL_AFTER_S = 1.5


@dataclass
class HilResult(Result):
    """A :class:`~ftcnet.sim.result.Result` with the rig's ``hil`` block.

    Attributes
    ----------
    hil : dict
        ``complete``, ``error``, ``bus``, ``speed``, ``drivers``, ``timing`` (the
        :meth:`TimingRecord.summary`), ``node_compute``, ``nodes_lost``, ``processes``.
    """

    hil: dict[str, Any] = field(default_factory=dict)
    timing: TimingRecord | None = None

    def summary(self) -> dict[str, Any]:
        """``ftcnet run``'s summary plus ``hil``."""
        d = super().summary()
        d["hil"] = self.hil
        return d

    def extra_files(self) -> dict[str, Callable[[Path], object]]:
        """The rig's own file for :meth:`write`: ``timing.parquet``."""
        timing = self.timing
        return {} if timing is None else {"timing.parquet": timing.write_parquet}


@dataclass
class RigOptions:
    """The options of one rig run (``ftcnet hil``'s command line).

    Attributes
    ----------
    scenario : str
        The scenario file or name, as the parts load it.
    overrides : list of str
        ``--set`` strings.
    bus : BusSpec
        The bus.
    speed : float
        1 real time, 0 as fast as the parts allow.
    drivers : dict of int to str
        The driver plugin of each node (default ``simulated``).
    port : int
        The remote server's port (0: a free one).
    work : path or None
        The parts' work folder (default: a temporary one, removed after).
    can_log : str or None
        ``asc`` / ``blf`` / None (default: the scenario's ``outputs.can_log``).
    status_wait_s, sync_timeout_s, hold_s : float
        Speed-0 waits and the nodes' safe hold (``ftcnet node`` / ``coordinator``).
        ``sync_timeout_s`` None: ``2 status_wait_s + 1`` (a node must not give up on
        a SYNC the coordinator holds back while it waits for a slow node).
    watchdog_cycles, lost_after : int
        The nodes' watchdog and the coordinator's lost-node limit, in cycles.
    rt_priority : int or None
        Every part's SCHED_FIFO priority (1..99, ``--rt-priority``; docs/design.md
        §15.9); None: the ordinary scheduler.
    """

    scenario: str
    overrides: list[str]
    bus: BusSpec
    speed: float = 1.0
    drivers: dict[int, str] = field(default_factory=dict)
    port: int = 0
    work: str | None = None
    can_log: str | None = None
    status_wait_s: float = 1.0
    sync_timeout_s: float | None = None
    hold_s: float = 1.0
    watchdog_cycles: int = 3
    lost_after: int = 3
    rt_priority: int | None = None


class _Child:
    """One process of the rig, its stdout lines read by a thread."""

    def __init__(self, name: str, argv: list[str], env: Mapping[str, str],
                 stdin: bool = False, stderr: Path | None = None) -> None:
        self.name = name
        err = None if stderr is None else stderr.open("w")
        try:
            self.proc = subprocess.Popen(
                argv, stdout=subprocess.PIPE, text=True, start_new_session=True,
                env=dict(env), stdin=subprocess.PIPE if stdin else subprocess.DEVNULL,
                stderr=err,
            )
        finally:
            if err is not None:
                err.close()
        self.lines: list[str] = []
        self.cpu_s: float | None = None
        self.sched: dict[str, object] | None = None  # the kernel's, once it is ready
        self.returncode: int | None = None
        self._got = threading.Condition()
        self._reader = threading.Thread(target=self._read, args=(self.proc.stdout,),
                                        daemon=True)
        self._reader.start()

    def _read(self, stream: IO[str] | None) -> None:
        if stream is None:
            return
        for line in stream:
            with self._got:
                self.lines.append(line.rstrip("\n"))
                self._got.notify_all()
        with self._got:
            self._got.notify_all()

    def go(self) -> None:
        """Write the start line to the process's stdin."""
        if self.proc.stdin is not None:
            self.proc.stdin.write("go\n")
            self.proc.stdin.flush()

    @property
    def pid(self) -> int:
        return self.proc.pid

    def wait_line(self, pred: Callable[[str], bool], timeout_s: float) -> str | None:
        """The first line ``pred`` accepts, waiting up to ``timeout_s``; None if the
        process ended or the time ran out first."""
        end = time.monotonic() + timeout_s
        with self._got:
            while True:
                for ln in self.lines:
                    if pred(ln):
                        return ln
                if self.poll() is not None and not self._reader.is_alive():
                    return None
                left = end - time.monotonic()
                if left <= 0:
                    return None
                self._got.wait(min(left, 0.1))

    def poll(self) -> int | None:
        """The exit code once the process ended (reaped with its CPU time)."""
        if self.returncode is not None:
            return self.returncode
        try:
            pid, status, ru = os.wait4(self.proc.pid, os.WNOHANG)
        except ChildProcessError:  # reaped elsewhere
            self.returncode = self.proc.poll()
            return self.returncode
        if pid == 0:
            return None
        self.returncode = os.waitstatus_to_exitcode(status)
        self.proc.returncode = self.returncode
        self.cpu_s = ru.ru_utime + ru.ru_stime
        return self.returncode

    def wait(self, timeout_s: float) -> int | None:
        end = time.monotonic() + timeout_s
        while self.poll() is None:
            if time.monotonic() >= end:
                return None
            time.sleep(0.01)
        return self.returncode

    def signal(self, sig: int) -> None:
        if self.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.proc.pid, sig)

    def info(self) -> dict[str, Any]:
        return {"pid": self.pid, "exit_code": self.returncode, "cpu_s": self.cpu_s,
                "scheduling": self.sched}


def _stop_all(children: Sequence[_Child]) -> None:
    """SIGTERM every child still running, SIGKILL what is left after KILL_AFTER_S."""
    for c in children:
        c.signal(signal.SIGTERM)
    end = time.monotonic() + KILL_AFTER_S
    for c in children:
        c.wait(max(0.0, end - time.monotonic()))
    for c in children:
        if c.poll() is None:
            c.signal(signal.SIGKILL)
            c.wait(5.0)


@contextlib.contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM to ``ftcnet hil`` stops the rig as Ctrl-C does; so does SIGINT even
    where it came ignored from the parent (a shell starts a command run with ``&``
    with SIGINT ignored, and Python then leaves it so: the rig ran on to its end)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def _raise(_sig: int, _frame: Any) -> None:
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, _raise)
    old_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)
        signal.signal(signal.SIGINT, old_int)


def _sync_timeout(opts: RigOptions) -> float:
    """The nodes' speed-0 watchdog: longer than any wait of the coordinator's."""
    if opts.sync_timeout_s is not None:
        return float(opts.sync_timeout_s)
    return 2.0 * opts.status_wait_s + 1.0


def check_options(scenario: Any, opts: RigOptions) -> None:
    """The rig's bad input, before anything starts (InputError, exit 2).

    Parameters
    ----------
    scenario : Any
        The :class:`~ftcnet.sim.scenario.Scenario`.
    opts : RigOptions
        The rig's options.

    Raises
    ------
    InputError
        A driver for no node of the scenario or no plugin, a ``--sync-timeout`` not above
        ``--status-wait``, a ``--port`` out of 1 .. 65535 or in use, or an
        ``--rt-priority`` out of range or not allowed here.
    """
    check_realtime_allowed(opts.rt_priority)
    for n, name in opts.drivers.items():
        check_node_id(scenario, n)
        load_driver_factory(name)
    if _sync_timeout(opts) <= opts.status_wait_s:
        raise InputError(
            f"--sync-timeout must exceed --status-wait ({opts.status_wait_s:g} s): a node "
            f"would take the coordinator's wait for a slow node as a lost SYNC, got "
            f"{_sync_timeout(opts):g} s")
    if opts.bus.interface == "remote" and opts.bus.channel is None and opts.port:
        if not 0 < opts.port < 65536:
            raise InputError(f"--port must be in 1..65535, got {opts.port}")
        if not port_free(opts.port):
            raise InputError(f"--port {opts.port}: 127.0.0.1:{opts.port} is in use")


def run_rig(scenario: Any, opts: RigOptions, *,
            started: Callable[[dict[str, int]], None] | None = None) -> HilResult:
    """Run ``scenario`` on the rig; return its result (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
        The validated scenario (loaded from ``opts.scenario`` and ``opts.overrides``).
    opts : RigOptions
        The rig's options.
    started : callable, optional
        Called with ``{part: pid}`` once every part is ready.

    Raises
    ------
    InputError
        Bad input: a driver no plugin provides, a node the scenario lacks, a port in use.
    KeyboardInterrupt
        Ctrl-C or SIGTERM: every part is stopped first.
    """
    check_options(scenario, opts)
    temp = opts.work is None
    work = Path(tempfile.mkdtemp(prefix="ftcnet-hil-")) if temp else Path(str(opts.work))
    work.mkdir(parents=True, exist_ok=True)
    fmt = opts.can_log or (scenario.outputs.can_log if scenario.outputs.can_log != "none"
                           else None)
    log_path = work / f"can.{fmt}" if fmt else None
    t_start = time.perf_counter()
    try:
        if opts.bus.in_process:
            state = _run_threads(scenario, opts, work, log_path, started)
        else:
            state = _run_processes(scenario, opts, work, log_path, started)
        res = _assemble(scenario, opts, work, state, log_path)
        res.wall_s = time.perf_counter() - t_start
        return res
    finally:
        if temp:
            shutil.rmtree(work, ignore_errors=True)


def _py() -> list[str]:
    return [sys.executable]


def _part_args(scenario_arg: str, overrides: Sequence[str], bus: str, speed: float,
               work: Path, rt_priority: int | None) -> list[str]:
    args = [scenario_arg]
    for o in overrides:
        args += ["--set", o]
    return [*args, "--bus", bus, "--speed", repr(speed), "--work", str(work),
            *_rt(rt_priority)]


def _rt(priority: int | None) -> list[str]:
    return [] if priority is None else ["--rt-priority", str(priority)]


def _run_processes(scenario: Any, opts: RigOptions, work: Path, log_path: Path | None,
                   started: Callable[[dict[str, int]], None] | None) -> dict[str, Any]:
    env = dict(os.environ)
    env.setdefault("PYTHONUNBUFFERED", "1")
    for var in BLAS_THREAD_VARS:
        # one BLAS thread a part: their matrices are tiny, and idle OpenBLAS workers
        # spin, which under --rt-priority takes the cores from the other parts
        env.setdefault(var, "1")
    children: list[_Child] = []
    server: _Child | None = None
    spec = opts.bus
    state: dict[str, Any] = {"error": None, "children": children}
    with _terminate_as_interrupt():
        try:
            if spec.interface == "remote" and spec.channel is None:
                # (its own log: python-can-remote reports every client that goes away)
                server = _Child("server", [*_py(), "-m", "ftcnet.hil.server", "--port",
                                           str(opts.port), *_rt(opts.rt_priority)], env,
                                stderr=work / "server.log")
                line = server.wait_line(lambda s: s.strip().isdigit(), READY_TIMEOUT_S)
                if line is None:
                    raise InputError(f"the python-can-remote server did not start on "
                                     f"127.0.0.1:{opts.port or 'a free port'}")
                spec = spec.with_channel(f"ws://127.0.0.1:{int(line)}/")
            state["bus"] = spec.describe()
            bus_arg = spec.cli_arg()
            listener = None
            if log_path is not None:
                listener = _Child("listener", [*_py(), "-m", "ftcnet.hil.listener",
                                               "--bus", bus_arg, "--out", str(log_path),
                                               *_rt(opts.rt_priority)], env)
                children.append(listener)
            nodes: dict[int, _Child] = {}
            for n in node_ids(scenario):
                argv = [*_py(), "-m", "ftcnet", "node",
                        *_part_args(opts.scenario, opts.overrides, bus_arg, opts.speed, work,
                                    opts.rt_priority),
                        "--id", str(n), "--driver", opts.drivers.get(n, BUILTIN_DRIVER),
                        "--sync-timeout", repr(_sync_timeout(opts)),
                        "--hold", repr(opts.hold_s),
                        "--watchdog", str(opts.watchdog_cycles)]
                nodes[n] = _Child(f"node{n}", argv, env)
                children.append(nodes[n])
            # the coordinator comes up with the others and releases its first SYNC on
            # the go line, once every part listens
            coord = _Child("coordinator", [*_py(), "-m", "ftcnet", "coordinator",
                                           *_part_args(opts.scenario, opts.overrides,
                                                       bus_arg, opts.speed, work,
                                                       opts.rt_priority),
                                           "--status-wait", repr(opts.status_wait_s),
                                           "--lost-after", str(opts.lost_after),
                                           "--go-on-stdin"], env, stdin=True)
            children.append(coord)
            waits: list[tuple[_Child, str]] = [(c, f"node {n} ready") for n, c in
                                               nodes.items()]
            if listener is not None:
                waits.append((listener, "ready"))
            waits.append((coord, "coordinator ready"))
            _await_ready(waits, server)
            for c in [*children, *([server] if server is not None else [])]:
                c.sched = scheduling(c.pid)  # the kernel's word, not the part's
            pids = {c.name: c.pid for c in children}
            if server is not None:
                pids["server"] = server.pid
            with (work / "rig.json").open("w") as fh:
                json.dump({"pids": pids, "bus": spec.describe()}, fh)
            coord.go()
            if started is not None:
                started(pids)
            state["error"] = _watch(coord, list(nodes.values()), server, spec, opts)
            # the nodes end on the last SYNC, or on their watchdog when it stopped
            linger = opts.hold_s + max(_sync_timeout(opts),
                                       opts.watchdog_cycles * scenario.period_s) + 5.0
            for c in nodes.values():
                c.wait(linger)
            if listener is not None:
                listener.signal(signal.SIGTERM)
                listener.wait(5.0)
        finally:
            _stop_all(children)
            if server is not None:
                _stop_all([server])
                children.append(server)
    state["processes"] = {c.name: c.info() for c in children}
    return state


def _starts(prefix: str) -> Callable[[str], bool]:
    return lambda s: s.startswith(prefix)


def _await_ready(waits: list[tuple[_Child, str]], server: _Child | None) -> None:
    for c, prefix in waits:
        line = c.wait_line(_starts(prefix), READY_TIMEOUT_S)
        if line is None:
            if server is not None and server.poll() is not None:
                raise BusError("the python-can-remote server exited during start-up")
            rc = c.poll()
            if rc == 2:  # the part refused its input (its stderr line says why)
                raise InputError(f"{c.name} refused its input (exit 2)")
            raise BusError(f"{c.name} did not come up (exit code {rc})")


def _watch(coord: _Child, nodes: list[_Child], server: _Child | None, spec: BusSpec,
           opts: RigOptions) -> str | None:
    """Wait for the coordinator to end; the error of an incomplete run, or None."""
    while True:
        if server is not None and server.poll() is not None:
            # every part notices on its own (a bus error naming the bus): give them the
            # 2 s, then the coordinator's partial record is what there is
            end = time.monotonic() + 2.0
            for c in [coord, *nodes]:
                c.wait(max(0.0, end - time.monotonic()))
            return f"bus {spec.describe()}: the python-can-remote server exited " \
                   f"(exit code {server.returncode})"
        rc = coord.poll()
        if rc is not None:
            if rc == 0:
                return None
            return f"the coordinator process ended with exit code {rc}"
        time.sleep(0.02)


def _run_threads(scenario: Any, opts: RigOptions, work: Path, log_path: Path | None,
                 started: Callable[[dict[str, int]], None] | None) -> dict[str, Any]:
    """``--bus virtual``: the same runners as threads of this process."""
    with realtime(opts.rt_priority):  # the parts' threads inherit it
        return _run_part_threads(scenario, opts, work, log_path, started)


def _run_part_threads(scenario: Any, opts: RigOptions, work: Path, log_path: Path | None,
                      started: Callable[[dict[str, int]], None] | None) -> dict[str, Any]:
    from ftcnet.hil.coordinator_runner import run_coordinator
    from ftcnet.hil.listener import listen
    from ftcnet.hil.node_runner import run_node
    from ftcnet.hil.parts import build_node

    spec = opts.bus
    stop = threading.Event()
    errors: list[str] = []
    ready = threading.Semaphore(0)

    def guarded(fn: Callable[[], Any]) -> Callable[[], None]:
        def body() -> None:
            try:
                fn()
            except BusError as exc:
                errors.append(str(exc))
            except Exception as exc:  # a part's failure ends the run, named
                errors.append(f"{type(exc).__name__}: {exc}")
                stop.set()
        return body

    threads: list[threading.Thread] = []
    if log_path is not None:
        threads.append(threading.Thread(target=guarded(
            lambda: listen(spec.cli_arg(), str(log_path), stop, ready.release))))
    parts = {n: build_node(scenario, n, opts.drivers.get(n, BUILTIN_DRIVER))
             for n in node_ids(scenario)}
    for n, p in parts.items():
        threads.append(threading.Thread(target=guarded(functools.partial(
            run_node, scenario, n, spec, speed=opts.speed, work=work,
            sync_timeout_s=_sync_timeout(opts), watchdog_cycles=opts.watchdog_cycles,
            hold_s=opts.hold_s, stop=stop, ready=ready.release, parts=p))))
    for t in threads:
        t.start()
    for _ in threads:
        ready.acquire()
    coord = threading.Thread(target=guarded(
        lambda: run_coordinator(scenario, spec, speed=opts.speed, work=work,
                                status_wait_s=opts.status_wait_s,
                                lost_after=opts.lost_after, stop=stop)))
    coord.start()
    if started is not None:
        started({"rig": os.getpid()})
    try:
        while coord.is_alive():
            coord.join(0.1)
        for t in threads[1 if log_path is not None else 0:]:
            t.join(opts.hold_s + _sync_timeout(opts) + 5.0)
    finally:
        stop.set()
        for t in threads:
            t.join(5.0)
    return {"error": errors[0] if errors else None, "bus": spec.describe(),
            "processes": {"rig": {"pid": os.getpid(), "exit_code": None, "cpu_s": None,
                                  "scheduling": scheduling(0)}}}


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        with path.open() as fh:
            data = json.load(fh)
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _assemble(scenario: Any, opts: RigOptions, work: Path, state: dict[str, Any],
              log_path: Path | None) -> HilResult:
    from ftcnet.actuator.node import TRACE_FIELDS
    from ftcnet.sim.engine import TRACE_NODE_FIELDS, fault_onset_events

    T = float(scenario.period_s)
    N = int(scenario.n_cycles)
    nodes = node_ids(scenario)
    cols: dict[str, np.ndarray] = {"t_s": np.arange(N, dtype=float) * T}
    width = 3 + len(TRACE_FIELDS)
    compute: list[np.ndarray] = []
    sync_lost = 0
    ends: dict[str, Any] = {}
    for n in nodes:
        table = np.full((N, width), np.nan)
        path = work / f"node{n}.trace"
        if path.exists():
            raw = np.fromfile(path, dtype=np.float64)
            raw = raw[: raw.size - raw.size % width].reshape(-1, width)
            cyc = raw[:, 0].astype(np.int64)
            keep = (cyc >= 0) & (cyc < N)
            table[cyc[keep]] = raw[keep]
            compute.append(raw[:, 2])
        end = _read_json(work / f"node{n}.json")
        ends[str(n)] = None if end is None else {k: end.get(k) for k in
                                                 ("ended", "cycles", "sync_lost", "error")}
        if end is not None:
            sync_lost += int(end.get("sync_lost") or 0)
        cols[f"y{n}_mm"] = np.ascontiguousarray(table[:, 1])
        for name, tmpl in TRACE_NODE_FIELDS.items():
            j = 3 + TRACE_FIELDS.index(name) if name in TRACE_FIELDS else None
            cols[tmpl.format(n=n)] = (np.ascontiguousarray(table[:, j]) if j is not None
                                      else np.full(N, np.nan))
    coord = _read_json(work / "coordinator.json") or {}
    events = fault_onset_events(scenario)
    events += [EventRecord.from_dict(e) for e in coord.get("events", [])]
    events.sort(key=lambda e: e.t_s)
    tpath = work / "timing.npz"
    timing = TimingRecord.load(tpath) if tpath.exists() else TimingRecord(N, nodes)
    tsum = timing.summary(period_s=T, bitrate=scenario.bus.bitrate, sync_lost=sync_lost)
    error = state.get("error") or coord.get("error")
    complete = error is None and bool(coord.get("complete"))
    lost = {int(k): float(v) for k, v in (coord.get("lost_nodes") or {}).items()}
    bus = BusSummary(
        frames=int(tsum["frames"]), dropped=int(tsum["frames_lost"]),
        crc_errors=int(coord.get("frames_rejected") or 0),
        overruns=0,  # (the rig's deadline misses are in the hil block, not bus overruns)
        load_pct_mean=float(tsum["bus_load_pct_mean"]),
        load_pct_max=float(tsum["bus_load_pct_max"]),
    )
    can_log = None
    fmt = log_path.suffix[1:] if log_path is not None else None
    if log_path is not None and log_path.exists():
        from ftcnet.fieldbus.canlog import read_log

        # the listener's frames, stamped with their arrival (wall s since it started)
        can_log = [(f.timestamp, f.arbitration_id, f.data) for f in read_log(log_path)]
    hil = {
        "complete": complete,
        "error": error,
        "bus": state.get("bus"),
        "speed": opts.speed,
        "drivers": {str(n): opts.drivers.get(n, BUILTIN_DRIVER) for n in nodes},
        "timing": tsum,
        "node_compute": percentiles(np.concatenate(compute) if compute else np.array([])),
        "nodes_lost": {str(k): v for k, v in lost.items()},
        "node_ends": ends,
        "coordinator_ended": coord.get("ended"),
        "processes": state.get("processes", {}),
    }
    res = HilResult(
        scenario_name=scenario.name, traces=cols, events=events, bus=bus,
        simulated_s=N * T, scenario=scenario.model_dump(mode="json"), hil=hil,
        timing=timing, can_log=can_log, can_log_format=fmt or "asc",
    )
    return res
