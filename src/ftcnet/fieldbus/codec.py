"""The fast codec, compiled once from the message database.

For every message :class:`Codec` has two small Python functions (source built from the
:class:`~ftcnet.fieldbus.database.MessageSpec` by :mod:`ftcnet.fieldbus.generate`: for
the package's DBC generated once into :mod:`ftcnet.fieldbus._generated_codec`, for any
other compiled with ``exec``) with every start bit, mask, scale and limit inlined as a
constant; the bytes and values are identical to cantools' strict ``encode_message`` /
``decode_message`` (tested on random signal sets). Strictness, beyond cantools:
enumerated signals accept only members of their enum; decoding also rejects raw values
outside a signal's range and unknown enum values. For E2E messages ``alive`` and
``crc`` may be omitted: ``alive`` comes from the ``e2e`` sender (else 0) and ``crc`` is
computed (:mod:`ftcnet.fieldbus.e2e`). How the functions compute: docs/design.md §5.1.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Final, NamedTuple

from ftcnet.errors import CodecError, E2EError
from ftcnet.fieldbus import _generated_codec
from ftcnet.fieldbus.codegen import layout_source, layouts
from ftcnet.fieldbus.crc import CRC8_J1850_TABLE, E2ESender, crc_data_id, e2e_crc
from ftcnet.fieldbus.database import MessageSpec, dbc_sha256, message_specs
from ftcnet.fieldbus.encoding import check_keys, number, out_of_range
from ftcnet.fieldbus.frame import Frame
from ftcnet.fieldbus.frame import new_tuple as _new
from ftcnet.rounding import round_half_even as _round

__all__ = ["Codec", "Decoded", "DecodedPayload"]

#: Frame as a final name: compiled (mypyc), a static where the imported name is looked
#: up in the module's globals on every use (the per-frame paths build frames with it)
_FRAME: Final = Frame

SignalValue = int | float
Encoder = Callable[[Mapping[str, Any], int, str], int]
Decoder = Callable[[bytes, str], dict[str, Any]]
Crc = Callable[[bytes, int], int]


class Decoded(NamedTuple):
    """A decoded frame: ``name, node, signals = codec.decode(frame)``.

    Attributes
    ----------
    name : str
        Base message name (``"STATUS"``).
    node : int | None
        Node 1.. for per-node messages, None for ``SYNC``.
    signals : dict[str, Any]
        Physical values by signal name; enumerated signals as their IntEnum.
    timestamp : float
        The frame's timestamp, in seconds.
    """

    name: str
    node: int | None
    signals: dict[str, Any]
    timestamp: float = 0.0


class DecodedPayload:
    """The decoded payload of one arbitration id, shared by every receiver of it.

    :meth:`Codec.decode_shared` returns it: the codec keeps the last payload of each
    id with its decoded signals, so a broadcast frame is decoded once however many
    receivers it has. It belongs to the codec: read it, never change it
    (:meth:`decoded` gives a :class:`Decoded` of one's own).

    Parameters
    ----------
    data : bytes
        The payload.
    name : str
        Base message name.
    node : int | None
        The node, 1-based; None for a broadcast message.
    signals : dict[str, Any]
        Physical values by signal name.
    crc_ok : bool | None
        For E2E messages whether the CRC is right, else None.

    Attributes
    ----------
    data : bytes
        The payload.
    name : str
        Base message name, as in :class:`Decoded`.
    node : int | None
        The node, as in :class:`Decoded`.
    signals : dict[str, Any]
        Physical values by signal name (the codec's dict: not to be changed).
    crc_ok : bool | None
        For E2E messages whether the CRC is right, else None.
    """

    # a class with slots, not a tuple: compiled (mypyc), its attributes are native
    __slots__ = ("crc_ok", "data", "name", "node", "signals")

    def __init__(
        self, data: bytes, name: str, node: int | None, signals: dict[str, Any],
        crc_ok: bool | None,
    ) -> None:
        self.data = data
        self.name = name
        self.node = node
        self.signals = signals
        self.crc_ok = crc_ok

    def decoded(self, timestamp: float) -> Decoded:
        """A :class:`Decoded` of this payload with its own copy of the signals.

        Parameters
        ----------
        timestamp : float
            The frame's time, s.

        Returns
        -------
        Decoded
            The decoded frame.
        """
        return _new(Decoded, (self.name, self.node, self.signals.copy(), timestamp))


class _Compiled:
    """One message's spec, its layout's encoder, decoder and CRC, and what the hot paths
    read of it (arbitration id, DLC, base name, node, DBC name, the CRC's start)."""

    # a class with slots, not a NamedTuple: compiled (mypyc), the hot paths read a few
    # native attributes instead of unpacking the whole tuple
    __slots__ = (
        "arbitration_id", "base", "crc", "crc0", "decode", "dlc", "encode", "name", "node",
        "spec",
    )

    def __init__(
        self, spec: MessageSpec, encode: Encoder, decode: Decoder, crc: Crc | None
    ) -> None:
        self.spec = spec
        self.encode = encode
        self.decode = decode
        self.crc = crc
        self.arbitration_id = spec.arbitration_id
        self.dlc = spec.dlc
        self.base = spec.base
        self.node = spec.node
        self.name = spec.name
        self.crc0 = crc_data_id(spec.arbitration_id)


def _compile(specs: tuple[MessageSpec, ...]) -> dict[str, tuple[Encoder, Decoder, Crc | None]]:
    """The encoder, decoder and CRC of each message of a DBC other than the package's.

    The source of each layout (:func:`ftcnet.fieldbus.codegen.layout_source`, the one
    generated into :mod:`ftcnet.fieldbus._generated_codec` for the package's DBC) is
    compiled here with ``exec``, once per layout.
    """
    by_name = {spec.name: spec for spec in specs}

    def bad(m: str, i: int, value: object) -> CodecError:
        return out_of_range(m, by_name[m].signals[i], value)

    def keys(m: str, signals: Mapping[str, Any]) -> None:
        check_keys(by_name[m], signals)

    out: dict[str, tuple[Encoder, Decoder, Crc | None]] = {}
    for layout, members in layouts(specs).items():
        source, enums = layout_source(layout, members[0])
        ns: dict[str, Any] = {
            "Any": Any, "Mapping": Mapping, "T": CRC8_J1850_TABLE, "_number": number,
            "_round": _round, "_bad": bad, "_keys": keys,
        }
        for stem, enum in enums.items():
            m, _, i = stem.rpartition("_")
            ns[f"{m}_E{i}"] = frozenset(int(member) for member in enum)
            ns[f"{m}_M{i}"] = {int(member): member for member in enum}
            ns[enum.__name__] = enum
        exec(compile(source, f"<ftcnet codec {layout}>", "exec"), ns)
        fns = (ns[f"{layout}_encode"], ns[f"{layout}_decode"], ns.get(f"{layout}_crc"))
        for spec in members:
            out[spec.name] = fns
    return out


def _codecs(
    dbc_path: str | Path | None, specs: tuple[MessageSpec, ...]
) -> Mapping[str, tuple[Encoder, Decoder, Crc | None]]:
    """The generated codec's functions when ``dbc_path`` is the DBC they came from, else
    the same source compiled for this DBC."""
    try:
        sha: str | None = dbc_sha256(dbc_path)
    except OSError:  # message_specs reports an unreadable file
        sha = None
    if sha == _generated_codec.DBC_SHA256:
        return _generated_codec.CODECS
    return _compile(specs)


class Codec:
    """Encoder and decoder of every message of the DBC, compiled once.

    Parameters
    ----------
    dbc_path : str | Path | None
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
        codecs = _codecs(dbc_path, specs)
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
            c = _Compiled(spec, *codecs[spec.name])
            self._by_key[(spec.base, spec.node)] = c
            self._by_id[spec.arbitration_id] = c
        self.specs: tuple[MessageSpec, ...] = specs
        self._cache: dict[int, DecodedPayload] = {}
        self.e2e_ids: frozenset[int] = frozenset(s.arbitration_id for s in specs if s.e2e)
        self.nodes: tuple[int, ...] = tuple(
            sorted({s.node for s in specs if s.node is not None})
        )

    # --- lookup ---------------------------------------------------------------------
    def spec(self, message: str, node: int | None = None) -> MessageSpec:
        """The description of ``message`` (base name) for ``node``.

        Parameters
        ----------
        message : str
            The base name (``"STATUS"``).
        node : int | None, optional
            The node, 1-based; None (the default) for a broadcast message.

        Returns
        -------
        MessageSpec
            The message's description.

        Raises
        ------
        CodecError
            No such message, or no such node for it.
        """
        return self._lookup(message, node).spec

    def spec_by_id(self, arbitration_id: int) -> MessageSpec:
        """The description of the message with ``arbitration_id``.

        Parameters
        ----------
        arbitration_id : int
            The CAN id.

        Returns
        -------
        MessageSpec
            The message's description.

        Raises
        ------
        CodecError
            The id is not in the database.
        """
        c = self._by_id.get(arbitration_id)
        if c is None:
            raise CodecError(f"arbitration id 0x{arbitration_id:03X} is not in the database")
        return c.spec

    def arbitration_id(self, message: str, node: int | None = None) -> int:
        """The CAN id of ``message`` for ``node``.

        Parameters
        ----------
        message : str
            The base name (``"STATUS"``).
        node : int | None, optional
            The node, 1-based; None (the default) for a broadcast message.

        Returns
        -------
        int
            The 11-bit id.

        Raises
        ------
        CodecError
            No such message, or no such node for it.
        """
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
        message : str
            Base name: ``SYNC``, ``EMCY``, ``CMD``, ``STATUS``, ``COND``, ``HEARTBEAT``.
        node : int | None
            1.. for per-node messages, None for ``SYNC``.
        signals : Mapping[str, Any] | None
            Physical values by signal name (docs/interfaces.md lists them).
        e2e : E2ESender | None
            For CMD and STATUS: the sender's alive counters; the next counter is used
            and the CRC filled in. Without it ``alive`` defaults to 0.
        timestamp : float
            Stored in the frame (the buses stamp frames they deliver).

        Raises
        ------
        CodecError
            Unknown message or node, missing or unknown signal, value out of range.
        """
        c = self._by_key.get((message, node))
        if c is None:
            c = self._lookup(message, node)  # raises the error that names the choices
        enc = c.encode
        crc = c.crc
        aid = c.arbitration_id
        dlc = c.dlc
        if signals is None:
            signals = {}
        if crc is not None:  # an E2E message
            alive = e2e.next_counter(aid) if e2e is not None else 0
            acc = enc(signals, alive, c.name)
            if "crc" not in signals:  # byte 0 is 0 in acc: compute the CRC, OR it in
                acc |= crc(acc.to_bytes(dlc, "little"), c.crc0)
            return _new(_FRAME, (aid, acc.to_bytes(dlc, "little"), timestamp))
        return _new(_FRAME, (aid, enc(signals, 0, c.name).to_bytes(dlc, "little"), timestamp))

    def decode(self, frame: Frame, *, check_crc: bool = True) -> Decoded:
        """Decode one frame.

        Parameters
        ----------
        frame : Frame
            The frame; its id must be in the database and its length the message's.
        check_crc : bool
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

        Parameters
        ----------
        frame : Frame
            The frame.

        Returns
        -------
        tuple[Decoded, bool | None]
            The decoded frame and its CRC check.

        Raises
        ------
        CodecError
            Unknown id, wrong length, a raw value outside its signal's range.
        """
        p = self.decode_shared(frame)
        return p.decoded(frame.timestamp), p.crc_ok

    def decode_shared(self, frame: Frame) -> DecodedPayload:
        """Decode one frame into the codec's shared :class:`DecodedPayload`.

        A broadcast frame is decoded by every receiver: the codec keeps the last
        payload of each id with its result, so the receivers after the first pay one
        bytes comparison instead of a decode and a CRC. The result is the codec's:
        read it, never change it.

        Parameters
        ----------
        frame : Frame
            The frame.

        Returns
        -------
        DecodedPayload
            The payload's decoding, shared.

        Raises
        ------
        CodecError
            Unknown id, wrong length, a raw value outside its signal's range.
        """
        aid, data, _stamp = frame
        hit = self._cache.get(aid)
        if hit is not None and hit.data == data:
            return hit
        c = self._by_id.get(aid)
        if c is None:
            raise CodecError(f"arbitration id 0x{aid:03X} is not in the database")
        dlc = c.dlc
        if len(data) != dlc:
            raise CodecError(
                f"{c.spec.name} (0x{aid:03X}) must have {dlc} data bytes, got {len(data)}"
            )
        if type(data) is not bytes:
            data = bytes(data)
        signals = c.decode(data, c.name)
        crc = c.crc
        crc_ok = (crc(data, c.crc0) == data[0]) if crc is not None else None
        hit = DecodedPayload(data, c.base, c.node, signals, crc_ok)
        self._cache[aid] = hit
        return hit

    def decode_name(self, frame: Frame) -> str:
        """The DBC name (``STATUS_1``) of the frame's message.

        Parameters
        ----------
        frame : Frame
            The frame.

        Returns
        -------
        str
            The name.

        Raises
        ------
        CodecError
            The frame's id is not in the database.
        """
        return self.spec_by_id(frame.arbitration_id).name

