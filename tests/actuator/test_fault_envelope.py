"""Regression tests of the node-side defects over the fault envelope (issue 14).

Each is a short run of a shipped scenario with a fault swapped in. The bounds are the
issue's targets (detection times, 60 mm of rope after a hard-over, a watchdog of 3
cycles) or physical facts of the winch (a loss of effectiveness scales the velocity
gain, the time constant is proportional to the circuit resistance).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ftcnet.actuator import NodeConfig
from ftcnet.actuator.node import LOE_CODES, WATCHDOG_CODE
from ftcnet.fieldbus.enums import FaultClass, Mode, NodeState
from ftcnet.sim import load_scenario
from ftcnet.sim.engine import Engine
from ftcnet.sim.result import Result

from .harness import Rig, ramped_square

K_N, TAU_N, R_N = 9.43, 4.0, 15.5


def _run(faults: str, duration_s: float, strategy: str = "local",
         base: str = "paper_fault_local") -> tuple[Engine, Result]:
    eng = Engine(load_scenario(base, (
        f"duration_s={duration_s}", "windows=[]", f"faults={faults}",
        f'coordinator.strategy="{strategy}"',
    )))
    return eng, eng.run()


def _diagnoses(res: Result, node: int) -> list[tuple[float, int, int]]:
    return [(e.t_s, int(e.fault_class or 0), int(e.data["fault_code"]))
            for e in res.events if e.kind == "diagnosis" and e.node == node]


def test_a_0_75x_resistance_fault_is_detected_and_reported() -> None:
    # The missed fault of the issue: 11.625 ohm (0.75 x 15.5) on actuator 1 at 30 s.
    # R' of the electrical equation drops 25 %, five times r_enter (5 %): a loss of
    # effectiveness of the resistance kind within the LoE class's p95 target (3 s),
    # reported by EMCY before the local retuning acts on it.
    eng, res = _run('[{kind="resistance", actuator=1, onset_s=30.0, resistance_ohm=11.625}]',
                    36.0)
    d = _diagnoses(res, 1)
    assert d, "no EMCY from node 1"
    t, cls, code = d[0]
    assert cls == FaultClass.LOSS_OF_EFFECTIVENESS
    assert code & 0xFFF0 == LOE_CODES["resistance"]
    assert 30.0 < t <= 33.0
    node = eng.nodes[0]
    assert node.local_gains is not None  # accommodated
    # the electrical model: tau in proportion to R (the friction-free DC motor)
    k, tau = node.measurement.electrical_model()
    assert tau == pytest.approx(TAU_N * 0.75, rel=0.08)
    assert k == pytest.approx(K_N, rel=0.01)


def test_a_loss_of_effectiveness_is_told_from_a_resistance_fault() -> None:
    # gamma = 0.5 on actuator 2 at 40 s: the node's commanded voltage reaches the motor
    # halved, so R' and Ke' of u = R i + Ke w both double (R_hat read 31 ohm before).
    # The node classifies a gain fault, models k = gamma k_n with tau unchanged, never
    # a hard-over, and reports the speed it can reach (gamma k_n 12 V ~ 57 mm/s, below
    # the 60 mm/s ramp: the others must slow to it).
    # (The kind needs the rope at speed: a first EMCY of the loss of effectiveness
    # within the LoE class's 3 s, the gain kind's when the next ramp has shown it.)
    eng, res = _run('[{kind="loss_of_effectiveness", actuator=2, onset_s=40.0, gamma=0.5}]',
                    54.0)
    d = _diagnoses(res, 2)
    assert d and d[0][1] == FaultClass.LOSS_OF_EFFECTIVENESS and d[0][0] - 40.0 <= 3.0
    assert any(code & 0xFFF0 == LOE_CODES["gain"] for _, _, code in d)
    assert all(cls != FaultClass.HARD_OVER for _, cls, _ in d)
    node = eng.nodes[1]
    k, tau = node.measurement.electrical_model()
    # within the spread of Ke (3 %) and of what 8 s at the rails tell the estimate
    assert k == pytest.approx(0.5 * K_N, rel=0.12)
    assert tau == pytest.approx(TAU_N, rel=0.12)
    assert node.achievable_speed_mm_s == pytest.approx(0.5 * K_N * 12.0, rel=0.12)
    assert node.achievable_speed_mm_s < 60.0


def test_a_half_gain_fault_is_not_taken_for_a_float_under_the_paper_strategy() -> None:
    # Envelope draw 12432 (gamma 0.508 on actuator 1 at 35.8 s, the campaign's paper
    # settings): under the paper's slow retuned loops the command rose to Ke w / gamma
    # while lowering at 43 mm/s, where the motor draws no current, and node 1 went from
    # a loss of effectiveness to a float at 39.6 s (the resistance estimate had stopped
    # below its minimum current, so the open-circuit test expected 75 mA). The class
    # stays a loss of effectiveness (Supervisor._coasting_gain, docs/design.md §18.8).
    eng = Engine(load_scenario("paper_normal", (
        "duration_s=42", "windows=[]", "seed=12432",
        'faults=[{kind="loss_of_effectiveness", actuator=1, onset_s=35.85, gamma=0.51}]',
        'coordinator.strategy="paper"', "coordinator.evaluation_period_s=0.25",
        "coordinator.rho_s=2.5", 'coordinator.repeat="receding"', "coordinator.w1=0.0",
    )))
    res = eng.run()
    classes = [e.fault_class for e in res.events if e.kind == "classification"]
    assert classes and set(classes) == {FaultClass.LOSS_OF_EFFECTIVENESS}
    d = _diagnoses(res, 1)
    assert d and d[0][0] - 35.85 <= 1.0  # the LoE class's median target
    assert eng.nodes[0].health == FaultClass.LOSS_OF_EFFECTIVENESS


def test_an_intermittent_fault_ends_and_returns_as_fast() -> None:
    # A resistance fault (2x) on actuator 1, on 30-45 s, off, on again from 60 s. The
    # end is detected and reported (EMCY HEALTHY; nothing was logged before) sooner
    # than the 5.4 s the faulty tuning was kept before, the nominal tuning comes back
    # with it, and the re-onset is diagnosed within 0.5 s of the first onset's delay
    # (the issue: 6.4 s against 2.7 s before).
    faults = ('[{kind="resistance", actuator=1, onset_s=30.0, end_s=45.0, resistance_ohm=31.0},'
              ' {kind="resistance", actuator=1, onset_s=60.0, resistance_ohm=31.0}]')
    eng, res = _run(faults, 66.0)
    d = _diagnoses(res, 1)
    first = next(t for t, c, _ in d if c == FaultClass.LOSS_OF_EFFECTIVENESS and t > 30.0)
    end = next(t for t, c, code in d if c == FaultClass.HEALTHY and code == 0 and t > 45.0)
    again = next(t for t, c, _ in d if c == FaultClass.LOSS_OF_EFFECTIVENESS and t > 60.0)
    assert end - 45.0 < 5.4
    assert again - 60.0 <= (first - 30.0) + 0.5
    # between the end and the re-onset the node ran its nominal gains
    eps = res.traces["eps1_s"]
    t = res.traces["t_s"]
    assert np.all(np.isfinite(eps[(t > end + 0.1) & (t < 60.0)]))
    assert eng.nodes[0].local_gains is not None  # retuned again for the re-onset


def test_the_estimate_restarts_at_the_healthy_reference_when_a_fault_clears() -> None:
    # An intermittent 0.52x resistance fault (8.05 ohm) on actuator 1, 51.3-66.3 s and
    # again from 73.6 s (an envelope draw, seed 13651). The fault's end shows in the
    # residual at once, but the resistance estimate, left to converge back on its own,
    # moves only in the few accelerations that excite R: it froze 15 % off at 71.4 s,
    # read as settled, and the node declared a new resistance fault at 71.99 s, before
    # the fault came back; the re-onset then raised no EMCY at all. Back to healthy on
    # the residual's evidence, the estimate restarts at the healthy reference: no
    # diagnosis between the end and the re-onset, and the re-onset is diagnosed within
    # the LoE class's p95 target (3 s).
    faults = ('[{kind="resistance", actuator=1, onset_s=51.3, end_s=66.3, resistance_ohm=8.05},'
              ' {kind="resistance", actuator=1, onset_s=73.6, resistance_ohm=8.05}]')
    eng = Engine(load_scenario("paper_normal", (
        "duration_s=77.0", "windows=[]", f"faults={faults}", "seed=13651",
        'coordinator.strategy="combined"')))
    res = eng.run()
    d = _diagnoses(res, 1)
    end = next(t for t, c, code in d if c == FaultClass.HEALTHY and code == 0 and t > 66.3)
    assert end < 73.6
    assert [(t, c) for t, c, _ in d if end < t < 73.6] == []
    again = [t for t, c, _ in d if c == FaultClass.LOSS_OF_EFFECTIVENESS and t > 73.6]
    assert again and again[0] - 73.6 <= 3.0
    r_hat = eng.nodes[0].measurement.resistance.theta[0]
    assert r_hat == pytest.approx(8.05, rel=0.1)  # the faulty circuit, identified again


def test_a_hard_over_is_cut_within_60_mm() -> None:
    # A hard-over (+supply) on actuator 1 at 30 s, mid-ramp. The node sees the
    # electrical equation give ~12 V for a smaller command, classifies it (first, no
    # loss of effectiveness before it), opens the safe-torque-off contactor and
    # engages the brake: the rope travels <= 60 mm after the onset (the bound).
    eng, res = _run('[{kind="hard_over", actuator=1, onset_s=30.0, direction=1}]', 40.0)
    d = _diagnoses(res, 1)
    assert d and d[0][1] == FaultClass.HARD_OVER
    t = res.traces["t_s"]
    y = res.traces["y1_mm"]
    i0 = int(np.searchsorted(t, 30.0))
    assert np.max(np.abs(y[i0:] - y[i0])) <= 60.0
    assert eng.nodes[0].safe_state == (True, True, "hard_over")
    assert eng.crane.safety(0) == (True, True)
    assert eng.crane.current_a[0] == 0.0


def test_a_float_is_held_by_the_brake() -> None:
    # A float (the driver opens) on actuator 3 at 32 s: no current although the
    # equation asks for one; the node engages the brake and the rope stays put.
    eng, res = _run('[{kind="float", actuator=3, onset_s=32.0}]', 40.0)
    d = _diagnoses(res, 3)
    # found sample by sample: fast_total_s (0.15 s) and the cycle of the EMCY
    assert d and d[0][1] == FaultClass.FLOAT and d[0][0] - 32.0 <= 0.17
    t = res.traces["t_s"]
    y = res.traces["y3_mm"]
    after = y[t >= d[0][0] + 0.05]
    assert np.ptp(after) == 0.0  # the drum does not turn
    assert eng.nodes[2].safe_state[1]


def test_the_watchdog_holds_a_node_that_misses_its_cmds() -> None:
    # The coordinator stops sending CMD but its SYNCs arrive (alive, this node's
    # command stale): after cmd_stale_cycles = 10 cycles without one (the cycle after
    # the last CMD still has it: the 11th step) the node engages its brake, applies
    # 0 V, reports EMCY 0x8130 (CiA 301: life guard) with node state STOPPED; a CMD
    # again resumes it.
    rig = Rig(configs=NodeConfig(strategy="none"), seed=4)
    rig.keep_frames = True
    rig.run(12.0, ramped_square(400.0, 700.0, 20.0, 60.0, 2.0))
    node = rig.nodes[0]
    assert node.safe_state == (False, False, "")
    rig.cmd_every = 10**9  # the reference is held: no CMD is sent any more
    rig._last_cmd = (500.0, rig.mode, rig.faulty_node, rig.fault_class, rig.iteration)
    n_sent = len(rig.sent[0])
    assert node.config.cmd_stale_cycles == 10
    for _ in range(10):
        rig.step(500.0)
    assert node.safe_state == (False, False, "")
    rig.step(500.0)
    assert node.safe_state == (False, True, "watchdog")
    assert node.state == NodeState.STOPPED
    emcy = [f for f in rig.sent[0][n_sent:] if rig.codec.decode(f).name == "EMCY"]
    assert [rig.codec.decode(f).signals["fault_code"] for f in emcy] == [WATCHDOG_CODE]
    held = float(rig.crane.length_mm[0])
    r_f = node.controller.r_f  # the prefilter's state: frozen on the brake
    n_trip = len(rig.sent[0])
    rig.run(2.0, lambda t: 500.0)
    assert float(rig.crane.length_mm[0]) == held and node.u_v == 0.0
    hb = [rig.codec.decode(f) for f in rig.sent[0][n_trip:]]
    assert all(d.signals["node_state"] == NodeState.STOPPED
               for d in hb if d.name == "HEARTBEAT")
    assert sum(d.name == "HEARTBEAT" for d in hb) >= 200  # every cycle on the brake
    assert node.controller.r_f == r_f
    rig.cmd_every = 1
    rig._last_cmd = None
    rig.step(500.0)
    rig.step(500.0)
    assert node.safe_state == (False, False, "") and node.state == NodeState.OPERATIONAL
    # released from rest at the braked rope with the prefilter where it was (restarted
    # at the rope, mid-ramp, the node lost the ramp's lag: 65 mm on a lossy bus); one
    # cycle of the filter since: r_f + alpha (r - r_f), alpha = 1 - exp(-T / T_r)
    alpha = 1.0 - math.exp(-0.01 / node.config.ref_filter_s)
    assert node.controller.r_f == pytest.approx(r_f + alpha * (500.0 - r_f), rel=1e-12)


@pytest.mark.parametrize(("mode", "steps", "after"), [
    (Mode.RUN, 10, (False, False, "")),  # any CMD: cmd_stale_cycles periods after the trip
    (Mode.SAFE_STOP, 2, (False, True, "safe_stop")),  # acknowledged: at the next cycle
])
def test_a_watchdog_trip_waits_for_its_acknowledgement(mode, steps, after) -> None:
    # After a trip the node stays on its brake (STOPPED, a HEARTBEAT every cycle) until
    # a CMD acknowledges it (SAFE_STOP: the coordinator stops the others too) or, for
    # any CMD, cmd_stale_cycles = 10 periods: a coordinator whose trip EMCY was lost
    # learns of it from those HEARTBEATs before the rope moves again. A node runs its
    # cycle on the CMD of the cycle before: the acknowledging CMD sent with the first
    # step releases the node in the second.
    rig = Rig(configs=NodeConfig(strategy="none"), seed=4)
    rig.run(3.0, lambda t: 450.0)
    node = rig.nodes[0]
    rig.cmd_every = 10**9
    rig._last_cmd = (450.0, rig.mode, rig.faulty_node, rig.fault_class, rig.iteration)
    for _ in range(11):
        rig.step(450.0)
    assert node.safe_state == (False, True, "watchdog")
    rig.cmd_every, rig._last_cmd, rig.mode = 1, None, mode
    n = 0
    while node.state == NodeState.STOPPED and n < 50:
        rig.step(450.0)
        n += 1
    assert n == steps and node.safe_state == after


def test_a_node_on_its_brake_does_not_diagnose_and_resumes_when_released() -> None:
    # On the coordinator's SAFE_STOP the rope is on its brake at 0 V: its motion is the
    # brake's, not the plant's answer to the voltage, so the identifier takes no
    # window (its count of updates stands still) and the supervisor classifies none
    # (30 s: 100 windows of 0.3 s before); released (RUN again), the node identifies
    # and classifies again.
    rig = Rig(configs=NodeConfig(strategy="none"), seed=6)
    rig.run(6.0, lambda t: 400.0 + 20.0 * t)  # 20 mm/s: the identification runs
    node = rig.nodes[0]
    ident = node.measurement.ident
    assert ident.updates > 0
    rig.mode = Mode.SAFE_STOP
    rig.run(0.05, lambda t: 520.0)
    assert node.safe_state == (False, True, "safe_stop")
    sup = node.supervisor
    n0, windows = ident.updates, sup.windows
    rig.run(30.0, lambda t: 520.0)
    assert ident.updates == n0 and sup.windows == windows
    assert node.health == FaultClass.HEALTHY
    rig.mode = Mode.RUN
    y0 = node.y_mm
    t0 = rig.t
    rig.run(3.0, lambda t: y0 + 20.0 * (t - t0))
    assert node.safe_state == (False, False, "")
    assert ident.updates > n0 and sup.windows >= windows + 9
    assert node.health == FaultClass.HEALTHY


def test_released_from_a_safe_stop_a_node_restarts_its_prefilter_at_its_rope() -> None:
    # On a 60 mm/s ramp the prefiltered reference runs about 56 mm ahead of the rope.
    # SAFE_STOP puts the rope on its brake; the coordinator sets the reference back to
    # the braked ropes (docs/design.md §19.5), and the RUN CMD that releases the node
    # restarts its loop from rest at its rope with the prefilter there too: the restart
    # is a ramp's start, its voltage that of the sensor's noise. With the prefilter
    # left where the brake froze it, the same release drove the winch at -12 V (the
    # supply: the prefilter fell 57 mm back to the reference at once).
    rig = Rig(configs=NodeConfig(strategy="none"), seed=6)
    rig.run(6.0, lambda t: 400.0 + 60.0 * t)
    node = rig.nodes[0]
    assert node.controller.r_f - node.y_mm > 50.0
    rig.mode = Mode.SAFE_STOP
    rig.run(0.5, lambda t: 760.0)
    assert node.safe_state == (False, True, "safe_stop") and node.u_v == 0.0
    y = node.y_mm
    rig.mode = Mode.RUN
    rig.step(y)  # the release: this CMD's reference at the rope
    assert node.safe_state == (False, False, "")
    assert node.controller.r_f == node.y_mm
    for _ in range(20):
        rig.step(y)
        assert abs(node.u_v) < 3.0


def test_released_far_from_its_reference_a_node_starts_a_step_through_its_prefilter(
) -> None:
    # A reference the coordinator could not move to the ropes (a step of the profile)
    # is, on the release, a step from rest at the rope through the prefilter, as for
    # every other node (a choice made on each node's noisy length made them restart
    # differently: rope 3 alone drove on at +3 V, seed 2 of paper_normal at 10 % loss,
    # 105.30 s, docs/design.md §19.5). The prefiltered reference then moves from the
    # rope towards the step by 1 - exp(-T / T_r) of it each cycle (T_r = 1 s; the
    # CMD carries the reference to 0.01 mm).
    rig = Rig(configs=NodeConfig(strategy="none"), seed=6)
    rig.run(6.0, lambda t: 400.0 + 60.0 * t)
    node = rig.nodes[0]
    rig.mode = Mode.SAFE_STOP
    rig.run(0.5, lambda t: 760.0)
    y = node.y_mm
    step = 1.5 * node.config.delta_mm
    rig.mode = Mode.RUN
    rig.step(y + step)
    assert node.safe_state == (False, False, "")
    assert node.controller.r_f == node.y_mm
    y0 = node.y_mm
    rig.step(y + step)
    a = 1.0 - math.exp(-node.config.period_s / node.config.ref_filter_s)
    assert node.controller.r_f - y0 == pytest.approx(a * (y + step - y0), abs=a * 0.005)


def test_without_its_own_clock_a_node_sends_a_heartbeat_for_a_lost_sync() -> None:
    # own_clock=False (the HIL rig's node): a period without SYNC runs no cycle; the
    # timer sends a HEARTBEAT instead, and trips in the same 3rd period.
    rig = Rig(configs=NodeConfig(strategy="none", own_clock=False), seed=5)
    rig.run(3.0, lambda t: 400.0)
    node = rig.nodes[1]
    t0 = rig.t
    for t in (t0, t0 + 0.01):
        (hb,) = node.tick(t)
        assert rig.codec.decode(hb).name == "HEARTBEAT"
    (emcy,) = node.tick(t0 + 0.02)
    assert rig.codec.decode(emcy).signals["fault_code"] == WATCHDOG_CODE
    assert node.counters["own_clock_cycles"] == 0


def test_the_sync_timeout_trips_the_watchdog() -> None:
    # No SYNC at all (a silent coordinator): the node's own timer (tick) runs the
    # cycle on its own clock in the 1st and 2nd period without SYNC (its STATUS, the
    # sign of life), and trips in the cmd_timeout_cycles = 3rd period without SYNC or
    # CMD, once (one EMCY); on its brake it goes on sending a HEARTBEAT in STOPPED
    # every period (CiA 301: the producer runs on in STOPPED), which the coordinator
    # pauses the ropes on.
    rig = Rig(configs=NodeConfig(strategy="none"), seed=5)
    rig.run(3.0, lambda t: 400.0)
    node = rig.nodes[1]
    t0 = rig.t  # the next period: the last SYNC came at t0 - T
    for t in (t0, t0 + 0.01):  # the 1st and 2nd period without SYNC
        names = [rig.codec.decode(f).name for f in node.tick(t)]
        assert "STATUS" in names
    assert node.counters["own_clock_cycles"] == 2
    assert node.safe_state == (False, False, "")
    frames = node.tick(t0 + 0.02)  # the 3rd
    assert len(frames) == 1 and rig.codec.decode(frames[0]).signals["fault_code"] == WATCHDOG_CODE
    assert node.safe_state == (False, True, "watchdog")
    for t in (t0 + 0.03, t0 + 0.04):  # the EMCY once, then heartbeats in STOPPED
        (hb,) = node.tick(t)
        d = rig.codec.decode(hb)
        assert d.name == "HEARTBEAT" and d.signals["node_state"] == NodeState.STOPPED
