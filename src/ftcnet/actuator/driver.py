"""The hardware interface of a smart actuator.

:class:`ActuatorDriver` is the protocol a node drives its hardware through: apply a
voltage, read the compensated rope length, and where the hardware has them the motor
current and the encoder angle (defined in :mod:`ftcnet.actuator.interface`, a module a
compiled build leaves interpreted: mypyc cannot compile a ``runtime_checkable``
Protocol). :class:`SimulatedDriver` implements it on one winch of an
:class:`ftcnet.plant.Crane`; a real board's driver (a DAC/PWM, an ADC, a quadrature
counter) implements the same four methods.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from ftcnet.actuator.interface import ActuatorDriver, SafetyOutputs
from ftcnet.checks import require_finite
from ftcnet.errors import ConfigurationError, ParameterError

if TYPE_CHECKING:
    from ftcnet.plant.crane import Crane

__all__ = ["ActuatorDriver", "SafetyOutputs", "SimulatedDriver"]


class SimulatedDriver:
    """An :class:`ActuatorDriver` on winch ``index`` of a crane.

    Parameters
    ----------
    crane : Any
        The plant (:class:`ftcnet.plant.Crane`).
    index : int
        0-based winch index.
    sensor : Any
        The rope sensor (``read_counts(length_mm) -> int``), e.g.
        :class:`ftcnet.plant.sensor.IRSensor`.
    compensation : Any | None
        Turns counts into mm (``length_mm(counts) -> float``), e.g.
        :class:`ftcnet.plant.sensor.Compensation`; None reads the sensor's own
        uncompensated conversion (``sensor.length_mm(counts)``) where it has one.
    measure_current : bool
        Whether the board measures the armature current.
    encoder : bool
        Whether the motor has an encoder.
    encoder_counts_per_rev : int
        Encoder resolution (quadrature counts per motor revolution), for the default
        :class:`ftcnet.plant.sensor.Encoder`; 0 for an ideal (unquantised) one.
    current_sensor : Any | None
        The current measurement (``read_a(current_a) -> float``); by default a
        :class:`ftcnet.plant.sensor.CurrentSensor` (2 mA rms noise, 0.73 mA steps)
        seeded with ``seed``.
    seed : int
        Seed of the default current sensor's noise.
    """

    def __init__(
        self,
        crane: Any,
        *,
        index: int,
        sensor: Any,
        compensation: Any | None = None,
        measure_current: bool = True,
        encoder: bool = True,
        encoder_counts_per_rev: int = 2048,
        current_sensor: Any | None = None,
        seed: int = 0,
    ) -> None:
        from ftcnet.plant.sensor import CurrentSensor, Encoder

        n = getattr(crane, "n", None)
        if not isinstance(n, int):
            raise ParameterError(f"crane must be an ftcnet.plant.Crane, got {crane!r}")
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < n:
            raise ParameterError(f"index must be an integer in [0, {n - 1}], got {index!r}")
        if not callable(getattr(sensor, "read_counts", None)):
            raise ParameterError(f"sensor must have read_counts(length_mm), got {sensor!r}")
        if compensation is not None and not callable(getattr(compensation, "length_mm", None)):
            raise ParameterError(
                f"compensation must have length_mm(counts), got {compensation!r}"
            )
        if compensation is None and not callable(getattr(sensor, "length_mm", None)):
            raise ConfigurationError(
                "compensation=None needs a sensor with its own length_mm(counts) conversion, "
                f"got {sensor!r}"
            )
        if (
            isinstance(encoder_counts_per_rev, bool)
            or not isinstance(encoder_counts_per_rev, int)
            or encoder_counts_per_rev < 0
        ):
            raise ParameterError(
                f"encoder_counts_per_rev must be an integer >= 0, got {encoder_counts_per_rev!r}"
            )
        self.crane = crane
        self.index = index
        self.sensor = sensor
        self.compensation = compensation
        self.measure_current = bool(measure_current)
        self.encoder = bool(encoder)
        self._encoder = (
            Encoder(counts_per_rev=encoder_counts_per_rev) if encoder_counts_per_rev else None
        )
        if current_sensor is None:
            current_sensor = CurrentSensor(seed=seed)
        elif not callable(getattr(current_sensor, "read_a", None)):
            raise ParameterError(
                f"current_sensor must have read_a(current_a), got {current_sensor!r}"
            )
        self.current_sensor = current_sensor
        self.voltage_v = 0.0
        # the hot path: bound methods, the encoder's step, the crane's state by index
        self._read_counts = sensor.read_counts
        self._to_mm = (compensation if compensation is not None else sensor).length_mm
        self._read_a = current_sensor.read_a
        self._rad_per_count = self._encoder.rad_per_count if self._encoder else 0.0
        self._state = _CraneState.of(crane, index)

    def apply_voltage(self, volts: float) -> None:
        """Hold ``volts`` (finite) for the crane's next step (the crane saturates it).

        Parameters
        ----------
        volts : float
            The motor voltage, V, finite (the crane saturates it to its supply).

        Raises
        ------
        ParameterError
            ``volts`` is not a finite number.
        """
        # x - x == 0.0: finite (math.isfinite is a generic call when compiled)
        if type(volts) is not float or not volts - volts == 0.0:
            volts = require_finite("volts", volts, "V", "SimulatedDriver.apply_voltage")
        self.voltage_v = volts

    def set_safety(self, *, safe_torque_off: bool, brake: bool) -> None:
        """The winch's safe-torque-off contactor and holding brake
        (:meth:`ftcnet.plant.Crane.set_safety`), from the crane's next step on.

        Parameters
        ----------
        safe_torque_off : bool
            True opens the safe-torque-off contactor (no voltage reaches the motor).
        brake : bool
            True engages the holding brake.
        """
        self.crane.set_safety(self.index, safe_torque_off=safe_torque_off, brake=brake)

    def read_length_mm(self) -> float:
        """The sensor's reading of the true rope length, through the compensation."""
        st = self._state
        if st is None:
            return float(self._to_mm(self._read_counts(float(self.crane.length_mm[self.index]))))
        y = self._to_mm(self._read_counts(st.length_mm()))
        return y if type(y) is float else float(y)  # float(y) of a float is y

    def read_current_a(self) -> float | None:
        """The armature current through the current sensor, or None."""
        if not self.measure_current:
            return None
        st = self._state
        i = float(self.crane.current_a[self.index]) if st is None else st.current_a()
        a = self._read_a(i)
        return a if type(a) is float else float(a)  # float(a) of a float is a

    def read_encoder_rad(self) -> float | None:
        """The motor angle, quantised to the encoder's counts, or None."""
        if not self.encoder:
            return None
        st = self._state
        th = float(self.crane.motor_angle_rad[self.index]) if st is None else st.angle_rad()
        q = self._rad_per_count
        if not q:
            return th
        # Encoder.read_rad's floor to whole counts, without its per-call validation
        return math.floor(th / q) * q


class _CraneState:
    """One winch's state read from an :class:`ftcnet.plant.Crane` as Python floats.

    ``Crane.length_mm``, ``current_a`` and ``motor_angle_rad`` build an array of every
    winch per call (about 1 us each); a node reads three scalars of its own winch every
    period, from :meth:`Crane.state_floats` (``(i_1, omega_1, theta_1, i_2, ...)``, one
    tuple per step) and ``length_mm = theta * Crane.rope_mm_per_rad[i]``. :meth:`of`
    checks that contract against the crane's arrays and returns None (the driver then
    uses the arrays) where it does not hold, or for a crane that is not an
    :class:`ftcnet.plant.Crane`.
    """

    __slots__ = ("_crane", "_k", "_rope_mm")

    def __init__(self, crane: Crane, index: int, rope_mm: float) -> None:
        # typed Crane: compiled (mypyc), its state_floats is a native call
        self._crane = crane
        self._k = 3 * index
        self._rope_mm = rope_mm

    @classmethod
    def of(cls, crane: Any, index: int) -> _CraneState | None:
        """The reader of winch ``index``, or None where the contract does not hold."""
        from ftcnet.plant.crane import Crane

        if not isinstance(crane, Crane):
            return None
        try:
            st = cls(crane, index, crane.rope_mm_per_rad[index])
            ok = (
                len(crane.state_floats()) == 3 * crane.n
                and st.length_mm() == float(crane.length_mm[index])
                and st.current_a() == float(crane.current_a[index])
                and st.angle_rad() == float(crane.motor_angle_rad[index])
            )
        except (AttributeError, TypeError, IndexError, ValueError):
            return None
        return st if ok else None

    def length_mm(self) -> float:
        return self._crane.state_floats()[self._k + 2] * self._rope_mm

    def current_a(self) -> float:
        return self._crane.state_floats()[self._k]

    def angle_rad(self) -> float:
        return self._crane.state_floats()[self._k + 2]
