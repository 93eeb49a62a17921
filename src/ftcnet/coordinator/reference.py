"""Reference generation: steps, ramps, square waves and tables of points.

A :class:`ReferenceProfile` is a piecewise-linear function of time given by knots
(t_k, r_k), held constant before the first knot and after the last. A step is two knots
at the same time (the profile is right-continuous: at the step time it already has the
new value); a ramp is two knots at different times. Every generator below builds the
knots once; evaluation in the control loop (:meth:`ReferenceProfile.value_mm`) walks a
cursor forward, so a monotone sequence of calls costs O(1) each.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftcnet.checks import require_finite, require_nonnegative, require_positive
from ftcnet.errors import ParameterError

__all__ = ["ReferenceProfile"]


class ReferenceProfile:
    """A reference rope length r(t), mm, as a piecewise-linear function of time, s.

    Parameters
    ----------
    times_s : Sequence[float]
        Knot times, s, non-decreasing; a time may appear twice (a step), not three
        times.
    values_mm : Sequence[float]
        Knot values, mm, one per time.
    name : str
        A label for reports (``"steps"``, ``"square"``, ...).

    Examples
    --------
    >>> r = ReferenceProfile.steps(500.0, [(5.0, 800.0), (60.0, 400.0)])
    >>> r.value_mm(4.99), r.value_mm(5.0)
    (500.0, 800.0)
    """

    __slots__ = ("_i", "_n", "_t", "_v", "name")

    def __init__(
        self, times_s: Sequence[float], values_mm: Sequence[float], *, name: str = "table"
    ) -> None:
        t = [require_finite(f"times_s[{i}]", x, "s") for i, x in enumerate(times_s)]
        v = [require_finite(f"values_mm[{i}]", x, "mm") for i, x in enumerate(values_mm)]
        if not t:
            raise ParameterError("times_s must hold at least one knot, got none")
        if len(t) != len(v):
            raise ParameterError(
                f"values_mm must have one value per time, got {len(v)} values for "
                f"{len(t)} times"
            )
        for i in range(1, len(t)):
            if t[i] < t[i - 1]:
                raise ParameterError(
                    f"times_s must be non-decreasing, got times_s[{i}]={t[i]!r} < "
                    f"times_s[{i - 1}]={t[i - 1]!r}"
                )
            if i >= 2 and t[i] == t[i - 2]:
                raise ParameterError(
                    f"times_s may repeat a time at most twice (a step), got {t[i]!r} "
                    "three times"
                )
        self._t = t
        self._v = v
        self._n = len(t)
        self._i = 0
        self.name = str(name)

    # ----------------------------------------------------------------- generators
    @classmethod
    def constant(cls, level_mm: float) -> ReferenceProfile:
        """A constant reference.

        Parameters
        ----------
        level_mm : float
            The level, mm.

        Returns
        -------
        ReferenceProfile
            The profile.
        """
        return cls([0.0], [level_mm], name="constant")

    @classmethod
    def steps(
        cls,
        initial_mm: float,
        steps: Sequence[tuple[float, float]],
        *,
        max_rate_mm_s: float | None = None,
    ) -> ReferenceProfile:
        """Steps from ``initial_mm`` to each ``(t_s, level_mm)`` in turn.

        Parameters
        ----------
        initial_mm : float
            The level before the first step, mm.
        steps : Sequence[tuple[float, float]]
            ``(t_s, level_mm)`` pairs with strictly increasing times.
        max_rate_mm_s : float | None
            If given, each step becomes a ramp at this rate (mm/s) starting at the step
            time; a step that comes before the previous ramp is done starts from where
            that ramp got to.
        """
        initial = require_finite("initial_mm", initial_mm, "mm")
        rate = None
        if max_rate_mm_s is not None:
            rate = require_positive("max_rate_mm_s", max_rate_mm_s, "mm/s")
        ts: list[float] = [0.0]
        vs: list[float] = [initial]
        prev_t = -math.inf
        for i, pair in enumerate(steps):
            if len(pair) != 2:
                raise ParameterError(f"steps[{i}] must be a (t_s, level_mm) pair, got {pair!r}")
            t_i = require_nonnegative(f"steps[{i}].t_s", pair[0], "s")
            level = require_finite(f"steps[{i}].level_mm", pair[1], "mm")
            if t_i <= prev_t:
                raise ParameterError(
                    f"steps[{i}].t_s must be > the previous step's time {prev_t!r} s, "
                    f"got {t_i!r}"
                )
            prev_t = t_i
            # Value where the profile built so far is at t_i; drop knots after t_i.
            cur = _interp_lists(ts, vs, t_i)
            while len(ts) > 1 and ts[-1] > t_i:
                ts.pop()
                vs.pop()
            if ts[-1] != t_i or vs[-1] != cur:
                ts.append(t_i)
                vs.append(cur)
            if rate is None:
                ts.append(t_i)
                vs.append(level)
            else:
                ts.append(t_i + abs(level - cur) / rate)
                vs.append(level)
        return cls(ts, vs, name="steps")

    @classmethod
    def ramp(
        cls, start_mm: float, end_mm: float, start_s: float, duration_s: float
    ) -> ReferenceProfile:
        """Hold ``start_mm``, ramp linearly to ``end_mm`` over ``duration_s``, hold.

        Parameters
        ----------
        start_mm : float
            The level before the ramp, mm, finite.
        end_mm : float
            The level after it, mm, finite.
        start_s : float
            When the ramp starts, s, >= 0.
        duration_s : float
            How long it lasts, s, > 0.

        Returns
        -------
        ReferenceProfile
            The profile.

        Raises
        ------
        ParameterError
            An argument out of its range.
        """
        a = require_finite("start_mm", start_mm, "mm")
        b = require_finite("end_mm", end_mm, "mm")
        t0 = require_nonnegative("start_s", start_s, "s")
        d = require_positive("duration_s", duration_s, "s")
        return cls([t0, t0 + d], [a, b], name="ramp")

    @classmethod
    def square(
        cls,
        low_mm: float,
        high_mm: float,
        period_s: float,
        duration_s: float,
        *,
        start_s: float = 0.0,
        duty: float = 0.5,
        first: str = "high",
        max_rate_mm_s: float | None = None,
    ) -> ReferenceProfile:
        """A square wave between ``low_mm`` and ``high_mm``.

        The reference is ``low_mm`` until ``start_s``. With ``first="high"`` each period
        then starts with ``duty * period_s`` at ``high_mm`` followed by the rest at
        ``low_mm``; with ``first="low"`` the low part comes first. Edges stop at
        ``duration_s`` (after which the last level is held). With ``max_rate_mm_s`` the
        edges are ramps at that rate starting at the edge times.

        Parameters
        ----------
        low_mm : float
            The low level, mm, finite.
        high_mm : float
            The high level, mm, finite.
        period_s : float
            The period, s, > 0.
        duration_s : float
            When the edges stop, s, > 0 (at most 200 000 edges).
        start_s : float, optional
            When the first period starts, s, >= 0 (default 0.0).
        duty : float, optional
            The fraction of a period at the first level, in (0, 1) (default 0.5).
        first : str, optional
            ``"high"`` (the default) or ``"low"``: the level each period starts with.
        max_rate_mm_s : float | None, optional
            The edges' ramp rate, mm/s; None (the default): steps.

        Returns
        -------
        ReferenceProfile
            The profile.

        Raises
        ------
        ParameterError
            An argument out of its range, or too many edges.
        """
        low = require_finite("low_mm", low_mm, "mm")
        high = require_finite("high_mm", high_mm, "mm")
        period = require_positive("period_s", period_s, "s")
        duration = require_positive("duration_s", duration_s, "s")
        t0 = require_nonnegative("start_s", start_s, "s")
        d = require_finite("duty", duty)
        if not 0.0 < d < 1.0:
            raise ParameterError(f"duty must be in (0, 1), got {d!r}")
        n_edges = 2 * math.ceil((duration - t0) / period) if duration > t0 else 0
        if n_edges > 200_000:
            raise ParameterError(
                f"square wave has too many edges ({n_edges}); raise period_s={period!r} s "
                f"or shorten duration_s={duration!r} s"
            )
        if first not in ("high", "low"):
            raise ParameterError(f"first must be 'high' or 'low', got {first!r}")
        a_lvl, b_lvl, a_len = (high, low, d) if first == "high" else (low, high, 1.0 - d)
        pairs: list[tuple[float, float]] = []
        k = 0
        while True:
            t_a = t0 + k * period
            if t_a >= duration:
                break
            if k > 0 or a_lvl != low:
                pairs.append((t_a, a_lvl))
            t_b = t_a + a_len * period
            if t_b >= duration:
                break
            pairs.append((t_b, b_lvl))
            k += 1
        prof = cls.steps(low, pairs, max_rate_mm_s=max_rate_mm_s)
        prof.name = "square"
        return prof

    @classmethod
    def table(
        cls, points: Sequence[tuple[float, float]], *, interpolation: str = "linear"
    ) -> ReferenceProfile:
        """A table of ``(t_s, level_mm)`` points.

        ``interpolation="linear"`` joins the points by straight lines;
        ``"previous"`` holds each point's level until the next point (steps).

        Parameters
        ----------
        points : Sequence[tuple[float, float]]
            ``(t_s, level_mm)`` pairs, at least one (increasing times for ``"previous"``).
        interpolation : str, optional
            ``"linear"`` (the default) or ``"previous"``.

        Returns
        -------
        ReferenceProfile
            The profile.

        Raises
        ------
        ParameterError
            A bad interpolation, no points, a point not a pair, or times not increasing.
        """
        if interpolation not in ("linear", "previous"):
            raise ParameterError(
                f"interpolation must be 'linear' or 'previous', got {interpolation!r}"
            )
        pts = [tuple(p) for p in points]
        if not pts:
            raise ParameterError("points must hold at least one (t_s, level_mm) pair")
        for i, p in enumerate(pts):
            if len(p) != 2:
                raise ParameterError(f"points[{i}] must be a (t_s, level_mm) pair, got {p!r}")
        if interpolation == "linear":
            return cls([p[0] for p in pts], [p[1] for p in pts], name="table")
        ts: list[float] = []
        vs: list[float] = []
        for i, (t_i, v_i) in enumerate(pts):
            if ts and not t_i > ts[-1]:
                raise ParameterError(
                    f"points[{i}].t_s must be > the previous point's time {ts[-1]!r} s "
                    f"for interpolation 'previous', got {t_i!r}"
                )
            if vs:
                ts.append(t_i)
                vs.append(vs[-1])
            ts.append(t_i)
            vs.append(v_i)
        return cls(ts, vs, name="table")

    @classmethod
    def from_spec(
        cls, spec: Mapping[str, Any] | Any, duration_s: float, where: str = "reference"
    ) -> ReferenceProfile:
        """Build a profile from a scenario's ``[reference]`` table.

        ``spec`` is a mapping or an object with the attributes of
        ``ftcnet.sim.scenario.ReferenceSpec`` (a pydantic model is dumped first):

        - ``kind="steps"``: ``points = [[t_s, length_mm], ...]``; the reference jumps to
          each length at its time and holds it (ramps at ``rate_mm_s`` if > 0); before
          the first point it is the first point's length.
        - ``kind="ramps"`` or ``"table"``: the points joined linearly.
        - ``kind="square"``: between ``low_mm`` and ``high_mm`` with ``period_s``,
          starting with the low half-period at ``start_s``, edges ramped at
          ``rate_mm_s`` (0 = steps), up to ``duration_s``.

        Unknown kinds or keys raise :class:`ftcnet.errors.ParameterError` naming
        ``where``.

        Parameters
        ----------
        spec : Mapping[str, Any] | Any
            The table, or a ``ReferenceSpec``.
        duration_s : float
            The scenario's duration, s, > 0 (where a square wave's edges stop).
        where : str, optional
            What the table is, for the messages (default ``"reference"``).

        Returns
        -------
        ReferenceProfile
            The profile, named for its kind.
        """
        if hasattr(spec, "model_dump"):
            spec = spec.model_dump()
        params = dict(spec)
        kind = str(params.pop("kind", "steps"))
        known = {"points", "low_mm", "high_mm", "period_s", "start_s", "rate_mm_s"}
        unknown = set(params) - known
        if unknown:
            raise ParameterError(
                f"{where}: unknown key(s) {sorted(unknown)}; allowed: {sorted(known)}"
            )
        rate = params.get("rate_mm_s") or None
        try:
            dur = require_positive("duration_s", duration_s, "s")
            if kind in ("steps", "ramps", "table"):
                pts = [tuple(p) for p in params.get("points") or []]
                if not pts:
                    raise ParameterError(f"a {kind} reference needs at least one point")
                if kind == "steps":
                    prof = cls.steps(pts[0][1], pts, max_rate_mm_s=rate)
                else:
                    prof = cls.table(pts)
                prof.name = kind
                return prof
            if kind == "square":
                prof = cls.square(
                    params.get("low_mm", 400.0),
                    params.get("high_mm", 800.0),
                    params.get("period_s", 60.0),
                    dur,
                    start_s=params.get("start_s", 0.0),
                    first="low",
                    max_rate_mm_s=rate,
                )
                return prof
        except ParameterError as exc:
            raise ParameterError(f"{exc} ({where})") from None
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"{where}: {exc}") from None
        raise ParameterError(
            f"{where}.kind must be one of ['ramps', 'square', 'steps', 'table'], got {kind!r}"
        )

    # ----------------------------------------------------------------- evaluation
    @property
    def knots(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The knot times (s) and values (mm) as arrays (copies)."""
        return np.array(self._t, dtype=float), np.array(self._v, dtype=float)

    @property
    def segment(self) -> int:
        """The index of the knot that begins the segment of the last :meth:`value_mm`
        (the reference's current piece: a ramp, a hold)."""
        return self._i

    @property
    def start_mm(self) -> float:
        """The value before the first knot, mm."""
        return self._v[0]

    def value_mm(self, t_s: float) -> float:
        """r(t) in mm; O(1) for non-decreasing successive ``t_s``.

        Parameters
        ----------
        t_s : float
            The time, s.

        Returns
        -------
        float
            The reference, mm (the first level before the first point, the last after).
        """
        t = self._t
        i = self._i
        if t_s < t[i]:
            i = max(bisect.bisect_right(t, t_s) - 1, 0)
        n1 = self._n - 1
        while i < n1 and t_s >= t[i + 1]:
            i += 1
        self._i = i
        if i == n1 or t_s <= t[i]:
            return self._v[i]
        v0 = self._v[i]
        return v0 + (self._v[i + 1] - v0) * (t_s - t[i]) / (t[i + 1] - t[i])

    def time_at_mm(self, t_s: float, level_mm: float) -> float:
        """The latest time ``tau <= t_s`` at which the profile stood at ``level_mm``,
        looked for back over the monotone stretch of r that ends at ``t_s``.

        The stretch ends going back where r moved the other way or jumped (a step):
        the profile is not rewound past a reversal, or into a step. If the level lies
        beyond the stretch, its nearest end is returned: the latest time of the
        stretch's value closest to the level (the end of a hold, not its start).

        Parameters
        ----------
        t_s : float
            The time to look back from, s.
        level_mm : float
            The value sought, mm.

        Returns
        -------
        float
            ``tau``, s, with ``tau <= t_s``; ``t_s`` itself when r(t_s) is the level or
            moves away from it going back.

        Examples
        --------
        >>> r = ReferenceProfile.ramp(300.0, 900.0, 0.0, 10.0)  # 60 mm/s
        >>> r.time_at_mm(8.0, 600.0), r.time_at_mm(8.0, 100.0)
        (5.0, 0.0)
        """
        return self._walk_to(t_s, level_mm, ahead=False)

    def time_ahead_mm(self, t_s: float, level_mm: float) -> float:
        """The earliest time ``tau >= t_s`` at which the profile stands at ``level_mm``,
        looked for ahead over the monotone stretch of r that starts at ``t_s``.

        The mirror of :meth:`time_at_mm`: the stretch ends where r turns or jumps (a
        step). If the level lies beyond it, the stretch's nearest end is returned (the
        start of a hold, not its end).

        Parameters
        ----------
        t_s : float
            The time to look ahead from, s.
        level_mm : float
            The value sought, mm.

        Returns
        -------
        float
            ``tau``, s, with ``tau >= t_s``; ``t_s`` itself when r(t_s) is the level or
            moves away from it.

        Examples
        --------
        >>> r = ReferenceProfile.ramp(300.0, 900.0, 0.0, 10.0)  # 60 mm/s
        >>> r.time_ahead_mm(2.0, 600.0), r.time_ahead_mm(2.0, 950.0)
        (5.0, 10.0)
        """
        return self._walk_to(t_s, level_mm, ahead=True)

    def _walk_to(self, t_s: float, level_mm: float, *, ahead: bool) -> float:
        """:meth:`time_at_mm` (``ahead=False``) and :meth:`time_ahead_mm`: walk the
        knots from ``t_s`` one way until the level, a reversal or a step."""
        t = self._t
        v = self._v
        vc = self.value_mm(t_s)
        if not (math.isfinite(level_mm) and math.isfinite(t_s)) or level_mm == vc:
            return t_s
        e = 1.0 if level_mm > vc else -1.0  # r must move by e (times a length) to it
        tc = best = t_s
        k = bisect.bisect_right(t, t_s)  # the first knot after t_s
        step = 1
        if not ahead:
            k -= 1  # the last knot at or before t_s (-1 before the first: r constant)
            step = -1
        n = self._n
        while 0 <= k < n:
            tk = t[k]
            vk = v[k]
            if tk != tc:
                if vk != vc:  # a ramp between tc and tk; a hold keeps best nearest t_s
                    if (vk - vc) * e < 0.0:
                        break  # the profile moves the other way
                    if (vk - level_mm) * e >= 0.0:  # the level lies on this piece:
                        # interpolated from its earlier end either way
                        if ahead:
                            return tc + (tk - tc) * (level_mm - vc) / (vk - vc)
                        return tk + (tc - tk) * (level_mm - vk) / (vc - vk)
                    best = tk
                tc = tk
                vc = vk
            elif vk != vc:
                break  # a step at tc: never walked into or across it
            k += step
        return best

    def rate_mm_s(self, t_s: float) -> float:
        """dr/dt at ``t_s`` (right derivative), mm/s; 0 on holds and at steps.

        Parameters
        ----------
        t_s : float
            The time, s.

        Returns
        -------
        float
            The slope, mm/s.
        """
        t = self._t
        i = max(bisect.bisect_right(t, t_s) - 1, 0)
        if i >= self._n - 1 or t_s < t[0]:
            return 0.0
        return (self._v[i + 1] - self._v[i]) / (t[i + 1] - t[i])

    def sample_mm(self, t_s: ArrayLike) -> NDArray[np.float64]:
        """r(t) at many times at once, mm (vectorised, same values as value_mm).

        Parameters
        ----------
        t_s : ArrayLike
            The times, s.

        Returns
        -------
        NDArray[np.float64]
            The reference at each time, mm, of the shape of ``t_s``.
        """
        ts = np.asarray(t_s, dtype=float)
        t = np.asarray(self._t)
        v = np.asarray(self._v)
        idx = np.searchsorted(t, ts, side="right") - 1
        out = np.empty_like(ts)
        before = idx < 0
        after = idx >= self._n - 1
        mid = ~(before | after)
        out[before] = v[0]
        out[after] = v[-1]
        j = idx[mid]
        out[mid] = v[j] + (v[j + 1] - v[j]) * (ts[mid] - t[j]) / (t[j + 1] - t[j])
        return out

    def __repr__(self) -> str:
        return f"ReferenceProfile(name={self.name!r}, knots={self._n})"


def _interp_lists(ts: list[float], vs: list[float], x: float) -> float:
    """Right-continuous piecewise-linear interpolation on knot lists."""
    i = bisect.bisect_right(ts, x) - 1
    if i < 0:
        return vs[0]
    if i >= len(ts) - 1:
        return vs[-1]
    return vs[i] + (vs[i + 1] - vs[i]) * (x - ts[i]) / (ts[i + 1] - ts[i])
