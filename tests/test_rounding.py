"""round_half_even (the encoders' and the sensors' rounding): Python's round is the reference."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftcnet.rounding import round_half_even

#: ties k + 0.5 (small, and the largest floats with a half), the floats next to a tie,
#: and integers beyond 2**52 (no fraction left)
_EDGES = (
    [k + 0.5 for k in range(-6, 6)]
    + [2.0**51 + 0.5, 4503599627370495.5, -4503599627370495.5]
    + [0.49999999999999994, -0.49999999999999994, 2.0**52 + 1.0, -(2.0**52) - 1.0, 2.0**53]
)


@settings(max_examples=2000, deadline=None)
@given(x=st.floats(allow_nan=False, allow_infinity=False)
       | st.sampled_from(_EDGES)
       | st.integers(-(10**6), 10**6).map(lambda k: k / 2 + 1e-9 * (k % 3 - 1)))
def test_round_half_even_is_round(x: float) -> None:
    assert round_half_even(x) == round(x)
    assert type(round_half_even(x)) is int


@pytest.mark.parametrize(("x", "error"), [(math.inf, OverflowError), (-math.inf, OverflowError),
                                          (math.nan, ValueError)])
def test_round_half_even_raises_as_round(x: float, error: type[Exception]) -> None:
    with pytest.raises(error) as ours:
        round_half_even(x)
    with pytest.raises(error) as builtin:
        round(x)
    assert str(ours.value) == str(builtin.value)
