"""The paper's experiment: Table 2 and Figs. 9-11 from the shipped scenarios.

:func:`reproduce` runs the shipped paper scenarios in the engine (``paper_normal``,
Fig. 9; ``paper_fault_none``, Fig. 10; ``paper_fault_paper``, Fig. 11;
``paper_fault_oneoff``, ``paper_fault_local`` and ``paper_fault_combined``; each
described in docs/design.md §6.6) and writes, as one folder (a temporary sibling renamed
into place, with ``manifest.json`` listing its files; :func:`is_reproduce_folder` tells
one), ``table2.csv`` and ``table2.md`` (our J of eq. 29 beside the paper's, and the
change against our normal J as Table 2 gives it against the paper's;
:class:`ReproduceReport`, one :class:`Row` per line) and the figures ``fig9_normal``,
``fig10_without_reconfiguration``, ``fig11_with_reconfiguration``, ``fig11_oneoff``,
``fig11_local`` and ``fig11_combined``, each as PNG, PDF and SVG (a figure whose run
equals an earlier one's bit for bit is left out, with a note); with ``keep_runs`` also
every scenario's results folder under ``runs/``.
"""

from __future__ import annotations

import csv
import io
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ftcnet.analysis.metrics import change_pct
from ftcnet.atomic import atomic_folder, atomic_write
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

#: figure stem -> (scenario, title); each is written as .png, .pdf and .svg
FIGURES: dict[str, tuple[str, str]] = {
    "fig9_normal": ("paper_normal", "Fig. 9: system responses in normal condition"),
    "fig10_without_reconfiguration": (
        "paper_fault_none", "Fig. 10: responses without reconfiguration (faults at 30 s, 90 s)",
    ),
    "fig11_with_reconfiguration": (
        "paper_fault_paper",
        "Fig. 11: responses with the paper's reconfiguration (Fig. 7 every 0.25 s)",
    ),
    "fig11_oneoff": (
        "paper_fault_oneoff", "Fig. 11, one retuning per excursion above delta",
    ),
    "fig11_local": ("paper_fault_local", "Beyond Fig. 11: local retuning of the faulty node"),
    "fig11_combined": (
        "paper_fault_combined", "Beyond Fig. 11: local retuning, then the paper's iteration",
    ),
}

#: The file that makes a folder a reproduction's (and lists its files).
MANIFEST = "manifest.json"


def is_reproduce_folder(path: Path) -> bool:
    """True for a folder :func:`reproduce` wrote (its manifest says so): one that a new
    reproduction may replace whole.

    Parameters
    ----------
    path : Path
        The folder.

    Returns
    -------
    bool
        True when ``path`` holds a reproduction's manifest, or only the tables and
        ``fig*.png`` of an older reproduction.
    """
    import json

    try:
        with (path / MANIFEST).open(encoding="utf-8") as fh:
            return bool(json.load(fh).get("kind") == "ftcnet reproduce")
    except FileNotFoundError:
        pass
    except (OSError, ValueError, AttributeError):
        return False
    # a reproduction of the releases before the manifest: its tables and PNG figures only
    try:
        names = {p.name for p in path.iterdir()}
    except OSError:
        return False
    legacy = {"table2.csv", "table2.md"}
    return legacy <= names and all(
        n in legacy or (n.startswith("fig") and n.endswith(".png")) for n in names
    )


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
    eps_changes: int = 0
    eps_at_bound_pct: float = 0.0
    voltage_tv_v: float = 0.0
    voltage_tv_ratio: float | None = None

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
            "eps_changes": self.eps_changes,
            "eps_at_bound_pct": self.eps_at_bound_pct,
            "voltage_tv_v": self.voltage_tv_v,
            "voltage_tv_ratio": self.voltage_tv_ratio,
        }


@dataclass
class ReproduceReport:
    """What :func:`reproduce` measured and wrote."""

    rows: list[Row]
    runs: dict[str, dict[str, Any]] = field(default_factory=dict)
    files: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    same_as: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``ftcnet reproduce --json``."""
        return {
            "rows": [r.to_dict() for r in self.rows],
            "runs": self.runs,
            "files": self.files,
            "wall_s": self.wall_s,
            "same_figure": dict(self.same_as),
        }

    def notes(self) -> list[str]:
        """One sentence per figure left out because its run equals an earlier one's."""
        return [
            f"{stem} is not drawn: {FIGURES[stem][0]} gave the same traces as "
            f"{FIGURES[other][0]} (see {other})"
            for stem, other in self.same_as.items()
        ]

    def markdown(self) -> str:
        """Table 2 as a Markdown table."""
        head = (
            "| case | window [s] | J [mm] (ours) | change [%] | J [mm] (paper) | "
            "change [%] (paper) | max deviation [mm] | eps changes (healthy) | "
            "eps at a bound [%] | voltage TV [V] (x normal) |\n"
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n"
        )
        lines = []
        for r in self.rows:
            lines.append(
                f"| {r.case} | {r.start_s:g}-{r.end_s:g} | {r.J_mm:.3f} | "
                f"{_fmt_pct(r.change_pct)} | {_fmt(r.paper_J, '.4f')} | "
                f"{_fmt_pct(r.paper_change_pct)} | {r.max_deviation_mm:.1f} | "
                f"{r.eps_changes} | {r.eps_at_bound_pct:.1f} | {r.voltage_tv_v:.0f} "
                f"({_fmt(r.voltage_tv_ratio, '.2f')}) |"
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


#: In a worker process: the queue the runs report their simulated time to (None: no
#: progress wanted). Set by _init_worker.
_PROGRESS_QUEUE: Any = None


def _init_worker(queue: Any) -> None:
    global _PROGRESS_QUEUE
    _PROGRESS_QUEUE = queue


def _run_one(
    job: tuple[str, tuple[str, ...]],
    progress: Callable[[str, float, float], object] | None = None,
) -> Result:
    from ftcnet.analysis.scoring import scored
    from ftcnet.sim.engine import run
    from ftcnet.sim.scenario import load_scenario

    name, overrides = job
    scenario = load_scenario(name, overrides)
    hook: Callable[[float, float], object] | None = None
    if progress is not None:
        def hook(done: float, total: float) -> None:
            progress(name, done, total)
    elif _PROGRESS_QUEUE is not None:
        queue = _PROGRESS_QUEUE

        def hook(done: float, total: float) -> None:
            queue.put((name, done, total))
    return scored(run(scenario, progress=hook), scenario)


def _same_run(a: Result, b: Result) -> bool:
    """Two runs with bit-identical traces (their figures would be the same)."""
    if a.traces.keys() != b.traces.keys():
        return False
    return all(np.array_equal(a.traces[k], b.traces[k], equal_nan=True) for k in a.traces)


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
    keep_runs: bool = False,
    progress: Callable[[str, float, float], object] | None = None,
) -> ReproduceReport:
    """Run the paper's set, write Table 2 and Figs. 9-11, return the report.

    The folder is written as one unit: built in a temporary sibling and renamed into
    place (:func:`ftcnet.atomic.atomic_folder`), with ``manifest.json`` listing every
    file, so that it never mixes two reproductions. An existing folder is replaced
    only if it is empty or an earlier reproduction (:func:`is_reproduce_folder`).

    Parameters
    ----------
    out_dir : path or None
        Folder for the files; None writes nothing.
    figures : bool
        Write the figures (PNG, PDF and SVG each). A figure whose run gave the same
        traces as an earlier figure's is left out (``ReproduceReport.same_as``).
    workers : int or None
        Processes to run the scenarios in (default: up to 2, the runs are
        independent and deterministic, so the result does not depend on it).
    scenarios : sequence of str or None
        Restrict to these scenario names (the rows whose scenario is missing are
        left out); default all.
    overrides : sequence of str
        ``key.path=value`` overrides applied to every scenario (``--set``).
    keep_runs : bool
        Also write each scenario's results folder (traces, events, summary) under
        ``runs/<scenario>/`` (``Result.read`` reads it back: re-plot without rerunning).
    progress : callable or None
        ``progress(scenario, done_s, total_s)``: simulated seconds done of each run
        (from the worker processes too), for a progress display.

    Raises
    ------
    InputError
        ``out_dir`` cannot take the folder (a file, a folder of other files, ...);
        checked before any run.
    """
    from ftcnet.errors import InputError

    start = time.perf_counter()
    out = None if out_dir is None else Path(out_dir)
    if out is not None:
        _check_out(out)
    names = sorted({s for _, s, _ in CASES})
    if scenarios is not None:
        names = [n for n in names if n in set(scenarios)]
    if "paper_normal" not in names:
        names.insert(0, "paper_normal")
    n_workers = min(2, os.cpu_count() or 1) if workers is None else max(1, int(workers))
    _check_windows(names, overrides)
    jobs = [(n, tuple(overrides)) for n in names]
    if n_workers > 1 and len(names) > 1:
        results = _run_pool(jobs, names, n_workers, progress)
    else:
        results = {n: _run_one(j, progress) for n, j in zip(names, jobs, strict=True)}

    normal = results["paper_normal"]
    j_normal = _window(normal, "normal")["J_mm"]
    rows: list[Row] = []
    for case, scen, wname in CASES:
        if scen not in results:
            continue
        w = _window(results[scen], wname)
        wn = _window(normal, wname)
        paper = PAPER_TABLE2.get(case)
        tv_n = float(wn.get("voltage_tv_v", 0.0))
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
                eps_changes=int(w.get("eps_changes", 0)),
                eps_at_bound_pct=float(w.get("eps_at_bound_pct", 0.0)),
                voltage_tv_v=float(w.get("voltage_tv_v", 0.0)),
                voltage_tv_ratio=float(w["voltage_tv_v"]) / tv_n if tv_n > 0.0 else None,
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
    drawn: dict[str, str] = {}  # scenario -> the figure that shows it
    if figures:
        for stem, (scen, _title) in FIGURES.items():
            if scen not in results:
                continue
            twin = next((s for s in drawn if _same_run(results[s], results[scen])), None)
            if twin is not None:
                report.same_as[stem] = drawn[twin]
            else:
                drawn[scen] = stem

    if out is not None:
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            with atomic_folder(out, replace=is_reproduce_folder) as tmp:
                names_written = _write_folder(tmp, report, results, drawn if figures else {},
                                              keep_runs=keep_runs, overrides=overrides,
                                              workers=n_workers)
        except FileExistsError as exc:
            raise InputError(
                f"{out}: cannot write the reproduction: {exc.strerror} (only an empty folder "
                "or an earlier reproduction is replaced)"
            ) from None
        except OSError as exc:
            raise InputError(f"{out}: cannot write the reproduction: {exc.strerror or exc}") \
                from None
        report.files = [str(out / n) for n in names_written]
    report.wall_s = time.perf_counter() - start
    return report


def _check_out(out: Path) -> None:
    """Refuse, before any run, a folder the reproduction may not replace."""
    from ftcnet.errors import InputError

    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise InputError(f"{out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not is_reproduce_folder(out):
        raise InputError(
            f"{out}: is a folder of other files (only an empty folder or an earlier "
            "reproduction, one with its manifest.json, is replaced)"
        )


def _run_pool(
    jobs: list[tuple[str, tuple[str, ...]]],
    names: list[str],
    n_workers: int,
    progress: Callable[[str, float, float], object] | None,
) -> dict[str, Result]:
    """The runs in worker processes; their progress through a queue, if wanted."""
    import multiprocessing as mp
    import queue as queue_mod

    q = mp.get_context().Queue() if progress is not None else None
    # fault runs (more coordinator and node work) first, the normal run last, so the
    # two processes finish close together
    order = sorted(jobs, key=lambda j: (j[0] == "paper_normal", j[0]))
    # workers die with this process (a SIGKILL of ftcnet leaves no orphan)
    with worker_pool(n_workers, _init_worker, (q,)) as pool:
        futures = {j[0]: pool.submit(_run_one, j) for j in order}
        if q is not None and progress is not None:
            pending = set(futures.values())
            while pending:
                try:
                    name, done, total = q.get(timeout=0.1)
                    progress(name, done, total)
                except queue_mod.Empty:
                    pass
                pending = {f for f in pending if not f.done()}
            while True:  # what the runs reported before they ended
                try:
                    progress(*q.get_nowait())
                except queue_mod.Empty:
                    break
        return {n: futures[n].result() for n in names}


def _draw(job: tuple[Result, str, str, list[dict[str, Any]], Path]) -> list[str]:
    """Draw one figure and save it in every format; the file names."""
    from ftcnet.analysis.figures import method_figure, save_figure

    res, stem, title, wins, folder = job
    fig = method_figure(res, title=title, windows=wins)
    return [p.name for p in save_figure(fig, folder, stem)]


def _write_folder(
    tmp: Path,
    report: ReproduceReport,
    results: dict[str, Result],
    drawn: dict[str, str],
    *,
    keep_runs: bool,
    overrides: Sequence[str],
    workers: int = 1,
) -> list[str]:
    """Write the reproduction's files into ``tmp``; return their names (the manifest's)."""
    import json

    from ftcnet import __version__

    files: list[str] = []
    with atomic_write(tmp / "table2.csv") as fh:
        fh.write(report.csv())
    with atomic_write(tmp / "table2.md") as fh:
        fh.write(report.markdown() + "\n")
        for note in report.notes():
            fh.write(f"\n{note}.\n")
    files += ["table2.csv", "table2.md"]
    jobs = []
    for scen, stem in drawn.items():
        res = results[scen]
        keep = {"normal"} if scen == "paper_normal" else {"fault1", "fault2"}
        wins = [w for w in res.metrics["windows"] if w["name"] in keep]
        jobs.append((res, stem, FIGURES[stem][1], wins, tmp))
    if workers > 1 and len(jobs) > 1:  # each figure in three formats: ~2.5 s of CPU
        with worker_pool(workers) as pool:  # workers die with this process
            for names in pool.map(_draw, jobs):
                files += names
    else:
        for job in jobs:
            files += _draw(job)
    if keep_runs:
        for name, res in results.items():
            res.write(tmp / "runs" / name)
            files += sorted(
                f"runs/{name}/{f}" for f in json.loads(
                    (tmp / "runs" / name / "summary.json").read_text(encoding="utf-8")
                )["files"] + ["summary.json"]
            )
    manifest = {
        "kind": "ftcnet reproduce",
        "ftcnet_version": __version__,
        "overrides": list(overrides),
        "figures_same_as": dict(report.same_as),
        "files": sorted(files),
    }
    with atomic_write(tmp / MANIFEST) as fh:
        fh.write(json.dumps(manifest, indent=2) + "\n")
    return sorted([*files, MANIFEST])
