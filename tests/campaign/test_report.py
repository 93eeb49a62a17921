"""The campaign report: rates, delays, J change and the threshold study, on rows whose
answers are counted by hand, and the files it writes."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ftcnet.campaign.report import build_report, write_report
from ftcnet.campaign.store import CampaignStore
from ftcnet.cli import main


def _row(key: str, **kw: Any) -> dict[str, Any]:
    row: dict[str, Any] = {
        "key": key, "baseline_key": None, "case": "c", "index": 0, "point": 0, "replicate": 0,
        "ftcnet_version": "0.1.0", "params": "{}", "scenario": "{}", "seed": 1,
        "strategy": "none", "repeat": "resync", "delta_mm": 25.0, "reference_kind": "ramps",
        "duration_s": 60.0, "n_faults": 0, "fault_kinds": "", "first_onset_s": None,
        "ok": True, "error_class": None, "error_message": None, "wall_s": 1.0,
        "simulated_s": 60.0, "J_mm": 4.0, "max_deviation_mm": 8.0, "above_delta_s": 0.0,
        "above_delta_frac": 0.0, "above_delta_after_onset_s": None,
        "max_deviation_after_onset_mm": None, "detections": 0, "false_detections": 0,
        "exposure_s": 60.0, "tracking_iae_mm_s": [1.0, 1.0, 1.0], "windows": [], "faults": [],
    }
    row.update(kw)
    return row


def _fault(delay: float | None, iso: bool | None, cls: str | None, **kw: Any) -> dict[str, Any]:
    f: dict[str, Any] = {
        "index": 0, "kind": "resistance", "actuator": 1, "onset_s": 30.0, "end_s": None,
        "resistance_ohm": 8.0, "gamma": None, "direction": None, "viscous_factor": None,
        "fault_class": "LOSS_OF_EFFECTIVENESS", "detected": delay is not None,
        "detected_s": None if delay is None else 30.0 + delay, "delay_s": delay,
        "detected_by": None if delay is None else "node", "diagnosed_s": None,
        "isolated_node": None if iso is None else (1 if iso else 2), "isolation_correct": iso,
        "isolated_s": None if delay is None else 30.5 + delay,
        "isolation_delay_s": None if delay is None else 0.5 + delay,
        "isolated_by": None if iso is None else "coordinator",
        "classified_as": cls, "classification_correct": None if cls is None else (
            cls == "LOSS_OF_EFFECTIVENESS"),
        "classified_s": None if cls is None else 33.0 + (delay or 0.0),
        "classified_by": None if cls is None else "coordinator", "resync_s": 1.0,
    }
    f.update(kw)
    return f


def _window(j: float, start: float = 35.0) -> dict[str, Any]:
    return {"name": "after", "start_s": start, "end_s": start + 20.0, "J_mm": j,
            "max_deviation_mm": 2 * j, "above_delta_s": 0.5}


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    # Fault-free at delta 25: twins t1..t4 (J after onset 4, 4, 5, 2 mm), t3 with 2 false
    # detections. Faulty: 4 resistance faults, delays 1, 2, 3 s and one missed; the
    # isolation of the 2 s one wrong; the 3 s one classified as FLOAT, 2 healthy nodes
    # isolated in its episode. Delta 10: one
    # fault-free run with 1 false detection, one fault detected after 0.5 s.
    rows = [
        _row("t1", windows=[_window(4.0)]),
        _row("t2", seed=2, windows=[_window(4.0)]),
        _row("t3", seed=3, false_detections=2, detections=2, windows=[_window(5.0)]),
        _row("t4", seed=4, windows=[_window(2.0)]),
        _row("f1", baseline_key="t1", n_faults=1, fault_kinds="resistance", first_onset_s=30.0,
             exposure_s=30.0, faults=[_fault(1.0, True, "LOSS_OF_EFFECTIVENESS")],
             windows=[_window(5.0), _window(9.0, start=0.0)]),
        _row("f2", baseline_key="t2", seed=2, n_faults=1, fault_kinds="resistance",
             first_onset_s=30.0, exposure_s=30.0,
             faults=[_fault(2.0, False, "LOSS_OF_EFFECTIVENESS")], windows=[_window(8.0)]),
        _row("f3", baseline_key="t3", seed=3, n_faults=1, fault_kinds="resistance",
             first_onset_s=30.0, exposure_s=30.0,
             faults=[_fault(3.0, True, "FLOAT", wrong_isolations=2)],
             windows=[_window(5.0)]),
        _row("f4", baseline_key="t4", seed=4, n_faults=1, fault_kinds="resistance",
             first_onset_s=30.0, exposure_s=30.0, faults=[_fault(None, None, None)],
             windows=[_window(2.2)]),
        _row("d10", delta_mm=10.0, false_detections=1, detections=1),
        _row("g10", delta_mm=10.0, n_faults=1, fault_kinds="resistance", first_onset_s=30.0,
             exposure_s=30.0, faults=[_fault(0.5, True, "LOSS_OF_EFFECTIVENESS")]),
        _row("e1", ok=False, error_class="FaultError", error_message="overlaps", J_mm=None),
    ]
    store = CampaignStore(tmp_path / "c")
    store.open("hand", "spec", [r["key"] for r in rows], resume=False)
    store.write_batch(rows[:5])
    store.write_batch(rows[5:])
    return tmp_path / "c"


def test_diagnosis_rates_and_delays(folder: Path) -> None:
    rep = build_report(folder)
    d = rep.diagnosis.set_index("fault_kind").loc["resistance (LOSS_OF_EFFECTIVENESS)"]
    assert d["faults"] == 5  # 4 at delta 25, 1 at delta 10
    assert d["detection_rate"] == pytest.approx(4 / 5)
    assert d["false_negative_rate"] == pytest.approx(1 / 5)
    assert d["isolation_accuracy"] == pytest.approx(3 / 4)  # over the detected
    assert d["classification_accuracy"] == pytest.approx(3 / 4)
    assert d["wrong_isolations"] == 2  # f3's; the others stored none (None: 0)
    # delays 0.5, 1, 2, 3 s: median 1.5, max 3, p95 by linear interpolation 2.85
    assert d["detect_median_s"] == pytest.approx(1.5)
    assert d["detect_p95_s"] == pytest.approx(2.0 + 0.85 * 1.0)
    assert d["detect_max_s"] == pytest.approx(3.0)
    assert d["isolate_median_s"] == pytest.approx(2.0)


def test_false_alarms_per_strategy_and_delta(folder: Path) -> None:
    fa = build_report(folder).false_alarms.set_index("delta_mm")
    assert fa.loc[25.0, "fault_free_runs"] == 4
    assert fa.loc[25.0, "false_positive_rate"] == pytest.approx(1 / 4)
    # 2 false alarms over 4 x 60 s fault-free runs and 4 x 30 s before the onsets
    assert fa.loc[25.0, "false_alarms_per_hour"] == pytest.approx(2 / ((240 + 120) / 3600))
    assert fa.loc[10.0, "false_positive_rate"] == pytest.approx(1.0)


def test_j_change_against_the_fault_free_twin(folder: Path) -> None:
    rep = build_report(folder)
    jc = rep.j_change.set_index("key")
    # only the windows starting at or after the onset: f1's 0 s window is left out
    assert len(jc) == 4 and jc.loc["f1", "J_mm"] == 5.0
    assert jc.loc["f1", "change_pct"] == pytest.approx(25.0)
    assert jc.loc["f2", "change_pct"] == pytest.approx(100.0)
    assert jc.loc["f3", "change_pct"] == pytest.approx(0.0)
    assert jc.loc["f4", "change_mm"] == pytest.approx(0.2)
    s = rep.j_summary.iloc[0]
    assert s["change_pct_median"] == pytest.approx((10.0 + 25.0) / 2)
    assert s["severe_fraction"] == pytest.approx(1 / 4)  # > +25 %: f2 only


def test_confusion_and_threshold(folder: Path) -> None:
    rep = build_report(folder)
    cm = rep.confusion
    row = cm.loc["resistance (LOSS_OF_EFFECTIVENESS)"]
    assert row["LOSS_OF_EFFECTIVENESS"] == 3 and row["FLOAT"] == 1 and row["not detected"] == 1
    th = rep.threshold.set_index("delta_mm")
    assert th.loc[25.0, "detection_rate"] == pytest.approx(3 / 4)
    assert th.loc[25.0, "false_alarm_rate"] == pytest.approx(1 / 4)
    assert th.loc[10.0, "detection_rate"] == pytest.approx(1.0)
    assert th.loc[10.0, "detect_median_s"] == pytest.approx(0.5)
    assert list(rep.errors["error_class"]) == ["FaultError"]


def test_write_report_and_the_command(folder: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = folder.parent / "rep"
    files = write_report(build_report(folder), out)
    for name in ("report.md", "diagnosis.csv", "roc.png", "confusion.png", "j_change_box.png",
                 "delay_vs_delta.png", "delay_hist.png", "summary.json", "threshold.csv"):
        assert name in files and (out / name).stat().st_size > 0
    assert (out / "roc.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (out / "report.md").read_text()
    assert "## Threshold study" in md and "resistance (LOSS_OF_EFFECTIVENESS)" in md
    assert main(["campaign", "report", str(folder), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["runs"] == 11 and data["failed"] == 1 and data["faults"] == 5
    assert all(v is None or math.isfinite(v) for r in data["diagnosis"] for v in r.values()
               if isinstance(v, float))
    assert (folder / "report" / "report.md").is_file()
    # a report folder is replaced whole; any other folder is refused
    other = folder.parent / "other"
    other.mkdir()
    (other / "keep.txt").write_text("x")
    assert main(["campaign", "report", str(folder), "--out", str(other)]) == 2
    assert (other / "keep.txt").read_text() == "x"
    assert main(["campaign", "report", str(folder.parent / "nothing")]) == 2


def test_the_j_box_figure_has_one_box_per_case_and_strategy(tmp_path: Path) -> None:
    # Two cases in the plan's order "zeta" (index 0-1), then "alpha" (index 2), stored
    # in the reverse order; "alpha" has no paper run. J changes against the twins (J 4
    # mm): zeta none 8 mm +100 %, zeta paper 5 mm +25 %, alpha none 2 mm -50 %. The
    # boxes: slot 0 holds none at -0.2 and paper at +0.2 (0.8 / 2 strategies wide),
    # slot 1 none at 0.8; each median the group's change.
    from ftcnet.campaign.report import j_box_figure

    fault = [_fault(1.0, True, "LOSS_OF_EFFECTIVENESS")]
    kw = {"n_faults": 1, "fault_kinds": "resistance", "first_onset_s": 30.0,
          "exposure_s": 30.0, "faults": fault}
    rows = [
        _row("a", case="alpha", index=2, baseline_key="t", windows=[_window(2.0)], **kw),
        _row("zp", case="zeta", index=1, strategy="paper", repeat="receding", baseline_key="tp",
             windows=[_window(5.0)], **kw),
        _row("zn", case="zeta", index=0, baseline_key="t", windows=[_window(8.0)], **kw),
        _row("t", case="twins", index=3, windows=[_window(4.0)]),
        _row("tp", case="twins", index=4, strategy="paper", repeat="receding",
             windows=[_window(4.0)]),
    ]
    store = CampaignStore(tmp_path / "c")
    store.open("hand", "spec", [r["key"] for r in rows], resume=False)
    store.write_batch(rows)
    ax = j_box_figure(build_report(tmp_path / "c")).axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["zeta", "alpha"]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["none", "paper"]
    def centre(p: Any) -> float:
        x = p.get_path().vertices[:, 0]
        return float(x.min() + x.max()) / 2

    boxes = sorted((centre(p), p.get_facecolor()[:3]) for p in ax.patches)
    assert [x for x, _ in boxes] == pytest.approx([-0.2, 0.2, 0.8], abs=0.02)
    assert boxes[0][1] == boxes[2][1] != boxes[1][1]  # a colour per strategy
    medians = sorted((float(np.mean(m.get_xdata())), float(m.get_ydata()[0]))
                     for m in ax.lines if m.get_gid() == "median")
    assert [x for x, _ in medians] == pytest.approx([-0.2, 0.2, 0.8], abs=0.02)
    assert [y for _, y in medians] == pytest.approx([100.0, 25.0, -50.0])
