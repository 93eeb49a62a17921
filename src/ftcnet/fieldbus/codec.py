"""The fast codec, compiled once from the message database.

For every message :class:`Codec` generates two small Python functions (source built
from the :class:`~ftcnet.fieldbus.database.MessageSpec`, compiled with ``exec``) with
every start bit, mask, scale and limit inlined as a constant: the encoder checks each
value and ORs ``round((value - offset) / scale) & mask`` into one int, written with
``int.to_bytes``; the decoder shifts and masks one ``int.from_bytes``. The arithmetic is
the one cantools uses (``LinearConversion.numeric_scaled_to_raw`` and
``raw_to_scaled``), so the bytes and values are identical to cantools' strict
``encode_message`` / ``decode_message`` (tested on random signal sets).

Strictness, beyond cantools: enumerated signals accept only members of their enum;
decoding also rejects raw values outside a signal's range and unknown enum values.
For E2E messages ``alive`` and ``crc`` may be omitted: ``alive`` comes from the
``e2e`` sender (else 0) and ``crc`` is computed (:mod:`ftcnet.fieldbus.e2e`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from numbers import Integral, Real
from pathlib import Path
from typing import Any, NamedTuple

from ftcnet.errors import CodecError, E2EError
from ftcnet.fieldbus.database import MessageSpec, SignalSpec, message_specs
from ftcnet.fieldbus.e2e import CRC8_J1850_TABLE, E2ESender, e2e_crc
from ftcnet.fieldbus.frame import Frame
from ftcnet.fieldbus.frame import new_tuple as _new

__all__ = ["Codec", "Decoded"]

SignalValue = int | float
Encoder = Callable[[Mapping[str, Any], int], int]
Decoder = Callable[[bytes], dict[str, Any]]


class Decoded(NamedTuple):
    """A decoded frame: ``name, node, signals = codec.decode(frame)``.

    Attributes
    ----------
    name:
        Base message name (``"STATUS"``).
    node:
        Node 1.. for per-node messages, None for ``SYNC``.
    signals:
        Physical values by signal name; enumerated signals as their IntEnum.
    timestamp:
        The frame's timestamp, in seconds.
    """

    name: str
    node: int | None
    signals: dict[str, Any]
    timestamp: float = 0.0


def _number(value: object, signal: str, message: str) -> int | float:
    """Slow path of the encoder for values that are not exactly int or float."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise CodecError(
            f"{message}.{signal} must be a real number, got {value!r}"
        )
    return int(value) if isinstance(value, Integral) else float(value)


def _out_of_range(message: str, sig: SignalSpec, value: object) -> CodecError:
    unit = f" {sig.unit}" if sig.unit else ""
    if sig.enum is not None:
        allowed = ", ".join(f"{m.name}={m.value}" for m in sig.enum)
        return CodecError(
            f"{message}.{sig.name} must be a {sig.enum.__name__} ({allowed}), got {value!r}"
        )
    return CodecError(
        f"{message}.{sig.name} must be in [{sig.minimum}, {sig.maximum}]{unit}, got {value!r}"
    )


class _Compiled(NamedTuple):
    spec: MessageSpec
    encode: Encoder
    decode: Decoder
    crc: Callable[[bytes], int] | None
    #: the spec's arbitration id, DLC, base name and node, for the hot paths
    arbitration_id: int
    dlc: int
    base: str
    node: int | None


def _compile(spec: MessageSpec) -> _Compiled:
    """Generate and compile the encoder and decoder of one message."""
    ns: dict[str, Any] = {
        "_number": _number,
        "_spec": spec,
        "_bad": _out_of_range,
        "_keys": _check_keys,
        "CodecError": CodecError,
    }
    optional = {"alive", "crc"} if spec.e2e else set()
    required = [s for s in spec.signals if s.name not in optional]
    enc = ["def encode(s, alive):"]
    if spec.e2e:
        # the usual call gives neither alive nor crc: alive comes from the E2E sender
        # (always 0..14) and crc is filled in afterwards; else check them like any signal
        enc += [f"    if len(s) == {len(required)}:", "        acc = (alive & 15) << 8",
                "    else:", "        _keys(_spec, s)", "        acc = 0"]
    else:
        enc += [f"    if len(s) != {len(required)}:", "        _keys(_spec, s)", "    acc = 0"]
    # the decoder binds each value to a local and returns one dict display at the end
    dec = ["def decode(d):", "    v = int.from_bytes(d, 'little')"]
    for i, sig in enumerate(spec.signals):
        mask = (1 << sig.length) - 1
        x = f"x{i}"
        tol = abs(sig.scale) * 1e-6  # cantools' range tolerance
        lo, hi = sig.minimum - tol, sig.maximum + tol
        ns[f"S{i}"] = sig
        ind = "    "
        if sig.name in optional:
            ind = "        "
            enc.append(f"    if {sig.name!r} in s:")
            enc.append(f"{ind}{x} = s[{sig.name!r}]")
        else:
            enc += [
                "    try:",
                f"        {x} = s[{sig.name!r}]",
                "    except KeyError:",
                "        _keys(_spec, s)",
            ]
        enc += [
            f"{ind}if {x}.__class__ is not int and {x}.__class__ is not float:",
            f"{ind}    {x} = _number({x}, {sig.name!r}, {spec.name!r})",
        ]
        if sig.enum is not None:
            ns[f"E{i}"] = frozenset(int(m) for m in sig.enum)
            ns[f"M{i}"] = {int(m): m for m in sig.enum}
            enc += [f"{ind}if {x} not in E{i}:", f"{ind}    raise _bad({spec.name!r}, S{i}, {x})"]
        else:
            enc += [f"{ind}if not ({lo!r} <= {x} <= {hi!r}):",
                    f"{ind}    raise _bad({spec.name!r}, S{i}, {x})"]
        # cantools: round((value - offset) / scale); x - 0 == x exactly, so drop it
        if sig.integer:
            raw = f"round({x})" if sig.offset == 0 else f"round({x} - {int(sig.offset)})"
        elif sig.offset == 0:
            raw = f"round({x} / {sig.scale!r})"
        else:
            raw = f"round(({x} - {sig.offset!r}) / {sig.scale!r})"
        if sig.name in optional:  # replaces the default put in above
            keep = ~(mask << sig.start)
            enc.append(f"{ind}acc = (acc & {keep}) | (({raw} & {mask}) << {sig.start})")
        else:
            enc.append(f"    acc |= ({raw} & {mask}) << {sig.start}")
        # decoder
        dec.append(f"    r = (v >> {sig.start}) & {mask}")
        if sig.signed:
            dec += [f"    if r & {1 << (sig.length - 1)}:", f"        r -= {1 << sig.length}"]
        if sig.enum is not None:
            dec += [
                "    try:",
                f"        {x} = M{i}[r]",
                "    except KeyError:",
                f"        raise _bad({spec.name!r}, S{i}, r) from None",
            ]
            continue
        if sig.integer:
            val = "r" if sig.offset == 0 else f"r + {int(sig.offset)}"
        elif sig.offset == 0 and sig.scale > 0:
            # r * scale + 0 == r * scale exactly: the product is never -0.0 here
            val = f"r * {sig.scale!r}"
        else:
            val = f"r * {sig.scale!r} + {sig.offset!r}"
        raw_lo = -(1 << (sig.length - 1)) if sig.signed else 0
        raw_hi = (1 << (sig.length - 1)) - 1 if sig.signed else mask
        full = (raw_lo * sig.scale + sig.offset >= lo) and (raw_hi * sig.scale + sig.offset <= hi)
        dec.append(f"    {x} = {val}")
        if not full:  # a raw range wider than the signal's: check it
            dec += [f"    if not ({lo!r} <= {x} <= {hi!r}):",
                    f"        raise _bad({spec.name!r}, S{i}, {x})"]
    enc.append("    return acc")
    items = ", ".join(f"{sig.name!r}: x{i}" for i, sig in enumerate(spec.signals))
    dec.append(f"    return {{{items}}}")
    source = "\n".join(enc) + "\n\n" + "\n".join(dec) + "\n"
    if spec.e2e:
        # the E2E CRC unrolled, from the register state after the data id's two bytes
        # (e2e_crc is the loop this must equal; tested)
        t = CRC8_J1850_TABLE
        aid = spec.arbitration_id
        state = t[t[0xFF ^ (aid & 0xFF)] ^ ((aid >> 8) & 0xFF)]
        ns["T"] = t
        lines = ["def crc(d):", f"    c = T[{state} ^ d[1]]"]
        lines += [f"    c = T[c ^ d[{k}]]" for k in range(2, spec.dlc)]
        lines.append("    return c ^ 255")
        source += "\n" + "\n".join(lines) + "\n"
    exec(compile(source, f"<ftcnet codec {spec.name}>", "exec"), ns)
    return _Compiled(spec, ns["encode"], ns["decode"], ns.get("crc"), spec.arbitration_id,
                     spec.dlc, spec.base, spec.node)


def _check_keys(spec: MessageSpec, signals: Mapping[str, Any]) -> None:
    """Raise for missing or unknown signals (the encoder's slow path)."""
    if not isinstance(signals, Mapping):
        raise CodecError(f"signals for {spec.name} must be a mapping, got {signals!r}")
    names = {s.name for s in spec.signals}
    unknown = sorted(set(signals) - names)
    if unknown:
        raise CodecError(
            f"signals {unknown} are not in {spec.name}; it has {sorted(names)}"
        )
    optional = {"alive", "crc"} if spec.e2e else set()
    missing = sorted(names - optional - set(signals))
    if missing:
        raise CodecError(f"signals {missing} are missing for {spec.name}")


class Codec:
    """Encoder and decoder of every message of the DBC, compiled once.

    Parameters
    ----------
    dbc_path:
        A DBC file; the package's ``ftcnet.dbc`` when None.

    Examples
    --------
    >>> codec = Codec()
    >>> f = codec.encode("HEARTBEAT", node=2, signals={"node_state": 5})
    >>> f.arbitration_id, f.data
    (1794, b'\\x05')
    >>> codec.decode(f).signals["node_state"].name
    'OPERATIONAL'
    """

    def __init__(self, dbc_path: str | Path | None = None) -> None:
        specs = message_specs(dbc_path)
        self._by_key: dict[tuple[str, int | None], _Compiled] = {}
        self._by_id: dict[int, _Compiled] = {}
        for spec in specs:
            if spec.e2e:
                for name, start, length in (("crc", 0, 8), ("alive", 8, 4)):
                    s = spec.signal(name)
                    if (s.start, s.length) != (start, length):
                        raise CodecError(
                            f"{spec.name}.{name} must be at bit {start} with {length} bits "
                            f"for E2E, got bit {s.start} with {s.length}"
                        )
            c = _compile(spec)
            self._by_key[(spec.base, spec.node)] = c
            self._by_id[spec.arbitration_id] = c
        self.specs: tuple[MessageSpec, ...] = specs
        self._cache: dict[int, tuple[bytes, str, int | None, dict[str, Any], bool | None]] = {}
        self.e2e_ids: frozenset[int] = frozenset(s.arbitration_id for s in specs if s.e2e)
        self.nodes: tuple[int, ...] = tuple(
            sorted({s.node for s in specs if s.node is not None})
        )

    # --- lookup ---------------------------------------------------------------------
    def spec(self, message: str, node: int | None = None) -> MessageSpec:
        """The description of ``message`` (base name) for ``node``."""
        return self._lookup(message, node).spec

    def spec_by_id(self, arbitration_id: int) -> MessageSpec:
        """The description of the message with ``arbitration_id``."""
        c = self._by_id.get(arbitration_id)
        if c is None:
            raise CodecError(f"arbitration id 0x{arbitration_id:03X} is not in the database")
        return c.spec

    def arbitration_id(self, message: str, node: int | None = None) -> int:
        """The CAN id of ``message`` for ``node``."""
        return self._lookup(message, node).spec.arbitration_id

    def _lookup(self, message: str, node: int | None) -> _Compiled:
        c = self._by_key.get((message, node))
        if c is not None:
            return c
        bases = sorted({b for b, _ in self._by_key})
        if message not in bases:
            raise CodecError(f"message must be one of {bases}, got {message!r}")
        nodes = sorted(n for b, n in self._by_key if b == message and n is not None)
        if not nodes:
            raise CodecError(f"node must be None for {message} (a broadcast), got {node!r}")
        raise CodecError(f"node must be one of {nodes} for {message}, got {node!r}")

    # --- encode / decode ------------------------------------------------------------
    def encode(
        self,
        message: str,
        node: int | None = None,
        signals: Mapping[str, Any] | None = None,
        *,
        e2e: E2ESender | None = None,
        timestamp: float = 0.0,
    ) -> Frame:
        """Encode one frame; strict: every signal given, each within its range.

        Parameters
        ----------
        message:
            Base name: ``SYNC``, ``EMCY``, ``CMD``, ``STATUS``, ``COND``, ``HEARTBEAT``.
        node:
            1.. for per-node messages, None for ``SYNC``.
        signals:
            Physical values by signal name (docs/interfaces.md lists them).
        e2e:
            For CMD and STATUS: the sender's alive counters; the next counter is used
            and the CRC filled in. Without it ``alive`` defaults to 0.
        timestamp:
            Stored in the frame (the buses stamp frames they deliver).

        Raises
        ------
        CodecError
            Unknown message or node, missing or unknown signal, value out of range.
        """
        c = self._by_key.get((message, node))
        if c is None:
            c = self._lookup(message, node)  # raises the error that names the choices
        _spec, enc, _dec, crc, aid, dlc, _base, _node = c
        if signals is None:
            signals = {}
        if crc is not None:  # an E2E message
            alive = e2e.next_counter(aid) if e2e is not None else 0
            acc = enc(signals, alive)
            if "crc" not in signals:  # byte 0 is 0 in acc: compute the CRC, OR it in
                acc |= crc(acc.to_bytes(dlc, "little"))
            return _new(Frame, (aid, acc.to_bytes(dlc, "little"), timestamp))
        return _new(Frame, (aid, enc(signals, 0).to_bytes(dlc, "little"), timestamp))

    def decode(self, frame: Frame, *, check_crc: bool = True) -> Decoded:
        """Decode one frame.

        Parameters
        ----------
        frame:
            The frame; its id must be in the database and its length the message's.
        check_crc:
            Verify the E2E CRC of CMD and STATUS frames (stateless; counters and
            staleness are the :class:`~ftcnet.fieldbus.e2e.E2EReceiver`'s job).

        Raises
        ------
        CodecError
            Unknown id, wrong length, a raw value outside its signal's range.
        E2EError
            Bad CRC (a subclass of CodecError).
        """
        decoded, crc_ok = self.decode_e2e(frame)
        if check_crc and crc_ok is False:
            spec = self._by_id[frame.arbitration_id].spec
            crc = e2e_crc(spec.arbitration_id, frame.data)
            raise E2EError(
                f"{spec.name} crc must be 0x{crc:02X} for its payload, got 0x{frame.data[0]:02X}"
            )
        return decoded

    def decode_e2e(self, frame: Frame) -> tuple[Decoded, bool | None]:
        """Decode one frame and report its CRC: True/False for E2E messages, else None.

        A broadcast frame is decoded by every receiver: the codec keeps the last
        payload of each id with its result, so the receivers after the first pay one
        bytes comparison and a dict copy instead of a decode and a CRC.

        Raises
        ------
        CodecError
            Unknown id, wrong length, a raw value outside its signal's range.
        """
        aid, data, stamp = frame
        hit = self._cache.get(aid)
        if hit is not None:
            cached, base, node, signals, crc_ok = hit
            if cached == data:
                return _new(Decoded, (base, node, dict(signals), stamp)), crc_ok
        c = self._by_id.get(aid)
        if c is None:
            raise CodecError(f"arbitration id 0x{aid:03X} is not in the database")
        spec, _enc, dec, crc, _aid, dlc, base, node = c
        if len(data) != dlc:
            raise CodecError(
                f"{spec.name} (0x{aid:03X}) must have {dlc} data bytes, got {len(data)}"
            )
        if data.__class__ is not bytes:
            data = bytes(data)
        signals = dec(data)
        crc_ok = (crc(data) == data[0]) if crc is not None else None
        self._cache[aid] = (data, base, node, signals, crc_ok)
        return _new(Decoded, (base, node, dict(signals), stamp)), crc_ok

    def decode_name(self, frame: Frame) -> str:
        """The DBC name (``STATUS_1``) of the frame's message."""
        return self.spec_by_id(frame.arbitration_id).name

