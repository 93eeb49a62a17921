"""The slow paths of the generated encoders and decoders: conversions and errors.

The straight-line codec functions (:mod:`ftcnet.fieldbus.codegen`, generated into
:mod:`ftcnet.fieldbus._generated_codec` for the package's DBC) handle the common case
inline and call these public helpers for the rest: a value that is not exactly an int
or a float, a value out of range, a missing or unknown signal. Each error names the
message, the signal, the rule and the value.
"""

from __future__ import annotations

from collections.abc import Mapping
from numbers import Integral, Real
from typing import Any

from ftcnet.errors import CodecError
from ftcnet.fieldbus.database import MessageSpec, SignalSpec, message_specs

__all__ = [
    "bad_value",
    "check_keys",
    "check_signals",
    "number",
    "out_of_range",
    "spec_named",
]


def number(value: object, signal: str, message: str) -> int | float:
    """``value`` as an int or a float (the encoder's path for other numbers).

    Parameters
    ----------
    value : object
        The value given for the signal.
    signal, message : str
        The signal's and the message's names, for the error.

    Raises
    ------
    CodecError
        If ``value`` is not a real number (a bool is not).
    """
    if isinstance(value, bool) or not isinstance(value, Real):
        raise CodecError(f"{message}.{signal} must be a real number, got {value!r}")
    return int(value) if isinstance(value, Integral) else float(value)


def _limit(sig: SignalSpec, name: str) -> object:
    """A signal's limit as the DBC gives it (an int prints as an int).

    Read as an object: compiled (mypyc), reading the float-typed attribute itself would
    make a C double of it, and ``0`` would print as ``0.0``.
    """
    return getattr(sig, name)


def out_of_range(message: str, sig: SignalSpec, value: object) -> CodecError:
    """The error for ``value`` outside signal ``sig``'s range (or not of its enum).

    Parameters
    ----------
    message : str
        The DBC name of the message, for the message.
    sig : SignalSpec
        The signal.
    value : object
        The value refused.

    Returns
    -------
    CodecError
        The error, to raise.
    """
    unit = f" {sig.unit}" if sig.unit else ""
    if sig.enum is not None:
        allowed = ", ".join(f"{m.name}={m.value}" for m in sig.enum)
        return CodecError(
            f"{message}.{sig.name} must be a {sig.enum.__name__} ({allowed}), got {value!r}"
        )
    lo, hi = _limit(sig, "minimum"), _limit(sig, "maximum")
    return CodecError(f"{message}.{sig.name} must be in [{lo}, {hi}]{unit}, got {value!r}")


def check_keys(spec: MessageSpec, signals: Mapping[str, Any]) -> None:
    """Raise for missing or unknown signals of message ``spec`` (the encoder's slow path).

    Parameters
    ----------
    spec : MessageSpec
        The message.
    signals : Mapping[str, Any]
        The signals given, by name.

    Raises
    ------
    CodecError
        ``signals`` is not a mapping, names a signal the message does not have, or
        lacks one it needs (``alive`` and ``crc`` of an E2E message are optional).
    """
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


def spec_named(message: str) -> MessageSpec:
    """The package DBC's message called ``message`` (``STATUS_1``).

    Parameters
    ----------
    message : str
        The DBC name.

    Returns
    -------
    MessageSpec
        The message.

    Raises
    ------
    KeyError
        The package's DBC has no such message.
    """
    for spec in message_specs():
        if spec.name == message:
            return spec
    raise KeyError(message)  # pragma: no cover - the generated code names real messages


def bad_value(message: str, index: int, value: object) -> CodecError:
    """:func:`out_of_range` for signal ``index`` of the package DBC's ``message``.

    Parameters
    ----------
    message : str
        The DBC name of the message.
    index : int
        The signal's index in the message, 0-based.
    value : object
        The value refused.

    Returns
    -------
    CodecError
        The error, to raise.
    """
    return out_of_range(message, spec_named(message).signals[index], value)


def check_signals(message: str, signals: Mapping[str, Any]) -> None:
    """:func:`check_keys` for the package DBC's ``message``.

    Parameters
    ----------
    message : str
        The DBC name of the message.
    signals : Mapping[str, Any]
        The signals given, by name.

    Raises
    ------
    CodecError
        As :func:`check_keys`.
    """
    check_keys(spec_named(message), signals)
