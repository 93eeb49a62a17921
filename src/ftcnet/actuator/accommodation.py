"""The node's local accommodation: :class:`LocalAccommodation`.

The local strategy (``strategy = "local"`` or ``"combined"``): once the node's own
measurement shows that its plant changed, it retunes its IMC-PD law for the identified
model (:func:`ftcnet.actuator.reconfig.local_retune`), keeping its closed loop as the
nominal one; when the plant changes again, or the health returns to HEALTHY, it goes
back to the nominal gains.

The class takes the health and the plant model (numbers) and returns the gains to
apply, or None; it never sees a frame and calls nothing of the node.
"""

from __future__ import annotations

from ftcnet.actuator.config import NodeConfig
from ftcnet.actuator.controller import retune_gains, two_dof_gains
from ftcnet.actuator.measurement import Measurement
from ftcnet.actuator.reconfig import local_retune
from ftcnet.fieldbus.enums import FaultClass

__all__ = ["LocalAccommodation"]


class LocalAccommodation:
    """The local retuning decisions of one node.

    Parameters
    ----------
    config : NodeConfig
        The node's configuration (strategy, nominal model, prediction settings).

    Attributes
    ----------
    enabled : bool
        The strategy is ``"local"`` or ``"combined"``.
    gains : tuple of float or None
        ``(kp, kd, kd_ref)`` of the local retuning in use
        (:func:`~ftcnet.actuator.controller.two_dof_gains` with the prefiltered law,
        ``kd_ref = kd`` otherwise), None for the nominal gains of eps.
    model : tuple of float or None
        ``(k, tau)`` the last retuning was computed for (None before one, or after a
        plant change under retuned gains).
    authority : bool
        The last retuning found gains that keep the loop within the supply.
    retunes : int
        How many retunings were applied.
    """

    def __init__(self, config: NodeConfig) -> None:
        self.config = config
        self.enabled = config.strategy in ("local", "combined")
        self.gains: tuple[float, float, float] | None = None
        self.model: tuple[float, float] | None = None
        self.authority = True
        self.retunes = 0
        # cycles since the last retuning (the rate limit, retune_interval_s)
        self._interval = round(config.retune_interval_s / config.period_s)
        self._since = self._interval

    def reset(self) -> bool:
        """Back to the nominal gains (the plant changed again: retune once the new model
        is known). Returns True when retuned gains were in use (the node must apply the
        nominal ones)."""
        self._since = self._interval  # a new plant: its first retuning is immediate
        if self.gains is None:
            return False
        self.gains = None
        self.model = None
        return True

    def on_health(self, health: FaultClass) -> bool:
        """A new health class. Returns True when the node must go back to the nominal
        gains (HEALTHY after a retuning).

        Parameters
        ----------
        health : FaultClass
            The node's health class just diagnosed.

        Returns
        -------
        bool
            True when the gains were reset to the nominal ones (HEALTHY with retuned gains
            in use).
        """
        if health == FaultClass.HEALTHY and self.gains is not None:
            return self.reset()
        return False

    def decide(
        self,
        health: FaultClass,
        measurement: Measurement,
        has_current: bool,
        eps_s: float,
    ) -> tuple[float, float, float] | None:
        """One cycle's decision: new gains ``(kp, kd, kd_ref)`` to apply, or None (keep).

        Called once per cycle. A retuning for a model that moved by 5 % or more since
        the last comes at most every ``retune_interval_s`` (the first after a plant
        change at once).

        Parameters
        ----------
        health : FaultClass
            The supervisor's class.
        measurement : Measurement
            The node's plant knowledge (read only).
        has_current : bool
            The node measures its current this cycle.
        eps_s : float
            The IMC filter constant in use, s.
        """
        if not self.enabled:
            return None
        self._since += 1
        if health != FaultClass.LOSS_OF_EFFECTIVENESS:
            return None  # a retuning is always a diagnosed (and reported) fault
        conf = measurement.confidence_pct()
        retuned = self.gains is not None
        model = measurement.plant_model(conf, has_current, retuned)
        if model is None:
            return None
        k_hat, tau_hat = model
        last = self.model
        if last is not None and (self._since < self._interval or (
                abs(k_hat / last[0] - 1.0) < 0.05 and abs(tau_hat / last[1] - 1.0) < 0.05)):
            return None
        c = self.config
        gains = local_retune(
            k_hat=k_hat, tau_hat_s=tau_hat, c_mm_s=measurement.ident.offset_mm_s,
            eps_s=eps_s, nominal_tau_s=c.model_tau_s, probe_step_mm=c.probe_step_mm,
            horizon_s=c.rho_s, step_s=min(c.prediction_step_s, 0.25 * eps_s),
            u_max_v=c.u_max_v, derivative=c.derivative, ref_filter_s=c.ref_filter_s,
        )
        self.model = (k_hat, tau_hat)
        self.authority = gains is not None
        if gains is None:
            # no authority: the loop saturates on the probe step whatever the gains;
            # the gains of the identified model are still the best this node has (the
            # others must slow down to it: its achievable speed is reported)
            gains = retune_gains(k_hat, tau_hat, eps_s, derivative=c.derivative,
                                 nominal_tau_s=c.model_tau_s)
        if c.derivative == "prefiltered":
            # the same reference response (so the same voltage in the linear range:
            # the authority check above holds), a slow plant's deviation decaying
            # with the nominal tau
            out = two_dof_gains(k_hat, tau_hat, eps_s, nominal_k=c.model_k_mm_s_v,
                                nominal_tau_s=c.model_tau_s)
        else:
            out = (gains[0], gains[1], gains[1])
        self.gains = out
        self.retunes += 1
        self._since = 0
        return out
