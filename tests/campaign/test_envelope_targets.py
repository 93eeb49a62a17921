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


def _row(key: str, strategy: str, **kw) -> dict:
    row = {
        "key": key, "baseline_key": None, "case": "lock_in_place", "index": 0, "point": 0,
        "replicate": 0, "ftcnet_version": "0.1.0", "params": "{}", "scenario": "{}",
        "seed": 1, "strategy": strategy, "repeat": "resync", "delta_mm": 25.0,
        "reference_kind": "square", "duration_s": 60.0, "n_faults": 0, "fault_kinds": "",
        "first_onset_s": None, "ok": True, "error_class": None, "error_message": None,
        "wall_s": 1.0, "simulated_s": 60.0, "J_mm": 4.0, "max_deviation_mm": 8.0,
        "above_delta_s": 0.0, "above_delta_frac": 0.0, "above_delta_after_onset_s": None,
        "max_deviation_after_onset_mm": None, "detections": 0, "false_detections": 0,
        "exposure_s": 60.0, "tracking_iae_mm_s": [1.0, 1.0, 1.0],
        "windows": [{"name": "fault", "start_s": 30.0, "end_s": 60.0, "J_mm": 2.0,
                     "max_deviation_mm": 8.0, "above_delta_s": 0.0}],
        "faults": [],
    }
    row.update(kw)
    return row


def _lock(delay: float) -> dict:
    return {
        "index": 0, "kind": "lock_in_place", "actuator": 2, "onset_s": 30.0,
        "end_s": None, "resistance_ohm": None, "gamma": None, "direction": None,
        "viscous_factor": None, "fault_class": "LOCK_IN_PLACE", "detected": True,
        "detected_s": 30.0 + delay, "delay_s": delay, "detected_by": "coordinator",
        "diagnosed_s": None, "isolated_node": 2, "isolation_correct": True,
        "isolated_s": 30.0 + delay, "isolation_delay_s": delay,
        "isolated_by": "coordinator", "classified_as": "LOCK_IN_PLACE",
        "classification_correct": True, "classified_s": 30.0 + delay,
        "classified_by": "coordinator", "resync_s": None, "wrong_isolations": 0,
    }


def test_the_total_failure_table_is_the_spread_after_the_onset(et, tmp_path):
    # Two lock-in-place draws, each under none and combined with its fault-free twin;
    # the largest spread after onset 40 / 52 mm (none; 1.5 s and 2.0 s above delta)
    # and 12 / 18 mm (combined, never above delta): counted by hand
    from ftcnet.campaign.report import build_report, write_report
    from ftcnet.campaign.store import CampaignStore

    rows = []
    for strat, spreads, above in (("none", (40.0, 52.0), (1.5, 2.0)),
                                  ("combined", (12.0, 18.0), (0.0, 0.0))):
        for seed, (mx, ab) in enumerate(zip(spreads, above, strict=True), 1):
            twin = f"t_{strat}_{seed}"
            rows.append(_row(twin, strat, seed=seed, case="fault_free"))
            rows.append(_row(
                f"f_{strat}_{seed}", strat, seed=seed, baseline_key=twin, n_faults=1,
                fault_kinds="lock_in_place", first_onset_s=30.0, exposure_s=30.0,
                max_deviation_after_onset_mm=mx, above_delta_after_onset_s=ab,
                faults=[_lock(0.31)]))
    store = CampaignStore(tmp_path / "c")
    store.open("hand", "spec", [r["key"] for r in rows], resume=False)
    store.write_batch(rows)
    write_report(build_report(tmp_path / "c"), tmp_path / "c" / "report")
    got = {r["strategy"]: r for r in et.targets(tmp_path / "c", 0.55)["total_failures"]}
    assert set(got) == {"none", "combined"}
    assert got["none"]["kind"] == "lock_in_place" and got["none"]["runs"] == 2
    assert got["none"]["spread_median_mm"] == pytest.approx(46.0)
    assert got["none"]["spread_max_mm"] == pytest.approx(52.0)
    assert got["none"]["above_delta_runs"] == 2
    assert got["none"]["above_delta_max_s"] == pytest.approx(2.0)
    assert got["combined"]["spread_max_mm"] == pytest.approx(18.0)
    assert got["combined"]["above_delta_runs"] == 0
    assert "| lock_in_place | combined | 2 | 15.0 mm | 18.0 mm | 0 | 0.00 s |" in (
        et._markdown(et.targets(tmp_path / "c", 0.55)))
