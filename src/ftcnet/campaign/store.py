"""The results of a campaign: a Parquet dataset of one row per run, written in batches.

:class:`CampaignStore` writes a campaign folder (``campaign.toml``, ``manifest.json``,
``runs/part-*.parquet``, one file per batch of finished runs) through
:mod:`ftcnet.atomic`, so a killed campaign leaves whole batch files only. A run's row is
keyed by :func:`ftcnet.campaign.spec.run_key`; :func:`read_runs` keeps one row per key
(with ``keys``, only those: what the report uses), and :func:`stored_keys` is what
``--resume`` skips. A resume is refused when the folder was written by another ftcnet
version or from another spec text. The schema is fixed (:data:`SCHEMA`, with
:data:`WINDOW_TYPE` and :data:`FAULT_TYPE`), the same for every batch. Layout, batches,
columns and why: docs/design.md §14.4.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
import uuid
from collections.abc import Collection, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from ftcnet.atomic import atomic_with, atomic_write
from ftcnet.errors import InputError

__all__ = [
    "FAULT_TYPE",
    "SCHEMA",
    "WINDOW_TYPE",
    "CampaignStore",
    "read_runs",
    "stored_keys",
]

WINDOW_TYPE = pa.struct([
    ("name", pa.string()),
    ("start_s", pa.float64()),
    ("end_s", pa.float64()),
    ("J_mm", pa.float64()),
    ("max_deviation_mm", pa.float64()),
    ("above_delta_s", pa.float64()),
])

FAULT_TYPE = pa.struct([
    ("index", pa.int64()),
    ("kind", pa.string()),
    ("actuator", pa.int64()),
    ("onset_s", pa.float64()),
    ("end_s", pa.float64()),
    ("resistance_ohm", pa.float64()),
    ("gamma", pa.float64()),
    ("direction", pa.int64()),
    ("viscous_factor", pa.float64()),
    ("fault_class", pa.string()),
    ("detected", pa.bool_()),
    ("detected_s", pa.float64()),
    ("delay_s", pa.float64()),
    ("detected_by", pa.string()),
    ("diagnosed_s", pa.float64()),
    ("isolated_node", pa.int64()),
    ("isolation_correct", pa.bool_()),
    ("isolated_s", pa.float64()),
    ("isolation_delay_s", pa.float64()),
    ("isolated_by", pa.string()),
    ("classified_as", pa.string()),
    ("classification_correct", pa.bool_()),
    ("classified_s", pa.float64()),
    ("classified_by", pa.string()),
    ("resync_s", pa.float64()),
    ("wrong_isolations", pa.int64()),
])

#: One row per run (docs/design.md §14.4 lists what each column means).
SCHEMA = pa.schema([
    ("key", pa.string()),
    ("baseline_key", pa.string()),
    ("case", pa.string()),
    ("index", pa.int64()),
    ("point", pa.int64()),
    ("replicate", pa.int64()),
    ("ftcnet_version", pa.string()),
    ("params", pa.string()),
    ("scenario", pa.string()),
    ("seed", pa.int64()),
    ("strategy", pa.string()),
    ("repeat", pa.string()),
    ("delta_mm", pa.float64()),
    ("reference_kind", pa.string()),
    ("duration_s", pa.float64()),
    ("n_faults", pa.int64()),
    ("fault_kinds", pa.string()),
    ("first_onset_s", pa.float64()),
    ("ok", pa.bool_()),
    ("error_class", pa.string()),
    ("error_message", pa.string()),
    ("wall_s", pa.float64()),
    ("simulated_s", pa.float64()),
    ("J_mm", pa.float64()),
    ("max_deviation_mm", pa.float64()),
    ("above_delta_s", pa.float64()),
    ("above_delta_frac", pa.float64()),
    ("above_delta_after_onset_s", pa.float64()),
    ("max_deviation_after_onset_mm", pa.float64()),
    ("detections", pa.int64()),
    ("false_detections", pa.int64()),
    ("exposure_s", pa.float64()),
    # the run's bus statistics (ftcnet.sim.result.BusSummary), one column each
    ("bus_frames", pa.int64()),
    ("bus_dropped", pa.int64()),
    ("bus_crc_errors", pa.int64()),
    ("bus_overruns", pa.int64()),
    ("bus_load_pct_mean", pa.float64()),
    ("bus_load_pct_max", pa.float64()),
    # SecOC's accepted and rejected frames by reason (None without [bus.secoc])
    ("bus_security", pa.map_(pa.string(), pa.int64())),
    ("tracking_iae_mm_s", pa.list_(pa.float64())),
    ("windows", pa.list_(WINDOW_TYPE)),
    ("faults", pa.list_(FAULT_TYPE)),
])

_RUNS = "runs"


class CampaignStore:
    """A campaign folder: its spec, manifest and batches of rows.

    Parameters
    ----------
    folder : str or os.PathLike
        The campaign folder (created by :meth:`open`).
    """

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.folder = Path(folder)
        self.runs = self.folder / _RUNS

    def check(self, name: str, spec_text: str, *, resume: bool) -> None:
        """Check that :meth:`open` would accept the folder, without writing anything.

        Parameters
        ----------
        name : str
            The campaign's name.
        spec_text : str
            The spec file's text.
        resume : bool
            Add to the results already in the folder.

        Raises
        ------
        InputError
            As :meth:`open`.
        """
        from ftcnet import __version__

        f = self.folder
        if f.exists() and not f.is_dir():
            raise InputError(f"--out {f}: exists and is not a folder")
        manifest = f / "manifest.json"
        spec_sha = hashlib.sha256(spec_text.encode()).hexdigest()
        # a folder whose campaign stored no row yet (it could not reach its cluster,
        # say) is taken as new
        has_rows = self.runs.is_dir() and any(self.runs.glob("part-*.parquet"))
        if f.is_dir() and any(f.iterdir()) and (has_rows or not manifest.is_file()):
            if not manifest.is_file():
                raise InputError(f"--out {f}: exists, is not empty and holds no campaign")
            old = self.manifest()
            if not resume:
                raise InputError(
                    f"--out {f}: holds the results of campaign {old.get('name')!r}; "
                    "use --resume to add the missing runs, or another folder"
                )
            if old.get("name") != name:
                raise InputError(
                    f"--out {f}: holds campaign {old.get('name')!r}, not {name!r}: "
                    "resume it with its own spec"
                )
            if old.get("ftcnet_version") != __version__:
                raise InputError(
                    f"--out {f}: written by ftcnet {old.get('ftcnet_version')}, this is "
                    f"{__version__}: its runs are not this version's; use another folder"
                )
            if old.get("spec_sha256") != spec_sha:
                raise InputError(
                    f"--out {f}: written from another text of spec {name!r} (sha256 "
                    f"{str(old.get('spec_sha256'))[:12]}, this one {spec_sha[:12]}): resume "
                    "it with the spec it was run from, or use another folder"
                )

    def open(self, name: str, spec_text: str, keys: Sequence[str], *, resume: bool) -> None:
        """Create the folder, or check it for a resumed campaign; write spec and manifest.

        Parameters
        ----------
        name : str
            The campaign's name.
        spec_text : str
            The spec file's text (kept as ``campaign.toml``; its SHA-256 in the manifest).
        keys : sequence of str
            The plan's run keys, in plan order (kept in the manifest).
        resume : bool
            Add to the results already in the folder.

        Raises
        ------
        InputError
            The folder holds another campaign's results (a different name), results of
            another ftcnet version or spec text, holds results and ``resume`` is False,
            is not a folder, or is a non-empty folder of something else.
        """
        from ftcnet import __version__

        self.check(name, spec_text, resume=resume)
        f = self.folder
        manifest = f / "manifest.json"
        spec_sha = hashlib.sha256(spec_text.encode()).hexdigest()
        self.runs.mkdir(parents=True, exist_ok=True)
        with atomic_write(f / "campaign.toml") as fh:
            fh.write(spec_text)
        with atomic_write(manifest) as fh:
            json.dump({"name": name, "ftcnet_version": __version__, "spec_sha256": spec_sha,
                       "planned": len(keys), "keys": list(keys)}, fh, indent=1)
            fh.write("\n")

    def write_batch(self, rows: Iterable[Mapping[str, Any]]) -> Path | None:
        """Write one batch of rows as a new Parquet file (atomically); None if empty.

        Parameters
        ----------
        rows : Iterable[Mapping[str, Any]]
            Rows of :data:`SCHEMA`.

        Returns
        -------
        Path | None
            The file written.
        """
        rows = list(rows)
        if not rows:
            return None
        table = pa.Table.from_pylist(rows, schema=SCHEMA)
        name = f"part-{time.time_ns():020d}-{uuid.uuid4().hex[:8]}.parquet"
        path = self.runs / name
        atomic_with(path, lambda tmp: pq.write_table(table, tmp))
        return path

    def manifest(self) -> dict[str, Any]:
        """The manifest (campaign name, ftcnet version, spec SHA-256, the plan's keys).

        Raises
        ------
        InputError
            No manifest, or one that is not a JSON object.
        """
        p = self.folder / "manifest.json"
        if not p.is_file():
            raise InputError(f"{self.folder}: not a campaign folder (no manifest.json)")
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InputError(f"{p}: not a campaign manifest: {exc}") from None
        if not isinstance(data, dict):
            raise InputError(f"{p}: not a campaign manifest: not a JSON object")
        return data


def _parts(folder: Path) -> list[Path]:
    runs = folder / _RUNS
    if not runs.is_dir():
        raise InputError(f"{folder}: not a campaign folder (no {_RUNS}/)")
    # temporary files of an interrupted write start with a dot: never read
    return sorted(p for p in runs.glob("part-*.parquet") if not p.name.startswith("."))


def read_runs(
    folder: str | os.PathLike[str], keys: Collection[str] | None = None
) -> pa.Table:
    """The stored runs of a campaign folder, one row per key (in write order).

    Parameters
    ----------
    folder : str or os.PathLike
        The campaign folder.
    keys : collection of str, optional
        Read only the rows of these keys (the plan's: ``manifest()["keys"]``); all if None.
    """
    parts = _parts(Path(folder))
    if not parts:
        return SCHEMA.empty_table()
    table = pa.concat_tables([pq.read_table(p, schema=SCHEMA) for p in parts])
    stored = table.column("key").to_pylist()
    wanted = None if keys is None else set(keys)
    seen: set[str] = set()
    keep = []
    for i, k in enumerate(stored):
        if k not in seen and (wanted is None or k in wanted):
            seen.add(k)
            keep.append(i)
    if len(keep) == len(stored):
        return table
    return table.take(pa.array(keep, type=pa.int64()))


def stored_keys(folder: str | os.PathLike[str]) -> set[str]:
    """The keys of the runs stored in a campaign folder (what ``--resume`` skips).

    Parameters
    ----------
    folder : str | os.PathLike[str]
        The campaign folder.

    Returns
    -------
    set[str]
        The stored keys.
    """
    parts = _parts(Path(folder))
    out: set[str] = set()
    for p in parts:
        out.update(pq.read_table(p, columns=["key"]).column("key").to_pylist())
    return out
