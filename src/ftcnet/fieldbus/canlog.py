"""CAN logs (BLF, ASC) through python-can's writers, and decoded traces.

:class:`CanLogWriter` is a bus listener (``bus.add_listener(writer)``) that writes every
frame on the wire to a Vector BLF or ASC file with its simulation timestamp. Both
python-can writers make timestamps relative to the first object they log; the writer
logs a marker at t = 0 first, so the file's times are the simulated times. The file
is written under a temporary name and renamed on :meth:`CanLogWriter.close`, so an
interrupted run never leaves a half-written log (docs/design.md §12).

Resolution: BLF stores integer nanoseconds (the writer rounds to the nearest), ASC
six decimals (microseconds).

:func:`read_log` reads either back as :class:`~ftcnet.fieldbus.frame.Frame` objects;
:func:`decode_frames` turns frames into rows of decoded signals and
:func:`write_decoded_trace` writes them as Parquet or CSV (one row per signal: time,
id, message, node, signal, value, and the enum name for enumerated signals).
"""

from __future__ import annotations

import contextlib
import csv
import os
import struct
import sys
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path
from types import TracebackType
from typing import Any

import can
from can.io.blf import BLFParseError

from ftcnet.atomic import atomic_path, atomic_write
from ftcnet.errors import CodecError, ConfigurationError
from ftcnet.fieldbus.codec import Codec
from ftcnet.fieldbus.frame import Frame
from ftcnet.fieldbus.pycan import frame_from_message, message_from_frame

__all__ = [
    "LOG_SUFFIXES",
    "CanLogWriter",
    "DecodedRow",
    "decode_frames",
    "read_log",
    "write_decoded_trace",
]

#: Log formats by file suffix.
LOG_SUFFIXES: tuple[str, ...] = (".blf", ".asc")
TRACE_SUFFIXES: tuple[str, ...] = (".parquet", ".csv")


def _suffix(path: Path, allowed: tuple[str, ...], what: str) -> str:
    s = path.suffix.lower()
    if s not in allowed:
        raise ConfigurationError(f"{what} file must end in one of {allowed}, got {str(path)!r}")
    return s


class CanLogWriter:
    """Write frames to a BLF or ASC file (by the file's suffix) with their timestamps.

    Parameters
    ----------
    path:
        Target file, ``.blf`` or ``.asc``.
    channel:
        CAN channel number written in the log (1-based as in CANalyzer).
    """

    def __init__(self, path: str | os.PathLike[str], *, channel: int = 1) -> None:
        self.path = Path(path)
        self._fmt = _suffix(self.path, LOG_SUFFIXES, "CAN log")
        self._channel = channel - 1
        self._blf = self._fmt == ".blf"
        # the temporary file of ftcnet.atomic: renamed over path on close(), removed
        # if the writer is abandoned with an exception
        self._stack = contextlib.ExitStack()
        self._tmp = self._stack.enter_context(atomic_path(self.path, suffix=self._fmt))
        writer: can.io.generic.MessageWriter
        try:
            if self._blf:
                writer = can.BLFWriter(self._tmp, channel=channel)
            else:
                writer = can.ASCWriter(self._tmp, channel=channel)
        except BaseException:
            self._stack.__exit__(*sys.exc_info())  # removes the temporary file
            raise
        writer.log_event("ftcnet simulation log: times are simulated seconds", 0.0)
        self._writer = writer
        self.frames = 0
        self._closed = False

    def write(self, frame: Frame) -> None:
        """Log one frame."""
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


def read_log(path: str | os.PathLike[str]) -> list[Frame]:
    """Read a BLF or ASC log as frames (error, remote and extended frames skipped)."""
    p = Path(path)
    _suffix(p, LOG_SUFFIXES, "CAN log")
    if not p.is_file():
        raise ConfigurationError(f"CAN log {str(p)!r} must be an existing file")
    try:
        reader = can.LogReader(p)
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
    # python-can stops quietly at the end of the data: a BLF cut short (an interrupted
    # copy) would pass as a shorter log. Its header records the size of the whole file.
    declared = getattr(reader, "file_size", None)
    actual = p.stat().st_size
    if isinstance(declared, int) and declared > actual:
        raise ConfigurationError(
            f"CAN log {str(p)!r} is truncated: its header declares {declared} bytes, "
            f"the file has {actual}"
        )
    return frames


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
