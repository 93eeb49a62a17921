"""``ftcnet validate``, ``ftcnet run`` and ``ftcnet reproduce`` on the command line.

docs/design.md §11: exit 0 on success; 2 on bad input with one line on stderr naming the
file, the key and the rule and no traceback; ``--json`` prints one JSON object.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ftcnet.cli import main

REPO = Path(__file__).resolve().parents[1]
NORMAL = REPO / "scenarios" / "paper_normal.toml"


def _bad(tmp_path: Path, old: str, new: str) -> Path:
    text = NORMAL.read_text()
    assert old in text
    p = tmp_path / "bad.toml"
    p.write_text(text.replace(old, new, 1))
    return p


def _one_line_error(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def test_validate_ok_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", str(NORMAL), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["scenario"] == "paper_normal"
    assert data["valid"] is True
    assert data["cycles"] == 15000  # 150 s at 10 ms


def test_validate_shipped_by_name(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", "paper_fault_paper"]) == 0
    out = capsys.readouterr().out
    assert "valid scenario 'paper_fault_paper'" in out
    assert "resistance on 1 at 30 s" in out and "resistance on 1 at 90 s" in out


@pytest.mark.parametrize(
    ("old", "new", "key", "rule"),
    [
        ("[coordinator]\n", "[coordinator]\nthreshold = 3\n", "coordinator.threshold",
         "unknown key"),
        ("duration_s = 150.0", "duration_s = -150.0", "duration_s", "must be > 0"),
        ("delta_mm = 25.0", "delta_mm = 0.0", "coordinator.delta_mm", "must be > 0"),
        ("delta_mm = 25.0", "delta_mm = -3.0", "coordinator.delta_mm", "must be > 0"),
        ("eps_s = 3.0", "eps_s = 0.05", "actuators[0].eps_s",
         "must lie in the admissible interval"),
    ],
)
def test_validate_bad_scenarios_exit_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], old: str, new: str, key: str, rule: str
) -> None:
    p = _bad(tmp_path, old, new)
    line = _one_line_error(capsys, ["validate", str(p)])
    assert f"{p}: {key}: {rule}" in line


def test_fault_on_missing_actuator_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(
        NORMAL.read_text()
        + '\n[[faults]]\nkind = "lock_in_place"\nactuator = 7\nonset_s = 20.0\n'
    )
    line = _one_line_error(capsys, ["validate", str(p)])
    assert f"{p}: faults[0].actuator:" in line and "got 7" in line


def test_negative_fault_time_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(
        NORMAL.read_text() + '\n[[faults]]\nkind = "float"\nactuator = 1\nonset_s = -2.0\n'
    )
    line = _one_line_error(capsys, ["validate", str(p)])
    assert f"{p}: faults[0].onset_s: must be >= 0" in line


def test_bad_override_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    line = _one_line_error(capsys, ["validate", str(NORMAL), "--set", "coordinator.delta_mm=-1"])
    assert "coordinator.delta_mm: must be > 0" in line
    line = _one_line_error(capsys, ["run", str(NORMAL), "--set", "bus.colour=1"])
    assert "bus.colour: unknown key" in line


def test_missing_scenario_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    line = _one_line_error(capsys, ["run", "no_such_scenario"])
    assert "no_such_scenario" in line


SHORT = (
    "duration_s=8.0",
    'windows=[{name="normal", start_s=1.0, end_s=4.0}, {name="fault1", start_s=4.0, '
    'end_s=6.0}, {name="fault2", start_s=6.0, end_s=8.0}]',
    'reference={kind="steps", points=[[0.0, 400.0], [1.0, 460.0]]}',
)
FAULTS = (
    'faults=[{kind="resistance", actuator=1, onset_s=3.0, end_s=6.0, resistance_ohm=8.0},'
    ' {kind="resistance", actuator=1, onset_s=6.0, resistance_ohm=23.0}]'
)


def test_run_json_and_results_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import numpy as np

    from ftcnet.analysis.metrics import max_deviation_mm, sync_index_mm
    from ftcnet.sim.result import Result

    argv = ["run", "paper_fault_paper", "--json", "--out", str(tmp_path / "r")]
    for s in (*SHORT, FAULTS, 'outputs.can_log="asc"'):
        argv += ["--set", s]
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    assert {"scenario", "simulated_s", "wall_s", "metrics", "events", "bus"} <= set(data)
    assert data["scenario"] == "paper_fault_paper"
    assert data["simulated_s"] == pytest.approx(8.0)
    assert {"load_pct_mean", "load_pct_max", "frames", "dropped", "crc_errors"} <= set(
        data["bus"]
    )
    assert [w["name"] for w in data["metrics"]["windows"]] == ["normal", "fault1", "fault2"]
    for e in data["events"]:
        assert set(e) == {"t_s", "kind", "node", "fault_class"}
    onsets = [(e["t_s"], e["node"]) for e in data["events"] if e["kind"] == "fault_onset"]
    assert onsets == [(3.0, 1), (6.0, 1)]

    # The folder holds what the JSON says, recomputable from the traces (eq. 29).
    res = Result.read(tmp_path / "r")
    y = np.column_stack([res.traces[f"y{k}_mm"] for k in (1, 2, 3)])
    t = res.traces["t_s"]
    assert data["metrics"]["J_mm"] == pytest.approx(float(np.mean(y.max(1) - y.min(1))))
    w = data["metrics"]["windows"][1]
    assert w["J_mm"] == pytest.approx(sync_index_mm(y, t, 4.0, 6.0))
    assert w["max_deviation_mm"] == pytest.approx(max_deviation_mm(y, t, 4.0, 6.0))
    assert res.can_log is not None and len(res.can_log) == data["bus"]["frames"]
    assert sorted(p.name for p in (tmp_path / "r").iterdir()) == [
        "can.asc", "events.jsonl", "summary.json", "traces.parquet",
    ]


def test_run_human_summary(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["run", "paper_normal"]
    for s in SHORT:
        argv += ["--set", s]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.startswith("paper_normal: 8 s simulated in ")
    assert "window fault1 [4, 6) s: J = " in out
    # 800 cycles x 7 + 80 x 6 (docs/design.md §5 schedule), each with its SecOC PDU (§20)
    assert "bus: 12160 frames" in out


def test_reproduce_json_rows(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["reproduce", "--json", "--out", str(tmp_path), "--no-figures"]
    for s in (*SHORT, FAULTS):
        argv += ["--set", s]
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    cases = [r["case"] for r in data["rows"]]
    assert cases[:7] == [
        "normal", "fault1_none", "fault2_none", "fault1_paper", "fault2_paper",
        "fault1_local", "fault2_local",
    ]
    rows = {r["case"]: r for r in data["rows"]}
    j0 = rows["normal"]["J_mm"]
    for case, r in rows.items():
        assert {"case", "start_s", "end_s", "J_mm", "change_pct", "paper_J",
                "paper_change_pct"} <= set(r)
        if case != "normal":
            assert r["change_pct"] == pytest.approx(100.0 * (r["J_mm"] - j0) / j0)
    # Table 2 of the paper, as published
    assert (rows["fault1_none"]["paper_J"], rows["fault1_none"]["paper_change_pct"]) == (
        29.709, 189.2,
    )
    assert rows["fault2_paper"]["paper_J"] == 12.639
    assert rows["fault1_local"]["paper_J"] is None
    csv_lines = (tmp_path / "table2.csv").read_text().splitlines()
    assert len(csv_lines) == 1 + len(rows)
    assert csv_lines[0].startswith("case,scenario,start_s,end_s,J_mm")
    md = (tmp_path / "table2.md").read_text()
    assert md.count("\n| fault") == len(rows) - 1


def test_reproduce_bad_override_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    line = _one_line_error(capsys, ["reproduce", "--set", "coordinator.delta_mm=0"])
    assert "coordinator.delta_mm: must be > 0" in line


def test_reproduce_writes_the_figures(tmp_path: Path) -> None:
    import json

    from ftcnet.analysis.reproduce import FIGURES, reproduce

    out = tmp_path / "rep"
    report = reproduce(out, overrides=(*SHORT, FAULTS), workers=1)
    # in 8 s the strategies that do not act yet give the normal run with the faults
    # bit for bit: each such figure is drawn once (the first), never twice
    drawn = [stem for stem in FIGURES if stem not in report.same_as]
    assert "fig11_combined" in report.same_as and "fig11_with_reconfiguration" in drawn
    assert set(report.same_as.values()) <= set(drawn)
    for stem in drawn:
        assert (out / f"{stem}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"  # RFC 2083
        assert (out / f"{stem}.pdf").read_bytes()[:5] == b"%PDF-"
        assert b"<svg" in (out / f"{stem}.svg").read_bytes()[:1000]
    names = ["table2.csv", "table2.md", "manifest.json",
             *(f"{s}.{x}" for s in drawn for x in ("png", "pdf", "svg"))]
    assert sorted(Path(f).name for f in report.files) == sorted(names)
    assert sorted(p.name for p in out.iterdir()) == sorted(names)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["kind"] == "ftcnet reproduce"
    assert sorted(manifest["files"]) == sorted(n for n in names if n != "manifest.json")
    assert "fig11_combined is not drawn" in (out / "table2.md").read_text()
    assert json.loads((out / "manifest.json").read_text())["figures_same_as"] == report.same_as
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]  # no temporaries


def test_reproduce_keep_runs_reads_back(tmp_path: Path) -> None:
    from ftcnet.analysis.reproduce import reproduce
    from ftcnet.sim.result import Result

    out = tmp_path / "rep"
    report = reproduce(out, overrides=SHORT, workers=1, figures=False, keep_runs=True,
                       scenarios=["paper_normal"])
    back = Result.read(out / "runs" / "paper_normal")
    assert back.metrics["J_mm"] == report.runs["paper_normal"]["metrics"]["J_mm"]


@pytest.mark.parametrize("kind", ["file", "other files"])
def test_reproduce_out_refused_before_any_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
    kind: str,
) -> None:
    import ftcnet.sim.engine as engine

    def no_run(*_: object, **__: object) -> None:
        raise AssertionError("--out must be checked before any run")

    monkeypatch.setattr(engine, "run", no_run)
    if kind == "file":
        out = tmp_path / "afile"
        out.write_text("keep")
        reason = "exists and is not a folder"
    else:
        out = tmp_path / "mine"
        out.mkdir()
        (out / "thesis.tex").write_text("keep")
        reason = "is a folder of other files"
    line = _one_line_error(capsys, ["reproduce", "--out", str(out)])
    assert line.startswith("ftcnet reproduce: error: --out ") and reason in line
    if kind == "file":
        assert out.read_text() == "keep"
    else:
        assert (out / "thesis.tex").read_text() == "keep"


def test_reproduce_replaces_an_earlier_reproduction_whole(tmp_path: Path) -> None:
    from ftcnet.analysis.reproduce import reproduce

    out = tmp_path / "rep"
    reproduce(out, overrides=SHORT, workers=1, figures=False, keep_runs=True,
              scenarios=["paper_normal"])
    assert (out / "runs").is_dir()
    reproduce(out, overrides=SHORT, workers=1, figures=False, scenarios=["paper_normal"])
    # nothing of the first reproduction is left (its runs/), no temporary folder
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "table2.csv",
                                                     "table2.md"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


# --- review findings 4, 5, 7, 10, 15: bad input is exit 2 with one line --------------


def _short_run(out: Path, *extra: str) -> list[str]:
    argv = ["run", "paper_normal", "--out", str(out), "--set", "duration_s=1.0",
            "--set", "windows=[]"]
    for s in extra:
        argv += ["--set", s]
    return argv


@pytest.mark.parametrize("kind", ["existing file", "missing parent"])
def test_run_out_that_cannot_be_written_is_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str
) -> None:
    if kind == "existing file":
        out = tmp_path / "afile"
        out.write_text("keep")
        reason = "exists and is not a folder"
    else:
        (tmp_path / "ro").write_text("")
        out = tmp_path / "ro" / "sub"  # the parent is a file
        reason = f"{tmp_path / 'ro'} is not a folder"
    line = _one_line_error(capsys, _short_run(out))
    assert line.startswith("ftcnet run: error: --out ") and str(out) in line
    assert reason in line
    if kind == "existing file":
        assert out.read_text() == "keep"


def test_rerun_into_the_same_out_keeps_only_the_second_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "mix"
    assert main([*_short_run(out, 'outputs.can_log="asc"'), "--figures"]) == 0
    assert {"can.asc", "response.png"} <= {p.name for p in out.iterdir()}
    assert main(_short_run(out, "outputs.traces=false", "outputs.events=false")) == 0
    capsys.readouterr()
    # the second run wrote neither traces nor events (outputs flags honoured), and
    # nothing of the first run is left
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mix"]


def test_run_human_summary_reports_overruns(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "paper_normal", "--set", "duration_s=0.5", "--set", "windows=[]"]) == 0
    assert ", 0 overruns" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        # finite-number rule, not whichever bound fails first (finding 10)
        ("duration_s=nan", "duration_s: must be a finite number, got nan"),
        ("sensor.noise_v=nan", "sensor.noise_v: must be a finite number, got nan"),
        ("reference.high_mm=inf", "reference.high_mm: must be a finite number, got inf"),
        # CAN 2.0 bitrates (finding 7)
        ("bus.bitrate=1", "bus.bitrate: must be >= 10000, got 1"),
        ("bus.bitrate=2000000", "bus.bitrate: must be <= 1000000, got 2000000"),
        # the schedule must fit the period: 3 nodes, 10 ms, COND every 10 cycles, with
        # the SecOC PDUs of the shipped scenarios, needs 118 ms per cycle at 20 kbit/s
        # by worst-case stuffing (= 2360 bits, the peak cycle of `ftcnet bus analyze
        # --secoc --bitrate 20000`: 47.2 % at 500 kbit/s x 25)
        ("bus.bitrate=20000", "the schedule must fit in one period: it needs 118 ms per "
         "10 ms cycle"),
        ("period_s=0.0001", "it needs 4.72 ms per 0.1 ms cycle"),
    ],
)
def test_validate_rules_of_the_review(
    capsys: pytest.CaptureFixture[str], override: str, expected: str
) -> None:
    line = _one_line_error(capsys, ["validate", "paper_fault_none", "--set", override])
    assert f"paper_fault_none: {expected}" in line or expected in line


def test_validate_non_utf8_file_is_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    p = tmp_path / "bin.toml"
    p.write_bytes(b'name = "\xff\xfe"\n')
    line = _one_line_error(capsys, ["validate", str(p)])
    assert "not valid TOML: must be UTF-8 text, got byte 0xff at offset 8" in line


def test_reproduce_without_its_windows_is_exit_2_before_running(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import ftcnet.sim.engine as engine

    def no_run(*_: object, **__: object) -> None:
        raise AssertionError("the windows must be validated before any run")

    monkeypatch.setattr(engine, "run", no_run)
    line = _one_line_error(
        capsys, ["reproduce", "--no-figures", "--set", "windows=[]"]
    )
    # the first scenario of the set (sorted names) is named, with the missing windows
    assert (
        "paper_fault_combined: windows: the reproduction needs the window(s) 'fault1', "
        "'fault2', got none"
    ) in line


def test_python_dash_m_ftcnet() -> None:
    import subprocess
    import sys

    from ftcnet import __version__

    done = subprocess.run(
        [sys.executable, "-m", "ftcnet", "--version"], capture_output=True, text=True,
        check=False,
    )
    assert done.returncode == 0 and done.stdout.strip() == f"ftcnet {__version__}"


def test_config_limits_are_refused_at_validation(capsys: pytest.CaptureFixture[str]) -> None:
    # period_s = 1 s passes the schema but the nodes' identification window (0.3 s)
    # needs two control periods: NodeConfig's rule, reported by validate against the key
    line = _one_line_error(capsys, ["validate", "paper_normal", "--set", "period_s=1.0"])
    assert line.startswith("ftcnet validate: error: paper_normal: period_s: ")
    assert "2 control periods" in line


def test_validate_tau_range_is_reported_against_itself(
    capsys: pytest.CaptureFixture[str],
) -> None:
    line = _one_line_error(
        capsys, ["validate", "paper_normal", "--set", "actuators.0.tau_range_s=[5,1]"]
    )
    assert "actuators[0].tau_range_s: must be (low, high) with low <= high" in line
    assert "eps_s" not in line


def test_run_whose_first_sync_is_lost_scores_tracking_from_the_first_reference(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # On this lossy bus and seed the first SYNC is lost: node 3 has no reference in
    # trace row 0 (NaN). Each node's tracking IAE counts from its first reference (it
    # used to stop the run with "r_mm must be finite", exit 2).
    import numpy as np

    from ftcnet.sim.engine import run
    from ftcnet.sim.scenario import load_scenario

    sets = ["seed=18", "bus.drop_prob=0.02", "bus.delay_prob=0.1", "duration_s=1.0",
            "windows=[]"]
    argv = ["run", "paper_normal", "--json"]
    for s in sets:
        argv += ["--set", s]
    assert main(argv) == 0
    iae = json.loads(capsys.readouterr().out)["metrics"]["tracking_iae_mm_s"]
    res = run(load_scenario("paper_normal", sets))
    r, y, t = res.references_mm(), res.lengths_mm(), res.t_s
    assert np.isnan(r[0]).any() and not np.isnan(r[0]).all()
    for i in range(3):
        i0 = int(np.flatnonzero(np.isfinite(r[:, i]))[0])
        e = np.abs(r[i0:, i] - y[i0:, i])
        expected = 0.5 * float(((e[1:] + e[:-1]) * np.diff(t[i0:])).sum())  # trapezoid
        assert iae[i] == pytest.approx(expected, rel=1e-12)


def test_reproduce_replaces_a_reproduction_from_before_the_manifest(tmp_path: Path) -> None:
    from ftcnet.analysis.reproduce import is_reproduce_folder

    old = tmp_path / "rep"
    old.mkdir()
    for name in ("table2.csv", "table2.md", "fig9_normal.png"):
        (old / name).write_text("old")
    assert is_reproduce_folder(old)
    (old / "notes.txt").write_text("mine")
    assert not is_reproduce_folder(old)  # anything else there: a folder of other files


def test_reproduce_reports_progress_from_its_worker_processes(tmp_path: Path) -> None:
    from ftcnet.analysis.reproduce import reproduce

    seen: dict[str, list[float]] = {}
    report = reproduce(
        None, overrides=SHORT, workers=2, figures=False,
        scenarios=["paper_normal", "paper_fault_none"],
        progress=lambda name, done, total: seen.setdefault(name, []).append(done),
    )
    assert set(seen) == {"paper_normal", "paper_fault_none"}
    for done in seen.values():  # every simulated second, in order, to the run's 8 s
        assert done == sorted(done) and done[-1] == pytest.approx(8.0) and len(done) == 8
    assert {r.scenario for r in report.rows} == {"paper_normal", "paper_fault_none"}
