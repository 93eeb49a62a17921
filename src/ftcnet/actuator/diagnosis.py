"""Local diagnosis of a smart actuator: the condition data of the paper (section 3.2.2).

- :class:`VelocityIdentifier`: ``k`` (mm/s per V), ``tau`` (s) and a speed offset
  ``c`` (the payload's pull, mm/s) of ``k/(s(tau s + 1))`` from the node's voltage and
  rope motion, by RLS with forgetting on the integral form of ``tau dv/dt + v = k u +
  c`` over decimation windows (docs/design.md §7.8).
- :class:`ResistanceEstimator`: the armature circuit resistance, by RLS of
  ``u = R i + Ke w`` with the measured current (§18.1).
- :class:`ElectricalResidual`: a CUSUM on the residual ``u - R0 i - Ke0 w`` against the
  node's own healthy estimates: a resistance or gain fault within a few samples, at
  rest or at speed (§18.5).
- :class:`PerformanceIndex`: ``E_i`` of eq. (26), the integral of ``|r - y|`` over the
  last ``rho`` seconds (mm s), as a sliding window.
- :class:`SpeedObserver`: the rope speed from the sensor length without an encoder.
"""

from __future__ import annotations

import functools
import math

from ftcnet.checks import require_in_range, require_nonnegative, require_positive
from ftcnet.errors import ParameterError

__all__ = ["ElectricalResidual", "PerformanceIndex", "ResistanceEstimator", "VelocityIdentifier"]


class VelocityIdentifier:
    """RLS with forgetting for ``theta = (tau, k, c)`` on decimation windows.

    Parameters
    ----------
    period_s : float
        Control period T, s.
    window_cycles : int
        Window length in cycles (W = window_cycles * T).
    forgetting : float
        Forgetting factor per window update, in [0.5, 1].
    min_dv_mm_s : float
        Excitation threshold: a window whose speed changed by less than this is skipped.
    tau0_s, k0 : float
        Prior estimates (the nominal model), s and mm/s per V.
    """

    def __init__(
        self,
        *,
        period_s: float,
        window_cycles: int,
        forgetting: float,
        min_dv_mm_s: float,
        tau0_s: float,
        k0: float,
    ) -> None:
        self.period_s = require_positive("period_s", period_s, "s")
        if isinstance(window_cycles, bool) or not isinstance(window_cycles, int) or (
            window_cycles < 2
        ):
            raise ParameterError(f"window_cycles must be an int >= 2, got {window_cycles!r}")
        self.window_cycles = window_cycles
        self.forgetting = require_in_range("forgetting", forgetting, 0.5, 1.0)
        self.min_dv = require_nonnegative("min_dv_mm_s", min_dv_mm_s, "mm/s")
        tau0 = require_positive("tau0_s", tau0_s, "s")
        k0 = require_positive("k0", k0, "mm/s/V")
        self.tau0 = tau0
        self.k0 = k0
        self.theta = [tau0, k0, 0.0]
        # A weak prior (ten times the nominal values, 100 mm/s for the offset): after a
        # few informative windows the estimate is the data's, not the nominal model's.
        self.P = [
            [(10.0 * tau0) ** 2, 0.0, 0.0],
            [0.0, (10.0 * k0) ** 2, 0.0],
            [0.0, 0.0, 1e4],
        ]
        self._P0 = [row[:] for row in self.P]
        self.sigma2 = 0.0  # residual variance (mm^2), forgetting-weighted mean
        self._wsum = 0.0
        self._outliers = 0
        self.resets = 0
        self._conf = 0.0
        self.updates = 0
        self.skipped = 0
        self.nonphysical = 0  # windows dropped: they took tau to <= 0 (_rls)
        self._x_prev: float | None = None
        self._n = 0  # samples since the current window opened
        self._xm0 = 0.0
        self._v0 = 0.0
        self._u_int = 0.0
        self._w_extra = 0.0  # s: the window's length beyond _n periods (update)
        # a window closes at the first sample that makes it window_cycles periods long
        # (half a period below, so round-off in the sum of the intervals does not count)
        self._w_close = (window_cycles - 0.5) * self.period_s
        self._open = False

    @property
    def tau_s(self) -> float:
        """Identified time constant, s."""
        return self.theta[0]

    @property
    def k(self) -> float:
        """Identified velocity gain, mm/s per V."""
        return self.theta[1]

    @property
    def offset_mm_s(self) -> float:
        """Identified constant speed offset (payload pull), mm/s."""
        return self.theta[2]

    def reset_window(self) -> None:
        """Forget the partial window and the last position (after a gap in the data)."""
        self._x_prev = None
        self._open = False
        self._n = 0
        self._w_extra = 0.0

    def update(self, x_mm: float | None, u_prev_v: float, dt_s: float | None = None) -> bool:
        """Feed one sample: the position now and the voltage of the interval just ended.

        Parameters
        ----------
        x_mm : float | None
            The position now, mm. ``None`` (no reading) is a gap: the partial window is
            forgotten.
        u_prev_v : float
            The voltage applied (held) since the last sample, V.
        dt_s : float | None
            The time since the last sample, s; None is one period. A sample after a
            lost SYNC spans 2T or 3T: it is used with its length (class docstring).

        Returns
        -------
        bool
            True when a window closed and the estimate was updated.
        """
        if x_mm is None:
            self.reset_window()
            return False
        T = self.period_s
        h = T if dt_s is None else dt_s
        xp = self._x_prev
        self._x_prev = x_mm
        if xp is None:
            return False
        half = 0.5 * h * u_prev_v
        # the window's length is n T plus what its samples' intervals add to one period
        # each (0.0 on a bus that lost nothing: W is then n T, as many periods as
        # samples); the first and the last sample count with half their interval
        d = h - T
        if self._open:
            self._u_int += half
            n = self._n + 1
            self._n = n
            extra = self._w_extra
            if n * T + extra + 0.5 * d < self._w_close:
                # inside the window only the voltage integral moves: the speed and the
                # midpoint position are needed at the window's edges only
                self._u_int += half
                if d != 0.0:
                    self._w_extra = extra + d
                return False
        v = (x_mm - xp) / h
        xm = 0.5 * (x_mm + xp)
        if not self._open:
            self._open = True
            self._n = 0
            self._xm0 = xm
            self._v0 = v
            self._u_int = half
            self._w_extra = 0.5 * d
            return False
        dx = xm - self._xm0
        dv = v - self._v0
        u_int = self._u_int
        w = self._n * T + (self._w_extra + 0.5 * d)
        self._xm0 = xm
        self._v0 = v
        self._u_int = half
        self._n = 0
        self._w_extra = 0.5 * d
        if abs(dv) < self.min_dv:
            self.skipped += 1
            return False
        self._rls(-dv, u_int, w, dx)
        return True

    def _rls(self, p0: float, p1: float, p2: float, y: float) -> None:
        P = self.P
        th = self.theta
        lam = self.forgetting
        # Pphi
        g0 = P[0][0] * p0 + P[0][1] * p1 + P[0][2] * p2
        g1 = P[1][0] * p0 + P[1][1] * p1 + P[1][2] * p2
        g2 = P[2][0] * p0 + P[2][1] * p1 + P[2][2] * p2
        den = lam + p0 * g0 + p1 * g1 + p2 * g2
        k0 = g0 / den
        k1 = g1 / den
        k2 = g2 / den
        err = y - (th[0] * p0 + th[1] * p1 + th[2] * p2)
        # Outliers and covariance resetting: a window whose a-priori error exceeds five
        # standard deviations is not used; two in a row mean the plant changed (a
        # fault), and the old data must not be blended with the new into a compromise
        # no plant has: the covariance goes back to the weak prior.
        if self.updates >= 10 and err * err > 25.0 * self.sigma2 * (den / lam):
            self._outliers += 1
            if self._outliers >= 2:
                self._outliers = 0
                self.resets += 1
                self.P = [row[:] for row in self._P0]
                self.sigma2 = 0.0
                self._wsum = 0.0
                self.updates = 0
                self._conf = 0.0
                self._rls(p0, p1, p2, y)
            return
        self._outliers = 0
        tau_new = th[0] + k0 * err
        if not tau_new > 0.0:
            # a window that takes tau out of the physical region is data the model
            # cannot explain with the estimate's uncertainty, not a plant: it is
            # dropped, estimate and covariance as they were. Clipped instead (as tau
            # was before), the estimate lost what it had learned and, with the
            # covariance shrunk, converged on a ramp's constant voltage (where only
            # k u + c is seen) to a k/c split with the payload's sign wrong
            # (docs/design.md §7.8)
            self.nonphysical += 1
            return
        th[0] = tau_new
        th[1] += k1 * err
        th[2] += k2 * err
        gains = (k0, k1, k2)
        rows = (g0, g1, g2)  # phi' P (P symmetric)
        inv = 1.0 / lam
        for i in range(3):
            ki = gains[i]
            Pi = P[i]
            for j in range(3):
                Pi[j] = (Pi[j] - ki * rows[j]) * inv
        # keep P symmetric against round-off
        for i in range(3):
            for j in range(i + 1, 3):
                s = 0.5 * (P[i][j] + P[j][i])
                P[i][j] = s
                P[j][i] = s
        # a-priori residual variance, the same forgetting
        w_old = lam * self._wsum
        self._wsum = w_old + 1.0
        self.sigma2 = (w_old * self.sigma2 + err * err / (den / lam)) / self._wsum
        self.updates += 1
        if not th[1] > 0.0:  # keep the estimate physical (k 0: a drive that is gone)
            th[1] = 1e-3 * self.k0
        if self.updates < 5:
            self._conf = 0.0
        else:
            rel = self.relative_std_tau()
            self._conf = max(0.0, min(100.0, 100.0 * (1.0 - rel / 0.1)))

    def relative_std_tau(self) -> float:
        """Estimated relative standard deviation of ``tau`` (sqrt(sigma^2 P_tt) / tau)."""
        var = self.sigma2 * self.P[0][0]
        return math.sqrt(var) / self.theta[0] if var > 0.0 else 0.0

    def confidence_pct(self) -> float:
        """Confidence in the estimate, 0..100 %.

        0 until five windows were used; then ``100 (1 - s / 0.1)`` clipped at 0, with
        ``s`` the relative standard deviation of ``tau`` (a 10 % spread is 0 %).
        Computed when the estimate is updated.
        """
        return self._conf


class ResistanceEstimator:
    """RLS for the armature circuit resistance and back-EMF constant, ``u = R i + Ke w``.

    ``Ke`` is estimated along with ``R`` (its prior the datasheet value) because a
    manufacturing spread of a few percent in ``Ke`` would otherwise, at speed, bias
    ``R`` by ``dKe w / i`` (the current at steady speed is only the load's ~20 mA).

    Parameters
    ----------
    ke_v_s_rad : float
        Prior back-EMF constant, V s/rad.
    forgetting : float
        Forgetting factor per sample.
    min_current_a : float
        Samples with ``|i|`` below this are skipped (no excitation).
    r0_ohm : float
        Prior resistance, ohm.
    """

    def __init__(
        self, *, ke_v_s_rad: float, forgetting: float, min_current_a: float, r0_ohm: float
    ) -> None:
        ke = require_positive("ke_v_s_rad", ke_v_s_rad, "V s/rad")
        self.forgetting = require_in_range("forgetting", forgetting, 0.5, 1.0)
        self.min_current = require_nonnegative("min_current_a", min_current_a, "A")
        r0 = require_positive("r0_ohm", r0_ohm, "ohm")
        self.theta = [r0, ke]
        # prior: R to 50 %, Ke to 5 %
        self.P = [[(0.5 * r0) ** 2, 0.0], [0.0, (0.05 * ke) ** 2]]
        self.updates = 0

    @property
    def r_ohm(self) -> float:
        """Estimated circuit resistance, ohm."""
        return self.theta[0]

    @property
    def ke_v_s_rad(self) -> float:
        """Estimated back-EMF constant, V s/rad."""
        return self.theta[1]

    def update(self, u_prev_v: float, current_a: float, omega_rad_s: float) -> bool:
        """Feed the voltage of the period just ended, the current now and the mean motor
        speed over the period. Returns True if the sample was used.

        Parameters
        ----------
        u_prev_v : float
            The voltage applied over the period just ended, V.
        current_a : float
            The motor current now, A; a sample below ``min_current`` in magnitude is skipped.
        omega_rad_s : float
            The mean motor speed over the period, rad/s.

        Returns
        -------
        bool
            True if the sample was used.
        """
        i = current_a
        if abs(i) < self.min_current:
            return False
        w = omega_rad_s
        P0, P1 = self.P
        p00, p01 = P0
        p10, p11 = P1
        th = self.theta
        r, ke = th
        lam = self.forgetting
        g0 = p00 * i + p01 * w
        g1 = p10 * i + p11 * w
        den = lam + i * g0 + w * g1
        k0 = g0 / den
        k1 = g1 / den
        err = u_prev_v - (r * i + ke * w)
        th[0] = r + k0 * err
        th[1] = ke + k1 * err
        inv = 1.0 / lam
        p00 = (p00 - k0 * g0) * inv
        p01 = (p01 - k0 * g1) * inv
        p11 = (p11 - k1 * g1) * inv
        P0[0] = p00
        P0[1] = p01
        P1[0] = p01
        P1[1] = p11
        self.updates += 1
        return True


#: The mean of a chi-square variable of one degree of freedom below 9 (a normal sample
#: within 3 sigma): E[x | x < 9] = 1 - 6 phi(3) / (2 Phi(3) - 1) = 0.97334
#: (scipy.stats.chi2(1).expect(lambda x: x, ub=9, conditional=True)).
_CHI2_TRUNC9 = 0.9733369246698526


class ElectricalResidual:
    """Change detection on the electrical equation's residual (docs/design.md §18).

    The residual of a sample is ``e = u - R0 i - Ke0 w``: the commanded voltage of the
    period just ended, the current now and the mean motor speed, with ``(R0, Ke0)`` the
    resistance estimate's values of a healthy plant (the estimate as it was
    ``delay_s`` ago, taken only while :attr:`tracking`; frozen by an alarm). Healthy,
    ``e`` is the current sensor's noise times R (2 mA rms: 0.03 V) and zero mean: the
    motor's electrical time constant L/R (0.14 ms) is far below the period. A
    resistance fault adds ``dR i``, a loss of effectiveness ``(1 - gamma) u``, at any
    speed, also at rest with a holding current; a friction fault adds nothing (it is
    mechanical).

    The detector is a CUSUM of the normalised squared residual,
    ``g = max(0, g + e^2 / s^2 - drift)`` with ``s^2`` the healthy residual variance
    (learnt, forgetting-weighted, while tracking, from every sample within 3 s while
    ``g`` is below half the threshold) and an alarm at ``g >= threshold``.
    Healthy, ``e^2 / s^2`` is chi-square with one degree of freedom (mean 1), and with
    ``drift = 3`` the statistic drifts down by 2 per sample: the threshold 60 is crossed
    only by a run of samples each several s^2 above the noise, never by the noise (a
    single sample above 63 s^2 is a 8-sigma event). A residual of 2 s (a 5 % resistance
    change at 0.2 A) alarms in about 60 samples, of 5 s (a 0.75x resistance fault at
    0.2 A is 25 s) in 3.

    The detector also sums ``e^2 / s^2`` per diagnosis window (:meth:`window_mean`): the
    supervisor reads whether the plant still differs from the healthy reference (the
    window mean well above 1) or is back at it (the mean near 1: a fault that cleared).

    Parameters
    ----------
    period_s : float
        Control period T, s.
    delay_s : float
        Age of the reference values, s (a fault's first samples never enter it).
    drift, threshold : float
        The CUSUM's drift and alarm threshold (in units of the residual variance).
    warmup : int
        Samples of residual before the variance is trusted (no alarm before).
    """

    def __init__(self, *, period_s: float, delay_s: float = 1.0, drift: float = 3.0,
                 threshold: float = 60.0, warmup: int = 300) -> None:
        T = require_positive("period_s", period_s, "s")
        self._every = 10
        n = max(1, round(require_positive("delay_s", delay_s, "s") / (self._every * T)))
        self._ring: list[tuple[float, float, float, float, float] | None] = [None] * n
        self._ri = 0
        self._k = 0
        self.drift = require_positive("drift", drift)
        self.threshold = require_positive("threshold", threshold)
        self.warmup = warmup
        #: ``(R0, Ke0, P_RR, P_RK, P_KK)``: the reference and the estimate's covariance
        self.ref: tuple[float, float, float, float, float] | None = None
        self.sigma2 = 0.0
        self._n = 0
        self.g = 0.0
        #: the alarm is raised (latched until :meth:`rearm`)
        self.alarm = False
        #: how many alarms were raised
        self.alarms = 0
        #: the reference follows the (delayed) estimate: the node says the plant is healthy
        self.tracking = True
        self._zsum = 0.0
        self._zn = 0
        self._p0 = [0.0, 0.0]
        #: the mean of the last window (:meth:`window_mean`), None before one
        self.last_mean: float | None = None

    def update(self, u_v: float, current_a: float, omega_rad_s: float,
               r_hat_ohm: float, ke_hat: float, p: list[list[float]]) -> bool:
        """Feed one sample, the resistance estimate's values now and its covariance
        ``p`` (:attr:`ResistanceEstimator.P`). Returns True on the sample that raises
        the alarm.

        Parameters
        ----------
        u_v : float
            The voltage of the sample, V.
        current_a : float
            The motor current, A.
        omega_rad_s : float
            The motor speed, rad/s.
        r_hat_ohm : float
            The resistance estimate now, ohm.
        ke_hat : float
            The back-EMF constant estimate now, V s/rad.
        p : list[list[float]]
            The estimate's 2 x 2 covariance (:attr:`ResistanceEstimator.P`).

        Returns
        -------
        bool
            True on the sample that raises the alarm, else False.
        """
        k = self._k + 1
        self._k = k
        if self.tracking and not self.alarm and k % self._every == 0:
            ref = self.ref
            # after the warm-up an estimate off the healthy reference by more than the
            # variance floor (1 % of R, 0.3 % of Ke: one on its way back after a fault,
            # or a fault the alarm has not yet seen) is taken only when it is much
            # better known than the reference (a reference taken while the estimate
            # still converged): the reference moves only with a slow drift
            if ref is None or self._n < self.warmup or (
                    abs(r_hat_ohm / ref[0] - 1.0) <= 0.01
                    and abs(ke_hat / ref[1] - 1.0) <= 0.003) or (
                    p[0][0] < 0.25 * ref[2] and p[1][1] < 0.25 * ref[4]):
                ring = self._ring
                i = self._ri
                old = ring[i]
                ring[i] = (r_hat_ohm, ke_hat, self._abs_var(0, p[0][0]), 0.0,
                           self._abs_var(1, p[1][1]))
                self._ri = (i + 1) % len(ring)
                if old is not None:
                    self.ref = old
        ref = self.ref
        if ref is None:
            return False
        i_a, w = current_a, omega_rad_s
        e = u_v - ref[0] * i_a - ref[1] * w
        e2 = e * e
        # the variance of the residual is s^2 + phi' P phi, with phi = (i, w) and P the
        # estimate's covariance when the reference was taken (its prior while the
        # estimate has seen nothing: a rope at rest since the start); a floor of 1 % of
        # R0 and 0.3 % of Ke0 stands for what the static model leaves out
        q = ref[2] * i_a * i_a + 2.0 * ref[3] * i_a * w + ref[4] * w * w
        n = self._n
        if n < self.warmup:
            # the healthy variance: the plain mean over the warm-up, of the samples the
            # reference's uncertainty does not blur (1e-4 V^2: a tenth of the noise's)
            if q <= 1e-4:
                self.sigma2 = (n * self.sigma2 + e2) / (n + 1)
                self._n = n + 1
            return False
        fl_r = 0.01 * ref[0] * i_a
        fl_k = 0.003 * ref[1] * w
        var = self.sigma2 + q + fl_r * fl_r + fl_k * fl_k
        z = e2 / var if var > 0.0 else 0.0
        self._zsum += z
        self._zn += 1
        if self.alarm:
            return False
        g = self.g + z - self.drift
        if g <= 0.0:
            g = 0.0
        if self.tracking and z < 9.0 and q <= 1e-4 and g < 0.5 * self.threshold:
            # the variance follows every sample within 3 s of the noise while the
            # statistic is far from an alarm, the mean of such a sample's e^2 being
            # _CHI2_TRUNC9 s^2. (Learning only from the samples that bring the
            # statistic to 0 kept the small ones: the variance fell to a third of the
            # noise's in 100 s at rest, and a healthy rope held by its loop alarmed.)
            self.sigma2 = 0.999 * self.sigma2 + 0.001 * e2 / _CHI2_TRUNC9
        self.g = g
        if g >= self.threshold:
            self.alarm = True
            self.alarms += 1
            return True
        return False

    def _abs_var(self, j: int, p_jj: float) -> float:
        """The variance of estimate ``j`` in V-consistent units: the estimator's P is
        its prior where it has seen nothing and ``(prior^-1 + information)^-1`` after,
        the information counted as if the noise were 1 V^2; the information is scaled
        by the learnt noise variance here (the largest P seen is the prior)."""
        p0 = self._p0[j]
        if p_jj > p0:
            self._p0[j] = p0 = p_jj
        s2 = self.sigma2 if self.sigma2 > 0.0 else 1e-3
        info = max(0.0, 1.0 / p_jj - 1.0 / p0) if p_jj > 0.0 else 0.0
        return 1.0 / (1.0 / p0 + info / s2)

    def window_mean(self) -> float | None:
        """The mean of ``e^2 / s^2`` since the last call (None: no sample), and start
        the next window."""
        n = self._zn
        m = self._zsum / n if n else None
        self._zsum = 0.0
        self._zn = 0
        self.last_mean = m
        return m

    @property
    def back_at_reference(self) -> bool:
        """The alarm is raised and the last window's mean (:meth:`window_mean`) is that
        of a healthy plant (below 2): the fault cleared, the plant is its healthy self."""
        m = self.last_mean
        return self.alarm and m is not None and m < 2.0

    def rearm(self) -> None:
        """The plant is healthy again (the node's class): clear the alarm. The
        reference stays that of the healthy plant before the fault and follows the
        estimate again once the estimate is back at it (:meth:`update`)."""
        self.alarm = False
        self.g = 0.0


class PerformanceIndex:
    """``E_i`` of eq. (26): the integral of ``|r - y|`` over the last ``rho`` s, mm s.

    A ring buffer of ``rho / T`` samples with a running sum; the sum is recomputed once
    per wrap so round-off does not accumulate.

    Parameters
    ----------
    period_s : float
        The control period ``T``, s, > 0.
    window_cycles : int
        The window ``rho / T``, cycles, >= 1.

    Raises
    ------
    ParameterError
        ``period_s`` not > 0, or ``window_cycles`` not an int >= 1.
    """

    def __init__(self, *, period_s: float, window_cycles: int) -> None:
        self.period_s = require_positive("period_s", period_s, "s")
        if isinstance(window_cycles, bool) or not isinstance(window_cycles, int) or (
            window_cycles < 1
        ):
            raise ParameterError(f"window_cycles must be an int >= 1, got {window_cycles!r}")
        self._buf = [0.0] * window_cycles
        self._n = window_cycles
        self._i = 0
        self._sum = 0.0

    @property
    def value(self) -> float:
        """The index now, mm s."""
        return self._sum * self.period_s

    def update(self, abs_error_mm: float, periods: int = 1) -> float:
        """Add one sample of ``|r - y|`` (mm) and return the index, mm s.

        ``periods``: how many periods the sample spans (a cycle after lost SYNCs spans
        2 or 3); it stands for each of them, as a sample stands for its one period
        (the rectangle rule), so the index stays the integral over ``rho`` seconds and
        not over ``rho / T`` cycles.

        Parameters
        ----------
        abs_error_mm : float
            ``|r - y|`` of the sample, mm.
        periods : int, optional
            How many periods the sample spans, >= 1 (default 1).

        Returns
        -------
        float
            The index, mm s.
        """
        buf = self._buf
        i = self._i
        self._sum += abs_error_mm - buf[i]
        buf[i] = abs_error_mm
        i += 1
        if i == self._n:
            i = 0
            self._sum = math.fsum(buf)
        self._i = i
        if periods > 1:  # rare (a lost SYNC): the same for each further period
            for _ in range(min(periods, self._n) - 1):
                self.update(abs_error_mm)
        return self._sum * self.period_s


@functools.lru_cache(maxsize=64)
def _observer_design(
    T: float, k: float, tau: float, r: float, qa: float
) -> tuple[tuple[tuple[float, ...], ...], tuple[float, ...], tuple[float, ...]]:
    """Discrete model and steady-state Kalman gain of :class:`SpeedObserver`.

    Cached: every node of a run (and every run of a campaign) with the same nominal
    model gets the same matrices, and the expm and Riccati solve are the bulk of a
    node's construction (most of it waking BLAS threads on a busy machine). The result
    is a pure function of the arguments, so a cached value is the value.
    """
    import numpy as np
    from scipy.linalg import expm, solve_discrete_are

    ac = np.array([[0.0, 1.0, 0.0], [0.0, -1.0 / tau, 1.0 / tau], [0.0, 0.0, 0.0]])
    bc = np.array([[0.0], [k / tau], [0.0]])
    m = np.zeros((4, 4))
    m[:3, :3] = ac * T
    m[:3, 3:] = bc * T
    e = expm(m)
    a, b = e[:3, :3], e[:3, 3]
    q = np.diag([0.0, (qa * T) ** 2, (0.01 * qa * T) ** 2])
    c = np.array([[1.0, 0.0, 0.0]])
    p = solve_discrete_are(a.T, c.T, q, np.array([[r]]))
    gain = (p @ c.T / (c @ p @ c.T + r)).ravel()
    return (
        tuple(tuple(float(x) for x in row) for row in a),
        tuple(float(x) for x in b),
        tuple(float(x) for x in gain),
    )


class SpeedObserver:
    """Rope speed from the noisy sensor length where there is no encoder.

    A steady-state Kalman filter on the nominal model with a constant speed offset,
    states ``(x, v, d)``: ``dx/dt = v``, ``tau dv/dt = k u + d - v``, ``dd/dt = 0``,
    discretised exactly for the zero-order-held voltage; the gain solves the discrete
    Riccati equation once (:func:`scipy.linalg.solve_discrete_are`). The cycle is plain
    floats.

    Parameters
    ----------
    period_s : float
        Control period T, s.
    k, tau_s : float
        The nominal model (mm/s per V, s).
    noise_mm : float
        Rms noise of the length readings, mm.
    accel_noise_mm_s2 : float
        Rms of the unmodelled acceleration (model mismatch), mm/s^2.
    """

    def __init__(self, *, period_s: float, k: float, tau_s: float, noise_mm: float,
                 accel_noise_mm_s2: float = 50.0) -> None:
        T = require_positive("period_s", period_s, "s")
        k = require_positive("k", k, "mm/s/V")
        tau = require_positive("tau_s", tau_s, "s")
        r = require_positive("noise_mm", noise_mm, "mm") ** 2
        qa = require_positive("accel_noise_mm_s2", accel_noise_mm_s2, "mm/s^2")
        a, b, gain = _observer_design(T, k, tau, r, qa)
        self._a = [list(row) for row in a]
        self._b = list(b)
        self._k = list(gain)
        self.x = 0.0
        self.v = 0.0
        self.d = 0.0
        self._started = False

    def update(self, y_mm: float | None, u_prev_v: float, periods: int = 1) -> float:
        """Advance ``periods`` periods under ``u_prev_v`` (a sample after lost SYNCs
        spans several, the voltage held all through them: the one-period transition
        applied that many times is exact), correct with ``y_mm`` (None: no valid
        reading, predict only); return the speed estimate, mm/s.

        Parameters
        ----------
        y_mm : float | None
            The length measured, mm; None when there is no valid reading (predict only).
        u_prev_v : float
            The voltage held over the periods just ended, V.
        periods : int, optional
            How many periods to advance, >= 1 (default 1).

        Returns
        -------
        float
            The rope speed estimate, mm/s (0.0 until the first reading).
        """
        if not self._started:
            if y_mm is None:
                return 0.0
            self.x, self._started = y_mm, True
            return 0.0
        a, b = self._a, self._b
        x, v, d = self.x, self.v, self.d
        xp = a[0][0] * x + a[0][1] * v + a[0][2] * d + b[0] * u_prev_v
        vp = a[1][0] * x + a[1][1] * v + a[1][2] * d + b[1] * u_prev_v
        for _ in range(periods - 1):
            xp, vp = (a[0][0] * xp + a[0][1] * vp + a[0][2] * d + b[0] * u_prev_v,
                      a[1][0] * xp + a[1][1] * vp + a[1][2] * d + b[1] * u_prev_v)
        dp = d
        if y_mm is not None:
            e = y_mm - xp
            g = self._k
            xp += g[0] * e
            vp += g[1] * e
            dp += g[2] * e
        self.x, self.v, self.d = xp, vp, dp
        return vp
