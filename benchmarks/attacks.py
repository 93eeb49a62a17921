"""Attacks on the bus against SecOC: the figures of the README (docs/design.md §20).

Run from the repository root::

    .venv/bin/python benchmarks/attacks.py [--duration 60]

Runs paper_normal (fault-free: any isolation is wrong) once without an attack and
once per attack of the table below, with the shipped scenarios' SecOC (test key
file), and once with the issue's forged CMD_2 without SecOC. Prints per run the attack
frames sent, the rejections by reason, the genuine frames accepted against the
attack-free run, whether the trajectory is the attack-free one bit for bit, the
isolations and the largest spread of the three ropes.
"""

from __future__ import annotations

import argparse

import numpy as np

ATTACKS = {
    "forge CMD_2 ref 1500 mm": ('{kind="forge", message="CMD_2", start_s=20.0, '
                                'end_s=50.0, signals={reference_mm=1500.0}}'),
    "forge STATUS_1": ('{kind="forge", message="STATUS_1", start_s=20.0, end_s=50.0, '
                       'signals={length_mm=1400.0, perf_index_mm_s=4000.0}}'),
    "forge HEARTBEAT_2 STOPPED": ('{kind="forge", message="HEARTBEAT_2", start_s=20.0, '
                                  'end_s=50.0, signals={node_state=4}}'),
    "forge SYNC": '{kind="forge", message="SYNC", start_s=20.0, end_s=50.0, signals={cycle=7}}',
    "replay CMD_2 (lag 3 s)": ('{kind="replay", message="CMD_2", start_s=20.0, end_s=50.0, '
                               'lag_s=3.0}'),
    "replay STATUS_3 (lag 0.5 s)": ('{kind="replay", message="STATUS_3", start_s=20.0, '
                                    'end_s=50.0, lag_s=0.5}'),
    "flood STATUS_1 (20/cycle)": ('{kind="flood", message="STATUS_1", start_s=20.0, '
                                  'end_s=30.0, rate=20}'),
    "counter-steal CMD_1": ('{kind="counter-steal", message="CMD_1", start_s=20.0, '
                            'end_s=50.0, skip=1}'),
    "counter-steal STATUS_2 (+3)": ('{kind="counter-steal", message="STATUS_2", '
                                    'start_s=20.0, end_s=50.0, skip=3}'),
}
REASONS = ("bad_mac", "replay", "unauthenticated", "unpaired")


def _spread(res) -> float:  # type: ignore[no-untyped-def]
    y = np.vstack([res.traces[f"y{n}_mm"] for n in (1, 2, 3)])
    return float(np.ptp(y, axis=0).max())


def main() -> None:
    """Run the table and print it."""
    from ftcnet.sim import load_scenario
    from ftcnet.sim.engine import Engine
    from ftcnet.sim.scenario import Scenario

    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=60.0)
    args = ap.parse_args()
    dur = [f"duration_s={args.duration:g}"]

    def run(extra, secoc=True):  # type: ignore[no-untyped-def]
        sc = load_scenario("paper_normal", [*dur, *extra])
        if not secoc:
            d = sc.model_dump(mode="json")
            d["bus"]["secoc"] = None
            sc = Scenario.from_mapping(d)
        return Engine(sc).run()

    ref = run([])
    sec0 = ref.bus.security
    print(f"paper_normal, {args.duration:g} s, attack-free: {sec0['accepted']} frames "
          f"accepted, spread {_spread(ref):.1f} mm, load {ref.bus.load_pct_mean:.1f} %")
    print(f"{'attack':<30} {'sent':>6} {'rejected':>9} {'by reason':<42} {'genuine':>8} "
          f"{'same traj.':>10} {'isol.':>5} {'spread':>7}")
    for name, spec in ATTACKS.items():
        res = run([f"bus.attacks=[{spec}]"])
        s = res.bus.security
        rej = sum(s[r] for r in REASONS)
        same = all(np.array_equal(ref.traces[k], res.traces[k], equal_nan=True)
                   for k in ref.traces)
        iso = sum(1 for e in res.events if e.kind == "isolation")
        by = ", ".join(f"{r} {s[r]}" for r in REASONS if s[r])
        print(f"{name:<30} {s['attack_frames']:>6} {rej:>9} {by:<42} "
              f"{s['accepted'] - sec0['accepted']:>+8} {same!s:>10} {iso:>5} "
              f"{_spread(res):>6.1f}")
    res = run([f"bus.attacks=[{ATTACKS['forge CMD_2 ref 1500 mm']}]"], secoc=False)
    iso = [e.node for e in res.events if e.kind == "isolation"]
    print(f"without SecOC, forge CMD_2: spread {_spread(res):.1f} mm, isolated nodes "
          f"{sorted(set(iso))}, r2 = {res.traces['r2_mm'][int(30 / 0.01)]:.0f} mm at 30 s")


if __name__ == "__main__":
    main()
