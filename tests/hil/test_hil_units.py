"""The rig's pieces without processes: bus specs, the timing record, driver plugins."""

from __future__ import annotations

import math
import socket

import numpy as np
import pytest

from ftcnet.errors import InputError
from ftcnet.hil.busspec import parse_bus, port_free
from ftcnet.hil.drivers import (
    BUILTIN_DRIVER,
    SimulatedWinch,
    available_drivers,
    load_driver_factory,
)
from ftcnet.hil.parts import build_node
from ftcnet.hil.timing import TimingRecord, percentiles
from ftcnet.sim.scenario import load_scenario

SHORT = ["duration_s=1", "windows=[]"]


@pytest.mark.parametrize(("text", "iface", "channel"), [
    ("remote", "remote", None),
    ("remote:ws://127.0.0.1:5000/", "remote", "ws://127.0.0.1:5000/"),
    ("virtual", "virtual", "ftcnet-hil"),
    ("virtual:bench", "virtual", "bench"),
    ("socketcan:vcan0", "socketcan", "vcan0"),
    ("pcan:PCAN_USBBUS1", "pcan", "PCAN_USBBUS1"),
])
def test_bus_specs(text, iface, channel):
    spec = parse_bus(text)
    assert (spec.interface, spec.channel) == (iface, channel)
    assert spec.preserves_timestamps == (iface in ("remote", "virtual"))


@pytest.mark.parametrize("text", ["", "nosuchbus", "canbus:0", "socketcan", "socketcan:",
                                  "remote:127.0.0.1:80"])
def test_bad_bus_specs_name_the_spec(text):
    with pytest.raises(InputError, match="--bus"):
        parse_bus(text)


def test_port_free_sees_a_bound_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert not port_free(port)


def test_percentiles_are_numpy_s_in_ms():
    rng = np.random.default_rng(3)
    v = rng.exponential(1e-3, size=1000)
    v[::50] = np.nan  # a STATUS that never came: not a latency
    got = percentiles(v)
    finite = v[np.isfinite(v)]
    assert got["p50_ms"] == pytest.approx(np.median(finite) * 1e3)
    assert got["p99_ms"] == pytest.approx(np.percentile(finite, 99) * 1e3)
    assert got["max_ms"] == pytest.approx(finite.max() * 1e3)
    assert percentiles(np.array([np.nan]))["p50_ms"] is None


def test_timing_record_misses_and_losses():
    # releases every 10 ms; node 1 answers in 2 ms, node 2 in 12 ms in cycle 1 (after
    # SYNC 2: a deadline miss) and never in cycle 2 (lost, a miss too)
    rec = TimingRecord(4, [1, 2])
    for k in range(4):
        rec.released(k, 10e-3 * k, 10e-3 * k - 1e-4)
        rec.expect(k, 1)
        rec.expect(k, 2)
        rec.status(k, 1, 10e-3 * k + 2e-3)
    rec.status(0, 2, 3e-3)
    rec.status(1, 2, 10e-3 + 12e-3)
    rec.status(3, 2, 30e-3 + 4e-3)
    s = rec.summary(period_s=0.01, bitrate=500_000)
    assert s["nodes"]["1"]["deadline_misses"] == 0
    assert s["nodes"]["2"]["deadline_misses"] == 2
    assert s["nodes"]["2"]["status_lost"] == 1
    assert s["frames_lost"] == 1
    assert s["sync_lateness"]["max_ms"] == pytest.approx(0.1)
    assert s["nodes"]["1"]["max_ms"] == pytest.approx(2.0)
    assert s["nodes"]["2"]["max_ms"] == pytest.approx(12.0)
    # a second arrival for the same cycle (a repeated frame) does not count
    rec.status(0, 1, 9e-3)
    assert rec.latency_s()[0, 0] == pytest.approx(2e-3)


def test_timing_record_round_trip(tmp_path):
    import pyarrow.parquet as pq

    rec = TimingRecord(3, [1, 2, 3])
    rec.released(0, 5.0, 5.0)
    rec.expect(0, 2)
    rec.status(0, 2, 5.001)
    rec.save(tmp_path / "t.npz")
    back = TimingRecord.load(tmp_path / "t.npz")
    assert back.cycles_run == 1 and back.nodes == [1, 2, 3]
    np.testing.assert_array_equal(back.arrival_s, rec.arrival_s)
    rec.write_parquet(tmp_path / "t.parquet")
    table = pq.read_table(tmp_path / "t.parquet").to_pydict()
    assert table["cycle"] == [0]
    assert table["latency2_s"][0] == pytest.approx(1e-3)
    assert table["miss1"] == [False] and table["miss2"] == [False]
    assert math.isnan(table["latency1_s"][0])


def test_builtin_driver_is_the_simulated_winch():
    sc = load_scenario("paper_normal", SHORT)
    parts = build_node(sc, 2, BUILTIN_DRIVER)
    assert isinstance(parts.driver, SimulatedWinch)
    assert parts.driver.index == 1
    assert BUILTIN_DRIVER in available_drivers()


def test_plugin_found_by_name_through_entry_points(plugin_path):
    factory = load_driver_factory("benchboard")
    assert factory.__module__ == "hil_benchboard"
    assert "benchboard" in available_drivers()
    sc = load_scenario("paper_normal", SHORT)
    parts = build_node(sc, 1, "benchboard")
    board = parts.driver
    assert type(board).__name__ == "BenchBoard"
    # the H-bridge: 3 V of the 12 V supply is a duty cycle of 0.25, which the bridge
    # applies as 0.25 * 12 V; the encoder comes through the board's counter register
    board.apply_voltage(3.0)
    assert board.duty == 0.25
    assert board.winch.driver.voltage_v == 3.0
    assert board.read_encoder_rad() == board.counter * board.rad_per_count


def test_unknown_driver_names_the_group():
    with pytest.raises(InputError, match=r"'nosuch'.*'ftcnet\.drivers'"):
        load_driver_factory("nosuch")


def test_unknown_node_id_is_bad_input():
    sc = load_scenario("paper_normal", SHORT)
    with pytest.raises(InputError, match="no node 7"):
        build_node(sc, 7)


def test_simulated_winch_steps_like_the_engine_crane():
    """One rope of its own crane follows the lockstep crane's rope (independent
    winches): same voltages, same lengths, bit for bit."""
    from ftcnet.sim.engine import Engine

    sc = load_scenario("paper_fault_paper", ["duration_s=6", "windows=[]", "faults.0.onset_s=4",
                                             "faults.0.end_s=4.3", "faults.1.onset_s=4.3"])
    parts = build_node(sc, 1)
    winch = parts.driver
    eng = Engine(sc)
    T = sc.period_s
    volts = [1.0, -3.0, 2.0]
    for k in range(450):  # across both faults' onsets (4.0 s: 400 sums of 0.01 s is not 4.0)
        winch.apply_voltage(volts[0])
        winch.sync((k + 1) * T)
        eng.crane.step(k * T, T, volts)
        assert winch.true_length_mm() == float(eng.crane.length_mm[0])
