"""What compiling the engine's hot path would give: mypyc on a copy of the package.

Run from the repository root (needs mypy, from the ``dev`` extra, and a C compiler)::

    .venv/bin/python benchmarks/bench_compiled.py [--scenario paper_fault_paper] [--repeat 3]

The hot modules (bus, codec, E2E, node, controller, diagnosis, supervisor, reconfig,
coordinator, crane, sensor, engine) of a copy of ``src/ftcnet`` in a temporary folder
are compiled with mypyc; the script then runs the same scenario with the pure package
and with the compiled copy, each in its own process, and prints the compile time, the
best wall time of each, their ratio, and whether every trace column is bit-identical.
Nothing in the repository is built or changed: this measures a packaging option (a
compiled build of ftcnet), it does not ship one.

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

#: The engine's hot path (bench_engine.py --profile), with the modules whose classes
#: these subclass (a compiled class cannot have an interpreted subclass).
HOT_PATH = [
    "fieldbus/bus.py", "fieldbus/lockstep.py", "fieldbus/pycan.py", "fieldbus/codec.py",
    "fieldbus/e2e.py", "fieldbus/timing.py", "fieldbus/frame.py",
    "fieldbus/_generated_codec.py", "fieldbus/_generated_stuffing.py",
    "fieldbus/bitstuffing.py",
    "actuator/node.py", "actuator/driver.py", "actuator/controller.py",
    "actuator/diagnosis.py",
    "actuator/supervisor.py", "actuator/reconfig.py",
    "coordinator/coordinator.py", "coordinator/monitor.py", "coordinator/reference.py",
    "coordinator/view.py", "coordinator/isolation.py",
    "plant/crane.py", "plant/sensor.py", "sim/engine.py",
]

#: Run in a child process: best wall time of ``repeat`` runs and a hash per trace column.
_CHILD = r"""
import hashlib, json, sys, time
import numpy as np
import ftcnet
from ftcnet.sim.engine import Engine
from ftcnet.sim.scenario import load_scenario
sc = load_scenario(sys.argv[1])
best = float("inf")
for _ in range(int(sys.argv[2])):
    t0 = time.perf_counter()
    res = Engine(sc).run()
    best = min(best, time.perf_counter() - t0)
hashes = {k: hashlib.sha1(np.ascontiguousarray(v).tobytes()).hexdigest()
          for k, v in res.traces.items()}
compiled = ftcnet.sim.engine.__file__.endswith((".so", ".pyd"))
print(json.dumps({"wall_s": best, "simulated_s": sc.duration_s, "hashes": hashes,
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
    ap.add_argument("--scenario", default="paper_fault_paper")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        print("no C compiler (cc, gcc) on PATH: mypyc cannot build", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="ftcnet-mypyc-") as tmp:
        work = Path(tmp)
        shutil.copytree(ROOT / "src" / "ftcnet", work / "ftcnet")
        # mypy's settings for the build (the project's pyproject.toml would also hand
        # its setuptools layout to mypyc's build): the untyped libraries as Any
        (work / "mypy.ini").write_text(
            "[mypy]\npython_version = 3.11\nignore_missing_imports = True\n"
        )
        t0 = time.perf_counter()
        build = subprocess.run(
            [sys.executable, "-m", "mypyc", *(f"ftcnet/{m}" for m in HOT_PATH)],
            cwd=work, capture_output=True, text=True,
        )
        compile_s = time.perf_counter() - t0
        if build.returncode != 0:
            print(build.stdout[-3000:], build.stderr[-3000:], sep="\n", file=sys.stderr)
            print(f"mypyc failed (exit {build.returncode})", file=sys.stderr)
            return 1
        pure = _run(ROOT / "src", args.scenario, args.repeat)
        fast = _run(work, args.scenario, args.repeat)
    sim = float(pure["simulated_s"])  # type: ignore[arg-type]
    wp, wf = float(pure["wall_s"]), float(fast["wall_s"])  # type: ignore[arg-type]
    same = pure["hashes"] == fast["hashes"]
    print(f"mypyc: {len(HOT_PATH)} modules compiled in {compile_s:.0f} s "
          f"(compiled engine imported: {fast['compiled']})")
    print(f"engine  {args.scenario}: pure {wp:.3f} s = {sim / wp:.0f}x real time; "
          f"compiled {wf:.3f} s = {sim / wf:.0f}x (best of {args.repeat}); "
          f"speed-up {wp / wf:.2f}")
    print(f"traces bit-identical: {'yes' if same else 'NO'} "
          f"({len(pure['hashes'])} columns)")  # type: ignore[arg-type]
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
