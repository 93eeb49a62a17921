"""Data other tools read: the CAN log of a run in BLF, ASC and MF4 read back with
python-can, decoded with cantools (the shipped DBC) and, for MF4, with asammdf alone;
the schema metadata of traces.parquet; the python-control models of a Result."""

from __future__ import annotations

import re
from datetime import datetime
from pathlib import Path

import can
import cantools
import numpy as np
import pytest

from ftcnet.fieldbus.database import DBC_PATH
from ftcnet.sim.engine import run
from ftcnet.sim.result import Result
from ftcnet.sim.scenario import load_scenario

START = 1_767_225_600.25  # 2026-01-01 00:00:00.25 UTC, the run's absolute start


@pytest.fixture(scope="module")
def short_run() -> Result:
    sc = load_scenario("paper_normal", ["duration_s=1.0", 'outputs.can_log="asc"'])
    res = run(sc)
    res.started_unix_s = START
    return res


def _write(res: Result, fmt: str, tmp_path: Path) -> Path:
    res.can_log_format = fmt
    out = res.write(tmp_path / fmt)
    return out / f"can.{fmt}"


@pytest.mark.parametrize(("fmt", "tol_s"), [("blf", 0.5e-9), ("asc", 0.5e-6), ("mf4", 1e-12)])
def test_log_reads_back_with_python_can_and_decodes_with_cantools(
    short_run: Result, tmp_path: Path, fmt: str, tol_s: float
) -> None:
    path = _write(short_run, fmt, tmp_path)
    db = cantools.database.load_file(str(DBC_PATH))
    with can.LogReader(path) as reader:
        msgs = [m for m in reader if not m.is_error_frame and not m.is_remote_frame]
    assert short_run.can_log is not None
    assert len(msgs) == len(short_run.can_log) == short_run.bus.frames
    # python-can gives MF4 times from the header's absolute start, BLF and ASC from 0
    offset = msgs[0].timestamp - short_run.can_log[0][0] if fmt == "mf4" else 0.0
    if fmt == "mf4":
        assert offset == pytest.approx(START, abs=1e-3)
        tol_s = 1e-6  # float64 at today's epoch (python-can adds the start)
    for m, (t, arb, data) in zip(msgs, short_run.can_log, strict=True):
        assert (m.arbitration_id, bytes(m.data)) == (arb, data)
        assert abs(m.timestamp - offset - t) <= tol_s + 1e-12
    status = db.get_message_by_name("STATUS_1")
    frames = [m for m in msgs if m.arbitration_id == status.frame_id]
    assert frames
    sig = db.decode_message(status.frame_id, bytes(frames[-1].data))
    assert abs(sig["length_mm"] - short_run.traces["ym1_mm"][-1]) < 1.0


def test_asc_header_date_matches_its_trigger_block(short_run: Result, tmp_path: Path) -> None:
    text = _write(short_run, "asc", tmp_path).read_text()
    date = re.search(r"^date (.+)$", text, re.M)
    trigger = re.search(r"^Begin Triggerblock (.+)$", text, re.M)
    assert date and trigger and date.group(1) == trigger.group(1)
    # the run's start, in local time as python-can writes ASC dates (ms resolution)
    expected = datetime.fromtimestamp(START).strftime("%a %b %d %H:%M:%S.250 %Y")
    assert date.group(1) == expected


def test_mf4_is_read_by_asammdf_with_the_shipped_dbc(short_run: Result, tmp_path: Path) -> None:
    asammdf = pytest.importorskip("asammdf")
    path = _write(short_run, "mf4", tmp_path)
    mdf = asammdf.MDF(str(path))
    try:
        assert mdf.header.start_time.timestamp() == pytest.approx(START, abs=1e-3)
        decoded = mdf.extract_bus_logging({"CAN": [(str(DBC_PATH), 0)]})
        names = {ch.name for ch in decoded.iter_channels()}
        assert {"length_mm", "reference_mm", "cycle"} <= names
        assert short_run.can_log is not None
        status_id = cantools.database.load_file(str(DBC_PATH)).get_message_by_name(
            "STATUS_1").frame_id
        sent = [t for t, arb, _ in short_run.can_log if arb == status_id]
        # the decoded STATUS_1 length: its times are the simulated ones, from the start
        group = next(i for i, g in enumerate(decoded.groups)
                     if f"ID=0x{status_id:X}" in (g.channel_group.acq_name or ""))
        length = decoded.get("length_mm", group=group)
        assert len(length.timestamps) == len(sent)
        np.testing.assert_allclose(length.timestamps, sent, rtol=0, atol=1e-12)
        ym = short_run.traces["ym1_mm"]
        assert abs(float(length.samples[-1]) - ym[-1]) < 1.0  # the DBC's scaling applied
    finally:
        mdf.close()


def test_result_read_gives_back_an_mf4_log(short_run: Result, tmp_path: Path) -> None:
    path = _write(short_run, "mf4", tmp_path)
    back = Result.read(path.parent)
    assert back.can_log == short_run.can_log  # float64 seconds: exact
    assert back.started_unix_s == START


def test_traces_parquet_carries_units_scenario_seed_and_version(
    short_run: Result, tmp_path: Path
) -> None:
    import pyarrow.parquet as pq

    from ftcnet import __version__

    out = short_run.write(tmp_path / "run")
    schema = pq.read_schema(out / "traces.parquet")
    meta = {k.decode(): v.decode() for k, v in (schema.metadata or {}).items()}
    assert meta["ftcnet.scenario"] == "paper_normal"
    assert meta["ftcnet.seed"] == str(short_run.scenario["seed"])
    assert meta["ftcnet.version"] == __version__
    unit = {f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in schema}
    assert unit["t_s"] == "s" and unit["y1_mm"] == "mm" and unit["u2_v"] == "V"
    assert unit["k_hat3_mm_s_v"] == "mm/(s V)" and unit["r_hat1_ohm"] == "ohm"
    assert unit["perf1_mm_s"] == "mm s" and unit["health1"] == "FaultClass"
    assert all(unit[c] for c in short_run.traces)  # every column has its unit


# --- python-control models ----------------------------------------------------------


def test_plant_and_controller_close_the_imc_loop(short_run: Result) -> None:
    """With the identified model equal to the design model, the IMC-PD (10) closes the
    loop to exactly 1 / (eps s + 1) (the paper's design), checked with python-control."""
    import control

    res = Result(
        scenario_name="unit", traces=dict(short_run.traces), events=[], bus=short_run.bus,
        simulated_s=short_run.simulated_s, scenario=short_run.scenario,
    )
    spec = res.scenario["actuators"][1]
    n = len(res.t_s)
    res.traces["k_hat2_mm_s_v"] = np.full(n, spec["model_k_mm_s_v"])
    res.traces["tau_hat2_s"] = np.full(n, spec["model_tau_s"])
    res.traces["eps2_s"] = np.where(res.t_s >= 0.5, 2.0, spec["eps_s"])
    g, c = res.plant_model(2, 0.75), res.controller(2, 0.75)
    assert (g.input_labels, g.output_labels) == (["u2"], ["y2"])
    assert (c.input_labels, c.output_labels) == (["e2"], ["u2"])
    loop = control.feedback(c * g, 1)  # the PD kp + kd s is improper: transfer functions
    target = control.tf([1.0], [2.0, 1.0])
    w = np.logspace(-2, 1, 7)
    np.testing.assert_allclose(
        loop.frequency_response(w).complex.ravel(), target.frequency_response(w).complex.ravel(),
        rtol=1e-9,
    )
    # before the retuning at 0.5 s the scenario's eps is in force
    kp = 1.0 / (spec["model_k_mm_s_v"] * spec["eps_s"])
    assert res.controller(2, 0.25).dcgain() == pytest.approx(kp)
    from ftcnet.errors import InputError

    with pytest.raises(InputError, match="t_s must lie in the run"):
        res.plant_model(2, 5.0)
    with pytest.raises(InputError, match=r"node must be 1\.\.3"):
        res.controller(4, 0.5)
