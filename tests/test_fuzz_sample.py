"""A seeded sample of the input fuzz (issue item 4): mutated scenario files, ``--set``
values and ``tune`` arguments, 0 exit 1, 0 tracebacks, nothing over 5 s, and every
scenario that ``validate`` accepts, ``run`` accepts.

The cases are those of ``benchmarks/fuzz_scenarios.py`` (which runs >= 10,000 of them
and prints the figures of the README): its first 300 files, 30 ``--set`` and 30 tune
cases of seed 1, the same every run.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

_SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "fuzz_scenarios.py"


@pytest.fixture(scope="module")
def fuzz_module():
    spec = importlib.util.spec_from_file_location("fuzz_scenarios", _SCRIPT)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["fuzz_scenarios"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_seeded_sample_keeps_the_exit_code_promise(fuzz_module):
    figures = fuzz_module.fuzz(seed=1, files=300, sets=30, tunes=30, max_cycles=400)
    assert figures.failures == []
    assert figures.calls >= 360
    assert set(figures.exit_codes) <= {0, 2}
    assert figures.accepted > 30  # the sample reaches run, not only the error paths


def test_cases_are_reproducible(fuzz_module):
    bases = fuzz_module.base_scenarios()
    assert fuzz_module.make_file(17, 1, bases) == fuzz_module.make_file(17, 1, bases)
    assert fuzz_module.make_sets(5, 1) == fuzz_module.make_sets(5, 1)
    assert fuzz_module.make_file(17, 1, bases) != fuzz_module.make_file(17, 2, bases)
