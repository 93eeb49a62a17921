"""Authenticated frames after AUTOSAR SecOC (docs/design.md §20).

Every safety-relevant frame (SYNC, EMCY, CMD, STATUS, COND, HEARTBEAT) is followed on
the bus by its *cryptographic PDU*: id ``X + 0x10`` (:data:`SEC_ID_OFFSET`), 5 bytes
(the ``SEC*`` messages of ``ftcnet.dbc``): the truncated freshness value, the 24-bit
truncated CMAC-AES-128 (:func:`cmac_aes128`, from the ``cryptography`` package) and a
message link (byte layout: docs/design.md §20.2). :class:`SecOCTransmitter` counts the
freshness per id; :class:`SecOCReceiver` reconstructs it, verifies the MAC and passes a
frame up only when it verifies (a forged frame never advances its state; a frame that
verifies with an old counter is a replay), counting every rejection by reason
(:data:`REJECT_REASONS`, :class:`SecurityEvent`). :class:`SecOC` memoizes MACs by (id,
payload, freshness) in a bounded table; :class:`SecureEndpoint` puts the stack on a
bus endpoint. Profile, verification attempts and pairing: docs/design.md §20.1-§20.2.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Final

from cryptography.hazmat.primitives.ciphers import algorithms
from cryptography.hazmat.primitives.cmac import CMAC

from ftcnet.errors import ConfigurationError
from ftcnet.fieldbus.crc import crc8_sae_j1850
from ftcnet.fieldbus.database import MessageSpec, message_specs
from ftcnet.fieldbus.frame import Frame
from ftcnet.fieldbus.frame import new_tuple as _new
from ftcnet.fieldbus.keys import KeyRing

if TYPE_CHECKING:
    from ftcnet.fieldbus.bus import Endpoint
    from ftcnet.fieldbus.freshness import FreshnessStore

__all__ = [
    "FV_MAX",
    "MAC_BYTES",
    "PROTECTED_MESSAGES",
    "REJECT_REASONS",
    "SEC_DLC",
    "SEC_ID_OFFSET",
    "SecOC",
    "SecOCReceiver",
    "SecOCTransmitter",
    "SecureEndpoint",
    "SecurityEvent",
    "cmac_aes128",
]

#: Id of a frame's cryptographic PDU: the frame's id plus this.
SEC_ID_OFFSET: Final = 0x10
#: Payload bytes of a cryptographic PDU.
SEC_DLC: Final = 5
#: Bytes of the truncated MAC (24 bits, SecOC profile 1).
MAC_BYTES: Final = 3
#: Base names of the messages SecOC protects.
PROTECTED_MESSAGES: frozenset[str] = frozenset(
    {"SYNC", "EMCY", "CMD", "STATUS", "COND", "HEARTBEAT"})
#: Why a receiver rejected a frame (the keys of :attr:`SecOCReceiver.counts`).
REJECT_REASONS: tuple[str, ...] = (
    "bad_mac",          # a cryptographic PDU whose MAC fits no authentic PDU
    "replay",           # authentic, but its freshness is not newer than the last one
    "unauthenticated",  # an authentic PDU no valid cryptographic PDU came for
    "unpaired",         # a cryptographic PDU no authentic PDU came for
    "malformed",        # a cryptographic PDU of the wrong length
)
#: The largest full freshness value (32 bits); the keys must be renewed before it.
FV_MAX: Final = 0xFFFF_FFFF
_FV_MAX: Final = FV_MAX
_CACHE_MAX: Final = 4096


def cmac_aes128(key: bytes, message: bytes) -> bytes:
    """The full 16-byte CMAC-AES-128 of ``message`` (NIST SP 800-38B, RFC 4493).

    Parameters
    ----------
    key : bytes
        The AES-128 key, 16 bytes.
    message : bytes
        The message.

    Returns
    -------
    bytes
        The MAC, 16 bytes.
    """
    c = CMAC(algorithms.AES(key))
    c.update(message)
    return c.finalize()


@dataclass(frozen=True)
class SecurityEvent:
    """One rejected frame.

    Attributes
    ----------
    t_s : float
        The frame's timestamp.
    arbitration_id : int
        The authentic frame's id (for a cryptographic PDU, its id minus 0x10).
    reason : str
        One of :data:`REJECT_REASONS`.
    """

    t_s: float
    arbitration_id: int
    reason: str


class SecOC:
    """Keys and MACs of the protected messages of a DBC (shared by senders and receivers).

    Parameters
    ----------
    keyring : KeyRing
        The rig's keys; every sender of a protected message needs one.
    specs : Iterable[MessageSpec] | None
        The DBC's messages (the package's by default).
    """

    def __init__(self, keyring: KeyRing, specs: Iterable[MessageSpec] | None = None) -> None:
        self.keyring = keyring
        specs = tuple(message_specs() if specs is None else specs)
        by_id = {s.arbitration_id: s for s in specs}
        self._alg: dict[int, algorithms.AES] = {}
        for s in specs:
            if s.base not in PROTECTED_MESSAGES:
                continue
            sec = by_id.get(s.arbitration_id + SEC_ID_OFFSET)
            if sec is None or sec.dlc != SEC_DLC:
                raise ConfigurationError(
                    f"DBC: {s.name} must have a cryptographic PDU SEC{s.name} at id "
                    f"0x{s.arbitration_id + SEC_ID_OFFSET:03X} with {SEC_DLC} bytes"
                )
            self._alg[s.arbitration_id] = algorithms.AES(keyring.key(s.sender))
        #: Ids of the authentic PDUs SecOC protects.
        self.protected_ids: frozenset[int] = frozenset(self._alg)
        #: Ids of their cryptographic PDUs.
        self.sec_ids: frozenset[int] = frozenset(a + SEC_ID_OFFSET for a in self._alg)
        self._cache: dict[tuple[int, bytes, int], bytes] = {}

    def mac(self, arbitration_id: int, payload: bytes, freshness: int) -> bytes:
        """The truncated MAC (3 bytes) of one authentic PDU with its full freshness.

        Parameters
        ----------
        arbitration_id : int
            The authentic PDU's id (a protected one).
        payload : bytes
            Its data bytes.
        freshness : int
            Its full freshness value, 0 .. 2**32 - 1.

        Returns
        -------
        bytes
            The first :data:`MAC_BYTES` bytes of the CMAC over id (2 bytes, big-endian),
            payload and freshness (4 bytes, big-endian).
        """
        key = (arbitration_id, payload, freshness)
        m = self._cache.get(key)
        if m is None:
            c = CMAC(self._alg[arbitration_id])
            c.update(arbitration_id.to_bytes(2, "big") + payload
                     + freshness.to_bytes(4, "big"))
            m = c.finalize()[:MAC_BYTES]
            if len(self._cache) >= _CACHE_MAX:
                self._cache.clear()
            self._cache[key] = m
        return m

    @staticmethod
    def link(arbitration_id: int, payload: bytes) -> int:
        """The message link of an authentic PDU (CRC-8 SAE J1850 over id and payload).

        Parameters
        ----------
        arbitration_id : int
            The authentic PDU's id.
        payload : bytes
            Its data bytes.

        Returns
        -------
        int
            The link, 0 .. 255 (the id as 2 bytes, little-endian, then the payload).
        """
        return crc8_sae_j1850(arbitration_id.to_bytes(2, "little") + payload)


class SecOCTransmitter:
    """The sender side: numbers each protected frame and builds its cryptographic PDU.

    Parameters
    ----------
    secoc : SecOC
        Keys and MACs.
    store : FreshnessStore | None
        The participant's freshness file (a rig's, §20.6): the counters go on after
        the values reserved in earlier sessions, and each block is reserved there
        before its first value goes out. None: every session counts from 1.
    """

    def __init__(self, secoc: SecOC, store: FreshnessStore | None = None) -> None:
        self.secoc = secoc
        self._fv: dict[int, int] = {}
        self._store = store
        if store is not None:
            self._fv.update(store.tx)

    def protect(self, frame: Frame) -> tuple[Frame, ...]:
        """``(frame, its cryptographic PDU)``, or ``(frame,)`` for an unprotected id.

        Parameters
        ----------
        frame : Frame
            The authentic frame.

        Returns
        -------
        tuple[Frame, ...]
            The frames to send, in that order (the cryptographic PDU at id
            ``id + SEC_ID_OFFSET``, the same timestamp).

        Raises
        ------
        ConfigurationError
            The id's freshness would pass 2**32 - 1 (the keys must be renewed).
        """
        aid, data, t = frame
        s = self.secoc
        if aid not in s.protected_ids:
            return (frame,)
        fv = self._fv.get(aid, 0) + 1
        if fv > _FV_MAX:
            raise ConfigurationError(
                f"SecOC freshness of id 0x{aid:03X} must stay below 2^32: renew the keys")
        self._fv[aid] = fv
        st = self._store
        if st is not None and fv > st.tx.get(aid, 0):
            st.reserve(aid, fv)
        data = bytes(data)
        sec = bytes((fv & 0xFF,)) + s.mac(aid, data, fv) + bytes((s.link(aid, data),))
        return (frame, _new(Frame, (aid + SEC_ID_OFFSET, sec, t)))


class SecOCReceiver:
    """The receiver side: pairs, verifies and passes on authentic frames.

    Feed every received frame to :meth:`receive`; it returns the authentic frames that
    verified (usually the one just completed by its cryptographic PDU) and passes
    frames of other ids through. Rejections are counted per reason
    (:attr:`counts`) and logged (:attr:`events`, the first ``max_events``).

    Parameters
    ----------
    secoc : SecOC
        Keys and MACs.
    expire_s : float
        A half of a pair waits this long (by frame timestamps) for its other half.
    verify_attempts : int
        Freshness epochs tried per cryptographic PDU (1: only the next 255 values).
    max_pending : int
        Halves kept per id; the oldest go first (a flood beyond a bus's capacity).
    max_events : int
        Security events kept (counts go on).
    on_event : Callable[[SecurityEvent], None] | None
        Called with every rejection.
    period_s : float
        The control period: a sender's counter runs on by at most two values a period
        (timestamps of the frames), which bounds the freshness values tried.
    consumes : Iterable[int] | None
        The protected ids this participant consumes (its SecOC Rx configuration); the
        frames of the other protected ids and their PDUs are dropped unverified (a
        participant that never sees a sender's frames has no freshness to check them
        against). None: every protected id.
    store : FreshnessStore | None
        The participant's freshness file (a rig's, §20.6): the last values accepted in
        earlier sessions, below which every frame is a replay; saved as frames are
        accepted and by :meth:`flush`. None: every session starts with no state.
    resync_attempts : int
        Freshness epochs tried for the first frame of an id after ``store`` gave its
        last value (a sender may have run on by a reserved block since).
    """

    def __init__(
        self, secoc: SecOC, *, expire_s: float = 0.005, verify_attempts: int = 3,
        max_pending: int = 128, max_events: int = 1000,
        on_event: Callable[[SecurityEvent], None] | None = None,
        consumes: Iterable[int] | None = None, period_s: float = 0.01,
        store: FreshnessStore | None = None, resync_attempts: int = 16,
    ) -> None:
        self.secoc = secoc
        ids = secoc.protected_ids if consumes is None else (
            frozenset(consumes) & secoc.protected_ids)
        self._ids = ids
        self._sec_ids = frozenset(i + SEC_ID_OFFSET for i in ids)
        self._ignored = (secoc.protected_ids | secoc.sec_ids) - ids - self._sec_ids
        self.expire_s = float(expire_s)
        self.verify_attempts = int(verify_attempts)
        self.max_pending = int(max_pending)
        self.max_events = int(max_events)
        self.on_event = on_event
        self.period_s = float(period_s)
        self._last: dict[int, int] = {}
        self._t: dict[int, float] = {}
        self._store = store
        self.resync_attempts = int(resync_attempts)
        if store is not None:
            self._last.update(store.rx)
        self._auth: dict[int, list[Frame]] = {}
        self._sec: dict[int, list[Frame]] = {}
        #: Accepted frames, freshness values skipped (lost), and rejections by reason.
        self.counts: dict[str, int] = {"accepted": 0, "lost": 0,
                                       **dict.fromkeys(REJECT_REASONS, 0)}
        #: The first ``max_events`` rejections.
        self.events: list[SecurityEvent] = []

    @property
    def rejected(self) -> int:
        """Frames rejected, every reason."""
        c = self.counts
        return sum(c[r] for r in REJECT_REASONS)

    def _reject(self, t_s: float, aid: int, reason: str) -> None:
        self.counts[reason] += 1
        ev = SecurityEvent(float(t_s), aid, reason)
        if len(self.events) < self.max_events:
            self.events.append(ev)
        if self.on_event is not None:
            self.on_event(ev)

    def _expire(self, now: float) -> None:
        limit = now - self.expire_s
        for table, reason in ((self._auth, "unauthenticated"), (self._sec, "unpaired")):
            for aid, lst in table.items():
                while lst and lst[0].timestamp < limit:
                    self._reject(lst.pop(0).timestamp, aid, reason)

    def flush(self) -> None:
        """Count every half still waiting as rejected (the end of a run); save the last
        accepted values to the freshness file, if any."""
        self._expire(float("inf"))
        if self._store is not None:
            self._store.close(self._last)

    def receive(self, frame: Frame) -> list[Frame]:
        """The authentic frames ``frame`` completes (or ``[frame]`` for other ids).

        Parameters
        ----------
        frame : Frame
            The frame received: an authentic PDU, a cryptographic one or another.

        Returns
        -------
        list[Frame]
            The authentic frame verified with its pair, ``[frame]`` for an id outside
            SecOC, or none (a PDU waiting for its pair, one rejected, or one of a protected
            id this receiver does not take).
        """
        aid = frame.arbitration_id
        if self._auth or self._sec:
            self._expire(frame.timestamp)
        if aid in self._ids:
            sec = self._sec.get(aid)
            if sec:
                for c in reversed(sec):
                    if self._verify(aid, frame, c) == _ACCEPTED:
                        sec.remove(c)
                        return [frame]
            self._push(self._auth, aid, frame, "unauthenticated")
            return []
        if aid in self._sec_ids:
            base = aid - SEC_ID_OFFSET
            if len(frame.data) != SEC_DLC:
                self._reject(frame.timestamp, base, "malformed")
                return []
            pend = self._auth.get(base)
            linked = False
            if pend:
                for p in reversed(pend):
                    r = self._verify(base, p, frame)
                    if r == _ACCEPTED:
                        pend.remove(p)
                        return [p]
                    linked = linked or r == _FAILED
            if linked:  # its authentic PDU is here, its MAC fits none: rejected now
                self._classify(base, pend or [], frame)
            else:       # its authentic PDU may still come (a delayed frame)
                self._push(self._sec, base, frame, "unpaired")
            return []
        if aid in self._ignored:
            return []
        return [frame]

    def _push(self, table: dict[int, list[Frame]], aid: int, frame: Frame,
              reason: str) -> None:
        lst = table.setdefault(aid, [])
        lst.append(frame)
        if len(lst) > self.max_pending:
            self._reject(lst.pop(0).timestamp, aid, reason)

    def _verify(self, aid: int, auth: Frame, sec: Frame) -> int:
        """Accept the pair if its MAC verifies with a newer freshness value.

        Returns ``_ACCEPTED``, ``_FAILED`` (linked, MAC wrong) or ``_UNLINKED``.
        """
        s = self.secoc
        data = bytes(auth.data)
        sd = sec.data
        if s.link(aid, data) != sd[4]:
            return _UNLINKED
        mac = bytes(sd[1:4])
        last = self._last.get(aid, 0)
        fv = (last & ~0xFF) | sd[0]
        if fv <= last:
            fv += 0x100
        # the counter can have run on by at most what the time since the last accepted
        # frame allows (two frames a period): a 24-bit MAC that fits by chance (2^-24)
        # then moves it by a few values, never by epochs (a lock-out of the sender)
        t = sec.timestamp
        t_last = self._t.get(aid)
        if t_last is None:
            # the id's first frame: no time to bound the counter by; after a stored
            # last value (an earlier session's), a reserved block may lie between
            most = _FV_MAX
            attempts = self.resync_attempts if last else self.verify_attempts
        else:
            most = last + 2 + int(2.0 * max(0.0, t - t_last) / self.period_s)
            attempts = self.verify_attempts
        for _ in range(attempts):
            if fv > most:
                break
            if s.mac(aid, data, fv) == mac:
                if t_last is not None:  # (not across sessions: a reserved block)
                    self.counts["lost"] += fv - last - 1
                self._last[aid] = fv
                self._t[aid] = t
                self.counts["accepted"] += 1
                if self._store is not None:
                    self._store.accepted(self._last, t)
                return _ACCEPTED
            fv += 0x100
        return _FAILED

    def _classify(self, aid: int, pending: list[Frame], sec: Frame) -> None:
        """Count a rejected cryptographic PDU: a replay if its MAC verifies with an old
        freshness value (the newest at or below the last accepted one with these low
        bits) over a pending authentic PDU, else a bad MAC."""
        s = self.secoc
        sd = sec.data
        mac = bytes(sd[1:4])
        last = self._last.get(aid, 0)
        old = last - ((last - sd[0]) & 0xFF)
        replay = None
        for p in pending:
            data = bytes(p.data)
            if s.link(aid, data) != sd[4]:
                continue
            for j in range(self.verify_attempts):
                fv = old - 0x100 * j
                if fv > 0 and s.mac(aid, data, fv) == mac:
                    replay = p
                    break
            if replay is not None:
                break
        if replay is not None:
            # the replayed authentic PDU is known now: rejected with its PDU
            pending.remove(replay)
            self._reject(replay.timestamp, aid, "replay")  # both frames of the pair
            self._reject(sec.timestamp, aid, "replay")
        else:
            self._reject(sec.timestamp, aid, "bad_mac")


_ACCEPTED: Final = 1
_FAILED: Final = 2
_UNLINKED: Final = 0


class SecureEndpoint:
    """An endpoint whose frames go through SecOC: what a participant's stack does.

    :meth:`send` queues a protected frame and its cryptographic PDU; :meth:`drain`
    returns the received authentic frames that verified (and frames of unprotected
    ids). The wrapped endpoint's other attributes are reachable as before.

    Parameters
    ----------
    endpoint : Endpoint
        The bus endpoint (any backend).
    secoc : SecOC
        Keys and MACs.
    expire_s : float
        :class:`SecOCReceiver`'s pairing time.
    consumes : Iterable[int] | None
        The protected ids the participant consumes (:class:`SecOCReceiver`).
    period_s : float
        The control period (:class:`SecOCReceiver`).
    """

    def __init__(self, endpoint: Endpoint, secoc: SecOC, *, expire_s: float = 0.005,
                 consumes: Iterable[int] | None = None, period_s: float = 0.01) -> None:
        self.endpoint = endpoint
        self.name = endpoint.name
        self.tx = SecOCTransmitter(secoc)
        self.rx = SecOCReceiver(secoc, expire_s=expire_s, consumes=consumes,
                                period_s=period_s)
        #: called with every raw frame received, before verification (None: not
        #: called): a participant's own check of what is on the bus, e.g. the
        #: coordinator's signs of life (:meth:`ftcnet.coordinator.Coordinator.observe`)
        self.observer: Callable[[Frame], object] | None = None

    def send(self, frame: Frame) -> None:
        """Queue ``frame`` (and its cryptographic PDU when its id is protected).

        Parameters
        ----------
        frame : Frame
            The authentic frame.

        Raises
        ------
        ConfigurationError
            As :meth:`SecOCTransmitter.protect`.
        CodecError
            A frame the endpoint refuses (:meth:`ftcnet.fieldbus.bus.Endpoint.send`).
        """
        send = self.endpoint.send
        for f in self.tx.protect(frame):
            send(f)

    def send_all(self, frames: Iterable[Frame]) -> None:
        """Queue several frames, in order.

        Parameters
        ----------
        frames : Iterable[Frame]
            The authentic frames.
        """
        for f in frames:
            self.send(f)

    def drain(self) -> list[Frame]:
        """The verified authentic frames among everything received, in order."""
        out: list[Frame] = []
        receive = self.rx.receive
        observer = self.observer
        for f in self.endpoint.drain():
            if observer is not None:
                observer(f)
            out.extend(receive(f))
        return out

    def __repr__(self) -> str:
        return f"SecureEndpoint({self.endpoint!r})"
