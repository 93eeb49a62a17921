"""Engine speed: one 150 s scenario, python-control on the same grid, ftcnet reproduce.

Run from the repository root::

    .venv/bin/python benchmarks/bench_engine.py [--scenario NAME ...]
        [--repeat 3] [--profile] [--no-reproduce] [--false-alarm-runs 20 [--lossy]]

Prints, for the lockstep engine (plant + drivers + nodes + coordinator + CAN bus,
every frame encoded, arbitrated, decoded and E2E-checked):

- wall time of each 150 s scenario (best of ``--repeat``; by default the paper's
  normal run and its fault run with the paper's strategy, Fig. 7 repeated every
  0.25 s) and the speed-up over real time (target: >= 300x);
- with ``--profile``, where the time goes (cProfile, top functions by own time);
- python-control's ``input_output_response`` simulating just the three saturated PD
  loops (eq. 9-10, the nominal k/(s(tau s + 1)) of each winch, the first scenario's
  reference) on the same 10 ms grid, and the ratio of the two wall times;
- ``ftcnet reproduce`` end to end (target: < 15 s);
- with ``--false-alarm-runs N``, N seeded fault-free runs of ``paper_normal`` (seeds
  1..N, on 2 processes) and the number of detections in them (target: 0), with the
  largest deviation seen; with ``--lossy`` on a bus that drops 2 % of the frames and
  holds back 10 %.

Timings are figures to read, not assertions: nothing here fails on a slow machine.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import tempfile
import time

import numpy as np


def _bench_engine(name: str, repeat: int) -> tuple[float, float, object]:
    from ftcnet.sim.engine import Engine
    from ftcnet.sim.scenario import load_scenario

    scenario = load_scenario(name)
    best = float("inf")
    result = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        eng = Engine(scenario)
        result = eng.run()
        best = min(best, time.perf_counter() - t0)
    return best, scenario.duration_s, result


def _by_package(stats: pstats.Stats) -> str:
    """Own time summed per ftcnet package (and 'other' for numpy, stdlib, ...)."""
    totals: dict[str, float] = {}
    for (filename, _line, _fn), (_cc, _nc, tt, _ct, _callers) in stats.stats.items():  # type: ignore[attr-defined]
        key = "other"
        if "/ftcnet/" in filename:
            key = "ftcnet." + filename.split("/ftcnet/")[1].split("/")[0].removesuffix(".py")
        elif filename.startswith("<ftcnet "):
            # code the fieldbus generates with exec (codec.py, timing.py)
            key = "ftcnet.fieldbus"
        totals[key] = totals.get(key, 0.0) + tt
    whole = sum(totals.values())
    return "\n".join(
        f"  {k:22s} {v:6.2f} s  {100 * v / whole:5.1f} %"
        for k, v in sorted(totals.items(), key=lambda kv: -kv[1])
    )


def _profile(name: str, top: int = 18) -> str:
    from ftcnet.sim.engine import Engine
    from ftcnet.sim.scenario import load_scenario

    scenario = load_scenario(name)
    prof = cProfile.Profile()
    prof.enable()
    Engine(scenario).run()
    prof.disable()
    buf = io.StringIO()
    stats = pstats.Stats(prof, stream=buf)
    stats.sort_stats("tottime").print_stats(top)
    return "own time per package (cProfile):\n" + _by_package(stats) + "\n" + buf.getvalue()


def _bench_python_control(name: str) -> tuple[float, float]:
    """Three saturated IMC-PD loops in python-control on the scenario's grid.

    Returns (wall time, travel of rope 1 in mm), the second a sanity check that the
    loops moved.
    """
    import control as ct

    from ftcnet.sim.scenario import load_scenario

    sc = load_scenario(name)
    profile = sc.reference.to_profile(sc.duration_s)
    t = np.arange(sc.n_cycles) * sc.period_s
    r = profile.sample_mm(t)
    k = np.array([a.model_k_mm_s_v for a in sc.actuators])
    tau = np.array([a.model_tau_s for a in sc.actuators])
    eps = np.array([a.eps_s for a in sc.actuators])
    kp = 1.0 / (k * eps)  # eq. (10)
    kd = tau / (k * eps)
    u_max = sc.plant.supply_v

    def update(_t: float, x: np.ndarray, u: np.ndarray, _p: dict) -> np.ndarray:
        y, v = x[:3], x[3:]
        volts = np.clip(kp * (u - y) - kd * v, -u_max, u_max)  # eq. (9), D on y
        return np.concatenate([v, (k * volts - v) / tau])

    def output(_t: float, x: np.ndarray, _u: np.ndarray, _p: dict) -> np.ndarray:
        return x[:3]

    sys = ct.nlsys(update, output, inputs=3, outputs=3, states=6, name="three_pd_loops")
    x0 = np.concatenate([np.asarray(sc.plant.initial_length_mm, dtype=float), np.zeros(3)])
    u = np.vstack([r, r, r])
    t0 = time.perf_counter()
    resp = ct.input_output_response(sys, t, u, x0)
    wall = time.perf_counter() - t0
    travel = float(np.ptp(resp.outputs[0]))
    return wall, travel


#: the lossy bus of the false-alarm runs with ``--lossy``: 2 % of the frames dropped,
#: 10 % held back to the next window
LOSSY_BUS = ("bus.drop_prob=0.02", "bus.delay_prob=0.1")


def _fault_free(seed: int, lossy: bool = False) -> tuple[int, int, float]:
    from ftcnet.analysis import score
    from ftcnet.sim.engine import run
    from ftcnet.sim.scenario import load_scenario

    sc = load_scenario("paper_normal", [f"seed={seed}", *(LOSSY_BUS if lossy else ())])
    m = score(run(sc), sc)  # the engine returns no metrics (layering, review finding 6)
    return seed, int(m["false_detections"]), float(m["max_deviation_mm"])


def _false_alarms(n: int, lossy: bool = False) -> None:
    from concurrent.futures import ProcessPoolExecutor

    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=2) as pool:
        rows = list(pool.map(_fault_free, range(1, n + 1), [lossy] * n))
    wall = time.perf_counter() - t0
    false = sum(r[1] for r in rows)
    worst = max(rows, key=lambda r: r[2])
    bus = f" on a lossy bus ({', '.join(LOSSY_BUS)})" if lossy else ""
    print(f"false detections in {n} seeded fault-free runs of paper_normal{bus}: {false} "
          f"(largest deviation {worst[2]:.2f} mm, seed {worst[0]}; delta 25 mm; "
          f"{wall:.1f} s on 2 processes)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", action="append", metavar="NAME",
                    help="a scenario to time (repeatable; default paper_normal and "
                    "paper_fault_paper)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--no-reproduce", action="store_true")
    ap.add_argument("--false-alarm-runs", type=int, default=0, metavar="N")
    ap.add_argument("--lossy", action="store_true",
                    help="the false-alarm runs on a bus that drops and delays frames")
    args = ap.parse_args()

    names = args.scenario or ["paper_normal", "paper_fault_paper"]
    first_wall = 0.0
    for name in names:
        wall, sim_s, result = _bench_engine(name, args.repeat)
        first_wall = first_wall or wall
        frames = result.bus.frames if result is not None else 0  # type: ignore[attr-defined]
        print(f"engine  {name}: {sim_s:g} s simulated in {wall:.3f} s "
              f"(best of {args.repeat}) = {sim_s / wall:.0f}x real time (target >= 300x); "
              f"{frames} frames, {1e6 * wall / (sim_s / 0.01):.1f} us per 10 ms cycle")
        if args.profile:
            print(_profile(name))

    wall = first_wall
    pc_wall, travel = _bench_python_control(names[0])
    print(f"python-control input_output_response, 3 saturated PD loops, same grid: "
          f"{pc_wall:.3f} s ({sim_s / pc_wall:.0f}x real time; rope 1 travels "
          f"{travel:.0f} mm)")
    print(f"ratio python-control / engine wall time ({names[0]}): {pc_wall / wall:.2f}")

    if not args.no_reproduce:
        from ftcnet.analysis.reproduce import CASES, FIGURES, reproduce

        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            reproduce(tmp)
            rep = time.perf_counter() - t0
        n_sc = len({c[1] for c in CASES})
        print(f"ftcnet reproduce end to end ({n_sc} scenarios, Table 2, {len(FIGURES)} "
              f"figures): {rep:.2f} s (target < 15 s)")
    if args.false_alarm_runs > 0:
        _false_alarms(args.false_alarm_runs, args.lossy)


if __name__ == "__main__":
    main()
