"""The figures' marking of reconfiguration events."""

from __future__ import annotations

from ftcnet.analysis.figures import _runs


def test_runs_split_where_neighbours_are_the_gap_apart() -> None:
    # receding iterations 0.5 s apart form one run; events 5 s apart stand alone
    times = [34.4, 34.9, 35.4, 35.9, 44.0, 49.0, 49.5]
    assert _runs(times, 2.0) == [[34.4, 34.9, 35.4, 35.9], [44.0], [49.0, 49.5]]
    assert _runs([], 2.0) == []
    assert _runs([1.0, 3.0], 2.0) == [[1.0], [3.0]]  # exactly the gap: split
