"""The result of one run: traces, events and bus statistics, and its results folder.

A :class:`Result` holds the traces at the control rate as columns (``t_s`` and, for each
node n = 1..3, ``r{n}_mm``, ``y{n}_mm``, ``u{n}_v``, ``eps{n}_s`` and the node's
condition data; :func:`trace_unit` gives a column's unit), the coordinator's
time-stamped events (:class:`EventRecord`) and the bus statistics
(:class:`BusSummary`). :meth:`Result.write` writes a results folder (``traces.parquet``,
``events.jsonl``, ``summary.json`` with the manifest ``files``, the CAN log if the
scenario asks for it, further files the caller adds with ``extra_files``) atomically;
:meth:`Result.read` reads one back and ignores every file the manifest does not list;
:func:`is_results_folder` tells one. The summary metrics are attached by the caller
(``ftcnet.analysis.score``). The folder and why it is written so: docs/design.md §12.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ftcnet.atomic import atomic_folder, atomic_path, atomic_write
from ftcnet.errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["BusSummary", "EventRecord", "Result"]

TRACES_FILE = "traces.parquet"
_LOG_FORMATS = frozenset({"asc", "blf", "mf4"})
_ROPE_COLUMN = re.compile(r"y\d+_mm")
EVENTS_FILE = "events.jsonl"
SUMMARY_FILE = "summary.json"


@dataclass(frozen=True)
class EventRecord:
    """One time-stamped event of a run.

    Attributes
    ----------
    t_s : float
        Simulated time, seconds.
    kind : str
        ``fault_onset`` (from the scenario, for scoring), ``detection``, ``isolation``,
        ``classification``, ``reconfiguration``, ``recovery``, ``safe_stop``, ``alarm``
        and whatever else the coordinator logs.
    node : int | None
        The node concerned (1-based), or None.
    fault_class : int | None
        The :class:`ftcnet.fieldbus.enums.FaultClass` value, or None (written as its
        name).
    data : Mapping[str, Any]
        Further JSON-serialisable details (eps values of an iteration, ...).
    """

    t_s: float
    kind: str
    node: int | None = None
    fault_class: int | None = None
    data: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The event as a JSON-ready dict."""
        return {
            "t_s": float(self.t_s),
            "kind": self.kind,
            "node": self.node,
            "fault_class": _fault_class_name(self.fault_class),
            "data": _jsonable(dict(self.data)),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> EventRecord:
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        d : Mapping[str, Any]
            ``t_s`` and ``kind``, optionally ``node``, ``fault_class`` and ``data``.

        Returns
        -------
        EventRecord
            The event.
        """
        return cls(
            t_s=float(d["t_s"]),
            kind=str(d["kind"]),
            node=None if d.get("node") is None else int(d["node"]),
            fault_class=_fault_class_value(d.get("fault_class")),
            data=dict(d.get("data") or {}),
        )


def _fault_class_name(fc: int | None) -> str | int | None:
    if fc is None:
        return None
    name = getattr(fc, "name", None)
    if isinstance(name, str):
        return name
    try:
        from ftcnet.fieldbus.enums import FaultClass

        return FaultClass(int(fc)).name
    except (ImportError, ValueError):
        return int(fc)


def _fault_class_value(v: Any) -> int | None:
    if v is None:
        return None
    if isinstance(v, int):
        return v
    from ftcnet.fieldbus.enums import FaultClass

    return FaultClass[str(v)]


@dataclass(frozen=True)
class BusSummary:
    """Bus statistics of a run."""

    frames: int
    dropped: int
    crc_errors: int
    overruns: int
    load_pct_mean: float
    load_pct_max: float
    #: SecOC: accepted and rejected frames by reason, summed over the receivers
    #: (docs/design.md §20); None without ``[bus.secoc]``.
    security: dict[str, int] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The statistics as a JSON-ready dict."""
        d: dict[str, Any] = {
            "load_pct_mean": float(self.load_pct_mean),
            "load_pct_max": float(self.load_pct_max),
            "frames": int(self.frames),
            "dropped": int(self.dropped),
            "crc_errors": int(self.crc_errors),
            "overruns": int(self.overruns),
        }
        if self.security is not None:
            d["security"] = {str(k): int(v) for k, v in self.security.items()}
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> BusSummary:
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        d : Mapping[str, Any]
            ``frames``, ``dropped``, ``crc_errors``, ``load_pct_mean``, ``load_pct_max``;
            optionally ``overruns`` and ``security``.

        Returns
        -------
        BusSummary
            The summary.
        """
        return cls(
            frames=int(d["frames"]),
            dropped=int(d["dropped"]),
            crc_errors=int(d["crc_errors"]),
            overruns=int(d.get("overruns", 0)),
            load_pct_mean=float(d["load_pct_mean"]),
            load_pct_max=float(d["load_pct_max"]),
            security=(None if d.get("security") is None
                      else {str(k): int(v) for k, v in d["security"].items()}),
        )


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating | float):
        v = float(obj)
        return v if np.isfinite(v) else None
    if hasattr(obj, "name") and hasattr(obj, "value"):  # enums
        return obj.name
    return obj


@dataclass
class Result:
    """The outcome of one engine run.

    Attributes
    ----------
    scenario_name : str
        The scenario's ``name``.
    traces : dict[str, np.ndarray]
        Columns at the control rate, each a 1-D array of the same length
        (``t_s``, ``r1_mm``, ``y1_mm``, ``u1_v``, ``eps1_s``, ...).
    events : list[EventRecord]
        The coordinator's events plus the scenario's fault onsets, in time order.
    bus : BusSummary
        Bus statistics.
    simulated_s : float
        Simulated time covered, seconds.
    wall_s : float
        Wall-clock time of the run, seconds (measured by the caller; 0 if unknown).
    metrics : dict[str, Any]
        The summary metrics (``J_mm``, ``max_deviation_mm``, ``windows``, ...).
    scenario : dict[str, Any]
        The validated scenario as a JSON-ready dict (for the summary).
    can_log : list[tuple[float, int, bytes]] | None
        The frames seen on the bus, as (timestamp_s, arbitration_id, data), if kept.
    can_log_format : str
        ``"asc"``, ``"blf"`` or ``"mf4"``: the format of the CAN log :meth:`write` writes.
    started_unix_s : float | None
        Wall-clock time the run started (UNIX seconds), the absolute start written in
        the CAN log's header; None if unknown.
    """

    scenario_name: str
    traces: dict[str, np.ndarray]
    events: list[EventRecord]
    bus: BusSummary
    simulated_s: float
    wall_s: float = 0.0
    metrics: dict[str, Any] = field(default_factory=dict)
    scenario: dict[str, Any] = field(default_factory=dict)
    can_log: list[tuple[float, int, bytes]] | None = None
    can_log_format: str = "asc"
    started_unix_s: float | None = None

    def __post_init__(self) -> None:
        if self.can_log_format not in _LOG_FORMATS:
            raise InputError(
                f"can_log_format must be one of {sorted(_LOG_FORMATS)}, "
                f"got {self.can_log_format!r}"
            )
        lengths = {k: len(v) for k, v in self.traces.items()}
        if len(set(lengths.values())) > 1:
            raise InputError(f"traces must all have the same length, got {lengths}")

    # -- views ---------------------------------------------------------------------------

    @property
    def n_nodes(self) -> int:
        """Number of nodes in the traces."""
        return sum(1 for k in self.traces if _ROPE_COLUMN.fullmatch(k))

    @property
    def t_s(self) -> np.ndarray:
        """Sample times, seconds."""
        return self.traces["t_s"]

    def lengths_mm(self) -> np.ndarray:
        """Rope lengths as an array of shape (samples, nodes)."""
        return np.column_stack([self.traces[f"y{n}_mm"] for n in range(1, self.n_nodes + 1)])

    def references_mm(self) -> np.ndarray:
        """References as an array of shape (samples, nodes)."""
        return np.column_stack([self.traces[f"r{n}_mm"] for n in range(1, self.n_nodes + 1)])

    def deviation_mm(self) -> np.ndarray:
        """max - min of the rope lengths at each sample (the summand of eq. 29)."""
        y = self.lengths_mm()
        return np.asarray(y.max(axis=1) - y.min(axis=1))

    def events_of(self, kind: str) -> list[EventRecord]:
        """The events of one kind, in time order.

        Parameters
        ----------
        kind : str
            The kind (``"detection"``, ``"fault_onset"``...).

        Returns
        -------
        list[EventRecord]
            The events.
        """
        return [e for e in self.events if e.kind == kind]

    def to_pandas(self) -> pd.DataFrame:
        """The traces as a DataFrame indexed by ``t_s``."""
        import pandas as pd

        df = pd.DataFrame({k: v for k, v in self.traces.items()})
        return df.set_index("t_s")

    def events_to_pandas(self) -> pd.DataFrame:
        """The events as a DataFrame (columns t_s, kind, node, fault_class, data)."""
        import pandas as pd

        return pd.DataFrame(
            [e.to_dict() for e in self.events],
            columns=["t_s", "kind", "node", "fault_class", "data"],
        )

    def plot(
        self, delta_mm: float | None = None, *, voltages: bool = False, title: str | None = None
    ) -> Any:
        """The run's figure with the method in it (:func:`ftcnet.sim.figures.method_figure`).

        (a) references and rope lengths; (b) the deviation with delta, the scoring
        windows and their J, the node's own diagnosis and the coordinator's detection;
        (c) every node's eps; (d) the faulty node's k_hat, tau_hat, R_hat and E_i;
        (e) with ``voltages`` the control voltages. Returns the matplotlib ``Figure``
        (not shown, not saved: ``fig.savefig(...)``, or
        :func:`ftcnet.sim.figures.save_figure` for PNG, PDF and SVG).

        Parameters
        ----------
        delta_mm : float | None, optional
            The threshold drawn on (b), mm; None (the default): the scenario's, else 25 mm.
        voltages : bool, optional
            Add panel (e), the control voltages (default False).
        title : str | None, optional
            The figure's title; None (the default): the scenario's name.

        Returns
        -------
        Any
            The ``matplotlib.figure.Figure``.
        """
        from ftcnet.sim.figures import method_figure

        return method_figure(self, delta_mm=delta_mm, voltages=voltages, title=title)

    # -- models --------------------------------------------------------------------------

    def _sample(self, column: str, t_s: float) -> float:
        """The value of a trace column at ``t_s`` (the last sample at or before it)."""
        if column not in self.traces:
            raise InputError(f"the traces have no column {column!r}")
        t = self.t_s
        if not len(t) or not (float(t[0]) <= float(t_s) <= float(t[-1]) + 1e-9):
            raise InputError(
                f"t_s must lie in the run [{float(t[0]) if len(t) else 0.0:g}, "
                f"{float(t[-1]) if len(t) else 0.0:g}] s, got {t_s!r}"
            )
        i = int(np.searchsorted(t, float(t_s), side="right")) - 1
        return float(self.traces[column][max(i, 0)])

    def _check_node(self, node: int) -> int:
        if isinstance(node, bool) or not isinstance(node, int | np.integer) or not (
            1 <= int(node) <= self.n_nodes
        ):
            raise InputError(f"node must be 1..{self.n_nodes}, got {node!r}")
        return int(node)

    def plant_model(self, node: int, t_s: float) -> Any:
        """The plant node ``node`` had identified at ``t_s``, as a python-control system.

        ``k_hat / (s (tau_hat s + 1))`` (eq. 8) from the node's recursive least squares
        (the ``k_hat`` and ``tau_hat`` traces), from the voltage ``u{node}`` [V] to the
        rope length ``y{node}`` [mm], named ``plant{node}``.

        Parameters
        ----------
        node : int
            The node, 1 .. ``n_nodes``.
        t_s : float
            The time, s, within the run.

        Returns
        -------
        Any
            The ``control.TransferFunction``, mm/V.

        Raises
        ------
        InputError
            No such node, ``t_s`` outside the run, or no identification in the traces.
        """
        import control

        n = self._check_node(node)
        k = self._sample(f"k_hat{n}_mm_s_v", t_s)
        tau = self._sample(f"tau_hat{n}_s", t_s)
        if not (np.isfinite(k) and np.isfinite(tau) and k != 0.0 and tau > 0.0):
            raise InputError(f"node {n} has no identified model at {t_s!r} s (k {k}, tau {tau})")
        return control.tf([k], [tau, 1.0, 0.0], inputs=f"u{n}", outputs=f"y{n}",
                          name=f"plant{n}")

    def controller(self, node: int, t_s: float) -> Any:
        """The PD controller of node ``node`` in force at ``t_s``, as a python-control system.

        The paper's IMC-PD (10), ``kp + kd s`` with ``kp = 1 / (k eps)`` and
        ``kd = tau / (k eps)``, for the node's design model (the scenario's
        ``model_k_mm_s_v``, ``model_tau_s``) and its eps at ``t_s`` (the ``eps`` trace:
        every retuning of Fig. 7), from the tracking error ``e{node}`` [mm] to the
        voltage ``u{node}`` [V], named ``controller{node}``. ``control.feedback(
        result.controller(n, t) * result.plant_model(n, t), 1)`` is then the loop the
        node runs at ``t`` on the plant it has identified (without the saturation, the
        synchronisation term (28) and the bumpless offset).

        Parameters
        ----------
        node : int
            The node, 1 .. ``n_nodes``.
        t_s : float
            The time, s, within the run.

        Returns
        -------
        Any
            The ``control.TransferFunction``, V/mm.

        Raises
        ------
        InputError
            No such node, ``t_s`` outside the run, a scenario without the node's design
            model, or the local strategy after the node's own diagnosis: its gains are
            then retuned from the identified model (``local_retune``) and not traced.
        """
        from ftcnet.imc import IntegratingLag, paper_pd

        n = self._check_node(node)
        eps = self._sample(f"eps{n}_s", t_s)
        spec = next((a for a in self.scenario.get("actuators", []) if a.get("node") == n),
                    None)
        if spec is None:
            raise InputError(f"the result holds no scenario with actuator {n}")
        strategy = str(self.scenario.get("coordinator", {}).get("strategy", ""))
        health = f"health{n}"
        if strategy in ("local", "combined") and health in self.traces:
            t = self.t_s
            upto = self.traces[health][t <= float(t_s) + 1e-12]
            if np.any(upto[np.isfinite(upto)] != 0.0):
                raise InputError(
                    f"node {n} runs the {strategy} strategy and diagnosed a fault by "
                    f"{t_s!r} s: its retuned gains are not in the traces"
                )
        g = paper_pd(IntegratingLag(k=float(spec["model_k_mm_s_v"]),
                                    tau=float(spec["model_tau_s"])), eps)
        import control

        return control.tf(g.to_tf(), inputs=f"e{n}", outputs=f"u{n}", name=f"controller{n}")

    def summary(self) -> dict[str, Any]:
        """The JSON summary of ``ftcnet run --json``."""
        return {
            "scenario": self.scenario_name,
            "simulated_s": float(self.simulated_s),
            "wall_s": float(self.wall_s),
            "metrics": _jsonable(self.metrics),
            "events": [
                {k: v for k, v in e.to_dict().items() if k != "data"} for e in self.events
            ],
            "bus": self.bus.to_dict(),
        }

    # -- files ---------------------------------------------------------------------------

    def write(
        self,
        folder: str | os.PathLike[str],
        *,
        traces: bool = True,
        events: bool = True,
        extra_files: Mapping[str, Callable[[Path], object]] | None = None,
    ) -> Path:
        """Write the results folder as one unit (temporary sibling folder + rename).

        Parameters
        ----------
        folder : str | os.PathLike[str]
            The results folder; its parent is created if missing. An existing results
            folder (one with a ``summary.json``) or an empty folder is replaced whole;
            anything else there (a file, a folder of other files) is refused.
        traces, events : bool
            Write ``traces.parquet`` / ``events.jsonl`` (a scenario's
            ``outputs.traces`` / ``outputs.events``).
        extra_files : Mapping[str, Callable[[Path], object]] | None
            Further files, by name: ``writer(path)`` writes the file at ``path``
            (e.g. ``{"response.png": lambda p: fig.savefig(p, format="png")}``).

        Returns
        -------
        Path
            The folder.

        Raises
        ------
        InputError
            The folder cannot be written (exists as a file, is not a results folder,
            no permission, ...): the message names it and the reason.
        """
        out = Path(folder)
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            with atomic_folder(out, replace=is_results_folder) as tmp:
                files = self._write_files(tmp, traces=traces, events=events,
                                          extra_files=extra_files or {})
                summary = self.summary()
                summary["files"] = files
                summary["started_unix_s"] = self.started_unix_s
                summary["scenario_spec"] = _jsonable(self.scenario)
                with atomic_write(tmp / SUMMARY_FILE) as fh:
                    fh.write(json.dumps(summary, indent=2, allow_nan=False) + "\n")
        except FileExistsError as exc:
            raise InputError(
                f"{folder}: cannot write the results folder: {exc.strerror} "
                "(only an empty folder or an earlier results folder is replaced)"
            ) from None
        except OSError as exc:
            raise InputError(
                f"{folder}: cannot write the results folder: {exc.strerror or exc}"
            ) from None
        return out

    def _write_files(
        self,
        out: Path,
        *,
        traces: bool,
        events: bool,
        extra_files: Mapping[str, Callable[[Path], object]],
    ) -> list[str]:
        """Write every file but the summary into ``out``; return their names."""
        files: list[str] = []
        if traces:
            import pyarrow.parquet as pq

            table = self._traces_table()
            with atomic_path(out / TRACES_FILE) as p:
                pq.write_table(table, p)
            files.append(TRACES_FILE)
        if events:
            with atomic_write(out / EVENTS_FILE) as fh:
                for e in self.events:
                    fh.write(json.dumps(e.to_dict(), allow_nan=False) + "\n")
            files.append(EVENTS_FILE)
        if self.can_log is not None:
            from ftcnet.fieldbus.canlog import CanLogWriter
            from ftcnet.fieldbus.frame import Frame

            name = f"can.{self.can_log_format}"
            with CanLogWriter(out / name, start_unix_s=self.started_unix_s) as writer:
                for ts, arb, data in self.can_log:
                    writer.write(Frame(int(arb), bytes(data), float(ts)))
            files.append(name)
        reserved = {TRACES_FILE, EVENTS_FILE, SUMMARY_FILE, *(f"can.{f}" for f in _LOG_FORMATS)}
        for name, writer_fn in extra_files.items():
            if name in reserved or Path(name).name != name or name.startswith("."):
                raise InputError(
                    f"extra file names must be plain names other than {sorted(reserved)}, "
                    f"got {name!r}"
                )
            with atomic_path(out / name) as p:
                writer_fn(p)
            files.append(name)
        return sorted(files)

    def _traces_table(self) -> Any:
        """The traces as a pyarrow table whose schema says what they are.

        Every column's field metadata has its ``unit`` (from the column name's suffix,
        :func:`trace_unit`); the schema's metadata the scenario name, its seed and the
        ftcnet version (keys ``ftcnet.scenario``, ``ftcnet.seed``, ``ftcnet.version``),
        so that pandas, polars or MATLAB's ``parquetread`` users see both.
        """
        import pyarrow as pa

        from ftcnet import __version__

        fields, arrays = [], []
        for k, v in self.traces.items():
            arr = pa.array(np.asarray(v))
            fields.append(pa.field(k, arr.type, metadata={"unit": trace_unit(k)}))
            arrays.append(arr)
        meta = {
            "ftcnet.scenario": self.scenario_name,
            "ftcnet.seed": str(self.scenario.get("seed", "")),
            "ftcnet.version": __version__,
        }
        return pa.Table.from_arrays(arrays, schema=pa.schema(fields, metadata=meta))

    @classmethod
    def read(cls, folder: str | os.PathLike[str]) -> Result:
        """Read a results folder written by :meth:`write`.

        Only the files the summary's manifest lists are read; a folder without a
        manifest (written before it existed) is read by the fixed file names.

        Parameters
        ----------
        folder : str | os.PathLike[str]
            The results folder.

        Returns
        -------
        Result
            The run.

        Raises
        ------
        InputError
            No summary, one that cannot be read, or a file it lists missing.
        """
        src = Path(folder)
        try:
            with (src / SUMMARY_FILE).open(encoding="utf-8") as fh:
                summary = json.load(fh)
        except FileNotFoundError as exc:
            raise InputError(f"{folder}: not a complete results folder: {exc.filename}") from None
        except (OSError, ValueError) as exc:
            raise InputError(f"{folder}: {SUMMARY_FILE} cannot be read: {exc}") from None
        listed = summary.get("files")
        if listed is None:  # no manifest: the files of the fixed names that exist
            listed = [TRACES_FILE, EVENTS_FILE] + [
                f"can.{f}" for f in sorted(_LOG_FORMATS) if (src / f"can.{f}").exists()
            ]
        try:
            traces: dict[str, np.ndarray] = {}
            if TRACES_FILE in listed:
                import pyarrow.parquet as pq

                table = pq.read_table(src / TRACES_FILE)
                traces = {name: table.column(name).to_numpy() for name in table.column_names}
            events: list[EventRecord] = []
            if EVENTS_FILE in listed:
                with (src / EVENTS_FILE).open(encoding="utf-8") as fh:
                    events = [EventRecord.from_dict(json.loads(ln)) for ln in fh if ln.strip()]
        except FileNotFoundError as exc:
            raise InputError(f"{folder}: not a complete results folder: {exc.filename}") from None
        can_log, fmt = None, "asc"
        for f in sorted(_LOG_FORMATS):
            if f"can.{f}" in listed:
                from ftcnet.fieldbus.canlog import read_log

                frames = read_log(src / f"can.{f}")
                can_log = [(fr.timestamp, fr.arbitration_id, fr.data) for fr in frames]
                fmt = f
        return cls(
            scenario_name=summary["scenario"],
            traces=traces,
            events=events,
            bus=BusSummary.from_dict(summary["bus"]),
            simulated_s=float(summary["simulated_s"]),
            wall_s=float(summary["wall_s"]),
            metrics=summary.get("metrics", {}),
            scenario=summary.get("scenario_spec", {}),
            can_log=can_log,
            can_log_format=fmt,
            started_unix_s=summary.get("started_unix_s"),
        )


#: Units of the trace columns by the suffix of their names (longest suffix first).
_UNITS: tuple[tuple[str, str], ...] = (
    ("_mm_s_v", "mm/(s V)"),
    ("_mm_s", "mm s"),
    ("_mm", "mm"),
    ("_ohm", "ohm"),
    ("_v", "V"),
    ("_s", "s"),
)


def trace_unit(column: str) -> str:
    """The unit of a trace column, from its name (``y1_mm`` -> ``mm``; ``health1`` ->
    ``FaultClass``: the node's class as its :class:`~ftcnet.fieldbus.enums.FaultClass`
    value).

    Parameters
    ----------
    column : str
        The column's name.

    Returns
    -------
    str
        The unit, ``""`` when the name gives none.
    """
    if re.fullmatch(r"health\d+", column):
        return "FaultClass"
    for suffix, unit in _UNITS:
        if column.endswith(suffix):
            return unit
    return ""


def is_results_folder(path: Path) -> bool:
    """True for a folder :meth:`Result.write` wrote (it may be replaced whole).

    Parameters
    ----------
    path : Path
        The folder.

    Returns
    -------
    bool
        Whether it holds a results summary.
    """
    return (path / SUMMARY_FILE).is_file()
