"""Trace hashes of every shipped scenario and a set of variants: the refactoring invariant.

Run from the repository root::

    .venv/bin/python benchmarks/trace_hashes.py                 # print one hash per run
    .venv/bin/python benchmarks/trace_hashes.py --save base.json  # keep them
    .venv/bin/python benchmarks/trace_hashes.py --compare base.json  # SAME / DIFFERENT per run

A run's hash is the SHA-1 of every trace column's bytes (in column order), of its events
(time, kind, node, class, data) and of its bus statistics. A refactor that keeps
behaviour keeps every hash; a change of behaviour changes the hashes of the runs it
touches, and ``--compare`` names them. ``--quick`` runs every variant for 40 s only.
The exit code is 0 unless ``--compare`` finds a difference (then 1).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

#: (label, scenario, overrides): the shipped scenarios and variants that reach other paths
#: (a lossy bus, another seed, a changed model, a CAN log, the coordinator's strategies).
VARIANTS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("paper_normal", "paper_normal", ()),
    ("paper_fault_none", "paper_fault_none", ()),
    ("paper_fault_paper", "paper_fault_paper", ()),
    ("paper_fault_oneoff", "paper_fault_oneoff", ()),
    ("paper_fault_local", "paper_fault_local", ()),
    ("paper_fault_combined", "paper_fault_combined", ()),
    ("lock_in_place", "lock_in_place", ()),
    ("float", "float", ()),
    ("hard_over", "hard_over", ()),
    ("paper_normal_seed2", "paper_normal", ("seed=2",)),
    ("paper_fault_paper_seed3", "paper_fault_paper", ("seed=3",)),
    ("paper_fault_none_lossy", "paper_fault_none",
     ("bus.drop_prob=0.02", "bus.delay_prob=0.1")),
    ("paper_fault_paper_lossy", "paper_fault_paper",
     ("bus.drop_prob=0.02", "bus.delay_prob=0.1")),
    ("paper_fault_local_lossy", "paper_fault_local",
     ("bus.drop_prob=0.02", "bus.delay_prob=0.1")),
    ("lock_in_place_lossy", "lock_in_place", ("bus.drop_prob=0.02", "bus.delay_prob=0.1")),
    ("paper_normal_delta10", "paper_normal", ("coordinator.delta_mm=10",)),
)


def run_hash(label: str, scenario: str, overrides: tuple[str, ...], quick: bool) -> str:
    """Run one variant in lockstep and return its hash (hex SHA-1)."""
    import numpy as np

    from ftcnet.sim import load_scenario
    from ftcnet.sim.engine import run

    extra = ("duration_s=40",) if quick else ()
    res = run(load_scenario(scenario, (*overrides, *extra)))
    h = hashlib.sha1()
    for name, col in res.traces.items():
        h.update(name.encode())
        h.update(np.ascontiguousarray(col).tobytes())
    events = [(e.t_s, e.kind, e.node, e.fault_class, sorted(e.data.items(), key=str))
              for e in res.events]
    h.update(repr(events).encode())
    h.update(json.dumps(res.bus.to_dict(), sort_keys=True, default=str).encode())
    return h.hexdigest()


def main(argv: list[str] | None = None) -> int:
    """Hash every variant; save or compare the hashes."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--save", type=Path, help="write the hashes to this JSON file")
    p.add_argument("--compare", type=Path, help="compare with hashes saved earlier")
    p.add_argument("--quick", action="store_true", help="40 s of every variant")
    p.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    p.add_argument("--only", nargs="*", help="labels to run (default: all)")
    args = p.parse_args(argv)
    todo = [v for v in VARIANTS if not args.only or v[0] in args.only]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = {v[0]: pool.submit(run_hash, *v, args.quick) for v in todo}
        hashes = {label: f.result() for label, f in futures.items()}
    base = json.loads(args.compare.read_text()) if args.compare else {}
    differ = 0
    for label, h in hashes.items():
        verdict = ""
        if args.compare:
            same = base.get(label) == h
            differ += not same
            verdict = "  SAME" if same else f"  DIFFERENT (was {base.get(label)})"
        print(f"{label:28s} {h}{verdict}")
    if args.save:
        args.save.write_text(json.dumps(hashes, indent=1) + "\n")
    if args.compare:
        print(f"{len(hashes) - differ} same, {differ} different")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
