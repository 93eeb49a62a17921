"""Validation of parameters at the edge, with messages naming what and why.

Each function returns the validated value as a ``float`` (or ``int``) and raises
:class:`ftcnet.errors.ParameterError` with the parameter's name, its value and the rule
otherwise, e.g. ``"tau must be > 0 s, got -4.0"``.  ``where`` is appended in
parentheses when given (a file and key path, for instance).
"""

from __future__ import annotations

import math
from numbers import Real

from ftcnet.errors import ParameterError

__all__ = [
    "clip",
    "require_finite",
    "require_in_range",
    "require_int_in_range",
    "require_nonnegative",
    "require_positive",
]


def _suffix(unit: str, where: str | None) -> tuple[str, str]:
    u = f" {unit}" if unit else ""
    w = f" ({where})" if where else ""
    return u, w


def require_finite(name: str, value: object, unit: str = "", where: str | None = None) -> float:
    """Return ``value`` as a float if it is a finite real number, else raise.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : object
        The value to check.
    unit : str
        Its unit, for the message (``""``: none).
    where : str | None
        What the parameter belongs to, for the message.

    Returns
    -------
    float
        ``value`` as a float.

    Raises
    ------
    ParameterError
        ``value`` is not such a number (a bool is not a number).
    """
    if type(value) is float and math.isfinite(value):
        # the common case first: no ABC isinstance and no message built (the retuning's
        # golden section checks its gains some 20 000 times a run)
        return value
    _, w = _suffix(unit, where)
    u = f" (in {unit})" if unit else ""  # "a finite number (in s)", not "number s"
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ParameterError(f"{name} must be a finite number{u}, got {value!r}{w}")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{name} must be a finite number{u}, got {v!r}{w}")
    return v


def require_positive(name: str, value: object, unit: str = "", where: str | None = None) -> float:
    """Return ``value`` as a float if it is finite and > 0, else raise.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : object
        The value to check.
    unit : str
        Its unit, for the message (``""``: none).
    where : str | None
        What the parameter belongs to, for the message.

    Returns
    -------
    float
        ``value`` as a float.

    Raises
    ------
    ParameterError
        ``value`` is not such a number (a bool is not a number).
    """
    v = require_finite(name, value, unit, where)
    if v <= 0.0:
        u, w = _suffix(unit, where)
        raise ParameterError(f"{name} must be > 0{u}, got {v!r}{w}")
    return v


def require_nonnegative(
    name: str, value: object, unit: str = "", where: str | None = None
) -> float:
    """Return ``value`` as a float if it is finite and >= 0, else raise.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : object
        The value to check.
    unit : str
        Its unit, for the message (``""``: none).
    where : str | None
        What the parameter belongs to, for the message.

    Returns
    -------
    float
        ``value`` as a float.

    Raises
    ------
    ParameterError
        ``value`` is not such a number (a bool is not a number).
    """
    v = require_finite(name, value, unit, where)
    if v < 0.0:
        u, w = _suffix(unit, where)
        raise ParameterError(f"{name} must be >= 0{u}, got {v!r}{w}")
    return v


def require_in_range(
    name: str,
    value: object,
    low: float,
    high: float,
    unit: str = "",
    where: str | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """Return ``value`` as a float if it lies in the interval, else raise.

    The interval is closed unless ``low_open`` / ``high_open`` say otherwise.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : object
        The value to check.
    low, high : float
        The interval's ends.
    unit : str
        Its unit, for the message (``""``: none).
    where : str | None
        What the parameter belongs to, for the message.
    low_open, high_open : bool
        Exclude that end.

    Returns
    -------
    float
        ``value`` as a float.

    Raises
    ------
    ParameterError
        ``value`` is not a finite number in the interval.
    """
    v = require_finite(name, value, unit, where)
    lo_ok = v > low if low_open else v >= low
    hi_ok = v < high if high_open else v <= high
    if not (lo_ok and hi_ok):
        u, w = _suffix(unit, where)
        lb = "(" if low_open else "["
        hb = ")" if high_open else "]"
        raise ParameterError(f"{name} must be in {lb}{low}, {high}{hb}{u}, got {v!r}{w}")
    return v


def require_int_in_range(
    name: str, value: object, low: int, high: int, where: str | None = None
) -> int:
    """Return ``value`` if it is an int in ``[low, high]``, else raise.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : object
        The value to check.
    low, high : int
        The closed interval's ends.
    where : str | None
        What the parameter belongs to, for the message.

    Returns
    -------
    int
        ``value``.

    Raises
    ------
    ParameterError
        ``value`` is not an int (a bool is not), or outside the interval.
    """
    w = f" ({where})" if where else ""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ParameterError(f"{name} must be an integer in [{low}, {high}], got {value!r}{w}")
    if not low <= value <= high:
        raise ParameterError(f"{name} must be an integer in [{low}, {high}], got {value!r}{w}")
    return value


def clip(x: float, lo: float, hi: float) -> float:
    """``x`` limited to ``[lo, hi]``; NaN gives ``lo``.

    The nodes' one clip (a NaN estimate or signal never leaves a node: it becomes the
    low end of its range). Plain comparisons, not ``min``/``max`` or ``numpy.clip``:
    called on scalars every cycle, and those pass NaN through.

    Parameters
    ----------
    x, lo, hi : float
        The value and its bounds (``lo <= hi``).

    Returns
    -------
    float
    """
    if x != x:  # NaN
        return lo
    return lo if x < lo else hi if x > hi else x
