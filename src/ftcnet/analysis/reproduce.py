"""The paper's experiment: Table 2 and Figs. 9-11 from the shipped scenarios.

:func:`reproduce` runs the shipped paper scenarios in the engine

===========================  ==========================================================
``paper_normal``             normal condition (Fig. 9; Table 2 "Normal case", 15-45 s)
``paper_fault_none``         fault type 1 at 30 s, type 2 at 90 s on actuator 1, no
                             reconfiguration (Fig. 10; windows 35-65 s and 100-130 s)
``paper_fault_paper``        the same with the paper's reconfiguration (Fig. 11): Fig. 7
                             repeated every 0.25 s while the diagnosis stands
``paper_fault_oneoff``       the paper's reconfiguration read literally: one retuning
                             per excursion of the spread above delta
``paper_fault_local``        the same with the nodes' local retuning (beyond the paper)
``paper_fault_combined``     local retuning first, the paper's iteration after it
===========================  ==========================================================

and writes, atomically, ``table2.csv`` and ``table2.md`` (our J of eq. 29 beside the
paper's, and the change against our normal J as Table 2 gives it against the paper's)
and the figures ``fig9_normal.png``, ``fig10_without_reconfiguration.png``,
``fig11_with_reconfiguration.png``, ``fig11_oneoff.png``, ``fig11_local.png`` and
``fig11_combined.png``.
"""

from __future__ import annotations

import csv
import io
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ftcnet.analysis.metrics import change_pct
from ftcnet.errors import ScenarioError
from ftcnet.workers import worker_pool

if TYPE_CHECKING:  # pragma: no cover
    from ftcnet.sim.result import Result

__all__ = ["PAPER_TABLE2", "ReproduceReport", "Row", "reproduce"]

#: Table 2 of the paper: case -> (J, change in percent against the normal case).
PAPER_TABLE2: dict[str, tuple[float, float | None]] = {
    "normal": (10.2718, None),
    "fault1_none": (29.709, 189.2),
    "fault2_none": (21.347, 107.8),
    "fault1_paper": (10.107, -1.6),
    "fault2_paper": (12.639, 23.0),
}

#: (case, scenario, window) in the order of the table.
CASES: tuple[tuple[str, str, str], ...] = (
    ("normal", "paper_normal", "normal"),
    ("fault1_none", "paper_fault_none", "fault1"),
    ("fault2_none", "paper_fault_none", "fault2"),
    ("fault1_paper", "paper_fault_paper", "fault1"),
    ("fault2_paper", "paper_fault_paper", "fault2"),
    ("fault1_local", "paper_fault_local", "fault1"),
    ("fault2_local", "paper_fault_local", "fault2"),
    ("fault1_combined", "paper_fault_combined", "fault1"),
    ("fault2_combined", "paper_fault_combined", "fault2"),
    ("fault1_paper_oneoff", "paper_fault_oneoff", "fault1"),
    ("fault2_paper_oneoff", "paper_fault_oneoff", "fault2"),
)

#: figure file -> (scenario, title)
FIGURES: dict[str, tuple[str, str]] = {
    "fig9_normal.png": ("paper_normal", "Fig. 9: system responses in normal condition"),
    "fig10_without_reconfiguration.png": (
        "paper_fault_none", "Fig. 10: responses without reconfiguration (faults at 30 s, 90 s)",
    ),
    "fig11_with_reconfiguration.png": (
        "paper_fault_paper",
        "Fig. 11: responses with the paper's reconfiguration (Fig. 7 every 0.25 s)",
    ),
    "fig11_oneoff.png": (
        "paper_fault_oneoff", "Fig. 11, one retuning per excursion above delta",
    ),
    "fig11_local.png": ("paper_fault_local", "Beyond Fig. 11: local retuning of the faulty node"),
    "fig11_combined.png": (
        "paper_fault_combined", "Beyond Fig. 11: local retuning, then the paper's iteration",
    ),
}


@dataclass(frozen=True)
class Row:
    """One row of Table 2."""

    case: str
    scenario: str
    start_s: float
    end_s: float
    J_mm: float
    max_deviation_mm: float
    change_pct: float | None
    normal_same_window_J_mm: float
    paper_J: float | None
    paper_change_pct: float | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the ``rows`` items of ``ftcnet reproduce --json``)."""
        return {
            "case": self.case,
            "scenario": self.scenario,
            "start_s": self.start_s,
            "end_s": self.end_s,
            "J_mm": self.J_mm,
            "max_deviation_mm": self.max_deviation_mm,
            "change_pct": self.change_pct,
            "normal_same_window_J_mm": self.normal_same_window_J_mm,
            "paper_J": self.paper_J,
            "paper_change_pct": self.paper_change_pct,
        }


@dataclass
class ReproduceReport:
    """What :func:`reproduce` measured and wrote."""

    rows: list[Row]
    runs: dict[str, dict[str, Any]] = field(default_factory=dict)
    files: list[str] = field(default_factory=list)
    wall_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``ftcnet reproduce --json``."""
        return {
            "rows": [r.to_dict() for r in self.rows],
            "runs": self.runs,
            "files": self.files,
            "wall_s": self.wall_s,
        }

    def markdown(self) -> str:
        """Table 2 as a Markdown table."""
        head = (
            "| case | window [s] | J [mm] (ours) | change [%] | J [mm] (paper) | "
            "change [%] (paper) | max deviation [mm] |\n"
            "|---|---|---:|---:|---:|---:|---:|\n"
        )
        lines = []
        for r in self.rows:
            lines.append(
                f"| {r.case} | {r.start_s:g}-{r.end_s:g} | {r.J_mm:.3f} | "
                f"{_fmt_pct(r.change_pct)} | {_fmt(r.paper_J, '.4f')} | "
                f"{_fmt_pct(r.paper_change_pct)} | {r.max_deviation_mm:.1f} |"
            )
        return head + "\n".join(lines)

    def csv(self) -> str:
        """Table 2 as CSV (one header line)."""
        buf = io.StringIO()
        cols = list(self.rows[0].to_dict()) if self.rows else []
        w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
        w.writeheader()
        for r in self.rows:
            w.writerow({k: ("" if v is None else v) for k, v in r.to_dict().items()})
        return buf.getvalue()


def _fmt(v: float | None, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def _fmt_pct(v: float | None) -> str:
    return "-" if v is None else f"{v:+.1f}"


def _run_one(job: tuple[str, tuple[str, ...]]) -> Result:
    from ftcnet.analysis.scoring import scored
    from ftcnet.sim.engine import run
    from ftcnet.sim.scenario import load_scenario

    name, overrides = job
    scenario = load_scenario(name, overrides)
    return scored(run(scenario), scenario)


def _check_windows(names: Sequence[str], overrides: Sequence[str]) -> None:
    """Validate every scenario and its scoring windows before anything runs."""
    from ftcnet.sim.scenario import load_scenario

    needed: dict[str, set[str]] = {n: set() for n in names}
    needed["paper_normal"] = {"normal"}
    for _, scen, wname in CASES:
        if scen in needed:
            needed[scen].add(wname)
            # the normal run is also scored on every case's window
            needed["paper_normal"].add(wname)
    for scen, wanted in needed.items():
        have = {w.name for w in load_scenario(scen, overrides).windows}
        missing = sorted(wanted - have)
        if missing:
            raise ScenarioError(
                f"{scen}: windows: the reproduction needs the window(s) "
                f"{', '.join(repr(m) for m in missing)}, got {sorted(have) or 'none'}"
            )


def _window(res: Result, name: str) -> dict[str, Any]:
    for w in res.metrics["windows"]:
        if w["name"] == name:
            return dict(w)
    raise ScenarioError(f"{res.scenario_name}: windows: has no window {name!r}")


def reproduce(
    out_dir: str | os.PathLike[str] | None,
    *,
    figures: bool = True,
    workers: int | None = None,
    scenarios: Sequence[str] | None = None,
    overrides: Sequence[str] = (),
) -> ReproduceReport:
    """Run the paper's set, write Table 2 and Figs. 9-11, return the report.

    Parameters
    ----------
    out_dir:
        Folder for the files (created); None writes nothing.
    figures:
        Write the PNG figures.
    workers:
        Processes to run the scenarios in (default: up to 2, the runs are
        independent and deterministic, so the result does not depend on it).
    scenarios:
        Restrict to these scenario names (the rows whose scenario is missing are
        left out); default all.
    overrides:
        ``key.path=value`` overrides applied to every scenario (``--set``).
    """
    start = time.perf_counter()
    names = sorted({s for _, s, _ in CASES})
    if scenarios is not None:
        names = [n for n in names if n in set(scenarios)]
    if "paper_normal" not in names:
        names.insert(0, "paper_normal")
    n_workers = min(2, os.cpu_count() or 1) if workers is None else max(1, int(workers))
    _check_windows(names, overrides)
    jobs = [(n, tuple(overrides)) for n in names]
    if n_workers > 1 and len(names) > 1:
        # fault runs (more coordinator and node work) first, the normal run last, so the
        # two processes finish close together
        order = sorted(jobs, key=lambda j: (j[0] == "paper_normal", j[0]))
        with worker_pool(n_workers) as pool:  # workers die with this process
            futures = {j[0]: pool.submit(_run_one, j) for j in order}
            results = {n: futures[n].result() for n in names}
    else:
        results = {n: _run_one(j) for n, j in zip(names, jobs, strict=True)}

    normal = results["paper_normal"]
    j_normal = _window(normal, "normal")["J_mm"]
    rows: list[Row] = []
    for case, scen, wname in CASES:
        if scen not in results:
            continue
        w = _window(results[scen], wname)
        paper = PAPER_TABLE2.get(case)
        rows.append(
            Row(
                case=case,
                scenario=scen,
                start_s=float(w["start_s"]),
                end_s=float(w["end_s"]),
                J_mm=float(w["J_mm"]),
                max_deviation_mm=float(w["max_deviation_mm"]),
                change_pct=None if case == "normal" else change_pct(w["J_mm"], j_normal),
                normal_same_window_J_mm=float(_window(normal, wname)["J_mm"]),
                paper_J=None if paper is None else paper[0],
                paper_change_pct=None if paper is None else paper[1],
            )
        )
    runs = {n: r.summary() for n, r in results.items()}
    for n in runs:
        # JSON has no infinity: a fault never re-synchronised has resync_s None
        runs[n]["metrics"]["faults"] = [
            {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
             for k, v in f.items()}
            for f in results[n].metrics.get("faults", [])
        ]
    report = ReproduceReport(rows=rows, runs=runs)

    if out_dir is not None:
        from ftcnet.analysis.figures import response_figure, save_png
        from ftcnet.atomic import atomic_write

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        with atomic_write(out / "table2.csv") as fh:
            fh.write(report.csv())
        with atomic_write(out / "table2.md") as fh:
            fh.write(report.markdown() + "\n")
        report.files += [str(out / "table2.csv"), str(out / "table2.md")]
        if figures:
            for fname, (scen, title) in FIGURES.items():
                if scen not in results:
                    continue
                res = results[scen]
                wins = [(w["name"], w["start_s"], w["end_s"]) for w in res.metrics["windows"]]
                keep = {"normal"} if scen == "paper_normal" else {"fault1", "fault2"}
                fig = response_figure(
                    res, title=title, windows=[w for w in wins if w[0] in keep]
                )
                save_png(fig, out / fname)
                report.files.append(str(out / fname))
    report.wall_s = time.perf_counter() - start
    return report
