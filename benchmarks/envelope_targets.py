"""The fault-envelope targets of a campaign, from its report's CSV tables.

``ftcnet campaign report DIR`` writes the diagnostic-competition tables (per fault class
and strategy). The fault-envelope work states its targets in other terms: a fault is
*severe* when its J change without accommodation (strategy ``none``, the same draw, in
the 30 s after its own onset) is at least +25 %, and every severe fault must be
detected; a loss-of-effectiveness-class fault is *accommodated* when its J change is at
most +25 % or at most +1 mm (whichever is larger); where the faulty drive cannot follow
the reference at all (gamma below ``--follow-gamma``) the target is the spread instead
(time above delta). A severe fault missed is also counted apart where another fault of
the same run is active in its window (``shared``): that J change is not its own alone.
A total failure (lock-in-place, float, hard-over) is judged by the spread after its
onset (the runs' ``max_deviation_after_onset_mm`` and ``above_delta_after_onset_s``):
within delta, every rope is within delta of the faulty one.
This script reads ``DIR/report/faults.csv``, ``j_change.csv``, ``false_alarms.csv``
and the stored runs, and prints those figures per class and strategy, so that the
README's envelope table is made by a command::

    ftcnet campaign run envelope --out results/envelope
    ftcnet campaign report results/envelope
    python benchmarks/envelope_targets.py results/envelope            # Markdown tables
    python benchmarks/envelope_targets.py results/envelope --json

The draws of one case are matched across strategies by (case, seed, delta, fault
kinds, first onset): the envelope's spec runs each draw under every strategy with the same
seed. Nothing here is timed; it only reads the tables.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import pandas as pd

from ftcnet.campaign.store import read_runs

LOE_KINDS = ("resistance", "loss_of_effectiveness", "friction")
TOTAL_KINDS = ("lock_in_place", "float", "hard_over")


def _draw_key(df: pd.DataFrame) -> pd.Series:
    return (df["case"].astype(str) + "|" + df["seed"].astype(str) + "|"
            + df["delta_mm"].astype(str) + "|" + df["fault_kinds"].astype(str) + "|"
            + df["start_s"].round(6).astype(str))


def _pct(x: float) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.1f} %"


def _s(x: float) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.2f} s"


def _shared_window(faults: pd.DataFrame, window_s: float = 30.0) -> pd.Series:
    """Whether another fault of the same run is active in a fault's J window.

    Parameters
    ----------
    faults : pandas.DataFrame
        One row per fault of a run (``key``, ``fault_index``, ``onset_s``, ``end_s``).
    window_s : float, optional
        The window after each onset, s (the envelope spec's 30 s).

    Returns
    -------
    pandas.Series of bool
        Aligned with ``faults``.
    """
    out = pd.Series(False, index=faults.index)
    for _key, g in faults.groupby("key"):
        for i, r in g.iterrows():
            t0, t1 = r["onset_s"], r["onset_s"] + window_s
            for j, o in g.iterrows():
                if j == i:
                    continue
                end = o["end_s"] if pd.notna(o["end_s"]) else math.inf
                if o["onset_s"] < t1 and end > t0:
                    out[i] = True
    return out


def targets(folder: Path, follow_gamma: float) -> dict:
    """The envelope figures of the campaign in ``folder`` (its ``report`` tables).

    Parameters
    ----------
    folder : Path
        The campaign folder (``ftcnet campaign run --out``), reported already.
    follow_gamma : float
        The smallest gamma at which the faulty drive still follows the shipped ramps
        within its supply; below it the spread target applies instead of J.

    Returns
    -------
    dict
        ``detection``, ``accommodation``, ``cannot_follow``, ``total_failures``,
        ``false_alarms`` tables as lists of row dictionaries.
    """
    rep = folder / "report"
    faults = pd.read_csv(rep / "faults.csv")
    jc = pd.read_csv(rep / "j_change.csv")
    fa = pd.read_csv(rep / "false_alarms.csv")
    # one J row per (run, window); the k-th window of a run (by its start) is the
    # 30 s after its k-th fault's onset (the envelope spec's "fault", "fault2")
    jc = jc[jc["case"] != "fault_free"].copy()
    jc = jc.sort_values(["key", "start_s"])
    jc["fault_index"] = jc.groupby("key").cumcount()
    jc["draw"] = _draw_key(jc) + "|" + jc["fault_index"].astype(str)
    jc["ok_j"] = (jc["change_pct"] <= 25.0) | (jc["change_mm"] <= 1.0)
    none = jc[jc["strategy"] == "none"].set_index("draw")
    none = none[~none.index.duplicated()]
    jc["severe"] = jc["draw"].map(none["change_pct"] >= 25.0)
    cols = ["key", "fault_index", "severe", "ok_j", "change_pct", "change_mm",
            "above_delta_s"]
    allf = faults.merge(jc[cols], on=["key", "fault_index"], how="left")
    allf["shared"] = _shared_window(allf)
    f0 = allf[allf["fault_index"] == 0]
    out: dict = {"detection": [], "accommodation": [], "cannot_follow": [],
                 "total_failures": [], "false_alarms": []}
    for (kind, strat), g in allf.groupby(["kind", "strategy"]):
        sev = g[g["severe"].fillna(False).astype(bool)]
        det = g[g["detected"].astype(bool)]
        out["detection"].append({
            "kind": kind, "strategy": strat, "faults": len(g),
            "severe": len(sev), "severe_missed": int((~sev["detected"].astype(bool)).sum()),
            "severe_missed_shared": int((~sev["detected"].astype(bool)
                                         & sev["shared"].astype(bool)).sum()),
            "detected": len(det),
            "delay_median_s": float(det["delay_s"].median()) if len(det) else math.nan,
            "delay_p95_s": float(det["delay_s"].quantile(0.95)) if len(det) else math.nan,
            "isolation_right": float(det["isolation_correct"].astype(bool).mean())
            if len(det) else math.nan,
            "class_right": float(det["classification_correct"].astype(bool).mean())
            if len(det) else math.nan,
            "wrong_isolations": int(pd.to_numeric(g["wrong_isolations"], errors="coerce")
                                    .fillna(0).sum()) if "wrong_isolations" in g else 0,
        })
    single = f0[f0["n_faults"] == 1]
    loe = single[single["kind"].isin(LOE_KINDS)]
    can = loe[(loe["kind"] != "loss_of_effectiveness") | (loe["gamma"] >= follow_gamma)]
    cannot = loe[(loe["kind"] == "loss_of_effectiveness") & (loe["gamma"] < follow_gamma)]
    for strat, g in can.groupby("strategy"):
        out["accommodation"].append({
            "strategy": strat, "runs": len(g),
            "ok_fraction": float(g["ok_j"].mean()),
            "above_delta_le_1s": float((g["above_delta_s"] <= 1.0).mean()),
            "change_pct_median": float(g["change_pct"].median()),
            "change_pct_p95": float(g["change_pct"].quantile(0.95)),
        })
    for strat, g in cannot.groupby("strategy"):
        out["cannot_follow"].append({
            "strategy": strat, "runs": len(g),
            "spread_le_delta": float((g["above_delta_s"] <= 0.0).mean()),
            "above_delta_max_s": float(g["above_delta_s"].max()),
        })
    # total failures, single faults: every rope within delta of the faulty one, and the
    # healthy ones never dragged along. The spread after the onset bounds both (a
    # spread within delta puts every rope within delta of the faulty one)
    # (faults.csv carries the run's above_delta_after_onset_s already; the largest
    # spread after the onset is the stored run's)
    runs = read_runs(folder).select(["key", "max_deviation_after_onset_mm"]).to_pandas()
    tot = single[single["kind"].isin(TOTAL_KINDS)].merge(runs, on="key", how="left")
    for (kind, strat), g in tot.groupby(["kind", "strategy"]):
        spread = g["max_deviation_after_onset_mm"]
        out["total_failures"].append({
            "kind": kind, "strategy": strat, "runs": len(g),
            "spread_median_mm": float(spread.median()),
            "spread_max_mm": float(spread.max()),
            "above_delta_runs": int((g["above_delta_after_onset_s"] > 0.0).sum()),
            "above_delta_max_s": float(g["above_delta_after_onset_s"].max()),
        })
    for _, r in fa.iterrows():
        out["false_alarms"].append({
            "strategy": r["strategy"], "delta_mm": r["delta_mm"],
            "runs": int(r["fault_free_runs"]), "false_alarms": int(r["false_alarms"]),
            "max_spread_mm": float(r["max_spread_fault_free_mm"]),
        })
    return out


def _table(head: list[str], text: int, cells) -> list[str]:  # type: ignore[no-untyped-def]
    """A Markdown table: ``head``, its first ``text`` columns left-aligned and the
    others right-aligned, one row of ``cells`` (strings) per row."""
    rule = "|" + "---|" * text + "---:|" * (len(head) - text)
    return ["| " + " | ".join(head) + " |", rule] + ["| " + " | ".join(c) + " |"
                                                    for c in cells]


def _markdown(t: dict) -> str:
    tables = [
        _table(["kind", "strategy", "faults", "severe (J none >= +25 %)",
                "severe missed (another fault in its window)", "detected", "delay median",
                "delay p95", "isolation right", "class right", "healthy nodes isolated"], 2,
               ([r["kind"], r["strategy"], str(r["faults"]), str(r["severe"]),
                 f"{r['severe_missed']} ({r['severe_missed_shared']})", str(r["detected"]),
                 _s(r["delay_median_s"]), _s(r["delay_p95_s"]), _pct(r["isolation_right"]),
                 _pct(r["class_right"]), str(r["wrong_isolations"])]
                for r in t["detection"])),
        _table(["strategy", "LoE-class runs (can follow)", "J <= +25 % or <= +1 mm",
                "above delta <= 1 s", "J change median", "J change p95"], 1,
               ([r["strategy"], str(r["runs"]), _pct(r["ok_fraction"]),
                 _pct(r["above_delta_le_1s"]), f"{r['change_pct_median']:+.1f} %",
                 f"{r['change_pct_p95']:+.1f} %"] for r in t["accommodation"])),
        _table(["strategy", "cannot follow (gamma below the limit)",
                "spread <= delta throughout", "time above delta, max"], 1,
               ([r["strategy"], str(r["runs"]), _pct(r["spread_le_delta"]),
                 _s(r["above_delta_max_s"])] for r in t["cannot_follow"])),
        _table(["total failure", "strategy", "runs", "spread after onset, median", "largest",
                "runs above delta", "time above delta, max"], 2,
               ([r["kind"], r["strategy"], str(r["runs"]), f"{r['spread_median_mm']:.1f} mm",
                 f"{r['spread_max_mm']:.1f} mm", str(r["above_delta_runs"]),
                 _s(r["above_delta_max_s"])] for r in t["total_failures"])),
        _table(["strategy", "delta", "fault-free runs", "false alarms", "largest spread"], 1,
               ([r["strategy"], f"{r['delta_mm']:g} mm", str(r["runs"]),
                 str(r["false_alarms"]), f"{r['max_spread_mm']:.1f} mm"]
                for r in t["false_alarms"])),
    ]
    return "\n\n".join("\n".join(tb) for tb in tables)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path, help="the campaign folder, already reported")
    ap.add_argument("--follow-gamma", type=float, default=0.55,
                    help="smallest gamma at which the faulty drive follows the 60 mm/s "
                         "ramps within 12 V (default 0.55: gamma 0.5 needs about 13 V)")
    ap.add_argument("--json", action="store_true", help="one JSON object on stdout")
    a = ap.parse_args(argv)
    if not (a.folder / "report" / "faults.csv").is_file():
        print(f"envelope_targets: {a.folder}/report/faults.csv not found: run "
              f"`ftcnet campaign report {a.folder}` first", file=sys.stderr)
        return 2
    t = targets(a.folder, a.follow_gamma)
    print(json.dumps(t, indent=1) if a.json else _markdown(t))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
