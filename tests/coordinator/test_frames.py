"""The coordinator on the wire: SYNC/CMD it sends, STATUS/COND/EMCY/HEARTBEAT it reads."""

from __future__ import annotations

import numpy as np
import pytest

from ftcnet.coordinator import Coordinator, CoordinatorConfig, Phase, ReferenceProfile
from ftcnet.errors import ConfigurationError, ParameterError
from ftcnet.fieldbus.codec import Codec
from ftcnet.fieldbus.e2e import E2EReceiver, E2ESender, E2EStatus
from ftcnet.fieldbus.enums import FaultClass, Mode, NodeState
from ftcnet.fieldbus.frame import Frame

DT = 0.01


@pytest.fixture(scope="module")
def codec() -> Codec:
    return Codec()


def _coord(codec: Codec, **kw: float) -> Coordinator:
    ref = ReferenceProfile.ramp(400.0, 1400.0, start_s=0.0, duration_s=100.0)  # 10 mm/s
    return Coordinator(CoordinatorConfig(**kw), ref, codec=codec, n_nodes=3)


def _status(codec: Codec, node: int, sender: E2ESender, y: float, e: float = 10.0) -> Frame:
    return codec.encode(
        "STATUS", node,
        {"length_mm": y, "velocity_mm_s": 10.0, "voltage_v": 1.0, "perf_index_mm_s": e},
        e2e=sender,
    )


def test_start_cycle_sends_sync_and_protected_cmds(codec: Codec) -> None:
    c = _coord(codec)
    rx = E2EReceiver(codec)
    for k in range(40):  # more than one wrap of the alive counter (0..14)
        t = k * DT
        frames = c.start_cycle(t)
        assert [f.arbitration_id for f in frames] == [0x080, 0x101, 0x102, 0x103]
        assert frames[0].data == codec.encode("SYNC", signals={"cycle": k}).data
        for node, f in enumerate(frames[1:], start=1):
            status = rx.check(f)
            assert status == (E2EStatus.INITIAL if k == 0 else E2EStatus.OK)
            name, n, sig, _ = codec.decode(f)
            assert (name, n) == ("CMD", node)
            # reference of the ramp, quantised to the signal's 0.01 mm
            assert sig["reference_mm"] == pytest.approx(400.0 + 10.0 * t, abs=0.005)
            assert sig["mode"] is Mode.RUN and sig["faulty_node"] == 0
            assert sig["fault_class"] is FaultClass.HEALTHY and sig["iteration"] == 0
            assert sig["alive"] == k % 15
        rx.new_cycle()


def test_unchanged_commands_are_reprotected_not_reencoded(codec: Codec) -> None:
    # During a hold of the reference only the alive counter and CRC change: the
    # re-protected frame must be byte-identical to a fresh encoding.
    c = Coordinator(CoordinatorConfig(), ReferenceProfile.steps(500.0, [(0.05, 600.0)]),
                    codec=codec)
    ref_sender = E2ESender()
    for k in range(30):
        frames = c.start_cycle(k * DT)
        level = 500.0 if k * DT < 0.05 else 600.0
        for node, f in enumerate(frames[1:], start=1):
            expected = codec.encode(
                "CMD", node,
                {"reference_mm": level, "mode": 0, "faulty_node": 0, "fault_class": 0,
                 "iteration": 0, "faulty_mask": 0, "sto": 0, "brake": 0},
                e2e=ref_sender,
            )
            assert f == expected


def test_cmd_frames_equal_a_fresh_encoding_per_node(codec: Codec) -> None:
    # Ramps (new signals every cycle: one encoding re-protected for each node), holds
    # longer than the 15 alive counters (re-protected frames reused) and a hold at
    # per-node lengths (a safe stop: one encoding per node): every CMD frame must be
    # byte-identical to the codec's own encoding of that node's signals.
    ref = ReferenceProfile.table([(0.0, 400.0), (0.12, 403.0), (0.4, 403.0), (0.55, 1999.0),
                                  (0.6, 2500.0)])
    c = Coordinator(CoordinatorConfig(), ref, codec=codec)
    ref_sender = E2ESender()
    for k in range(90):
        t = k * DT
        if k == 70:  # what a safe stop sets: each node its own length, mode SAFE_STOP
            c.procedure.hold_mm = [401.25, 402.5, 403.75]
            c.procedure.phase = Phase.STOPPED
        frames = c.start_cycle(t)
        for node, f in enumerate(frames[1:], start=1):
            cmd = c.commands[node - 1]
            expected = codec.encode(
                "CMD", node,
                {"reference_mm": min(max(cmd.reference_mm, 0.0), 2000.0), "mode": cmd.mode,
                 "faulty_node": cmd.faulty_node, "fault_class": cmd.fault_class,
                 "iteration": cmd.iteration, "faulty_mask": cmd.faulty_mask,
                 "sto": cmd.sto, "brake": cmd.brake},
                e2e=ref_sender,
            )
            assert f == expected, (k, node)
        if k >= 70:
            assert [cm.reference_mm for cm in c.commands] == [401.25, 402.5, 403.75]


def test_handle_updates_the_views(codec: Codec) -> None:
    c = _coord(codec)
    s = E2ESender()
    c.handle(_status(codec, 2, s, 512.34, e=77.0), 0.5)
    v = c.views[1]
    assert v.length_mm == pytest.approx(512.34, abs=0.005)
    assert v.perf_index_mm_s == 77.0 and v.t_status_s == 0.5
    c.handle(codec.encode("COND", 3, {"k_mm_s_v": 9.5, "tau_s": 5.9, "resistance_ohm": 23.0,
                                      "confidence_pct": 80, "health": 1, "eps_s": 1.25}), 0.6)
    w = c.views[2]
    assert (w.tau_s, w.resistance_ohm, w.confidence_pct, w.health, w.eps_s) == pytest.approx(
        (5.9, 23.0, 80.0, 1, 1.25), abs=1e-9)
    c.handle(codec.encode("EMCY", 1, {"fault_code": 0x2310, "fault_class": 2,
                                      "node_state": 5}), 0.7)
    assert c.views[0].emcy_class == FaultClass.LOCK_IN_PLACE
    assert c.views[0].emcy_code == 0x2310
    c.handle(codec.encode("HEARTBEAT", 3, {"node_state": 127}), 0.8)
    assert c.views[2].node_state == NodeState.PRE_OPERATIONAL
    assert c.frames_rejected == 0


def test_emcy_with_a_new_class_or_code_logs_a_diagnosis(codec: Codec) -> None:
    # Node 2 announces LoE, the same frame comes again (logs nothing), the node repeats
    # its class for a new fault of it (code + 1, node.py _emcy), escalates to
    # lock-in-place, then clears, with the codes of actuator/node.py FAULT_CODES
    # (0x8110, 0x7320, 0x0000): four diagnosis events; an EMCY HEALTHY before any fault
    # (node 1) logs nothing.
    c = _coord(codec)
    seq = ((0.1, 1, 0, 0x0000, 5), (0.5, 2, 1, 0x8110, 5), (0.55, 2, 1, 0x8110, 5),
           (0.6, 2, 1, 0x8111, 5), (1.2, 2, 2, 0x7320, 5), (3.0, 2, 0, 0x0000, 5))
    for t, node, fc, code, state in seq:
        c.handle(codec.encode("EMCY", node, {"fault_code": code, "fault_class": fc,
                                             "node_state": state}), t)
    diag = c.events.of_kind("diagnosis")
    assert [(e.t_s, e.node, e.fault_class) for e in diag] == [
        (0.5, 2, FaultClass.LOSS_OF_EFFECTIVENESS),
        (0.6, 2, FaultClass.LOSS_OF_EFFECTIVENESS),
        (1.2, 2, FaultClass.LOCK_IN_PLACE),
        (3.0, 2, FaultClass.HEALTHY),
    ]
    assert diag[2].data == {"fault_code": 0x7320, "node_state": 5}
    assert c.views[1].emcy_class is None  # cleared
    # the direct input (no frame) logs the same way; an undefined class is UNKNOWN
    c.observe_emergency(3, 4.0, 0xFF00, 6, 5)
    assert c.events[-1].kind == "diagnosis" and c.events[-1].fault_class == FaultClass.UNKNOWN
    assert c.views[2].emcy_class == 6


def test_leaving_operational_raises_an_alarm(codec: Codec) -> None:
    c = _coord(codec)
    for t, state in ((0.0, 0), (0.1, 127), (0.2, 5), (0.3, 5), (0.4, 4)):
        c.handle(codec.encode("HEARTBEAT", 2, {"node_state": state}), t)
    alarms = c.events.of_kind("alarm")
    # boot -> pre-operational -> operational is normal; operational -> stopped is not
    assert [(a.t_s, a.node, a.data["reason"]) for a in alarms] == [
        (0.4, 2, "node left OPERATIONAL (STOPPED): on its watchdog's brake, every "
                 "rope stopped until it is OPERATIONAL again")]
    assert c.stopped_nodes == 1 and c.watchdog_pauses == 1


def test_corrupted_and_repeated_frames_are_rejected(codec: Codec) -> None:
    c = _coord(codec)
    s = E2ESender()
    good = _status(codec, 1, s, 450.0)
    c.handle(good, 0.0)
    bad = bytearray(_status(codec, 1, s, 999.0).data)
    bad[3] ^= 0x10  # one bit flipped in the payload: the CRC no longer matches
    c.handle(Frame(good.arbitration_id, bytes(bad)), 0.01)
    assert c.frames_rejected == 1
    assert c.views[0].length_mm == pytest.approx(450.0)
    c.handle(good, 0.02)  # the same counter again: no new data
    assert c.frames_rejected == 2
    c.handle(Frame(0x181, b"\x00"), 0.03)  # wrong length
    assert c.frames_rejected == 3
    # frames the coordinator does not consume are ignored, not rejected
    c.handle(codec.encode("SYNC", signals={"cycle": 1}), 0.04)
    assert c.frames_rejected == 3


def test_supervisor_report_over_the_bus_drives_isolation(codec: Codec) -> None:
    # Node 3 lags 30 mm behind the others and its COND reports LoE with 90 %
    # confidence: detection after confirm_cycles, isolation on the same evidence, and
    # the CMD frames carry RECONFIGURE, faulty node 3, class LoE, iteration 1.
    c = _coord(codec, confirm_cycles=3)
    senders = [E2ESender() for _ in range(3)]
    rx = E2EReceiver(codec)
    last: list[Frame] = []
    for k in range(10):
        t = k * DT
        last = c.start_cycle(t)
        for node in (1, 2, 3):
            y = 500.0 - (30.0 if node == 3 else 0.0)
            c.handle(_status(codec, node, senders[node - 1], y), t)
        c.handle(codec.encode("COND", 3, {"k_mm_s_v": 9.43, "tau_s": 5.9,
                                          "resistance_ohm": 23.0, "confidence_pct": 90,
                                          "health": 1, "eps_s": 1.0}), t)
    kinds = [str(e.kind) for e in c.events]
    assert kinds == ["detection", "isolation", "classification", "reconfiguration"]
    assert c.events[0].t_s == pytest.approx(3 * DT)  # statuses from cycle 0 checked at 1
    assert c.events[1].data["evidence"] == "supervisor" and c.events[1].node == 3
    for f in last[1:]:
        rx.check(f)
        _, _, sig, _ = codec.decode(f)
        assert (sig["mode"], sig["faulty_node"], sig["fault_class"], sig["iteration"]) == (
            Mode.RECONFIGURE, 3, FaultClass.LOSS_OF_EFFECTIVENESS, 1)


def test_more_nodes_than_the_database_is_refused(codec: Codec) -> None:
    with pytest.raises(ConfigurationError, match="n_nodes must be at most"):
        Coordinator(CoordinatorConfig(), ReferenceProfile.constant(500.0), codec=codec,
                    n_nodes=4)


def test_without_codec_frames_are_refused() -> None:
    c = Coordinator(CoordinatorConfig(), ReferenceProfile.constant(500.0))
    with pytest.raises(ParameterError, match="codec"):
        c.start_cycle(0.0)
    with pytest.raises(ParameterError, match="codec"):
        c.handle(Frame(0x181, bytes(8)), 0.0)


def test_a_node_on_its_watchdogs_brake_pauses_every_rope(codec: Codec) -> None:
    # Node 2 reports STOPPED (its watchdog: on its brake, docs/design.md §19.5). Every
    # CMD becomes SAFE_STOP and the reference stands still (the profile waits for the
    # braked rope) until node 2 is OPERATIONAL again; then RUN, the reference
    # resuming from where it stood, its rate back to 1 by period / governor_slew_s a
    # cycle (1 s), so the ramp's 10 mm/s are reached again after 100 cycles.
    c = _coord(codec)
    for k in range(10):
        c.step(k * DT)
    r0 = c.commands[0].reference_mm
    assert c.commands[0].mode == Mode.RUN and r0 == pytest.approx(400.0 + 10.0 * 9 * DT)
    c.handle(codec.encode("HEARTBEAT", 2, {"node_state": 5}), 9.5 * DT)
    c.handle(codec.encode("HEARTBEAT", 2, {"node_state": 4}), 10 * DT)
    for k in range(10, 20):
        c.step(k * DT)
        assert [cm.mode for cm in c.commands] == [Mode.SAFE_STOP] * 3
        assert [cm.reference_mm for cm in c.commands] == [r0] * 3
    c.handle(codec.encode("HEARTBEAT", 2, {"node_state": 5}), 20 * DT)
    assert c.stopped_nodes == 0 and c.watchdog_pauses == 1
    refs = []
    for k in range(20, 140):
        c.step(k * DT)
        refs.append(c.commands[1].reference_mm)
    assert c.commands[1].mode == Mode.RUN
    rates = np.diff(refs) / (10.0 * DT)  # the profile's rate, 0 to 1
    assert rates[0] == pytest.approx(0.02, abs=1e-9)  # (r at w = 0.01, then 0.02)
    assert rates[-1] == pytest.approx(1.0, abs=1e-9) and np.all(np.diff(rates) >= -1e-9)
    reasons = [a.data["reason"] for a in c.events.of_kind("alarm")]
    assert reasons[-1] == "node OPERATIONAL again after its watchdog's stop: the ropes resume"
    assert c.events.first("detection") is None


def _paused_at(codec: Codec, stopped: list[float], release: bool = True,
               lag_mm: float = 20.0, profile: ReferenceProfile | None = None,
               ) -> tuple[Coordinator, list[float]]:
    """A coordinator on a 10 mm/s ramp (or ``profile``) whose ropes ran ``lag_mm``
    behind the ramp for 5 s, then stopped at ``stopped`` for a watchdog's pause of 15
    cycles; the CMD references of the 185 cycles after the release."""
    c = (_coord(codec, length_filter_s=0.0) if profile is None else
         Coordinator(CoordinatorConfig(length_filter_s=0.0), profile, codec=codec,
                     n_nodes=3))
    senders = [E2ESender() for _ in range(3)]

    def report(t: float, ys: list[float], v: float) -> None:
        for node, y in enumerate(ys, start=1):
            c.handle(codec.encode("STATUS", node,
                                  {"length_mm": y, "velocity_mm_s": v, "voltage_v": 1.0,
                                   "perf_index_mm_s": 10.0},
                                  e2e=senders[node - 1]), t)

    for k in range(500):
        t = k * DT
        report(t, [400.0 + 10.0 * t - lag_mm + d for d in (-1.0, 0.0, 1.0)], 10.0)
        c.step(t)
    c.handle(codec.encode("HEARTBEAT", 2, {"node_state": 4}), 500 * DT)  # STOPPED
    for k in range(500, 515):
        report(k * DT, stopped, 0.0)
        c.step(k * DT)
        assert [cm.mode for cm in c.commands] == [Mode.SAFE_STOP] * 3
    refs = [c.commands[0].reference_mm]
    if release:
        c.handle(codec.encode("HEARTBEAT", 2, {"node_state": 5}), 515 * DT)  # OPERATIONAL
        for k in range(515, 700):
            report(k * DT, stopped, 0.0)
            c.step(k * DT)
            refs.append(c.commands[0].reference_mm)
        assert c.commands[0].mode == Mode.RUN
    assert c.events.first("detection") is None
    return c, refs


def test_a_pause_sets_the_reference_back_to_the_stopped_ropes(codec: Codec) -> None:
    # The ropes stop on their brakes a ramp's lag behind the reference: here about 20
    # mm, 2 s of the 10 mm/s ramp, at 429, 430 and 431 mm; without the set-back the
    # reference stood at 450 mm. While they stand the governor sets the profile back to
    # the time it stood at the leading rope (431 mm, t = 3.1 s of the ramp: no rope is
    # sent back); the CMDs carry it, and after the pause the reference ramps on from
    # there at the profile's rate (its slew from 0 to 1): the lag is no step for the
    # loops (docs/design.md §19.5).
    _, refs = _paused_at(codec, [429.0, 430.0, 431.0])
    assert refs[0] == pytest.approx(431.0, abs=1e-9)  # the last paused cycle's CMD
    assert refs[1] == pytest.approx(431.0, abs=0.01)
    # the rate back from 0 to 1 at the governor's slew (0.01 a cycle): 0.01 j in the
    # j-th cycle after the release, 1 from the 100th, so in the 185 cycles the profile
    # advances DT (0.01 (1 + ... + 99) + 86) = 1.355 s from 431 mm
    assert refs[-1] == pytest.approx(431.0 + 10.0 * DT * (0.01 * 99 * 100 / 2 + 86),
                                     abs=1e-6)


def test_a_pause_never_sends_a_rope_back(codec: Codec) -> None:
    # Ropes far apart (one 120 mm behind the others, at 300, 420 and 420 mm, the
    # reference standing at 449.9 mm): the reference is set back to the leading ropes,
    # not to their mean (380 mm), which would send the two healthy ropes back 40 mm. A
    # reference among the ropes (stopped at 440, 450 and 460 mm) is not moved: it stays
    # where the pause found it, 400 + 10 * 4.99 mm.
    _, refs = _paused_at(codec, [300.0, 420.0, 420.0], release=False)
    assert refs[0] == pytest.approx(420.0, abs=1e-9)
    _, refs = _paused_at(codec, [440.0, 450.0, 460.0], release=False)
    assert refs[0] == pytest.approx(449.9, abs=1e-9)


def test_a_pause_moves_a_reference_coming_towards_the_ropes_ahead_past_them(
        codec: Codec) -> None:
    # The ropes stopped ahead of the reference's motion: the profile moves up at 10
    # mm/s from 449.9 mm and the ropes stand at 470, 475 and 480 mm (they still ran
    # the other way when braked). Going back cannot reach them; the profile is moved
    # ahead to the time it has passed the last of them (480 mm), so every rope sees
    # the reference at or above it, in the profile's direction: none is sent back.
    _, refs = _paused_at(codec, [470.0, 475.0, 480.0], release=False)
    assert refs[0] == pytest.approx(480.0, abs=1e-9)


def test_a_pause_on_a_peak_sets_the_reference_back_before_it_moves_it_ahead(
        codec: Codec) -> None:
    # The reference on the hold at the top of a wave (up to 440 mm at 4 s, held to 6
    # s, then down) with the ropes braked below it, still rising (425, 430, 431 mm):
    # both a set-back (to 431 mm on the way up) and a move ahead (to 425 mm on the way
    # down) would meet them. Set back, the profile keeps its top, which the ropes then
    # reach; moved ahead it would cut the top off. The set-back is tried first.
    wave = ReferenceProfile([0.0, 4.0, 6.0, 10.0], [400.0, 440.0, 440.0, 400.0])
    _, refs = _paused_at(codec, [425.0, 430.0, 431.0], release=False, profile=wave)
    assert refs[0] == pytest.approx(431.0, abs=1e-9)

