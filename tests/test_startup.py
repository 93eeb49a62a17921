"""Start-up: a subcommand imports only what it uses (docs/design.md §13).

Each check runs the command in a fresh interpreter and reads its ``sys.modules``: the
heavy libraries of other subcommands (python-control and matplotlib for ``tune`` and
the figures, pandas for the results tables) must not be there.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("control", "matplotlib", "pandas")

_PROBE = """
import json, sys
from ftcnet.cli import main
try:
    code = main(sys.argv[1:])
except SystemExit as exc:  # argparse's --version exits
    code = exc.code
print(json.dumps({"code": code, "modules": sorted(sys.modules)}))
"""


def _modules_after(*args: str) -> tuple[int, set[str]]:
    done = subprocess.run(
        [sys.executable, "-c", _PROBE, *args], capture_output=True, text=True, check=False
    )
    last = json.loads(done.stdout.strip().splitlines()[-1])
    return int(last["code"]), set(last["modules"])


@pytest.mark.parametrize(
    "args",
    [
        ("--version",),
        ("validate", "paper_fault_paper"),
        ("validate", "paper_normal", "--json"),
    ],
)
def test_no_heavy_imports(args: tuple[str, ...]) -> None:
    code, modules = _modules_after(*args)
    assert code == 0
    loaded = sorted(m for m in modules if m.split(".")[0] in HEAVY)
    assert not loaded, f"ftcnet {' '.join(args)} imported {loaded[:5]}"


def test_version_imports_no_numpy() -> None:
    # --version builds no subcommand's parser: not even numpy
    code, modules = _modules_after("--version")
    assert code == 0 and "numpy" not in modules


def test_the_probe_sees_a_heavy_import() -> None:
    # the check can fail: tune imports python-control for its analysis
    code, modules = _modules_after("tune", "--model", "integrating-lag", "--k", "9.43",
                                   "--tau", "4", "--eps", "1")
    assert code == 0 and "control" in modules
