"""SecOC in the engine, and attacks on the bus as scenario entries (docs/design.md §20).

:func:`install` gives every participant of an :class:`~ftcnet.sim.engine.Engine` a
:class:`~ftcnet.fieldbus.secoc.SecureEndpoint` when the scenario has ``[bus.secoc]``,
and attaches an :class:`Attacker` endpoint when it has ``[[bus.attacks]]``;
:func:`check` validates both, :func:`key_path` resolves the key file,
:func:`security_events` and :func:`security_counts` report what the receivers
rejected. The attacker knows the DBC, E2E and the SecOC layout but not the keys, reads
every frame and, inside each attack's interval, queues its frames before the genuine
senders' in each transmit window. Its kinds (``forge``, ``replay``, ``flood``,
``counter-steal``) are those of :class:`~ftcnet.sim.scenario.AttackSpec`; the threat
model and the targets: docs/design.md §20.4.
"""

from __future__ import annotations

import random
from collections import deque
from typing import TYPE_CHECKING, Any

from ftcnet.errors import InputError, ScenarioError

if TYPE_CHECKING:
    from ftcnet.fieldbus import Codec, Endpoint, Frame
    from ftcnet.fieldbus.secoc import SecureEndpoint
    from ftcnet.sim.engine import Engine
    from ftcnet.sim.result import EventRecord
    from ftcnet.sim.scenario import AttackSpec, Scenario

__all__ = ["Attacker", "check", "install", "key_path", "security_counts", "security_events"]

#: Security events kept in a result per receiver (the counts are complete).
MAX_EVENTS_PER_RECEIVER = 200


def key_path(key_file: str) -> str:
    """Where a scenario's ``key_file`` is: as given if absolute or found from the current
    folder, else in the package's ``scenarios/`` folder (the shipped scenarios name
    ``keys/test_rig.keys``; :func:`~ftcnet.sim.load_scenario` already made a path
    relative to the scenario file absolute).

    Parameters
    ----------
    key_file : str
        The scenario's ``bus.secoc.key_file``.

    Returns
    -------
    str
        The path to read (``key_file`` itself when neither exists: the reader reports it).
    """
    from importlib import resources
    from pathlib import Path

    p = Path(key_file)
    try:  # a name too long or with a NUL byte: KeyRing.load says what is wrong
        if p.is_absolute() or p.exists():
            return key_file
        shipped = Path(str(resources.files("ftcnet") / "scenarios")) / p
        return str(shipped) if shipped.exists() else key_file
    except (OSError, ValueError):
        return key_file


def check(s: Scenario, source: str) -> None:
    """The scenario's ``[bus.secoc]`` and ``[[bus.attacks]]`` rules (ScenarioError).

    Parameters
    ----------
    s : Scenario
        The scenario.
    source : str
        Where it came from, for the messages.

    Raises
    ------
    ScenarioError
        An attack on a message SecOC does not protect, one that ends after the run, one
        that sets an unknown signal or a value outside the signal's range, or a key file
        that is missing, bad or lacks a sender's key.
    """
    from ftcnet.fieldbus import Codec
    from ftcnet.fieldbus.keys import KEY_FILE_ENV, KeyRing
    from ftcnet.fieldbus.secoc import PROTECTED_MESSAGES, SecOC

    codec = Codec()
    names = {sp.name: sp for sp in codec.specs if sp.base in PROTECTED_MESSAGES}
    for i, a in enumerate(s.bus.attacks):
        key = f"bus.attacks[{i}]"
        sp = names.get(a.message)
        if sp is None:
            raise ScenarioError(f"{source}: {key}.message: must be one of {sorted(names)}, "
                                f"got {a.message!r}")
        if a.end_s > s.duration_s:
            raise ScenarioError(f"{source}: {key}.end_s: must be <= duration_s "
                                f"({s.duration_s!r} s), got {a.end_s!r}")
        sigs = {x.name for x in sp.signals} - {"crc", "alive"}
        for name, value in a.signals.items():
            if name not in sigs:
                raise ScenarioError(f"{source}: {key}.signals.{name}: must be a signal of "
                                    f"{a.message} ({sorted(sigs)})")
            sig = sp.signal(name)
            if not sig.minimum <= value <= sig.maximum:
                raise ScenarioError(f"{source}: {key}.signals.{name}: must be in "
                                    f"[{sig.minimum:g}, {sig.maximum:g}], got {value!r}")
    if s.bus.secoc is not None:
        import os

        try:
            ring = KeyRing.resolve(key_path(s.bus.secoc.key_file))
            assert ring is not None
            SecOC(ring, codec.specs)
        except InputError as exc:
            where = (f"the key file of ${KEY_FILE_ENV}" if os.environ.get(KEY_FILE_ENV)
                     else "bus.secoc.key_file")
            raise ScenarioError(f"{source}: {where}: {exc}") from None


def install(engine: Engine) -> None:
    """Wrap the engine's endpoints in SecOC and add its attacker (per the scenario).

    Parameters
    ----------
    engine : Engine
        The engine, its endpoints not wrapped yet (it calls this once, when built).

    Raises
    ------
    TypeError
        The endpoints are wrapped already.
    """
    sc = engine.scenario
    engine.attacker = None
    if sc.bus.secoc is not None:
        from ftcnet.fieldbus.bus import Endpoint
        from ftcnet.fieldbus.keys import KeyRing
        from ftcnet.fieldbus.secoc import SecOC, SecureEndpoint

        ring = KeyRing.resolve(key_path(sc.bus.secoc.key_file))
        assert ring is not None
        secoc = SecOC(ring, engine.codec.specs)
        expire = 0.5 * sc.period_s
        codec = engine.codec
        # what each consumes (the coordinator: the nodes' frames; a node: SYNC, its CMD,
        # the peers' STATUS and COND), acceptance filters or not
        coord_rx = [sp.arbitration_id for sp in codec.specs if sp.sender != "COORD"]
        # the engine's own endpoints, not wrapped yet (install runs once, from _build)
        plain = [engine.coord_ep, *engine.node_eps]
        if not all(isinstance(e, Endpoint) for e in plain):
            raise TypeError("install: the engine's endpoints are wrapped already")
        coord_ep, *node_eps = (e for e in plain if isinstance(e, Endpoint))
        coord = SecureEndpoint(coord_ep, secoc, expire_s=expire,
                               consumes=coord_rx, period_s=sc.period_s)
        nodes = [
            SecureEndpoint(e, secoc, expire_s=expire, consumes=_node_consumes(codec, n),
                           period_s=sc.period_s)
            for e, n in zip(node_eps, sorted(a.node for a in sc.actuators),
                            strict=True)]
        for e in (coord, *nodes):
            e.rx.max_events = MAX_EVENTS_PER_RECEIVER
        # the coordinator's signs of life and foreign ids come from the raw frames
        coord.observer = engine.coordinator.observe
        engine.coordinator.observes_raw = True
        # the engine only sends and drains: a SecureEndpoint does both like an Endpoint
        engine.coord_ep = coord
        engine.node_eps = list(nodes)
        engine._node_io = list(zip(engine.nodes, engine.node_eps, strict=True))
    if sc.bus.attacks:
        from ftcnet.sim.wiring import run_seeds

        seed = run_seeds(sc).bus ^ 0x5EC0C
        engine.attacker = Attacker(engine.bus.endpoint("attacker"), engine.codec,
                                   sc.bus.attacks, sc.period_s, seed)


def _node_consumes(codec: Codec, node: int) -> list[int]:
    peers = [m for m in codec.nodes if m != node]
    return [codec.arbitration_id("SYNC"), codec.arbitration_id("CMD", node),
            *(codec.arbitration_id(b, m) for b in ("STATUS", "COND") for m in peers)]


def _receivers(engine: Engine) -> list[tuple[str, int, SecureEndpoint]]:
    from ftcnet.fieldbus.secoc import SecureEndpoint

    out: list[tuple[str, int, SecureEndpoint]] = []
    if isinstance(engine.coord_ep, SecureEndpoint):
        out.append(("coordinator", 0, engine.coord_ep))
    for node, ep in zip(engine.nodes, engine.node_eps, strict=True):
        if isinstance(ep, SecureEndpoint):
            out.append((f"node{node.node_id}", int(node.node_id), ep))
    return out


def security_events(engine: Engine) -> list[EventRecord]:
    """One ``security`` event per rejected frame (the first ones of each receiver).

    Parameters
    ----------
    engine : Engine
        The engine after its run.

    Returns
    -------
    list[EventRecord]
        The events, receiver by receiver (none without SecOC).
    """
    from ftcnet.sim.result import EventRecord

    out = []
    for name, node, ep in _receivers(engine):
        ep.rx.flush()
        for ev in ep.rx.events:
            out.append(EventRecord(ev.t_s, "security", node, None, {
                "reason": ev.reason, "id": f"0x{ev.arbitration_id:03X}", "receiver": name}))
    return out


def security_counts(engine: Engine) -> dict[str, int] | None:
    """Accepted and rejected frames by reason, summed over the receivers (None: off).

    Parameters
    ----------
    engine : Engine
        The engine after its run.

    Returns
    -------
    dict[str, int] | None
        Count by reason (and ``attack_frames``, the attacker's frames), or None without
        SecOC.
    """
    recs = _receivers(engine)
    if not recs:
        return None
    total: dict[str, int] = {}
    for _name, _node, ep in recs:
        ep.rx.flush()
        for k, v in ep.rx.counts.items():
            total[k] = total.get(k, 0) + v
    a = engine.attacker
    if a is not None:
        total["attack_frames"] = a.sent
    return total


class Attacker:
    """A participant that forges, replays, floods and steals counters (see the module).

    Parameters
    ----------
    endpoint : Endpoint
        Its endpoint on the bus (no acceptance filter: it reads everything).
    codec : Codec
        The DBC's codec.
    attacks : list[AttackSpec]
        The scenario's attacks.
    period_s : float
        The control period.
    seed : int
        Seed of its random MACs and values.
    """

    def __init__(self, endpoint: Endpoint, codec: Codec, attacks: list[AttackSpec],
                 period_s: float, seed: int) -> None:
        from ftcnet.fieldbus.secoc import SEC_ID_OFFSET

        self.endpoint = endpoint
        self.codec = codec
        self.attacks = list(attacks)
        self.period_s = float(period_s)
        self._rng = random.Random(seed)
        self._off = SEC_ID_OFFSET
        # what it saw: last genuine frame per id, and (time, frame) history for replays
        self._last: dict[int, Frame] = {}
        self._hist: dict[int, deque[tuple[float, Frame]]] = {}
        self._watch = set()
        for a in self.attacks:
            sp = codec.spec(*_base_node(a.message))
            self._watch |= {sp.arbitration_id, sp.arbitration_id + SEC_ID_OFFSET}
        #: Frames it sent.
        self.sent = 0

    def _observe(self) -> None:
        for f in self.endpoint.drain():
            aid = f.arbitration_id
            self._last[aid] = f
            if aid in self._watch:
                h = self._hist.setdefault(aid, deque())
                h.append((f.timestamp, f))
                lag = max((a.lag_s for a in self.attacks), default=1.0)
                while h and h[0][0] < f.timestamp - lag - 2 * self.period_s:
                    h.popleft()

    def inject(self, t_s: float, window: int) -> None:
        """Queue this window's attack frames (window 0: the coordinator's, 1: nodes').

        Parameters
        ----------
        t_s : float
            The period's start, s.
        window : int
            0 (the coordinator's transmit window) or 1 (the nodes').
        """
        self._observe()
        for a in self.attacks:
            if not a.start_s <= t_s < a.end_s:
                continue
            base, node = _base_node(a.message)
            sender_window = 0 if base in ("SYNC", "CMD") else 1
            if window != sender_window:
                continue
            for f in self._frames(a, base, node, t_s):
                self.endpoint.send(f)
                self.sent += 1

    def _frames(self, a: AttackSpec, base: str, node: int | None, t_s: float) -> list[Frame]:
        from ftcnet.fieldbus.frame import Frame

        aid = self.codec.arbitration_id(base, node)
        if a.kind == "replay":
            h = self._hist.get(aid, ())
            h2 = self._hist.get(aid + self._off, ())
            lo, hi = t_s - a.lag_s, t_s - a.lag_s + self.period_s
            old = sorted((p for p in (*h, *h2) if lo <= p[0] < hi), key=lambda p: p[0])
            return [Frame(f.arbitration_id, bytes(f.data), t_s) for _, f in old]
        last = self._last.get(aid)
        if last is None:
            return []
        n = a.rate if a.kind == "flood" else 1
        skip = a.skip if a.kind == "counter-steal" else 1
        out = []
        for k in range(n):
            if a.kind == "counter-steal":
                data = bytearray(last.data)
            else:
                data = bytearray(self._forged_payload(a, base, node, last, random_rest=(
                    a.kind == "flood" and k > 0)))
            spec = self.codec.spec(base, node)
            if spec.e2e:
                from ftcnet.fieldbus.crc import e2e_crc

                alive = ((last.data[1] & 0x0F) + skip) % 15
                data[1] = (data[1] & 0xF0) | alive
                data[0] = e2e_crc(aid, data)
            out.append(Frame(aid, bytes(data), t_s))
            if a.mac == "random":
                out.append(self._fake_pdu(aid, bytes(data), skip, t_s))
        return out

    def _forged_payload(self, a: AttackSpec, base: str, node: int | None, last: Frame,
                        random_rest: bool) -> bytes:
        d = self.codec.decode(last, check_crc=False)
        sig: dict[str, Any] = {k: v for k, v in d.signals.items() if k not in ("crc", "alive")}
        spec = self.codec.spec(base, node)
        if random_rest:
            for s in spec.signals:
                if s.name in sig and s.enum is None and s.name not in a.signals:
                    sig[s.name] = self._rng.uniform(s.minimum, s.maximum) if not s.integer \
                        else self._rng.randint(int(s.minimum), int(s.maximum))
        sig.update(a.signals)
        for s in spec.signals:
            if s.integer and s.name in a.signals:
                sig[s.name] = round(sig[s.name])
        return bytes(self.codec.encode(base, node, sig).data)

    def _fake_pdu(self, aid: int, data: bytes, skip: int, t_s: float) -> Frame:
        from ftcnet.fieldbus.frame import Frame
        from ftcnet.fieldbus.secoc import SecOC

        sec = self._last.get(aid + self._off)
        fv = ((sec.data[0] if sec is not None else 0) + skip) & 0xFF
        mac = self._rng.getrandbits(24).to_bytes(3, "big")
        return Frame(aid + self._off, bytes((fv,)) + mac + bytes((SecOC.link(aid, data),)), t_s)


def _base_node(message: str) -> tuple[str, int | None]:
    base, _, n = message.partition("_")
    return base, (int(n) if n else None)
