"""What a smart actuator node knows about its plant: :class:`Measurement`.

The node's condition data (section 3.2.2 of the paper) from its own samples: the
identified velocity model ``(k, tau, c)``
(:class:`~ftcnet.actuator.diagnosis.VelocityIdentifier`), the armature resistance
estimate (:class:`~ftcnet.actuator.diagnosis.ResistanceEstimator`), the residual's
change detection and the performance index of eq. (26), with the judgements the
node's decisions read: whether the plant changed, whether it is off the nominal model
(:meth:`Measurement.electrical`, :meth:`Measurement.fault_kind`), and the best model of
it for a retuning. How the electrical equation tells the faults apart:
docs/design.md §18.1. The class takes samples (numbers) and returns numbers and flags;
it never sees a frame and calls nothing of the node.
"""

from __future__ import annotations

from ftcnet.actuator.config import NodeConfig
from ftcnet.actuator.diagnosis import (
    ElectricalResidual,
    PerformanceIndex,
    ResistanceEstimator,
    VelocityIdentifier,
)
from ftcnet.checks import clip as _clip

__all__ = ["LOE_KINDS", "Measurement"]

#: The kinds of loss of effectiveness :meth:`Measurement.fault_kind` tells apart.
LOE_KINDS = ("resistance", "gain", "mechanical")


class Measurement:
    """The node's identification, resistance estimate and performance index.

    Parameters
    ----------
    config : NodeConfig
        The node's configuration (windows, forgetting factors, nominal model).

    Attributes
    ----------
    ident : VelocityIdentifier
        The identification of ``(tau, k, c)``.
    resistance : ResistanceEstimator
        The armature resistance estimate (with ``Ke``).
    perf : PerformanceIndex
        ``E_i`` of eq. (26).
    residual : ElectricalResidual
        The change detection on the electrical equation's residual.
    r_settled : bool
        The resistance estimate moved by at most 2 % over the last 10 cycles.
    feedforward_v : float
        The load feedforward ``-c/k`` of the last confident identification, V (0 until
        there is one, or where ``load_feedforward`` is off).
    """

    def __init__(self, config: NodeConfig) -> None:
        c = config
        self.ident = VelocityIdentifier(
            period_s=c.period_s, window_cycles=c.window_cycles, forgetting=c.rls_forgetting,
            min_dv_mm_s=c.rls_min_dv_mm_s, tau0_s=c.model_tau_s, k0=c.model_k_mm_s_v,
        )
        self.resistance = ResistanceEstimator(
            ke_v_s_rad=c.ke_v_s_rad, forgetting=c.res_forgetting,
            min_current_a=c.res_min_current_a, r0_ohm=c.model_resistance_ohm,
        )
        self.perf = PerformanceIndex(period_s=c.period_s, window_cycles=c.rho_cycles)
        self.r_settled = True
        self._r_prev = c.model_resistance_ohm
        self._ke_prev = c.ke_v_s_rad
        self._resets_at_change = -1
        self._lam = c.res_forgetting
        self._w2 = 0.0
        # the rms motor speed a gain fault's evidence needs: 90 rad/s (15 mm/s of rope
        # at the default drum): at lower speeds the back-EMF term is a few tenths of a
        # volt and an abrupt change of R leaks into Ke' (docs)
        self._w2_min = (15.0 / c.rope_mm_per_rad) ** 2
        self._samples = 0  # identify() calls: one a cycle
        self._reset_at = -(10**9)  # the sample of the identifier's last reset
        # a reset this recent when the class changes belongs to that change (the
        # electrical diagnosis takes up to ~3 s; the identifier resets within 0.6 s)
        self._fresh_samples = round(3.0 / c.period_s)
        self._ke_n = c.ke_v_s_rad
        self._r_enter = c.r_enter
        self._gain_enter = c.gain_enter
        self.feedforward_v = 0.0
        self._ff_on = c.load_feedforward
        self._ff_lim = 0.25 * c.u_max_v
        self._min_conf = c.min_confidence_pct
        self._k_n = c.model_k_mm_s_v
        self._tau_n = c.model_tau_s
        self._r_n = c.model_resistance_ohm
        self._loe_enter = c.loe_enter
        self._loe_exit = c.loe_exit
        self._resistance_model = c.resistance_model
        self.residual = ElectricalResidual(period_s=c.period_s)
        #: ``(k, tau)`` identified (confidently) while the node was healthy, the last
        #: such (:meth:`note_healthy`); None before one
        self.healthy_model: tuple[float, float] | None = None

    def identify(self, x_enc_mm: float | None, u_prev_v: float, dt_s: float) -> tuple[bool, bool]:
        """Feed one sample to the identification.

        Parameters
        ----------
        x_enc_mm : float or None
            The encoder's rope position, mm; None where the identification must not run
            (no encoder, or a total failure): the open window is dropped.
        u_prev_v : float
            The voltage applied over the interval just ended, V.
        dt_s : float
            That interval's length, s.

        Returns
        -------
        tuple[bool, bool]
            ``(feedforward_changed, plant_changed)``: a window closed on a confident
            identification and :attr:`feedforward_v` was updated; the identifier reset
            its covariance (the plant changed: a fault, or a fault clearing).
        """
        ident = self.ident
        self._samples += 1
        if x_enc_mm is None:
            ident.reset_window()
            return False, False
        resets = ident.resets
        ff = False
        if ident.update(x_enc_mm, u_prev_v, dt_s) and self._ff_on and (
            ident.confidence_pct() >= self._min_conf
        ):
            # load feedforward -c/k of the identified payload pull (config.py)
            lim = self._ff_lim
            self.feedforward_v = _clip(-ident.offset_mm_s / ident.k, -lim, lim)
            ff = True
        if ident.resets != resets:
            self._reset_at = self._samples
            # the plant changed: the resistance estimate may move again as fast as
            # 10 % of R per sample's worth of information (its covariance in R raised
            # to (0.1 R)^2 where it had shrunk below), so that it follows the new plant
            res = self.resistance
            p_min = (0.1 * res.theta[0]) ** 2
            if res.P[0][0] < p_min:
                res.P[0][0] = p_min
            return ff, True
        return ff, False

    def mark_change(self) -> None:
        """The plant changed (the electrical evidence changed the class): the
        identified model is the plant before it until the identifier resets."""
        resets = self.ident.resets
        recent = self._samples - self._reset_at <= self._fresh_samples
        self._resets_at_change = resets - 1 if recent else resets

    def confidence_pct(self) -> float:
        """The identification's confidence, % (0 for a model identified before the
        last :meth:`mark_change`: it describes the plant before the change)."""
        ident = self.ident
        return 0.0 if ident.resets == self._resets_at_change else ident.confidence_pct()

    def update_resistance(
        self, u_prev_v: float, current_a: float, omega_rad_s: float
    ) -> None:
        """Feed one sample of ``u = R i + Ke w`` to the resistance estimate.

        A sample below 1 V is skipped: near 0 V the motor brakes on its own back-EMF,
        ``0 = R i + Ke w``, which fits ``(R, Ke)`` and ``(R, Ke) / gamma`` alike and
        lets the estimate drift along the scale a loss of effectiveness sets.

        Parameters
        ----------
        u_prev_v : float
            The voltage applied over the period just ended, V.
        current_a : float
            The motor current now, A.
        omega_rad_s : float
            The mean motor speed over the period, rad/s.
        """
        res = self.resistance
        r_th = res.theta
        if self.residual.update(u_prev_v, current_a, omega_rad_s, r_th[0], r_th[1], res.P):
            # the electrical plant changed: the estimate restarts from the healthy
            # reference with a wide prior, so that the samples after the change decide
            # it within tenths of a second, not the forgetting of the old ones (2 s)
            self.restart_at_reference()
        if -1.0 < u_prev_v < 1.0:
            return
        if res.update(u_prev_v, current_a, omega_rad_s):
            # the speed's mean square over the samples used, with the estimate's own
            # memory: Ke is only observable at speed
            lam = self._lam
            self._w2 = lam * self._w2 + (1.0 - lam) * omega_rad_s * omega_rad_s

    def restart_at_reference(self) -> None:
        """Restart the resistance estimate from the residual's healthy reference with a
        wide prior (R to 50 %, Ke to 20 %), not settled: the electrical plant changed,
        at a fault's onset (the residual's alarm) or back to the healthy plant (the
        residual back at its reference when the class returns to healthy). Nothing
        before the residual has a reference."""
        ref = self.residual.ref
        if ref is None:
            return
        res = self.resistance
        r_th = res.theta
        r_th[0], r_th[1] = ref[0], ref[1]
        res.P = [[(0.5 * ref[0]) ** 2, 0.0], [0.0, (0.2 * ref[1]) ** 2]]
        self.r_settled = False

    def check_settled(self) -> None:
        """Compare the resistance estimate with the one of the last check (every 10
        cycles): :attr:`r_settled` when it moved by at most 2 %, and Ke by at most
        0.5 % (Ke carries a gain fault: a quarter of the smallest deviation tested)."""
        r_ohm, ke = self.resistance.theta
        self.r_settled = (abs(r_ohm - self._r_prev) <= 0.02 * r_ohm
                          and abs(ke - self._ke_prev) <= 0.005 * ke)
        self._r_prev = r_ohm
        self._ke_prev = ke

    def _gain_factor(self) -> float:
        """``1 / gamma_hat``: ``Ke' / Ke_n`` where R' moved with it (a loss of
        effectiveness scales both by ``1 / gamma``: equal within ``gain_enter``, above
        the spread of R and Ke together, 4.5 %), else 1 (a resistance change moves
        R' alone, and the part of it the regression puts into Ke' while R is poorly
        excited is not a gain fault)."""
        r, ke = self.resistance.theta
        kk = ke / self._ke_n
        rr = r / self._r_n
        if (abs(kk - 1.0) >= self._gain_enter and abs(rr / kk - 1.0) < self._gain_enter
                and self._w2 >= self._w2_min):
            return kk
        return 1.0

    def electrical(self, has_current: bool) -> tuple[float, float] | None:
        """``(dr, dg)``: the relative deviations of the circuit resistance from the
        nominal and of the effectiveness ``gamma_hat`` from 1; None without a current
        measurement or before the estimate has settled (and seen 100 samples).

        A gain fault is recognised where R' and Ke' moved together
        (:meth:`_gain_factor`); the resistance is then ``R' gamma_hat``, else R'
        itself (against the nominal: the spread of Ke, 3 %, stays out of it).

        Parameters
        ----------
        has_current : bool
            Whether the node measures its motor current.

        Returns
        -------
        tuple[float, float] | None
            ``(dr, dg)``, fractions (0.1 is 10 %), or None.
        """
        res = self.resistance
        if not has_current or not self.r_settled or res.updates < 100:
            return None
        r, ke = res.theta
        if not (r > 0.0 and ke > 0.0):
            return None
        kk = self._gain_factor()
        return abs(r / (kk * self._r_n) - 1.0), abs(1.0 / kk - 1.0)

    def electrical_model(self) -> tuple[float, float]:
        """``(k, tau)`` of the plant from the electrical estimates: ``k = k_n
        gamma_hat`` and ``tau = tau_n R / R_n`` (a DC motor with little friction: tau
        is proportional to R, k does not depend on it; a loss of effectiveness scales
        the gain)."""
        r = self.resistance.theta[0]
        kk = self._gain_factor()
        return self._k_n / kk, self._tau_n * max(r / (kk * self._r_n), 0.1)

    def fault_kind(self, has_current: bool) -> str:
        """The kind of a loss of effectiveness (:data:`LOE_KINDS`): ``"gain"`` where
        the effectiveness is off by ``gain_enter``, ``"resistance"`` where the
        resistance is off by ``r_enter``, else ``"mechanical"`` (the identified model
        alone is off: friction, or no current measurement to tell).

        Parameters
        ----------
        has_current : bool
            Whether the node measures its motor current.

        Returns
        -------
        str
            ``"gain"``, ``"resistance"`` or ``"mechanical"``.
        """
        e = self.electrical(has_current)
        if e is not None:
            if e[1] >= self._gain_enter:
                return "gain"
            if e[0] >= self._r_enter:
                return "resistance"
        return "mechanical"

    def achievable_speed_mm_s(self, u_max_v: float, has_current: bool) -> float:
        """The steady rope speed the winch reaches at ``u_max_v``, mm/s: ``k u_max``
        with the best known gain (the confident identification, else the electrical
        model, else the nominal).

        Parameters
        ----------
        u_max_v : float
            The largest voltage, V.
        has_current : bool
            Whether the node measures its motor current.

        Returns
        -------
        float
            The rope speed, mm/s.
        """
        if self.confidence_pct() >= self._min_conf:
            k = self.ident.k
        elif has_current and self.resistance.updates >= 100:
            k = self.electrical_model()[0]
        else:
            k = self._k_n
        return k * u_max_v

    def off_nominal(self, has_current: bool) -> bool:
        """Is the plant off the nominal model by more than ``loe_enter`` (after a plant
        change under a diagnosed loss of effectiveness: a new fault of the class)?

        With a current measurement, the settled resistance estimate decides (within a
        few tenths of a second); otherwise the identification, once confident, by its
        model; False without either.

        Parameters
        ----------
        has_current : bool
            Whether the node measures its motor current.

        Returns
        -------
        bool
            True when the plant is off the nominal model.
        """
        enter = self._loe_enter
        e = self.electrical(has_current)
        if e is not None:
            # a new fault of the class, not the estimate still on its way back from the
            # last one: off by the identification's own threshold
            return e[0] > enter or e[1] > enter
        ident = self.ident
        if ident.confidence_pct() >= self._min_conf:
            return (abs(ident.tau_s / self._tau_n - 1.0) > enter
                    or abs(ident.k / self._k_n - 1.0) > enter)
        return False

    def note_healthy(self) -> None:
        """The node is healthy: keep the confident identification as the healthy
        plant's (:attr:`healthy_model`)."""
        ident = self.ident
        if self.confidence_pct() >= self._min_conf:
            k, tau = ident.k, ident.tau_s
            # only a model within the loss-of-effectiveness exit band of the nominal
            # one is a healthy winch's: a fault present since the start (before any
            # change the node could see) is not this winch's own plant
            ex = self._loe_exit
            if abs(k / self._k_n - 1.0) < ex and abs(tau / self._tau_n - 1.0) < ex:
                self.healthy_model = (k, tau)

    def _relative_electrical_model(self) -> tuple[float, float]:
        """:meth:`electrical_model` against this winch's own healthy estimates
        (the residual's reference ``(R0, Ke0)``) instead of the datasheet's: ``k = k_n
        Ke0 / Ke'`` and ``tau = tau_n R / R0``."""
        ref = self.residual.ref
        # (a reference off the nominal by the electrical thresholds is not a healthy
        # winch's: a fault since the start)
        if ref is None or abs(ref[0] / self._r_n - 1.0) >= self._r_enter or (
                abs(ref[1] / self._ke_n - 1.0) >= self._gain_enter):
            return self.electrical_model()
        r, ke = self.resistance.theta
        kk = ke / ref[1] if self._gain_factor() != 1.0 else 1.0
        return self._k_n / kk, self._tau_n * max(r / (kk * ref[0]), 0.1)

    def plant_model(
        self, conf: float, has_current: bool, retuned: bool
    ) -> tuple[float, float] | None:
        """``(k, tau)`` of the plant for a retuning.

        The confident identification (``conf``: :meth:`confidence_pct`, 0 for a model
        identified before the last change): the plant itself, with its manufacturing
        spread. Else, with ``resistance_model`` and settled electrical estimates off the
        nominal, the electrical model (:meth:`electrical_model`: the current gives R
        and gamma within a few tenths of a second, the identifier needs five windows).
        None when neither is available, or when the electrical model is within its
        thresholds and the node runs no retuned gains (``retuned`` False).

        Parameters
        ----------
        conf : float
            The identification's confidence, % (:meth:`confidence_pct`).
        has_current : bool
            Whether the node measures its motor current.
        retuned : bool
            Whether the node runs retuned gains now.

        Returns
        -------
        tuple[float, float] | None
            ``(k, tau)``: mm/s per V and s; or None.
        """
        ident = self.ident
        if conf >= self._min_conf:
            # identified after the change. Relative to this winch's own healthy model
            # where there is one: the retuning then restores the loop the node ran
            # before the fault (the nominal gains on its own plant, which its peers
            # run too), not the ideal nominal loop, which a winch with its
            # manufacturing spread never ran (3 % of k is 5 mm of ramp lag at eps 3 s
            # and 60 mm/s: docs/design.md §18)
            h = self.healthy_model
            if h is None:
                return ident.k, ident.tau_s
            return self._k_n * ident.k / h[0], self._tau_n * ident.tau_s / h[1]
        e = self.electrical(has_current) if self._resistance_model else None
        if e is not None and (e[0] >= self._r_enter or e[1] >= self._gain_enter):
            return self._relative_electrical_model()
        if e is None or ident.resets == 0 or not retuned:
            return None
        return self._relative_electrical_model()
