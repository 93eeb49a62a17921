"""The rig's CAN listener process: ``python -m ftcnet.hil.listener --bus SPEC --out FILE``.

A passive bus participant that writes every frame it receives to a CAN log (ASC or
BLF by the file's suffix, :class:`ftcnet.fieldbus.canlog.CanLogWriter`), stamped with
its arrival time in seconds since the listener started (the log's times are wall
seconds here, not simulated ones). It prints ``ready`` once it listens and closes the
log (renamed into place) on SIGTERM or SIGINT, or when the bus fails.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from types import FrameType

__all__ = ["listen", "main"]


def listen(spec_text: str, out: str, stop: threading.Event,
           ready: object = None) -> int:
    """Log the bus ``spec_text`` to ``out`` until ``stop``; return the frame count.

    Parameters
    ----------
    spec_text : str
        The ``--bus`` text (:func:`ftcnet.hil.busspec.parse_bus`), with its channel.
    out : str
        The log file to write (``.asc`` or ``.blf``); timestamps in s from the start.
    stop : threading.Event
        Set to stop (checked every 0.1 s).
    ready : object, optional
        Called once the log is open, if callable (default None).

    Returns
    -------
    int
        The frames logged.

    Raises
    ------
    InputError
        A bad ``spec_text``.
    BusError
        The bus cannot be opened (a failure later ends the log, reported on stderr).
    """
    from ftcnet.errors import BusError
    from ftcnet.fieldbus.canlog import CanLogWriter
    from ftcnet.fieldbus.pycan import frame_from_message
    from ftcnet.hil.busspec import open_can_bus, parse_bus, recv
    from ftcnet.hil.process import settle_heap

    spec = parse_bus(spec_text)
    bus = open_can_bus(spec)
    t0 = time.monotonic()
    try:
        with CanLogWriter(out) as log:
            settle_heap()  # the start-up's objects frozen: no full collection scans them
            if callable(ready):
                ready()
            while not stop.is_set():
                try:
                    msg = recv(bus, 0.1, spec)
                except BusError as exc:
                    sys.stderr.write(f"ftcnet hil listener: {exc}\n")
                    break
                if msg is None:
                    continue
                fr = frame_from_message(msg)
                if fr is not None:
                    log.write(fr._replace(timestamp=time.monotonic() - t0))
            return log.frames
    finally:
        try:
            bus.shutdown()
        except Exception:  # a dead transport may fail to close: nothing left to release
            pass


def main(argv: list[str] | None = None) -> int:
    """Run the listener until SIGTERM / SIGINT.

    Parameters
    ----------
    argv : list[str] | None, optional
        ``--bus SPEC --out FILE``; None (the default) is ``sys.argv[1:]``.

    Returns
    -------
    int
        0.
    """
    p = argparse.ArgumentParser(prog="python -m ftcnet.hil.listener")
    p.add_argument("--bus", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--rt-priority", type=int, default=None)
    args = p.parse_args(argv)
    from ftcnet.errors import InputError
    from ftcnet.hil.process import set_realtime

    try:
        set_realtime(args.rt_priority)  # before any thread: they inherit it
    except InputError as exc:
        sys.stderr.write(f"{p.prog}: {exc}\n")
        return 2
    stop = threading.Event()

    def _stop(_sig: int, _frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)

    def _ready() -> None:
        sys.stdout.write("ready\n")
        sys.stdout.flush()

    listen(args.bus, args.out, stop, _ready)
    return 0


if __name__ == "__main__":
    sys.exit(main())
