"""Rounding to the nearest integer, ties to even, for the compiled hot path.

:func:`round_half_even` is the builtin ``round`` of a float, written as arithmetic:
compiled (mypyc), ``round`` is a call of the builtin through its name with a boxed
float, while this is machine arithmetic. The fieldbus's generated encoders (physical
value to raw) and the plant's sensors (ADC counts, current resolution) use it; it sits
below both (layer 1 with :mod:`ftcnet.errors` and :mod:`ftcnet.checks`), as neither may
import the other.
"""

from __future__ import annotations

__all__ = ["round_half_even"]


def round_half_even(x: float) -> int:
    """``round(x)`` of a float: the nearest int, ties to even.

    Exact: ``n = int(x)`` truncates, and ``x - n`` is exact for every finite float
    (Sterbenz), so the tie test is exact too; infinity and NaN raise what ``round``
    raises (``int(x)``'s OverflowError and ValueError). Compiled, the argument is a
    float: an int argument is converted to float first (its value kept up to 2**53).
    The tests compare it with ``round``.

    Parameters
    ----------
    x : float
        The value to round.

    Returns
    -------
    int
        The nearest integer, ties to even.
    """
    n = int(x)
    d = x - n
    if d > 0.5 or (d == 0.5 and n & 1):
        return n + 1
    if d < -0.5 or (d == -0.5 and n & 1):
        return n - 1
    return n
