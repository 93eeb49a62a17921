"""Result: write-then-read round trips of the results folder and atomic writing."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ftcnet.atomic import atomic_write
from ftcnet.errors import InputError
from ftcnet.sim import result as result_mod
from ftcnet.sim.result import BusSummary, EventRecord, Result


def _result(n: int = 500, with_log: bool = False) -> Result:
    rng = np.random.default_rng(7)
    t = np.arange(n) * 0.01
    traces: dict[str, np.ndarray] = {"t_s": t}
    for k in (1, 2, 3):
        traces[f"r{k}_mm"] = np.full(n, 400.0)
        traces[f"y{k}_mm"] = 400.0 + rng.normal(0.0, 1.0, n) + k
        traces[f"u{k}_v"] = rng.normal(0.0, 3.0, n)
        traces[f"health{k}"] = np.zeros(n, dtype=np.int64)
    events = [
        EventRecord(1.5, "fault_onset", 1, 1, {"label": "fault type 1"}),
        EventRecord(1.83, "detection", 0, None, {"deviation_mm": 26.25}),
        EventRecord(2.1, "reconfiguration", 1, 1, {"eps_s": [1.0, 1.4, 1.4], "iteration": 1}),
    ]
    # first frame after t = 0 (python-can's writers are relative to the first object) and
    # times that are not whole nanoseconds in binary (BLF truncates to integer ns)
    log = (
        [(0.00017, 0x080, b"\x01\x00"), (0.000295, 0x181, bytes(range(8))),
         (1.23456789, 0x201, bytes(8))]
        if with_log else None
    )
    return Result(
        scenario_name="unit",
        traces=traces,
        events=events,
        bus=BusSummary(
            frames=1234, dropped=2, crc_errors=1, overruns=0,
            load_pct_mean=12.5, load_pct_max=20.25,
        ),
        simulated_s=n * 0.01,
        wall_s=0.125,
        metrics={"J_mm": 2.5, "max_deviation_mm": 7.0, "windows": []},
        scenario={"coordinator": {"delta_mm": 25.0}},
        can_log=log,
    )


# Resolution of the formats (python-can's writers): BLF integer nanoseconds, rounded to
# the nearest by CanLogWriter, so |dt| <= 0.5 ns; ASC six decimals, |dt| <= 0.5 us.
@pytest.mark.parametrize(("fmt", "tol_s"), [("asc", 0.5e-6), ("blf", 0.5e-9)])
def test_round_trip_is_exact(tmp_path: Path, fmt: str, tol_s: float) -> None:
    res = _result(with_log=True)
    res.can_log_format = fmt
    out = res.write(tmp_path / "run")
    back = Result.read(out)
    assert back.scenario_name == "unit"
    assert sorted(back.traces) == sorted(res.traces)
    for k, v in res.traces.items():
        np.testing.assert_array_equal(back.traces[k], v)  # Parquet float64 is lossless
        assert back.traces[k].dtype == v.dtype
    assert back.events == res.events
    assert back.bus == res.bus
    assert (back.simulated_s, back.wall_s) == (res.simulated_s, res.wall_s)
    assert back.metrics == res.metrics
    assert back.can_log is not None and res.can_log is not None
    assert [(a, d) for _, a, d in back.can_log] == [(a, d) for _, a, d in res.can_log]
    dt = np.array([t for t, _, _ in back.can_log]) - [t for t, _, _ in res.can_log]
    assert np.max(np.abs(dt)) <= tol_s * (1 + 1e-9)  # (float noise of the seconds)
    assert back.can_log_format == fmt
    assert (out / f"can.{fmt}").exists()


def test_files_of_the_folder(tmp_path: Path) -> None:
    out = _result().write(tmp_path / "run")
    names = sorted(p.name for p in out.iterdir())
    assert names == ["events.jsonl", "summary.json", "traces.parquet"]
    assert json.loads((out / "summary.json").read_text())["files"] == [
        "events.jsonl", "traces.parquet",
    ]  # the manifest: every file of the run but the summary itself
    lines = (out / "events.jsonl").read_text().splitlines()
    assert [json.loads(line)["kind"] for line in lines] == [
        "fault_onset", "detection", "reconfiguration",
    ]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["bus"]["frames"] == 1234
    assert summary["events"][0] == {
        "t_s": 1.5, "kind": "fault_onset", "node": 1, "fault_class": "LOSS_OF_EFFECTIVENESS",
    }


def test_to_pandas_matches_traces() -> None:
    res = _result(100)
    df = res.to_pandas()
    assert df.index.name == "t_s"
    assert df.shape == (100, len(res.traces) - 1)
    np.testing.assert_array_equal(df["y2_mm"].to_numpy(), res.traces["y2_mm"])
    # deviation is max - min over the three ropes, sample by sample (eq. 29's summand)
    y = np.column_stack([res.traces[f"y{k}_mm"] for k in (1, 2, 3)])
    np.testing.assert_array_equal(res.deviation_mm(), y.max(axis=1) - y.min(axis=1))


def test_interrupted_write_leaves_no_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "run"
    _result().write(out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    import pyarrow.parquet as pq

    def interrupted(table: object, where: object, **_: object) -> None:
        Path(str(where)).write_bytes(b"PAR1 half a file")
        raise KeyboardInterrupt

    monkeypatch.setattr(pq, "write_table", interrupted)
    with pytest.raises(KeyboardInterrupt):
        _result(200).write(out)
    after = {p.name: p.read_bytes() for p in out.iterdir()}
    assert after == before  # old complete files untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no temporary left


def test_interrupted_first_write_leaves_nothing(tmp_path: Path) -> None:
    target = tmp_path / "x.json"
    with pytest.raises(RuntimeError), atomic_write(target) as fh:
        fh.write('{"half": ')
        raise RuntimeError("killed")
    assert list(tmp_path.iterdir()) == []


def test_read_incomplete_folder_is_input_error(tmp_path: Path) -> None:
    out = _result().write(tmp_path / "run")
    (out / result_mod.SUMMARY_FILE).unlink()
    with pytest.raises(ValueError, match="not a complete results folder"):
        Result.read(out)


def test_traces_of_unequal_length_are_refused() -> None:
    with pytest.raises(ValueError, match="same length"):
        Result(
            scenario_name="x",
            traces={"t_s": np.zeros(3), "y1_mm": np.zeros(2)},
            events=[],
            bus=BusSummary(0, 0, 0, 0, 0.0, 0.0),
            simulated_s=0.03,
        )


def test_written_files_get_the_umask_mode(tmp_path: Path) -> None:
    import os
    import stat

    mask = os.umask(0o022)
    try:
        out = _result().write(tmp_path / "run")
    finally:
        os.umask(mask)
    for p in out.iterdir():
        assert stat.S_IMODE(p.stat().st_mode) == 0o644, p.name


def test_rerun_into_the_same_folder_leaves_nothing_of_the_first(tmp_path: Path) -> None:
    # Review finding 4: a first run with a CAN log and an extra file, then a run without
    # them into the same folder: the folder must hold the second run only.
    out = tmp_path / "mix"
    first = _result(with_log=True)
    first.write(out, extra_files={"response.png": lambda p: p.write_bytes(b"png")})
    assert (out / "can.asc").exists() and (out / "response.png").exists()
    second = _result(100)
    second.scenario_name = "second"
    second.write(out)
    assert sorted(p.name for p in out.iterdir()) == [
        "events.jsonl", "summary.json", "traces.parquet",
    ]
    back = Result.read(out)
    assert back.scenario_name == "second" and back.can_log is None
    assert len(back.t_s) == 100
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mix"]


def test_read_ignores_files_the_manifest_does_not_list(tmp_path: Path) -> None:
    src = _result(with_log=True).write(tmp_path / "a")
    out = _result(50).write(tmp_path / "b")
    (out / "can.asc").write_bytes((src / "can.asc").read_bytes())  # a stray log
    assert Result.read(out).can_log is None


def test_output_flags_off_write_neither_traces_nor_events(tmp_path: Path) -> None:
    out = _result().write(tmp_path / "run", traces=False, events=False)
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]
    back = Result.read(out)
    assert back.traces == {} and back.events == []
    assert back.bus == _result().bus


@pytest.mark.parametrize("kind", ["file", "foreign folder"])
def test_an_existing_path_that_is_not_a_results_folder_is_refused(
    tmp_path: Path, kind: str
) -> None:
    target = tmp_path / "out"
    if kind == "file":
        target.write_text("keep me")
    else:
        target.mkdir()
        (target / "notes.txt").write_text("keep me")
    with pytest.raises(InputError, match=r"cannot write the results folder"):
        _result().write(target)
    kept = target if kind == "file" else target / "notes.txt"
    assert kept.read_text() == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_unwritable_parent_is_input_error(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("")
    with pytest.raises(InputError, match=r"f/run: cannot write the results folder"):
        _result().write(tmp_path / "f" / "run")  # the parent is a file


def test_extra_files_may_not_shadow_the_run_files(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="extra file names"):
        _result().write(tmp_path / "run", extra_files={"summary.json": lambda p: None})
    assert list(tmp_path.iterdir()) == []


def test_plot_draws_the_traces_and_their_deviation() -> None:
    """Result.plot(): the lines carry exactly the traces, the deviation is max - min of
    the rope lengths (the summand of eq. 29) with delta as a horizontal line, the
    coordinator's detection is marked at the deviation it saw (its event's
    deviation_mm), and the eps panel draws every node's eps trace."""
    res = _result(200)
    for k in (1, 2, 3):
        res.traces[f"eps{k}_s"] = np.where(res.t_s >= 1.0, 1.0 + k, 3.0)
    fig = res.plot(delta_mm=25.0)
    ax_y, ax_d, ax_eps = fig.axes[:3]
    lines = ax_y.get_lines()
    np.testing.assert_array_equal(lines[0].get_ydata(), res.traces["r1_mm"])
    for k in (1, 2, 3):
        np.testing.assert_array_equal(lines[k].get_ydata(), res.traces[f"y{k}_mm"])
    y = np.column_stack([res.traces[f"y{k}_mm"] for k in (1, 2, 3)])
    dev, delta = ax_d.get_lines()[:2]
    np.testing.assert_array_equal(dev.get_ydata(), y.max(axis=1) - y.min(axis=1))
    assert list(delta.get_ydata()) == [25.0, 25.0]
    detection = [ln for ln in ax_d.get_lines() if ln.get_marker() == "v"]
    assert [list(ln.get_xydata()[0]) for ln in detection] == [[1.83, 26.25]]
    eps_lines = {ln.get_label(): ln for ln in ax_eps.get_lines()}
    for k in (1, 2, 3):
        # drawn as its change points with steps "post": the same value at every sample
        x, v = eps_lines[f"eps{k}"].get_xdata(), eps_lines[f"eps{k}"].get_ydata()
        at = v[np.searchsorted(x, res.t_s, side="right") - 1]
        np.testing.assert_array_equal(at, res.traces[f"eps{k}_s"])
