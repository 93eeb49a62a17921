"""A DC-motor winch: motor, series resistor, gearbox, drum, rope and payload share.

:class:`WinchParams` holds a winch's design (docs/interfaces.md, ftcnet.plant): the
Table 1 motor with a 7.5 ohm external resistor in series (15.5 ohm in the circuit),
gear ratio ``N = 60``, drum radius ``r = 10 mm``, one third of a 0.6 kg payload on each
rope, viscous friction at the drum, and a reflected load inertia chosen so that the
subsystem from voltage to rope length is ``k / (s (tau s + 1))`` with ``tau = 4 s`` at
15.5 ohm. :class:`WinchPhysics` is its linear model referred to the motor shaft (an
ideal gearbox), with the voltage and the payload's torque as inputs; :class:`Mechanism`
what holds or drives the drum. ``k = (r / N) Kt / (Kt Ke + b R)`` and
``tau = (J R + b L) / (Kt Ke + b R)``. The derivation and its figures (9.385 mm/s per V,
the design inertia, the speed limit, the paper's faults): docs/design.md §7.9.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import TYPE_CHECKING

import control
import numpy as np

from ftcnet.checks import require_nonnegative, require_positive
from ftcnet.errors import ConfigurationError
from ftcnet.plant.motor import STANDARD_GRAVITY_M_S2, MotorParams

if TYPE_CHECKING:  # pragma: no cover
    from ftcnet.imc import IntegratingLag

__all__ = ["Mechanism", "WinchParams", "WinchPhysics"]


class Mechanism(IntEnum):
    """What holds or drives the drum (chooses the continuous-time matrices).

    ``FREE``: the motor drives the drum. ``HELD``: the drum does not turn (brake of a
    lock-in-place fault, or an end stop); the current still flows. ``FLOAT``: the driver
    is open, no current and no motor torque; the drum turns under the payload.
    ``FLOAT_HELD``: both (nothing moves).
    """

    FREE = 0
    HELD = 1
    FLOAT = 2
    FLOAT_HELD = 3


@dataclass(frozen=True, slots=True)
class WinchPhysics:
    """The parameters a winch is simulated with, all at the motor shaft, SI.

    Built by :meth:`WinchParams.physics`; the crane derives per-actuator copies with
    the manufacturing spread and the active faults.

    Parameters
    ----------
    resistance_ohm : float
        Circuit resistance (motor terminals plus series resistor), ohm.
    inductance_h : float
        Armature inductance, H.
    ke_v_s_rad, kt_nm_a : float
        Back-EMF and torque constants.
    inertia_kgm2 : float
        Total inertia at the motor shaft, kg m^2.
    viscous_nms_rad : float
        Total viscous friction at the motor shaft, N m s/rad.
    coulomb_nm : float
        Coulomb friction at the motor shaft, N m.
    load_torque_nm : float
        The payload's torque at the motor shaft, N m (positive pays rope out).
    rope_m_per_rad : float
        Rope travel per motor radian, m (``r / N``).
    supply_v : float
        Supply voltage, V (the driver saturates at +-supply).
    """

    resistance_ohm: float
    inductance_h: float
    ke_v_s_rad: float
    kt_nm_a: float
    inertia_kgm2: float
    viscous_nms_rad: float
    coulomb_nm: float
    load_torque_nm: float
    rope_m_per_rad: float
    supply_v: float

    @property
    def gain_mm_s_v(self) -> float:
        """Velocity gain ``k = (r / N) Kt / (Kt Ke + b R)``, mm/s per V."""
        kk = self.kt_nm_a * self.ke_v_s_rad
        den = kk + self.viscous_nms_rad * self.resistance_ohm
        return 1e3 * self.rope_m_per_rad * self.kt_nm_a / den

    @property
    def tau_s(self) -> float:
        """Time constant ``tau = (J R + b L) / (Kt Ke + b R)``, s.

        The sum of the two time constants of ``(J s + b)(L s + R) + Kt Ke``: the lag a
        ramp response shows, hence what a fit of ``k / (s (tau s + 1))`` identifies.
        """
        kk = self.kt_nm_a * self.ke_v_s_rad
        b, r = self.viscous_nms_rad, self.resistance_ohm
        return (self.inertia_kgm2 * r + b * self.inductance_h) / (kk + b * r)

    @property
    def load_voltage_v(self) -> float:
        """The voltage equivalent of the payload's torque, ``R tau_load / Kt``, V."""
        return self.resistance_ohm * self.load_torque_nm / self.kt_nm_a

    def speed_limit_mm_s(self, direction: int = 1) -> float:
        """Steady rope speed at ``direction * supply_v``, mm/s (signed).

        Parameters
        ----------
        direction : int
            +1 pays rope out, -1 hauls it in.
        """
        if direction not in (1, -1):
            raise ConfigurationError(f"direction must be +1 or -1, got {direction!r}")
        return self.gain_mm_s_v * (direction * self.supply_v + self.load_voltage_v)

    def matrices(self, mechanism: Mechanism) -> tuple[np.ndarray, np.ndarray]:
        """Continuous ``(A, B)`` for ``x = [i, w, theta]``, ``u = [V, tau]``.

        ``tau`` is the torque input at the motor shaft (payload, plus Coulomb friction
        where that is on).

        Parameters
        ----------
        mechanism : Mechanism
            Which mechanism holds or drives the drum (see :class:`Mechanism`).
        """
        lh, j = self.inductance_h, self.inertia_kgm2
        r, b = self.resistance_ohm, self.viscous_nms_rad
        a = np.zeros((3, 3))
        bm = np.zeros((3, 2))
        held = mechanism in (Mechanism.HELD, Mechanism.FLOAT_HELD)
        floating = mechanism in (Mechanism.FLOAT, Mechanism.FLOAT_HELD)
        if not floating:
            a[0, 0] = -r / lh
            bm[0, 0] = 1.0 / lh
            if not held:
                a[0, 1] = -self.ke_v_s_rad / lh
                a[1, 0] = self.kt_nm_a / j
        if not held:
            a[1, 1] = -b / j
            a[2, 1] = 1.0
            bm[1, 1] = 1.0 / j
        return a, bm

    def state_space(self, mechanism: Mechanism = Mechanism.FREE) -> control.StateSpace:
        """The linear winch as a python-control ``StateSpace``.

        States ``[i (A), w (rad/s), theta (rad)]``; inputs ``[V (V), tau (N m)]``;
        outputs ``[i (A), rope speed (mm/s), rope length (mm)]``.

        Parameters
        ----------
        mechanism : Mechanism
            Which mechanism holds or drives the drum.
        """
        a, b = self.matrices(mechanism)
        rope_mm = 1e3 * self.rope_m_per_rad
        c = np.diag([1.0, rope_mm, rope_mm])
        return control.ss(
            a,
            b,
            c,
            np.zeros((3, 2)),
            inputs=["V", "tau"],
            outputs=["i", "speed_mm_s", "length_mm"],
            states=["i", "w", "theta"],
        )

    def length_tf(self) -> control.TransferFunction:
        """Voltage to rope length, mm/V: ``(r/N) Kt / (s ((J s + b)(L s + R) + Kt Ke))``."""
        j, b = self.inertia_kgm2, self.viscous_nms_rad
        lh, r = self.inductance_h, self.resistance_ohm
        den = [j * lh, j * r + b * lh, b * r + self.kt_nm_a * self.ke_v_s_rad, 0.0]
        return control.tf([1e3 * self.rope_m_per_rad * self.kt_nm_a], den)

    def model(self, gain_factor: float = 1.0) -> IntegratingLag:
        """The integrating-lag model ``k / (s (tau s + 1))``, k in mm/s per V.

        Parameters
        ----------
        gain_factor : float
            Multiplies ``k`` (a loss of effectiveness scales the voltage).
        """
        from ftcnet.imc import IntegratingLag

        return IntegratingLag(k=self.gain_mm_s_v * gain_factor, tau=self.tau_s)


@dataclass(frozen=True, slots=True)
class WinchParams:
    """Design parameters of one winch (before the manufacturing spread).

    Parameters
    ----------
    motor : MotorParams
        The DC motor (default: Table 1).
    external_resistance_ohm : float
        Series resistor in normal operation, ohm (7.5: 15.5 ohm in the circuit).
    gear_ratio : float
        Motor revolutions per drum revolution (60).
    drum_radius_m : float
        Drum radius, m (0.010).
    payload_kg : float
        The payload's mass carried by this rope, kg (0.2: a third of 0.6 kg).
    drum_viscous_nms_rad : float
        Viscous friction of gearbox and drum bearings at the drum shaft, N m s/rad
        (3.6e-4, i.e. 1e-7 at the motor shaft).
    tau_design_s : float
        The time constant the reflected load inertia is chosen for, s (4.0).
    load_inertia_kgm2 : float | None
        Reflected load inertia at the motor shaft, kg m^2; ``None`` (default) chooses it
        from ``tau_design_s``.
    supply_v : float
        Driver supply, V (12): commands saturate at +-supply.
    gravity_m_s2 : float
        Gravitational acceleration, m/s^2.
    min_length_mm, max_length_mm : float
        End stops of the rope (payload against the winch; payload on the floor), mm.
        The sensor's working range 200-1500 mm lies inside.
    """

    motor: MotorParams = field(default_factory=MotorParams.table1)
    external_resistance_ohm: float = 7.5
    gear_ratio: float = 60.0
    drum_radius_m: float = 0.010
    payload_kg: float = 0.2
    drum_viscous_nms_rad: float = 3.6e-4
    tau_design_s: float = 4.0
    load_inertia_kgm2: float | None = None
    supply_v: float = 12.0
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2
    min_length_mm: float = 100.0
    max_length_mm: float = 1600.0

    def __post_init__(self) -> None:
        w = "WinchParams"
        if not isinstance(self.motor, MotorParams):
            raise ConfigurationError(f"motor must be a MotorParams, got {self.motor!r} ({w})")
        pos = {
            "gear_ratio": "",
            "drum_radius_m": "m",
            "tau_design_s": "s",
            "supply_v": "V",
            "gravity_m_s2": "m/s^2",
        }
        for name, unit in pos.items():
            object.__setattr__(self, name, require_positive(name, getattr(self, name), unit, w))
        nonneg = {
            "external_resistance_ohm": "ohm",
            "payload_kg": "kg",
            "drum_viscous_nms_rad": "N m s/rad",
            "min_length_mm": "mm",
        }
        for name, unit in nonneg.items():
            object.__setattr__(
                self, name, require_nonnegative(name, getattr(self, name), unit, w)
            )
        mx = require_positive("max_length_mm", self.max_length_mm, "mm", w)
        if mx <= self.min_length_mm:
            raise ConfigurationError(
                f"max_length_mm must be > min_length_mm={self.min_length_mm!r}, got {mx!r} ({w})"
            )
        object.__setattr__(self, "max_length_mm", mx)
        if self.load_inertia_kgm2 is not None:
            object.__setattr__(
                self,
                "load_inertia_kgm2",
                require_nonnegative("load_inertia_kgm2", self.load_inertia_kgm2, "kg m^2", w),
            )
        elif self.designed_load_inertia_kgm2() < 0.0:
            raise ConfigurationError(
                f"tau_design_s={self.tau_design_s!r} s is below what the rotor and payload "
                f"alone give ({self._tau_without_load_s():.4g} s); choose a larger tau_design_s "
                f"or set load_inertia_kgm2 ({w})"
            )

    @property
    def circuit_resistance_ohm(self) -> float:
        """Motor terminal resistance plus the external resistor, ohm (15.5)."""
        return self.motor.resistance_ohm + self.external_resistance_ohm

    @property
    def rope_m_per_rad(self) -> float:
        """Rope travel per motor radian, ``r / N``, m."""
        return self.drum_radius_m / self.gear_ratio

    @property
    def viscous_nms_rad(self) -> float:
        """Total viscous friction at the motor shaft, N m s/rad."""
        return self.motor.viscous_nms_rad + self.drum_viscous_nms_rad / self.gear_ratio**2

    @property
    def load_torque_nm(self) -> float:
        """The payload's weight as a torque at the motor shaft, ``m g r / N``, N m."""
        return self.payload_kg * self.gravity_m_s2 * self.rope_m_per_rad

    def _fixed_inertia_kgm2(self) -> float:
        return self.motor.rotor_inertia_kgm2 + self.payload_kg * self.rope_m_per_rad**2

    def _tau_without_load_s(self) -> float:
        m = self.motor
        b, r = self.viscous_nms_rad, self.circuit_resistance_ohm
        return (self._fixed_inertia_kgm2() * r + b * m.inductance_h) / (
            m.kt_nm_a * m.ke_v_s_rad + b * r
        )

    def designed_load_inertia_kgm2(self) -> float:
        """Reflected load inertia giving ``tau_design_s`` at the circuit resistance.

        ``J_total = (tau (Kt Ke + b R) - b L) / R``, minus the rotor and the payload's
        reflected mass; kg m^2 at the motor shaft.
        """
        m = self.motor
        b, r = self.viscous_nms_rad, self.circuit_resistance_ohm
        j_total = (self.tau_design_s * (m.kt_nm_a * m.ke_v_s_rad + b * r) - b * m.inductance_h) / r
        return j_total - self._fixed_inertia_kgm2()

    @property
    def total_inertia_kgm2(self) -> float:
        """Rotor, reflected load and payload inertia at the motor shaft, kg m^2."""
        load = (
            self.designed_load_inertia_kgm2()
            if self.load_inertia_kgm2 is None
            else self.load_inertia_kgm2
        )
        return self._fixed_inertia_kgm2() + load

    def physics(self) -> WinchPhysics:
        """The nominal simulation parameters at the motor shaft."""
        m = self.motor
        return WinchPhysics(
            resistance_ohm=self.circuit_resistance_ohm,
            inductance_h=m.inductance_h,
            ke_v_s_rad=m.ke_v_s_rad,
            kt_nm_a=m.kt_nm_a,
            inertia_kgm2=self.total_inertia_kgm2,
            viscous_nms_rad=self.viscous_nms_rad,
            coulomb_nm=m.coulomb_nm,
            load_torque_nm=self.load_torque_nm,
            rope_m_per_rad=self.rope_m_per_rad,
            supply_v=self.supply_v,
        )

    def nominal_model(self) -> IntegratingLag:
        """The design's ``k / (s (tau s + 1))`` (k in mm/s per V, tau in s)."""
        return self.physics().model()

