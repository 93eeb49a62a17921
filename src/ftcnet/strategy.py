"""The fault-accommodation strategies, and the defaults the nodes and the coordinator
share (docs/design.md, "Strategies").

One list of strategies for the scenario, :class:`ftcnet.actuator.NodeConfig` and
:class:`ftcnet.coordinator.CoordinatorConfig`, and one default for each value both
configurations hold (a scenario sets both from one key: ``ftcnet.sim.wiring``).
"""

from __future__ import annotations

from enum import StrEnum
from typing import Final

__all__ = ["DELTA_MM", "MAX_ITERATIONS", "PERIOD_S", "STRATEGIES", "Strategy"]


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
