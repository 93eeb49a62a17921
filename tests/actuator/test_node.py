"""Tests of SmartActuator as a bus participant: the frames it sends, the commands and
peer data it accepts, and the bad input it rejects and counts while keeping a safe
output."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from ftcnet.actuator import NodeConfig, SimulatedDriver, SmartActuator
from ftcnet.actuator.node import FAULT_CODES
from ftcnet.errors import ConfigurationError, ParameterError
from ftcnet.fieldbus import Codec
from ftcnet.fieldbus.e2e import E2ESender
from ftcnet.fieldbus.enums import FaultClass, Mode, NodeState
from ftcnet.fieldbus.frame import Frame
from ftcnet.plant import Crane, CraneParams, LockInPlace, ResistanceChange

from .harness import GaussianLengthSensor, Rig, ramped_square, square_reference


class ScriptedSensor(GaussianLengthSensor):
    """Noise-free readings, NaN while ``bad`` is set."""

    def __init__(self) -> None:
        super().__init__(0.0, 0)
        self.bad = False

    def read_counts(self, length_mm: float) -> float:
        return math.nan if self.bad else length_mm


def single(encoder: bool = True, **cfg: object) -> tuple[SmartActuator, Crane, ScriptedSensor,
                                                         Codec]:
    codec = Codec()
    crane = Crane(CraneParams(spread=0.0), seed=0)
    crane.reset(length_mm=np.full(3, 500.0))
    sensor = ScriptedSensor()
    drv = SimulatedDriver(crane, index=0, sensor=sensor, measure_current=True, encoder=encoder)
    node = SmartActuator(1, drv, NodeConfig(**cfg), codec)  # type: ignore[arg-type]
    return node, crane, sensor, codec


class Script:
    """Drives one node: SYNC, CMD_1 and peer frames, then the crane."""

    def __init__(self, node: SmartActuator, crane: Crane, codec: Codec) -> None:
        self.node, self.crane, self.codec = node, crane, codec
        self.e2e = E2ESender()
        self.peer_e2e = E2ESender()
        self.t = 0.0
        self.cycle = 0
        self.out: list[Frame] = []

    def cmd(self, ref: float, *, mode: Mode = Mode.RUN, faulty: int = 0,
            iteration: int = 0) -> Frame:
        return self.codec.encode("CMD", 1, {
            "reference_mm": ref, "mode": mode, "faulty_node": faulty,
            "fault_class": FaultClass.HEALTHY, "iteration": iteration,
            "faulty_mask": 0, "sto": 0, "brake": 0}, e2e=self.e2e)

    def status(self, m: int, length: float) -> Frame:
        return self.codec.encode("STATUS", m, {
            "length_mm": length, "velocity_mm_s": 0.0, "voltage_v": 0.0,
            "perf_index_mm_s": 0.0}, e2e=self.peer_e2e)

    def cycle_with(self, *frames: Frame) -> list[Frame]:
        out: list[Frame] = []
        sync = self.codec.encode("SYNC", None, {"cycle": self.cycle})
        out.extend(self.node.handle(sync, self.t))
        for f in frames:
            out.extend(self.node.handle(f, self.t))
        u = self.node.driver.voltage_v  # type: ignore[attr-defined]
        self.crane.step(self.t, 0.01, np.array([u, 0.0, 0.0]))
        self.cycle += 1
        self.t = self.cycle * 0.01
        self.out.extend(out)
        return out

    def lost(self, n: int) -> None:
        """``n`` cycles whose SYNC is lost: the node does not run, its voltage holds."""
        for _ in range(n):
            u = self.node.driver.voltage_v  # type: ignore[attr-defined]
            self.crane.step(self.t, 0.01, np.array([u, 0.0, 0.0]))
            self.cycle += 1
            self.t = self.cycle * 0.01


def test_frames_sent_per_schedule_and_their_content() -> None:
    node, crane, _, codec = single(cond_every=10, heartbeat_every=20)
    s = Script(node, crane, codec)
    names: list[list[str]] = []
    for _ in range(40):
        out = s.cycle_with(s.cmd(520.0))
        names.append([codec.decode(f).name for f in out])
    assert all(n.count("STATUS") == 1 for n in names)
    assert [i for i, n in enumerate(names) if "COND" in n] == [0, 10, 20, 30]
    assert [i for i, n in enumerate(names) if "HEARTBEAT" in n] == [0, 20]
    last = codec.decode(s.out[-1] if codec.decode(s.out[-1]).name == "STATUS" else
                        [f for f in s.out if codec.decode(f).name == "STATUS"][-1])
    # STATUS carries the measurement and the voltage applied (signal resolution)
    assert last.signals["length_mm"] == pytest.approx(node.y_mm, abs=0.005)
    assert last.signals["voltage_v"] == pytest.approx(node.u_v, abs=0.025)
    hb = next(codec.decode(f) for f in s.out if codec.decode(f).name == "HEARTBEAT")
    assert hb.signals["node_state"] == NodeState.OPERATIONAL
    cond = next(codec.decode(f) for f in reversed(s.out) if codec.decode(f).name == "COND")
    assert cond.signals["eps_s"] == pytest.approx(1.0, abs=5e-4)
    assert cond.signals["health"] == FaultClass.HEALTHY
    # the node follows the CMD reference (one period late: CMD comes after SYNC)
    assert node.reference_mm == pytest.approx(520.0, abs=0.005)


def test_emcy_on_health_change() -> None:
    rig = Rig(faults=[LockInPlace(actuator=1, onset_s=12.0)], noise_mm=1.0, seed=2)
    rig.keep_frames = True
    rig.run(16.0, square_reference(400.0, 600.0, 5.0))
    emcy = [rig.codec.decode(f) for f in rig.sent[0] if rig.codec.decode(f).name == "EMCY"]
    # the EMCY, then the same again with each of the next emcy_copies CONDs (a lost
    # EMCY is not a lost diagnosis, docs/design.md §19.6)
    cfg = rig.nodes[0].config
    assert len(emcy) == 1 + cfg.emcy_copies == 6
    assert all(e.signals == emcy[0].signals for e in emcy)
    assert emcy[0].signals["fault_class"] == FaultClass.LOCK_IN_PLACE
    assert emcy[0].signals["fault_code"] == FAULT_CODES[FaultClass.LOCK_IN_PLACE]
    assert rig.nodes[0].counters["emcy_resent"] == cfg.emcy_copies
    assert not any(rig.codec.decode(f).name == "EMCY" for f in rig.sent[1] + rig.sent[2])


@pytest.mark.parametrize(("copies", "cond_every"), [(0, 10), (3, 10), (3, 1)])
def test_emcy_copies_ride_with_the_cond_frames(copies: int, cond_every: int) -> None:
    # each copy goes out in a cycle with a COND (every cond_every cycles), after the
    # EMCY's own cycle and one a cycle at most; emcy_copies=0 sends the EMCY once, as
    # CiA 301 does. With a COND every cycle the EMCY's own cycle has one too: no copy
    # goes out in it (never EMCY, EMCY)
    rig = Rig(faults=[LockInPlace(actuator=1, onset_s=12.0)], noise_mm=1.0, seed=2,
              configs=NodeConfig(emcy_copies=copies, cond_every=cond_every))
    rig.keep_frames = True
    rig.run(16.0, square_reference(400.0, 600.0, 5.0))
    names = [rig.codec.decode(f).name for f in rig.sent[0]]
    emcy_at = [i for i, n in enumerate(names) if n == "EMCY"]
    assert len(emcy_at) == 1 + copies
    assert names[emcy_at[0] + 1] == "STATUS"
    for i in emcy_at[1:]:
        # a copy's cycle: EMCY, STATUS, COND (a COND cycle)
        assert names[i + 1:i + 3] == ["STATUS", "COND"]
    # every copy in a cycle of its own: the STATUS frames between two EMCYs
    status_at = [i for i, n in enumerate(names) if n == "STATUS"]
    cycles = [sum(1 for s in status_at if s < i) for i in emcy_at]
    gaps = [b - a for a, b in itertools.pairwise(cycles)]
    if gaps:  # the first copy with the next COND, then one with each COND
        assert 1 <= gaps[0] <= cond_every and all(g == cond_every for g in gaps[1:])


def test_bad_commands_are_rejected_and_counted() -> None:
    node, crane, _, codec = single()
    s = Script(node, crane, codec)
    s.cycle_with(s.cmd(450.0))
    assert node.reference_mm == pytest.approx(450.0, abs=0.005)
    # a CMD naming an unknown faulty node (9 of 3)
    s.cycle_with(s.cmd(700.0, mode=Mode.RECONFIGURE, faulty=9, iteration=1))
    assert node.counters["cmd_unknown_node"] == 1
    # a corrupted CMD (one bit flipped in the reference)
    bad = s.cmd(800.0)
    data = bytearray(bad.data)
    data[3] ^= 0x04
    s.cycle_with(Frame(bad.arbitration_id, bytes(data)))
    # a repeated CMD (same alive counter: no new data)
    good = s.cmd(460.0)
    s.cycle_with(good)
    s.cycle_with(good)
    assert node.counters["cmd_rejected"] == 3
    assert node.counters["cmd_accepted"] == 2
    assert node.reference_mm == pytest.approx(460.0, abs=0.005)
    assert node.mode == Mode.RUN and node.faulty_node == 0
    # an id not in the database
    s.cycle_with(Frame(0x7FF, b"\x00"))
    assert node.counters["malformed"] == 1


def test_corrupted_and_stale_peer_status() -> None:
    node, crane, _, codec = single(stale_cycles=5)
    s = Script(node, crane, codec)
    for _ in range(3):
        s.cycle_with(s.cmd(500.0), s.status(2, 510.0), s.status(3, 490.0))
    assert sorted(node.fresh_peers()) == [2, 3]
    assert node.peers[2].length_mm == pytest.approx(510.0, abs=0.005)
    # corrupted STATUS_2: rejected, value kept
    f = s.status(2, 900.0)
    d = bytearray(f.data)
    d[2] ^= 0x10
    s.cycle_with(Frame(f.arbitration_id, bytes(d)), s.status(3, 490.0))
    assert node.counters["peer_rejected"] == 1
    assert node.peers[2].length_mm == pytest.approx(510.0, abs=0.005)
    # node 2 falls silent: stale after 5 cycles, node 3 stays fresh
    for _ in range(6):
        s.cycle_with(s.status(3, 490.0))
    assert node.fresh_peers() == [3]


def test_nonfinite_sensor_reading_is_rejected_with_encoder() -> None:
    # With an encoder the length is carried on from the encoder's motion: the node keeps
    # controlling (the measured length stays within 0.1 mm of the truth).
    node, crane, sensor, codec = single(encoder=True)
    s = Script(node, crane, codec)
    for _ in range(50):
        s.cycle_with(s.cmd(520.0))
    sensor.bad = True
    for _ in range(200):
        s.cycle_with()
        assert math.isfinite(node.u_v) and abs(node.u_v) <= 12.0
        assert node.y_mm == pytest.approx(float(crane.length_mm[0]), abs=0.1)
    assert node.counters["sensor_rejected"] == 200
    assert math.isfinite(node.trace_row()["y"])


def test_nonfinite_sensor_reading_without_encoder_gives_zero_volts() -> None:
    node, crane, sensor, codec = single(encoder=False, stale_cycles=5)
    s = Script(node, crane, codec)
    for _ in range(50):
        s.cycle_with(s.cmd(600.0))
    assert abs(node.u_v) > 1.0
    sensor.bad = True
    us = []
    for _ in range(10):
        s.cycle_with()
        us.append(node.u_v)
    assert all(math.isfinite(u) for u in us)
    assert us[-1] == 0.0 and us[5] == 0.0  # from the 5th bad reading on
    assert node.counters["sensor_rejected"] == 10


def test_trace_row_fields() -> None:
    node, crane, _, codec = single()
    s = Script(node, crane, codec)
    s.cycle_with(s.cmd(500.0))
    row = node.trace_row()
    assert set(row) == {"r", "y", "u", "eps", "k_hat", "tau_hat", "R_hat", "E", "health"}
    assert row["eps"] == 1.0 and row["health"] == 0.0 and row["k_hat"] == 9.43


def test_configuration_is_validated() -> None:
    with pytest.raises(ParameterError, match=r"eps_s must be > 0 s, got -1\.0"):
        NodeConfig(eps_s=-1.0)
    with pytest.raises(ParameterError, match="strategy must be one of"):
        NodeConfig(strategy="magic")  # type: ignore[arg-type]
    with pytest.raises(ConfigurationError, match="loe_exit must be < loe_enter"):
        NodeConfig(loe_enter=0.2, loe_exit=0.3)
    with pytest.raises(ConfigurationError, match=r"unknown NodeConfig field\(s\) \['gain'\]"):
        NodeConfig.from_mapping({"gain": 1.0})
    with pytest.raises(TypeError):
        NodeConfig(gain=1.0)  # type: ignore[call-arg]
    with pytest.raises(ParameterError, match="noise_ratio must be in"):
        NodeConfig(noise_ratio=5.0)
    node, _crane, _, codec = single()
    with pytest.raises(ParameterError, match=r"node_id must be an integer in \[1, 3\], got 4"):
        SmartActuator(4, node.driver, NodeConfig(), codec)
    with pytest.raises(ParameterError, match="driver must implement"):
        SmartActuator(1, object(), NodeConfig(), codec)  # type: ignore[arg-type]
    with pytest.raises(ConfigurationError, match="no admissible eps"):
        SmartActuator(1, node.driver, NodeConfig(eps_max_s=0.1), codec)
    # eps below the noise bound tau / N = 4 / 20 = 0.2 s of eq. (15)
    with pytest.raises(ConfigurationError, match=r"eps_s must lie in the admissible interval"):
        SmartActuator(1, node.driver, NodeConfig(eps_s=0.1), codec)


def test_first_reference_is_a_prefiltered_step_from_the_rope() -> None:
    # Cycle 1 has no command yet: the node holds the rope (e = 0, 0 V). The CMD of cycle
    # 1 reaches the law at cycle 2: a 20 mm step through the prefilter started at the
    # rope gives u = kd * 20 mm / T_r (closed form), the derivative of the prefiltered
    # reference; kp acts only as the prefilter output moves.
    node, crane, _, codec = single(ref_filter_s=1.0)
    s = Script(node, crane, codec)
    s.cycle_with(s.cmd(520.0))
    assert node.u_v == pytest.approx(0.0, abs=1e-9)
    s.cycle_with()
    kd = 4.0 / (9.43 * 1.0)
    y = node.y_mm
    assert node.u_v == pytest.approx(kd * (520.0 - 500.0) / 1.0 + (1 / 9.43) * (500.0 - y)
                                     - kd * node.v_mm_s, rel=1e-9)
    assert node.u_v == pytest.approx(kd * 20.0, rel=0.01)


def test_safe_stop_holds_the_rope_and_hold_follows_the_reference() -> None:
    # SAFE_STOP: the length measured when it arrives is held, whatever the CMD says (a
    # PD law on a winch with the payload's pull settles c * eps away: 2.9 mm/s x 1 s).
    node, crane, _, codec = single()
    s = Script(node, crane, codec)
    for _ in range(300):
        s.cycle_with(s.cmd(600.0))
    y_stop = float(crane.length_mm[0])
    s.cycle_with(s.cmd(900.0, mode=Mode.SAFE_STOP))
    for _ in range(1500):
        s.cycle_with(s.cmd(900.0, mode=Mode.SAFE_STOP))
    assert node.mode == Mode.SAFE_STOP
    assert float(crane.length_mm[0]) == pytest.approx(y_stop, abs=5.0)
    # HOLD: follows the reference the coordinator sends (the stuck rope's length)
    for _ in range(1500):
        s.cycle_with(s.cmd(650.0, mode=Mode.HOLD))
    assert float(crane.length_mm[0]) == pytest.approx(650.0, abs=5.0)


def test_load_feedforward_compensates_the_payload_after_a_resistance_fault() -> None:
    # Without the feedforward the PD law rests at e = u_load k eps below the reference,
    # u_load = R T_load / Kt the payload's voltage (plant/winch.py: 0.30 V at 15.5 ohm):
    # a fault to 8 ohm changes it, so nodes rest at different lengths. With it each node
    # identifies its own pull c (VelocityIdentifier) and adds -c/k.
    rest: dict[bool, np.ndarray] = {}
    for ff in (False, True):
        cfg = NodeConfig(eps_s=3.0, load_feedforward=ff, strategy="none")
        rig = Rig(configs=cfg, faults=[ResistanceChange(actuator=1, onset_s=30.0,
                                                        resistance_ohm=8.0)],
                  noise_mm=0.5, seed=3, initial_mm=300.0)
        # up 5-15 s, down 35-45 s, up 65-75 s, down 95-105 s: 19 s of rest at 300 mm
        rig.run(124.0, ramped_square(300.0, 600.0, 60.0, 30.0, 5.0))
        rest[ff] = rig.crane.length_mm - 300.0
        if not ff:
            for i in range(3):
                ph = rig.crane.winch(i).physics()
                expect = ph.load_voltage_v * rig.crane.winch(i).nominal_model().k * 3.0
                # approached from below; after 19 s of rest within 25 % of the limit
                assert 0.75 * abs(expect) < abs(rest[ff][i]) <= 1.02 * abs(expect)
    assert np.ptp(rest[False]) > 1.0  # limits 4.4 (8 ohm) against 8.6 mm (15.5 ohm)
    # healthy nodes: at the reference; the faulty one (tau' = 2 s under the nominal
    # gains: slow pole 1/(tau' eps) ... (6 s + 1)) still approaches it, from less than
    # half of its uncompensated offset
    assert np.max(np.abs(rest[True][1:])) < 0.5
    assert abs(rest[True][0]) < 0.5 * abs(rest[False][0])


def test_local_retuning_from_the_resistance_estimate_before_the_identifier() -> None:
    # Fault type 1 (15.5 -> 8 ohm) at 25 s as the second move starts (the current
    # changes, so u = R i + Ke w separates R from Ke; at constant speed they are
    # confounded). The identifier resets and needs five windows for confidence; the
    # resistance estimate settles in a few tenths of a second, and for this motor tau
    # is proportional to R (docs/design.md §7.1: tau = 4 s * 8 / 15.5 = 2.06 s, k does
    # not depend on R). A retuning waits for the diagnosis (a retuning is always
    # reported); with resistance_model it comes no later than from the identifier and
    # uses that tau, to 15 % (it takes the estimate once it moves less than 2 % in
    # 0.1 s, before it has fully converged).
    first: dict[bool, tuple[float, float]] = {}
    for rm in (True, False):
        cfg = NodeConfig(eps_s=3.0, strategy="local", resistance_model=rm)
        rig = Rig(configs=cfg, faults=[ResistanceChange(actuator=1, onset_s=25.0,
                                                        resistance_ohm=8.0)],
                  noise_mm=0.5, seed=3, initial_mm=300.0)
        seen: list[tuple[float, float]] = []

        def watch(r: Rig, seen: list[tuple[float, float]] = seen) -> None:
            n = r.nodes[0]
            if not seen and r.t > 25.0 and n.counters["local_retunes"] > 0:
                assert n.accommodation.model is not None
                seen.append((r.t, n.accommodation.model[1]))

        rig.run(35.0, ramped_square(300.0, 900.0, 40.0, 60.0, 5.0), watch)
        assert seen, "no local retuning after the fault"
        first[rm] = seen[0]
    assert first[True][0] <= first[False][0]
    assert first[True][1] == pytest.approx(4.0 * 8.0 / 15.5, rel=0.15)


@pytest.mark.parametrize(("outage", "kept"), [(1, True), (6, True), (7, False)])
def test_a_short_outage_is_one_sample_a_long_one_drops_the_windows(outage: int,
                                                                   kept: bool) -> None:
    # 10 rounds of 20 cycles and an outage of `outage` lost SYNCs (the cycle after it
    # spans outage + 1 periods). Up to a quarter of the 30-cycle window (7.5 periods:
    # 1 lost, a 2T sample, or 6 lost, 7T) the sample is taken with its length and the
    # identifier's windows close on time: 10 x (20 + outage) - outage - 2 periods from
    # the first window's start (the second sample's midpoint) to the last sample's
    # midpoint, windows of 30 periods to within a sample's length. Longer (7 lost, 8T:
    # the coordinator fell silent) the partial windows are dropped, and with 20 cycles
    # between outages none ever closes.
    node, crane, _, codec = single()
    s = Script(node, crane, codec)
    for r in range(10):
        for i in range(20):
            s.cycle_with(s.cmd(500.0 + (50.0 if (r + i // 10) % 2 else -50.0)))
        s.lost(outage)
    assert node.counters["sync_gaps"] == 9  # the last round's outage has no cycle after
    windows = node.ident.updates + node.ident.skipped
    if kept:
        span = 10 * (20 + outage) - outage - 2  # from the second sample to the last
        assert span // (30 + outage + 1) <= windows <= span // 29
    else:
        assert windows == 0
        # nor does the supervisor's: the long sample itself is not its new window's
        # first (it would stand for 8 of its 30 periods), so 20 cycles after an
        # outage hold 19 periods
        assert node.supervisor._periods == 19.0


def test_a_lost_cmd_is_extrapolated_at_the_last_commands_rate() -> None:
    """A ramp of 0.6 mm a cycle (60 mm/s): a cycle whose CMD is lost runs on the last
    reference plus the ramp's step for each CMD lost; a CMD again is taken as it is; a
    constant reference (a hold) stays constant."""
    node, crane, _, codec = single()
    s = Script(node, crane, codec)
    for k in range(5):
        s.cycle_with(s.cmd(500.0 + 0.6 * k))
    assert node.reference_mm == pytest.approx(502.4, abs=0.005)
    s.cycle_with()  # this cycle runs on CMD 4; its own CMD is lost
    s.cycle_with()  # the cycle after: one CMD lost
    assert node.reference_mm == pytest.approx(502.4 + 0.6, abs=0.01)
    s.cycle_with()  # two lost
    assert node.reference_mm == pytest.approx(502.4 + 1.2, abs=0.01)
    assert node.counters["cmd_extrapolated"] == 2
    # the fourth cycle after CMD 4 (three lost): SYNC first, extrapolated once more,
    # then its CMD, taken as it is; the step is now (504.2 - 502.4) / 4
    s.cycle_with(s.cmd(504.2))
    assert node.reference_mm == pytest.approx(504.2, abs=0.005)
    assert node.counters["cmd_extrapolated"] == 3
    s.cycle_with()
    s.cycle_with()
    assert node.reference_mm == pytest.approx(504.2 + 0.45, abs=0.01)
    # a hold: two equal CMDs (the first after two more lost: extrapolated on its SYNC),
    # then a lost one: nothing to extrapolate
    s.cycle_with(s.cmd(510.0))
    s.cycle_with(s.cmd(510.0))
    s.cycle_with()
    s.cycle_with()
    assert node.reference_mm == pytest.approx(510.0, abs=0.005)
    assert node.counters["cmd_extrapolated"] == 5
