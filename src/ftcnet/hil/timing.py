"""The rig's timing record: what a HIL user reads first.

Per control cycle ``k`` the coordinator process measures, on its monotonic clock:
``sync_lateness_s``, the release of SYNC ``k`` after its deadline ``t0 + k T / speed``
(NaN at ``--speed 0``, which has no deadline); ``latency{n}_s``, node ``n``'s response
from the release of SYNC ``k`` to the arrival of the STATUS of cycle ``k`` (NaN: never
arrived); ``miss{n}``, that STATUS did not arrive before SYNC ``k + 1`` was released (or
never); ``lost{n}``, it never arrived. The cycle a STATUS belongs to is read from its
timestamp (``k T``; ``virtual`` and ``remote`` keep the sender's), on a transport that
stamps its own receive time the cycle of the last SYNC. :meth:`TimingRecord.summary`
gives the p50 / p99 / max (:func:`percentiles`) and the counts that ``summary.json``
and the human output carry; :meth:`TimingRecord.write_parquet` the full record
(docs/design.md §15.5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["TimingRecord", "percentiles"]


def percentiles(values: np.ndarray) -> dict[str, float | None]:
    """``p50``, ``p99`` and ``max`` of the finite values (None for none), in ms.

    Parameters
    ----------
    values : np.ndarray
        Durations, s (NaN and inf left out).

    Returns
    -------
    dict[str, float | None]
        ``p50_ms``, ``p99_ms`` and ``max_ms``.
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"p50_ms": None, "p99_ms": None, "max_ms": None}
    p50, p99 = np.percentile(v, [50.0, 99.0])
    return {"p50_ms": float(p50) * 1e3, "p99_ms": float(p99) * 1e3,
            "max_ms": float(v.max()) * 1e3}


@dataclass
class TimingRecord:
    """Per-cycle timing of one rig run (module docstring).

    Parameters
    ----------
    n_cycles : int
        Cycles of the scenario.
    nodes : list of int
        The node numbers.
    """

    n_cycles: int
    nodes: list[int]

    def __post_init__(self) -> None:
        n, m = self.n_cycles, len(self.nodes)
        self.release_s = np.full(n, np.nan)  # monotonic time of each SYNC's release
        self.lateness_s = np.full(n, np.nan)
        self.arrival_s = np.full((n, m), np.nan)  # STATUS arrival, monotonic
        self.bus_bits = np.zeros(n)  # bits on the wire per cycle (coordinator's view)
        self.frames = np.zeros(n, dtype=np.int64)  # frames on the wire per cycle
        self.expected = np.zeros((n, m), dtype=bool)  # a STATUS was due (node live)
        self.cycles_run = 0
        self._col = {node: j for j, node in enumerate(self.nodes)}

    def released(self, k: int, t_mono: float, deadline: float | None) -> None:
        """SYNC ``k`` left at ``t_mono`` (deadline None at speed 0).

        Parameters
        ----------
        k : int
            The cycle, 0-based, below ``n_cycles``.
        t_mono : float
            When SYNC left, monotonic clock, s.
        deadline : float | None
            When it was due, monotonic clock, s; None at speed 0.
        """
        self.release_s[k] = t_mono
        if deadline is not None:
            self.lateness_s[k] = t_mono - deadline
        self.cycles_run = max(self.cycles_run, k + 1)

    def expect(self, k: int, node: int) -> None:
        """A STATUS of ``node`` is due for cycle ``k``.

        Parameters
        ----------
        k : int
            The cycle, 0-based, below ``n_cycles``.
        node : int
            The node, one of ``nodes``.
        """
        self.expected[k, self._col[node]] = True

    def status(self, k: int, node: int, t_mono: float) -> None:
        """The STATUS of ``node`` for cycle ``k`` arrived at ``t_mono`` (first wins).

        Parameters
        ----------
        k : int
            The cycle the STATUS answers, 0-based (one outside the record is ignored).
        node : int
            The node (one not in ``nodes`` is ignored).
        t_mono : float
            When it arrived, monotonic clock, s.
        """
        if 0 <= k < self.n_cycles and node in self._col:
            j = self._col[node]
            if math.isnan(self.arrival_s[k, j]):
                self.arrival_s[k, j] = t_mono

    def has_status(self, k: int, node: int) -> bool:
        """Whether the STATUS of ``node`` for cycle ``k`` arrived.

        Parameters
        ----------
        k : int
            The cycle, 0-based, below ``n_cycles``.
        node : int
            The node, one of ``nodes``.

        Returns
        -------
        bool
            Whether it arrived.
        """
        return not math.isnan(self.arrival_s[k, self._col[node]])

    @classmethod
    def load(cls, path: str | Path) -> TimingRecord:
        """Read the record a coordinator process saved (``timing.npz``).

        Parameters
        ----------
        path : str | Path
            The ``.npz`` file :meth:`save` wrote.

        Returns
        -------
        TimingRecord
            The record.
        """
        with np.load(path) as z:
            rec = cls(int(z["release_s"].size), [int(n) for n in z["nodes"]])
            rec.release_s = z["release_s"].copy()
            rec.lateness_s = z["lateness_s"].copy()
            rec.arrival_s = z["arrival_s"].copy()
            rec.bus_bits = z["bus_bits"].copy()
            rec.frames = z["frames"].copy()
            rec.expected = z["expected"].copy()
            rec.cycles_run = int(z["cycles_run"])
        return rec

    def save(self, path: str | Path) -> None:
        """Save the record for :meth:`load` (``.npz``).

        Parameters
        ----------
        path : str | Path
            The file to write (numpy adds ``.npz`` when the name lacks it).
        """
        np.savez(path, release_s=self.release_s, lateness_s=self.lateness_s,
                 arrival_s=self.arrival_s, bus_bits=self.bus_bits, expected=self.expected,
                 frames=self.frames,
                 cycles_run=np.int64(self.cycles_run), nodes=np.asarray(self.nodes))

    # -- derived -------------------------------------------------------------------------
    def latency_s(self) -> np.ndarray:
        """``(n_cycles, nodes)`` SYNC-to-STATUS latency, s (NaN: none)."""
        return self.arrival_s - self.release_s[:, None]

    def misses(self) -> np.ndarray:
        """``(n_cycles, nodes)``: a due STATUS arrived after the next SYNC, or never."""
        nxt = np.append(self.release_s[1:], np.nan)[:, None]
        arrived = np.isfinite(self.arrival_s)
        late = arrived & np.isfinite(nxt) & (self.arrival_s > nxt)
        return self.expected & (~arrived | late)

    def lost(self) -> np.ndarray:
        """``(n_cycles, nodes)``: a due STATUS never arrived."""
        return self.expected & ~np.isfinite(self.arrival_s)

    def summary(self, *, period_s: float, bitrate: float, sync_lost: int = 0) -> dict[str, Any]:
        """The figures of ``summary.json``: percentiles in ms, counts.

        Parameters
        ----------
        period_s : float
            The control period, s (for the bus load).
        bitrate : float
            The bus's bit rate, bit/s (for the bus load).
        sync_lost : int
            SYNC frames the nodes found missing (gaps in the SYNC counter).
        """
        k = self.cycles_run
        lat = self.latency_s()[:k]
        per_node = {
            str(node): {
                **percentiles(lat[:, j]),
                "deadline_misses": int(self.misses()[:k, j].sum()),
                "status_lost": int(self.lost()[:k, j].sum()),
            }
            for j, node in enumerate(self.nodes)
        }
        load = self.bus_bits[:k] / (bitrate * period_s) * 100.0
        return {
            "cycles": int(k),
            "sync_lateness": percentiles(self.lateness_s[:k]),
            "node_latency": percentiles(lat.ravel()),
            "nodes": per_node,
            "deadline_misses": int(self.misses()[:k].sum()),
            "frames_lost": int(self.lost()[:k].sum()) + int(sync_lost),
            "status_lost": int(self.lost()[:k].sum()),
            "sync_lost": int(sync_lost),
            "frames": int(self.frames[:k].sum()),
            "bus_load_pct_mean": float(load.mean()) if k else 0.0,
            "bus_load_pct_max": float(load.max()) if k else 0.0,
        }

    def columns(self) -> dict[str, np.ndarray]:
        """The full record as columns (cycle, release, lateness, per node latency, miss,
        lost)."""
        k = self.cycles_run
        t0 = self.release_s[0] if k else 0.0
        cols: dict[str, np.ndarray] = {
            "cycle": np.arange(k, dtype=np.int64),
            "release_s": self.release_s[:k] - t0,
            "sync_lateness_s": self.lateness_s[:k],
            "bus_bits": self.bus_bits[:k],
            "frames": self.frames[:k],
        }
        lat, miss, lost = self.latency_s(), self.misses(), self.lost()
        for j, node in enumerate(self.nodes):
            cols[f"latency{node}_s"] = lat[:k, j]
            cols[f"miss{node}"] = miss[:k, j]
            cols[f"lost{node}"] = lost[:k, j]
            cols[f"due{node}"] = self.expected[:k, j]
        return cols

    def write_parquet(self, path: str | Path) -> None:
        """Write :meth:`columns` as a Parquet file (pyarrow).

        Parameters
        ----------
        path : str | Path
            The file to write.
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.table(self.columns()), str(path))
