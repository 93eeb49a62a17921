"""Rerun a campaign's stored faulty draws with this build and compare their scores.

Run from the repository root, on a campaign folder of ``ftcnet campaign run``::

    .venv/bin/python benchmarks/rerun_draws.py results/envelope --case two_faults \\
        --case intermittent [--workers 2] [--limit N]

Each stored row holds its resolved scenario (the ``scenario`` column); the script runs
it again in a process pool (:class:`concurrent.futures.ProcessPoolExecutor`, nothing
stored) and scores it with :func:`ftcnet.analysis.detection_scores`, as the campaign's
worker does. Printed: every fault whose detection, isolation or class changed against
the stored row, then per fault kind and strategy the faults detected, isolated right
and classified right (stored -> now) and the healthy nodes isolated. A change of the
diagnosis is measured on the campaign's own draws in minutes instead of the
campaign's hour (the J columns are not recomputed: the report needs the fault-free
twins). Use the compiled build for more than a few hundred runs.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import pyarrow.dataset as ds


def _score(scenario_json: str) -> list[dict[str, Any]]:
    from ftcnet.analysis import detection_scores
    from ftcnet.sim.engine import Engine
    from ftcnet.sim.scenario import Scenario

    res = Engine(Scenario.from_mapping(json.loads(scenario_json))).run()
    return [s.to_dict() for s in detection_scores(res.events)]


_FIELDS = (("detected", "detected"), ("isolated right", "isolation_correct"),
           ("classified right", "classification_correct"))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("folder", type=Path, help="the campaign folder (its runs/ dataset)")
    ap.add_argument("--case", action="append", default=[],
                    help="a case of the spec to rerun (repeatable; default: every case)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--limit", type=int, default=None,
                    help="rerun only the first N of the selected runs (by key)")
    args = ap.parse_args(argv)
    runs = args.folder / "runs"
    if not runs.is_dir():
        print(f"error: {runs} is not a campaign's runs folder", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    table = ds.dataset(runs, format="parquet").to_table().to_pandas()
    table = table[(table["n_faults"] > 0) & table["ok"]]
    if args.case:
        unknown = sorted(set(args.case) - set(table["case"]))
        if unknown:
            print(f"error: no faulty runs of case {', '.join(unknown)} in {runs}",
                  file=sys.stderr)
            return 2
        table = table[table["case"].isin(args.case)]
    rows = list(table.sort_values("key").itertuples(index=False))[:args.limit]
    with ProcessPoolExecutor(args.workers) as ex:
        scores = list(ex.map(_score, [r.scenario for r in rows], chunksize=4))
    count: collections.Counter[tuple[str, str, str]] = collections.Counter()
    for r, new in zip(rows, scores, strict=True):
        for f, s in zip(r.faults, new, strict=True):
            g = (f["kind"], r.strategy)
            count[(*g, "faults")] += 1
            for label, name in _FIELDS:
                old_ok = bool(f[name]) if name == "detected" else f[name] is True
                new_ok = (s["detected_s"] is not None) if name == "detected" else s[name] is True
                count[(*g, label + " stored")] += old_ok
                count[(*g, label + " now")] += new_ok
                if old_ok != new_ok:
                    print(f"{label} {old_ok} -> {new_ok}: {r.case} seed {r.seed} {r.strategy}, "
                          f"fault {f['index']} ({f['kind']}, actuator {f['actuator']}, onset "
                          f"{f['onset_s']:.2f} s): class {f['classified_as']} -> "
                          f"{s['classified_as']}, detected {f['detected_s']} -> {s['detected_s']}")
            count[(*g, "healthy isolated stored")] += int(f["wrong_isolations"] or 0)
            count[(*g, "healthy isolated now")] += int(s["wrong_isolations"])
    print()
    print("| kind | strategy | faults | detected | isolated right | classified right "
          "| healthy nodes isolated |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for kind, strat in sorted({k[:2] for k in count}):
        cells = [f"{count[(kind, strat, lab + ' stored')]} -> {count[(kind, strat, lab + ' now')]}"
                 for lab in ("detected", "isolated right", "classified right",
                             "healthy isolated")]
        print(f"| {kind} | {strat} | {count[(kind, strat, 'faults')]} | " + " | ".join(cells)
              + " |")
    print(f"\n{len(rows)} runs in {time.perf_counter() - t0:.0f} s, {args.workers} workers")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
