"""The HIL rig in real time: timing figures of ``ftcnet hil`` over python-can-remote.

Run from the repository root::

    .venv/bin/python benchmarks/bench_hil.py [--scenario paper_fault_paper]
        [--duration 150] [--speed 1] [--bus remote] [--max-speed-search 1,2,4,8]
        [--rt-priority N]

Runs the scenario on the rig (one process per node, one for the coordinator, the
python-can-remote server and the CAN listener, all on this machine) and prints what a
HIL user reads first, against the targets of the rig:

- deadline misses (target 0): a STATUS that did not reach the coordinator before the
  next SYNC;
- SYNC release lateness against its absolute deadline, p50 / p99 / max (targets
  p99 <= 1 ms, max <= 5 ms);
- node latency, SYNC release to STATUS arrival at the coordinator, p50 / p99 / max
  (target p99 <= 2 ms);
- frames lost, the bus load, the CPU time each process used (``os.wait4``) as a share
  of the run's wall time;
- the J of each window against the lockstep engine's (same scenario and seed);
- with ``--rt-priority N``, every process of the rig under the SCHED_FIFO real-time
  policy at priority N (``ftcnet hil --rt-priority``; the policy the kernel gave each
  process is printed beside its CPU time);
- with ``--max-speed-search``, the highest of the given speeds with no deadline miss
  (each a shortened run of ``--search-duration`` s).

The machine's load is printed with the figures (``os.getloadavg``): on a shared machine
the real-time figures measure the contention as much as the rig. Timings are figures to
read, not assertions: nothing here fails on a slow machine.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any


def _rig(name: str, overrides: list[str], bus: str, speed: float, cycles: int,
         rt_priority: int | None) -> Any:
    from ftcnet.cli.hil import score_rig
    from ftcnet.hil.busspec import parse_bus
    from ftcnet.hil.rig import RigOptions, run_rig
    from ftcnet.sim.scenario import load_scenario

    sc = load_scenario(name, overrides)
    res = run_rig(sc, RigOptions(name, overrides, parse_bus(bus), speed=speed,
                                 watchdog_cycles=cycles, lost_after=cycles,
                                 rt_priority=rt_priority))
    return sc, score_rig(res, sc)


def _ms(d: dict[str, Any]) -> str:
    if d.get("p50_ms") is None:
        return "n/a"
    return f"p50 {d['p50_ms']:7.3f}  p99 {d['p99_ms']:7.3f}  max {d['max_ms']:7.3f} ms"


def _overrides(duration: float, full: float) -> list[str]:
    if duration >= full:
        return []
    return [f"duration_s={duration:g}", "windows=[]", "faults=[]"]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="paper_fault_paper")
    p.add_argument("--duration", type=float, default=None,
                   help="simulated seconds (default: the scenario's; shorter drops its "
                   "windows and faults)")
    p.add_argument("--speed", type=float, default=1.0)
    p.add_argument("--bus", default="remote")
    p.add_argument("--max-speed-search", default="", metavar="S1,S2,...")
    p.add_argument("--search-duration", type=float, default=10.0)
    p.add_argument("--watchdog", type=int, default=3, metavar="N",
                   help="the nodes' watchdog and the coordinator's lost-node limit, in "
                   "cycles (3, the rig's; more keeps a stalled machine's run going)")
    p.add_argument("--rt-priority", type=int, default=None, metavar="N",
                   help="every rig process under SCHED_FIFO at this priority (1..99)")
    args = p.parse_args()

    from ftcnet.analysis.scoring import scored
    from ftcnet.sim.engine import run
    from ftcnet.sim.scenario import load_scenario

    full = load_scenario(args.scenario).duration_s
    duration = full if args.duration is None else args.duration
    over = _overrides(duration, full)
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    sc, res = _rig(args.scenario, over, args.bus, args.speed, args.watchdog, args.rt_priority)
    wall = time.perf_counter() - t0
    load1 = os.getloadavg()
    h = res.hil
    t = h["timing"]
    print(f"{args.scenario}: {sc.duration_s:g} s at --speed {args.speed:g} over "
          f"{h['bus']} ({os.cpu_count()} cores; load average {load0[0]:.1f} before, "
          f"{load1[0]:.1f} after; {wall:.1f} s wall including start-up)")
    print(f"  complete: {h['complete']}  cycles: {t['cycles']}  watchdog / lost-node limit "
          f"{args.watchdog} cycles")
    for n, ts in h["nodes_lost"].items():
        print(f"  node {n} taken as lost at {ts:.2f} s")
    for n, e in h["node_ends"].items():
        if e is not None and e.get("ended") != "done":
            print(f"  node {n} ended {e.get('ended')} after SYNC {e.get('cycles')}")
    if "scored_until_s" in res.metrics:
        print(f"  metrics over the first {res.metrics['scored_until_s']:.2f} s (every rope "
              "known)")
    print(f"  deadline misses   {t['deadline_misses']:6d}          (target 0)")
    print(f"  SYNC lateness     {_ms(t['sync_lateness'])}  (targets p99 <= 1, max <= 5)")
    print(f"  node latency      {_ms(t['node_latency'])}  (target p99 <= 2)")
    for n, d in t["nodes"].items():
        print(f"    node {n}         {_ms(d)}  misses {d['deadline_misses']}")
    print(f"  node compute      {_ms(h['node_compute'])}  (SYNC in to STATUS out)")
    print(f"  frames lost {t['frames_lost']}, bus load {t['bus_load_pct_mean']:.1f} % mean /"
          f" {t['bus_load_pct_max']:.1f} % max")
    run_s = sc.duration_s / args.speed if args.speed > 0 else wall
    for name, info in h["processes"].items():
        cpu = info.get("cpu_s")
        share = f"{100.0 * cpu / run_s:5.1f} % of the run" if cpu is not None else ""
        sch = info.get("scheduling") or {}
        pol = f"  {sch.get('policy')} {sch.get('rt_priority')}" if sch else ""
        print(f"  CPU {name:12s} {cpu if cpu is not None else float('nan'):7.2f} s  {share}"
              f"{pol}")
    ref = scored(run(sc), sc)
    ref_w = {w["name"]: w for w in ref.metrics.get("windows", [])}
    for w_rig in res.metrics.get("windows", []):
        w_ref = ref_w[w_rig["name"]]
        ch = (w_rig["J_mm"] / w_ref["J_mm"] - 1.0) * 100.0 if w_ref["J_mm"] else float("nan")
        print(f"  J {w_rig['name']:14s} rig {w_rig['J_mm']:7.3f} mm, lockstep "
              f"{w_ref['J_mm']:7.3f} mm ({ch:+.1f} %)")
    print(f"  J whole run       rig {res.metrics['J_mm']:.3f} mm, lockstep "
          f"{ref.metrics['J_mm']:.3f} mm")
    if args.max_speed_search:
        best = None
        for s in [float(x) for x in args.max_speed_search.split(",") if x]:
            _sc, r = _rig(args.scenario, _overrides(args.search_duration, full), args.bus, s,
                          args.watchdog, args.rt_priority)
            m = r.hil["timing"]["deadline_misses"]
            print(f"  speed {s:g}: {m} deadline misses in {args.search_duration:g} s "
                  f"(load average {os.getloadavg()[0]:.1f})")
            if m == 0:
                best = s
        print(f"  highest speed with no deadline miss: {best if best is not None else 'none'}")


if __name__ == "__main__":
    main()
