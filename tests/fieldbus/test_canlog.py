"""BLF and ASC logs and decoded traces: write, read back, compare (after python-can's
logformats tests); the ``ftcnet log decode`` and ``ftcnet bus analyze`` commands.

Resolutions: BLF stores integer nanoseconds, ASC six decimals (Vector formats as
python-can writes them).
"""

from __future__ import annotations

import csv
import json

import pyarrow.parquet as pq
import pytest

from ftcnet.cli import main
from ftcnet.errors import ConfigurationError
from ftcnet.fieldbus import Codec, E2ESender, LockstepBus
from ftcnet.fieldbus.canlog import CanLogWriter, read_log, write_decoded_trace

CODEC = Codec()


def traffic(listener=None, cycles=30):
    bus = LockstepBus()
    if listener is not None:
        bus.add_listener(listener)
    coord, node = bus.endpoint("coordinator"), bus.endpoint("node1")
    tx = E2ESender()
    for c in range(cycles):
        coord.send(CODEC.encode("SYNC", None, {"cycle": c}))
        coord.send(CODEC.encode("CMD", 1, {"reference_mm": 400.0 + c, "mode": 0,
                                           "faulty_node": 0, "fault_class": 0,
                                           "iteration": 0, "faulty_mask": 0,
                                           "sto": 0, "brake": 0}, e2e=tx))
        bus.transmit_window(c * 0.01)
        node.send(CODEC.encode("STATUS", 1, {"length_mm": 399.5 + c, "velocity_mm_s": 1.0,
                                             "voltage_v": 0.5, "perf_index_mm_s": c},
                               e2e=tx))
        bus.transmit_window(c * 0.01)
    return coord.drain() + node.drain()


@pytest.mark.parametrize(("suffix", "resolution_s"), [(".blf", 1e-9), (".asc", 1e-6)])
def test_log_round_trip_identical_frames_and_timestamps(tmp_path, suffix, resolution_s):
    path = tmp_path / f"run{suffix}"
    with CanLogWriter(path) as w:
        traffic(w)
    written = sorted(traffic(), key=lambda f: f.timestamp)
    back = read_log(path)
    assert len(back) == len(written) == 90
    assert [(f.arbitration_id, f.data) for f in back] == [
        (f.arbitration_id, f.data) for f in written]
    for f, g in zip(written, back, strict=True):
        assert abs(f.timestamp - g.timestamp) <= resolution_s / 2 + 1e-12
    assert not list(tmp_path.glob("*.part*"))  # written under a temporary name


def test_interrupted_log_leaves_no_file(tmp_path):
    path = tmp_path / "broken.blf"
    with pytest.raises(RuntimeError), CanLogWriter(path) as w:
        traffic(w, cycles=2)
        raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_decoded_trace(tmp_path, suffix):
    frames = sorted(traffic(cycles=3), key=lambda f: f.timestamp)
    out = tmp_path / f"trace{suffix}"
    n = write_decoded_trace(frames, out, CODEC)
    # SYNC 1 signal, CMD_1 10, STATUS_1 6 per cycle
    assert n == 3 * (1 + 10 + 6)
    if suffix == ".csv":
        with open(out, newline="") as fh:
            rows = list(csv.DictReader(fh))
        values = [(r["message"], r["signal"], float(r["value"])) for r in rows]
    else:
        t = pq.read_table(out).to_pylist()
        values = [(r["message"], r["signal"], r["value"]) for r in t]
    assert ("STATUS_1", "length_mm", 401.5) in values
    assert ("CMD_1", "reference_mm", 402.0) in values


def test_cli_log_decode(tmp_path, capsys):
    path = tmp_path / "run.asc"
    with CanLogWriter(path) as w:
        frames = traffic(w, cycles=2)
    status0 = next(f for f in frames if f.arbitration_id == 0x181)
    crc = CODEC.decode(status0).signals["crc"]
    assert main(["log", "decode", str(path), "--message", "STATUS"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split() == [f"{status0.timestamp:.6f}", "STATUS_1", f"crc={crc}",
                              "alive=0", "length_mm=399.50", "velocity_mm_s=1.0",
                              "voltage_v=0.50", "perf_index_mm_s=0"]
    assert out[-1].endswith("6 frames, 6 decoded, 0 rejected")
    trace = tmp_path / "t.csv"
    assert main(["log", "decode", str(path), "--json", "--trace", str(trace)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["frames"] == 6 and data["rejected"] == [] and data["trace_rows"] == 34
    assert data["shown"][1]["signals"]["mode"] == "RUN"


def test_cli_log_decode_bad_input(tmp_path, capsys):
    assert main(["log", "decode", str(tmp_path / "missing.blf")]) == 2
    assert "must be an existing file" in capsys.readouterr().err
    assert main(["log", "decode", str(tmp_path / "x.txt")]) == 2
    assert "must end in one of" in capsys.readouterr().err
    with pytest.raises(ConfigurationError):
        CanLogWriter(tmp_path / "x.log")


def test_cli_bus_analyze(capsys):
    assert main(["bus", "analyze", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["schedulable"] is True
    assert data["load_pct_mean"] == pytest.approx(19.3)
    assert data["load_pct_peak"] == pytest.approx(26.2)
    sync = data["messages"][0]
    assert sync["name"] == "SYNC" and sync["response_us"] == pytest.approx(460.0)
    # at 125 kbit/s and a 2 ms cycle the schedule is overloaded: a result, reported with
    # exit 0 (docs/design.md §11 keeps 1 for internal errors, review finding 8)
    assert main(["bus", "analyze", "--bitrate", "125000", "--period-ms", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["schedulable"] is False
    assert main(["bus", "analyze", "--bitrate", "125000", "--period-ms", "2"]) == 0
    assert "every deadline holds: NO" in capsys.readouterr().out
    # the DBC defines nodes 1..3; CAN 2.0 bitrates are 10 kbit/s .. 1 Mbit/s
    for bad, msg in [
        (["--nodes", "0"], "--nodes must be an integer in [1, 3], got 0"),
        (["--nodes", "99"], "--nodes must be an integer in [1, 3], got 99"),
        (["--bitrate", "1e12"], "--bitrate must be in [10000.0, 1000000.0] bit/s"),
        (["--bitrate", "5000"], "--bitrate must be in [10000.0, 1000000.0] bit/s"),
    ]:
        assert main(["bus", "analyze", *bad]) == 2
        assert msg in capsys.readouterr().err
    assert main(["bus"]) == 2


def _corrupt_copies(tmp_path):
    """A good BLF (python-can zlib-compresses its objects), then damaged copies."""
    good = tmp_path / "good.blf"
    with CanLogWriter(good) as w:
        traffic(w, cycles=40)
    raw = good.read_bytes()
    overwritten = bytearray(raw)
    overwritten[200:208] = b"\xff" * 8  # inside the first compressed container
    return {
        "overwritten": bytes(overwritten),  # zlib.error from python-can's reader
        "random": bytes(range(7, 17)),  # struct.error: shorter than a header
    }


@pytest.mark.parametrize("damage", ["overwritten", "random"])
def test_damaged_blf_is_a_configuration_error(tmp_path, capsys, damage):
    # Review finding 5: these raised zlib.error / struct.error (exit 1, "internal").
    path = tmp_path / f"{damage}.blf"
    path.write_bytes(_corrupt_copies(tmp_path)[damage])
    with pytest.raises(ConfigurationError, match=r"cannot be read"):
        read_log(path)
    assert main(["log", "decode", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err


def test_log_without_frames_warns(tmp_path, capsys):
    path = tmp_path / "garbage.asc"
    path.write_text("this is not\na CAN log\n")
    assert main(["log", "decode", str(path)]) == 0
    assert "no CAN frames" in capsys.readouterr().err


def test_writer_that_cannot_open_leaves_nothing(tmp_path):
    with pytest.raises(OSError):
        CanLogWriter(tmp_path / "missing-dir" / "x.blf")
    assert list(tmp_path.iterdir()) == []


def test_truncated_or_foreign_blf_is_a_configuration_error(tmp_path, capsys):
    # Review finding 5: the first 1000 bytes of a BLF decoded as a shorter log, exit 0;
    # a text file named .blf raised BLFParseError (exit 1).
    good = tmp_path / "good.blf"
    with CanLogWriter(good) as w:
        traffic(w, cycles=40)
    raw = good.read_bytes()
    assert len(raw) > 1000
    cut = tmp_path / "cut.blf"
    cut.write_bytes(raw[:1000])
    with pytest.raises(ConfigurationError, match=rf"truncated: .* declares {len(raw)} bytes"):
        read_log(cut)
    text = tmp_path / "text.blf"
    text.write_text("not a log at all, just more than a header's worth of text " * 4)
    assert main(["log", "decode", str(text)]) == 2
    assert "cannot be read: BLFParseError" in capsys.readouterr().err
    assert len(read_log(good)) == len(traffic(cycles=40))  # the intact file still reads
