"""The crane: three DC-motor winches holding one payload, with hardware faults.

:class:`Crane` advances every winch's state ``[current (A), motor speed (rad/s), motor
angle (rad)]`` under the linear model of :class:`ftcnet.plant.winch.WinchPhysics`, the
voltage and the payload's torque as inputs; the rope length is ``angle * r / N``. The
integration is the exact zero-order hold (:func:`ftcnet.plant.discretization.zoh`),
cached per step and winch parameters, one matrix-vector product per step for all
winches; a step that crosses a fault's onset or end is split there, and Coulomb
friction is integrated in substeps of :attr:`CraneParams.coulomb_substep_s`. Ropes are
clamped at their end stops. :class:`CraneParams` holds the winches and the
manufacturing spread (resistance, motor constant and inertia drawn per winch from the
seed). No wall clock: time is the ``t_s`` the caller passes. Integration, end stops
and spread in detail: docs/design.md §7.9.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Final

import numpy as np

from ftcnet.checks import require_in_range, require_positive
from ftcnet.errors import FaultError, ParameterError, PlantError
from ftcnet.plant.discretization import Propagator, make_propagator, propagate, zoh
from ftcnet.plant.faults import (
    Fault,
    Float,
    FrictionIncrease,
    HardOver,
    LockInPlace,
    LossOfEffectiveness,
    ResistanceChange,
)
from ftcnet.plant.winch import Mechanism, WinchParams, WinchPhysics

if TYPE_CHECKING:  # pragma: no cover
    from ftcnet.imc import IntegratingLag

__all__ = ["Crane", "CraneParams", "CraneTrajectory", "Winch"]

#: Times closer than this are the same instant (s).
TIME_TOL_S: Final = 1e-9
#: A step's start may differ from the crane's clock by this much (s).
CLOCK_TOL_S: Final = 1e-6
_CACHE_MAX: Final = 256


@dataclass(frozen=True, slots=True)
class CraneParams:
    """Parameters of the crane.

    Parameters
    ----------
    winch : WinchParams
        The design of every winch (before the spread).
    n : int
        Number of winches (3).
    spread : float
        Half-width of the relative manufacturing spread on R, Kt (= Ke) and J, in
        ``[0, 0.2]`` (0.03: up to 3 %).
    coulomb_substep_s : float
        Longest substep while Coulomb friction is on, s (1 ms).
    """

    winch: WinchParams = field(default_factory=WinchParams)
    n: int = 3
    spread: float = 0.03
    coulomb_substep_s: float = 1e-3

    def __post_init__(self) -> None:
        w = "CraneParams"
        if not isinstance(self.winch, WinchParams):
            raise ParameterError(f"winch must be a WinchParams, got {self.winch!r} ({w})")
        if isinstance(self.n, bool) or not isinstance(self.n, int) or not 1 <= self.n <= 16:
            raise ParameterError(f"n must be an integer in [1, 16], got {self.n!r} ({w})")
        object.__setattr__(self, "spread", require_in_range("spread", self.spread, 0.0, 0.2, "", w))
        object.__setattr__(
            self,
            "coulomb_substep_s",
            require_positive("coulomb_substep_s", self.coulomb_substep_s, "s", w),
        )


@dataclass(frozen=True)
class CraneTrajectory:
    """States after each step of :meth:`Crane.simulate`; arrays ``(steps, n)``.

    Attributes
    ----------
    t_s : np.ndarray
        ``(steps,)`` end time of each step, s.
    length_mm, speed_mm_s, current_a, motor_angle_rad, applied_v : np.ndarray
        As the crane's properties of the same names, after each step.
    """

    t_s: np.ndarray
    length_mm: np.ndarray
    speed_mm_s: np.ndarray
    current_a: np.ndarray
    motor_angle_rad: np.ndarray
    applied_v: np.ndarray


@dataclass(frozen=True, slots=True)
class _Config:
    """What the faults make of every winch at one time."""

    physics: tuple[WinchPhysics, ...]
    mechanism: tuple[Mechanism, ...]
    gain: list[float]  # applied = gain * saturated command + offset
    offset: list[float]
    voltage_faulted: bool
    coulomb: bool
    coulomb_list: list[float]
    kt_drive_list: list[float]  # Kt, or 0 where the driver is open (no motor torque)
    load_list: list[float]


class _Mats:
    """Discretised matrices of all winches for one step length and configuration."""

    __slots__ = ("ad", "blocks", "bt", "bv", "c", "g", "per_winch")

    def __init__(
        self, phys: Sequence[WinchPhysics], mech: Sequence[Mechanism], h: float
    ) -> None:
        n = len(phys)
        self.ad = np.zeros((3 * n, 3 * n))
        self.bv = np.zeros((3 * n, n))
        self.bt = np.zeros((3 * n, n))
        self.per_winch: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        for i, (p, m) in enumerate(zip(phys, mech, strict=True)):
            a, b = p.matrices(m)
            ad, bd = zoh(a, b, h)
            s = slice(3 * i, 3 * i + 3)
            self.ad[s, s] = ad
            self.bv[s, i] = bd[:, 0]
            self.bt[s, i] = bd[:, 1]
            self.per_winch.append((ad, bd[:, 0].copy(), bd[:, 1] * p.load_torque_nm))
        self.c = self.bt @ np.array([p.load_torque_nm for p in phys])
        # x+ = g @ [x, u, 1]: one product per step
        self.g = np.hstack([self.ad, self.bv, self.c[:, None]])
        self.blocks: list[Propagator] | None = None

    def propagators(self) -> list[Propagator]:
        if self.blocks is None:
            self.blocks = [make_propagator(ad, bv, c) for ad, bv, c in self.per_winch]
        return self.blocks


class Winch:
    """One winch of a crane, as seen from outside (models, resistance at a time).

    Obtained with :meth:`Crane.winch`; ``index`` is 0-based, ``actuator`` 1-based.

    Parameters
    ----------
    crane : Crane
        The crane.
    index : int
        The winch's 0-based index.
    """

    def __init__(self, crane: Crane, index: int) -> None:
        self._crane = crane
        self.index = index
        self.actuator = index + 1

    @property
    def params(self) -> WinchParams:
        """The design parameters (before the spread)."""
        return self._crane.params.winch

    def physics(self, t_s: float | None = None) -> WinchPhysics:
        """The parameters simulated: with the spread and, at ``t_s``, the active faults.

        Parameters
        ----------
        t_s : float | None
            Time, s; ``None``: without faults.
        """
        if t_s is None:
            return self._crane._base[self.index]
        return self._crane._config_at(_time("t_s", t_s)).physics[self.index]

    def nominal_model(self) -> IntegratingLag:
        """The design's ``k / (s (tau s + 1))``: k in mm/s per V, tau in s.

        Equal for every winch (no spread, no faults): what a node is configured with.
        """
        return self.params.nominal_model()

    def true_model(self, t_s: float) -> IntegratingLag | None:
        """The winch's own ``k / (s (tau s + 1))`` at ``t_s``, with spread and faults.

        A loss of effectiveness multiplies ``k`` by ``gamma``. ``None`` while a total
        failure (lock-in-place, float, hard-over) is active: the voltage command then
        does not act on the rope at all. Coulomb friction is not part of the model.

        Parameters
        ----------
        t_s : float
            Time, s.
        """
        cfg = self._crane._config_at(_time("t_s", t_s))
        i = self.index
        if cfg.mechanism[i] != Mechanism.FREE or cfg.gain[i] == 0.0:
            return None
        return cfg.physics[i].model(gain_factor=float(cfg.gain[i]))

    def resistance_ohm(self, t_s: float) -> float:
        """Circuit resistance at ``t_s``, ohm (motor terminals plus series resistor).

        Parameters
        ----------
        t_s : float
            The time, s, finite (a resistance fault acts from its onset).

        Returns
        -------
        float
            The resistance, ohm.

        Raises
        ------
        ParameterError
            ``t_s`` is not a finite number.
        """
        return self._crane._config_at(_time("t_s", t_s)).physics[self.index].resistance_ohm


def _time(name: str, t_s: object) -> float:
    if isinstance(t_s, bool) or not isinstance(t_s, int | float | np.floating | np.integer):
        raise ParameterError(f"{name} must be a finite number of s, got {t_s!r}")
    t = float(t_s)
    if not math.isfinite(t):
        raise ParameterError(f"{name} must be a finite number of s, got {t!r}")
    return t


class Crane:
    """Three (``params.n``) winches with seeded manufacturing spread and faults.

    Parameters
    ----------
    params : CraneParams | None
        Crane parameters (default :class:`CraneParams()`).
    seed : int
        Seed of the manufacturing spread (an integer >= 0).

    Examples
    --------
    >>> crane = Crane(CraneParams(), seed=1)
    >>> crane.reset(length_mm=np.array([500.0, 500.0, 500.0]))
    >>> crane.step(0.0, 0.01, np.array([6.0, 6.0, 6.0]))
    """

    def __init__(self, params: CraneParams | None = None, seed: int = 0) -> None:
        if params is None:
            params = CraneParams()
        if not isinstance(params, CraneParams):
            raise ParameterError(f"params must be a CraneParams, got {params!r}")
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ParameterError(f"seed must be an integer >= 0, got {seed!r}")
        self.params = params
        self.seed = int(seed)
        self.n = params.n
        wp = params.winch
        nominal = wp.physics()
        rng = np.random.default_rng(seed)
        factors = 1.0 + params.spread * rng.uniform(-1.0, 1.0, size=(self.n, 3))
        base = []
        for f_r, f_k, f_j in factors:
            base.append(
                dataclasses.replace(
                    nominal,
                    resistance_ohm=wp.motor.resistance_ohm * f_r + wp.external_resistance_ohm,
                    kt_nm_a=nominal.kt_nm_a * f_k,
                    ke_v_s_rad=nominal.ke_v_s_rad * f_k,
                    inertia_kgm2=nominal.inertia_kgm2 * f_j,
                )
            )
        self._base: tuple[WinchPhysics, ...] = tuple(base)
        self._supply = wp.supply_v
        # per winch, as Python floats (the per-step code reads them one at a time; the
        # array code makes arrays of them where it needs them)
        self._rope_mm: list[float] = [p.rope_m_per_rad * 1e3 for p in base]
        self._theta_min: list[float] = [wp.min_length_mm / r for r in self._rope_mm]
        self._theta_max: list[float] = [wp.max_length_mm / r for r in self._rope_mm]
        self._faults: list[Fault] = []
        # the safety inputs of each winch's driver: safe torque off (a contactor
        # between the driver and the motor) and the holding brake (set_safety)
        self._sto: list[bool] = [False] * self.n
        self._brake: list[bool] = [False] * self.n
        self._cache: dict[tuple[Any, ...], _Mats] = {}
        self._winches = [Winch(self, i) for i in range(self.n)]
        self.reset(length_mm=np.full(self.n, 0.5 * (200.0 + 1500.0)))

    # ------------------------------------------------------------------ state
    def reset(self, length_mm: np.ndarray | Sequence[float], t_s: float = 0.0) -> None:
        """Put the ropes at ``length_mm``, at rest (no current, no speed), at ``t_s``.

        Faults stay registered; those active at ``t_s`` apply from the start.

        Parameters
        ----------
        length_mm : np.ndarray | Sequence[float]
            ``(n,)`` rope lengths, mm, within the end stops.
        t_s : float
            The crane's clock after the reset, s.
        """
        lengths = np.asarray(length_mm, dtype=float)
        if lengths.shape != (self.n,):
            raise ParameterError(
                f"length_mm must have shape ({self.n},), got {lengths.shape} ({length_mm!r})"
            )
        wp = self.params.winch
        for i, v in enumerate(lengths):
            require_in_range(
                f"length_mm[{i}]", float(v), wp.min_length_mm, wp.max_length_mm, "mm", "Crane.reset"
            )
        self._t = _time("t_s", t_s)
        n = self.n
        # z = [x (3n), applied voltages (n), 1]; x is a view that is never rebound
        self._z = np.zeros(4 * n + 1)
        self._z[-1] = 1.0
        # z's parts: the state x, the applied voltages u, the motor angles theta
        self._slices = (slice(0, 3 * n), slice(3 * n, 4 * n), slice(2, 3 * n, 3))
        self._x = self._z[: 3 * n]
        self._theta = self._x[2::3]  # a view, as x
        self._theta[:] = lengths / np.array(self._rope_mm)
        self._stop = np.zeros(n, dtype=int)
        self._any_stop = False
        self._cfg: _Config | None = None
        self._apply_config(self._t)
        self._applied: list[float] = [0.0] * n
        self._refresh_events()

    @property
    def t_s(self) -> float:
        """The crane's clock: the end of the last step, s."""
        return self._t

    @property
    def length_mm(self) -> np.ndarray:
        """True rope lengths, mm, ``(n,)``."""
        return self._theta * np.array(self._rope_mm)

    @property
    def rope_mm_per_rad(self) -> tuple[float, ...]:
        """Rope length per motor angle of each winch, mm/rad: ``length_mm[i] ==
        state_floats()[3 i + 2] * rope_mm_per_rad[i]``, the same products."""
        return tuple(self._rope_mm)

    def state_floats(self) -> tuple[float, ...]:
        """The state ``(i_1, omega_1, theta_1, i_2, ...)`` (A, rad/s, rad) as Python floats.

        A new tuple per call, made from the state: the drivers read values of their
        winch every period from a tuple instead of an array (``ndarray.item``).
        """
        # no cache shared by a cycle's ten reads: it saved 6.4 % of the compiled
        # engine's CPU time, under the 10 % a second path must gain (docs/design.md §10)
        return tuple(self._x.tolist())

    def lengths_mm_into(self, out: list[float]) -> None:
        """Append the true rope lengths, mm, to ``out``: :attr:`length_mm`'s values as
        Python floats (the same products), without an array (the engine records them
        every cycle).

        Parameters
        ----------
        out : list[float]
            The list to extend, by one length per winch.
        """
        xl = self.state_floats()
        k = 2
        # an index loop, not a zip over slices: compiled (mypyc), native float products
        for r in self._rope_mm:
            out.append(xl[k] * r)
            k += 3

    @property
    def speed_mm_s(self) -> np.ndarray:
        """Rope speeds, mm/s (positive: paying out), ``(n,)``."""
        return self._x[1::3] * np.array(self._rope_mm)

    @property
    def current_a(self) -> np.ndarray:
        """Armature currents, A, ``(n,)``."""
        return self._x[0::3].copy()

    @property
    def motor_angle_rad(self) -> np.ndarray:
        """Motor shaft angles, rad (zero at zero rope length): the encoder's truth."""
        return self._x[2::3].copy()

    @property
    def motor_speed_rad_s(self) -> np.ndarray:
        """Motor shaft speeds, rad/s."""
        return self._x[1::3].copy()

    @property
    def applied_v(self) -> np.ndarray:
        """Voltages applied in the last step, after saturation and the fault model, V."""
        return np.array(self._applied)

    @property
    def at_stop(self) -> np.ndarray:
        """Per winch: +1 held at the upper length stop, -1 at the lower, 0 free."""
        return self._stop.copy()

    def winch(self, i: int) -> Winch:
        """The winch with 0-based index ``i`` (actuator ``i + 1``).

        Parameters
        ----------
        i : int
            The 0-based index, 0 .. ``n - 1``.

        Returns
        -------
        Winch
            The winch.

        Raises
        ------
        ParameterError
            ``i`` is not an int in that range.
        """
        if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < self.n:
            raise ParameterError(f"winch index must be an integer in [0, {self.n - 1}], got {i!r}")
        return self._winches[i]

    # ----------------------------------------------------------------- faults
    @property
    def faults(self) -> tuple[Fault, ...]:
        """The registered faults, in the order added."""
        return tuple(self._faults)

    def add_fault(self, fault: Fault) -> None:
        """Register a fault (see :mod:`ftcnet.plant.faults`).

        Parameters
        ----------
        fault : Fault
            The fault, one of :mod:`ftcnet.plant.faults`' types.

        Raises
        ------
        FaultError
            Unknown actuator, onset before the crane's clock, a hard-over voltage beyond
            the supply, or an overlap with a fault of the same group on the same
            actuator.
        """
        if not isinstance(fault, Fault):
            raise FaultError(f"fault must be one of ftcnet.plant.faults' types, got {fault!r}")
        name = type(fault).__name__
        if fault.actuator > self.n:
            raise FaultError(
                f"{name}.actuator must be in [1, {self.n}] (the crane has {self.n} winches), "
                f"got {fault.actuator!r}"
            )
        if fault.onset_s < self._t - TIME_TOL_S:
            raise FaultError(
                f"{name}.onset_s={fault.onset_s!r} s is before the crane's clock {self._t!r} s"
            )
        if (
            isinstance(fault, HardOver)
            and fault.voltage_v is not None
            and abs(fault.voltage_v) > self._supply
        ):
            raise FaultError(
                f"HardOver.voltage_v must be within +-{self._supply} V (the supply), "
                f"got {fault.voltage_v!r}"
            )
        for other in self._faults:
            if (
                other.actuator == fault.actuator
                and other.group == fault.group
                and fault.onset_s < other.end_or_inf_s
                and other.onset_s < fault.end_or_inf_s
            ):
                raise FaultError(
                    f"{name} on actuator {fault.actuator} from {fault.onset_s} s overlaps "
                    f"{other!r} (two {fault.group} faults cannot act at once)"
                )
        self._faults.append(fault)
        self._refresh_events()
        self._apply_config(self._t)

    def _refresh_events(self) -> None:
        times = set()
        for f in self._faults:
            times.add(f.onset_s)
            if f.end_s is not None:
                times.add(f.end_s)
        self._events = sorted(t for t in times if t > self._t + TIME_TOL_S)
        self._next_event = self._events[0] if self._events else math.inf

    def _config_at(self, t_s: float) -> _Config:
        phys = list(self._base)
        mech = [Mechanism.FREE] * self.n
        gain = [1.0] * self.n
        offset = [0.0] * self.n
        for f in self._faults:
            if not f.active(t_s):
                continue
            i = f.index
            if isinstance(f, ResistanceChange):
                phys[i] = dataclasses.replace(phys[i], resistance_ohm=f.resistance_ohm)
            elif isinstance(f, FrictionIncrease):
                phys[i] = dataclasses.replace(
                    phys[i],
                    viscous_nms_rad=phys[i].viscous_nms_rad * f.viscous_factor,
                    coulomb_nm=phys[i].coulomb_nm + f.coulomb_nm,
                )
            elif isinstance(f, LockInPlace):
                mech[i] = Mechanism.HELD
            elif isinstance(f, Float):
                mech[i] = Mechanism.FLOAT
            elif isinstance(f, LossOfEffectiveness):
                gain[i] = float(f.gamma)
            elif isinstance(f, HardOver):
                gain[i] = 0.0
                offset[i] = float(f.stuck_voltage_v(self._supply))
        for i in range(self.n):
            if self._sto[i]:
                # safe torque off: the contactor opens the motor circuit downstream of
                # the driver, whatever the driver does (a hard-over included)
                mech[i] = Mechanism.FLOAT_HELD if mech[i] == Mechanism.HELD else Mechanism.FLOAT
            if self._brake[i]:
                # the holding brake stops and holds the drum (an ideal brake: it holds
                # any torque the motor and the payload put on it)
                if mech[i] == Mechanism.FREE:
                    mech[i] = Mechanism.HELD
                elif mech[i] == Mechanism.FLOAT:
                    mech[i] = Mechanism.FLOAT_HELD
            if mech[i] in (Mechanism.FLOAT, Mechanism.FLOAT_HELD):
                gain[i] = 0.0  # the open driver (or contactor) delivers nothing
                offset[i] = 0.0
        return _Config(
            physics=tuple(phys),
            mechanism=tuple(mech),
            gain=gain,
            offset=offset,
            voltage_faulted=any(g != 1.0 for g in gain) or any(o != 0.0 for o in offset),
            coulomb=any(p.coulomb_nm > 0.0 for p in phys),
            coulomb_list=[p.coulomb_nm for p in phys],
            kt_drive_list=[
                0.0 if m in (Mechanism.FLOAT, Mechanism.FLOAT_HELD) else p.kt_nm_a
                for p, m in zip(phys, mech, strict=True)
            ],
            load_list=[p.load_torque_nm for p in phys],
        )

    def _apply_config(self, t_s: float) -> None:
        """Switch to the configuration at ``t_s``; apply onset effects."""
        new = self._config_at(t_s)
        old = self._cfg
        for i in range(self.n):
            was = Mechanism.FREE if old is None else old.mechanism[i]
            now = new.mechanism[i]
            held = (Mechanism.HELD, Mechanism.FLOAT_HELD)
            floating = (Mechanism.FLOAT, Mechanism.FLOAT_HELD)
            if now in held and was not in held:
                self._x[3 * i + 1] = 0.0  # the brake stops the drum
            if now in floating and was not in floating:
                self._x[3 * i] = 0.0  # the driver opens: no current
        self._cfg = new
        self._fast: tuple[float, tuple[int, ...], _Mats] | None = None
        self._mech = self._mechanisms()

    def _mechanisms(self, stuck: np.ndarray | None = None) -> tuple[int, ...]:
        assert self._cfg is not None
        out = []
        for i, m in enumerate(self._cfg.mechanism):
            hold = self._stop[i] != 0 or (stuck is not None and bool(stuck[i]))
            if hold and m == Mechanism.FREE:
                m = Mechanism.HELD
            elif hold and m == Mechanism.FLOAT:
                m = Mechanism.FLOAT_HELD
            out.append(int(m))
        return tuple(out)

    def _mats(self, h: float, mech: tuple[int, ...]) -> _Mats:
        fast = self._fast
        if fast is not None and fast[0] == h and fast[1] == mech:
            return fast[2]
        assert self._cfg is not None
        key = (h, self._cfg.physics, mech)
        mats = self._cache.get(key)
        if mats is None:
            if len(self._cache) >= _CACHE_MAX:
                self._cache.clear()
            mats = _Mats(self._cfg.physics, [Mechanism(m) for m in mech], h)
            self._cache[key] = mats
        self._fast = (h, mech, mats)
        return mats

    # ---------------------------------------------------------------- safety
    def set_safety(self, i: int, *, safe_torque_off: bool, brake: bool) -> None:
        """Set winch ``i``'s safety inputs (0-based), from the next step on.

        Parameters
        ----------
        i : int
            0-based winch index.
        safe_torque_off : bool
            Open the contactor between the driver and the motor: no current and no
            motor torque, whatever the driver applies (a hard-over included).
        brake : bool
            Engage the holding brake: the drum stops at once and holds (an ideal brake,
            as the lock-in-place fault's); released, the drum turns again.
        """
        if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < self.n:
            raise ParameterError(f"winch index must be an integer in [0, {self.n - 1}], got {i!r}")
        sto, brk = bool(safe_torque_off), bool(brake)
        if self._sto[i] == sto and self._brake[i] == brk:
            return
        self._sto[i] = sto
        self._brake[i] = brk
        self._apply_config(self._t)

    def safety(self, i: int) -> tuple[bool, bool]:
        """Winch ``i``'s safety inputs ``(safe_torque_off, brake)``.

        Parameters
        ----------
        i : int
            The 0-based winch index.

        Returns
        -------
        tuple[bool, bool]
            Whether the safe-torque-off contactor is open and whether the brake is engaged.
        """
        return self._sto[i], self._brake[i]

    # --------------------------------------------------------------- stepping
    def _check_inputs(
        self, t_s: float, dt_s: float, voltages_v: object
    ) -> tuple[float, float, np.ndarray]:
        t = _time("t_s", t_s)
        dt = _time("dt_s", dt_s)
        if dt <= 0.0:
            raise ParameterError(f"dt_s must be > 0 s, got {dt!r}")
        if abs(t - self._t) > CLOCK_TOL_S:
            raise PlantError(
                f"t_s={t!r} s does not continue the crane's clock ({self._t!r} s): "
                "steps must follow each other (call reset to start elsewhere)"
            )
        try:
            v = np.asarray(voltages_v, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ParameterError(
                f"voltages_v must be {self.n} finite numbers of V, got {voltages_v!r}"
            ) from exc
        if v.shape != (self.n,):
            raise ParameterError(
                f"voltages_v must have shape ({self.n},), got {v.shape} ({voltages_v!r})"
            )
        if not np.isfinite(v).all():
            bad = int(np.flatnonzero(~np.isfinite(v))[0])
            raise ParameterError(
                f"voltages_v[{bad}] must be a finite number of V, got {v[bad]!r} (t={t} s)"
            )
        return t, dt, v

    def step(self, t_s: float, dt_s: float, voltages_v: np.ndarray | Sequence[float]) -> None:
        """Advance from ``t_s`` by ``dt_s`` with the voltages held (zero-order hold).

        The commands saturate at the supply, then the active faults act on them. Fault
        onsets and ends inside the step split it at their times.

        Parameters
        ----------
        t_s : float
            Start of the step, s: the crane's clock (within 1 us).
        dt_s : float
            Step, s (> 0).
        voltages_v : np.ndarray | Sequence[float]
            ``(n,)`` commanded voltages, V (finite).
        """
        # the engine calls this 15 000 times a run: plain floats, no small-array ufuncs
        if (
            not isinstance(t_s, float)  # float or numpy.float64
            or not isinstance(dt_s, float)
            or not math.isfinite(t_s + dt_s)
        ):
            t_s, dt_s, _ = self._check_inputs(t_s, dt_s, np.zeros(self.n))
        if not dt_s > 0.0:
            raise ParameterError(f"dt_s must be > 0 s, got {dt_s!r}")
        if abs(t_s - self._t) > CLOCK_TOL_S:
            self._check_inputs(t_s, dt_s, np.zeros(self.n))
        vl = voltages_v.tolist() if isinstance(voltages_v, np.ndarray) else list(voltages_v)
        if len(vl) != self.n:
            self._check_inputs(t_s, dt_s, voltages_v)
        s = self._supply
        ns = -s
        try:
            for i, v in enumerate(vl):
                if ns <= v <= s:
                    continue
                if v > s:
                    vl[i] = s
                elif v < ns:
                    vl[i] = ns
                else:  # NaN
                    self._check_inputs(t_s, dt_s, voltages_v)
        except TypeError:  # not numbers
            self._check_inputs(t_s, dt_s, voltages_v)
            raise
        t = t_s
        t_end = t + dt_s
        while True:
            if self._next_event <= t + TIME_TOL_S:
                self._pass_events(t)
            if self._next_event < t_end - TIME_TOL_S:
                sub_end = self._next_event
                self._advance(sub_end - t, vl)
                t = sub_end
                continue
            # the whole step unsplit: dt_s itself (t_end - t may differ in the last bit
            # and would miss the cached matrices)
            self._advance(dt_s if t == t_s else t_end - t, vl)
            break
        self._t = t_end

    def _pass_events(self, t: float) -> None:
        while self._events and self._events[0] <= t + TIME_TOL_S:
            self._events.pop(0)
        self._next_event = self._events[0] if self._events else math.inf
        self._apply_config(t)

    def _advance(self, h: float, v: list[float]) -> None:
        cfg = self._cfg
        assert cfg is not None
        n = self.n
        if cfg.voltage_faulted:
            g, o = cfg.gain, cfg.offset
            u = [v[i] * g[i] + o[i] for i in range(n)]
        else:
            u = v
        if self._any_stop:
            self._release_stops()
        z = self._z
        xs = self._slices[0]
        # one element at a time: a slice assignment converts the list to an array first
        k = 3 * n  # us.start (an int, not the slice's attribute: native when compiled)
        for ui in u:
            z[k] = ui
            k += 1
        if cfg.coulomb:
            self._advance_coulomb(h)
        else:
            z[xs] = self._mats(h, self._mech).g.dot(z)
        self._applied = list(u)
        lo, hi = self._theta_min, self._theta_max
        # the new angles as Python floats for the stop check (no small-array ufuncs)
        xl = self._x.tolist()
        k = 2
        for i in range(n):
            th = xl[k]
            if th > hi[i] or th < lo[i]:
                self._clamp_stops()
                break
            k += 3

    def _drive_torque(self) -> np.ndarray:
        """Torque on each drum at standstill (motor plus payload), N m at the motor."""
        cfg = self._cfg
        assert cfg is not None
        return np.array(cfg.kt_drive_list) * self._x[0::3] + np.array(cfg.load_list)

    def _release_stops(self) -> None:
        torque = self._drive_torque()
        for i in range(self.n):
            if (self._stop[i] > 0 and torque[i] < 0.0) or (self._stop[i] < 0 and torque[i] > 0.0):
                self._stop[i] = 0
        self._stops_changed()

    def _clamp_stops(self) -> None:
        th = self._x[2::3]
        for i in range(self.n):
            if th[i] > self._theta_max[i]:
                self._x[3 * i + 2] = self._theta_max[i]
                self._x[3 * i + 1] = 0.0
                self._stop[i] = 1
            elif th[i] < self._theta_min[i]:
                self._x[3 * i + 2] = self._theta_min[i]
                self._x[3 * i + 1] = 0.0
                self._stop[i] = -1
        self._stops_changed()

    def _stops_changed(self) -> None:
        self._any_stop = bool(self._stop.any())
        self._mech = self._mechanisms()

    def _advance_coulomb(self, h: float) -> None:
        """Substeps with the dry-friction torque as a constant input in each.

        Moving: ``-Fc sign(w)``. At rest: held while ``|Kt i + tau_load| <= Fc``, else
        ``-Fc sign(Kt i + tau_load)``. A speed that would change sign stops at zero.
        """
        cfg = self._cfg
        assert cfg is not None
        n = self.n
        nsub = max(1, math.ceil(h / self.params.coulomb_substep_s - 1e-9))
        hs = h / nsub
        fc, kt, load = cfg.coulomb_list, cfg.kt_drive_list, cfg.load_list
        x, z = self._x, self._z
        for _ in range(nsub):
            xl = x.tolist()
            stuck = [False] * n
            direction = [0.0] * n
            correction = [0.0] * n
            for i in range(n):
                if fc[i] == 0.0:
                    continue
                w = xl[3 * i + 1]
                if w != 0.0:
                    d = 1.0 if w > 0.0 else -1.0
                else:
                    drive = kt[i] * xl[3 * i] + load[i]
                    if abs(drive) <= fc[i]:
                        stuck[i] = True
                        continue
                    d = 1.0 if drive > 0.0 else -1.0
                direction[i] = d
                correction[i] = -fc[i] * d
            mech = self._mechanisms(np.array(stuck)) if any(stuck) else self._mech
            m = self._mats(hs, mech)
            new = m.g @ z + m.bt @ np.array(correction)
            x[:] = new
            for i, w in enumerate(new[1 : 3 * n : 3].tolist()):
                if w * direction[i] < 0.0:  # friction cannot reverse the motion
                    x[3 * i + 1] = 0.0

    # ------------------------------------------------------------------ batch
    def simulate(
        self, t_s: float, dt_s: float, voltages_v: np.ndarray
    ) -> CraneTrajectory:
        """Advance ``len(voltages_v)`` steps of ``dt_s`` at once; return every state.

        The same result as calling :meth:`step` for each row (to rounding), computed in
        blocks (:func:`ftcnet.plant.discretization.propagate`) between fault events.
        Steps with Coulomb friction, at an end stop, or split by a fault event are
        taken one at a time.

        Parameters
        ----------
        t_s : float
            Start time, s (the crane's clock).
        dt_s : float
            Step, s (> 0).
        voltages_v : np.ndarray
            ``(steps, n)`` commands, V: row ``k`` is held over step ``k``.
        """
        volts = np.asarray(voltages_v, dtype=float)
        if volts.ndim != 2 or volts.shape[1] != self.n:
            raise ParameterError(
                f"voltages_v must have shape (steps, {self.n}), got {volts.shape}"
            )
        t0, dt, _ = self._check_inputs(t_s, dt_s, np.zeros(self.n))
        if not np.isfinite(volts).all():
            row, col = np.argwhere(~np.isfinite(volts))[0]
            raise ParameterError(
                f"voltages_v[{row}, {col}] must be a finite number of V, got {volts[row, col]!r}"
            )
        steps = volts.shape[0]
        s = self._supply
        sat = np.clip(volts, -s, s)
        states = np.empty((steps, 3 * self.n))
        applied = np.empty((steps, self.n))
        k = 0
        while k < steps:
            t = t0 + k * dt
            self._t = t
            if self._next_event <= t + TIME_TOL_S:
                self._pass_events(t)
            cfg = self._cfg
            assert cfg is not None
            seg = steps - k
            if self._next_event < math.inf:
                seg = min(seg, math.floor((self._next_event - t) / dt + TIME_TOL_S))
            if seg <= 1 or cfg.coulomb or self._any_stop:
                self.step(t, dt, sat[k])
                states[k] = self._x
                applied[k] = self._applied
                k += 1
                continue
            u = sat[k : k + seg]
            if cfg.voltage_faulted:
                u = u * np.array(cfg.gain) + np.array(cfg.offset)
            mats = self._mats(dt, self._mech)
            block = states[k : k + seg]  # a view: written in place
            for i, prop in enumerate(mats.propagators()):
                block[:, 3 * i : 3 * i + 3] = propagate(prop, self._x[3 * i : 3 * i + 3], u[:, i])
            th = block[:, 2::3]
            out = (th > np.array(self._theta_max)) | (th < np.array(self._theta_min))
            if out.any():
                first = int(np.flatnonzero(out.any(axis=1))[0])
                if first == 0:
                    self.step(t, dt, sat[k])
                    states[k] = self._x
                    applied[k] = self._applied
                    k += 1
                    continue
                seg = first
                block = block[:seg]
                u = u[:seg]
            applied[k : k + seg] = u
            self._x[:] = block[-1]
            self._applied = u[-1].tolist()
            k += seg
        self._t = t0 + steps * dt
        rope = np.array(self._rope_mm)
        return CraneTrajectory(
            t_s=t0 + dt * np.arange(1, steps + 1),
            length_mm=states[:, 2::3] * rope,
            speed_mm_s=states[:, 1::3] * rope,
            current_a=states[:, 0::3].copy(),
            motor_angle_rad=states[:, 2::3].copy(),
            applied_v=applied,
        )
