"""The envelope script's attribution of a window to its fault (``benchmarks/envelope_targets.py``).

A fault's J window is the 30 s after its onset; a second fault active in that window
(it started before the window ends and had not ended before it starts) shares it.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import pandas as pd
import pytest

_SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "envelope_targets.py"


@pytest.fixture(scope="module")
def et():
    spec = importlib.util.spec_from_file_location("envelope_targets", _SCRIPT)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["envelope_targets"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_a_window_is_shared_only_with_a_fault_active_in_it(et):
    rows = [
        # two faults 20 s apart: the first's window [30, 60) holds the second's onset
        ("a", 0, 30.0, math.nan), ("a", 1, 50.0, math.nan),
        # 40 s apart: the second's onset is past the first's window, but the first is
        # permanent, so it is still active in the second's window
        ("b", 0, 30.0, math.nan), ("b", 1, 70.0, math.nan),
        # an intermittent fault: off at 45 s, on again at 60 s (the first's window is
        # [30, 60): the re-onset at 60 s is its end, not inside it)
        ("c", 0, 30.0, 45.0), ("c", 1, 60.0, math.nan),
        # one fault alone
        ("d", 0, 30.0, math.nan),
    ]
    df = pd.DataFrame(rows, columns=["key", "fault_index", "onset_s", "end_s"])
    keys = list(zip(df["key"], df["fault_index"], strict=True))
    got = dict(zip(keys, et._shared_window(df), strict=True))
    assert got == {("a", 0): True, ("a", 1): True, ("b", 0): False, ("b", 1): True,
                   ("c", 0): False, ("c", 1): False, ("d", 0): False}
