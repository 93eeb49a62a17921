"""Rope-length sensing: SHARP GP2Y0A02YK infrared sensor, ADC, compensation; encoder, current.

- :class:`IRSensor`: the sensor curve ``a / (d + d0) + c`` (V) over its 20-150 cm
  range, from the datasheet (``a = 91.32 V cm``, ``d0 = 15.08 cm``, ``c = -0.153 V``),
  a line to 0 V nearer than the 15 cm peak, the distance being the rope length plus
  ``offset_mm``; seeded Gaussian noise of ``noise_v`` rms, drawn in blocks of
  :data:`NOISE_BLOCK` (the same numbers as one draw per reading); the TMS320F2812's
  12-bit ADC over 0-3 V, ``counts = round(V / 3 V * 4095)`` clipped to ``[0, 4095]``.
- :class:`Compensation`: counts back to millimetres by a second-order polynomial fitted
  by least squares to a calibration sweep (in ``1 / counts`` by default), as the
  paper's firmware did; :meth:`Compensation.error_mm` its error.
- :class:`Encoder` (quantised motor angle) and :class:`CurrentSensor` (a shunt amplifier
  with noise and resolution): what a smart actuator measures about itself and a global
  observer does not. The constants and measured errors: docs/design.md §7.9.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final, Literal

import numpy as np
from numpy.polynomial import polynomial as P

from ftcnet.checks import require_finite, require_nonnegative, require_positive
from ftcnet.errors import ParameterError
from ftcnet.rounding import round_half_even

__all__ = ["Compensation", "CurrentSensor", "Encoder", "IRSensor"]

#: Datasheet-fitted curve ``a / (d + d0) + c`` (d in cm): a in V cm, d0 in cm, c in V.
CURVE_A_V_CM: Final = 91.32
CURVE_D0_CM: Final = 15.08
CURVE_C_V: Final = -0.153
#: Distance of the output's peak, cm; nearer, the output falls linearly to 0 V.
PEAK_CM: Final = 15.0
_PEAK_V: Final = CURVE_A_V_CM / (PEAK_CM + CURVE_D0_CM) + CURVE_C_V
#: The working range of rope lengths, mm.
RANGE_MM = (200.0, 1500.0)
#: Standard normal draws taken from a sensor's generator at a time.
NOISE_BLOCK: Final = 1024


class _Normals:
    """The standard normal stream of one seeded generator, drawn in blocks.

    ``Generator.standard_normal(n)`` gives the same numbers, in the same order, as ``n``
    calls of ``standard_normal()`` (one ziggurat draw per element from the same bit
    stream; numpy's ``random_standard_normal_fill``), so a reading's noise is the one a
    draw per reading gives: same seed, bit-identical readings. Only the generator's own
    state runs ahead, by the unread rest of the block. Scalars (:meth:`next`) and arrays
    (:meth:`take`) share the one stream in the order they are asked for.
    """

    __slots__ = ("_block", "_buf", "_i", "_rng")

    def __init__(self, rng: np.random.Generator, block: int = NOISE_BLOCK) -> None:
        self._rng = rng
        self._block = block
        self._buf: list[float] = []
        self._i = 0

    def next(self) -> float:
        """The next draw, a Python float."""
        i = self._i
        buf = self._buf
        if i >= len(buf):
            buf = self._buf = self._rng.standard_normal(self._block).tolist()
            i = 0
        self._i = i + 1
        return buf[i]

    def take(self, shape: tuple[int, ...]) -> np.ndarray:
        """The next ``prod(shape)`` draws as an array of ``shape``."""
        n = math.prod(shape)
        rest = self._buf[self._i : self._i + n]
        self._i += len(rest)
        fresh = self._rng.standard_normal(n - len(rest))
        return np.concatenate([np.asarray(rest, dtype=float), fresh]).reshape(shape)


class IRSensor:
    """A SHARP GP2Y0A02YK infrared distance sensor read by a 12-bit ADC.

    Parameters
    ----------
    noise_v : float
        Rms noise of one reading's voltage, V (>= 0; default 0.003).
    seed : int
        Seed of the noise (an integer >= 0).
    adc_bits : int
        ADC resolution, bits (12).
    adc_ref_v : float
        ADC full scale, V (3.0, the TMS320F2812's input range).
    offset_mm : float
        Distance from the sensor to the payload minus the rope length, mm.
    """

    def __init__(
        self,
        *,
        noise_v: float = 0.003,
        seed: int = 0,
        adc_bits: int = 12,
        adc_ref_v: float = 3.0,
        offset_mm: float = 0.0,
    ) -> None:
        w = "IRSensor"
        self.noise_v = require_nonnegative("noise_v", noise_v, "V", w)
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ParameterError(f"seed must be an integer >= 0, got {seed!r} ({w})")
        if isinstance(adc_bits, bool) or not isinstance(adc_bits, int) or not 8 <= adc_bits <= 24:
            raise ParameterError(f"adc_bits must be an integer in [8, 24], got {adc_bits!r} ({w})")
        self.seed = int(seed)
        self.adc_bits = adc_bits
        self.adc_ref_v = require_positive("adc_ref_v", adc_ref_v, "V", w)
        self.offset_mm = require_finite("offset_mm", offset_mm, "mm", w)
        self.full_scale = (1 << adc_bits) - 1
        self._noise = _Normals(np.random.default_rng(seed))

    def replica(self, seed: int) -> IRSensor:
        """The same sensor with its own noise stream (for a calibration sweep).

        Parameters
        ----------
        seed : int
            The seed of the new noise stream.

        Returns
        -------
        IRSensor
            The sensor (same noise level, ADC and offset).
        """
        return IRSensor(
            noise_v=self.noise_v,
            seed=seed,
            adc_bits=self.adc_bits,
            adc_ref_v=self.adc_ref_v,
            offset_mm=self.offset_mm,
        )

    def voltage_v(self, length_mm: float | np.ndarray) -> np.ndarray:
        """Noise-free output voltage for rope length(s), V.

        Parameters
        ----------
        length_mm : float | np.ndarray
            Rope length(s), mm.

        Returns
        -------
        np.ndarray
            The voltage(s), V, of the shape of ``length_mm``.
        """
        d_cm = (np.asarray(length_mm, dtype=float) + self.offset_mm) * 0.1
        far = CURVE_A_V_CM / (np.maximum(d_cm, PEAK_CM) + CURVE_D0_CM) + CURVE_C_V
        near = _PEAK_V * np.clip(d_cm, 0.0, None) / PEAK_CM
        return np.where(d_cm >= PEAK_CM, far, near)

    def counts_of_voltage(self, volts: float | np.ndarray) -> np.ndarray:
        """ADC conversion of voltage(s): rounded, clipped to ``[0, full scale]``.

        Parameters
        ----------
        volts : float | np.ndarray
            Voltage(s), V.

        Returns
        -------
        np.ndarray
            ``int64`` counts, 0 .. ``full_scale``, of the shape of ``volts``.
        """
        c = np.rint(np.asarray(volts, dtype=float) / self.adc_ref_v * self.full_scale)
        return np.clip(c, 0, self.full_scale).astype(np.int64)

    def length_mm(self, counts: int) -> float:
        """The exact inverse of the noise-free curve for one reading, mm.

        ``d = a / (V - c) - d0`` on the far branch (beyond the 15 cm peak): what a node
        without polynomial firmware but with the true curve would compute. Readings at
        or above the peak voltage give the peak distance; at or below ``c`` (0 counts),
        infinity is avoided by clipping to one count.

        Parameters
        ----------
        counts : int
            An ADC reading, counts.

        Returns
        -------
        float
            The rope length, mm.
        """
        v = max(int(counts), 1) / self.full_scale * self.adc_ref_v
        v = min(v, _PEAK_V)
        d_cm = CURVE_A_V_CM / (v - CURVE_C_V) - CURVE_D0_CM
        return d_cm * 10.0 - self.offset_mm

    def read_counts(self, length_mm: float) -> int:
        """One reading of the rope length ``length_mm``: ADC counts, with noise.

        Parameters
        ----------
        length_mm : float
            True rope length, mm (finite).
        """
        # scalar arithmetic: a node reads its sensor every control period
        if type(length_mm) is not float or length_mm - length_mm != 0.0:  # inf, NaN
            length_mm = require_finite("length_mm", length_mm, "mm", "IRSensor.read_counts")
        d_cm = (length_mm + self.offset_mm) * 0.1
        if d_cm >= PEAK_CM:
            v = CURVE_A_V_CM / (d_cm + CURVE_D0_CM) + CURVE_C_V
        else:
            v = _PEAK_V * (d_cm if d_cm > 0.0 else 0.0) / PEAK_CM
        noise = self.noise_v
        if noise > 0.0:
            v += noise * self._noise.next()
        fs = self.full_scale
        c = round_half_even(v / self.adc_ref_v * fs)
        return 0 if c < 0 else c if c < fs else fs

    def read_counts_array(self, length_mm: np.ndarray) -> np.ndarray:
        """Readings of many lengths at once (noise drawn in order), ``int64`` counts.

        Parameters
        ----------
        length_mm : np.ndarray
            True rope lengths, mm, finite.

        Returns
        -------
        np.ndarray
            The readings, of the shape of ``length_mm``.

        Raises
        ------
        ParameterError
            A length is not finite.
        """
        x = np.asarray(length_mm, dtype=float)
        if not np.isfinite(x).all():
            raise ParameterError(f"length_mm must be finite mm, got {length_mm!r}")
        v = self.voltage_v(x)
        if self.noise_v > 0.0:
            v = v + self.noise_v * self._noise.take(x.shape)
        return self.counts_of_voltage(v)


Basis = Literal["inverse", "counts"]


@dataclass(frozen=True)
class Compensation:
    """Counts to millimetres: ``length = p0 + p1 x + p2 x^2``.

    ``x = full_scale / counts`` for ``basis="inverse"``, ``x = counts / full_scale`` for
    ``basis="counts"``.

    Attributes
    ----------
    coefficients : tuple[float, float, float]
        ``(p0, p1, p2)`` in mm.
    basis : Basis
        ``"inverse"`` or ``"counts"``.
    full_scale : int
        The ADC's full-scale count.
    fit_rms_mm, fit_max_mm : float
        Residuals of the least-squares fit on the calibration sweep, mm.
    """

    coefficients: tuple[float, float, float]
    basis: Basis
    full_scale: int
    fit_rms_mm: float
    fit_max_mm: float

    @classmethod
    def calibrate(
        cls,
        sensor: IRSensor,
        *,
        lengths_mm: np.ndarray | None = None,
        samples: int = 8,
        basis: Basis = "inverse",
        seed: int = 12345,
    ) -> Compensation:
        """Fit the polynomial to a calibration sweep of ``sensor``.

        Parameters
        ----------
        sensor : IRSensor
            The sensor (its curve, ADC and noise level; the sweep uses
            :meth:`IRSensor.replica` with ``seed``, so the sensor's own stream is not
            consumed).
        lengths_mm : np.ndarray | None
            Reference lengths, mm (default: 27 points, 200 to 1500 mm every 50 mm).
        samples : int
            Readings per reference length (>= 1).
        basis : Basis
            ``"inverse"`` (default) or ``"counts"``.
        seed : int
            Seed of the sweep's noise.
        """
        if basis not in ("inverse", "counts"):
            raise ParameterError(f"basis must be 'inverse' or 'counts', got {basis!r}")
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise ParameterError(f"samples must be an integer >= 1, got {samples!r}")
        ref = (
            np.arange(RANGE_MM[0], RANGE_MM[1] + 1.0, 50.0)
            if lengths_mm is None
            else np.asarray(lengths_mm, dtype=float)
        )
        if ref.ndim != 1 or ref.size < 3 or not np.isfinite(ref).all():
            raise ParameterError(
                f"lengths_mm must be at least 3 finite lengths in mm, got {lengths_mm!r}"
            )
        sweep = np.repeat(ref, samples)
        counts = sensor.replica(seed).read_counts_array(sweep)
        x = _basis(counts, basis, sensor.full_scale)
        coef = P.polyfit(x, sweep, 2)
        resid = P.polyval(x, coef) - sweep
        return cls(
            coefficients=(float(coef[0]), float(coef[1]), float(coef[2])),
            basis=basis,
            full_scale=sensor.full_scale,
            fit_rms_mm=float(np.sqrt(np.mean(resid**2))),
            fit_max_mm=float(np.max(np.abs(resid))),
        )

    def length_mm(self, counts: int) -> float:
        """Compensated rope length for one ADC reading, mm.

        Parameters
        ----------
        counts : int
            An ADC reading, counts (below 1 taken as 1).

        Returns
        -------
        float
            The length, mm.
        """
        c = max(float(counts), 1.0)
        x = self.full_scale / c if self.basis == "inverse" else c / self.full_scale
        p0, p1, p2 = self.coefficients
        return p0 + x * (p1 + x * p2)

    def length_mm_array(self, counts: np.ndarray) -> np.ndarray:
        """Compensated rope lengths for many readings, mm.

        Parameters
        ----------
        counts : np.ndarray
            ADC readings, counts (below 1 taken as 1).

        Returns
        -------
        np.ndarray
            The lengths, mm, of the shape of ``counts``.
        """
        return np.asarray(
            P.polyval(_basis(np.asarray(counts), self.basis, self.full_scale), self.coefficients)
        )

    def error_mm(self, sensor: IRSensor, lengths_mm: np.ndarray | None = None) -> np.ndarray:
        """Error of the compensated noise-free reading (quantised) over lengths, mm.

        Parameters
        ----------
        sensor : IRSensor
            The sensor (its noise-free curve and ADC are used).
        lengths_mm : np.ndarray | None
            Where to evaluate (default: 200-1500 mm every 1 mm).
        """
        x = (
            np.arange(RANGE_MM[0], RANGE_MM[1] + 0.5, 1.0)
            if lengths_mm is None
            else np.asarray(lengths_mm, dtype=float)
        )
        return self.length_mm_array(sensor.counts_of_voltage(sensor.voltage_v(x))) - x


def _basis(counts: np.ndarray, basis: Basis, full_scale: int) -> np.ndarray:
    c = np.maximum(np.asarray(counts, dtype=float), 1.0)  # 0 counts: beyond the range
    return full_scale / c if basis == "inverse" else c / full_scale


class Encoder:
    """Incremental encoder on the motor shaft: the angle in whole counts.

    Parameters
    ----------
    counts_per_rev : int
        Counts per motor revolution after quadrature (default 2048: 512 lines x 4).
    """

    def __init__(self, *, counts_per_rev: int = 2048) -> None:
        c = counts_per_rev
        if isinstance(c, bool) or not isinstance(c, int) or c < 1:
            raise ParameterError(f"counts_per_rev must be an integer >= 1, got {c!r} (Encoder)")
        self.counts_per_rev = c
        self.rad_per_count = 2.0 * math.pi / c

    def read_counts(self, angle_rad: float) -> int:
        """The counter's value for the true shaft angle (floor to whole counts).

        Parameters
        ----------
        angle_rad : float
            The true shaft angle, rad, finite.

        Returns
        -------
        int
            ``floor(angle_rad / rad_per_count)``.

        Raises
        ------
        ParameterError
            ``angle_rad`` is not a finite number.
        """
        a = angle_rad
        if type(a) is not float or a - a != 0.0:  # not a float, inf, NaN
            a = require_finite("angle_rad", angle_rad, "rad", "Encoder.read_counts")
        return math.floor(a / self.rad_per_count)

    def read_rad(self, angle_rad: float) -> float:
        """The measured angle, rad (whole counts).

        Parameters
        ----------
        angle_rad : float
            The true shaft angle, rad, finite.

        Returns
        -------
        float
            The angle of the whole counts, rad.

        Raises
        ------
        ParameterError
            ``angle_rad`` is not a finite number.
        """
        return self.read_counts(angle_rad) * self.rad_per_count


class CurrentSensor:
    """Armature current measurement: shunt amplifier with noise and ADC resolution.

    Parameters
    ----------
    noise_a : float
        Rms noise, A (default 0.002).
    resolution_a : float
        Quantisation step, A (default 3 A / 4095 = 0.73 mA for +-1.5 A over a 12-bit ADC).
    seed : int
        Seed of the noise (an integer >= 0).
    """

    def __init__(
        self, *, noise_a: float = 0.002, resolution_a: float = 3.0 / 4095, seed: int = 0
    ) -> None:
        w = "CurrentSensor"
        self.noise_a = require_nonnegative("noise_a", noise_a, "A", w)
        self.resolution_a = require_positive("resolution_a", resolution_a, "A", w)
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ParameterError(f"seed must be an integer >= 0, got {seed!r} ({w})")
        self._noise = _Normals(np.random.default_rng(seed))

    def read_a(self, current_a: float) -> float:
        """One reading of the true current ``current_a``, A.

        Parameters
        ----------
        current_a : float
            The true current, A, finite.

        Returns
        -------
        float
            The reading with its noise, rounded to ``resolution_a``, A.

        Raises
        ------
        ParameterError
            ``current_a`` is not a finite number.
        """
        i = current_a
        if type(i) is not float or i - i != 0.0:  # not a float, inf, NaN
            i = require_finite("current_a", current_a, "A", "CurrentSensor.read_a")
        noise = self.noise_a
        if noise > 0.0:
            i += noise * self._noise.next()
        q = self.resolution_a
        return round_half_even(i / q) * q
