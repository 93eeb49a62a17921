"""The synchronisation monitor of eq. (25): |y_i - y_j| <= delta for all i != j.

Fig. 7 step 2 uses (25) both as the control objective and as the fault-detection
threshold. The monitor turns the per-cycle spread max_i y_i - min_i y_i into two
edges with persistence, so that one sensor-noise spike is not a fault and one good
sample is not a recovery:

- *desynchronised* (returned :data:`DETECTED`) when the spread exceeds delta for
  ``confirm_cycles`` consecutive cycles while synchronised;
- *re-synchronised* (returned :data:`RESYNCED`) when it stays at or below delta for
  ``resync_cycles`` consecutive cycles while desynchronised.

It works on plain floats and allocates nothing per cycle.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

from ftcnet.checks import require_int_in_range, require_positive
from ftcnet.strategy import DELTA_MM

__all__ = ["DETECTED", "NOTHING", "RESYNCED", "SyncMonitor"]

NOTHING: Final = 0
"""No edge this cycle."""
DETECTED: Final = 1
"""The spread has exceeded delta for ``confirm_cycles`` cycles: desynchronised."""
RESYNCED: Final = 2
"""The spread has stayed within delta for ``resync_cycles`` cycles: synchronised again."""


class SyncMonitor:
    """Check (25) every cycle, with persistence in both directions.

    Parameters
    ----------
    delta_mm : float
        The bound of (25), mm (> 0). The paper's delta is 25 mm.
    confirm_cycles : int
        Consecutive cycles above delta before a detection (>= 1).
    resync_cycles : int
        Consecutive cycles within delta before re-synchronisation (>= 1).

    Attributes
    ----------
    deviation_mm : float
        The spread of the last update, mm.
    i_max, i_min : int
        0-based indices of the largest and smallest output of the last update.
    synchronised : bool
        The debounced state.
    cycles_over, cycles_within : int
        Current run lengths above and within delta.
    peak_mm : float
        Largest spread of the current excursion above delta (or, while no excursion
        has started, since the last one).
    """

    __slots__ = (
        "confirm_cycles",
        "cycles_over",
        "cycles_within",
        "delta_mm",
        "deviation_mm",
        "i_max",
        "i_min",
        "peak_mm",
        "resync_cycles",
        "synchronised",
    )

    def __init__(
        self, delta_mm: float = DELTA_MM, *, confirm_cycles: int = 3, resync_cycles: int = 100
    ) -> None:
        self.delta_mm = require_positive("delta_mm", delta_mm, "mm")
        self.confirm_cycles = require_int_in_range("confirm_cycles", confirm_cycles, 1, 10**6)
        self.resync_cycles = require_int_in_range("resync_cycles", resync_cycles, 1, 10**7)
        self.reset()

    def reset(self) -> None:
        """Return to the synchronised state with empty counters."""
        self.deviation_mm = 0.0
        self.i_max = 0
        self.i_min = 0
        self.synchronised = True
        self.cycles_over = 0
        self.cycles_within = 0
        self.peak_mm = 0.0

    def update(self, y_mm: Sequence[float]) -> int:
        """Feed one cycle's outputs (mm); return NOTHING, DETECTED or RESYNCED.

        Parameters
        ----------
        y_mm : Sequence[float]
            The cycle's rope lengths, mm, one per node (at least one).

        Returns
        -------
        int
            DETECTED on the cycle that confirms a deviation over ``delta_mm``, RESYNCED on
            the cycle that confirms the outputs back within it, else NOTHING.
        """
        hi = lo = y_mm[0]
        ihi = ilo = 0
        for i in range(1, len(y_mm)):
            v = y_mm[i]
            if v > hi:
                hi = v
                ihi = i
            elif v < lo:
                lo = v
                ilo = i
        dev = hi - lo
        self.deviation_mm = dev
        self.i_max = ihi
        self.i_min = ilo
        if dev > self.delta_mm:
            if self.cycles_over == 0 and self.synchronised:
                self.peak_mm = 0.0
            if dev > self.peak_mm:
                self.peak_mm = dev
            self.cycles_over += 1
            self.cycles_within = 0
            if self.synchronised and self.cycles_over >= self.confirm_cycles:
                self.synchronised = False
                return DETECTED
        else:
            if dev > self.peak_mm:
                self.peak_mm = dev
            self.cycles_within += 1
            self.cycles_over = 0
            if not self.synchronised and self.cycles_within >= self.resync_cycles:
                self.synchronised = True
                return RESYNCED
        return NOTHING
