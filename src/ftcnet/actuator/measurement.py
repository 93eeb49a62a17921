"""What a smart actuator node knows about its plant: :class:`Measurement`.

The node's condition data (section 3.2.2 of the paper) from its own samples: the
identified velocity model ``(k, tau, c)``
(:class:`~ftcnet.actuator.diagnosis.VelocityIdentifier`), the armature resistance
estimate (:class:`~ftcnet.actuator.diagnosis.ResistanceEstimator`) and the performance
index of eq. (26) (:class:`~ftcnet.actuator.diagnosis.PerformanceIndex`), with the
judgements on them that the node's decisions read: whether the plant changed, whether
it is off the nominal model, and the best model of it for a retuning.

The class takes samples (numbers) and returns numbers and flags; it never sees a frame
and calls nothing of the node.
"""

from __future__ import annotations

from ftcnet.actuator.config import NodeConfig
from ftcnet.actuator.diagnosis import PerformanceIndex, ResistanceEstimator, VelocityIdentifier
from ftcnet.checks import clip as _clip

__all__ = ["Measurement"]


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
        self.feedforward_v = 0.0
        self._ff_on = c.load_feedforward
        self._ff_lim = 0.25 * c.u_max_v
        self._min_conf = c.min_confidence_pct
        self._k_n = c.model_k_mm_s_v
        self._tau_n = c.model_tau_s
        self._r_n = c.model_resistance_ohm
        self._loe_enter = c.loe_enter
        self._resistance_model = c.resistance_model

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
        tuple of bool
            ``(feedforward_changed, plant_changed)``: a window closed on a confident
            identification and :attr:`feedforward_v` was updated; the identifier reset
            its covariance (the plant changed: a fault, or a fault clearing).
        """
        ident = self.ident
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
        return ff, ident.resets != resets

    def update_resistance(
        self, u_prev_v: float, current_a: float, omega_rad_s: float
    ) -> None:
        """Feed one sample of ``u = R i + Ke w`` to the resistance estimate."""
        self.resistance.update(u_prev_v, current_a, omega_rad_s)

    def check_settled(self) -> None:
        """Compare the resistance estimate with the one of the last check (every 10
        cycles): :attr:`r_settled` when it moved by at most 2 %."""
        r_ohm = self.resistance.theta[0]
        self.r_settled = abs(r_ohm - self._r_prev) <= 0.02 * r_ohm
        self._r_prev = r_ohm

    def off_nominal(self, has_current: bool) -> bool:
        """Is the plant off the nominal model by more than ``loe_enter``?

        With a current measurement, the settled resistance estimate decides (within a
        few tenths of a second); otherwise the identification, once confident, by its
        model; False without either.
        """
        enter = self._loe_enter
        if has_current and self.r_settled and self._r_n > 0:
            return abs(self.resistance.r_ohm / self._r_n - 1.0) > enter
        ident = self.ident
        if ident.confidence_pct() >= self._min_conf:
            return (abs(ident.tau_s / self._tau_n - 1.0) > enter
                    or abs(ident.k / self._k_n - 1.0) > enter)
        return False

    def model_changed(self, conf: float, has_current: bool, retuned: bool) -> bool:
        """The identifier saw the plant change (a covariance reset) and the model of
        :meth:`plant_model` differs from the nominal by ``loe_enter``. (Without a
        reset, the first identification from the weak prior could retune a healthy
        node.)"""
        if self.ident.resets == 0:
            return False
        m = self.plant_model(conf, has_current, retuned)
        if m is None:
            return False
        enter = self._loe_enter
        return (abs(m[1] / self._tau_n - 1.0) > enter
                or abs(m[0] / self._k_n - 1.0) > enter)

    def plant_model(
        self, conf: float, has_current: bool, retuned: bool
    ) -> tuple[float, float] | None:
        """``(k, tau)`` of the plant for a retuning.

        The confident identification, or, while the identifier re-identifies after a
        plant change, the resistance model ``tau = model_tau R_hat / model_R``,
        ``k = model_k`` (``resistance_model``: the current gives R within a few tenths
        of a second, the identifier needs five windows; used once the estimate has
        settled); None when neither is available, or when the resistance model is
        within ``loe_enter`` of the nominal and the node runs no retuned gains
        (``retuned`` False).
        """
        ident = self.ident
        if conf >= self._min_conf:
            return ident.k, ident.tau_s
        if (not self._resistance_model or ident.resets == 0 or not has_current
                or not self.r_settled):
            return None
        ratio = self.resistance.r_ohm / self._r_n
        if abs(ratio - 1.0) <= self._loe_enter and not retuned:
            return None
        return self._k_n, self._tau_n * max(ratio, 0.1)
