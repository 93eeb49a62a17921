"""Seeded fuzz of the command line's inputs: mutated scenario files, ``--set`` values and
``tune`` arguments. The exit-code promise: 0 or 2, never 1, no traceback, no call
over 5 s, and every scenario that ``validate`` accepts, ``run`` accepts.

Run from the repository root::

    .venv/bin/python benchmarks/fuzz_scenarios.py   # 10,000 files, 2,000 --set, 2,000 tune
    .venv/bin/python benchmarks/fuzz_scenarios.py --files 300 --sets 100 --tunes 100 --seed 7

Each case is built from the seed alone (``random.Random(f"{seed}:{kind}:{i}")``), so a
reported case is reproduced with ``--only KIND:I``. The cases run in this process,
through :func:`ftcnet.cli.main` (the console script's function), with stdout and
stderr captured; each call is timed with :func:`time.perf_counter`.

The scenario files are mutations of short versions (1 s, 100 cycles) of every shipped
scenario: a leaf value replaced (extreme, non-finite, huge, tiny, negative numbers,
another type, a string that looks like a number, a boolean), a key deleted or
unknown, a list emptied or grown, or the text itself damaged (truncated, a byte
changed, lines duplicated, a deeply nested array, a 100,000-part dotted key, a
5,000-digit integer). A file that ``validate`` accepts is run when it has at most
``--max-cycles`` control cycles (a long scenario is not a defect; it is counted as
"long" and not run). The figures are printed at the end; the exit code is 1 if any
case broke the promise.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import random
import sys
import tempfile
import time
import tomllib
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: The duration of the fuzz's base scenarios, s (100 cycles at the shipped 10 ms).
BASE_DURATION_S = 1.0
#: A call slower than this breaks the promise, s.
SLOW_S = 5.0


# --- TOML text of a table (tomllib reads, nothing in the standard library writes) ----------

def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        r = repr(v)
        return r if ("." in r or "e" in r) else r + ".0"
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"no TOML form for {v!r}")


def to_toml(table: dict[str, Any]) -> str:
    """TOML text of a parsed table: top-level keys, sub-tables inline."""
    return "".join(f"{json.dumps(k)} = {_toml_value(v)}\n" for k, v in table.items())


# --- base scenarios -----------------------------------------------------------------------

def _shorten(table: dict[str, Any]) -> dict[str, Any]:
    """A shipped scenario cut to BASE_DURATION_S: its fault times scaled, one window."""
    t = json.loads(json.dumps(table))
    d = BASE_DURATION_S
    scale = d / float(t["duration_s"])
    t["duration_s"] = d
    t["name"] = f"fuzz_{t['name']}"
    for f in t.get("faults", []):  # the same order and overlaps, scaled
        f["onset_s"] = round(float(f["onset_s"]) * scale, 2)
        if f.get("end_s") is not None:
            f["end_s"] = round(float(f["end_s"]) * scale, 2)
    t["windows"] = [{"name": "w", "start_s": d / 2, "end_s": d}]
    ref = t.get("reference", {})
    if "period_s" in ref:
        ref["period_s"] = max(0.5, float(ref["period_s"]) * scale)
    if "start_s" in ref:
        ref["start_s"] = float(ref["start_s"]) * scale
    if "points" in ref:
        ref["points"] = [[float(p[0]) * scale, p[1]] for p in ref["points"]]
    co = t.get("coordinator", {})
    for k in ("evaluation_period_s", "local_grace_s"):
        if k in co:
            co[k] = min(float(co[k]), d / 4)
    return t


def base_scenarios() -> list[dict[str, Any]]:
    """Short versions of every shipped scenario, in name order."""
    from ftcnet.sim.scenario import shipped_scenarios

    return [_shorten(tomllib.loads(p.read_text())) for p in shipped_scenarios().values()]


# --- mutations ----------------------------------------------------------------------------

def _numbers(v: float | int, rng: random.Random) -> Any:
    if (isinstance(v, float) and math.isfinite(v)) or (
            isinstance(v, int) and not isinstance(v, bool) and abs(v) < 2**53):
        if rng.random() < 0.4:  # a plausible neighbour: most of them are accepted
            near = v * rng.uniform(0.3, 3.0)
            return int(near) if isinstance(v, int) else near
    choices: list[Any] = [
        0, 0.0, -0.0, -1, -1.0, 1, 1e300, -1e300, 1e-300, 5e-324, 1e308, 2**63, 2**64,
        10**30, 10**400, math.inf, -math.inf, math.nan, 1e-9, 1e9, 1e6, 0.5, 2, 3.0,
        86_400.0, 86_401.0,
    ]
    if isinstance(v, float) or (isinstance(v, int) and not isinstance(v, bool)
                                and abs(v) < 2**53):
        choices += [v * 10, v / 10, v * 1e6, v / 1e6, -v, v + 1e-9, v * 0.999, v * 1.001,
                    int(v) if math.isfinite(v) else 0]
    return rng.choice(choices)


def _other_type(v: Any, rng: random.Random) -> Any:
    return rng.choice([
        str(v), "3.0", "", "paper", "x" * 1000, True, False, [], [v], [v, v, v], {},
        {"x": 1}, [[1.0, 2.0]], [1.0, "2"], None if False else "null",
    ])


def _leaves(node: Any, path: tuple[Any, ...] = ()) -> Iterator[tuple[tuple[Any, ...], Any]]:
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, (*path, k))
        if not node:
            yield path, node
    elif isinstance(node, list):
        yield path, node  # the list itself is a leaf too
        for i, v in enumerate(node):
            yield from _leaves(v, (*path, i))
    else:
        yield path, node


def _set_path(t: Any, path: tuple[Any, ...], value: Any) -> None:
    node = t
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value


def _del_path(t: Any, path: tuple[Any, ...]) -> None:
    node = t
    for p in path[:-1]:
        node = node[p]
    del node[path[-1]]


def mutate_table(t: dict[str, Any], rng: random.Random) -> dict[str, Any]:
    """One to three structural or value mutations of a parsed table."""
    t = json.loads(json.dumps(t))
    for _ in range(rng.choice((1, 1, 1, 2, 3))):
        leaves = [(p, v) for p, v in _leaves(t) if p]
        path, value = rng.choice(leaves)
        op = rng.random()
        if op < 0.55 and isinstance(value, (int, float)) and not isinstance(value, bool):
            _set_path(t, path, _numbers(value, rng))
        elif op < 0.70:
            _set_path(t, path, _other_type(value, rng))
        elif op < 0.78:
            _del_path(t, path)
        elif op < 0.84:
            parent: Any = t
            for p in path[:-1]:
                parent = parent[p]
            if isinstance(parent, dict):
                parent[rng.choice(["unknown_key", "Duration_s", "kind", "node", "x.y"])] = (
                    _numbers(1.0, rng))
            else:
                _set_path(t, path, _numbers(1.0, rng))
        elif op < 0.92 and isinstance(value, list):
            if value and rng.random() < 0.5:
                value.append(json.loads(json.dumps(rng.choice(value))))
            else:
                value.clear()
        else:
            _set_path(t, path, _numbers(value if isinstance(value, (int, float)) else 1.0,
                                        rng))
    return t


def mutate_text(text: str, rng: random.Random) -> str:
    """A damage of the text itself."""
    op = rng.randrange(10)
    lines = text.splitlines(keepends=True)
    if op == 0:
        return text[: rng.randrange(len(text))]
    if op == 1:
        i = rng.randrange(len(text))
        return text[:i] + chr(rng.randrange(32, 127)) + text[i + 1 :]
    if op == 2:
        i = rng.randrange(len(text))
        return text[:i] + rng.choice(["[", "]", "{", "}", '"', "'", "=", ".", "#", "\n",
                                      "\\", ",", "\x00", "\u00e9"]) + text[i:]
    if op == 3:
        i = rng.randrange(len(lines))
        return "".join(lines[: i + 1] + lines[i:])  # a duplicated line: a duplicate key
    if op == 4:
        n = rng.choice([33, 100, 600, 5000])
        return text + "deep = " + "[" * n + "]" * n + "\n"
    if op == 5:
        n = rng.choice([33, 1000, 100_000])
        return text + ".".join(["a"] * n) + " = 1\n"
    if op == 6:
        key = rng.choice(["seed", "duration_s", "period_s"])
        return text.replace(f'"{key}" = ', f'"{key}" = {"9" * rng.choice([20, 4301, 5000])} #', 1)
    if op == 7:
        i = rng.randrange(len(lines))
        return "".join(lines[:i] + lines[i + 1 :])
    if op == 8:
        return text + '"description" = "' + "x" * rng.choice([10, 10_000]) + '"\n'
    return text.replace("=", rng.choice(["==", ":", "= ="]), 1)


def make_file(i: int, seed: int, bases: list[dict[str, Any]]) -> str:
    """The text of mutated scenario file ``i``."""
    rng = random.Random(f"{seed}:file:{i}")
    base = rng.choice(bases)
    if rng.random() < 0.8:
        return to_toml(mutate_table(base, rng))
    return mutate_text(to_toml(base), rng)


_SET_KEYS = (
    "duration_s", "period_s", "seed", "name", "plant.supply_v", "plant.spread_pct",
    "plant.initial_length_mm", "plant.initial_length_mm.0", "plant.external_resistor_ohm",
    "sensor.noise_v", "sensor.compensate", "actuators.0.eps_s", "actuators[1].model_tau_s",
    "actuators.2.model_k_mm_s_v", "actuators.0.tau_range_s", "actuators.0.kf",
    "actuators.0.noise_ratio", "actuators.0.eps_max_s", "actuators.0.node",
    "actuators.3.node", "faults", "faults.0.onset_s", "faults.0.kind", "faults.0.end_s",
    "faults.0.coulomb_nm", "faults.0.resistance_ohm", "faults.5.onset_s",
    "reference.kind", "reference.period_s", "reference.rate_mm_s", "reference.points",
    "coordinator.delta_mm", "coordinator.rho_s", "coordinator.w1", "coordinator.strategy",
    "coordinator.repeat", "coordinator.max_iterations", "coordinator.cond_every",
    "coordinator.resync_s", "bus.bitrate", "bus.drop_prob", "outputs.can_log", "windows",
    "windows.0.end_s", "nope", "plant.nope.deeper", "a..b", ".", "faults[0].onset_s",
    "actuators.99999999999999999999.eps_s",
)
_SET_VALUES = (
    "0", "-1", "1e300", "-1e300", "1e-300", "5e-324", "nan", "inf", "-inf", "1" * 5000,
    "1" * 30, '"3.0"', "true", "false", "[]", "[1, 2, 3]", "{}", "{x = 1}", "paper", '"local"',
    "receding", '"steps"', "[[0.0, 300.0], [0.5, 900.0]]", "[" * 600 + "]" * 600,
    "[" * 33 + "]" * 33, "[1,", '"unterminated', "0.5", "2", "3.0", "86400.0", "1e6",
    '[{kind = "friction", actuator = 1, onset_s = 0.5, coulomb_nm = 1e300}]',
    '[{kind = "resistance", actuator = 1, onset_s = 1.0, resistance_ohm = 23.0}]',
    '[{kind = "float", actuator = 2, onset_s = 0.99}]', "",
)


def make_sets(i: int, seed: int) -> list[str]:
    """The ``--set`` arguments of case ``i``."""
    rng = random.Random(f"{seed}:set:{i}")
    out = []
    for _ in range(rng.choice((1, 1, 2, 3))):
        r = rng.random()
        if r < 0.03:
            out.append(".".join(["a"] * rng.choice([33, 100_000])) + "=1")
        elif r < 0.05:
            out.append(rng.choice(_SET_KEYS))  # no "="
        else:
            out.append(f"{rng.choice(_SET_KEYS)}={rng.choice(_SET_VALUES)}")
    return out


_TUNE_VALUES = (
    "1", "2", "4", "0.5", "0", "-1", "1e-300", "1e300", "1e12", "1e-12", "-1e12", "1e-320",
    "5e-324", "nan", "inf", "-inf", "1e11", "9.99e11", "3", "20", "10", "1e-9", "1e6",
    "-0.0", "abc", "1" * 400, "1.0000001e-12", "-1e-12", "1e-11", "1e10",
)
_TUNE_INTERVALS = (
    "tau=1.5:6", "k=0:1e12", "tau=1e-300:1e300", "theta=0:1e12", "tau=6:1.5", "k=nan:1",
    "tau=1:", "x=1:2", "tau=-1:1", "k=1e-300:1e-300", "tau1=1:1e12,tau2=1e-12:1",
    "theta=inf:inf", "tau=1e-12:1e12", "k=1e-12:1e12", "theta=1e-12:1e12",
)


def make_tune(i: int, seed: int) -> list[str]:
    """The ``tune`` arguments of case ``i``."""
    from ftcnet.imc import FORMS, MODEL_TYPES, RULES

    rng = random.Random(f"{seed}:tune:{i}")
    args = ["tune", "--model", rng.choice(list(MODEL_TYPES))]
    for name in ("k", "tau", "tau1", "tau2", "theta", "eps"):
        if rng.random() < 0.8:
            args += [f"--{name}", rng.choice(_TUNE_VALUES)]
    for opt, pool in (("--noise-ratio", _TUNE_VALUES), ("--eps-max", _TUNE_VALUES),
                      ("--uncertainty", _TUNE_INTERVALS), ("--rule", tuple(RULES)),
                      ("--variant", ("pd", "pid", "pid-filter")), ("--form", tuple(FORMS))):
        if rng.random() < 0.3:
            args += [opt, rng.choice(pool)]
    if rng.random() < 0.5:
        args.append("--json")
    return args


# --- running ------------------------------------------------------------------------------

@dataclass
class Figures:
    """What the fuzz counted."""

    cases: Counter[str] = field(default_factory=Counter)
    calls: int = 0
    exit_codes: Counter[int] = field(default_factory=Counter)
    accepted: int = 0
    ran: int = 0
    long: int = 0
    slowest_s: float = 0.0
    slowest: str = ""
    warmup_s: float = 0.0
    failures: list[str] = field(default_factory=list)

    def broken(self) -> bool:
        return bool(self.failures)


def call(argv: list[str], figures: Figures, label: str) -> int:
    """``ftcnet.cli.main(argv)`` with captured output; record exit code, time, breakage."""
    from ftcnet.cli import main

    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except SystemExit as exc:  # argparse's own exits
            rc = exc.code if isinstance(exc.code, int) else 2
    dt = time.perf_counter() - t0
    figures.calls += 1
    figures.exit_codes[rc] += 1
    if dt > figures.slowest_s:
        figures.slowest_s, figures.slowest = dt, label
    text = err.getvalue()
    if rc not in (0, 2):
        figures.failures.append(f"{label}: exit {rc}: {text.strip()[:300]}")
    elif "Traceback" in text:
        figures.failures.append(f"{label}: traceback on stderr: {text.strip()[-300:]}")
    elif dt > SLOW_S:
        figures.failures.append(f"{label}: {dt:.1f} s (over {SLOW_S} s)")
    return rc


def check_scenario(path: Path, sets: list[str], figures: Figures, label: str,
                   max_cycles: int) -> None:
    """validate, then run what validate accepts (if it is short)."""
    extra = [a for s in sets for a in ("--set", s)]
    rc = call(["validate", str(path), *extra], figures, f"{label} validate")
    if rc != 0:
        return
    figures.accepted += 1
    from ftcnet.sim.scenario import load_scenario

    try:
        cycles = load_scenario(path, sets).n_cycles
    except Exception as exc:  # validate accepted it: the library must too
        figures.failures.append(f"{label}: load_scenario after validate: {exc!r}")
        return
    if cycles > max_cycles:
        figures.long += 1
        return
    figures.ran += 1
    rc = call(["run", str(path), *extra], figures, f"{label} run")
    if rc != 0:
        figures.failures.append(f"{label}: validate accepted, run gave exit {rc}")


def fuzz(seed: int, files: int, sets: int, tunes: int, max_cycles: int,
         only: str | None = None, progress: Callable[[str], None] | None = None) -> Figures:
    """Run the cases; return the figures."""
    figures = Figures()
    bases = base_scenarios()
    with tempfile.TemporaryDirectory(prefix="ftcnet-fuzz-") as tmp:
        folder = Path(tmp)
        base_path = folder / "base.toml"
        base_path.write_text(to_toml(bases[0]))
        # the first call of the process imports numpy, scipy, pydantic, python-control
        # (seconds on a loaded machine): paid once here, outside the cases' timing
        warm = Figures()
        t_warm = time.perf_counter()
        call(["validate", str(base_path)], warm, "warm-up")
        call(["run", str(base_path)], warm, "warm-up")
        figures.warmup_s = time.perf_counter() - t_warm
        todo: list[tuple[str, int]] = (
            [("file", i) for i in range(files)] + [("set", i) for i in range(sets)]
            + [("tune", i) for i in range(tunes)]
        )
        if only is not None:
            kind, _, num = only.partition(":")
            todo = [(kind, int(num))]
        for n, (kind, i) in enumerate(todo):
            figures.cases[kind] += 1
            label = f"{kind}:{i}"
            if kind == "file":
                path = folder / f"case{i}.toml"
                path.write_bytes(make_file(i, seed, bases).encode("utf-8", "surrogatepass"))
                check_scenario(path, [], figures, label, max_cycles)
                path.unlink()
            elif kind == "set":
                check_scenario(base_path, make_sets(i, seed), figures, label, max_cycles)
            else:
                call(make_tune(i, seed), figures, label)
            if progress is not None and (n + 1) % 500 == 0:
                progress(f"{n + 1}/{len(todo)} cases, {len(figures.failures)} broken")
    return figures


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--files", type=int, default=10_000, help="mutated scenario files")
    ap.add_argument("--sets", type=int, default=2_000, help="--set cases")
    ap.add_argument("--tunes", type=int, default=2_000, help="tune cases")
    ap.add_argument("--max-cycles", type=int, default=400,
                    help="run an accepted scenario only up to this many cycles")
    ap.add_argument("--only", default=None, metavar="KIND:I", help="one case, e.g. file:17")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    figures = fuzz(a.seed, a.files, a.sets, a.tunes, a.max_cycles, a.only,
                   None if a.quiet else (lambda s: print(s, file=sys.stderr, flush=True)))
    wall = time.perf_counter() - t0
    print(f"seed {a.seed}: {figures.cases['file']} scenario files, {figures.cases['set']} "
          f"--set cases, {figures.cases['tune']} tune cases; {figures.calls} calls in "
          f"{wall:.0f} s")
    print("exit codes: " + ", ".join(f"{k}: {v}" for k, v in sorted(figures.exit_codes.items())))
    print(f"accepted by validate: {figures.accepted}; run: {figures.ran}; "
          f"long (over {a.max_cycles} cycles, not run): {figures.long}")
    print(f"slowest call: {figures.slowest_s:.2f} s ({figures.slowest}); the process's "
          f"first validate + run (imports): {figures.warmup_s:.1f} s, not counted")
    print(f"broken promises (exit 1, traceback, over {SLOW_S:g} s, validate-yes/run-no): "
          f"{len(figures.failures)}")
    for f in figures.failures[:50]:
        print("  " + f)
    return 1 if figures.broken() else 0


if __name__ == "__main__":
    sys.exit(main())
