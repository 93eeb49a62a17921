"""The bus interface shared by the lockstep bus and the python-can adapter.

:class:`FieldBus` is a template method in the manner of python-can's ``BusABC``:
:meth:`FieldBus.transmit_window` does what every backend shares (arbitration order,
CAN bit timing, fault injection, load and overrun accounting, listeners) and calls one
hook, :meth:`FieldBus._deliver`, per frame that reaches the wire
(:class:`~ftcnet.fieldbus.lockstep.LockstepBus` appends to the receivers' queues,
:class:`~ftcnet.fieldbus.pycan.PythonCanBus` sends a ``can.Message``). Participants get
an :class:`Endpoint`: ``send(frame)`` queues a frame for the next
``transmit_window(t_start_s)``, ``recv()`` returns the next received frame or None,
never blocking. :class:`BusStats` counts frames, load and overruns. The window's order,
timing and stamps: docs/design.md §5.1; a bus that saturates: §19.5.
"""

from __future__ import annotations

import math
import random
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Final, Literal

from ftcnet._mypyc import mypyc_attr
from ftcnet.checks import require_in_range, require_positive
from ftcnet.errors import CodecError, ConfigurationError, ParameterError
from ftcnet.fieldbus._generated_stuffing import bits6 as _bits6
from ftcnet.fieldbus._generated_stuffing import bits8 as _bits8
from ftcnet.fieldbus.faults import BusFault
from ftcnet.fieldbus.frame import Frame
from ftcnet.fieldbus.frame import new_tuple as _new
from ftcnet.fieldbus.timing import (
    STUFFED_BITS_BY_DLC,
    stuffed_frame_bits,
    worst_case_frame_bits,
)

__all__ = ["BusStats", "Endpoint", "FieldBus", "FrameListener"]

#: Called with every frame put on the wire (delivered or not) and its sender's name.
FrameListener = Callable[[Frame, str], None]

_IFS_BITS: Final = 3
#: The shortest frame (no data, no stuff bits): 47 bits.
_MIN_FRAME_BITS: Final = 47
#: Frame as a final name: compiled (mypyc), a static where the imported name is looked
#: up in the module's globals on every use (the per-frame paths build frames with it)
_FRAME: Final = Frame
#: A queued frame: (id, sequence number, sender index, frame, already delayed once).
_Entry = tuple[int, int, int, Frame, bool]
_WORST_BITS: Final = tuple(worst_case_frame_bits(n) for n in range(9))
_COUNTERS: Final = STUFFED_BITS_BY_DLC


@dataclass(frozen=True)
class BusStats:
    """Counts of a bus since it was created.

    Attributes
    ----------
    frames : int
        Frames that occupied the bus (babble included, silenced and delayed not).
    dropped : int
        Frames sent but delivered to no receiver (fault injection).
    crc_errors : int
        Frames delivered with a corrupted bit (fault injection); each must be
        rejected by the receivers' E2E CRC or range checks.
    load_pct_per_cycle : tuple[float, ...]
        Busy time over cycle time, in percent, per control cycle (index = cycle).
    overruns : int
        Windows that had not finished when the next cycle began.
    delayed, silenced, babbled : int
        Frames held to the next window, suppressed at a silenced sender, and
        injected by a babbler.
    windows : int
        Calls of ``transmit_window``.
    waited, overwritten : int
        Frames that did not fit in their cycle and waited for the next window (each
        time it waits), and waiting frames overwritten by a newer one of the same
        sender and id (saturation; 0 on a bus that never saturates).
    """

    frames: int
    dropped: int
    crc_errors: int
    load_pct_per_cycle: tuple[float, ...]
    overruns: int
    delayed: int = 0
    silenced: int = 0
    babbled: int = 0
    windows: int = 0
    waited: int = 0
    overwritten: int = 0

    @property
    def load_pct_mean(self) -> float:
        """Mean load over the cycles seen, percent."""
        n = len(self.load_pct_per_cycle)
        return sum(self.load_pct_per_cycle) / n if n else 0.0

    @property
    def load_pct_max(self) -> float:
        """Peak load of a cycle, percent."""
        return max(self.load_pct_per_cycle, default=0.0)


# Endpoint and FieldBus are the bases of the bus backends (lockstep, python-can, and any
# other): a compiled build (mypyc) must let interpreted code subclass them
@mypyc_attr(allow_interpreted_subclasses=True)
class Endpoint:
    """A participant's attachment to a bus: queue frames to send, read received ones.

    Parameters
    ----------
    bus : FieldBus
        The bus it belongs to.
    name : str
        Its name.
    index : int
        Its index on the bus.
    accept : frozenset[int] | None, optional
        The ids it receives (its acceptance filter); None (the default): all.
    """

    __slots__ = ("_bus", "_polls", "_rx", "accept", "index", "name")

    def __init__(
        self, bus: FieldBus, name: str, index: int, accept: frozenset[int] | None = None
    ) -> None:
        self._bus = bus
        self.name = name
        self.index = index
        #: Identifiers this endpoint receives (its acceptance filter); None for all.
        self.accept = accept
        self._rx: deque[Frame] = deque()
        # this class's recv reads only the queue: drain need not call it once it is empty
        self._polls = type(self).recv is not Endpoint.recv

    def send(self, frame: Frame) -> None:
        """Queue ``frame`` for the next transmit window.

        Parameters
        ----------
        frame : Frame
            The frame: an 11-bit id (0 .. 0x7FF), at most 8 data bytes.

        Raises
        ------
        CodecError
            The id is not an 11-bit int, or the frame has more than 8 data bytes.
        """
        aid = frame.arbitration_id
        if type(aid) is not int or not 0 <= aid <= 0x7FF or len(frame.data) > 8:
            raise CodecError(
                f"frame must have an 11-bit id and at most 8 data bytes, got {frame!r} "
                f"(endpoint {self.name})"
            )
        self._bus.enqueue(aid, self.index, frame)

    def send_all(self, frames: Iterable[Frame]) -> None:
        """Queue several frames, in order.

        Parameters
        ----------
        frames : Iterable[Frame]
            The frames, each as :meth:`send` takes it.

        Raises
        ------
        CodecError
            A frame :meth:`send` refuses (the frames before it are queued).
        """
        for f in frames:
            self.send(f)

    def recv(self) -> Frame | None:
        """The next received frame, or None when there is none (never blocks)."""
        rx = self._rx
        return rx.popleft() if rx else None

    def drain(self) -> list[Frame]:
        """Every received frame not read yet, in order: what :meth:`recv` would return
        one call at a time until None (a backend whose ``recv`` polls, as python-can's,
        is polled too)."""
        rx = self._rx
        out = list(rx)
        rx.clear()
        if self._polls:
            recv = self.recv
            while (f := recv()) is not None:
                out.append(f)
        return out

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, rx={len(self._rx)})"


@mypyc_attr(allow_interpreted_subclasses=True)
class FieldBus(ABC):
    """Base of the buses: endpoints, arbitration, timing, faults, accounting.

    Parameters
    ----------
    bitrate : float
        Bits per second (500 kbit/s in the paper).
    period_s : float
        Control cycle, for the per-cycle load and the overrun check.
    seed : int
        Seed of the fault-injection random stream.
    faults : Sequence[BusFault]
        Fault-injection rules (:class:`~ftcnet.fieldbus.faults.BusFault`).
    drop_prob, corrupt_prob, delay_prob : float
        Shorthand for rules that drop, corrupt or delay any frame with that
        probability.
    stuffing : Literal["exact", "worst"]
        ``"exact"`` counts the stuff bits of each frame; ``"worst"`` uses the
        worst case of its length (Davis et al. 2007, eq. 3).
    """

    def __init__(
        self,
        *,
        bitrate: float = 500_000.0,
        period_s: float = 0.01,
        seed: int = 0,
        faults: Sequence[BusFault] = (),
        drop_prob: float = 0.0,
        corrupt_prob: float = 0.0,
        delay_prob: float = 0.0,
        stuffing: Literal["exact", "worst"] = "exact",
    ) -> None:
        self.bitrate = require_positive("bitrate", bitrate, "bit/s")
        self.period_s = require_positive("period_s", period_s, "s")
        if stuffing not in ("exact", "worst"):
            raise ParameterError(f"stuffing must be 'exact' or 'worst', got {stuffing!r}")
        self.stuffing = stuffing
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise ParameterError(f"seed must be an integer, got {seed!r}")
        rules = list(faults)
        for r in rules:
            if not isinstance(r, BusFault):
                raise ParameterError(f"faults must be BusFault rules, got {r!r}")
        for kind, p in (("drop", drop_prob), ("corrupt", corrupt_prob), ("delay", delay_prob)):
            require_in_range(f"{kind}_prob", p, 0.0, 1.0)
            if p > 0.0:
                rules.append(BusFault(kind, probability=float(p)))  # type: ignore[arg-type]
        self.faults: tuple[BusFault, ...] = tuple(rules)
        self._rng = random.Random(seed)
        self._bit_s = 1.0 / self.bitrate
        self._endpoints: list[Endpoint] = []
        self._names: list[str] = []
        self._pending: list[_Entry] = []
        self._held: list[_Entry] = []
        self._waiting: list[_Entry] = []  # frames that did not fit in their cycle
        self._babble_due: dict[int, int] = {}  # rate babble: frames queued per rule
        self._seq = 0
        self._listeners: list[FrameListener] = []
        self._last_start = -float("inf")
        self._busy_until = 0.0
        self._busy_s: list[float] = []
        self._frames = 0
        self._dropped = 0
        self._corrupted = 0
        self._delayed = 0
        self._silenced = 0
        self._babbled = 0
        self._overruns = 0
        self._windows = 0
        self._waited = 0
        self._overwritten = 0

    def enqueue(self, arbitration_id: int, source: int, frame: Frame) -> None:
        """Queue a checked ``frame`` of endpoint ``source`` for the next transmit window.

        :meth:`Endpoint.send` calls it after its checks; frames of one window are
        transmitted in arbitration order, in the order queued among equal ids.

        Parameters
        ----------
        arbitration_id : int
            The frame's arbitration id (``frame.arbitration_id``).
        source : int
            The index of the sending endpoint.
        frame : Frame
            The frame, checked.
        """
        self._seq += 1
        self._pending.append((arbitration_id, self._seq, source, frame, False))

    # --- endpoints ------------------------------------------------------------------
    def endpoint(self, name: str, *, accept: Iterable[int] | None = None) -> Endpoint:
        """Attach a participant called ``name`` (unique on this bus).

        Parameters
        ----------
        name : str
            The participant's name (fault rules and listeners refer to it).
        accept : Iterable[int] | None
            Acceptance filter: the identifiers it receives (as a CAN controller's
            filters); None receives every frame. Filtering saves the delivery and
            the decoding of frames the participant ignores.
        """
        if not isinstance(name, str) or not name:
            raise ParameterError(f"endpoint name must be a non-empty string, got {name!r}")
        if name in self._names:
            raise ConfigurationError(f"endpoint name must be unique, got {name!r} twice")
        acc = None
        if accept is not None:
            acc = frozenset(accept)
            for i in acc:
                if type(i) is not int or not 0 <= i <= 0x7FF:
                    raise ParameterError(
                        f"accept must hold 11-bit identifiers, got {i!r} (endpoint {name})"
                    )
        ep = self._new_endpoint(name, len(self._endpoints), acc)
        self._endpoints.append(ep)
        self._names.append(name)
        self._endpoints_changed()
        return ep

    @property
    def endpoints(self) -> tuple[Endpoint, ...]:
        """The attached endpoints, in attachment order."""
        return tuple(self._endpoints)

    def add_listener(self, listener: FrameListener) -> None:
        """Call ``listener(frame, sender_name)`` for every frame put on the wire.

        Parameters
        ----------
        listener : FrameListener
            Called as ``listener(frame, sender_name)``.

        Raises
        ------
        ParameterError
            ``listener`` is not callable.
        """
        if not callable(listener):
            raise ParameterError(f"listener must be callable, got {listener!r}")
        self._listeners.append(listener)

    # --- hooks ----------------------------------------------------------------------
    def _new_endpoint(self, name: str, index: int, accept: frozenset[int] | None) -> Endpoint:
        return Endpoint(self, name, index, accept)

    def _endpoints_changed(self) -> None:  # noqa: B027 - optional hook
        """Called after an endpoint was attached."""

    @abstractmethod
    def _deliver(self, src: int, frame: Frame) -> None:
        """Put ``frame`` (stamped) from endpoint ``src`` on the wire to the others."""

    def _window_done(self) -> None:  # noqa: B027 - optional hook
        """Called at the end of every window."""

    # --- the window -----------------------------------------------------------------
    def transmit_window(self, t_start_s: float) -> float:
        """Send everything queued since the last window; return the time it ends.

        Parameters
        ----------
        t_start_s : float
            Simulated start of the window, s; not earlier than the previous one.

        Returns
        -------
        float
            End of the last frame's interframe space (``t_start_s`` if nothing was
            sent and the bus was idle).
        """
        t0 = float(t_start_s)
        if not t0 >= self._last_start:
            raise ParameterError(
                f"t_start_s must not decrease, got {t_start_s!r} after {self._last_start!r}"
            )
        self._last_start = t0
        self._windows += 1
        period = self.period_s
        cycle = int(t0 / period + 1e-9)
        pending = self._pending
        if self._held:
            pending.extend(self._held)
            self._held = []
        if self._waiting:
            self._merge_waiting(pending)
        self._pending = []
        rules = [r for r in self.faults if r.active(t0)] if self.faults else None
        if rules:
            self._babble(rules, pending, t0)
        pending.sort()
        start = t0 if t0 >= self._busy_until else self._busy_until
        # saturation: a frame must start before the next cycle begins, else it waits
        room_s = (cycle + 1) * period - start
        bit_s = self._bit_s
        exact = self.stuffing == "exact"
        worst = _WORST_BITS
        names = self._names
        listeners = self._listeners
        nbits = 0
        if not rules:
            # no fault injection active: every frame goes out and is delivered
            counters = _COUNTERS
            sent = 0
            for aid, _seq, src, frame, _was_delayed in pending:
                if nbits * bit_s >= room_s:
                    break  # the rest wait for the next window (_wait below)
                sent += 1
                data = frame.data
                # the counter of its DLC is stuffed_frame_bits (send allows <= 8 bytes);
                # the DLCs of STATUS / COND (8) and CMD (6) called by name: compiled
                # (mypyc), a direct call instead of one through the tuple
                dlc = len(data)
                if not exact:
                    nbits += worst[dlc]
                elif dlc == 8:
                    nbits += _bits8(aid, data)
                elif dlc == 6:
                    nbits += _bits6(aid, data)
                else:
                    nbits += counters[dlc](aid, data)
                # tuple.__new__ is what Frame(...) calls, without its Python-level __new__
                out = _new(_FRAME, (aid, data, start + (nbits - _IFS_BITS) * bit_s))
                # called on self, not bound to a local: compiled, a native method call
                self._deliver(src, out)
                if listeners:
                    for fn in listeners:
                        fn(out, names[src])
            self._frames += sent
            if sent < len(pending):
                self._wait(pending, sent)
            pending = []
        for i, entry in enumerate(pending):
            if nbits * bit_s >= room_s:
                self._wait(pending, i)
                break
            aid, _seq, src, frame, was_delayed = entry
            data = frame.data
            deliver_it = True
            if rules:
                effect = self._effect(rules, names[src], aid, was_delayed)
                if effect == "silence":
                    self._silenced += 1
                    continue
                if effect == "delay":
                    self._delayed += 1
                    self._held.append((aid, _seq, src, frame, True))
                    continue
                if effect == "drop":
                    self._dropped += 1
                    deliver_it = False
                elif effect == "corrupt" and data:
                    b = bytearray(data)
                    k = self._rng.randrange(8 * len(b))
                    b[k >> 3] ^= 1 << (k & 7)
                    data = bytes(b)
                    self._corrupted += 1
            nbits += stuffed_frame_bits(aid, frame.data) if exact else worst[len(data)]
            out = Frame(aid, data, start + (nbits - _IFS_BITS) * bit_s)
            self._frames += 1
            if deliver_it:
                self._deliver(src, out)
            if listeners:
                for fn in listeners:
                    fn(out, names[src])
        busy = nbits * bit_s
        end = start + busy
        loads = self._busy_s
        if len(loads) <= cycle:
            loads.extend([0.0] * (cycle + 1 - len(loads)))
        loads[cycle] += busy
        if end > (cycle + 1) * period + 1e-12:
            self._overruns += 1
        self._busy_until = end
        self._window_done()
        return end

    def _wait(self, pending: list[_Entry], first: int) -> None:
        """``pending[first:]`` did not fit in the cycle: they wait (babble frames are
        overwritten by the babbler's next ones)."""
        keep = [e for e in pending[first:] if e[1] >= 0]  # babble: negative sequence
        self._waited += len(keep)
        self._waiting = keep

    def _merge_waiting(self, pending: list[_Entry]) -> None:
        """Add the frames waiting from the last window to ``pending``; a newer frame of
        the same sender and id overwrites a waiting one."""
        waiting = self._waiting
        self._waiting = []
        if pending:
            newer = {(e[2], e[0]) for e in pending}
            kept = [e for e in waiting if (e[2], e[0]) not in newer]
            self._overwritten += len(waiting) - len(kept)
            waiting = kept
        pending.extend(waiting)

    def _effect(self, rules: list[BusFault], sender: str, aid: int, was_delayed: bool) -> str:
        rng = self._rng
        for r in rules:
            if r.kind == "babble" or not r.matches(sender, aid):
                continue
            if r.kind == "delay" and was_delayed:
                continue
            if r.probability >= 1.0 or rng.random() < r.probability:
                return r.kind
        return ""

    def _babble(self, rules: list[BusFault], pending: list[_Entry], t0: float) -> None:
        rng = self._rng
        for r in rules:
            if r.kind != "babble":
                continue
            count = r.count
            if r.rate_hz is not None:
                # the frames the rate asks for since start_s, at most a period's worth
                # of the shortest frame (a transmit buffer refilled as it empties)
                key = self.faults.index(r)
                due = math.floor((t0 - r.start_s) * r.rate_hz + 1e-9) + 1
                done = self._babble_due.get(key, 0)
                cap = math.ceil(self.period_s * self.bitrate / _MIN_FRAME_BITS)
                count = min(due - done, cap)
                self._babble_due[key] = due
                if count <= 0:
                    continue
            if r.sender not in self._names:
                raise ConfigurationError(
                    f"babble sender must be an endpoint of this bus, got {r.sender!r}"
                )
            if r.probability < 1.0 and rng.random() >= r.probability:
                continue
            src = self._names.index(r.sender)
            for _ in range(count):
                self._seq += 1
                pending.append(
                    (r.babble_id, -self._seq, src, Frame(r.babble_id, rng.randbytes(8)), True)
                )
                self._babbled += 1

    # --- results --------------------------------------------------------------------
    @property
    def stats(self) -> BusStats:
        """Counts so far (a snapshot)."""
        p = self.period_s
        return BusStats(
            frames=self._frames,
            dropped=self._dropped,
            crc_errors=self._corrupted,
            load_pct_per_cycle=tuple(100.0 * b / p for b in self._busy_s),
            overruns=self._overruns,
            delayed=self._delayed,
            silenced=self._silenced,
            babbled=self._babbled,
            windows=self._windows,
            waited=self._waited,
            overwritten=self._overwritten,
        )

    def queued(self) -> int:
        """Frames waiting for the next window."""
        return len(self._pending) + len(self._held) + len(self._waiting)

