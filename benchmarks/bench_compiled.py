"""The compiled build of ftcnet (``FTCNET_COMPILE=1``, mypyc) against the pure package.

Run from the repository root (needs mypy, from the ``dev`` extra, and a C compiler)::

    .venv/bin/python benchmarks/bench_compiled.py [--scenario NAME ...] [--repeat 5]

A copy of the project in a temporary folder is built the way ``FTCNET_COMPILE=1 pip
install .`` builds the wheel (setup.py's extension modules: the modules of
``HOT_PATH`` in build_backend/ftcnet_build.py compiled with mypyc), with
``setup.py build_ext --inplace`` in the copy; the script then runs each scenario (by
default the six shipped 150 s ``paper_*`` runs) with the pure package and with the
compiled copy, each in its own process, and prints
the compile time, the best wall time of each (and its main thread's CPU time, the
figure a busy machine disturbs least), the real-time factors, their ratio, and whether
every trace column, the events and the bus statistics are bit-identical. Nothing in
the repository is built or changed.

Timings are figures to read, not assertions: nothing here fails on a slow machine.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "build_backend"))
from ftcnet_build import HOT_PATH  # noqa: E402 - the build's own list of modules

#: The shipped 150 s runs of the paper's experiment (ftcnet reproduce's scenarios).
PAPER_SCENARIOS = ("paper_normal", "paper_fault_none", "paper_fault_paper",
                   "paper_fault_oneoff", "paper_fault_local", "paper_fault_combined")

#: Run in a child process: best wall time of ``repeat`` runs and a hash per trace column.
_CHILD = r"""
import hashlib, json, sys, time
import numpy as np
import ftcnet
from ftcnet.sim.engine import Engine
from ftcnet.sim.scenario import load_scenario
sc = load_scenario(sys.argv[1])
best = cpu = float("inf")
for _ in range(int(sys.argv[2])):
    eng = Engine(sc)
    t0, c0 = time.perf_counter(), time.thread_time()
    res = eng.run()
    best = min(best, time.perf_counter() - t0)
    cpu = min(cpu, time.thread_time() - c0)
hashes = {k: hashlib.sha1(np.ascontiguousarray(v).tobytes()).hexdigest()
          for k, v in res.traces.items()}
events = repr([(e.t_s, e.kind, e.node, e.fault_class, sorted(e.data.items()))
               for e in res.events])
compiled = ftcnet.sim.engine.__file__.endswith((".so", ".pyd"))
print(json.dumps({"wall_s": best, "cpu_s": cpu, "simulated_s": sc.duration_s,
                  "hashes": hashes, "events": events, "bus": repr(res.bus),
                  "compiled": compiled}))
"""


def _run(pythonpath: Path, scenario: str, repeat: int) -> dict[str, object]:
    env = {**os.environ, "PYTHONPATH": str(pythonpath)}
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, scenario, str(repeat)],
        env=env, check=True, capture_output=True, text=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", action="append", metavar="NAME",
                    help="a scenario to time (repeatable; default the six paper_* runs)")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        print("no C compiler (cc, gcc) on PATH: mypyc cannot build", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="ftcnet-mypyc-") as tmp:
        work = Path(tmp)
        for name in ("pyproject.toml", "setup.py", "README.md"):
            shutil.copy2(ROOT / name, work / name)
        ignore = shutil.ignore_patterns("__pycache__", "*.so", "*.pyd")
        shutil.copytree(ROOT / "build_backend", work / "build_backend", ignore=ignore)
        shutil.copytree(ROOT / "src", work / "src", ignore=ignore)
        t0 = time.perf_counter()
        build = subprocess.run(
            [sys.executable, "setup.py", "build_ext", "--inplace"],
            cwd=work, env={**os.environ, "FTCNET_COMPILE": "1"},
            capture_output=True, text=True,
        )
        compile_s = time.perf_counter() - t0
        if build.returncode != 0:
            print(build.stdout[-3000:], build.stderr[-3000:], sep="\n", file=sys.stderr)
            print(f"mypyc failed (exit {build.returncode})", file=sys.stderr)
            return 1
        names = args.scenario or list(PAPER_SCENARIOS)
        runs = [(name, _run(ROOT / "src", name, args.repeat), _run(work / "src", name, args.repeat))
                for name in names]
    print(f"mypyc: {len(HOT_PATH)} modules compiled in {compile_s:.0f} s "
          f"(compiled engine imported: {all(f['compiled'] for _, _, f in runs)})")
    print(f"engine, best of {args.repeat} (wall; main thread CPU in brackets); "
          f"target 300x real time")
    for name, pure, fast in runs:
        sim = float(pure["simulated_s"])  # type: ignore[arg-type]
        wp, wf = float(pure["wall_s"]), float(fast["wall_s"])  # type: ignore[arg-type]
        cp, cf = float(pure["cpu_s"]), float(fast["cpu_s"])  # type: ignore[arg-type]
        same = all(pure[k] == fast[k] for k in ("hashes", "events", "bus"))
        print(f"  {name:22s} pure {wp:.3f} s ({cp:.3f}) = {sim / wp:4.0f}x   "
              f"compiled {wf:.3f} s ({cf:.3f}) = {sim / wf:4.0f}x   "
              f"speed-up {wp / wf:.2f}   bit-identical "
              f"{'yes' if same else 'NO'} ({len(pure['hashes'])} trace columns, "  # type: ignore[arg-type]
              f"events, bus statistics)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
