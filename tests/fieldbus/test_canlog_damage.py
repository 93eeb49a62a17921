"""Damaged logs are reported (issue item 5): ``ftcnet log decode`` counts what it could
not read and exits 2 under ``--strict``; a BLF with a damaged object structure is an
error.

Each damage is made by hand from a log written by :class:`CanLogWriter` (or by
python-can's ``BLFWriter`` with a chosen container size): a cut, one changed field,
a deleted, duplicated or swapped line, a grown object size. The expected counts are
those of the edit: one edited line is one unparsed line; a deleted STATUS line is one
alive-counter gap and a duplicated one a repetition (AUTOSAR E2E profile 1: a counter
delta of 0 is a repetition, a delta above 1 a loss).
"""

from __future__ import annotations

import json
import random
import struct

import can
import pytest
from can.io import blf
from test_canlog import traffic

from ftcnet.cli import main
from ftcnet.errors import ConfigurationError
from ftcnet.fieldbus import Codec, E2ESender
from ftcnet.fieldbus.canlog import CanLogWriter, e2e_faults, read_log, read_log_report

CODEC = Codec()


@pytest.fixture()
def asc_lines(tmp_path):
    path = tmp_path / "good.asc"
    with CanLogWriter(path) as w:
        traffic(w, cycles=20)
    return path.read_text().splitlines(keepends=True)


def _decode(path, *extra):
    return main(["log", "decode", str(path), "--json", *extra])


def _damage(capsys, path, strict_code=2):
    """Run decode with and without --strict; return the JSON damage record."""
    assert _decode(path, "--strict") == strict_code
    captured = capsys.readouterr()
    if strict_code:
        assert captured.err.splitlines()[-1].startswith("ftcnet log decode: error: ")
    else:
        assert captured.err == ""
    assert _decode(path) == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    if strict_code:
        assert "warning" in captured.err and "damaged log" in captured.err
        assert data["warnings"] and not data["damage"]["clean"]
    return data["damage"]


def test_clean_log_passes_strict(tmp_path, capsys, asc_lines):
    path = tmp_path / "clean.asc"
    path.write_text("".join(asc_lines))
    d = _damage(capsys, path, strict_code=0)
    assert d["clean"] and d["unparsed_lines"] == 0 and d["e2e_failures"] == 0
    assert d["truncated"] is None and d["rejected_frames"] == 0


def test_every_cut_asc_is_reported(tmp_path, capsys, asc_lines):
    text = "".join(asc_lines).encode()
    rng = random.Random(5)
    cuts = sorted(rng.randrange(600, len(text) - 1) for _ in range(40))
    for cut in cuts:
        path = tmp_path / f"cut{cut}.asc"
        path.write_bytes(text[:cut])
        d = _damage(capsys, path)
        assert d["truncated"] is not None, cut


@pytest.mark.parametrize(("edit", "field", "count"), [
    (lambda s: s.replace(" Rx ", " Rq "), "unparsed_lines", 1),     # direction
    (lambda s: s.replace(" 1  ", " q  ", 1), "unparsed_lines", 1),  # channel
    (lambda s: s.replace(".", "?", 1), "unparsed_lines", 1),        # time stamp
    (lambda s: s[:-4] + "G" + s[-3:], "unparsed_lines", 1),         # a data byte's hex digit
    (lambda s: s[: s.rindex(" ")] + "\n", "unparsed_lines", 1),     # a data byte missing
])
def test_damaged_line_is_counted(tmp_path, capsys, asc_lines, edit, field, count):
    lines = list(asc_lines)
    i = next(k for k, s in enumerate(lines) if " 181 " in s and k > 20)  # a STATUS_1 line
    lines[i] = edit(lines[i])
    path = tmp_path / "edited.asc"
    path.write_text("".join(lines))
    d = _damage(capsys, path)
    assert d[field] == count
    assert d["unparsed"][0]["line"] == i + 1


def test_payload_flip_deleted_duplicated_and_swapped_lines(tmp_path, capsys, asc_lines):
    status = [k for k, s in enumerate(asc_lines) if " 181 " in s]
    lines = list(asc_lines)
    # a flipped bit in the length signal's byte: the CRC fails (codec rejection)
    s = lines[status[3]]
    lines[status[3]] = s[:-3] + f"{int(s[-3:-1], 16) ^ 0x10:02X}" + "\n"
    path = tmp_path / "flip.asc"
    path.write_text("".join(lines))
    d = _damage(capsys, path)
    assert d["rejected_frames"] == 1 and d["unparsed_lines"] == 0
    # a deleted STATUS_1 line: one gap of its alive counter
    lines = list(asc_lines)
    del lines[status[5]]
    path.write_text("".join(lines))
    d = _damage(capsys, path)
    assert d["e2e_failures"] == 1 and "missing" in d["e2e"][0]["reason"]
    # a duplicated one: its counter repeats
    lines = list(asc_lines)
    lines.insert(status[5], lines[status[5]])
    path.write_text("".join(lines))
    d = _damage(capsys, path)
    assert d["e2e_failures"] == 1 and "repeats" in d["e2e"][0]["reason"]
    # two frames swapped: a time that goes back
    lines = list(asc_lines)
    lines[status[5]], lines[status[5] + 1] = lines[status[5] + 1], lines[status[5]]
    path.write_text("".join(lines))
    d = _damage(capsys, path)
    assert d["out_of_order"] == 1


def test_strict_writes_no_trace_of_a_damaged_log(tmp_path, capsys, asc_lines):
    path = tmp_path / "cut.asc"
    path.write_text("".join(asc_lines[:-3]))
    trace = tmp_path / "t.csv"
    assert main(["log", "decode", str(path), "--strict", "--trace", str(trace)]) == 2
    assert "error" in capsys.readouterr().err
    assert not trace.exists()
    assert main(["log", "decode", str(path), "--trace", str(trace)]) == 0
    assert trace.exists()


def test_e2e_faults_of_a_sequence():
    tx = E2ESender()
    frames = [CODEC.encode("STATUS", 1, {"length_mm": 400.0, "velocity_mm_s": 0.0,
                                         "voltage_v": 0.0, "perf_index_mm_s": 0.0}, e2e=tx)
              for _ in range(5)]
    # counters 0 1 2 3 4 -> keep 0, 1, 1 (repeated), 3 (after 1: one missing), 4
    seq = [frames[0], frames[1], frames[1], frames[3], frames[4]]
    faults = e2e_faults(seq, CODEC)
    assert [seq.index(f) if f is not frames[1] else 2 for f, _ in faults] == [2, 3]
    assert "repeats" in faults[0][1] and "after 1" in faults[1][1]
    assert e2e_faults(frames, CODEC) == []


def _frames(n):
    return sorted(traffic(cycles=n), key=lambda f: f.timestamp)


def _write_blf(path, frames, **options):
    with can.BLFWriter(str(path), channel=1, **options) as w:
        for f in frames:
            w.on_message_received(can.Message(timestamp=f.timestamp, arbitration_id=
                                              f.arbitration_id, data=f.data,
                                              is_extended_id=False))


def _containers(raw):
    head = blf.FILE_HEADER_STRUCT.unpack_from(raw, 0)
    pos, out = head[1], []
    while pos < len(raw):
        size = blf.OBJ_HEADER_BASE_STRUCT.unpack_from(raw, pos)[3]
        out.append((pos, size))
        pos += size + size % 4
    return out


def test_blf_with_a_grown_container_size_is_an_error(tmp_path):
    """The issue's case: python-can read 2,727 of 7,600 frames and said nothing."""
    frames = _frames(40)
    path = tmp_path / "multi.blf"
    _write_blf(path, frames, max_container_size=1024)
    assert len(read_log(path)) == len(frames)
    raw = bytearray(path.read_bytes())
    boxes = _containers(raw)
    assert len(boxes) > 3
    p1, _ = boxes[1]
    struct.pack_into("<L", raw, p1 + 8, len(raw) - p1)  # container 1 swallows the rest
    bad = tmp_path / "grown.blf"
    bad.write_bytes(bytes(raw))
    got = sum(1 for m in can.BLFReader(str(bad)) if not m.is_error_frame)
    assert 0 < got < len(frames)  # python-can alone: a shorter log, no word
    with pytest.raises(ConfigurationError, match="damaged: container 1"):
        read_log(bad)
    assert main(["log", "decode", str(bad)]) == 2


def test_blf_with_a_bad_object_size_is_an_error(tmp_path):
    frames = _frames(10)
    path = tmp_path / "plain.blf"
    _write_blf(path, frames, compression_level=0)  # objects readable in the file
    raw = bytearray(path.read_bytes())
    at = [i for i in range(len(raw)) if raw[i:i + 4] == b"LOBJ"][5]  # an inner object
    size = struct.unpack_from("<L", raw, at + 8)[0]
    for new, match in [(size + 4000, "declares"), (size * 16, "declares")]:
        edited = bytearray(raw)
        struct.pack_into("<L", edited, at + 8, new)
        bad = tmp_path / f"size{new}.blf"
        bad.write_bytes(bytes(edited))
        with pytest.raises(ConfigurationError, match=match):
            read_log(bad)
    assert read_log_report(path).damage.clean

