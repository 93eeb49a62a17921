"""The CAN message database: the package's DBC file, loaded with cantools.

This module only *describes* messages; :mod:`ftcnet.fieldbus.codec` compiles the fast
encoder and decoder from these descriptions once (as cantools'
``database/can/message.py`` builds its codec once per message).

Message names in the DBC are ``BASE`` for the coordinator's broadcast (``SYNC``) and
``BASE_n`` for node ``n`` (``CMD_1``, ``STATUS_2``, ...); see docs/interfaces.md.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from enum import IntEnum
from functools import lru_cache
from importlib import resources
from pathlib import Path

import cantools

from ftcnet.errors import CodecError, ConfigurationError
from ftcnet.fieldbus.enums import FaultClass, Mode, NodeState

__all__ = [
    "DBC_PATH",
    "E2E_MESSAGES",
    "MessageSpec",
    "SignalSpec",
    "dbc_sha256",
    "load_cantools_database",
    "message_specs",
]

#: The DBC file shipped with the package.
DBC_PATH: Path = Path(str(resources.files("ftcnet.fieldbus").joinpath("ftcnet.dbc")))

#: Base names of the messages protected end to end (alive counter + CRC-8).
E2E_MESSAGES: frozenset[str] = frozenset({"CMD", "STATUS"})

#: Enum type of each enumerated signal, by signal name.
SIGNAL_ENUMS: dict[str, type[IntEnum]] = {
    "fault_class": FaultClass,
    "health": FaultClass,
    "mode": Mode,
    "node_state": NodeState,
}

_NAME_RE = re.compile(r"^(?P<base>[A-Z]+)(?:_(?P<node>[0-9]+))?$")


@dataclass(frozen=True)
class SignalSpec:
    """One signal of a message, as the DBC defines it (little-endian, Intel order).

    Attributes
    ----------
    name, unit : str
        Signal name and unit ("" when dimensionless).
    start, length : int
        Start bit (LSB, Intel numbering) and length in bits.
    signed : bool
        Two's complement raw value.
    scale, offset : float
        Physical value = raw * scale + offset.
    minimum, maximum : float
        Physical range; encoding outside it is an error.
    integer : bool
        True when scale and offset are integers: the physical value is the raw int.
    enum : type[IntEnum] | None
        The IntEnum type for enumerated signals, else None.
    """

    name: str
    start: int
    length: int
    signed: bool
    scale: float
    offset: float
    minimum: float
    maximum: float
    unit: str
    integer: bool
    enum: type[IntEnum] | None


@dataclass(frozen=True)
class MessageSpec:
    """One message of the database.

    Attributes
    ----------
    name : str
        DBC name (``STATUS_1``).
    base : str
        Name without the node suffix (``STATUS``).
    node : int | None
        Node number 1.. for per-node messages, None for ``SYNC``.
    arbitration_id, dlc : int
        CAN identifier and payload length in bytes.
    sender : str
        DBC node that transmits it (``COORD``, ``ACT_1``, ...).
    cycle_time_s : float | None
        Period from the DBC attribute GenMsgCycleTime, None for event messages.
    e2e : bool
        True for messages carrying ``alive`` and ``crc`` (CMD, STATUS).
    signals : tuple[SignalSpec, ...]
        The signals in start-bit order.
    """

    name: str
    base: str
    node: int | None
    arbitration_id: int
    dlc: int
    sender: str
    cycle_time_s: float | None
    e2e: bool
    signals: tuple[SignalSpec, ...]

    def signal(self, name: str) -> SignalSpec:
        """Return the signal called ``name``; raise CodecError if there is none.

        Parameters
        ----------
        name : str
            The signal's name.

        Returns
        -------
        SignalSpec
            The signal.

        Raises
        ------
        CodecError
            The message has no signal ``name``.
        """
        for s in self.signals:
            if s.name == name:
                return s
        raise CodecError(
            f"signal must be one of {[s.name for s in self.signals]} for {self.name}, "
            f"got {name!r}"
        )


def load_cantools_database(path: str | Path | None = None) -> cantools.database.can.Database:
    """Load the DBC with cantools in strict mode (overlapping signals are errors).

    Parameters
    ----------
    path : str | Path | None
        A DBC file; the package's ``ftcnet.dbc`` when None.
    """
    p = Path(path) if path is not None else DBC_PATH
    try:
        db = cantools.database.load_file(str(p), strict=True)
    except (OSError, cantools.database.Error) as exc:
        raise ConfigurationError(f"dbc {str(p)!r} cannot be loaded: {exc}") from exc
    if not isinstance(db, cantools.database.can.Database):
        raise ConfigurationError(f"dbc {str(p)!r} is not a CAN database")
    return db


def _is_int(x: float) -> bool:
    return float(x).is_integer()


def _signal_spec(sig: cantools.database.can.Signal, message: str) -> SignalSpec:
    if sig.byte_order != "little_endian" or sig.is_float or sig.is_multiplexer:
        raise ConfigurationError(
            f"signal {message}.{sig.name} must be a little-endian integer signal"
        )
    enum = SIGNAL_ENUMS.get(sig.name)
    raw_min = -(1 << (sig.length - 1)) if sig.is_signed else 0
    raw_max = (1 << (sig.length - 1)) - 1 if sig.is_signed else (1 << sig.length) - 1
    scale, offset = sig.scale, sig.offset
    lo = raw_min * scale + offset if sig.minimum is None else sig.minimum
    hi = raw_max * scale + offset if sig.maximum is None else sig.maximum
    return SignalSpec(
        name=sig.name,
        start=sig.start,
        length=sig.length,
        signed=sig.is_signed,
        scale=scale,
        offset=offset,
        minimum=lo,
        maximum=hi,
        unit=sig.unit or "",
        integer=_is_int(scale) and _is_int(offset),
        enum=enum,
    )


@lru_cache(maxsize=8)
def _specs_cached(path: str) -> tuple[MessageSpec, ...]:
    db = load_cantools_database(path)
    specs = []
    for msg in db.messages:
        m = _NAME_RE.match(msg.name)
        if m is None:
            raise ConfigurationError(
                f"message name must be BASE or BASE_n, got {msg.name!r} (dbc {path})"
            )
        base = m.group("base")
        node = int(m.group("node")) if m.group("node") else None
        signals = tuple(_signal_spec(s, msg.name) for s in msg.signals)
        names = {s.name for s in signals}
        e2e = base in E2E_MESSAGES
        if e2e and not {"alive", "crc"} <= names:
            raise ConfigurationError(f"E2E message {msg.name} must carry alive and crc")
        cycle = msg.cycle_time
        specs.append(
            MessageSpec(
                name=msg.name,
                base=base,
                node=node,
                arbitration_id=msg.frame_id,
                dlc=msg.length,
                sender=msg.senders[0] if msg.senders else "",
                cycle_time_s=cycle / 1000.0 if cycle else None,
                e2e=e2e,
                signals=tuple(sorted(signals, key=lambda s: s.start)),
            )
        )
    return tuple(sorted(specs, key=lambda s: s.arbitration_id))


def message_specs(path: str | Path | None = None) -> tuple[MessageSpec, ...]:
    """All messages of the DBC, in arbitration-id order (loaded once per path).

    Parameters
    ----------
    path : str | Path | None, optional
        The DBC file; None (the default) for the package's ``ftcnet.dbc``.

    Returns
    -------
    tuple[MessageSpec, ...]
        The messages.

    Raises
    ------
    ConfigurationError
        A message name not ``BASE`` or ``BASE_n``, an E2E message without ``alive`` and
        ``crc``, or a DBC cantools cannot load.
    """
    return _specs_cached(str(Path(path) if path is not None else DBC_PATH))


def dbc_sha256(path: str | Path | None = None) -> str:
    """SHA-256 of a DBC file's bytes (the package's ``ftcnet.dbc`` when None).

    Parameters
    ----------
    path : str | Path | None, optional
        The DBC file; None (the default) for the package's ``ftcnet.dbc``.

    Returns
    -------
    str
        The digest, 64 hex digits.

    Raises
    ------
    OSError
        If the file cannot be read.
    """
    return hashlib.sha256(Path(path if path is not None else DBC_PATH).read_bytes()).hexdigest()
