"""Permanent-magnet DC motor: armature circuit and rotor.

:class:`MotorParams` is the motor of the paper's rig (Table 1) in SI units, the unit
conversions written out (:data:`RPM_TO_RAD_S`, :data:`KGF_CM_TO_NM`,
:data:`MV_PER_RPM_TO_V_S_RAD`; the table: docs/design.md §7.9). With ``R`` the
resistance of the whole circuit (terminals plus any series resistor), ``J`` the inertia
and ``b`` the viscous friction seen by the shaft, and ``tau_load`` an external torque::

    L di/dt = V - R i - Ke w;   J dw/dt = Kt i - b w + tau_load;   dtheta/dt = w

The transfer function from voltage to shaft angle is
``Kt / (s ((J s + b)(L s + R) + Kt Ke))`` (University of Michigan CTMS, "DC Motor
Position: System Modeling", with ``K = Kt = Ke``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from ftcnet.checks import require_nonnegative, require_positive
from ftcnet.errors import ParameterError

__all__ = [
    "KGF_CM_TO_NM",
    "MV_PER_RPM_TO_V_S_RAD",
    "RPM_TO_RAD_S",
    "MotorParams",
    "no_load_friction_nm",
]

#: One revolution per minute in rad/s.
RPM_TO_RAD_S = 2.0 * math.pi / 60.0
#: Standard gravity, m/s^2 (kilogram-force conversions).
STANDARD_GRAVITY_M_S2 = 9.80665
#: One kilogram-force centimetre in N m.
KGF_CM_TO_NM = STANDARD_GRAVITY_M_S2 * 0.01
#: One mV/rpm in V s/rad.
MV_PER_RPM_TO_V_S_RAD = 1e-3 / RPM_TO_RAD_S


@dataclass(frozen=True, slots=True)
class MotorParams:
    """Parameters of a permanent-magnet DC motor, SI units.

    Parameters
    ----------
    resistance_ohm : float
        Terminal (armature) resistance, ohm. Table 1: 8.0.
    inductance_h : float
        Armature inductance, H. Table 1: 2.2e-3.
    ke_v_s_rad : float
        Back-EMF constant, V s/rad. Table 1: 1.85 mV/rpm = 0.017666.
    kt_nm_a : float
        Torque constant, N m/A. Table 1: 0.17 kg cm/A = 0.016671.
    rotor_inertia_kgm2 : float
        Rotor inertia, kg m^2. Table 1: 0.022 kg cm^2 = 2.2e-6.
    viscous_nms_rad : float
        Viscous friction of the rotor, N m s/rad (Table 1 gives none: 0).
    coulomb_nm : float
        Coulomb (dry) friction torque of the rotor, N m (0: off). See
        :func:`no_load_friction_nm` for the value Table 1's no-load point implies.
    """

    resistance_ohm: float = 8.0
    inductance_h: float = 2.2e-3
    ke_v_s_rad: float = 1.85 * MV_PER_RPM_TO_V_S_RAD
    kt_nm_a: float = 0.17 * KGF_CM_TO_NM
    rotor_inertia_kgm2: float = 0.022e-4
    viscous_nms_rad: float = 0.0
    coulomb_nm: float = 0.0

    def __post_init__(self) -> None:
        w = "MotorParams"
        for name, unit in (
            ("resistance_ohm", "ohm"),
            ("inductance_h", "H"),
            ("ke_v_s_rad", "V s/rad"),
            ("kt_nm_a", "N m/A"),
            ("rotor_inertia_kgm2", "kg m^2"),
        ):
            object.__setattr__(self, name, require_positive(name, getattr(self, name), unit, w))
        for name, unit in (("viscous_nms_rad", "N m s/rad"), ("coulomb_nm", "N m")):
            object.__setattr__(
                self, name, require_nonnegative(name, getattr(self, name), unit, w)
            )

    @classmethod
    def from_datasheet(
        cls,
        *,
        resistance_ohm: float = 8.0,
        inductance_mh: float = 2.2,
        ke_mv_rpm: float = 1.85,
        kt_kgf_cm_a: float = 0.17,
        rotor_inertia_kg_cm2: float = 0.022,
        viscous_nms_rad: float = 0.0,
        coulomb_nm: float = 0.0,
    ) -> MotorParams:
        """Build from datasheet units (the defaults are the paper's Table 1).

        Parameters
        ----------
        resistance_ohm : float
            Terminal resistance, ohm.
        inductance_mh : float
            Inductance, mH.
        ke_mv_rpm : float
            Back-EMF constant, mV/rpm.
        kt_kgf_cm_a : float
            Torque constant, kgf cm/A.
        rotor_inertia_kg_cm2 : float
            Rotor inertia, kg cm^2.
        viscous_nms_rad, coulomb_nm : float
            Friction, SI.
        """
        w = "MotorParams.from_datasheet"
        return cls(
            resistance_ohm=resistance_ohm,
            inductance_h=require_positive("inductance_mh", inductance_mh, "mH", w) * 1e-3,
            ke_v_s_rad=require_positive("ke_mv_rpm", ke_mv_rpm, "mV/rpm", w)
            * MV_PER_RPM_TO_V_S_RAD,
            kt_nm_a=require_positive("kt_kgf_cm_a", kt_kgf_cm_a, "kgf cm/A", w) * KGF_CM_TO_NM,
            rotor_inertia_kgm2=require_positive(
                "rotor_inertia_kg_cm2", rotor_inertia_kg_cm2, "kg cm^2", w
            )
            * 1e-4,
            viscous_nms_rad=viscous_nms_rad,
            coulomb_nm=coulomb_nm,
        )

    @classmethod
    def table1(cls) -> MotorParams:
        """The paper's motor (Table 1), no friction."""
        return cls.from_datasheet()

    def matrices(
        self,
        *,
        resistance_ohm: float | None = None,
        inertia_kgm2: float | None = None,
        viscous_nms_rad: float | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Continuous-time ``(A, B)`` of ``x = [i, w, theta]``, ``u = [V, tau_load]``.

        Parameters
        ----------
        resistance_ohm : float | None
            Circuit resistance, ohm (default: the terminal resistance alone).
        inertia_kgm2 : float | None
            Inertia on the shaft, kg m^2 (default: the rotor's).
        viscous_nms_rad : float | None
            Viscous friction on the shaft, N m s/rad (default: the rotor's).
        """
        r = self.resistance_ohm if resistance_ohm is None else resistance_ohm
        j = self.rotor_inertia_kgm2 if inertia_kgm2 is None else inertia_kgm2
        b = self.viscous_nms_rad if viscous_nms_rad is None else viscous_nms_rad
        lh = self.inductance_h
        a = np.array(
            [
                [-r / lh, -self.ke_v_s_rad / lh, 0.0],
                [self.kt_nm_a / j, -b / j, 0.0],
                [0.0, 1.0, 0.0],
            ]
        )
        bm = np.array([[1.0 / lh, 0.0], [0.0, 1.0 / j], [0.0, 0.0]])
        return a, bm

    def state_space(
        self,
        *,
        resistance_ohm: float | None = None,
        inertia_kgm2: float | None = None,
        viscous_nms_rad: float | None = None,
    ) -> control.StateSpace:
        """The linear model as a python-control ``StateSpace``.

        States and outputs ``[i (A), w (rad/s), theta (rad)]``; inputs
        ``[V (V), tau_load (N m)]``. Coulomb friction is left out (it is not linear).
        Arguments as for :meth:`matrices`.

        Parameters
        ----------
        resistance_ohm : float | None, optional
            Circuit resistance, ohm (default None: the terminal resistance alone).
        inertia_kgm2 : float | None, optional
            Inertia on the shaft, kg m^2 (default None: the rotor's).
        viscous_nms_rad : float | None, optional
            Viscous friction on the shaft, N m s/rad (default None: the rotor's).

        Returns
        -------
        control.StateSpace
            The model, its signals named (``V``, ``tau_load``; ``i``, ``w``, ``theta``).
        """
        a, b = self.matrices(
            resistance_ohm=resistance_ohm,
            inertia_kgm2=inertia_kgm2,
            viscous_nms_rad=viscous_nms_rad,
        )
        return control.ss(
            a,
            b,
            np.eye(3),
            np.zeros((3, 2)),
            inputs=["V", "tau_load"],
            outputs=["i", "w", "theta"],
            states=["i", "w", "theta"],
        )

    def position_tf(
        self,
        *,
        resistance_ohm: float | None = None,
        inertia_kgm2: float | None = None,
        viscous_nms_rad: float | None = None,
    ) -> control.TransferFunction:
        """Voltage to shaft angle, ``Kt / (s ((J s + b)(L s + R) + Kt Ke))``, rad/V.

        Arguments as for :meth:`matrices`.

        Parameters
        ----------
        resistance_ohm : float | None, optional
            Circuit resistance, ohm (default None: the terminal resistance alone).
        inertia_kgm2 : float | None, optional
            Inertia on the shaft, kg m^2 (default None: the rotor's).
        viscous_nms_rad : float | None, optional
            Viscous friction on the shaft, N m s/rad (default None: the rotor's).

        Returns
        -------
        control.TransferFunction
            The transfer function, rad/V.
        """
        r = self.resistance_ohm if resistance_ohm is None else resistance_ohm
        j = self.rotor_inertia_kgm2 if inertia_kgm2 is None else inertia_kgm2
        b = self.viscous_nms_rad if viscous_nms_rad is None else viscous_nms_rad
        lh = self.inductance_h
        den = [j * lh, j * r + b * lh, b * r + self.kt_nm_a * self.ke_v_s_rad, 0.0]
        return control.tf([self.kt_nm_a], den)


def no_load_friction_nm(
    motor: MotorParams, *, voltage_v: float = 12.0, speed_rpm: float = 5800.0
) -> float:
    """Friction torque implied by a datasheet no-load point, N m.

    At no load in steady state ``V = R i0 + Ke w0`` and the motor torque ``Kt i0``
    balances the friction, so ``T_f = Kt (V - Ke w0) / R``. For Table 1 (12 V,
    5800 rpm): ``i0 = 0.159 A`` and ``T_f = 2.65e-3 N m``, a value for
    :attr:`MotorParams.coulomb_nm` when dry friction is wanted.

    Parameters
    ----------
    motor : MotorParams
        The motor (its terminal resistance is used).
    voltage_v : float
        No-load supply voltage, V.
    speed_rpm : float
        No-load speed, rpm.
    """
    v = require_positive("voltage_v", voltage_v, "V", "no_load_friction_nm")
    w0 = require_positive("speed_rpm", speed_rpm, "rpm", "no_load_friction_nm") * RPM_TO_RAD_S
    i0 = (v - motor.ke_v_s_rad * w0) / motor.resistance_ohm
    if i0 < 0.0:
        raise ParameterError(
            f"speed_rpm={speed_rpm!r} exceeds the ideal no-load speed "
            f"{v / motor.ke_v_s_rad / RPM_TO_RAD_S:.1f} rpm at voltage_v={v!r}"
        )
    return motor.kt_nm_a * i0
