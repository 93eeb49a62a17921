"""``ftcnet tune``: gains with form and rule, the eps interval, one-line errors (exit 2)."""

from __future__ import annotations

import json

import pytest

from ftcnet.cli import main


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["tune", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_issue_example_json(capsys: pytest.CaptureFixture[str]) -> None:
    # paper (10): kp = 1/(k eps) = 1/(2 * 0.5) = 1.0, kd = tau/(k eps) = 4.0
    code, out, err = _run(capsys, "--model", "integrating-lag", "--k", "2", "--tau", "4",
                          "--eps", "0.5", "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    assert data["kp"] == 1.0 and data["kd"] == 4.0 and data["ki"] == 0.0
    assert data["form"] == "parallel"
    assert data["rule"] == "paper-pd (10)"
    assert data["model"] == {"name": "integrating-lag", "k": 2.0, "tau_s": 4.0}
    # the closed loop is 1/(eps s + 1): IAE = eps
    assert data["closed_loop"]["iae_s"] == pytest.approx(0.5, rel=1e-5)


def test_table_without_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "--model", "integrating-lag", "--k", "2", "--tau", "4",
                        "--eps", "0.5")
    assert code == 0
    rows = {line.split()[0]: line.split()[1] for line in out.splitlines() if line.strip()}
    assert rows["kp"] == "1" and rows["kd"] == "4"
    assert rows["form"] == "parallel"
    assert "paper-pd" in out


def test_fopdt_rms86_worked_example(capsys: pytest.CaptureFixture[str]) -> None:
    # Rivera, Morari, Skogestad (1986) Table 1, FOPDT Padé PID: Kc 4.2308, tau_I 11, tau_D 0.9091
    code, out, _ = _run(capsys, "--model", "fopdt", "--k", "1", "--tau", "10", "--theta", "2",
                        "--eps", "1.6", "--json")
    data = json.loads(out)
    assert code == 0 and data["form"] == "ideal"
    assert data["kc"] == pytest.approx(4.2308, abs=5e-5)
    assert data["tau_i_s"] == pytest.approx(11.0)
    assert data["tau_d_s"] == pytest.approx(0.9091, abs=5e-5)


def test_simc_and_form_conversion(capsys: pytest.CaptureFixture[str]) -> None:
    # SIMC (Skogestad 2003) for the integrating lag: Kc = 1/(k (tau_c)), tau_I = 4 tau_c,
    # tau_D = tau (series); in the ideal form Kc (1 + tau_D/tau_I), tau_I + tau_D
    code, out, _ = _run(capsys, "--model", "integrating-lag", "--k", "0.5", "--tau", "3",
                        "--eps", "2", "--rule", "simc", "--form", "ideal", "--json")
    data = json.loads(out)
    assert code == 0 and data["form"] == "ideal"
    assert data["kc"] == pytest.approx(1.0 * (1 + 3.0 / 8.0))
    assert data["tau_i_s"] == pytest.approx(11.0)
    assert data["rule"].startswith("simc")


def test_integrating_lag_pid_variant(capsys: pytest.CaptureFixture[str]) -> None:
    # Rivera et al. (1986), type-2 filter: Kc = (2 eps + tau)/(k eps^2) = 10, tau_I = 5
    code, out, _ = _run(capsys, "--model", "integrating-lag", "--k", "2", "--tau", "4",
                        "--eps", "0.5", "--variant", "pid", "--json")
    data = json.loads(out)
    assert code == 0 and data["kc"] == pytest.approx(10.0) and data["tau_i_s"] == 5.0


def test_uncertainty_prints_interval(capsys: pytest.CaptureFixture[str]) -> None:
    # tau' in [1.5, 6] for tau = 4: eps* = tau - 2 tau'_min = 1.0 (docs/design.md §6.2 closed form)
    code, out, _ = _run(capsys, "--model", "integrating-lag", "--k", "9.43", "--tau", "4",
                        "--uncertainty", "tau=1.5:6", "--noise-ratio", "10", "--eps", "0.5",
                        "--json")
    data = json.loads(out)
    assert code == 0
    assert data["eps_interval"]["lower_s"] == pytest.approx(1.0, rel=1e-7)
    assert data["eps_interval"]["upper_s"] is None
    assert data["eps_interval"]["lower_reason"].startswith("robust stability (13)")
    assert data["eps_admissible"] is False
    code, out, _ = _run(capsys, "--model", "integrating-lag", "--k", "9.43", "--tau", "4",
                        "--uncertainty", "tau=1.5:6")
    assert code == 0
    assert "eps range  (1, inf) s" in out
    assert "kp" not in out  # no --eps: the interval only


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--model", "integrating-lag", "--k", "0", "--tau", "4", "--eps", "0.5"],
         "k must be != 0"),
        (["--model", "integrating-lag", "--k", "2", "--tau", "-4", "--eps", "0.5"],
         "tau must be > 0 s, got -4.0"),
        (["--model", "integrating-lag", "--k", "nan", "--tau", "4", "--eps", "0.5"],
         "k must be a finite number"),
        (["--model", "integrating-lag", "--k", "2", "--tau", "4", "--eps", "-1"],
         "eps must be > 0 s"),
        (["--model", "pid", "--k", "2"], "invalid choice: 'pid'"),
        (["--model", "integrating-lag", "--k", "2", "--tau", "4", "--eps", "0.5", "--rule",
          "zn"], "invalid choice: 'zn'"),
        (["--model", "fopdt", "--k", "2", "--tau", "4", "--eps", "0.5"],
         "model fopdt needs parameter theta"),
        (["--model", "integrating-lag", "--k", "2", "--tau", "4", "--theta", "1", "--eps", "1"],
         "theta is not a parameter of model integrating-lag"),
        (["--model", "integrating-lag", "--k", "2", "--tau", "4"], "--eps is required"),
        (["--model", "integrating-lag", "--k", "2", "--tau", "4", "--uncertainty", "tau=1-6"],
         "--uncertainty must read NAME=LOW:HIGH"),
        (["--model", "integrating-lag", "--k", "2", "--tau", "4", "--uncertainty", "tau=1:6",
          "--eps-max", "1"], "no admissible eps"),
        (["--model", "integrating-lag", "--k", "2", "--tau", "4", "--noise-ratio", "50"],
         "noise_ratio must be in [10.0, 20.0]"),
        (["--model", "fopdt", "--k", "1", "--tau", "3", "--theta", "1", "--eps", "1",
          "--form", "cascade"], "invalid choice: 'cascade'"),
        (["--model", "integrating-lag", "--k", "2", "--tau", "4", "--uncertainty", "k=0:6"],
         "k must be != 0"),
        (["--model", "integrating-lag", "--k", "2", "--tau", "4", "--uncertainty", "k=2:6"],
         "no eps satisfies the robust-stability condition"),
        (["--model", "sopdt", "--k", "1", "--tau1", "3", "--tau2", "1", "--theta", "0",
          "--eps", "1", "--variant", "pid-filter"], "--variant pid-filter does not apply to"),
        # review finding 10: the option as written, not the intervals' repr ...
        (["--model", "integrating-lag", "--k", "1", "--tau", "4", "--eps", "2",
          "--uncertainty", "k=-1:3"], "--uncertainty k=-1:3: k must be != 0"),
        # ... and the option, not an internal quantity, at the edge of float range
        (["--model", "fopdt", "--k", "1e300", "--tau", "1", "--theta", "1", "--eps",
          "1e300"], "--k must be within +-1e+12"),
        (["--model", "fopdt", "--k", "1", "--tau", "1", "--theta", "1e308", "--eps", "1"],
         "--theta must be within +-1e+12"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys: pytest.CaptureFixture[str], argv: list[str],
                                         needle: str) -> None:
    code, out, err = _run(capsys, *argv)
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1
    assert needle in err
    assert "Traceback" not in err
