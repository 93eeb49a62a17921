"""What a person sees: progress, grouped events, did-you-mean, shortened runs, --quiet,
and the Python API of ``import ftcnet`` (issue: output a person can follow)."""

from __future__ import annotations

import io
import json
import subprocess
import sys

import numpy as np
import pytest

from ftcnet.cli import main
from ftcnet.cli.eventtext import event_lines
from ftcnet.progress import ProgressDisplay
from ftcnet.sim.result import EventRecord

SHORT_NORMAL = ["--set", "duration_s=2.0"]


def _err_line(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


# --- progress --------------------------------------------------------------------------


def test_progress_draws_simulated_time_when_forced_to_a_terminal() -> None:
    buf = io.StringIO()
    with ProgressDisplay("run x", stream=buf, force_terminal=True) as p:
        update = p.task("x", 150.0)
        update(75.0)
        update(150.0)
    text = buf.getvalue()
    assert "150.0/150.0 s simulated" in text and "ETA" in text


def test_progress_disabled_writes_nothing() -> None:
    buf = io.StringIO()
    with ProgressDisplay("run x", stream=buf, enabled=False) as p:
        p.task("x", 10.0)(5.0)
    assert buf.getvalue() == ""


def test_engine_progress_hook_reports_each_simulated_second_and_changes_nothing() -> None:
    from ftcnet.sim.engine import run
    from ftcnet.sim.scenario import load_scenario

    sc = load_scenario("paper_normal", ["duration_s=3.0"])
    seen: list[tuple[float, float]] = []
    with_hook = run(sc, progress=lambda d, t: seen.append((d, t)))
    without = run(sc)
    assert seen == [(pytest.approx(1.0), 3.0), (pytest.approx(2.0), 3.0),
                    (pytest.approx(3.0), 3.0)]
    for k, v in without.traces.items():
        np.testing.assert_array_equal(with_hook.traces[k], v)


def test_run_on_a_pipe_prints_no_progress(capsys: pytest.CaptureFixture[str]) -> None:
    # stderr is not a terminal under pytest's capture: the summary alone, stderr empty
    assert main(["run", "paper_normal", *SHORT_NORMAL]) == 0
    out, err = capsys.readouterr()
    assert err == "" and out.startswith("paper_normal: 2 s simulated")


# --- grouped events ---------------------------------------------------------------------


def test_repeated_retunings_are_one_line_with_count_span_and_eps_ranges() -> None:
    events = [EventRecord(30.0, "fault_onset", 1, 1, {"label": "fault type 1"}),
              EventRecord(32.69, "diagnosis", 1, 1, {})]
    eps2 = [3.0, 0.2, 8.0, 1.5]
    for k, e in enumerate(eps2):
        events.append(EventRecord(32.71 + 0.25 * k, "reconfiguration", 1, 1,
                                  {"action": "retune", "eps_s": [3.0, e, 2.0 * e]}))
    lines = event_lines(events)
    assert len(lines) == 3
    assert "fault_onset node 1 LOSS_OF_EFFECTIVENESS: fault type 1" in lines[0]
    assert "the node's own diagnosis (EMCY)" in lines[1]
    assert lines[2].strip() == (
        "32.71 s  4 retunings node 1 LOSS_OF_EFFECTIVENESS 32.71-33.46 s: "
        "eps2 0.2-8.0 s, eps3 0.4-16.0 s"
    )


def test_a_reconfiguration_with_an_eps_not_known_yet_prints_a_dash() -> None:
    # On the real-time rig a node may not have sent a COND when the first retuning is
    # logged: its eps is NaN, None once written as JSON (ftcnet hil exited 1 with a
    # TypeError on it, at --speed 4 on a loaded machine).
    for unknown in (None, float("nan")):
        events = [EventRecord(1.0, "reconfiguration", 1, 1,
                              {"action": "retune", "eps_s": [3.0, unknown, 2.5]})]
        assert event_lines(events)[0].endswith("retune, eps 3, -, 2.5 s")
        # and in a group of retunings
        events += [EventRecord(1.25, "reconfiguration", 1, 1,
                               {"action": "retune", "eps_s": [3.0, unknown, 2.5]})]
        assert event_lines(events)[0].endswith("eps 3, -, 2.5 s")


def test_run_paper_strategy_groups_its_retunings(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["run", "paper_fault_paper", "--set", "duration_s=36.0"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "reconfiguration node 1" not in out  # no line per iteration
    line = next(ln for ln in out.splitlines() if "retunings node 1" in ln)
    n = int(line.split("s  ", 1)[1].split()[0])
    assert n >= 3
    assert main([*argv, "--json"]) == 0
    events = json.loads(capsys.readouterr().out)["events"]
    # the count is the number of consecutive reconfiguration events of the run
    assert n == sum(e["kind"] == "reconfiguration" for e in events)


def test_quiet_prints_the_summary_without_events(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "paper_fault_none", "--set", "duration_s=34.0", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "J = " in out and "fault_onset" not in out and "bus:" in out


# --- did you mean ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "start", "hint"),
    [
        (["tnue"], "ftcnet: error: ", "(did you mean 'tune'?)"),
        (["run", "paper_normal", "--figuers"], "ftcnet run: error: unrecognized arguments: ",
         "--figuers (did you mean '--figures'?)"),
        (["bus", "analyse"], "ftcnet bus: error: ", "(did you mean 'analyze'?)"),
        (["run", "paper_normal", "--set", "coordinator.delta=30"], "ftcnet run: error: ",
         "coordinator.delta: unknown key (did you mean 'coordinator.delta_mm'?)"),
        (["validate", "paper_normal", "--set", "actuators.0.eps=3"],
         "ftcnet validate: error: ", "(did you mean 'actuators[0].eps_s'?)"),
    ],
)
def test_did_you_mean(
    capsys: pytest.CaptureFixture[str], argv: list[str], start: str, hint: str
) -> None:
    line = _err_line(capsys, argv)
    assert line.startswith(start) and hint in line


def test_argparse_errors_name_the_subcommand(capsys: pytest.CaptureFixture[str]) -> None:
    line = _err_line(capsys, ["tune", "--model", "fopdt", "--k", "1", "--tau", "1",
                              "--theta", "1", "--eps", "1", "--bogus"])
    assert line.startswith("ftcnet tune: error: unrecognized arguments: --bogus")


# --- shortened runs ---------------------------------------------------------------------


def test_shortened_run_clips_and_drops_windows_with_a_note(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from ftcnet.sim.scenario import load_scenario

    assert main(["run", "paper_fault_paper", "--set", "duration_s=40", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    wins = {w["name"]: w for w in data["metrics"]["windows"]}
    assert set(wins) == {"before_fault", "fault1"}
    assert (wins["fault1"]["start_s"], wins["fault1"]["end_s"]) == (35.0, 40.0)
    assert data["notes"] == [
        "scoring window fault1 clipped to 35-40 s (was 35-65 s): the run ends at 40 s",
        "scoring window fault2 (100-130 s) dropped: the run ends at 40 s",
        "fault type 2 at 90 s dropped: the run ends at 40 s",
    ]
    # without a shortened duration nothing is adjusted
    assert load_scenario("paper_fault_paper").notes == []


# --- the Python API ---------------------------------------------------------------------


def test_version_and_import_load_nothing_heavy() -> None:
    code = (
        "import sys, ftcnet\n"
        "from ftcnet.cli import main\n"
        "try:\n    main(['--version'])\nexcept SystemExit:\n    pass\n"
        "heavy = [m for m in ('control', 'matplotlib', 'pandas', 'ftcnet.sim') "
        "if m in sys.modules]\n"
        "print(heavy)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    assert done.stdout.splitlines()[-1] == "[]"


def test_import_ftcnet_gives_the_everyday_api() -> None:
    import ftcnet
    from ftcnet.analysis.scoring import score, scored
    from ftcnet.sim.engine import run
    from ftcnet.sim.result import Result
    from ftcnet.sim.scenario import load_scenario

    assert (ftcnet.load_scenario, ftcnet.run, ftcnet.score, ftcnet.scored, ftcnet.Result) == (
        load_scenario, run, score, scored, Result)
    assert {"load_scenario", "run", "score", "scored", "Result"} <= set(dir(ftcnet))
    with pytest.raises(AttributeError):
        _ = ftcnet.no_such_name
