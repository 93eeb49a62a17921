"""The rig's ``--bus`` argument: which python-can transport carries the frames.

:func:`parse_bus` reads the spellings ``remote`` (``ftcnet hil`` starts a
python-can-remote server, :mod:`ftcnet.hil.server`, on a free 127.0.0.1 port; every
part connects to it as a websocket client), ``remote:ws://HOST:PORT/`` (an existing
server: how ``ftcnet node`` and ``ftcnet coordinator`` join a rig started elsewhere),
``virtual`` / ``virtual:CHANNEL`` (python-can's in-process bus: ``ftcnet hil`` runs the
parts as threads of one process), ``socketcan:CHANNEL`` (a Linux SocketCAN interface:
``vcan0``, ``can0``) and ``INTERFACE:CHANNEL`` (any other python-can interface by name:
``pcan:PCAN_USBBUS1``, ``kvaser:0``) into a :class:`BusSpec`; anything else is an
:class:`~ftcnet.errors.InputError` naming the spec. :func:`open_can_bus`, :func:`recv`,
:func:`send` and :func:`port_free` are the rig's python-can calls on it
(docs/design.md §15.2).
"""

from __future__ import annotations

import socket
from dataclasses import dataclass, field
from typing import Any

import can

from ftcnet.errors import BusError, InputError

__all__ = ["BusSpec", "open_can_bus", "parse_bus", "port_free", "recv", "send"]


@dataclass(frozen=True)
class BusSpec:
    """A parsed ``--bus`` argument.

    Attributes
    ----------
    interface : str
        python-can interface name (``remote``, ``virtual``, ``socketcan``, ...).
    channel : str or None
        Its channel; None for ``remote`` before ``ftcnet hil`` started the server.
    text : str
        The spec as given (for messages).
    options : dict
        Further keyword arguments of ``can.Bus``.
    """

    interface: str
    channel: str | None
    text: str
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def preserves_timestamps(self) -> bool:
        """Whether the receiver sees the sender's timestamp (``virtual``, ``remote``)."""
        return self.interface in ("virtual", "remote")

    @property
    def in_process(self) -> bool:
        """Whether the transport stays inside one process (``virtual``)."""
        return self.interface == "virtual"

    def with_channel(self, channel: str) -> BusSpec:
        """The same spec on ``channel`` (the started server's URL, say).

        Parameters
        ----------
        channel : str
            The new channel.

        Returns
        -------
        BusSpec
            The spec, its text ``interface:channel``.
        """
        return BusSpec(self.interface, channel, f"{self.interface}:{channel}", self.options)

    def cli_arg(self) -> str:
        """The ``--bus`` argument that names this bus for a child process."""
        if self.channel is None:
            raise BusError(f"bus {self.text!r} has no channel yet")
        return f"{self.interface}:{self.channel}"

    def describe(self) -> str:
        """``interface channel`` for messages."""
        return f"{self.interface} {self.channel}" if self.channel else self.interface


def parse_bus(text: str) -> BusSpec:
    """Parse a ``--bus`` argument (module docstring); raise InputError if unknown.

    Parameters
    ----------
    text : str
        ``remote[:ws://HOST:PORT/]``, ``virtual[:CHANNEL]``, ``socketcan:CHANNEL`` or
        ``INTERFACE:CHANNEL`` (a python-can interface).

    Returns
    -------
    BusSpec
        The spec (a ``remote`` one without a URL has no channel yet).

    Raises
    ------
    InputError
        Empty text, an unknown interface, no channel for an interface that needs one, or
        a remote URL that is not ``ws://`` or ``wss://``.
    """
    if not isinstance(text, str) or not text.strip():
        raise InputError(f"--bus must be remote, virtual, socketcan:CHANNEL or "
                         f"INTERFACE:CHANNEL, got {text!r}")
    text = text.strip()
    iface, sep, channel = text.partition(":")
    iface = iface.lower()
    if iface == "remote":
        if not sep:
            return BusSpec("remote", None, text)
        if not channel.startswith(("ws://", "wss://")):
            raise InputError(f"--bus remote:URL needs a ws:// URL, got {text!r}")
        return BusSpec("remote", channel, text)
    if iface == "virtual":
        return BusSpec("virtual", channel or "ftcnet-hil", text)
    if iface not in can.VALID_INTERFACES:
        raise InputError(
            f"--bus {text!r}: unknown interface {iface!r} (remote, virtual, "
            f"socketcan:CHANNEL or one of python-can's {sorted(can.VALID_INTERFACES)})"
        )
    if not sep or not channel:
        raise InputError(f"--bus {text!r}: interface {iface!r} needs a channel "
                         f"({iface}:CHANNEL)")
    return BusSpec(iface, channel, text)


def open_can_bus(spec: BusSpec, *, receive_own_messages: bool = False) -> can.BusABC:
    """Open one python-can bus object on ``spec``; raise BusError naming the bus.

    Parameters
    ----------
    spec : BusSpec
        The bus, with its channel.
    receive_own_messages : bool, optional
        Whether the bus object receives what it sends (default False), unless the spec's
        options say.

    Returns
    -------
    can.BusABC
        The bus object; the caller shuts it down.

    Raises
    ------
    BusError
        The spec has no channel, or python-can cannot open it.
    """
    if spec.channel is None:
        raise BusError(f"bus {spec.text!r} has no channel (start its server first)")
    opts = dict(spec.options)
    if spec.preserves_timestamps:
        opts.setdefault("preserve_timestamps", True)
    opts.setdefault("receive_own_messages", receive_own_messages)
    try:
        return can.Bus(interface=spec.interface, channel=spec.channel, **opts)
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise BusError(f"cannot open bus {spec.describe()}: {exc}") from exc


def port_free(port: int, host: str = "127.0.0.1") -> bool:
    """Whether a TCP server could listen on ``port`` of ``host`` now.

    With ``SO_REUSEADDR``, as the python-can-remote server binds (an HTTP server): the
    closed connections of a server that has exited (TIME_WAIT) do not hold the port;
    another process bound to it does.

    Parameters
    ----------
    port : int
        The TCP port, 1 .. 65535 (0 asks for any free one: always True).
    host : str, optional
        The address (default ``"127.0.0.1"``).

    Returns
    -------
    bool
        Whether a bind succeeds now.
    """
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def recv(bus: can.BusABC, timeout_s: float, spec: BusSpec) -> can.Message | None:
    """``bus.recv``; a failing transport (a closed websocket, an OSError) as BusError.

    Parameters
    ----------
    bus : can.BusABC
        The bus object.
    timeout_s : float
        The longest wait, wall s (negative: 0).
    spec : BusSpec
        Its spec, for the message.

    Returns
    -------
    can.Message | None
        The message, or None at the timeout.

    Raises
    ------
    BusError
        The transport failed.
    """
    try:
        return bus.recv(timeout=max(0.0, timeout_s))
    except Exception as exc:  # the transport's own errors: websocket closed, OSError
        raise BusError(f"bus {spec.describe()} failed: {type(exc).__name__}: {exc}") from exc


def send(bus: can.BusABC, frame: Any, spec: BusSpec) -> None:
    """Send a :class:`~ftcnet.fieldbus.Frame`; a failing transport as BusError.

    Parameters
    ----------
    bus : can.BusABC
        The bus object.
    frame : Any
        The :class:`~ftcnet.fieldbus.Frame` (sent with a timeout of 1 wall s).
    spec : BusSpec
        Its spec, for the message.

    Raises
    ------
    BusError
        The transport failed.
    """
    from ftcnet.fieldbus.pycan import message_from_frame

    try:
        bus.send(message_from_frame(frame), timeout=1.0)
    except Exception as exc:  # as recv
        raise BusError(f"bus {spec.describe()} failed: {type(exc).__name__}: {exc}") from exc
