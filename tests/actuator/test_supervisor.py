"""Tests of the local supervisor on the plant's faults (ftcnet.plant.faults).

Stated detection delays (reference: 200 mm square wave, 5 s half period, the IR sensor
with 3 mV noise (1-6 mm), fault at 12 s, with a current measurement, and without one for the classes
where the current is evidence): loss of effectiveness (gamma, resistance faults type 1
and 2, friction) within 6 s of the onset, i.e. within 3 s of the first reference step
after it (at 15 s: identification needs excitation); lock-in-place within 2 s; float
within 4 s (at rest the node does not drive; the error the rope's slow drift builds
makes it drive after ~2.5 s); hard-over within 3 s (the speed changes against the
command). Over seeds 0-5 (96 runs) the largest delays were 5.1 s (LoE), 1.2 s (LiP),
2.1 s (float), 1.5 s (hard-over).
"""

from __future__ import annotations

import pytest

from ftcnet.actuator import NodeConfig
from ftcnet.actuator.supervisor import Supervisor
from ftcnet.fieldbus.enums import FaultClass
from ftcnet.plant import (
    FAULT_TYPE_1_OHM,
    FAULT_TYPE_2_OHM,
    Float,
    FrictionIncrease,
    HardOver,
    LockInPlace,
    LossOfEffectiveness,
    ResistanceChange,
)

from .harness import Rig, ramped_square, random_steps, square_reference

ONSET = 12.0
LOE = FaultClass.LOSS_OF_EFFECTIVENESS

CASES = [
    ("resistance type 1", ResistanceChange(actuator=1, onset_s=ONSET,
                                           resistance_ohm=FAULT_TYPE_1_OHM), LOE, 6.0),
    ("resistance type 2", ResistanceChange(actuator=1, onset_s=ONSET,
                                           resistance_ohm=FAULT_TYPE_2_OHM), LOE, 6.0),
    ("loss of effectiveness", LossOfEffectiveness(actuator=1, onset_s=ONSET, gamma=0.5),
     LOE, 6.0),
    ("friction", FrictionIncrease(actuator=1, onset_s=ONSET, viscous_factor=100.0), LOE, 6.0),
    ("lock-in-place", LockInPlace(actuator=1, onset_s=ONSET), FaultClass.LOCK_IN_PLACE, 2.0),
    ("float", Float(actuator=1, onset_s=ONSET), FaultClass.FLOAT, 4.0),
    ("hard-over +", HardOver(actuator=1, onset_s=ONSET, direction=1),
     FaultClass.HARD_OVER, 3.0),
    ("hard-over -", HardOver(actuator=1, onset_s=ONSET, direction=-1),
     FaultClass.HARD_OVER, 3.0),
]


NO_CURRENT = {"resistance type 2", "lock-in-place", "float", "hard-over +"}
PARAMS = [pytest.param(*c, True, id=f"{c[0]}-current") for c in CASES] + [
    pytest.param(*c, False, id=f"{c[0]}-no-current") for c in CASES if c[0] in NO_CURRENT
]


@pytest.mark.parametrize(("name", "fault", "expected", "max_delay_s", "measure_current"),
                         PARAMS)
def test_fault_classified_within_delay(name: str, fault: object, expected: FaultClass,
                                       max_delay_s: float, measure_current: bool) -> None:
    rig = Rig(faults=[fault], ir_noise_v=0.003, seed=2, measure_current=measure_current)
    _assert_classified(rig, expected, max_delay_s)


def _assert_classified(rig: Rig, expected: FaultClass, max_delay_s: float) -> None:
    """Run the square wave past the onset: node 1 healthy until the onset, then exactly
    ``expected``, within the delay, and it stays (persistence: no toggling); the other
    nodes healthy throughout."""
    history: list[tuple[float, FaultClass]] = []

    def watch(r: Rig) -> None:
        h = r.nodes[0].health
        if not history or history[-1][1] != h:
            history.append((r.t, h))
        assert r.nodes[1].health == FaultClass.HEALTHY
        assert r.nodes[2].health == FaultClass.HEALTHY

    rig.run(ONSET + max_delay_s + 4.0, square_reference(400.0, 600.0, 5.0), watch)
    assert history[0][1] == FaultClass.HEALTHY
    assert len(history) == 2, history
    t_detect, cls = history[1]
    assert cls == expected
    assert ONSET < t_detect <= ONSET + max_delay_s


@pytest.mark.parametrize("seed", range(7))
def test_no_misclassification_in_fault_free_runs(seed: int) -> None:
    # 7 seeded crane runs x 3 nodes = 21 independent node runs of 150 s (each node its
    # own winch spread and sensor-noise seed), IR sensor with 3 mV noise (1-6 mm rms
    # over the range); odd seeds: random steps between 250 and 1200 mm every 4-20 s,
    # even seeds: the shipped scenarios' 300-900 mm square wave with 60 mm/s ramps
    # (long steady motion: the payload's current only). benchmarks/
    # actuator_false_alarms.py runs 20 crane runs (60 node runs) of both kinds.
    rig = Rig(ir_noise_v=0.003, seed=100 + seed)
    if seed % 2 == 0:
        ref = ramped_square(300.0, 900.0, 40.0, 60.0, 5.0)
    else:
        ref = random_steps(seed, 150.0)
    rig.run(150.0, ref, _all_healthy)
    assert all(n.supervisor.changes == 0 for n in rig.nodes)


def _all_healthy(r: Rig) -> None:
    for n in r.nodes:
        assert n.health == FaultClass.HEALTHY, (r.t, n.node_id, n.health)


def test_persistence_and_hysteresis_on_synthetic_indications() -> None:
    # The class changes only after persistence_s of consistent indications, back only
    # after recovery_s, and the LoE band between loe_exit and loe_enter keeps the class.
    cfg = NodeConfig(persistence_s=0.9, recovery_s=1.8, rls_window_s=0.3)
    sup = Supervisor(cfg)
    per_window = cfg.window_cycles

    def window(tau_hat: float) -> bool:
        changed = False
        for _ in range(per_window):
            if sup.add_sample(0.0, 0.0, None):
                changed |= sup.close_window(9.43, tau_hat, 90.0)
        return changed

    # two LoE windows (0.6 s) are not enough, the third (0.9 s) is
    assert not window(6.0) and not window(6.0)
    assert window(6.0) and sup.state == LOE
    # inside the hysteresis band (|dtau|/tau = 0.2 between 0.12 and 0.25): stays LoE
    for _ in range(20):
        assert not window(4.8)
    # healthy indications for 5 windows (1.5 s < 1.8 s) do not clear it, the 6th does
    for _ in range(5):
        assert not window(4.1)
    assert window(4.1) and sup.state == FaultClass.HEALTHY
    # an isolated LoE window amid healthy ones never changes the class
    for _ in range(10):
        assert not window(6.0)
        assert not window(4.0)


def test_without_encoder_no_false_alarm_and_hard_over_found() -> None:
    # No encoder: the speed is the observer's estimate from the IR length; the tests
    # comparing speed changes with the model are off and identification is off
    # (confidence 0), so loss of effectiveness and lock-in-place are not classified
    # (a documented limitation); hard-over still is, and nothing is misclassified.
    rig = Rig(ir_noise_v=0.003, seed=7, encoder=False)
    rig.run(60.0, ramped_square(300.0, 900.0, 40.0, 60.0, 5.0), _all_healthy)
    assert all(n.ident.confidence_pct() == 0.0 for n in rig.nodes)
    rig = Rig(faults=[HardOver(actuator=1, onset_s=ONSET, direction=1)], ir_noise_v=0.003,
              seed=2, encoder=False)
    seen: set[FaultClass] = set()
    rig.run(ONSET + 12.0, square_reference(400.0, 600.0, 5.0),
            lambda r: seen.add(r.nodes[0].health))
    assert seen == {FaultClass.HEALTHY, FaultClass.HARD_OVER}
    assert rig.nodes[0].health == FaultClass.HARD_OVER


def test_a_window_is_a_span_of_time_with_the_voltage_weighted_by_it() -> None:
    # A still rope (v = 0), no current measurement: 10 cycles of one period at 0 V, then
    # cycles of 2T (a SYNC lost before each) at 5 V. The 0.3 s window is full after the
    # 20th cycle (10 T + 10 x 2T = 30 T), and its mean voltage is the time average
    # (10 x 0 + 20 x 5) / 30 = 3.33 V >= stall_voltage_v = 3 V: the node drives and the
    # rope does not move, lock-in-place. Counted per cycle, the window would still be
    # open (20 of 30 cycles) and its mean 2.5 V would not be driving.
    cfg = NodeConfig()
    assert cfg.window_cycles == 30 and cfg.stall_voltage_v == 3.0
    sup = Supervisor(cfg)
    T = cfg.period_s
    full = [sup.add_sample(0.0, 0.0, None, dt_s=T) for _ in range(10)]
    full += [sup.add_sample(5.0, 0.0, None, dt_s=2.0 * T) for _ in range(10)]
    assert full == [False] * 19 + [True]
    sup.close_window(9.43, 4.0, 0.0)
    assert sup.indication == FaultClass.LOCK_IN_PLACE
    # the same voltages one period each: a mean of 2.5 V after 20 cycles, the window
    # still open, and over 30 cycles (10 more at 0 V) 50 / 30 = 1.67 V: not driving
    sup2 = Supervisor(cfg)
    full = [sup2.add_sample(0.0, 0.0, None) for _ in range(10)]
    full += [sup2.add_sample(5.0, 0.0, None) for _ in range(10)]
    full += [sup2.add_sample(0.0, 0.0, None) for _ in range(10)]
    assert full == [False] * 29 + [True]
    sup2.close_window(9.43, 4.0, 0.0)
    assert sup2.indication != FaultClass.LOCK_IN_PLACE


# The cases of test_fault_classified_within_delay on a bus that loses 12 % of the SYNCs
# (about the rate of bus.drop_prob=0.02 with bus.delay_prob=0.1, where a held-back SYNC
# is a lost cycle): the same classes within the same delays. Before the windows took
# samples of 2T and 3T with their length, a 30-cycle window without a lost SYNC was
# rare (0.88^30 = 2 %) and none of these was classified.
LOSSY = ["resistance type 1", "resistance type 2", "lock-in-place", "float", "hard-over +",
         "hard-over -"]


@pytest.mark.parametrize(("name", "fault", "expected", "max_delay_s"),
                         [pytest.param(*c, id=c[0]) for c in CASES if c[0] in LOSSY])
def test_fault_classified_within_delay_with_lost_syncs(
    name: str, fault: object, expected: FaultClass, max_delay_s: float
) -> None:
    # (own_clock=False: no SYNC, no cycle, as the HIL rig's node runs; with its own
    # clock a node runs the lost SYNC's cycle: test_a_lost_sync_changes_nothing_...)
    rig = Rig(faults=[fault], ir_noise_v=0.003, seed=2, sync_loss=0.12,
              configs=NodeConfig(own_clock=False))
    _assert_classified(rig, expected, max_delay_s)
    assert rig.syncs_lost > 0.1 * rig.cycle
    assert rig.nodes[0].counters["sync_gaps"] > 0.09 * rig.cycle


@pytest.mark.parametrize("seed", [0, 1])
def test_no_misclassification_with_lost_syncs(seed: int) -> None:
    # test_no_misclassification_in_fault_free_runs (both references) with 12 % of the
    # SYNCs lost: nothing is classified, and the nodes identify their winches with
    # confidence all the same (seeds 0-9 checked when this was written: no class
    # change, confidence 95-98 %).
    rig = Rig(ir_noise_v=0.003, seed=100 + seed, sync_loss=0.12,
              configs=NodeConfig(own_clock=False))
    if seed % 2 == 0:
        ref = ramped_square(300.0, 900.0, 40.0, 60.0, 5.0)
    else:
        ref = random_steps(seed, 150.0)
    rig.run(150.0, ref, _all_healthy)
    assert rig.syncs_lost > 0.1 * rig.cycle
    assert all(n.supervisor.changes == 0 for n in rig.nodes)
    assert all(n.ident.confidence_pct() > 50.0 for n in rig.nodes)


def test_a_lost_sync_changes_nothing_on_the_nodes_own_clock() -> None:
    # With its own clock (the default) a node runs the cycle of a period whose SYNC was
    # lost when that period's CMD comes, before taking it: the order of a period with
    # its SYNC. So 12 % of the SYNCs lost leave every voltage bit for bit that of the
    # lossless rig, and no sample spans 2T (docs/design.md §19.6).
    ref = ramped_square(300.0, 900.0, 40.0, 60.0, 5.0)
    volts: list[list[float]] = []
    rigs = []
    for loss in (0.0, 0.12):
        fault = ResistanceChange(actuator=1, onset_s=20.0, resistance_ohm=FAULT_TYPE_1_OHM)
        rig = Rig(faults=[fault], ir_noise_v=0.003, seed=2, sync_loss=loss)
        v: list[float] = []
        rig.run(40.0, ref, lambda r, v=v: v.extend(n.u_v for n in r.nodes))
        volts.append(v)
        rigs.append(rig)
    assert rigs[1].syncs_lost > 0.1 * rigs[1].cycle
    assert volts[1] == volts[0]
    node = rigs[1].nodes[0]
    assert node.counters["sync_gaps"] == 0
    assert node.counters["own_clock_cycles"] == rigs[1].syncs_lost
    assert node.health == rigs[0].nodes[0].health == FaultClass.LOSS_OF_EFFECTIVENESS


# --- the sample-by-sample float and hard-over tests (docs/design.md §18.8) -------------
# NodeConfig's nominal motor: R_n = model_resistance_ohm, Ke_n = ke_v_s_rad; the
# electrical equation u = R i + Ke w gives the current a healthy motor draws.


def _feed(sup: Supervisor, samples: list[tuple[float, float, float]]) -> int | None:
    """Feed (u, i, w) samples; the 1-based index of the sample after which the class
    changed (the window closing at once), or None."""
    for n, (u, i, w) in enumerate(samples, 1):
        if sup.add_sample(u, 0.0, i, w) and sup.close_window(9.43, 4.0, 90.0):
            return n
    return None


def test_an_open_circuit_is_a_float_after_fast_total_s() -> None:
    cfg = NodeConfig()
    n = round(cfg.fast_total_s / cfg.period_s)  # 15 samples of 0.01 s
    # a 4 V command at rest: the equation expects 4 / R_n = 0.26 A, the sensor reads 0
    sup = Supervisor(cfg)
    assert _feed(sup, [(4.0, 0.0, 0.0)] * 40) == n and sup.state == FaultClass.FLOAT
    # one sample with a current (noise) takes three back: 5 + 1 + (15 - 2) samples
    sup = Supervisor(cfg)
    seq = [(4.0, 0.0, 0.0)] * 5 + [(4.0, 0.01, 0.0)] + [(4.0, 0.0, 0.0)] * 40
    assert _feed(sup, seq) == 5 + 1 + (n - 2)


def test_a_rail_against_the_command_is_a_hard_over_after_fast_total_s() -> None:
    cfg = NodeConfig()
    n = round(cfg.fast_total_s / cfg.period_s)
    r_n, ke = cfg.model_resistance_ohm, cfg.ke_v_s_rad
    # the command -2 V, the driver stuck at +12 V: at 100 rad/s the current is
    # (12 - Ke w) / R_n, and u_eff = R_n i + Ke w = 12 V
    w = 100.0
    i = (12.0 - ke * w) / r_n
    sup = Supervisor(cfg)
    assert _feed(sup, [(-2.0, i, w)] * 40) == n and sup.state == FaultClass.HARD_OVER
    # the same 12 V under a 1 V command (below stall_voltage_v, 3 V): a hard-over too
    sup = Supervisor(cfg)
    assert _feed(sup, [(1.0, i, w)] * 40) == n and sup.state == FaultClass.HARD_OVER


def test_a_half_resistance_fault_accelerating_is_no_fast_hard_over() -> None:
    # R = R_n / 2 under a 6 V command while the motor speeds up: u_eff = R_n i + Ke w
    # reads (R_n - R) i above the command, 35 % of the supply and more (the window
    # test's "above the command" case), but along the command: the sample-by-sample
    # test leaves it to the window (the shipped paper_fault_none raised a false
    # hard-over sample by sample with it)
    cfg = NodeConfig()
    r_n, ke = cfg.model_resistance_ohm, cfg.ke_v_s_rad
    r = r_n / 2
    samples = []
    for k in range(60):
        w = 2.0 * k  # rad/s, accelerating
        i = (6.0 - ke * w) / r
        ue = r_n * i + ke * w
        samples.append((6.0, i, w))
        if k < 30:
            assert 0.7 * 12.0 <= ue <= 1.25 * 12.0 and ue - 6.0 >= 0.35 * 12.0
    sup = Supervisor(cfg)
    for u, i, w in samples:
        if sup.add_sample(u, 0.0, i, w):
            sup.close_window(9.43, 4.0, 90.0)
        assert sup._fast is None
    assert sup.state != FaultClass.HARD_OVER


def _window_samples(u0: float, u1: float, n: int, current: object) -> list[tuple]:
    """``n`` samples of a command drifting from ``u0`` to ``u1``: (u, i, w) with
    ``current(u) -> (i, w)``."""
    out = []
    for k in range(n):
        u = u0 + (u1 - u0) * k / (n - 1)
        out.append((u, *current(u)))
    return out


def test_a_resistance_drop_read_with_the_nominal_r_is_no_hard_over() -> None:
    """Fault type 1 (the circuit at 8 ohm, 0.52 R_n) under a 5.0-5.5 V command: by the
    nominal R the motor gets u_eff = R_n i + Ke w = 9.2-10.2 V, at a rail of the 12 V supply,
    35 % of it above the command, steady within 20 % of it: the window's old test took
    it for a hard-over along the command (on a 10 % lossy bus, paper_fault_none, the
    drive was cut at 31.08 s: J +2400 %). The command varies and u_eff follows it
    (R_n / R times as much): a driver stuck at a rail does not."""
    cfg = NodeConfig()
    r_n, ke = cfg.model_resistance_ohm, cfg.ke_v_s_rad
    r, um = 8.0, cfg.u_max_v
    w = 0.5 / ke  # the rope at speed: Ke w = 0.5 V

    def motor(u: float) -> tuple[float, float]:
        return (u - ke * w) / r, w

    samples = _window_samples(5.0, 5.5, cfg.window_cycles, motor) * 4
    for u, i, w_ in samples:
        ue = r_n * i + ke * w_
        assert 0.7 * um <= ue <= 1.25 * um and abs(ue) - abs(u) >= 0.35 * um
    sup = Supervisor(cfg)
    for u, i, w_ in samples:
        if sup.add_sample(u, 40.0, i, w_):  # the rope moving at 40 mm/s
            sup.close_window(9.43, 4.0, 90.0)
        assert sup.state != FaultClass.HARD_OVER


def test_a_rail_along_the_command_deaf_to_it_is_a_hard_over() -> None:
    """The shipped hard_over: the driver at +12 V while the command drifts from 6.4 V
    to 5.3 V (the loop easing off a rope that runs ahead): u_eff stays at 12 V within
    its noise, 0.1 V, while the command moved 1 V: a hard-over by the window test."""
    cfg = NodeConfig()
    r_n, ke = cfg.model_resistance_ohm, cfg.ke_v_s_rad
    w = 100.0
    i12 = (12.0 - ke * w) / r_n
    k = [0]

    def stuck(_u: float) -> tuple[float, float]:
        k[0] += 1
        return i12 + 0.003 * (-1) ** k[0], w  # the current sensor's noise, 3 mA

    sup = Supervisor(cfg)
    changed = None
    for n, (u, i, w_) in enumerate(_window_samples(6.4, 5.3, 3 * cfg.window_cycles, stuck)):
        # the rope runs ahead at 110 mm/s (not still: no lock-in-place)
        if sup.add_sample(u, 110.0, i, w_) and sup.close_window(9.43, 4.0, 90.0):
            changed = n
            break
    assert changed is not None and sup.state == FaultClass.HARD_OVER


def _diagnosed_gain_loss(cfg: NodeConfig) -> Supervisor:
    """A supervisor that diagnosed a loss of effectiveness from the electrical
    evidence (the settled estimates: effectiveness off by 49 %)."""
    r_n, ke = cfg.model_resistance_ohm, cfg.ke_v_s_rad
    w = 200.0
    i = 0.05  # a healthy motor's current at 6 V: (6 - Ke w) / R_n
    u = r_n * i + ke * w
    sup = Supervisor(cfg)
    for _ in range(20 * cfg.window_cycles):
        if sup.add_sample(u, cfg.rope_mm_per_rad * w, i, w):
            sup.close_window(4.8, 4.0, 90.0, electrical=(0.0, 0.49))
        if sup.state == FaultClass.LOSS_OF_EFFECTIVENESS:
            return sup
    raise AssertionError("no loss of effectiveness diagnosed")


def _coasting_windows(cfg: NodeConfig, segments: list[tuple[float, float, float, float]],
                      r_hat: float | None, ke_hat: float | None) -> list[FaultClass]:
    """The class after each window of a rope at 43 mm/s (w = 259 rad/s), after a
    diagnosed loss of effectiveness. ``segments``: ``(gamma, u0, u1, seconds)``, the
    command moving from ``u0`` to ``u1`` and back every window, the current that of a
    motor that gets ``gamma u`` (gamma 0: an open circuit), with the sensor's noise
    (2 mA)."""
    r_n, ke, n = cfg.model_resistance_ohm, cfg.ke_v_s_rad, cfg.window_cycles
    w = 43.0 / cfg.rope_mm_per_rad
    states = []
    sup = _diagnosed_gain_loss(cfg)
    k = 0
    for gamma, u0, u1, seconds in segments:
        for _ in range(round(seconds / cfg.period_s)):
            x = (k % n) / (n - 1)
            u = u0 + (u1 - u0) * (x if (k // n) % 2 == 0 else 1.0 - x)
            i = (gamma * u - ke * w) / r_n if gamma > 0.0 else 0.0
            i += 0.002 * (-1) ** k
            if sup.add_sample(u, 43.0, i, w, None, r_hat, ke_hat):
                sup.close_window(4.8, 4.0, 90.0)
                states.append(sup.state)
            k += 1
    return states


def test_a_gain_fault_coasting_at_zero_current_stays_a_loss_of_effectiveness() -> None:
    """Envelope draw 12432 under `paper` (gamma 0.51 on actuator 1 at 35.8 s, lowering
    at 43 mm/s): 2.5 s after its diagnosis the loop's command had risen to
    ``Ke w / gamma`` = 8.7-9.1 V, where the motor draws no current (the sensor read
    -12..+4 mA, three windows), and the open-circuit test took it for a float 1 s
    later, with the expected current of a resistance estimate that had stopped at R
    14.4 ohm, Ke 0.0301 V s/rad (it skips samples below its minimum current): (9 V -
    Ke w) / R = 75 mA. One effectiveness, gamma u = R_n i + Ke_n w, fits such a window
    to the sensor's noise; the command moves too little (0.4 V) for an open circuit to
    show against that fit, so the diagnosed class is kept for persistence_s, and the
    coast ends before (the loop moves the command on, the current returns)."""
    cfg = NodeConfig()
    ke = cfg.ke_v_s_rad
    w = 43.0 / cfg.rope_mm_per_rad
    gamma = 0.51
    u_zero = ke * w / gamma  # the command at which this motor draws no current
    assert 8.5 < u_zero < 9.1
    # the stale estimate expects 5 times float_current_a and more: an open circuit by
    # the window test's expected current
    r_st, ke_st = 14.4, 0.0301
    assert (u_zero - ke_st * w) / r_st >= 5.0 * cfg.float_current_a
    coast = (gamma, u_zero - 0.2, u_zero + 0.2, 0.9)
    on = (gamma, u_zero + 1.0, u_zero + 1.4, 2.1)  # 33-46 mA: no open circuit
    stay = _coasting_windows(cfg, [coast, on], r_st, ke_st)
    assert len(stay) == 10 and set(stay) == {FaultClass.LOSS_OF_EFFECTIVENESS}


@pytest.mark.parametrize(("u0", "u1", "latest_s"), [
    # a command swinging 3 V in a window: gamma std(u) / R_n is 3 times the threshold,
    # no effectiveness fits an open circuit: a float after persistence_s
    (7.5, 10.5, 1.0),
    # a steady command (0.4 V) and a saturated one: an open circuit reads as a gain
    # fault's coast; the class is kept for persistence_s, then persistence_s more
    (8.7, 9.1, 2.0),
    (12.0, 12.0, 2.0),
])
def test_an_open_circuit_after_a_loss_of_effectiveness_is_a_float(
        u0: float, u1: float, latest_s: float) -> None:
    cfg = NodeConfig()
    w_s = cfg.window_cycles * cfg.period_s
    states = _coasting_windows(cfg, [(0.0, u0, u1, 4.0)], None, None)
    first = states.index(FaultClass.FLOAT)
    assert (first + 1) * w_s <= latest_s + 2 * w_s  # a window's slack each way
    assert set(states[first:]) == {FaultClass.FLOAT}
