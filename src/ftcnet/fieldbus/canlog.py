"""CAN logs (BLF, ASC, MF4) through python-can's writers, and decoded traces.

:class:`CanLogWriter` is a bus listener (``bus.add_listener(writer)``) that writes every
frame on the wire to a Vector BLF or ASC file, or an ASAM MDF 4 file (MF4, through
python-can's writer and asammdf: the ``mf4`` extra), with its simulation timestamp,
under a temporary name renamed on :meth:`CanLogWriter.close` (docs/design.md §12).
:func:`read_log` reads any of them back as :class:`~ftcnet.fieldbus.frame.Frame`
objects; :func:`read_log_report` also says what it could not read (:class:`LogDamage`).
:func:`decode_frames` turns frames into rows of decoded signals (:class:`DecodedRow`),
:func:`e2e_faults` lists the frames whose E2E alive counter repeats or skips, and
:func:`write_decoded_trace` writes the rows as Parquet or CSV (one row per signal:
time, id, message, node, signal, value, and the enum name for enumerated signals).
Times, resolution and headers: docs/design.md §5.1 and §16; damage: §19.3.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import itertools
import os
import re
import struct
import sys
import time
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from enum import IntEnum
from pathlib import Path
from types import TracebackType
from typing import Any

import can
from can.io import blf as _blf
from can.io.asc import ASC_MESSAGE_REGEX
from can.io.blf import BLFParseError

from ftcnet.atomic import atomic_path, atomic_write
from ftcnet.errors import CodecError, ConfigurationError
from ftcnet.fieldbus.codec import Codec
from ftcnet.fieldbus.database import DBC_PATH
from ftcnet.fieldbus.e2e import E2EReceiver, E2EStatus
from ftcnet.fieldbus.frame import Frame
from ftcnet.fieldbus.pycan import frame_from_message, message_from_frame

__all__ = [
    "LOG_SUFFIXES",
    "CanLogWriter",
    "DecodedRow",
    "LogDamage",
    "LogRead",
    "decode_frames",
    "e2e_faults",
    "read_log",
    "read_log_report",
    "write_decoded_trace",
]

#: Log formats by file suffix.
LOG_SUFFIXES: tuple[str, ...] = (".blf", ".asc", ".mf4")
TRACE_SUFFIXES: tuple[str, ...] = (".parquet", ".csv")


def _suffix(path: Path, allowed: tuple[str, ...], what: str) -> str:
    s = path.suffix.lower()
    if s not in allowed:
        raise ConfigurationError(f"{what} file must end in one of {allowed}, got {str(path)!r}")
    return s


class _ASCWriter(can.ASCWriter):
    """python-can's ASC writer with the header date and the trigger block's date both
    the log's absolute start (python-can writes the wall-clock time of opening the file
    in the first and the first frame's timestamp, here 0 s of simulated time, in the
    second: 1970)."""

    def __init__(self, file: Path, channel: int, start: datetime) -> None:
        self._start = start
        super().__init__(file, channel=channel)

    def _format_header_datetime(self, dt: datetime) -> str:
        return super()._format_header_datetime(self._start)


def _mf4_writer(file: Path, start: datetime, database: Path | None) -> Any:
    """python-can's MF4 writer (asammdf) with the measurement's start at ``start`` and
    the frames' times as given (simulated seconds from it).

    python-can's writer takes the wall-clock time of opening the file as the start and
    subtracts it from every timestamp: simulated times would come out near -1.8e9 s.
    Here the header's start is the run's start and nothing is subtracted.
    """
    try:
        from can.io.mf4 import MF4Writer
    except ImportError as exc:  # pragma: no cover - python-can always ships the module
        raise ConfigurationError(f"MF4 logs need python-can's MF4 writer: {exc}") from None
    try:
        writer = MF4Writer(file, database=database)
    except NotImplementedError:
        raise ConfigurationError(
            "an MF4 CAN log needs asammdf: pip install 'ftcnet[mf4]'"
        ) from None
    # the writer's own start (private attributes of python-can 4.x: the header is
    # asammdf's public MDF4.header)
    writer._mdf.header.start_time = start
    writer._start_time = 0.0
    writer.last_timestamp = 0.0
    return writer


class CanLogWriter:
    """Write frames to a BLF, ASC or MF4 file (by the file's suffix) with their timestamps.

    Parameters
    ----------
    path : str | os.PathLike[str]
        Target file, ``.blf``, ``.asc`` or ``.mf4``.
    channel : int
        CAN channel number written in the log (1-based as in CANalyzer).
    start_unix_s : float | None
        The absolute time of simulated time 0 (UNIX seconds, default now): the date in
        the ASC header and its trigger block, the MF4 measurement's start. The frames'
        times in the file stay the simulated seconds. BLF keeps the UNIX epoch as its
        start: python-can's BLF reader adds the header's start to every object's time
        in float64, which at today's epoch would cost the file's nanosecond resolution.
    database : str | os.PathLike[str] | None
        A DBC to attach to an MF4 log (default the shipped ``ftcnet.dbc``), so that
        asammdf decodes it with no other file.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        channel: int = 1,
        start_unix_s: float | None = None,
        database: str | os.PathLike[str] | None = None,
    ) -> None:
        self.path = Path(path)
        self._fmt = _suffix(self.path, LOG_SUFFIXES, "CAN log")
        self._channel = channel - 1
        self._blf = self._fmt == ".blf"
        start = datetime.fromtimestamp(
            time.time() if start_unix_s is None else float(start_unix_s), tz=UTC
        )
        self.start = start
        # the temporary file of ftcnet.atomic: renamed over path on close(), removed
        # if the writer is abandoned with an exception
        self._stack = contextlib.ExitStack()
        self._tmp = self._stack.enter_context(atomic_path(self.path, suffix=self._fmt))
        writer: can.io.generic.MessageWriter
        try:
            if self._blf:
                writer = can.BLFWriter(self._tmp, channel=channel)
            elif self._fmt == ".mf4":
                writer = _mf4_writer(self._tmp, start, Path(database) if database else DBC_PATH)
            else:
                # python-can writes the header's date in local time: so do we
                writer = _ASCWriter(self._tmp, channel, start.astimezone())
        except BaseException:
            self._stack.__exit__(*sys.exc_info())  # removes the temporary file
            raise
        if self._fmt != ".mf4":  # MF4 has no event records in python-can's writer
            writer.log_event("ftcnet simulation log: times are simulated seconds", 0.0)
        self._writer = writer
        self.frames = 0
        self._closed = False

    def write(self, frame: Frame) -> None:
        """Log one frame.

        Parameters
        ----------
        frame : Frame
            The frame, its timestamp in s.
        """
        msg = message_from_frame(frame)
        msg.channel = self._channel
        if self._blf:  # BLF truncates to integer ns: shift by half a ns to round
            msg.timestamp = frame.timestamp + 0.5e-9
        self._writer.on_message_received(msg)
        self.frames += 1

    def __call__(self, frame: Frame, sender: str = "") -> None:
        """Bus-listener form of :meth:`write` (the sender is not logged)."""
        self.write(frame)

    def close(self) -> None:
        """Finish the file and move it to its final name."""
        if self._closed:
            return
        self._closed = True
        self._writer.stop()
        self._stack.close()  # fsync and rename over path

    def __enter__(self) -> CanLogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        elif not self._closed:  # do not leave a half-written log behind
            self._closed = True
            self._writer.stop()
            self._stack.__exit__(exc_type, exc, tb)  # removes the temporary file


#: How many damaged lines a :class:`LogDamage` quotes (all are counted).
MAX_QUOTED = 20


@dataclass(frozen=True)
class LogDamage:
    """What a log reader could not read.

    Attributes
    ----------
    unparsed : int
        Lines (ASC) the reader could not parse, counted; they are skipped.
    examples : tuple[tuple[int, str], ...]
        The first :data:`MAX_QUOTED` of them: (1-based line number, why).
    truncated : str or None
        Why the file ends mid-record (no final newline, no ``End TriggerBlock``),
        or None.
    out_of_order : int
        Frames stamped earlier than the frame before them (a log is written in wire
        order, so a time that goes back is a damaged time stamp).
    """

    unparsed: int = 0
    examples: tuple[tuple[int, str], ...] = ()
    truncated: str | None = None
    out_of_order: int = 0

    @property
    def clean(self) -> bool:
        """Nothing unread, not truncated, every frame's time at or after the last."""
        return self.unparsed == 0 and self.truncated is None and self.out_of_order == 0


@dataclass(frozen=True)
class LogRead:
    """The frames of a log and what the reader could not read."""

    frames: list[Frame]
    damage: LogDamage


def read_log(path: str | os.PathLike[str]) -> list[Frame]:
    """Read a BLF or ASC log as frames (error, remote and extended frames skipped).

    Damaged ASC lines are skipped; :func:`read_log_report` counts them.

    Parameters
    ----------
    path : str | os.PathLike[str]
        A ``.blf``, ``.asc`` or ``.mf4`` log file.

    Returns
    -------
    list[Frame]
        The frames, in the log's order.

    Raises
    ------
    ConfigurationError
        As :func:`read_log_report`.
    """
    return read_log_report(path).frames


def read_log_report(path: str | os.PathLike[str]) -> LogRead:
    """Read a BLF or ASC log: its frames and what could not be read.

    Parameters
    ----------
    path : str | os.PathLike[str]
        A ``.blf``, ``.asc`` or ``.mf4`` log file.

    Returns
    -------
    LogRead
        The frames (error, remote and extended frames skipped) and the damage found.

    Raises
    ------
    ConfigurationError
        Not a file, a BLF cut short (its header declares more bytes), a BLF whose
        object structure is damaged (a container that does not decompress, an object
        size beyond the data, fewer objects than its header declares), or content
        python-can cannot read.
    """
    p = Path(path)
    suffix = _suffix(p, LOG_SUFFIXES, "CAN log")
    if not p.is_file():
        raise ConfigurationError(f"CAN log {str(p)!r} must be an existing file")
    damage = LogDamage()
    try:
        if suffix == ".mf4":
            reader: Any = _mf4_reader(p)
        elif suffix == ".asc":
            text, damage = _screen_asc(p)
            reader = can.ASCReader(io.StringIO(text))
        else:
            raw = p.read_bytes()
            _check_blf(p, raw)
            reader = can.BLFReader(io.BytesIO(raw))
        frames = [f for f in map(frame_from_message, reader) if f is not None]
    except (
        ValueError, OSError, KeyError, IndexError, zlib.error, struct.error, BLFParseError
    ) as exc:
        # zlib.error: a damaged compressed BLF container; struct.error: a truncated or
        # random BLF object header; BLFParseError: not a BLF file (python-can raises
        # all three unwrapped)
        raise ConfigurationError(
            f"CAN log {str(p)!r} cannot be read: {type(exc).__name__}: {exc}"
        ) from exc
    back = sum(1 for a, b in itertools.pairwise(frames) if b.timestamp < a.timestamp)
    if back:
        damage = dataclasses.replace(damage, out_of_order=back)
    return LogRead(frames, damage)


# --- ASC: python-can skips every line it cannot parse without a word (its reader's
# loop continues on them), so the lines are screened first. A line is a header line,
# an event (a time stamp and text), or a frame python-can reads; a frame line must be
# complete (its DLC's data bytes present) to pass. What is neither is counted and
# left out; the rest goes to python-can's reader, which then parses every line it
# gets. --------------------------------------------------------------------------------

_ASC_HEADER = re.compile(
    r"(date\s|base\s|(no\s+)?internal\s+events\s+logged|begin\s+triggerblock|"
    r"end\s+triggerblock|//)",
    re.IGNORECASE,
)
_ASC_CLASSIC = re.compile(
    r"\d+\.\d+\s+\d+\s+[0-9A-F]{1,8}x?\s+(Rx|Tx)\s+"
    r"(d\s+(?P<dlc>[0-9A-F])(?P<data>(\s+[0-9A-F]{2})*)(\s+\D.*)?|r(\s.*)?)",
    re.ASCII | re.IGNORECASE,
)
_ASC_ERROR_OR_FD = re.compile(r"\d+\.\d+\s+(\d+\s+ErrorFrame|CANFD\s)", re.IGNORECASE)
#: A frame line with one bad field (channel, id, direction): not an event
_ASC_FRAMEISH = re.compile(r"\S+\s+\S+\s+\S+\s+\S{2}\s+[dr]\s+[0-9A-F]\b", re.IGNORECASE)
_ASC_EVENT = re.compile(r"\d+\.\d+\s+(?!\d+\s)\S")  # a time, then no channel number
_ASC_BASE_DEC = re.compile(r"base\s+dec", re.IGNORECASE)


def _screen_asc(p: Path) -> tuple[str, LogDamage]:
    raw = p.read_bytes()
    text = raw.decode("utf-8", errors="replace")
    lines = text.splitlines()
    kept: list[str] = []
    bad = 0
    examples: list[tuple[int, str]] = []
    in_block = ended = False
    decimal = False
    last = ""

    def reject(number: int, why: str) -> None:
        nonlocal bad
        bad += 1
        if len(examples) < MAX_QUOTED:
            examples.append((number, why))

    for number, line_raw in enumerate(lines, start=1):
        line = line_raw.strip()
        if not line:
            continue
        last = line
        if "\ufffd" in line:
            reject(number, "not text (bytes that are not UTF-8)")
            continue
        if _ASC_HEADER.match(line):
            low = line.lower()
            if low.startswith("begin"):
                in_block = True
            elif low.startswith("end"):
                ended = True
            decimal = decimal or bool(_ASC_BASE_DEC.match(line))
            kept.append(line)
            continue
        if ASC_MESSAGE_REGEX.match(line):  # python-can takes it as a frame
            if decimal or _ASC_ERROR_OR_FD.match(line):
                kept.append(line)  # decimal bases and FD lines: python-can's checks only
                continue
            m = _ASC_CLASSIC.fullmatch(line)
            if m is None:
                reject(number, f"not a CAN frame line: {line[:60]!r}")
                continue
            if m.group("dlc") is not None:
                dlc = int(m.group("dlc"), 16)
                have = len(m.group("data").split())
                if dlc > 8 or have < dlc:
                    reject(number, f"DLC {dlc} with {have} data bytes: {line[:60]!r}")
                    continue
            kept.append(line)
            continue
        if _ASC_FRAMEISH.match(line):
            reject(number, f"a CAN frame line with a bad field: {line[:60]!r}")
            continue
        if _ASC_EVENT.match(line):
            kept.append(line)
            continue
        reject(number, f"not a line of an ASC log: {line[:60]!r}")
    truncated = None
    if raw and not raw.endswith(b"\n"):
        truncated = f"the last line ({len(lines)}) has no line end"
    elif in_block and not ended:
        truncated = f"no End TriggerBlock after the last line ({last[:60]!r})"
    elif in_block and not last.lower().startswith("end"):
        truncated = f"lines after End TriggerBlock ({last[:60]!r})"
    return "\n".join(kept) + "\n", LogDamage(bad, tuple(examples), truncated)


# --- BLF: python-can stops quietly where an object's size points beyond the data it
# has (it takes the object to continue in a next container that never comes), so a
# corrupted size passes as a shorter log. The object structure is walked first: the
# outer objects (log containers) by their sizes, their decompressed contents by the
# inner objects' sizes, which must end exactly at the end of the data, and the count
# against the file header's. Only the framing is checked here; python-can parses the
# contents. -------------------------------------------------------------------------


def _check_blf(p: Path, raw: bytes) -> None:
    name = repr(str(p))
    head = _blf.FILE_HEADER_STRUCT
    if len(raw) < head.size or raw[:4] != b"LOGG":
        raise BLFParseError("unexpected file format")
    header = head.unpack_from(raw, 0)
    header_size, declared, object_count = header[1], header[10], header[12]
    # python-can stops quietly at the end of the data: a BLF cut short (an interrupted
    # copy) would pass as a shorter log. Its header records the size of the whole file.
    if declared > len(raw):
        raise ConfigurationError(
            f"CAN log {name} is truncated: its header declares {declared} bytes, "
            f"the file has {len(raw)}"
        )
    base = _blf.OBJ_HEADER_BASE_STRUCT
    container = _blf.LOG_CONTAINER_STRUCT
    chunks: list[bytes] = []
    pos = header_size
    outer = 0
    while pos < len(raw):
        if len(raw) - pos < base.size:
            raise ConfigurationError(
                f"CAN log {name} is damaged: {len(raw) - pos} bytes after the last "
                "container, less than an object header"
            )
        sig, _, _, size, kind = base.unpack_from(raw, pos)
        if sig != b"LOBJ" or size < base.size or pos + size > len(raw):
            raise ConfigurationError(
                f"CAN log {name} is damaged: container {outer} at byte {pos} "
                f"(signature {sig!r}, size {size}) does not fit the file ({len(raw)} bytes)"
            )
        if kind == _blf.LOG_CONTAINER:
            body = raw[pos + base.size : pos + size]
            method, declared_size = container.unpack_from(body)
            data = body[container.size :]
            if method == _blf.ZLIB_DEFLATE:
                # a decompressobj, not zlib.decompress, which ignores what follows the
                # end of the stream: a container size grown by a bit flip would
                # swallow the next containers without a word
                z = zlib.decompressobj()
                data = z.decompress(data)
                if not z.eof or z.unused_data.strip(b"\x00"):
                    raise ConfigurationError(
                        f"CAN log {name} is damaged: container {outer} at byte {pos} "
                        f"(size {size}) does not hold exactly one compressed stream"
                    )
            elif method != _blf.NO_COMPRESSION:
                raise ConfigurationError(
                    f"CAN log {name} is damaged: container {outer} has compression "
                    f"method {method}"
                )
            if len(data) != declared_size:
                raise ConfigurationError(
                    f"CAN log {name} is damaged: container {outer} at byte {pos} holds "
                    f"{len(data)} bytes of log data, its header declares {declared_size}"
                )
            chunks.append(data)
        pos += size + size % 4  # python-can's reader skips size % 4 padding bytes
        outer += 1
    inner = b"".join(chunks)
    pos = count = 0
    while pos < len(inner):
        at = inner.find(b"LOBJ", pos, pos + 8)  # up to 7 padding bytes, as python-can
        if at < 0:
            if not inner[pos:].strip(b"\x00"):
                break  # trailing padding
            raise ConfigurationError(
                f"CAN log {name} is damaged: no object at byte {pos} of the log data "
                f"after object {count}"
            )
        size = base.unpack_from(inner, at)[3] if at + base.size <= len(inner) else 0
        if size < base.size or at + size > len(inner):
            raise ConfigurationError(
                f"CAN log {name} is damaged: object {count} at byte {at} of the log data "
                f"declares {size} bytes, {len(inner) - at} are left"
            )
        pos = at + size
        count += 1
    if count != object_count:
        raise ConfigurationError(
            f"CAN log {name} is damaged: its header declares {object_count} objects, "
            f"the file holds {count}"
        )


def _mf4_reader(p: Path) -> Any:
    """python-can's MF4 reader giving the times from the measurement's start.

    python-can adds the header's absolute start to every frame's time (in float64: at
    today's epoch, a resolution of 0.24 us); the times ftcnet writes are the simulated
    seconds from that start, read back exactly by not adding it (python-can 4.x keeps
    it in ``_start_timestamp`` and reads it when iterating).
    """
    try:
        from can.io.mf4 import MF4Reader

        reader = MF4Reader(p)
    except NotImplementedError:
        raise ConfigurationError(
            f"CAN log {str(p)!r}: reading MF4 needs asammdf: pip install 'ftcnet[mf4]'"
        ) from None
    reader._start_timestamp = 0.0
    return reader


@dataclass(frozen=True)
class DecodedRow:
    """One decoded signal of one frame."""

    t_s: float
    arbitration_id: int
    message: str
    node: int | None
    signal: str
    value: float
    text: str


def decode_frames(
    frames: Iterable[Frame], codec: Codec | None = None
) -> tuple[list[tuple[Frame, str, dict[str, Any]]], list[tuple[Frame, str]]]:
    """Decode frames; return (decoded, rejected).

    ``decoded`` holds (frame, DBC message name, signals); ``rejected`` holds
    (frame, reason) for frames the codec refuses (unknown id, bad length, bad CRC,
    out of range).

    Parameters
    ----------
    frames : Iterable[Frame]
        The frames.
    codec : Codec | None, optional
        The codec; None (the default) is that of the package's DBC.

    Returns
    -------
    tuple[list[tuple[Frame, str, dict[str, Any]]], list[tuple[Frame, str]]]
        ``(decoded, rejected)``, each in the order of ``frames``.
    """
    codec = codec or Codec()
    ok: list[tuple[Frame, str, dict[str, Any]]] = []
    bad: list[tuple[Frame, str]] = []
    for f in frames:
        try:
            d = codec.decode(f)
        except CodecError as exc:
            bad.append((f, str(exc)))
            continue
        ok.append((f, codec.decode_name(f), d.signals))
    return ok, bad


def e2e_faults(frames: Iterable[Frame], codec: Codec | None = None) -> list[tuple[Frame, str]]:
    """The frames of E2E-protected messages whose alive counter fails the check.

    The frames are checked in order, per sender (arbitration id), as a receiver
    would (:class:`~ftcnet.fieldbus.e2e.E2EReceiver`): a counter that repeats the
    previous one, or skips values (frames missing between two of one sender). Pass
    frames the codec accepted (:func:`decode_frames`); CRC failures are the codec's.

    Parameters
    ----------
    frames : Iterable[Frame]
        The frames, in time order.
    codec : Codec | None, optional
        The codec (which ids are protected); None (the default) is that of the package's
        DBC.

    Returns
    -------
    list[tuple[Frame, str]]
        ``(frame, reason)`` for each failing frame, in order.
    """
    codec = codec or Codec()
    rx = E2EReceiver(protected_ids=codec.e2e_ids)
    out: list[tuple[Frame, str]] = []
    last: dict[int, int] = {}
    for f in frames:
        status = rx.check(f)
        counter = f.data[1] & 0x0F if len(f.data) > 1 else -1
        prev = last.get(f.arbitration_id)
        if status is E2EStatus.REPEATED:
            out.append((f, f"alive counter {counter} repeats the previous frame's"))
        elif status is E2EStatus.OK_SOME_LOST and prev is not None:
            out.append((f, f"alive counter {counter} after {prev}: frames of this sender "
                           "missing"))
        elif status in (E2EStatus.WRONG_CRC, E2EStatus.MALFORMED):
            out.append((f, f"E2E check failed ({status.name})"))
        if status is not E2EStatus.UNPROTECTED:
            last[f.arbitration_id] = counter
    return out


def _rows(
    decoded: Iterable[tuple[Frame, str, dict[str, Any]]], codec: Codec
) -> Iterator[DecodedRow]:
    for f, name, sig in decoded:
        node = codec.spec_by_id(f.arbitration_id).node
        for k, v in sig.items():
            text = v.name if isinstance(v, IntEnum) else ""
            yield DecodedRow(f.timestamp, f.arbitration_id, name, node, k, float(v), text)


def write_decoded_trace(
    frames: Iterable[Frame], path: str | os.PathLike[str], codec: Codec | None = None
) -> int:
    """Write the decoded signals of ``frames`` to Parquet or CSV; return the row count.

    Rejected frames are left out (use :func:`decode_frames` to see them).

    Parameters
    ----------
    frames : Iterable[Frame]
        The frames.
    path : str | os.PathLike[str]
        The file to write, ``.parquet`` or ``.csv`` (written atomically).
    codec : Codec | None, optional
        The codec; None (the default) is that of the package's DBC.

    Returns
    -------
    int
        The rows written, one per signal of each decoded frame.

    Raises
    ------
    ConfigurationError
        ``path`` has another suffix.
    """
    p = Path(path)
    fmt = _suffix(p, TRACE_SUFFIXES, "decoded trace")
    codec = codec or Codec()
    decoded, _ = decode_frames(frames, codec)
    rows = list(_rows(decoded, codec))
    cols = ["t_s", "arbitration_id", "message", "node", "signal", "value", "text"]
    if fmt == ".csv":
        with atomic_write(p, newline="") as fh:
            w = csv.writer(fh)
            w.writerow(cols)
            for r in rows:
                w.writerow([repr(r.t_s), r.arbitration_id, r.message,
                            "" if r.node is None else r.node, r.signal, repr(r.value), r.text])
    else:
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.table(
            {
                "t_s": pa.array([r.t_s for r in rows], pa.float64()),
                "arbitration_id": pa.array([r.arbitration_id for r in rows], pa.int32()),
                "message": pa.array([r.message for r in rows], pa.string()),
                "node": pa.array([r.node for r in rows], pa.int16()),
                "signal": pa.array([r.signal for r in rows], pa.string()),
                "value": pa.array([r.value for r in rows], pa.float64()),
                "text": pa.array([r.text for r in rows], pa.string()),
            }
        )
        with atomic_path(p) as tmp:
            pq.write_table(table, tmp)
    return len(rows)
