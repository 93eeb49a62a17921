"""``ftcnet tune`` never ends with exit 1 (issue item 4): extreme but allowed values.

The cases are the ones a seeded fuzz of the options found (benchmarks/fuzz_scenarios.py
runs it at scale): a subnormal time constant (LinAlgError in the closed loop), a
time-scale ratio of 1e24 (a step response of NaN: a TypeError when printed), an
infinite horizon (OverflowError). Each is now an exit 2 naming the option, or an
exit 0 whose closed-loop figures are reported as not computable.
"""

from __future__ import annotations

import json

import pytest

from ftcnet.cli import main
from ftcnet.errors import TuningError
from ftcnet.imc import FOPDT, step_metrics


@pytest.mark.parametrize("args", [
    "--model integrating-lag --k 3 --tau 5e-324 --eps 20 --form series",
    "--model sopdt --k 9.99e11 --tau1 5e-324 --tau2 2 --theta -0.0 --form ideal",
    "--model fopdt --k 1 --tau 10 --theta 2 --eps 1e-320",
])
def test_subnormal_values_are_usage_errors(capsys, args):
    assert main(["tune", *args.split()]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "at least 1e-12 in magnitude" in err


@pytest.mark.parametrize("args", [
    "--model fopdt --k 1 --tau 1e12 --theta 1e-12 --eps 1e-12",
    "--model fopdt --k 1e12 --tau 1e-12 --theta 1e12 --eps 1e12 --form series",
    "--model sopdt --k 10 --tau1 1e-12 --tau2 4 --theta 1e-9 --eps 1e-9 --eps-max 20",
])
def test_time_scales_beyond_floating_point_give_gains_without_figures(capsys, args):
    assert main(["tune", *args.split()]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""  # no RuntimeWarning of numpy either
    assert main(["tune", *args.split(), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert "kp" in data
    cl = data["closed_loop"]
    assert "not_computed" in cl or cl["stable"] in (True, False)


def test_normal_case_keeps_its_figures(capsys):
    # Rivera-Morari-Skogestad PID of the module docstring: Kc = 4.2308 (Rivera 1986)
    assert main(["tune", "--model", "fopdt", "--k", "1", "--tau", "10", "--theta", "2",
                 "--eps", "1.6", "--form", "ideal", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["closed_loop"]["stable"] is True
    assert "not_computed" not in data["closed_loop"]
    assert data["closed_loop"]["iae_s"] > 0


def test_step_metrics_refuses_non_finite_time_scales():
    import control

    # poles near -1e-200 and -1e200 rad/s: 20 samples per fastest time constant over 15
    # slowest ones would be 3e401 points, beyond floating point
    sys = control.tf([1.0], [1.0, 1e200, 1.0])
    with pytest.raises(TuningError, match="floating point"):
        step_metrics(sys)
    assert FOPDT(1.0, 10.0, 2.0).dead_time == 2.0
