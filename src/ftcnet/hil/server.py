"""The rig's python-can-remote server process: ``python -m ftcnet.hil.server``.

Serves one python-can ``virtual`` channel over websockets on ``127.0.0.1:PORT`` (0: a
free port the OS picks) and prints the port on its first line once it listens; stops
on SIGTERM or SIGINT. ``ftcnet hil --bus remote`` starts it; every part connects to it
as a client (``remote:ws://127.0.0.1:PORT/``).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import uuid
from types import FrameType

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    """Run the server until SIGTERM / SIGINT; return the exit code.

    Parameters
    ----------
    argv : list[str] | None, optional
        ``[--port N] [--channel NAME]``; None (the default) is ``sys.argv[1:]``.

    Returns
    -------
    int
        0, or 2 when the port cannot be listened on (one line on stderr).
    """
    p = argparse.ArgumentParser(prog="python -m ftcnet.hil.server")
    p.add_argument("--port", type=int, default=0)
    p.add_argument("--channel", default=None)
    p.add_argument("--rt-priority", type=int, default=None)
    args = p.parse_args(argv)
    from ftcnet.errors import InputError
    from ftcnet.hil.process import set_realtime

    try:
        set_realtime(args.rt_priority)  # before any thread: they inherit it
    except InputError as exc:
        sys.stderr.write(f"{p.prog}: {exc}\n")
        return 2
    from can_remote import RemoteServer

    channel = args.channel or f"ftcnet-hil-{uuid.uuid4()}"
    try:
        srv = RemoteServer("127.0.0.1", args.port, channel=channel, interface="virtual")
    except OSError as exc:
        sys.stderr.write(f"ftcnet hil server: cannot listen on 127.0.0.1:{args.port}: "
                         f"{exc.strerror or exc}\n")
        return 2
    from ftcnet.hil.process import settle_heap

    settle_heap()  # the start-up's objects frozen: no full collection scans them
    stop = threading.Event()

    def _stop(_sig: int, _frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    th = threading.Thread(target=srv.serve_forever, daemon=True)
    th.start()
    sys.stdout.write(f"{srv.server_port}\n")
    sys.stdout.flush()
    stop.wait()
    srv.shutdown()
    srv.server_close()
    th.join(2.0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
