"""The opt-in compiled build (``FTCNET_COMPILE=1``, mypyc) runs bit-identical to the pure one.

Source: the pure package itself. The build is the one ``pip install .`` makes with
``FTCNET_COMPILE=1`` (setup.py's extension modules, build_backend/ftcnet_build.py's
list of modules and mypy options), run with ``setup.py build_ext --inplace`` in a copy
of the project in a temporary folder (no wheel, no network). A short run of the paper
scenario (paper_fault_paper in 20 s: both faults, their diagnosis, isolation and the
paper's reconfiguration) must give the same bytes in every trace column, the same events
and the same bus statistics.

Slow: the C compile takes one to two minutes (``-m "not slow"`` leaves it out).
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "build_backend"))
from ftcnet_build import HOT_PATH  # noqa: E402

pytestmark = pytest.mark.slow

#: Run in a child: the hashes of a short run and which of the hot modules are compiled.
_CHILD = r"""
import hashlib, importlib, json, sys
import numpy as np
from ftcnet.sim.engine import Engine
from ftcnet.sim.scenario import load_scenario
# both faults (1 at 5 s, 2 at 12 s), their diagnosis, detection, isolation and the
# paper's reconfiguration, in 20 s
sc = load_scenario("paper_fault_paper", ["duration_s=20", "windows=[]", "faults[0].onset_s=5",
                                         "faults[0].end_s=12", "faults[1].onset_s=12"])
res = Engine(sc).run()
traces = {k: hashlib.sha256(np.ascontiguousarray(v).tobytes()).hexdigest()
          for k, v in res.traces.items()}
events = [[e.t_s, e.kind, e.node, None if e.fault_class is None else int(e.fault_class),
           repr(sorted(e.data.items()))] for e in res.events]
compiled = {m: importlib.import_module(m).__file__.endswith((".so", ".pyd"))
            for m in sys.argv[1:]}
print(json.dumps({"traces": traces, "events": events, "bus": repr(res.bus),
                  "compiled": compiled}))
"""


def _run(src: Path, modules: list[str]) -> dict[str, object]:
    env = {**os.environ, "PYTHONPATH": str(src)}
    out = subprocess.run([sys.executable, "-c", _CHILD, *modules], env=env, cwd=src.parent,
                         check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_compiled_build_is_bit_identical_to_the_pure_package(tmp_path):
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no C compiler (cc, gcc) on PATH: the compiled build cannot be made")
    if importlib.util.find_spec("mypyc") is None:
        pytest.skip("mypyc is not installed (it comes with mypy: pip install mypy)")
    work = tmp_path / "ftcnet"
    work.mkdir()
    for name in ("pyproject.toml", "setup.py", "README.md"):
        shutil.copy2(ROOT / name, work / name)
    shutil.copytree(ROOT / "build_backend", work / "build_backend",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(ROOT / "src", work / "src", ignore=shutil.ignore_patterns("__pycache__"))
    build = subprocess.run(
        [sys.executable, "setup.py", "build_ext", "--inplace"],
        cwd=work, env={**os.environ, "FTCNET_COMPILE": "1"}, capture_output=True, text=True,
    )
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    modules = ["ftcnet." + m.removesuffix(".py").replace("/", ".") for m in HOT_PATH]
    fast = _run(work / "src", modules)
    pure = _run(ROOT / "src", modules)
    assert all(fast["compiled"].values()), fast["compiled"]  # type: ignore[union-attr]
    assert not any(pure["compiled"].values())  # type: ignore[union-attr]
    kinds = {e[1] for e in pure["events"]}  # type: ignore[union-attr]
    assert {"diagnosis", "isolation", "reconfiguration"} <= kinds  # the run exercises them
    assert fast["traces"] == pure["traces"]
    assert fast["events"] == pure["events"]
    assert fast["bus"] == pure["bus"]
