"""The exception tree (docs/design.md §11): every error is an FtcError and the matching built-in."""

import pytest

from ftcnet import checks, errors


@pytest.mark.parametrize(
    ("cls", "builtin"),
    [
        (errors.ParameterError, ValueError),
        (errors.ScenarioError, ValueError),
        (errors.CodecError, ValueError),
        (errors.BusTimeoutError, TimeoutError),
        (errors.BusError, OSError),
        (errors.SimulationError, RuntimeError),
    ],
)
def test_tree(cls: type, builtin: type) -> None:
    assert issubclass(cls, errors.FtcError)
    assert issubclass(cls, builtin)


def test_simulation_error_carries_context() -> None:
    exc = errors.SimulationError("voltage not finite", t_s=30.01, node=1, u=float("nan"))
    assert "t=30.0100 s" in str(exc)
    assert "node 1" in str(exc)
    assert exc.t_s == 30.01 and exc.node == 1


@pytest.mark.parametrize("bad", [0.0, -4.0, float("nan"), float("inf"), "4", None, True])
def test_require_positive_rejects(bad: object) -> None:
    with pytest.raises(errors.ParameterError, match=r"^tau must be"):
        checks.require_positive("tau", bad, "s")


def test_require_positive_message_names_value_and_rule() -> None:
    with pytest.raises(errors.ParameterError) as info:
        checks.require_positive("tau", -4.0, "s", where="scenario.toml: actuators[1].tau")
    assert str(info.value) == "tau must be > 0 s, got -4.0 (scenario.toml: actuators[1].tau)"


def test_require_in_range_open_and_closed() -> None:
    assert checks.require_in_range("gamma", 0.5, 0.0, 1.0, low_open=True, high_open=True) == 0.5
    with pytest.raises(errors.ParameterError, match=r"gamma must be in \(0.0, 1.0\)"):
        checks.require_in_range("gamma", 1.0, 0.0, 1.0, low_open=True, high_open=True)


def test_the_one_clip_limits_and_sends_nan_to_the_low_end() -> None:
    import math

    from ftcnet.checks import clip

    assert [clip(x, -1.0, 2.0) for x in (-5.0, 0.5, 7.0, math.nan)] == [-1.0, 0.5, 2.0, -1.0]
