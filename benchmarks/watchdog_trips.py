"""False trips of the watchdogs on a lossy or corrupting bus, and the bus faults.

Run from the repository root::

    .venv/bin/python benchmarks/watchdog_trips.py [--seeds 5] [--duration 120]
        [--jobs 2]

Part 1, false trips: ``paper_normal`` (fault-free) over seeds 1..N on a bus that
drops 2 % or 10 % of the frames, or corrupts 10 % (one bit inverted; the receivers'
E2E check rejects the frame). Per bus it prints, summed over the seeds:

- ``holds``: the coordinator's 3-cycle watchdog found a node silent (no frame of it
  for ``watchdog_cycles`` = 3 cycles) and stopped the reference (a false trip: every
  node is alive; released when the node is heard again);
- ``failed``: nodes the coordinator declared failed for good (silent for the status
  timeout, 10 cycles; target 0);
- ``node trips``: nodes that went to their safe state because they heard neither SYNC
  nor CMD for ``cmd_timeout_cycles`` = 3 cycles (target 0);
- ``detections``: detections of the synchronisation monitor (target 0) and the largest
  spread, mm.

Part 2, the bus faults of ``[[bus.faults]]`` on ``paper_normal`` (seed 0): a node
silent from 30 s, a silent coordinator from 30 s, a babbler on id 0x000 and one on
0x7FF at the largest rate: how many cycles after the onset each is detected, and the
spread after it.

Figures to read, not assertions.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

BUSES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("drop 2 %", ("bus.drop_prob=0.02",)),
    ("drop 10 %", ("bus.drop_prob=0.1",)),
    ("corrupt 10 %", ("bus.corrupt_prob=0.1",)),
)

FAULTS: tuple[tuple[str, str], ...] = (
    ("node 2 silent", '{kind="silence",sender="node2",start_s=30.0}'),
    ("coordinator silent", '{kind="silence",sender="coordinator",start_s=30.0}'),
    ("node 1 babbles 0x000", '{kind="babble",sender="node1",start_s=30.0,babble_id=0,'
                             'rate_hz=21000.0}'),
    ("node 1 babbles 0x7FF", '{kind="babble",sender="node1",start_s=30.0,babble_id=2047,'
                             'rate_hz=21000.0}'),
)


def one(overrides: tuple[str, ...]) -> dict[str, float]:
    """Run ``paper_normal`` with ``overrides``; count the watchdogs' trips."""
    import numpy as np

    from ftcnet.sim import load_scenario
    from ftcnet.sim.engine import Engine

    eng = Engine(load_scenario("paper_normal", overrides))
    res = eng.run()
    y = np.vstack([res.traces[f"y{k}_mm"] for k in (1, 2, 3)])
    spread = y.max(0) - y.min(0)
    t = res.traces["t_s"]
    ev = res.events
    first = {}
    for e in ev:
        if e.kind in ("alarm", "safe_stop", "isolation") and e.t_s >= 30.0:
            first.setdefault("detected_s", e.t_s)
    return {
        "holds": eng.coordinator.watchdog_holds,
        "failed": sum(1 for e in ev if e.kind == "isolation"
                      and e.data.get("evidence") == "watchdog"),
        "node_trips": sum(n.counters["watchdog_trips"] for n in eng.nodes),
        "detections": sum(1 for e in ev if e.kind == "detection"),
        "max_spread_mm": float(spread.max()),
        "spread_after_30s_mm": float(spread[t >= 30.5].max()) if t[-1] > 30.5 else 0.0,
        "detected_s": first.get("detected_s", float("nan")),
    }


def main(argv: list[str] | None = None) -> int:
    """Print both parts."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--duration", type=float, default=120.0)
    p.add_argument("--jobs", type=int, default=2)
    args = p.parse_args(argv)
    dur = (f"duration_s={args.duration:g}",)
    jobs = [(name, (*ov, f"seed={s}", *dur)) for name, ov in BUSES
            for s in range(1, args.seeds + 1)]
    faults = [(name, (f"bus.faults=[{spec}]", "duration_s=40")) for name, spec in FAULTS]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        got = list(pool.map(one, [o for _, o in jobs]))
        fgot = list(pool.map(one, [o for _, o in faults]))
    print(f"false trips, paper_normal fault-free, seeds 1..{args.seeds}, "
          f"{args.duration:g} s each ({3 * args.duration / 0.01:.0f} node-cycles per run)")
    print(f"{'bus':14s} {'holds':>6s} {'failed':>7s} {'node trips':>11s} "
          f"{'detections':>11s} {'max spread mm':>14s}")
    for name, _ in BUSES:
        rows = [g for (n, _), g in zip(jobs, got, strict=True) if n == name]
        print(f"{name:14s} {sum(r['holds'] for r in rows):6.0f} "
              f"{sum(r['failed'] for r in rows):7.0f} "
              f"{sum(r['node_trips'] for r in rows):11.0f} "
              f"{sum(r['detections'] for r in rows):11.0f} "
              f"{max(r['max_spread_mm'] for r in rows):14.2f}")
    print("\nbus faults from 30 s, paper_normal seed 0, 40 s")
    print(f"{'fault':22s} {'first event s':>14s} {'cycles':>7s} {'failed':>7s} "
          f"{'node trips':>11s} {'spread after mm':>16s}")
    for (name, _), g in zip(faults, fgot, strict=True):
        cyc = round((g["detected_s"] - 30.0) / 0.01)
        print(f"{name:22s} {g['detected_s']:14.2f} {cyc:7d} {g['failed']:7.0f} "
              f"{g['node_trips']:11.0f} {g['spread_after_30s_mm']:16.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
