"""The statistics of a campaign: diagnosis metrics in the DXC'10 style, J change, threshold.

:func:`build_report` reads a campaign folder (:func:`ftcnet.campaign.store.read_runs`)
into a :class:`CampaignReport`: per fault kind (its class in brackets) and strategy the
detection, false-negative, isolation and classification rates and the times to
detect, isolate and settle the class; the false positives; the classification
confusion matrix; the change of J of eq. (29) against the fault-free twin, in % and mm,
per window starting at or after the first onset (above :data:`SEVERE_PCT` counted); the
time with the spread above delta after the onset; the threshold study (the ROC and the
detection delay per delta). :data:`FIGURES` draws it (ROC, delay against delta, delay
histograms, confusion matrix, J box plots) on matplotlib figures with the Agg canvas,
:func:`markdown` writes the Markdown report, and :func:`write_report` writes the tables
as CSV, the figures as PNG and the report into one folder, atomically. Every statistic
in detail: docs/design.md §14.5.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from ftcnet.atomic import atomic_folder
from ftcnet.campaign.store import CampaignStore, read_runs
from ftcnet.errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = ["CampaignReport", "build_report", "write_report"]

#: The J change above which a fault counts as severe (issue 14's "+25 %" target).
SEVERE_PCT = 25.0


def _q(s: pd.Series, q: float) -> float | None:
    s = pd.to_numeric(s, errors="coerce").dropna()
    s = s[np.isfinite(s)]
    return None if s.empty else float(np.quantile(s.to_numpy(), q))


def _max(s: pd.Series) -> float | None:
    s = pd.to_numeric(s, errors="coerce").dropna()
    return None if s.empty else float(s.max())


def _rate(num: float, den: float) -> float | None:
    return None if den == 0 else float(num) / float(den)


class CampaignReport:
    """The tables of a campaign's report (pandas DataFrames) and its summary.

    Parameters
    ----------
    name : str
        The campaign's name.
    runs, faults, windows : pd.DataFrame
        The tables the others are derived from (the attributes of the same names).

    Attributes
    ----------
    runs, faults, windows : pandas.DataFrame
        One row per run; per fault of a run (with its run's columns); per scenario
        window of a run.
    diagnosis : pandas.DataFrame
        Per fault kind and strategy: rates and delays.
    false_alarms : pandas.DataFrame
        Per strategy and delta: fault-free runs, the rate with any detection, false
        alarms per hour.
    confusion : pandas.DataFrame
        Fault kind (rows) against the settled class (columns), counts.
    j_change : pandas.DataFrame
        Per faulty run and window: J, the twin's J, the change in % and mm.
    j_summary : pandas.DataFrame
        Per fault kind and strategy: the distribution of the J change.
    threshold : pandas.DataFrame
        Per strategy and delta: detection rate, false-alarm rate, delays.
    errors : pandas.DataFrame
        Runs that raised, per error class.
    """

    def __init__(self, name: str, runs: pd.DataFrame, faults: pd.DataFrame,
                 windows: pd.DataFrame) -> None:
        self.name = name
        self.runs = runs
        self.faults = faults
        self.windows = windows
        self.diagnosis = _diagnosis(faults)
        self.false_alarms = _false_alarms(runs)
        self.confusion = _confusion(faults)
        self.j_change = _j_change(runs, windows)
        self.j_summary = _j_summary(self.j_change)
        self.threshold = _threshold(runs, faults)
        self.errors = _errors(runs)

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary: counts and every table as records."""
        ok = self.runs[self.runs["ok"]] if len(self.runs) else self.runs
        return {
            "campaign": self.name,
            "runs": len(self.runs),
            "failed": int((~self.runs["ok"]).sum()) if len(self.runs) else 0,
            "fault_free_runs": int((ok["n_faults"] == 0).sum()) if len(ok) else 0,
            "faults": len(self.faults),
            "simulated_h": float(ok["simulated_s"].sum() / 3600.0) if len(ok) else 0.0,
            "diagnosis": _records(self.diagnosis),
            "false_alarms": _records(self.false_alarms),
            "confusion": _records(self.confusion.reset_index()),
            "j_change": _records(self.j_summary),
            "threshold": _records(self.threshold),
            "errors": _records(self.errors),
        }


def _records(df: pd.DataFrame) -> list[dict[str, Any]]:
    out = []
    for rec in df.to_dict(orient="records"):
        out.append({str(k): _jsonable(v) for k, v in rec.items()})
    return out


def _jsonable(v: Any) -> Any:
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, np.bool_):
        return bool(v)
    if v is pd.NA or v is pd.NaT:
        return None
    return v


# ---------------------------------------------------------------------------------------
# Tables

_RUN_COLS = ["key", "baseline_key", "case", "seed", "strategy", "repeat", "delta_mm",
             "reference_kind", "n_faults", "fault_kinds", "ok", "above_delta_after_onset_s",
             "above_delta_frac"]


def _frames(
    folder: str | os.PathLike[str], keys: list[str] | None = None
) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    table = read_runs(folder, keys)
    runs = table.drop_columns(["windows", "faults", "tracking_iae_mm_s"]).to_pandas()
    # the paper's strategy read literally (one retuning per excursion) apart from the
    # receding one (paper_fault_oneoff against paper_fault_paper)
    oneoff = (runs["strategy"] == "paper") & (runs["repeat"] == "resync")
    runs.loc[oneoff, "strategy"] = "paper (one-off)"
    faults_rows: list[dict[str, Any]] = []
    windows_rows: list[dict[str, Any]] = []
    base = runs[_RUN_COLS].to_dict(orient="records")
    for b, fl, wl in zip(base, table.column("faults").to_pylist(),
                         table.column("windows").to_pylist(), strict=True):
        for f in fl or []:
            faults_rows.append({**b, **{f"fault_{k}" if k in ("index",) else k: v
                                        for k, v in f.items()}})
        for w in wl or []:
            windows_rows.append({"key": b["key"], "window": w["name"], "start_s": w["start_s"],
                                 "end_s": w["end_s"], "J_mm": w["J_mm"],
                                 "max_deviation_mm": w["max_deviation_mm"],
                                 "above_delta_s": w["above_delta_s"]})
    faults = pd.DataFrame(faults_rows)
    if faults.empty:
        faults = pd.DataFrame(columns=[*_RUN_COLS, "kind", "fault_class", "detected"])
    windows = pd.DataFrame(windows_rows)
    if windows.empty:
        windows = pd.DataFrame(columns=["key", "window", "start_s", "end_s", "J_mm"])
    return runs, faults, windows


def _kind_label(kind: str, fclass: Any) -> str:
    return f"{kind} ({fclass})" if isinstance(fclass, str) else str(kind)


def _diagnosis(faults: pd.DataFrame) -> pd.DataFrame:
    rows: list[dict[str, Any]] = []
    if faults.empty:
        return pd.DataFrame(rows)
    f = faults[faults["ok"]]
    for (kind, strategy), g in f.groupby(["kind", "strategy"], sort=True):
        det = g[g["detected"].astype(bool)]
        iso = det[det["isolation_correct"].notna()]
        rows.append({
            "fault_kind": _kind_label(str(kind), g["fault_class"].iloc[0]),
            "strategy": strategy,
            "faults": len(g),
            "detection_rate": _rate(len(det), len(g)),
            "false_negative_rate": _rate(len(g) - len(det), len(g)),
            "isolation_accuracy": _rate(int((iso["isolation_correct"] == True).sum()),  # noqa: E712
                                        len(det)),
            "classification_accuracy": _rate(
                int((det["classification_correct"] == True).sum()), len(det)  # noqa: E712
            ),
            # healthy nodes the coordinator isolated in these faults' episodes (None in
            # rows stored before the count was: taken as 0; the schema always has it)
            "wrong_isolations": int(pd.to_numeric(g["wrong_isolations"],
                                                  errors="coerce").fillna(0).sum()),
            "detect_median_s": _q(det["delay_s"], 0.5),
            "detect_p95_s": _q(det["delay_s"], 0.95),
            "detect_max_s": _max(det["delay_s"]),
            "isolate_median_s": _q(det["isolation_delay_s"], 0.5),
            "isolate_p95_s": _q(det["isolation_delay_s"], 0.95),
            "isolate_max_s": _max(det["isolation_delay_s"]),
            "classify_median_s": _q(det["classified_s"] - det["onset_s"], 0.5),
            "classify_p95_s": _q(det["classified_s"] - det["onset_s"], 0.95),
            "above_delta_after_onset_median_s": _q(g["above_delta_after_onset_s"], 0.5),
            "above_delta_after_onset_max_s": _max(g["above_delta_after_onset_s"]),
            "above_delta_frac_median": _q(g["above_delta_frac"], 0.5),
        })
    return pd.DataFrame(rows)


def _false_alarms(runs: pd.DataFrame) -> pd.DataFrame:
    rows: list[dict[str, Any]] = []
    ok = runs[runs["ok"]] if len(runs) else runs
    if ok.empty:
        return pd.DataFrame(rows)
    for (strategy, _delta), g in ok.groupby(["strategy", "delta_mm"], sort=True):
        ff = g[g["n_faults"] == 0]
        hours = float(g["exposure_s"].sum()) / 3600.0
        rows.append({
            "strategy": strategy,
            "delta_mm": float(g["delta_mm"].iloc[0]),
            "fault_free_runs": len(ff),
            "false_positive_rate": _rate(int((ff["false_detections"] > 0).sum()), len(ff)),
            "false_alarms": int(g["false_detections"].sum()),
            "fault_free_hours": hours,
            "false_alarms_per_hour": (
                None if hours == 0 else float(g["false_detections"].sum()) / hours
            ),
            "max_spread_fault_free_mm": _max(ff["max_deviation_mm"]),
        })
    return pd.DataFrame(rows)


def _confusion(faults: pd.DataFrame) -> pd.DataFrame:
    if faults.empty:
        return pd.DataFrame()
    f = faults[faults["ok"]].copy()
    f["true"] = [_kind_label(k, c) for k, c in zip(f["kind"], f["fault_class"], strict=True)]
    f["settled"] = f["classified_as"].where(f["classified_as"].notna(), "none")
    f.loc[~f["detected"].astype(bool), "settled"] = "not detected"
    return pd.crosstab(f["true"], f["settled"])


def _j_change(runs: pd.DataFrame, windows: pd.DataFrame) -> pd.DataFrame:
    cols = ["key", "case", "strategy", "delta_mm", "seed", "fault_kinds", "window", "start_s",
            "J_mm", "J_fault_free_mm", "change_mm", "change_pct", "above_delta_s"]
    if runs.empty or windows.empty:
        return pd.DataFrame(columns=cols)
    ok = runs[runs["ok"]]
    faulty = ok[(ok["n_faults"] > 0) & ok["baseline_key"].notna()]
    if faulty.empty:
        return pd.DataFrame(columns=cols)
    w = windows.set_index(["key", "window"])
    rows: list[dict[str, Any]] = []
    for r in faulty.to_dict(orient="records"):
        try:
            mine = w.loc[r["key"]]
            twin = w.loc[r["baseline_key"]]
        except KeyError:  # the twin is not stored (baselines = false, or not run yet)
            continue
        for name, wr in mine.iterrows():
            if name not in twin.index or float(wr["start_s"]) < float(r["first_onset_s"]) - 1e-9:
                continue
            j0 = float(twin.loc[name, "J_mm"])
            j = float(wr["J_mm"])
            rows.append({
                **{k: r[k] for k in ("key", "case", "strategy", "delta_mm", "seed",
                                     "fault_kinds")},
                "window": name,
                "start_s": float(wr["start_s"]), "J_mm": j, "J_fault_free_mm": j0,
                "change_mm": j - j0,
                "change_pct": 100.0 * (j - j0) / j0 if j0 > 0 else math.nan,
                "above_delta_s": float(wr["above_delta_s"]),
            })
    return pd.DataFrame(rows, columns=cols)


def _j_summary(jc: pd.DataFrame) -> pd.DataFrame:
    rows: list[dict[str, Any]] = []
    if jc.empty:
        return pd.DataFrame(rows)
    for (kinds, strategy), g in jc.groupby(["fault_kinds", "strategy"], sort=True):
        rows.append({
            "fault_kinds": kinds, "strategy": strategy, "windows": len(g),
            "change_pct_median": _q(g["change_pct"], 0.5),
            "change_pct_p95": _q(g["change_pct"], 0.95),
            "change_pct_max": _max(g["change_pct"]),
            "change_mm_median": _q(g["change_mm"], 0.5),
            "change_mm_p95": _q(g["change_mm"], 0.95),
            "severe_fraction": _rate(int((g["change_pct"] > SEVERE_PCT).sum()), len(g)),
            "above_delta_median_s": _q(g["above_delta_s"], 0.5),
            "above_delta_max_s": _max(g["above_delta_s"]),
        })
    return pd.DataFrame(rows)


def _threshold(runs: pd.DataFrame, faults: pd.DataFrame) -> pd.DataFrame:
    rows: list[dict[str, Any]] = []
    if runs.empty:
        return pd.DataFrame(rows)
    ok = runs[runs["ok"]]
    f = faults[faults["ok"]] if not faults.empty else faults
    for (strategy, delta), g in ok.groupby(["strategy", "delta_mm"], sort=True):
        ff = g[g["n_faults"] == 0]
        fg = f[(f["strategy"] == strategy) & (f["delta_mm"] == delta)] if not f.empty else f
        det = fg[fg["detected"].astype(bool)] if not fg.empty else fg
        rows.append({
            "strategy": strategy, "delta_mm": float(g["delta_mm"].iloc[0]),
            "faults": len(fg), "fault_free_runs": len(ff),
            "detection_rate": _rate(len(det), len(fg)),
            "false_alarm_rate": _rate(int((ff["false_detections"] > 0).sum()), len(ff)),
            "detect_median_s": _q(det["delay_s"], 0.5) if len(det) else None,
            "detect_p95_s": _q(det["delay_s"], 0.95) if len(det) else None,
            "coordinator_first_fraction": _rate(
                int((det["detected_by"] == "coordinator").sum()), len(det)
            ) if len(det) else None,
        })
    return pd.DataFrame(rows)


def _errors(runs: pd.DataFrame) -> pd.DataFrame:
    if runs.empty:
        return pd.DataFrame(columns=["error_class", "runs", "example"])
    bad = runs[~runs["ok"]]
    rows = [
        {"error_class": c, "runs": len(g), "example": str(g["error_message"].iloc[0])}
        for c, g in bad.groupby("error_class", sort=True)
    ]
    return pd.DataFrame(rows, columns=["error_class", "runs", "example"])


def build_report(folder: str | os.PathLike[str]) -> CampaignReport:
    """Read a campaign folder and compute its tables.

    Parameters
    ----------
    folder : str | os.PathLike[str]
        The campaign folder.

    Returns
    -------
    CampaignReport
        Its tables.

    Raises
    ------
    InputError
        The folder is not a campaign folder.
    """
    manifest = CampaignStore(folder).manifest()
    name = str(manifest.get("name", Path(folder).name))
    keys = manifest.get("keys")  # the plan's runs only (a folder of before 0.1 has none)
    runs, faults, windows = _frames(folder, None if keys is None else list(keys))
    return CampaignReport(name, runs, faults, windows)


# ---------------------------------------------------------------------------------------
# Figures


def _figure(w: float = 6.4, h: float = 4.4) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def roc_figure(rep: CampaignReport) -> Figure:
    """Detection rate against false-alarm rate, one point per delta, per strategy.

    Parameters
    ----------
    rep : CampaignReport
        The report (:func:`build_report`).

    Returns
    -------
    matplotlib.figure.Figure
        The ROC.
    """
    fig = _figure()
    ax = fig.add_subplot()
    th = rep.threshold
    for strategy, g in (th.groupby("strategy") if not th.empty else []):
        g = g.dropna(subset=["detection_rate", "false_alarm_rate"]).sort_values("delta_mm")
        if g.empty:
            continue
        ax.plot(g["false_alarm_rate"], g["detection_rate"], "o-", label=str(strategy))
        for x, y, d in zip(g["false_alarm_rate"], g["detection_rate"], g["delta_mm"], strict=True):
            ax.annotate(f"{d:g} mm", (x, y), textcoords="offset points", xytext=(4, -10),
                        fontsize=8)
    ax.set_xlim(-0.05, 1.05)
    ax.set_ylim(-0.05, 1.05)
    ax.plot([0, 1], [0, 1], ":", color="0.6", lw=0.8)
    ax.set_xlabel("false-alarm rate (fault-free runs with a detection)")
    ax.set_ylabel("detection rate (faults detected)")
    ax.set_title(f"{rep.name}: ROC over the threshold delta")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(title="strategy")
    return fig


def delay_vs_delta_figure(rep: CampaignReport) -> Figure:
    """Median and p95 detection delay against delta, per strategy.

    Parameters
    ----------
    rep : CampaignReport
        The report (:func:`build_report`).

    Returns
    -------
    matplotlib.figure.Figure
        The delays against delta.
    """
    fig = _figure()
    ax = fig.add_subplot()
    th = rep.threshold
    for strategy, g in (th.groupby("strategy") if not th.empty else []):
        g = g.dropna(subset=["detect_median_s"]).sort_values("delta_mm")
        if g.empty:
            continue
        line, = ax.plot(g["delta_mm"], g["detect_median_s"], "o-", label=f"{strategy} median")
        ax.plot(g["delta_mm"], g["detect_p95_s"], "s--", color=line.get_color(),
                label=f"{strategy} p95")
    ax.set_xlabel("threshold delta (mm)")
    ax.set_ylabel("time to detect after onset (s)")
    ax.set_title(f"{rep.name}: detection delay against delta")
    if ax.get_legend_handles_labels()[0]:
        ax.legend()
    return fig


def delay_histogram_figure(rep: CampaignReport) -> Figure:
    """Histograms of the time to detect, per fault kind.

    Parameters
    ----------
    rep : CampaignReport
        The report (:func:`build_report`).

    Returns
    -------
    matplotlib.figure.Figure
        The histograms.
    """
    fig = _figure()
    ax = fig.add_subplot()
    f = rep.faults
    if not f.empty:
        det = f[f["ok"] & f["detected"].astype(bool)]
        for kind, g in det.groupby("kind"):
            d = pd.to_numeric(g["delay_s"], errors="coerce").dropna()
            if not d.empty:
                ax.hist(d, bins=20, histtype="step", lw=1.5, label=str(kind))
    ax.set_xlabel("time to detect after onset (s)")
    ax.set_ylabel("faults")
    ax.set_title(f"{rep.name}: detection delays")
    if ax.get_legend_handles_labels()[0]:
        ax.legend()
    return fig


def confusion_figure(rep: CampaignReport) -> Figure:
    """The classification confusion matrix as an image with counts.

    Parameters
    ----------
    rep : CampaignReport
        The report (:func:`build_report`).

    Returns
    -------
    matplotlib.figure.Figure
        The confusion matrix.
    """
    cm = rep.confusion
    fig = _figure(7.0, 0.6 * max(len(cm), 1) + 2.0)
    ax = fig.add_subplot()
    if not cm.empty:
        ax.imshow(cm.to_numpy(), cmap="Blues", aspect="auto")
        ax.set_xticks(range(cm.shape[1]), [str(c) for c in cm.columns], rotation=30,
                      ha="right", fontsize=8)
        ax.set_yticks(range(cm.shape[0]), [str(i) for i in cm.index], fontsize=8)
        top = float(cm.to_numpy().max()) or 1.0
        for i in range(cm.shape[0]):
            for j in range(cm.shape[1]):
                v = int(cm.to_numpy()[i, j])
                ax.text(j, i, str(v), ha="center", va="center",
                        color="white" if v > top / 2 else "black", fontsize=9)
    ax.set_xlabel("class settled on")
    ax.set_ylabel("fault injected")
    ax.set_title(f"{rep.name}: classification")
    return fig


def j_box_figure(rep: CampaignReport) -> Figure:
    """Box plots of the J change (%) against the fault-free twin, per case of the
    campaign (in the plan's order) and strategy: one box per strategy side by side in
    its case's slot, a colour per strategy.

    Parameters
    ----------
    rep : CampaignReport
        The report (:func:`build_report`).

    Returns
    -------
    matplotlib.figure.Figure
        The box plots.
    """
    fig = _figure(9.0, 4.8)
    ax = fig.add_subplot()
    jc = rep.j_change
    if not jc.empty:
        jc = jc.assign(group=jc["case"].astype(str))
        # the plan's order of the cases (the store holds rows in the order the workers
        # finished them): each case at the smallest plan index of its runs
        runs = rep.runs
        if {"case", "index"} <= set(runs.columns):
            first = runs.groupby(runs["case"].astype(str))["index"].min()
            groups = sorted(jc["group"].unique(), key=lambda g: (first.get(g, math.inf), g))
        else:
            groups = sorted(jc["group"].unique())
        strategies = sorted(jc["strategy"].astype(str).unique())
        width = 0.8 / len(strategies)
        colours = [f"C{k}" for k in range(len(strategies))]
        for k, (strategy, colour) in enumerate(zip(strategies, colours, strict=True)):
            data, pos = [], []
            for gi, g in enumerate(groups):
                v = pd.to_numeric(jc.loc[(jc["group"] == g) & (jc["strategy"] == strategy),
                                         "change_pct"], errors="coerce").dropna()
                if len(v):
                    data.append(v.to_numpy())
                    pos.append(gi - 0.4 + width * (k + 0.5))
            if data:
                ax.boxplot(data, positions=pos, widths=0.85 * width, patch_artist=True,
                           manage_ticks=False, showfliers=True,
                           boxprops={"facecolor": colour, "alpha": 0.6},
                           medianprops={"color": "black", "gid": "median"},
                           flierprops={"marker": ".", "markersize": 3,
                                       "markeredgecolor": colour})
            ax.plot([], [], "s", color=colour, alpha=0.6, label=strategy)
        ax.set_xticks(range(len(groups)), [g.replace("_", " ") for g in groups])
        ax.set_xlim(-0.5, len(groups) - 0.5)
        ax.axhline(SEVERE_PCT, ls=":", color="0.5", lw=0.8)
        ax.axhline(0.0, color="0.7", lw=0.6)
        # total failures raise J by 10^4 %, resistance faults by tens: linear to +-25 %
        ax.set_yscale("symlog", linthresh=SEVERE_PCT)
        ax.tick_params(axis="x", labelsize=8, rotation=20)
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo, max(hi, SEVERE_PCT) * 10.0)  # room for the legend
        ax.legend(title="strategy", fontsize=8, ncols=len(strategies), loc="upper left")
    ax.set_ylabel("J change against the fault-free twin (%)")
    ax.set_title(f"{rep.name}: J of (29) after the onset (dotted: +{SEVERE_PCT:g} %)")
    return fig


FIGURES: dict[str, Callable[[CampaignReport], Figure]] = {
    "roc.png": roc_figure,
    "delay_vs_delta.png": delay_vs_delta_figure,
    "delay_hist.png": delay_histogram_figure,
    "confusion.png": confusion_figure,
    "j_change_box.png": j_box_figure,
}


# ---------------------------------------------------------------------------------------
# Markdown and files


def _fmt(v: Any) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return f"{float(v):.3g}"
    return str(v)


def markdown_table(df: pd.DataFrame) -> str:
    """A DataFrame as a Markdown table (numbers to 3 significant digits).

    Parameters
    ----------
    df : pd.DataFrame
        The table.

    Returns
    -------
    str
        Its Markdown text.
    """
    if df.empty:
        return "(none)\n"
    cols = [str(c) for c in df.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for rec in df.itertuples(index=False):
        lines.append("| " + " | ".join(_fmt(v) for v in rec) + " |")
    return "\n".join(lines) + "\n"


def markdown(rep: CampaignReport) -> str:
    """The Markdown report: counts, every table, the figures.

    Parameters
    ----------
    rep : CampaignReport
        The report (:func:`build_report`).

    Returns
    -------
    str
        The text of ``report.md``.
    """
    s = rep.summary()
    parts = [
        f"# Campaign {rep.name}\n",
        f"{s['runs']} runs ({s['failed']} failed, {s['fault_free_runs']} fault-free), "
        f"{s['faults']} faults, {s['simulated_h']:.2f} h simulated.\n",
        "## Diagnosis per fault kind and strategy\n",
        "Rates over the faults of the kind; isolation and classification over the "
        "detected ones; times in s after the onset. Every threshold delta of the "
        "campaign pooled (per delta: the threshold study below).\n",
        markdown_table(rep.diagnosis),
        "## False alarms\n",
        "False-positive rate: fault-free runs with any detection. Per hour: every "
        "detection before the first onset, over the fault-free time (fault-free runs and "
        "the time before the onset of faulty ones).\n",
        markdown_table(rep.false_alarms),
        "## Classification (fault injected against class settled on)\n",
        markdown_table(rep.confusion.reset_index()),
        "## J of (29) against the fault-free twin\n",
        "Per window starting at or after the first onset; the twin is the same run "
        f"without its faults. Severe: change > +{SEVERE_PCT:g} %.\n",
        markdown_table(rep.j_summary),
        "## Threshold study\n",
        markdown_table(rep.threshold),
        "## Runs that raised\n",
        markdown_table(rep.errors),
        "## Figures\n",
        *[f"![{n}]({n})\n" for n in FIGURES],
    ]
    return "\n".join(parts)


def write_report(rep: CampaignReport, out: str | os.PathLike[str]) -> list[str]:
    """Write the report folder (Markdown, CSV, PNG) atomically; return its file names.

    An earlier report folder at ``out`` (one holding ``report.md``) is replaced whole;
    any other non-empty folder is refused.

    Parameters
    ----------
    rep : CampaignReport
        The report (:func:`build_report`).
    out : str | os.PathLike[str]
        The report folder.

    Returns
    -------
    list[str]
        The names of the files written.
    """
    target = Path(out)
    target.parent.mkdir(parents=True, exist_ok=True)
    files: list[str] = []
    try:
        with atomic_folder(target, replace=lambda p: (p / "report.md").is_file()) as tmp:
            tables = {
                "runs.csv": rep.runs.drop(columns=["scenario"], errors="ignore"),
                "faults.csv": rep.faults, "diagnosis.csv": rep.diagnosis,
                "false_alarms.csv": rep.false_alarms,
                "confusion.csv": rep.confusion.reset_index(),
                "j_change.csv": rep.j_change, "j_summary.csv": rep.j_summary,
                "threshold.csv": rep.threshold, "errors.csv": rep.errors,
            }
            for name, df in tables.items():
                df.to_csv(tmp / name, index=False)
                files.append(name)
            for name, make in FIGURES.items():
                make(rep).savefig(tmp / name, format="png", dpi=110)
                files.append(name)
            (tmp / "report.md").write_text(markdown(rep), encoding="utf-8")
            (tmp / "summary.json").write_text(
                json.dumps(rep.summary(), indent=1, allow_nan=False) + "\n", encoding="utf-8"
            )
            files += ["report.md", "summary.json"]
    except FileExistsError as exc:
        raise InputError(f"--out {target}: {exc.strerror}") from None
    return sorted(files)
