"""Campaign specs: a base scenario, cases, axes, random draws; expanded to a plan of runs.

A campaign spec is one TOML file: a base scenario, top-level ``set``, ``axes``, ``vars``,
``draws``, ``derive``, ``require`` and ``count`` tables, and named ``[[cases]]`` that
inherit them and add their own (the format, an example and its reasons:
docs/design.md §14.2). :func:`load_campaign` / :func:`parse_campaign` read one into a
:class:`CampaignSpec` (its :class:`Case` and :class:`Axis` items);
:meth:`CampaignSpec.plan` expands it into :class:`PlannedRun` items, one per point of a
case's axes and replicate ``r < count``, each with its scenario table, its
:func:`run_key` and its own random stream (common random numbers over the axes).
Every run's scenario is validated (:meth:`ftcnet.sim.scenario.Scenario.from_mapping`)
while the plan is built: a bad spec or axis raises :class:`CampaignError` naming it,
before anything runs. :func:`shipped_campaigns`, :func:`resolve_campaign_path`,
:func:`set_path` and :func:`plan_summary` serve the command line.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
import tomllib
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ftcnet import __version__
from ftcnet.campaign.expressions import Expression, ExpressionError
from ftcnet.errors import InputError, ScenarioError
from ftcnet.sim.scenario import Scenario, resolve_scenario_path, resolve_shipped, shipped

__all__ = [
    "CampaignError",
    "CampaignSpec",
    "Case",
    "PlannedRun",
    "load_campaign",
    "plan_summary",
    "resolve_campaign_path",
    "run_key",
    "set_path",
    "shipped_campaigns",
]

#: Keys of a distribution table in ``draws`` and ``vars``.
DISTRIBUTIONS = ("uniform", "loguniform", "integers", "choice")
#: Keys of a generated axis (instead of a list).
AXIS_GENERATORS = ("integers", "linspace")
#: How often a replicate is redrawn before a ``require`` is declared unsatisfiable.
MAX_TRIES = 1000
_TOP_KEYS = frozenset(
    {"name", "description", "scenario", "seed", "baselines", "cases",
     "set", "axes", "vars", "draws", "derive", "require", "count"}
)
_CASE_KEYS = frozenset({"name", "set", "axes", "vars", "draws", "derive", "require", "count"})
_INDEX = re.compile(r"\[(\d+)\]")


class CampaignError(InputError):
    """A campaign spec is invalid: an unknown key, a bad axis or draw, a bad run."""


#: A scenario key path: names and list indices (``faults.0.onset_s``).
KeyPath = tuple[str | int, ...]


def _parse_path(text: str, where: str) -> KeyPath:
    key = _INDEX.sub(r".\1", text.strip())
    parts = [p.strip() for p in key.split(".")]
    if not key or any(p == "" for p in parts):
        raise CampaignError(f"{where}: {text!r}: must be names separated by dots")
    return tuple(int(p) if p.isdigit() else p for p in parts)


def _path_text(path: KeyPath) -> str:
    return ".".join(str(p) for p in path)


def set_path(table: dict[str, Any], path: KeyPath, value: Any, where: str) -> None:
    """Set ``value`` at ``path`` in ``table`` (in place), creating tables on the way.

    A list index may be one past the end (the item is appended); a missing table key
    is created.

    Parameters
    ----------
    table : dict[str, Any]
        The scenario table.
    path : KeyPath
        The keys and list indices to the value.
    value : Any
        The value to set.
    where : str
        Where the path comes from, for the message.
    """
    node: Any = table
    for depth, part in enumerate(path):
        last = depth == len(path) - 1
        nxt = None if last else path[depth + 1]
        here = _path_text(path[: depth + 1])
        if isinstance(part, int):
            if not isinstance(node, list):
                raise CampaignError(f"{where}: {here}: {_path_text(path[:depth])} is not a list")
            if part > len(node):
                raise CampaignError(
                    f"{where}: {here}: no such list item (the list has {len(node)}; an "
                    "index may be at most one past the end)"
                )
            if part == len(node):
                node.append(value if last else ([] if isinstance(nxt, int) else {}))
        else:
            if not isinstance(node, dict):
                raise CampaignError(f"{where}: {here}: {_path_text(path[:depth])} is not a table")
            if last:
                node[part] = copy.deepcopy(value)
                return
            if part not in node:
                node[part] = [] if isinstance(nxt, int) else {}
        if last:
            node[part] = copy.deepcopy(value)
            return
        node = node[part]


def _is_distribution(v: Any) -> bool:
    return isinstance(v, dict) and any(k in v for k in DISTRIBUTIONS)


def _flatten(
    table: Any, where: str, leaf: Any, prefix: KeyPath = ()
) -> list[tuple[KeyPath, Any]]:
    """(path, value) pairs of a spec table whose nested tables name paths.

    ``leaf(value)`` says whether a table value is a value (a distribution, an axis
    generator) rather than more path.
    """
    if not isinstance(table, dict):
        raise CampaignError(f"{where}: must be a table, got {table!r}")
    out: list[tuple[KeyPath, Any]] = []
    for k, v in table.items():
        path = (*prefix, *_parse_path(k, where))
        if isinstance(v, dict) and not leaf(v):
            out += _flatten(v, where, leaf, path)
        else:
            out.append((path, v))
    return out


# ---------------------------------------------------------------------------------------
# Distributions and axes


def _pair(v: Any, where: str, integer: bool = False) -> tuple[float, float]:
    if (
        not isinstance(v, list) or len(v) != 2
        or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
        or not all(math.isfinite(x) for x in v)
    ):
        raise CampaignError(f"{where}: must be [low, high] (two finite numbers), got {v!r}")
    lo, hi = v
    if integer and not all(isinstance(x, int) for x in v):
        raise CampaignError(f"{where}: must be [low, high] integers, got {v!r}")
    if hi < lo:
        raise CampaignError(f"{where}: high must be >= low, got {v!r}")
    return lo, hi


def _check_distribution(d: Any, where: str) -> None:
    """Check a draw (recursively: choice options may hold distributions)."""
    if isinstance(d, list):
        for i, x in enumerate(d):
            _check_distribution(x, f"{where}[{i}]")
        return
    if not isinstance(d, dict):
        return
    if not _is_distribution(d):
        for k, v in d.items():
            _check_distribution(v, f"{where}.{k}")
        return
    kinds = [k for k in DISTRIBUTIONS if k in d]
    extra = set(d) - {*DISTRIBUTIONS, "weights"}
    if len(kinds) != 1 or extra:
        raise CampaignError(
            f"{where}: a draw has exactly one of {', '.join(DISTRIBUTIONS)} (and weights "
            f"with choice), got keys {sorted(d)}"
        )
    kind = kinds[0]
    if "weights" in d and kind != "choice":
        raise CampaignError(f"{where}: weights apply to choice only")
    if kind == "choice":
        opts = d["choice"]
        if not isinstance(opts, list) or not opts:
            raise CampaignError(f"{where}.choice: must be a non-empty list, got {opts!r}")
        if "weights" in d:
            w = d["weights"]
            if (
                not isinstance(w, list) or len(w) != len(opts)
                or not all(isinstance(x, (int, float)) and x >= 0 for x in w) or sum(w) <= 0
            ):
                raise CampaignError(
                    f"{where}.weights: must be {len(opts)} numbers >= 0 with a positive sum, "
                    f"got {w!r}"
                )
        for i, o in enumerate(opts):
            _check_distribution(o, f"{where}.choice[{i}]")
    elif kind == "loguniform":
        lo, _ = _pair(d[kind], f"{where}.{kind}")
        if lo <= 0:
            raise CampaignError(f"{where}.loguniform: low must be > 0, got {d[kind]!r}")
    else:
        _pair(d[kind], f"{where}.{kind}", integer=kind == "integers")


def _draw(d: Any, rng: np.random.Generator) -> Any:
    """A value of a draw: constants as they are, distributions sampled, recursively."""
    if isinstance(d, list):
        return [_draw(x, rng) for x in d]
    if not isinstance(d, dict):
        return d
    if not _is_distribution(d):
        return {k: _draw(v, rng) for k, v in d.items()}
    if "uniform" in d:
        lo, hi = d["uniform"]
        return float(rng.uniform(lo, hi))
    if "loguniform" in d:
        lo, hi = d["loguniform"]
        return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
    if "integers" in d:
        lo, hi = d["integers"]
        return int(rng.integers(lo, hi, endpoint=True))
    opts = d["choice"]
    w = d.get("weights")
    p = None if w is None else np.asarray(w, dtype=float) / float(sum(w))
    return _draw(copy.deepcopy(opts[int(rng.choice(len(opts), p=p))]), rng)


def _axis_values(v: Any, where: str) -> list[Any]:
    if isinstance(v, list):
        if not v:
            raise CampaignError(f"{where}: an axis must have at least one value, got []")
        return v
    if isinstance(v, dict) and set(v) <= set(AXIS_GENERATORS) and len(v) == 1:
        if "integers" in v:
            lo, hi = _pair(v["integers"], f"{where}.integers", integer=True)
            return list(range(int(lo), int(hi) + 1))
        g = v["linspace"]
        if (
            not isinstance(g, list) or len(g) != 3 or not isinstance(g[2], int) or g[2] < 1
            or not all(isinstance(x, (int, float)) for x in g[:2])
        ):
            raise CampaignError(f"{where}.linspace: must be [start, stop, n >= 1], got {g!r}")
        return [float(x) for x in np.linspace(g[0], g[1], g[2])]
    raise CampaignError(
        f"{where}: an axis must be a list of values or {{integers = [low, high]}} or "
        f"{{linspace = [start, stop, n]}}, got {v!r}"
    )


def _is_axis_generator(v: dict[str, Any]) -> bool:
    return bool(v) and set(v) <= set(AXIS_GENERATORS)


# ---------------------------------------------------------------------------------------
# The spec


@dataclass(frozen=True)
class Axis:
    """One axis: one or several linked keys and their values (one tuple per point)."""

    paths: tuple[KeyPath, ...]
    values: tuple[tuple[Any, ...], ...]
    name: str


@dataclass(frozen=True)
class Case:
    """A named group of runs: its own constants, axes, draws, expressions and count.

    Attributes
    ----------
    name : str
        The case's name (a column of the results table).
    sets : list of (path, value)
        Constants, top level first.
    axes : list of Axis
        The full product of these gives the case's points.
    variables : list of (name, distribution)
        Drawn values usable in expressions, not scenario keys.
    draws : list of (path, distribution)
        Drawn scenario values, in file order.
    derive : list of (path, Expression)
        Computed scenario values, in file order.
    require : list of Expression
        Constraints: a replicate is redrawn until all hold.
    count : int
        Replicates per point of the axes (without draws, the replicates are one run,
        planned once).
    """

    name: str
    sets: list[tuple[KeyPath, Any]]
    axes: list[Axis]
    variables: list[tuple[str, Any]]
    draws: list[tuple[KeyPath, Any]]
    derive: list[tuple[KeyPath, Expression]]
    require: list[Expression]
    count: int

    @property
    def n_points(self) -> int:
        """Points of the axes' product."""
        return math.prod(len(a.values) for a in self.axes)


@dataclass(frozen=True)
class PlannedRun:
    """One run of the plan: its key, where it comes from and its resolved scenario.

    Attributes
    ----------
    key : str
        :func:`run_key` of the scenario: what ``--resume`` looks for.
    case : str
        The case it belongs to (``"baseline"`` for an added fault-free twin).
    index : int
        Position in the plan.
    point : int
        Point of the case's axes.
    replicate : int
        Replicate of that point (0 .. count - 1).
    params : dict
        The values the spec varied for this run: axis keys, draws, variables, derived
        keys (path text -> value).
    scenario : dict
        The validated scenario (``Scenario.model_dump(mode="json")``).
    baseline_key : str or None
        The key of the same scenario without faults (its fault-free twin), or None
        for a fault-free run.
    """

    key: str
    case: str
    index: int
    point: int
    replicate: int
    params: dict[str, Any]
    scenario: dict[str, Any]
    baseline_key: str | None

    def payload(self) -> dict[str, Any]:
        """What a worker needs to run it (plain data, cheap to send)."""
        return {
            "key": self.key, "case": self.case, "index": self.index, "point": self.point,
            "replicate": self.replicate, "params": self.params, "scenario": self.scenario,
            "baseline_key": self.baseline_key,
        }


def run_key(scenario: Mapping[str, Any], version: str = __version__) -> str:
    """The identity of a run: SHA-256 of the resolved scenario and the ftcnet version.

    ``name``, ``description`` and ``outputs`` do not change the trajectory (the
    engine's random streams come from ``seed`` alone) and are left out, so one run
    reached from two cases is run once.

    Parameters
    ----------
    scenario : Mapping[str, Any]
        The validated scenario (``model_dump(mode="json")``).
    version : str
        The ftcnet version.

    Returns
    -------
    str
        32 hex digits.
    """
    body = {k: v for k, v in scenario.items() if k not in ("name", "description", "outputs")}
    text = json.dumps({"ftcnet": version, "scenario": body}, sort_keys=True,
                      separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


@dataclass(frozen=True)
class CampaignSpec:
    """A parsed campaign spec (use :func:`load_campaign`).

    Attributes
    ----------
    name : str
        The campaign's name.
    description : str
        What it is for.
    source : str
        The file, for messages.
    base : pathlib.Path
        The base scenario file.
    base_table : dict
        The base scenario's parsed TOML table.
    seed : int
        The campaign seed of the draws.
    baselines : bool
        Whether every faulty run's fault-free twin is added to the plan.
    cases : list of Case
        The cases, in file order.
    text : str
        The spec file's text (kept with the results).
    """

    name: str
    description: str
    source: str
    base: Path
    base_table: dict[str, Any]
    seed: int
    baselines: bool
    cases: list[Case]
    text: str = field(repr=False, default="")

    def plan(self) -> list[PlannedRun]:
        """Every run, validated, in a fixed order; duplicates (same key) once.

        Returns
        -------
        list[PlannedRun]
            The runs (:meth:`plan_and_duplicates` also counts the duplicates dropped).

        Raises
        ------
        CampaignError
            A run whose scenario is invalid, an expression that fails, a ``require``
            that no draw satisfies; the message names the case, the run's varied values
            and the scenario key.
        """
        return self.plan_and_duplicates()[0]

    def plan_and_duplicates(self) -> tuple[list[PlannedRun], int, int]:
        """The plan of :meth:`plan`, and how many runs it dropped as duplicates.

        Returns
        -------
        runs : list[PlannedRun]
            As :meth:`plan`.
        duplicates : int
            Runs of the cases dropped because an earlier run of the plan has the same
            key (the same resolved scenario: e.g. two axis values that resolve alike).
        twins_in_plan : int
            With ``baselines``, fault-free twins not added because they are already in
            the plan (a fault-free run of a case, or the twin of another faulty run).

        Raises
        ------
        CampaignError
            As :meth:`plan`.
        """
        duplicates = twins_in_plan = 0
        runs: list[PlannedRun] = []
        seen: set[str] = set()
        twins: list[tuple[dict[str, Any], dict[str, Any]]] = []
        for case in self.cases:
            for point, values in enumerate(itertools.product(*(a.values for a in case.axes))):
                for rep in range(case.count):
                    table, params = self._resolve(case, point, values, rep)
                    where = f"{self.source}: case {case.name!r} run {point}.{rep}" + (
                        f" ({_params_text(params)})" if params else ""
                    )
                    sc = _validate(table, where)
                    key = run_key(sc)
                    bkey = None
                    if sc["faults"]:
                        twin = copy.deepcopy(table)
                        twin["faults"] = []
                        tsc = _validate(twin, where + " fault-free twin")
                        bkey = run_key(tsc)
                        if self.baselines:
                            twins.append((tsc, params))
                    if key in seen:
                        duplicates += 1
                        continue
                    seen.add(key)
                    runs.append(PlannedRun(key, case.name, len(runs), point, rep, params, sc, bkey))
        for tsc, params in twins:
            key = run_key(tsc)
            if key in seen:
                twins_in_plan += 1
                continue
            seen.add(key)
            p = {k: v for k, v in params.items() if not k.startswith("faults")}
            runs.append(PlannedRun(key, "baseline", len(runs), 0, 0, p, tsc, None))
        return runs, duplicates, twins_in_plan

    def _resolve(
        self, case: Case, point: int, values: tuple[tuple[Any, ...], ...], rep: int
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        where = f"{self.source}: case {case.name!r}"
        fixed = copy.deepcopy(self.base_table)
        for path, v in case.sets:
            set_path(fixed, path, v, f"{where}: set")
        params: dict[str, Any] = {}
        for axis, point_values in zip(case.axes, values, strict=True):
            for path, v in zip(axis.paths, point_values, strict=True):
                set_path(fixed, path, v, f"{where}: axes")
                params[_path_text(path)] = v
        if not (case.variables or case.draws or case.derive or case.require):
            return fixed, params
        try:
            return self._draw_replicate(case, fixed, params, rep, where)
        except ExpressionError as exc:
            raise CampaignError(f"{self.source}: case {case.name!r}: {exc}") from None

    def _draw_replicate(
        self, case: Case, fixed: dict[str, Any], params: dict[str, Any], rep: int, where: str
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        seq = np.random.SeedSequence(self.seed, spawn_key=(zlib.crc32(case.name.encode()), rep))
        rng = np.random.default_rng(seq)
        for _ in range(MAX_TRIES):
            table = copy.deepcopy(fixed)
            drawn = dict(params)
            variables: dict[str, Any] = {}
            for name, d in case.variables:
                variables[name] = _draw(d, rng)
                drawn[f"${name}"] = variables[name]
            for path, d in case.draws:
                v = _draw(d, rng)
                set_path(table, path, v, f"{where}: draws")
                drawn[_path_text(path)] = v
            for path, e in case.derive:
                v = e.evaluate(table, variables)
                set_path(table, path, v, f"{where}: derive")
                drawn[_path_text(path)] = v
            if all(bool(e.evaluate(table, variables)) for e in case.require):
                return table, drawn
        failing = [e.text for e in case.require if not e.evaluate(table, variables)]
        raise CampaignError(
            f"{where}: require {failing[0]!r}: no draw satisfied it in {MAX_TRIES} tries "
            f"(replicate {rep})"
        )


def _params_text(params: Mapping[str, Any]) -> str:
    parts = []
    for k, v in params.items():
        s = json.dumps(v, separators=(",", ":"), default=str)
        parts.append(f"{k}={s if len(s) <= 40 else s[:37] + '...'}")
    return ", ".join(parts)


def _validate(table: dict[str, Any], where: str) -> dict[str, Any]:
    try:
        return Scenario.from_mapping(table, where).model_dump(mode="json")
    except ScenarioError as exc:
        raise CampaignError(str(exc)) from None


# ---------------------------------------------------------------------------------------
# Loading


def shipped_campaigns() -> dict[str, Path]:
    """The campaign specs shipped inside the package, by name (file stem)."""
    return shipped("campaigns")


def resolve_campaign_path(name_or_path: str | Path) -> Path:
    """A campaign spec file: an existing path, or the name of a shipped campaign.

    Parameters
    ----------
    name_or_path : str | Path
        A path, or a shipped campaign's name (``threshold``).

    Returns
    -------
    Path
        The spec file.
    """
    return resolve_shipped(name_or_path, "campaigns", what="campaign", error=CampaignError)


def _table(v: Any, where: str) -> dict[str, Any]:
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise CampaignError(f"{where}: must be a table, got {v!r}")
    return v


def _parse_axes(table: dict[str, Any], where: str) -> dict[str, Axis]:
    axes: dict[str, Axis] = {}

    def leaf(v: dict[str, Any]) -> bool:
        return _is_axis_generator(v)

    for key, v in table.items():
        if "," in key:  # linked keys: one list of tuples
            paths = tuple(_parse_path(k, f"{where}.{key!r}") for k in key.split(","))
            vals = _axis_values(v, f"{where}.{key!r}")
            for i, t in enumerate(vals):
                if not isinstance(t, list) or len(t) != len(paths):
                    raise CampaignError(
                        f"{where}.{key!r}[{i}]: a linked axis of {len(paths)} keys takes "
                        f"lists of {len(paths)} values, got {t!r}"
                    )
            name = ",".join(_path_text(p) for p in paths)
            axes[name] = Axis(paths, tuple(tuple(t) for t in vals), name)
            continue
        for path, av in _flatten({key: v}, where, leaf):
            name = _path_text(path)
            vals = _axis_values(av, f"{where}.{name}")
            axes[name] = Axis((path,), tuple((x,) for x in vals), name)
    return axes


def _parse_section(
    raw: dict[str, Any], where: str
) -> dict[str, Any]:
    for sub in ("set", "axes", "vars", "draws", "derive"):
        for k in ("require", "count", "name"):
            if isinstance(raw.get(sub), dict) and k in raw[sub]:
                raise CampaignError(
                    f"{where}{sub}.{k}: {k!r} belongs to the {'case' if where else 'spec'}; "
                    "write it before the first table header (TOML puts a key written after "
                    "[...] into that table)"
                )
    sets = _flatten(_table(raw.get("set"), f"{where}set"), f"{where}set", lambda v: False)
    axes = _parse_axes(_table(raw.get("axes"), f"{where}axes"), f"{where}axes")
    vars_t = _table(raw.get("vars"), f"{where}vars")
    variables: list[tuple[str, Any]] = []
    for name, d in vars_t.items():
        if not name.isidentifier():
            raise CampaignError(f"{where}vars.{name}: a variable name must be an identifier")
        _check_distribution(d, f"{where}vars.{name}")
        variables.append((name, d))
    draws = _flatten(_table(raw.get("draws"), f"{where}draws"), f"{where}draws",
                     _is_distribution)
    for path, d in draws:
        _check_distribution(d, f"{where}draws.{_path_text(path)}")
    derive = [
        (path, Expression(e, f"{where}derive.{_path_text(path)}"))
        for path, e in _flatten(_table(raw.get("derive"), f"{where}derive"),
                                f"{where}derive", lambda v: False)
    ]
    req = raw.get("require", [])
    if isinstance(req, str):
        req = [req]
    if not isinstance(req, list):
        raise CampaignError(f"{where}require: must be a list of expressions, got {req!r}")
    require = [Expression(e, f"{where}require[{i}]") for i, e in enumerate(req)]
    count = raw.get("count")
    if count is not None and (isinstance(count, bool) or not isinstance(count, int) or count < 1):
        raise CampaignError(f"{where}count: must be an integer >= 1, got {count!r}")
    return {"sets": sets, "axes": axes, "variables": variables, "draws": draws,
            "derive": derive, "require": require, "count": count}


def parse_campaign(
    data: Mapping[str, Any], source: str, folder: Path | None = None, text: str = ""
) -> CampaignSpec:
    """Validate a parsed spec table (see :func:`load_campaign`).

    Parameters
    ----------
    data : Mapping[str, Any]
        The spec's parsed TOML table.
    source : str
        The file, for messages.
    folder : Path | None
        Where a relative base scenario path is looked for first (the spec's folder);
        otherwise, and with None, it is a path or a shipped scenario's name.
    text : str
        The spec's text (kept with the results).

    Returns
    -------
    CampaignSpec
        The checked spec.
    """
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise CampaignError(f"{source}: {unknown[0]}: unknown key")
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise CampaignError(f"{source}: name: required, a non-empty string, got {name!r}")
    base_ref = data.get("scenario")
    if not isinstance(base_ref, str) or not base_ref:
        raise CampaignError(
            f"{source}: scenario: required, a shipped scenario name or a file, got {base_ref!r}"
        )
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise CampaignError(f"{source}: seed: must be an integer >= 0, got {seed!r}")
    baselines = data.get("baselines", True)
    if not isinstance(baselines, bool):
        raise CampaignError(f"{source}: baselines: must be true or false, got {baselines!r}")
    base = _resolve_base(base_ref, folder, source)
    try:
        base_table = tomllib.loads(base.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise CampaignError(f"{source}: scenario: {base}: cannot read: {exc}") from None
    top = _parse_section(dict(data), "")
    cases_raw = data.get("cases")
    if cases_raw is None:
        cases_raw = [{"name": "default"}]
    if not isinstance(cases_raw, list) or not cases_raw:
        raise CampaignError(f"{source}: cases: must be a non-empty array of tables")
    cases: list[Case] = []
    names: set[str] = set()
    for i, c in enumerate(cases_raw):
        where = f"cases[{i}]"
        if not isinstance(c, dict):
            raise CampaignError(f"{source}: {where}: must be a table, got {c!r}")
        bad = sorted(set(c) - _CASE_KEYS)
        if bad:
            raise CampaignError(f"{source}: {where}.{bad[0]}: unknown key")
        cname = c.get("name")
        if not isinstance(cname, str) or not cname or cname == "baseline":
            raise CampaignError(
                f"{source}: {where}.name: required, a non-empty string other than "
                f"'baseline', got {cname!r}"
            )
        if cname in names:
            raise CampaignError(f"{source}: {where}.name: {cname!r} is used twice")
        names.add(cname)
        try:
            own = _parse_section(c, f"{where}.")
        except CampaignError as exc:
            raise CampaignError(f"{source}: {exc}") from None
        # a path the case varies itself (axis, draw, derived value) replaces every
        # top-level axis, draw or derived value of that path
        mine = {p for a in own["axes"].values() for p in a.paths}
        mine |= {p for p, _ in own["draws"]} | {p for p, _ in own["derive"]}
        axes = {
            **{n: a for n, a in top["axes"].items() if not mine & set(a.paths)},
            **own["axes"],
        }
        cases.append(Case(
            name=cname,
            sets=[*top["sets"], *own["sets"]],
            axes=list(axes.values()),
            variables=[*top["variables"], *own["variables"]],
            draws=[*((p, d) for p, d in top["draws"] if p not in mine), *own["draws"]],
            derive=[*((p, e) for p, e in top["derive"] if p not in mine), *own["derive"]],
            require=[*top["require"], *own["require"]],
            count=own["count"] or top["count"] or 1,
        ))
    desc = data.get("description", "")
    return CampaignSpec(
        name=name, description=str(desc), source=source, base=base, base_table=base_table,
        seed=seed, baselines=baselines, cases=cases, text=text,
    )


def _resolve_base(ref: str, folder: Path | None, source: str) -> Path:
    if folder is not None and (folder / ref).is_file():
        return folder / ref
    try:
        return resolve_scenario_path(ref)
    except ScenarioError as exc:
        raise CampaignError(f"{source}: scenario: {exc}") from None


def load_campaign(name_or_path: str | Path) -> CampaignSpec:
    """Read and check a campaign spec (a file, or the name of a shipped campaign).

    The spec's tables are checked here; every run's scenario is validated by
    :meth:`CampaignSpec.plan`.

    Parameters
    ----------
    name_or_path : str | Path
        A spec file, or a shipped campaign's name.

    Returns
    -------
    CampaignSpec
        The checked spec.

    Raises
    ------
    CampaignError
        Unreadable or malformed file, unknown key, bad axis, draw or expression; the
        one-line message names the file and the key.
    """
    path = resolve_campaign_path(name_or_path)
    source = str(name_or_path)
    try:
        text = path.read_text(encoding="utf-8")
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"{source}: not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise CampaignError(f"{source}: not valid TOML: must be UTF-8 text") from None
    except OSError as exc:
        raise CampaignError(f"{source}: cannot read: {exc.strerror}") from None
    try:
        return parse_campaign(data, source, path.parent, text)
    except ExpressionError as exc:
        raise CampaignError(f"{source}: {exc}") from None


def plan_summary(runs: Sequence[PlannedRun]) -> dict[str, int]:
    """Runs per case.

    Parameters
    ----------
    runs : Sequence[PlannedRun]
        A plan.

    Returns
    -------
    dict[str, int]
        Runs per case name, in the plan's order.
    """
    out: dict[str, int] = {}
    for r in runs:
        out[r.case] = out.get(r.case, 0) + 1
    return out
