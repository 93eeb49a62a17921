"""The coordinator's view of one smart actuator, built from the frames it sends.

A :class:`NodeView` is the proxy side of a node (canopen's ``node/remote.py`` against
``node/local.py``): the last STATUS (rope length, velocity, voltage, E_i), the last
COND (identified k, tau, R, confidence, health, eps in use), the last EMCY and
HEARTBEAT, and the persistence counters of the total-failure tests. Plain attributes,
updated in place: nothing is allocated per frame.
"""

from __future__ import annotations

import math

__all__ = ["NodeView"]


class NodeView:
    """What the coordinator knows about node ``node`` (1-based).

    Parameters
    ----------
    node : int
        The node, 1-based.

    Attributes
    ----------
    length_mm, velocity_mm_s, voltage_v, perf_index_mm_s : float
        Last STATUS: rope length, its rate, applied voltage, and E_i of (26).
    length_f_mm : float
        The filtered rope length: the last estimate moved on by the STATUS velocity,
        then corrected towards the measured length with the filter's time constant
        (a complementary filter; ``length_mm`` before the second STATUS).
    t_status_s : float
        Time of the last STATUS (``-inf`` before the first).
    k_mm_s_v, tau_s, resistance_ohm, confidence_pct, eps_s : float
        Last COND: identified k (mm/s per V), tau (s), R (ohm), confidence (%) and the
        eps in use (s); ``nan`` (confidence 0) before the first.
    health : int or None
        Health class of the last COND (``None`` before the first).
    t_cond_s : float
        Time of the last COND.
    emcy_class, emcy_code : int or None
        Fault class and code of the last EMCY (``None`` before any).
    node_state : int or None
        Last HEARTBEAT (or EMCY) node state, ``None`` before any.
    stuck_cycles, runaway_cycles : int
        Consecutive STATUS frames that met the lock-in-place and the runaway test.
    still_cycles, outrun_cycles : int
        Consecutive cycles the rope stood still while its peers moved, and moved faster
        than its peers (the peer tests, counted by the procedure).
    silent : bool
        Whether a status-timeout alarm is pending for this node.
    fresh : bool
        Whether a STATUS arrived since the coordinator's last cycle.
    missed_cycles : int
        Cycles in a row that passed without a STATUS.
    rejected, babble_cycles : int
        Frames with the node's ids that failed their checks since the coordinator's
        last cycle, and cycles in a row with more than ``babble_frames`` of them.
    heard : bool
        Whether any frame of the node (STATUS, COND, EMCY, HEARTBEAT; one that failed
        its E2E check too: the node's transmitter works) arrived since the
        coordinator's last cycle.
    silent_cycles : int
        Cycles in a row that passed without any frame of the node (the watchdog's
        count, a CiA 301 heartbeat consumer's).
    suspect : bool
        Whether the node has been silent for ``watchdog_cycles`` (the others held)
        and not heard since.
    """

    __slots__ = (
        "babble_cycles",
        "confidence_pct",
        "emcy_class",
        "emcy_code",
        "eps_s",
        "fresh",
        "health",
        "heard",
        "k_mm_s_v",
        "length_f_mm",
        "length_mm",
        "missed_cycles",
        "node",
        "node_state",
        "outrun_cycles",
        "perf_index_mm_s",
        "rejected",
        "resistance_ohm",
        "runaway_cycles",
        "silent",
        "silent_cycles",
        "still_cycles",
        "stuck_cycles",
        "suspect",
        "t_cond_s",
        "t_status_s",
        "tau_s",
        "velocity_mm_s",
        "voltage_v",
    )

    def __init__(self, node: int) -> None:
        self.node = node
        self.length_mm = math.nan
        self.length_f_mm = math.nan
        self.velocity_mm_s = 0.0
        self.voltage_v = 0.0
        self.perf_index_mm_s = 0.0
        self.t_status_s = -math.inf
        self.k_mm_s_v = math.nan
        self.tau_s = math.nan
        self.resistance_ohm = math.nan
        self.confidence_pct = 0.0
        self.health: int | None = None
        self.eps_s = math.nan
        self.t_cond_s = -math.inf
        self.emcy_class: int | None = None
        self.emcy_code: int | None = None
        self.node_state: int | None = None
        self.stuck_cycles = 0
        self.runaway_cycles = 0
        self.still_cycles = 0
        self.outrun_cycles = 0
        self.silent = False
        self.fresh = False
        self.missed_cycles = 0
        self.heard = False
        self.silent_cycles = 0
        self.suspect = False
        self.rejected = 0
        self.babble_cycles = 0

    def update_status(
        self,
        t_s: float,
        length_mm: float,
        velocity_mm_s: float,
        voltage_v: float,
        perf_index_mm_s: float,
        stuck_speed_mm_s: float,
        runaway_speed_mm_s: float,
        drive_v: float,
        filter_s: float = 0.0,
    ) -> None:
        """Record a STATUS, filter the length and advance the stuck / runaway counters.

        ``filter_s`` is the time constant of the length filter, s (0: no filtering).

        Stuck: |velocity| < ``stuck_speed_mm_s`` while |voltage| > ``drive_v``.
        Runaway: |velocity| > ``runaway_speed_mm_s`` against a voltage of the other
        sign and magnitude above ``drive_v`` (the rope moves whatever it is told).

        Parameters
        ----------
        t_s : float
            The time the STATUS was received, s.
        length_mm : float
            The rope length measured, mm.
        velocity_mm_s : float
            The rope speed, mm/s.
        voltage_v : float
            The motor voltage applied, V.
        perf_index_mm_s : float
            The node's performance index, mm s.
        stuck_speed_mm_s : float
            The speed below which a driven rope counts as stuck, mm/s.
        runaway_speed_mm_s : float
            The speed above which a rope driven the other way counts as running away, mm/s.
        drive_v : float
            The voltage magnitude above which the rope counts as driven, V.
        filter_s : float, optional
            The length filter's time constant, s (default 0.0: no filtering).
        """
        lf = self.length_f_mm
        dt = t_s - self.t_status_s
        if filter_s > 0.0 and lf == lf and 0.0 < dt < math.inf:
            # complementary filter: the measured length's noise is averaged over
            # filter_s while the node's speed estimate carries the motion (no lag on a
            # ramp); every rope is filtered alike, so a spread of the filtered lengths
            # is the filtered spread
            lf += 0.5 * (self.velocity_mm_s + velocity_mm_s) * dt
            lf += dt / (filter_s + dt) * (length_mm - lf)
        else:
            lf = length_mm
        self.length_f_mm = lf
        self.length_mm = length_mm
        self.velocity_mm_s = velocity_mm_s
        self.voltage_v = voltage_v
        self.perf_index_mm_s = perf_index_mm_s
        self.t_status_s = t_s
        self.fresh = True
        driving = voltage_v > drive_v or voltage_v < -drive_v
        if driving and -stuck_speed_mm_s < velocity_mm_s < stuck_speed_mm_s:
            self.stuck_cycles += 1
        else:
            self.stuck_cycles = 0
        if driving and (
            (velocity_mm_s > runaway_speed_mm_s and voltage_v < 0.0)
            or (velocity_mm_s < -runaway_speed_mm_s and voltage_v > 0.0)
        ):
            self.runaway_cycles += 1
        else:
            self.runaway_cycles = 0

    def update_condition(
        self,
        t_s: float,
        k_mm_s_v: float,
        tau_s: float,
        resistance_ohm: float,
        confidence_pct: float,
        health: int,
        eps_s: float,
    ) -> None:
        """Record a COND frame's condition data.

        Parameters
        ----------
        t_s : float
            The time the COND was received, s.
        k_mm_s_v : float
            The identified velocity gain, mm/s per V.
        tau_s : float
            The identified time constant, s.
        resistance_ohm : float
            The estimated circuit resistance, ohm.
        confidence_pct : float
            The identification's confidence, %.
        health : int
            The node's :class:`~ftcnet.fieldbus.enums.FaultClass` value.
        eps_s : float
            The IMC filter time constant the node runs, s.
        """
        self.k_mm_s_v = k_mm_s_v
        self.tau_s = tau_s
        self.resistance_ohm = resistance_ohm
        self.confidence_pct = confidence_pct
        self.health = health
        self.eps_s = eps_s
        self.t_cond_s = t_s

    def __repr__(self) -> str:
        return (
            f"NodeView(node={self.node}, y={self.length_mm:.1f} mm, "
            f"E={self.perf_index_mm_s:.1f}, tau={self.tau_s:.2f} s, health={self.health})"
        )
