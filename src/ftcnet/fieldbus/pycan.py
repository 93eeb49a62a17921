"""The python-can adapter: the fieldbus endpoints over any ``can.BusABC``.

:class:`PythonCanBus` has the interface of the lockstep bus (endpoints,
``transmit_window``, ``stats``, fault injection, listeners); each endpoint
(:class:`PythonCanEndpoint`) owns one python-can bus object: ``virtual`` (one
process), ``remote`` (a python-can-remote server, e.g. ``ws://127.0.0.1:54701/``,
across processes), ``socketcan`` (``vcan0``/``can0``) or any hardware interface by
name and channel; or a ``can.BusABC`` you pass in. :func:`message_from_frame` and
:func:`frame_from_message` convert. The receive timeouts are measured on an injected
``clock`` (default :func:`time.monotonic`). A lost link raises
:class:`~ftcnet.errors.BusError` (a frozen server
:class:`~ftcnet.errors.BusTimeoutError` after ``receive_timeout_s``), and
:meth:`PythonCanBus.shutdown` returns within :data:`SHUTDOWN_TIMEOUT_S`. The window's
timestamps and order: docs/design.md §5.1; the failures: §19.2.
"""

from __future__ import annotations

import socket
import time
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import can

from ftcnet.checks import require_positive
from ftcnet.errors import BusError, BusTimeoutError, ParameterError
from ftcnet.fieldbus.bus import Endpoint, FieldBus
from ftcnet.fieldbus.frame import Frame

__all__ = [
    "SHUTDOWN_TIMEOUT_S",
    "PythonCanBus",
    "PythonCanEndpoint",
    "frame_from_message",
    "message_from_frame",
]

#: Interfaces whose python-can bus keeps the timestamps we send.
_TIMESTAMP_PRESERVING = ("virtual", "remote")

#: The longest :meth:`PythonCanBus.shutdown` waits for servers to acknowledge the
#: close of their connections (seconds of the bus's clock, all endpoints together).
SHUTDOWN_TIMEOUT_S = 1.0


def _link_errors() -> tuple[type[BaseException], ...]:
    """What a python-can bus raises when its link is gone: python-can's errors, the
    socket's (reset, broken pipe, timeout) and python-can-remote's WebsocketClosed,
    which derives from neither."""
    errors: tuple[type[BaseException], ...] = (can.CanError, OSError)
    try:
        from can_remote.websocket import WebsocketClosed
    except ImportError:  # python-can-remote is a dependency, but a bus works without
        return errors
    return (*errors, WebsocketClosed)


_LINK_ERRORS = _link_errors()
#: What opening a python-can bus raises when it cannot: the link errors, a bad
#: configuration, a missing backend, and python-can-remote's handshake checks (asserts).
_OPEN_ERRORS: tuple[type[BaseException], ...] = (
    *_LINK_ERRORS, ValueError, ImportError, AssertionError
)


def _remote_socket(can_bus: can.BusABC) -> socket.socket | None:
    """The websocket's socket of a python-can-remote bus, None for other buses."""
    sock = getattr(can_bus, "socket", None)
    if getattr(can_bus, "remote_protocol", None) is not None and isinstance(
        sock, socket.socket
    ):
        return sock
    return None


def _describe(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def message_from_frame(frame: Frame) -> can.Message:
    """A ``can.Message`` (standard id, data frame) with the frame's timestamp.

    Parameters
    ----------
    frame : Frame
        The frame (timestamp in s).

    Returns
    -------
    can.Message
        The message.
    """
    return can.Message(
        timestamp=frame.timestamp,
        arbitration_id=frame.arbitration_id,
        data=frame.data,
        is_extended_id=False,
        dlc=len(frame.data),
    )


def frame_from_message(msg: can.Message) -> Frame | None:
    """The :class:`Frame` of a received message; None for error, remote, extended or
    FD frames, which the fieldbus does not carry.

    Parameters
    ----------
    msg : can.Message
        The message received.

    Returns
    -------
    Frame | None
        The frame (timestamp in s), or None.
    """
    if (
        msg.is_error_frame
        or msg.is_remote_frame
        or msg.is_extended_id
        or msg.is_fd
        or len(msg.data) > 8
    ):
        return None
    return Frame(msg.arbitration_id, bytes(msg.data), float(msg.timestamp))


class PythonCanEndpoint(Endpoint):
    """An endpoint backed by one python-can bus object.

    Parameters
    ----------
    bus : PythonCanBus
        The bus it belongs to.
    name : str
        Its name.
    index : int
        Its index on the bus.
    can_bus : can.BusABC
        The python-can bus object it sends and receives on.
    owned : bool
        Whether the endpoint shuts ``can_bus`` down when it closes.
    accept : frozenset[int] | None, optional
        The ids it receives (its acceptance filter); None (the default): all.
    """

    __slots__ = ("_closed", "_owned", "can_bus")

    def __init__(self, bus: PythonCanBus, name: str, index: int, can_bus: can.BusABC,
                 owned: bool, accept: frozenset[int] | None = None) -> None:
        super().__init__(bus, name, index, accept)
        self.can_bus = can_bus
        self._owned = owned
        self._closed = False

    def recv(self) -> Frame | None:
        """The next received frame, or None (polls the python-can bus, no blocking)."""
        if self._rx:
            return self._rx.popleft()
        return self.recv_wait(0.0)

    def recv_wait(self, timeout_s: float) -> Frame | None:
        """The next received frame, waiting up to ``timeout_s`` of wall time.

        Parameters
        ----------
        timeout_s : float
            The longest wait, wall s (0: only what is already there).

        Returns
        -------
        Frame | None
            The frame (one the acceptance filter takes), or None at the timeout.

        Raises
        ------
        BusError
            The endpoint is not attached to a :class:`PythonCanBus`.
        """
        if self._rx:
            return self._rx.popleft()
        bus = self._bus
        if not isinstance(bus, PythonCanBus):
            raise BusError(f"endpoint {self.name} is not attached to a PythonCanBus")
        clock = bus.clock
        deadline = clock() + timeout_s
        while True:
            msg = self._poll(max(0.0, deadline - clock()))
            if msg is None:
                if clock() >= deadline:
                    return None
                continue
            # a message this endpoint does not take: look at the next one, which may
            # already be waiting (giving up here would leave it for a later call)
            fr = frame_from_message(msg)
            if fr is None:
                bus._rx_rejected += 1
            elif self.accept is None or fr.arbitration_id in self.accept:
                return fr

    def _poll(self, timeout_s: float) -> can.Message | None:
        if self._closed:
            raise BusError(f"receive on endpoint {self.name}: its bus is shut down")
        try:
            return self.can_bus.recv(timeout=timeout_s)
        except _LINK_ERRORS as exc:
            raise self._lost("receive", exc) from exc

    def _lost(self, what: str, exc: BaseException) -> BusError:
        """The error of a failed send or receive; the adapter's buses are closed."""
        bus = self._bus
        where = f"{what} failed on endpoint {self.name}"
        if isinstance(bus, PythonCanBus):
            where += f" ({bus.interface} {bus.channel!r})"
            bus._abandon()
        cls = BusTimeoutError if isinstance(exc, TimeoutError) else BusError
        return cls(f"{where}: {_describe(exc)}")

    def _close(self, deadline: float, clock: Callable[[], float]) -> None:
        """Close this endpoint's python-can bus if it owns it, by ``deadline``.

        python-can-remote's own shutdown waits, without limit, for the server to
        acknowledge the close; here the wait ends at ``deadline`` (then, or on any
        error of a dead link, the socket is simply closed).
        """
        if self._closed:
            return
        self._closed = True
        if not self._owned:
            return
        cb = self.can_bus
        sock = _remote_socket(cb)
        if sock is None:
            cb.shutdown()
            return
        protocol = getattr(cb, "remote_protocol")  # noqa: B009  (python-can-remote only)
        try:
            sock.settimeout(max(0.01, deadline - clock()))  # bounds sendall and reads
            protocol.close()  # sends the websocket CLOSE
            while (left := deadline - clock()) > 0.0:
                sock.settimeout(max(0.01, left))
                protocol.recv(min(0.1, left))  # WebsocketClosed: the server's answer
        except _LINK_ERRORS:
            pass  # acknowledged (WebsocketClosed), or the link is gone: nothing to wait for
        finally:
            sock.close()
            can.BusABC.shutdown(cb)  # python-can's own bookkeeping: no second shutdown


class PythonCanBus(FieldBus):
    """The fieldbus over python-can.

    Parameters
    ----------
    interface : str
        python-can interface name: ``virtual``, ``remote``, ``socketcan``, ``pcan``,
        ``kvaser``, ... (``can.VALID_INTERFACES``).
    channel : str
        Channel of that interface: a name for ``virtual``, ``ws://host:port/`` for
        ``remote``, ``vcan0`` for ``socketcan``.
    can_options : Mapping[str, Any] | None
        Further keyword arguments for ``can.Bus`` (``bitrate`` for hardware, ...).
        For ``virtual`` and ``remote`` ``preserve_timestamps=True`` is the default.
    synchronous : bool
        Wait, after each frame, until the other local endpoints received it.
    receive_timeout_s : float
        How long (wall time) to wait for that before raising BusTimeoutError.
    clock : Callable[[], float]
        The time source of those timeouts, a callable returning seconds
        (default :func:`time.monotonic`); a HIL pacer passes its own.
    **bus_options : dict[str, Any]
        ``bitrate``, ``period_s``, ``seed``, ``faults``, ``drop_prob``,
        ``corrupt_prob``, ``delay_prob``, ``stuffing``, as for the lockstep bus.
    """

    def __init__(
        self,
        interface: str = "virtual",
        channel: str = "ftcnet",
        *,
        can_options: Mapping[str, Any] | None = None,
        synchronous: bool = True,
        receive_timeout_s: float = 2.0,
        clock: Callable[[], float] = time.monotonic,
        **bus_options: Any,
    ) -> None:
        super().__init__(**bus_options)
        if interface not in can.VALID_INTERFACES:
            raise ParameterError(
                f"interface must be one of {sorted(can.VALID_INTERFACES)}, got {interface!r}"
            )
        self.interface = interface
        self.channel = channel
        opts = dict(can_options or {})
        if interface in _TIMESTAMP_PRESERVING:
            opts.setdefault("preserve_timestamps", True)
            opts.setdefault("receive_own_messages", False)
        self._can_options = opts
        self.synchronous = bool(synchronous)
        self.receive_timeout_s = require_positive("receive_timeout_s", receive_timeout_s, "s")
        if not callable(clock):
            raise ParameterError(f"clock must be a callable returning seconds, got {clock!r}")
        #: The time source of the receive timeouts (seconds).
        self.clock = clock
        self._given: can.BusABC | None = None
        self._rx_rejected = 0

    # --- endpoints ------------------------------------------------------------------
    def endpoint(
        self,
        name: str,
        can_bus: can.BusABC | None = None,
        *,
        accept: Iterable[int] | None = None,
    ) -> PythonCanEndpoint:
        """Attach ``name``; its python-can bus is ``can_bus`` or a new one it owns.

        ``accept`` is the acceptance filter, as for the lockstep bus.

        Parameters
        ----------
        name : str
            The endpoint's name, unique on the bus.
        can_bus : can.BusABC | None, optional
            The python-can bus to use; None (the default): a new one of the bus's interface
            and channel, owned (shut down) by the endpoint.
        accept : Iterable[int] | None, optional
            The ids the endpoint receives; None (the default): all.

        Returns
        -------
        PythonCanEndpoint
            The endpoint.

        Raises
        ------
        ParameterError
            ``can_bus`` is not a ``can.BusABC``, ``name`` is empty or an accepted id is not
            an 11-bit one.
        ConfigurationError
            ``name`` is taken.
        BusError
            A new python-can bus cannot be opened.
        """
        if can_bus is not None and not isinstance(can_bus, can.BusABC):
            raise ParameterError(f"can_bus must be a can.BusABC, got {can_bus!r}")
        self._given = can_bus
        try:
            ep = super().endpoint(name, accept=accept)
        finally:
            self._given = None
        if not isinstance(ep, PythonCanEndpoint):  # a real check: asserts vanish under -O
            raise BusError(f"endpoint {name} must be a PythonCanEndpoint, got {ep!r}")
        return ep

    def _new_endpoint(self, name: str, index: int, accept: frozenset[int] | None) -> Endpoint:
        if self._given is not None:
            return PythonCanEndpoint(self, name, index, self._given, False, accept)
        try:
            cb = can.Bus(interface=self.interface, channel=self.channel, **self._can_options)
        except _OPEN_ERRORS as exc:
            raise BusError(
                f"cannot open {self.interface} bus on channel {self.channel!r} for "
                f"endpoint {name}: {_describe(exc)}"
            ) from exc
        sock = _remote_socket(cb)
        if sock is not None:  # a frozen server: a blocked send ends as a timeout
            sock.settimeout(self.receive_timeout_s)
        return PythonCanEndpoint(self, name, index, cb, True, accept)

    @property
    def rx_rejected(self) -> int:
        """Received messages that are not fieldbus frames (error, remote, extended)."""
        return self._rx_rejected

    # --- the wire -------------------------------------------------------------------
    def _deliver(self, src: int, frame: Frame) -> None:
        eps = self._endpoints
        sender = eps[src]
        if not isinstance(sender, PythonCanEndpoint):
            raise BusError(f"sender {sender.name} must be a PythonCanEndpoint, got {sender!r}")
        if sender._closed:
            raise BusError(f"send on endpoint {sender.name}: its bus is shut down")
        try:
            sender.can_bus.send(message_from_frame(frame), timeout=self.receive_timeout_s)
        except _LINK_ERRORS as exc:
            raise sender._lost(f"send of {frame!r}", exc) from exc
        if not self.synchronous:
            return
        aid = frame.arbitration_id
        for ep in eps:
            if ep is sender or (ep.accept is not None and aid not in ep.accept):
                continue
            assert isinstance(ep, PythonCanEndpoint)
            self._await(ep, frame)

    def _await(self, ep: PythonCanEndpoint, frame: Frame) -> None:
        """Move messages into ``ep``'s queue until ``frame`` has arrived."""
        clock = self.clock
        deadline = clock() + self.receive_timeout_s
        aid, data = frame.arbitration_id, frame.data
        while True:
            left = deadline - clock()
            if left <= 0.0:
                raise BusTimeoutError(
                    f"endpoint {ep.name} did not receive {frame!r} within "
                    f"{self.receive_timeout_s} s on {self.interface} {self.channel!r}"
                )
            msg = ep._poll(left)
            if msg is None:
                continue
            fr = frame_from_message(msg)
            if fr is None:
                self._rx_rejected += 1
                continue
            if ep.accept is not None and fr.arbitration_id not in ep.accept:
                continue
            ep._rx.append(fr)
            if fr.arbitration_id == aid and fr.data == data:
                return

    # --- lifetime -------------------------------------------------------------------
    def shutdown(self) -> None:
        """Shut down every python-can bus this adapter opened.

        Returns within :data:`SHUTDOWN_TIMEOUT_S` (of :attr:`clock`) plus a few
        socket operations, even if a python-can-remote server is frozen or dead.
        """
        clock = self.clock
        deadline = clock() + SHUTDOWN_TIMEOUT_S
        for ep in self._endpoints:
            if isinstance(ep, PythonCanEndpoint):
                ep._close(deadline, clock)

    def _abandon(self) -> None:
        """Close every python-can bus at once, without waiting (the link is lost)."""
        clock = self.clock
        deadline = clock()
        for ep in self._endpoints:
            if isinstance(ep, PythonCanEndpoint):
                try:
                    ep._close(deadline, clock)
                except _LINK_ERRORS:
                    pass  # another bus of a dead link: closed as far as it can be

    def __enter__(self) -> PythonCanBus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.shutdown()
