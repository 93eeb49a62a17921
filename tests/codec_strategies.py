"""Hypothesis strategies for the codec tests (tests/fieldbus): one value per signal."""

from __future__ import annotations

from typing import Any

from hypothesis import strategies as st


def signal_values(spec: Any) -> st.SearchStrategy[dict[str, Any]]:
    """Values for every signal of a message spec: an enum member, or a finite float in
    the signal's [minimum, maximum]."""
    parts = {}
    for s in spec.signals:
        if s.enum is not None:
            parts[s.name] = st.sampled_from(list(s.enum))
        else:
            parts[s.name] = st.floats(s.minimum, s.maximum, allow_nan=False)
    return st.fixed_dictionaries(parts)
