"""The local supervisor: the node's own health from its condition data.

:class:`Supervisor` turns every evaluation window (the identification window, 0.3 s
by default; a span of time, not a count of cycles: a cycle after a lost SYNC counts
with its length, :meth:`Supervisor.add_sample`) into one *indication*: lock-in-place,
float, hard-over, loss of effectiveness, healthy, or no evidence (the class is kept).
The class changes only after the new indication persisted ``persistence_s`` (a fault)
or ``recovery_s`` (back to healthy), with hysteresis on the loss-of-effectiveness
thresholds (``loe_enter > loe_exit``). The float and hard-over tests also run sample
by sample. The window tests and the predicted change of speed they use:
docs/design.md §18.9 (and §7.7); the electrical evidence §18.1-§18.5; the
sample-by-sample tests §18.8.
"""

from __future__ import annotations

import math

from ftcnet.actuator.config import NodeConfig
from ftcnet.fieldbus.enums import FaultClass

__all__ = ["TOTAL_FAILURES", "Supervisor"]

#: The total-failure classes (:attr:`Supervisor.is_total_failure`).
TOTAL_FAILURES = (FaultClass.LOCK_IN_PLACE, FaultClass.FLOAT, FaultClass.HARD_OVER)

#: A driver at a rail (the hard-over tests, window and sample by sample): the voltage
#: the electrical equation says the motor gets within these fractions of the supply,
#: and steady within ``_RAIL_STEADY`` of it.
_RAIL_LO = 0.7
_RAIL_HI = 1.25
_RAIL_STEADY = 0.2
#: A hard-over along the command: over the window the command varied by this share of
#: the supply at least, the motor's voltage by the electrical equation by half as much
#: at most (a driver stuck at a rail does not follow its command).
_RAIL_DEAF_DU = 0.02
#: An open circuit (the float tests): no current where the electrical equation expects
#: this many times ``float_current_a``.
_FLOAT_EXPECT = 5.0
#: The smallest effectiveness ``gamma`` a diagnosed loss of effectiveness can have for
#: its zero current to be explained by the gain (``gamma u = Ke w``, the motor
#: coasting) rather than by an open circuit; the envelope's smallest is 0.3.
_GAIN_MIN = 0.2


def _at_rail(ue: float, um: float) -> bool:
    """``ue`` (the motor's voltage by the electrical equation) at a rail of supply
    ``um``."""
    return _RAIL_LO * um <= abs(ue) <= _RAIL_HI * um


class Supervisor:
    """Classifies the node's health with persistence and hysteresis.

    Parameters
    ----------
    config : NodeConfig
        The node's configuration (thresholds, windows, nominal model).
    """

    def __init__(self, config: NodeConfig) -> None:
        c = config
        self.period_s = c.period_s
        self.window = c.window_cycles
        self.k_n = c.model_k_mm_s_v
        self.tau_n = c.model_tau_s
        self.u_max = c.u_max_v
        self.v_max = c.model_k_mm_s_v * c.u_max_v
        self.stall_v = c.stall_voltage_v
        self.still = c.stall_speed_mm_s
        self.loe_enter = c.loe_enter
        self.loe_exit = c.loe_exit
        self.min_conf = c.min_confidence_pct
        self.min_dv = c.rls_min_dv_mm_s
        w_s = self.window * c.period_s
        self.persist_evals = max(1, round(c.persistence_s / w_s))
        self.recover_evals = max(1, round(c.recovery_s / w_s))
        self.persist_elec = max(1, round(c.electrical_persistence_s / w_s))
        self.recover_elec = max(1, round(c.electrical_recovery_s / w_s))
        self.persist_total = max(1, round(c.hard_over_persistence_s / w_s))
        self.r_enter, self.r_exit = c.r_enter, c.r_exit
        self.gain_enter, self.gain_exit = c.gain_enter, c.gain_exit
        #: the last window's indication came from the electrical evidence (the
        #: shorter persistence applies)
        self.electrical_evidence = False
        #: the last window's hard-over indication came from the electrical equation
        self.fast_total = False
        self.float_current_a = c.float_current_a
        self.persistence_s = c.persistence_s
        #: the windows of a zero current under a diagnosed loss of effectiveness that
        #: a coasting gain fault and an open circuit read alike, s (_coasting_gain)
        self._coast_s = 0.0
        # the sample-by-sample float and hard-over tests (fast_total_s): leaky counts
        # of the samples that show them, and the class they found (docs/design.md
        # §18.8)
        self.fast_total_n = max(1, round(c.fast_total_s / c.period_s))
        self._run_open = 0
        self._run_rail = 0
        self._rail_lo = math.inf
        self._rail_hi = -math.inf
        self._fast: FaultClass | None = None
        self.state = FaultClass.HEALTHY
        self.indication: FaultClass | None = None
        self.changes = 0
        #: windows classified (:meth:`close_window`)
        self.windows = 0
        self._cand: FaultClass | None = None
        self._count = 0
        self._reset_window()
        self._electrical: tuple[float, float] | None = None
        self._residual: tuple[bool, float | None] | None = None
        #: the identified speed offset (mm/s) and whether the speed is an observer's
        #: (:meth:`close_window`), for the window being classified
        self.offset_mm_s = 0.0
        self.noisy_speed = False
        self._r_n = c.model_resistance_ohm
        self._ke_n = c.ke_v_s_rad

    def discard_window(self) -> None:
        """Forget the partial window (the node does after an outage of the cycles too
        long for one sample to stand for it; a lost SYNC or two are samples of 2T or
        3T, see :meth:`add_sample`)."""
        self._reset_window()
        self._run_open = self._run_rail = 0
        self._fast = None

    def _reset_window(self) -> None:
        self._periods = 0.0  # the window's length in periods (sum of dt / T)
        self._u_sum = 0.0
        self._dx = 0.0
        self._v_first: float | None = None
        self._v_last = 0.0
        self._v_absmax = 0.0
        self._i_abs_sum = 0.0
        self._i_n = 0
        self._i_exp_sum = 0.0
        self._i_exp_n = 0
        self._ue_sum = 0.0  # the voltage the electrical equation says the motor gets
        self._u1 = 0.0  # sums of u, u^2, u ue and ue^2 (_coasting_gain)
        self._uu = 0.0
        self._u_ue = 0.0
        self._ue2 = 0.0
        self._ue_min = math.inf
        self._ue_max = -math.inf
        self._u_min = math.inf  # the command over the same samples
        self._u_max = -math.inf

    @property
    def is_total_failure(self) -> bool:
        """True while the class is lock-in-place, float or hard-over."""
        return self.state in TOTAL_FAILURES

    def add_sample(
        self,
        u_prev_v: float,
        v_mm_s: float,
        current_a: float | None,
        omega_rad_s: float | None = None,
        dt_s: float | None = None,
        r_hat_ohm: float | None = None,
        ke_hat_v_s_rad: float | None = None,
    ) -> bool:
        """Add one cycle to the window.

        A cycle after a lost SYNC spans 2T or 3T under the voltage held all through it,
        with ``v_mm_s`` the mean speed over it: it weighs in the window's mean voltage
        and displacement with its length, and the window closes once it spans
        ``window_cycles`` periods (then W in the prediction of the change of speed is
        that time), however many cycles that took.

        Parameters
        ----------
        u_prev_v : float
            The voltage of the interval just ended, V.
        v_mm_s : float
            The rope speed over it, mm/s.
        current_a : float or None
            The current now, A (None where not measured).
        omega_rad_s : float or None
            The motor speed from the encoder, rad/s (None without one).
        dt_s : float or None
            The time since the last cycle, s (None: one period).
        r_hat_ohm, ke_hat_v_s_rad : float or None
            The node's estimates of R and Ke, for the current the electrical equation
            expects (None: the nominal values).

        Returns
        -------
        bool
            True when the window is full: :meth:`close_window` must follow (so the
            identified model is read only when a window closes).
        """
        T = self.period_s
        if dt_s is None or dt_s == T:
            dt, r = T, 1.0
        else:
            dt, r = dt_s, dt_s / T
        if self._v_first is None:
            self._v_first = v_mm_s
        periods = self._periods + r
        self._periods = periods
        self._u_sum += u_prev_v * r  # r = 1.0 on a bus that lost nothing: the plain sum
        self._dx += v_mm_s * dt
        self._v_last = v_mm_s
        av = abs(v_mm_s)
        if av > self._v_absmax:
            self._v_absmax = av
        if current_a is not None:
            self._i_abs_sum += abs(current_a)
            self._i_n += 1
            if omega_rad_s is not None:
                # the current the electrical equation expects: (u - Ke w) / R
                r_hat = self._r_n if r_hat_ohm is None else r_hat_ohm
                ke_hat = self._ke_n if ke_hat_v_s_rad is None else ke_hat_v_s_rad
                i_exp = (u_prev_v - ke_hat * omega_rad_s) / r_hat
                self._i_exp_sum += i_exp
                self._i_exp_n += 1
                # with the nominal R and Ke: the estimates absorb a hard-over within a
                # few samples (R's prior is wide)
                ue = self._r_n * current_a + self._ke_n * omega_rad_s
                self._ue_sum += ue
                if self.state == FaultClass.LOSS_OF_EFFECTIVENESS:
                    # for the effectiveness that fits the window, gamma u = ue: read by
                    # _coasting_gain under this class only (constant within a window)
                    self._u1 += u_prev_v
                    self._uu += u_prev_v * u_prev_v
                    self._u_ue += u_prev_v * ue
                    self._ue2 += ue * ue
                if ue < self._ue_min:
                    self._ue_min = ue
                if ue > self._ue_max:
                    self._ue_max = ue
                if u_prev_v < self._u_min:
                    self._u_min = u_prev_v
                if u_prev_v > self._u_max:
                    self._u_max = u_prev_v
                if self._fast_sample(u_prev_v, current_a, i_exp, ue):
                    return True  # a total failure: the window closes now
        # half a period below the window, so that round-off in the sum does not count
        return periods > self.window - 0.5

    def _fast_sample(self, u: float, i: float, i_exp: float, ue: float) -> bool:
        """One sample of the sample-by-sample total-failure tests; True when one of
        them has held for ``fast_total_s`` (the class is then in ``_fast``).

        Float: no current (below ``float_current_a``) where the electrical equation
        expects five times that. Hard-over: the voltage the motor gets by the
        electrical equation (nominal R and Ke) within 0.7-1.25 of the supply, against
        the command or under a command below ``stall_voltage_v``, and steady (within
        0.2 of the supply over the run): the window tests of :meth:`_indicate`, per
        sample. A hard-over in the direction of a larger command is left to the
        window: with the nominal R, a resistance fault of half the circuit reads 0.35
        of the supply above a command of 6 V while it accelerates (below
        ``stall_voltage_v`` it cannot: ``ue <= u + (R_n - R) u / R``, under 6 V). A
        sample without the indication takes three back (the current's noise, 2 mA,
        reads above 5 mA once in about 80 samples of an open circuit). Only from
        HEALTHY: after a diagnosed loss of effectiveness the window tests decide (a
        gain fault's motor can coast at zero current, ``gamma u = Ke w``, for seconds,
        which reads as an open circuit sample by sample)."""
        if self.state != FaultClass.HEALTHY:
            return False
        fa = self.float_current_a
        if abs(i) < fa and abs(i_exp) >= _FLOAT_EXPECT * fa:
            self._run_open += 1
        elif self._run_open:
            self._run_open = max(0, self._run_open - 3)
        um = self.u_max
        if _at_rail(ue, um) and (u * ue < 0.0 or abs(u) < self.stall_v):
            if self._run_rail == 0:
                self._rail_lo = self._rail_hi = ue
            else:
                self._rail_lo = min(self._rail_lo, ue)
                self._rail_hi = max(self._rail_hi, ue)
            self._run_rail += 1
            if self._rail_hi - self._rail_lo > _RAIL_STEADY * um:
                self._run_rail = 0  # not steady: a driver at a rail is
        elif self._run_rail:
            self._run_rail = max(0, self._run_rail - 3)
        n = self.fast_total_n
        if self._run_open >= n:
            self._fast = FaultClass.FLOAT
        elif self._run_rail >= n:
            self._fast = FaultClass.HARD_OVER
        else:
            return False
        return True

    def close_window(
        self,
        k_hat: float,
        tau_hat_s: float,
        confidence_pct: float,
        offset_mm_s: float = 0.0,
        noisy_speed: bool = False,
        electrical: tuple[float, float] | None = None,
        residual: tuple[bool, float | None] | None = None,
    ) -> bool:
        """Classify the full window (:meth:`add_sample`), start the next.

        Parameters
        ----------
        k_hat, tau_hat_s, confidence_pct : float
            The identified gain (mm/s/V), time constant (s) and the identification's
            confidence (%).
        offset_mm_s : float
            The identified speed offset (the payload's pull), mm/s.
        noisy_speed : bool
            The speed is an observer's estimate from the noisy sensor length (no
            encoder): the tests comparing the change of speed with the model's
            prediction are off (the observer's speed is partly that prediction, and a
            stuck rope would read as a speed change against the command).
        electrical : tuple of float or None
            ``(dr, dg)``: the settled electrical estimates' relative deviations of the
            circuit resistance and of the effectiveness
            (:meth:`ftcnet.actuator.measurement.Measurement.electrical`), None where
            there are none.
        residual : tuple or None
            ``(alarm, mean)``: the electrical residual's alarm is raised, and the mean
            normalised squared residual over the window (None: no sample)
            (:class:`~ftcnet.actuator.diagnosis.ElectricalResidual`); None without a
            current measurement.

        Returns
        -------
        bool
            True when the class changed.
        """
        self.windows += 1
        self.offset_mm_s = offset_mm_s
        self.noisy_speed = noisy_speed
        self._electrical = electrical
        self._residual = residual
        self.electrical_evidence = False
        fast = self._fast
        if fast is not None:
            # a sample-by-sample total failure (_fast_sample): the class changes now
            self._fast = None
            self._run_open = self._run_rail = 0
            self._reset_window()
            self.indication = fast
            self.fast_total = True
            self._change_to(fast)  # (found from HEALTHY only: always a change)
            return True
        ind = self._indicate(k_hat, tau_hat_s, confidence_pct)
        self._reset_window()
        self.indication = ind
        return self._persist(ind)

    def _indicate(self, k_hat: float, tau_hat: float, conf: float) -> FaultClass | None:
        n = self._periods  # the window's length in periods (the cycles on a clean bus)
        w = n * self.period_s
        u = self._u_sum / n
        v0 = self._v_first if self._v_first is not None else 0.0
        v1 = self._v_last
        dv = v1 - v0
        driving = abs(u) >= self.stall_v
        total: FaultClass | None = None
        ok_total = False
        i_mean = self._i_abs_sum / self._i_n if self._i_n else None
        # no current although the electrical equation asks for one: an open driver
        i_exp = abs(self._i_exp_sum / self._i_exp_n) if self._i_exp_n else None
        open_circuit = (
            i_mean is not None
            and i_mean < self.float_current_a
            and (i_exp is None or i_exp >= _FLOAT_EXPECT * self.float_current_a)
        )
        if not open_circuit:
            self._coast_s = 0.0
        elif self.state == FaultClass.LOSS_OF_EFFECTIVENESS and self._coasting_gain(w):
            open_circuit = False
        still = self._v_absmax < self.still
        # the change of speed the nominal model predicts for this window's voltage and
        # motion, tau dv = k U + c W - dx (the identified offset, kept plausible)
        c = min(max(self.offset_mm_s, -0.1 * self.v_max), 0.1 * self.v_max)
        # the model: the confident identification where there is one (a diagnosed loss
        # of effectiveness changes k or tau, and the nominal model would see a gain
        # fault's slower speed change as one against the command), else the nominal
        if conf >= self.min_conf and k_hat > 0.0 and tau_hat > 0.0:
            k_m, tau_m = k_hat, tau_hat
        else:
            k_m, tau_m = self.k_n, self.tau_n
        dv_pred = (k_m * u * w + c * w - self._dx) / tau_m
        informative = not self.noisy_speed and abs(dv_pred) >= 5.0 * self.min_dv
        ratio = dv / dv_pred if informative else 1.0
        # the change a drive with no effect at all would give (gamma = 0: the rope
        # coasting, tau dv = c W - dx); every gain loss lies between it and dv_pred, so
        # only a change beyond it is against the command: a rope at 60 mm/s whose drive
        # lost 65 % of its effect slows under a saturated command (ratio -0.3 and
        # lower), a loss of effectiveness, not a hard-over
        coast = ((c * w - self._dx) / tau_m) / dv_pred if informative else 0.0
        against = min(-0.15, coast - 0.15)
        # the voltage the motor gets by the electrical equation (the estimates of R and
        # Ke): near the supply, steady, and well above or against the command is a
        # driver stuck at a rail (a loss of effectiveness gets less than the command, a
        # resistance change is absorbed by the estimate of R)
        ue_hard_over = False
        if self._i_exp_n:
            ue = self._ue_sum / self._i_exp_n
            um = self.u_max
            due = self._ue_max - self._ue_min
            du = self._u_max - self._u_min
            ue_hard_over = (
                _at_rail(ue, um)
                and due <= _RAIL_STEADY * um
                and (u * ue < 0.0 or (
                    # along the command: well above it, and deaf to it (a resistance
                    # fault's ue = u R_n / R follows the command; design §18.9)
                    abs(ue) - abs(u) >= 0.35 * um
                    and du >= _RAIL_DEAF_DU * um and due <= 0.5 * du))
            )
        self.fast_total = ue_hard_over
        if driving and still:
            total = FaultClass.FLOAT if open_circuit else FaultClass.LOCK_IN_PLACE
        elif ue_hard_over and not open_circuit:
            total = FaultClass.HARD_OVER
        elif open_circuit and (driving or i_exp is not None):
            total = FaultClass.FLOAT
        elif informative and ratio <= against:
            total = FaultClass.HARD_OVER  # the speed changes against the command
        elif (
            driving
            and u * v1 < 0.0
            and abs(v1) >= 0.5 * self.v_max
            and abs(v1) >= abs(v0) - 0.1 * self.still
        ):
            total = FaultClass.HARD_OVER
        elif informative and ratio < 0.15 and i_mean is None:
            total = FaultClass.FLOAT  # the speed does not respond
        elif (
            driving
            and not self.noisy_speed
            and u * v1 > 0.0
            and abs(v1) >= 5.0 * self.still
            and ratio >= 0.3
        ):
            ok_total = True  # the rope follows the command (an observer's speed, built
            # on the model, would follow it by construction: no evidence there)
        if total is not None:
            return total
        if self.state in TOTAL_FAILURES and not ok_total:
            return None  # no evidence either way: keep the total-failure class
        # loss of effectiveness: the electrical evidence (fast, where there is a current
        # measurement) and the identified model (the mechanical evidence: friction)
        elec = self._electrical_indication()
        res = self._residual
        if res is not None and res[0] and res[1] is not None:
            # the residual's alarm is raised: the window's residual against the healthy
            # plant says whether the plant still differs from it (a mean of the
            # normalised squared residual of 4 is an offset of 1.7 noise rms all
            # through the window) or is back at it (a healthy window's mean is 1 +- 0.26)
            um = self.u_max
            ue = self._ue_sum / self._i_exp_n if self._i_exp_n else 0.0
            rail = _at_rail(ue, um) and (
                u * ue < 0.0 or abs(ue) - abs(u) >= 0.35 * um)
            if res[1] >= 4.0 and not rail:  # not a driver at a rail (a hard-over)
                self.electrical_evidence = True
                return FaultClass.LOSS_OF_EFFECTIVENESS
            if res[1] < 2.0 and elec != FaultClass.LOSS_OF_EFFECTIVENESS:
                self.electrical_evidence = True
                return FaultClass.HEALTHY
        mech = self._mechanical_indication(k_hat, tau_hat, conf)
        # the settled electrical estimates first where there are any (the identified
        # model lags a change by its re-identification, five windows); the identified
        # model alone shows a friction increase (it moves neither R nor Ke); the node
        # gives conf 0 for a model identified before the last change of class, which
        # would otherwise keep a cleared fault
        if elec == FaultClass.LOSS_OF_EFFECTIVENESS:
            self.electrical_evidence = True
            return elec
        if mech == FaultClass.LOSS_OF_EFFECTIVENESS:
            return mech
        if elec is not None:
            self.electrical_evidence = True
            return elec
        if mech is not None:
            return mech
        if conf >= self.min_conf:
            # between the thresholds: the hysteresis band keeps the class
            return self.state if self.state != FaultClass.HARD_OVER else None
        if self.state == FaultClass.LOSS_OF_EFFECTIVENESS:
            return None
        return FaultClass.HEALTHY if ok_total or self.state in TOTAL_FAILURES else None

    def _coasting_gain(self, w_s: float) -> bool:
        """True when the window's zero current is a gain fault's motor coasting, not an
        open circuit: one effectiveness ``gamma`` in ``[_GAIN_MIN, 1.1]`` fits the
        window, ``gamma u = ue`` with ``ue = R_n i + Ke_n w`` (the electrical equation
        of a motor that gets ``gamma u``), to a current residual (its rms over ``R_n``)
        below ``float_current_a`` (the sensor's noise, 2 mA, where it fits); and
        either the command moved enough for an open circuit to show against that fit
        (its residual would be ``gamma std(u) / R_n``: at least twice
        ``float_current_a``), or the windows that could not tell the two apart (a
        steady or saturated command) have lasted less than ``persistence_s`` so far.

        Under a diagnosed loss of effectiveness the resistance estimate that gives the
        open-circuit test its expected current can be stale: it skips the samples
        below its minimum current, which is where such a motor coasts (docs/design.md
        §18.8). An open driver draws no current whatever the command, so ``ue = Ke
        w`` does not follow it; this motor's current follows ``(gamma u - Ke w) / R``
        as the command moves. Under a steady command both read alike: the diagnosed
        class is kept for ``persistence_s``, then the open circuit counts.

        Parameters
        ----------
        w_s : float
            The window's length, s.
        """
        n = self._i_exp_n
        uu = self._uu
        if n == 0 or uu <= 0.0:
            return False
        g = self._u_ue / uu  # least squares: gamma u = ue
        if not (_GAIN_MIN <= g <= 1.1):
            return False
        res2 = max(self._ue2 - g * self._u_ue, 0.0) / n  # mean (ue - gamma u)^2
        r_n = self._r_n
        fa = self.float_current_a
        if not math.sqrt(res2) < fa * r_n:
            return False
        mean = self._u1 / n
        var = max(uu / n - mean * mean, 0.0)
        if g * math.sqrt(var) >= 2.0 * fa * r_n:
            return True  # an open circuit would not have fitted these commands
        if self._coast_s < self.persistence_s:
            self._coast_s += w_s
            return True
        return False

    def _electrical_indication(self) -> FaultClass | None:
        e = self._electrical
        if e is None:
            return None
        dr, dg = e
        if dr >= self.r_enter or dg >= self.gain_enter:
            return FaultClass.LOSS_OF_EFFECTIVENESS
        if dr < self.r_exit and dg < self.gain_exit:
            return FaultClass.HEALTHY
        return None  # the hysteresis band: no evidence (the identified model may tell)

    def _mechanical_indication(self, k_hat: float, tau_hat: float,
                               conf: float) -> FaultClass | None:
        if conf < self.min_conf:
            return None
        dev = max(abs(tau_hat / self.tau_n - 1.0), abs(k_hat / self.k_n - 1.0))
        if dev >= self.loe_enter:
            return FaultClass.LOSS_OF_EFFECTIVENESS
        if dev < self.loe_exit:
            return FaultClass.HEALTHY
        return None

    def _persist(self, ind: FaultClass | None) -> bool:
        if self.state == FaultClass.HARD_OVER and ind == FaultClass.LOCK_IN_PLACE:
            ind = None  # a hard-over rope ends at its end stop: still, but not locked
        if ind is None:
            return False  # no evidence: neither for nor against the candidate
        if ind == self.state:
            self._cand = None
            self._count = 0
            return False
        if ind != self._cand:
            self._cand = ind
            self._count = 0
        self._count += 1
        if ind == FaultClass.HEALTHY:
            need = self.recover_elec if self.electrical_evidence else self.recover_evals
        elif ind == FaultClass.LOSS_OF_EFFECTIVENESS:
            need = self.persist_elec if self.electrical_evidence else self.persist_evals
        elif ind == FaultClass.FLOAT and self.state == FaultClass.LOSS_OF_EFFECTIVENESS:
            # after a loss of effectiveness an open circuit must persist for the full
            # mechanical persistence: a gain fault's motor coasts at zero current
            # (gamma u = Ke w) for a window or two (docs/design.md §18.8)
            need = self.persist_evals
        elif ind == FaultClass.FLOAT or (ind == FaultClass.HARD_OVER and self.fast_total):
            need = self.persist_total
        else:
            need = self.persist_evals
        if self._count >= need:
            self._change_to(ind)
            return True
        return False

    def _change_to(self, cls: FaultClass) -> None:
        """The class changes to ``cls`` (no candidate pending any more)."""
        self.state = cls
        self._coast_s = 0.0
        self._cand = None
        self._count = 0
        self.changes += 1
