"""The fault-accommodation strategies, and the defaults the nodes and the coordinator
share (docs/design.md, "Strategies").

One list of strategies for the scenario, :class:`ftcnet.actuator.NodeConfig` and
:class:`ftcnet.coordinator.CoordinatorConfig`, and one default for each value both
configurations hold (a scenario sets both from one key: ``ftcnet.sim.wiring``).
:func:`lead_over_slowest` is the lead band of eq. (28) that the nodes' law applies and
the coordinator's lock-in-place test reads.
"""

from __future__ import annotations

from collections.abc import Iterable
from enum import StrEnum
from typing import Final

__all__ = [
    "DELTA_MM", "MAX_ITERATIONS", "PERIOD_S", "STRATEGIES", "Strategy", "lead_over_slowest",
]


class Strategy(StrEnum):
    """Fault-accommodation strategy of a run (docs/design.md, "Strategies")."""

    NONE = "none"
    PAPER = "paper"
    LOCAL = "local"
    COMBINED = "combined"


#: The strategies' values, in :class:`Strategy`'s order.
STRATEGIES: Final[tuple[str, ...]] = tuple(s.value for s in Strategy)
#: Synchronisation bound delta of eq. (25) and detection threshold of Fig. 7, mm.
DELTA_MM: Final = 25.0
#: Iteration bound of Fig. 7 step 7 (the CMD ``iteration`` signal has 4 bits: <= 15).
MAX_ITERATIONS: Final = 8
#: Control period, s.
PERIOD_S: Final = 0.01


def lead_over_slowest(d: float, y_mm: float, others_mm: Iterable[float]) -> float:
    """How far a rope leads the slowest of the others along the direction ``d``.

    The lead band of eq. (28) holds a rope at its load feedforward (the voltage that
    holds it still against its load) while this is delta or more, with
    ``d = sign(r - y)`` (``ftcnet.actuator.controller.Paper28Sync``). The coordinator's
    lock-in-place test uses the same number to leave out a rope the band holds.

    Parameters
    ----------
    d : float
        The direction of motion, +1.0 or -1.0.
    y_mm : float
        The rope's length, mm.
    others_mm : Iterable[float]
        The other ropes' lengths, mm. The rope's own length may be among them.

    Returns
    -------
    float
        ``d y - min(d y, d y_j)``, mm: 0 for a rope that is itself the slowest.
    """
    lead = d * y_mm
    slow = lead
    for p in others_mm:
        q = d * p
        if q < slow:
            slow = q
    return lead - slow
