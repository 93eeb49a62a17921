"""The smart actuator's software (layer 3): local controller, local diagnosis, local
supervisor, reconfiguration module, and the node that ties them to the bus.

Modules: ``driver`` (:class:`ActuatorDriver`, the hardware protocol;
:class:`SimulatedDriver`, one winch of an :class:`ftcnet.plant.Crane`), ``controller``
(the IMC-PD law (9)-(10), the synchronisation term of (28), saturation, bumpless gain
changes), ``diagnosis`` (RLS identification of k and tau, resistance estimate,
performance index (26)), ``measurement`` (:class:`Measurement`, what the node knows
about its plant), ``accommodation`` (:class:`LocalAccommodation`, the local retuning
decisions), ``supervisor`` (health classes with persistence and hysteresis),
``reconfig`` (golden-section search on (27) by prediction; the local strategy),
``node`` (:class:`SmartActuator`, the bus participant), ``config`` (:class:`NodeConfig`).
Lengths are in mm and speeds in mm/s in this package (the units of the winch's design
model and of the bus signals); everything else is SI.
"""

from ftcnet.actuator.accommodation import LocalAccommodation
from ftcnet.actuator.config import NodeConfig
from ftcnet.actuator.controller import (
    CrossCoupledSync,
    LocalController,
    NoSync,
    Paper28Sync,
    SyncLaw,
    imc_pd_gains,
    retune_gains,
    two_dof_gains,
)
from ftcnet.actuator.diagnosis import (
    PerformanceIndex,
    ResistanceEstimator,
    SpeedObserver,
    VelocityIdentifier,
)
from ftcnet.actuator.driver import ActuatorDriver, SimulatedDriver
from ftcnet.actuator.measurement import Measurement
from ftcnet.actuator.node import FAULT_CODES, PeerData, SmartActuator
from ftcnet.actuator.reconfig import golden_section, local_retune, predict_loop, solve_eps
from ftcnet.actuator.supervisor import Supervisor

__all__ = [
    "FAULT_CODES",
    "ActuatorDriver",
    "CrossCoupledSync",
    "LocalAccommodation",
    "LocalController",
    "Measurement",
    "NoSync",
    "NodeConfig",
    "Paper28Sync",
    "PeerData",
    "PerformanceIndex",
    "ResistanceEstimator",
    "SimulatedDriver",
    "SmartActuator",
    "SpeedObserver",
    "Supervisor",
    "SyncLaw",
    "VelocityIdentifier",
    "golden_section",
    "imc_pd_gains",
    "local_retune",
    "predict_loop",
    "retune_gains",
    "solve_eps",
    "two_dof_gains",
]
