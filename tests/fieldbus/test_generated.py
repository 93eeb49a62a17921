"""The generated modules of the fieldbus: never drifting from their generator.

``_generated_codec`` (the codec of the package's DBC) and ``_generated_stuffing`` (the
frame-length counters) are source written by :mod:`ftcnet.fieldbus.generate` and
committed, so a compiled build compiles them. Sources: the generator itself (the files
must be exactly its output for the DBC now), and the codec of any other DBC, which
compiles the same per-message source with ``exec``: both must give the same bytes,
values and errors (test_codec.py checks the generated one against cantools).
"""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from codec_strategies import signal_values
from ftcnet.errors import CodecError
from ftcnet.fieldbus import DBC_PATH, Codec, Frame, _generated_codec, _generated_stuffing, generate

CODEC = Codec()


@pytest.fixture(scope="module")
def exec_codec(tmp_path_factory):
    """A codec of a copy of the DBC with one more comment line: other bytes, same messages."""
    path = tmp_path_factory.mktemp("dbc") / "copy.dbc"
    path.write_bytes(DBC_PATH.read_bytes() + b"\nCM_ \"a copy: not the package's file\";\n")
    return Codec(path)


def test_committed_modules_are_the_generators_output():
    # regenerate with: python -m ftcnet.fieldbus.generate
    assert generate.CODEC_MODULE.read_text(encoding="utf-8") == generate.codec_module_source()
    assert (generate.STUFFING_MODULE.read_text(encoding="utf-8")
            == generate.stuffing_module_source())
    assert generate.main(["--check"]) == 0
    assert _generated_codec.DBC_SHA256 == generate.dbc_sha256(DBC_PATH)


def test_check_reports_a_stale_module(tmp_path, monkeypatch, capsys):
    stale = tmp_path / "_generated_stuffing.py"
    stale.write_text("# an old version\n", encoding="utf-8")
    monkeypatch.setattr(generate, "STUFFING_MODULE", stale)
    assert generate.main(["--check"]) == 1
    assert "_generated_stuffing.py: differ" in capsys.readouterr().out
    assert stale.read_text(encoding="utf-8") == "# an old version\n"  # --check writes nothing
    assert generate.main([]) == 0
    assert stale.read_text(encoding="utf-8") == generate.stuffing_module_source()


def test_package_dbc_uses_the_generated_functions_another_dbc_compiles_its_own(exec_codec):
    for spec in CODEC.specs:
        gen = CODEC._by_key[(spec.base, spec.node)]
        own = exec_codec._by_key[(spec.base, spec.node)]
        assert gen.encode is _generated_codec.CODECS[spec.name][0]
        assert own.encode is not gen.encode and own.decode is not gen.decode
        assert (own.crc is None) == (gen.crc is None) == (not spec.e2e)
    assert _generated_stuffing.BY_DLC[8].__name__ == "bits8"


def test_one_codec_per_layout(exec_codec):
    # the messages of one base name differ only in id: one encoder, decoder and CRC for
    # all of them, generated and exec-compiled alike (the CRC starts from each id)
    for codec in (CODEC, exec_codec):
        for base in ("EMCY", "CMD", "STATUS", "COND", "HEARTBEAT"):
            compiled = [codec._by_key[(base, n)] for n in codec.nodes]
            assert len({id(c.encode) for c in compiled}) == 1
            assert len({id(c.decode) for c in compiled}) == 1
            assert len({c.crc0 for c in compiled}) == len(compiled)
    source = generate.codec_module_source()
    assert source.count("def STATUS_encode(") == 1 and "def STATUS_1_encode(" not in source


def test_generated_crc_equals_the_loop():
    # e2e_crc is the reference loop: the unrolled CRC of each layout from crc_data_id
    from ftcnet.fieldbus.crc import crc_data_id, e2e_crc

    payload = bytes(range(7, 15))
    for spec in CODEC.specs:
        if spec.e2e:
            crc = _generated_codec.CODECS[spec.name][2]
            assert crc is not None
            data = payload[: spec.dlc]
            assert crc(data, crc_data_id(spec.arbitration_id)) == e2e_crc(
                spec.arbitration_id, data
            )


@pytest.mark.parametrize("spec", CODEC.specs, ids=lambda s: s.name)
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_exec_codec_equals_generated_codec(exec_codec, spec, data):
    values = data.draw(signal_values(spec))
    ours = CODEC.encode(spec.base, spec.node, values)
    theirs = exec_codec.encode(spec.base, spec.node, values)
    assert ours == theirs
    payload = data.draw(st.binary(min_size=spec.dlc, max_size=spec.dlc))
    frame = Frame(spec.arbitration_id, payload)
    try:
        expected = CODEC.decode_e2e(frame)
    except CodecError as exc:
        with pytest.raises(CodecError) as info:
            exec_codec.decode_e2e(frame)
        assert str(info.value) == str(exc)
    else:
        assert exec_codec.decode_e2e(frame) == expected


@pytest.mark.parametrize(("message", "node", "signals"), [
    ("HEARTBEAT", 1, {"node_state": 99}),
    ("STATUS", 2, {"length_mm": -5.0, "velocity_mm_s": 0.0, "voltage_v": 0.0,
                   "perf_index_mm_s": 0.0}),
    ("STATUS", 2, {"length_mm": 1.0}),
    ("SYNC", None, {"cycle": "7"}),
])
def test_exec_codec_raises_the_generated_codecs_errors(exec_codec, message, node, signals):
    with pytest.raises(CodecError) as gen:
        CODEC.encode(message, node, signals)
    with pytest.raises(CodecError) as own:
        exec_codec.encode(message, node, signals)
    assert str(own.value) == str(gen.value)
