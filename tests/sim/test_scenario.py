"""Scenario schema, loader and overrides (issue 6: bad scenarios name file, key and rule)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from ftcnet.errors import InputError, ScenarioError
from ftcnet.sim.scenario import (
    Scenario,
    admissible_interval,
    apply_overrides,
    load_scenario,
    parse_override,
    shipped_scenarios,
)

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((REPO / "scenarios").glob("*.toml"))

MINIMAL = """
name = "mini"
duration_s = 10.0
[reference]
kind = "steps"
points = [[0.0, 400.0], [2.0, 600.0]]
"""


def _write(tmp_path: Path, text: str, name: str = "bad.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _error(path: Path, *overrides: str) -> str:
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, overrides)
    msg = str(info.value)
    assert "\n" not in msg
    assert isinstance(info.value, InputError)  # the CLI maps it to exit 2
    return msg


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_shipped_scenario_validates(path: Path) -> None:
    s = load_scenario(path)
    assert s.name == path.stem
    assert s.n_cycles * s.period_s == pytest.approx(s.duration_s)


def test_the_repository_scenarios_are_the_package_scenarios() -> None:
    # One source (review finding 14): the repository's scenarios/ is a symlink to the
    # package folder that setuptools ships, so the two cannot drift apart.
    repo = REPO / "scenarios"
    assert repo.is_symlink()
    assert repo.resolve() == (REPO / "src" / "ftcnet" / "scenarios").resolve()
    shipped = shipped_scenarios()
    assert sorted(shipped) == [p.stem for p in SCENARIOS]
    assert all(shipped[p.stem].resolve() == p.resolve() for p in SCENARIOS)


def test_paper_fault_run_has_the_papers_faults() -> None:
    # docs/design.md §7.1: fault type 1 at 30 s (8.0 ohm) then type 2 at 90 s (23.0 ohm),
    # both on actuator 1.
    s = load_scenario(REPO / "scenarios" / "paper_fault_paper.toml")
    assert [(f.actuator, f.onset_s, f.resistance_ohm) for f in s.faults] == [
        (1, 30.0, 8.0),
        (1, 90.0, 23.0),
    ]
    assert s.coordinator.strategy.value == "paper"
    assert s.coordinator.delta_mm == 25.0


def test_minimal_scenario_gets_defaults(tmp_path: Path) -> None:
    s = load_scenario(_write(tmp_path, MINIMAL, "mini.toml"))
    assert s.n_cycles == 1000
    assert [a.node for a in s.actuators] == [1, 2, 3]
    assert s.bus.bitrate == 500_000
    assert s.coordinator.delta_mm == 25.0


def test_unknown_key_names_file_and_key(tmp_path: Path) -> None:
    p = _write(tmp_path, MINIMAL + "\n[coordinator]\ndelta_mmm = 3\n")
    msg = _error(p)
    assert msg.startswith(f"{p}: coordinator.delta_mmm: unknown key")


def test_unknown_top_level_key(tmp_path: Path) -> None:
    p = _write(tmp_path, "colour = 'red'\n" + MINIMAL)
    assert _error(p).startswith(f"{p}: colour: unknown key")


def test_negative_time_is_rejected(tmp_path: Path) -> None:
    text = MINIMAL + '\n[[faults]]\nkind = "float"\nactuator = 1\nonset_s = -1.0\n'
    msg = _error(_write(tmp_path, text))
    assert "faults[0].onset_s: must be >= 0" in msg
    assert "-1.0" in msg


def test_negative_duration_is_rejected(tmp_path: Path) -> None:
    p = _write(tmp_path, MINIMAL)
    msg = _error(p, "duration_s=-5")
    assert "duration_s: must be > 0" in msg and "-5" in msg


def test_fault_on_missing_actuator(tmp_path: Path) -> None:
    text = MINIMAL + '\n[[faults]]\nkind = "lock_in_place"\nactuator = 4\nonset_s = 1.0\n'
    msg = _error(_write(tmp_path, text))
    assert msg.startswith(f"{tmp_path / 'bad.toml'}: faults[0].actuator:")
    assert "1..3" in msg and "got 4" in msg


@pytest.mark.parametrize("delta", ["0", "-25.0"])
def test_delta_must_be_positive(tmp_path: Path, delta: str) -> None:
    msg = _error(_write(tmp_path, MINIMAL), f"coordinator.delta_mm={delta}")
    assert "coordinator.delta_mm: must be > 0" in msg


def test_fault_after_the_run_and_end_before_onset(tmp_path: Path) -> None:
    late = MINIMAL + '\n[[faults]]\nkind = "float"\nactuator = 2\nonset_s = 11.0\n'
    message = _error(_write(tmp_path, late))
    assert "faults[0].onset_s: must be <= the last sample of the run" in message
    back = (
        MINIMAL + '\n[[faults]]\nkind = "float"\nactuator = 2\nonset_s = 5.0\nend_s = 4.0\n'
    )
    assert "end_s must be > onset_s" in _error(_write(tmp_path, back))


def test_fault_parameters_must_fit_the_kind(tmp_path: Path) -> None:
    missing = MINIMAL + '\n[[faults]]\nkind = "resistance"\nactuator = 1\nonset_s = 1.0\n'
    assert "needs resistance_ohm" in _error(_write(tmp_path, missing))
    wrong = (
        MINIMAL
        + '\n[[faults]]\nkind = "float"\nactuator = 1\nonset_s = 1.0\ngamma = 0.5\n'
    )
    assert "gamma does not apply to a float fault" in _error(_write(tmp_path, wrong))


def test_unknown_strategy(tmp_path: Path) -> None:
    msg = _error(_write(tmp_path, MINIMAL), "coordinator.strategy=magic")
    assert "coordinator.strategy" in msg and "magic" in msg


def test_bad_toml_names_file(tmp_path: Path) -> None:
    p = _write(tmp_path, "name = \n")
    assert _error(p).startswith(f"{p}: not valid TOML")


def test_missing_file() -> None:
    with pytest.raises(ScenarioError, match="no such scenario"):
        load_scenario("/nonexistent/x.toml")


def test_eps_outside_admissible_interval(tmp_path: Path) -> None:
    # The interval comes from ftcnet.imc.admissible_eps (eq. 14-15 lower bound
    # lambda / N; robustness and saturation bounds above). eps below it must be refused.
    p = _write(tmp_path, (REPO / "scenarios" / "paper_normal.toml").read_text(), "n.toml")
    s = load_scenario(p)
    iv = admissible_interval(s.actuators[0])
    below = iv.lower / 2.0
    msg = _error(p, f"actuators.0.eps_s={below!r}")
    assert msg.startswith(f"{p}: actuators[0].eps_s: must lie in the admissible interval")
    assert repr(below) in msg
    # eq. (15): with N = 20 and lambda = tau = 4 s, eps >= 0.2 s.
    assert iv.lower == pytest.approx(4.0 / 20.0)


def test_parse_override_values() -> None:
    assert parse_override("coordinator.delta_mm=30") == (["coordinator", "delta_mm"], 30)
    assert parse_override("coordinator.strategy=paper") == (["coordinator", "strategy"], "paper")
    assert parse_override('name="x y"') == (["name"], "x y")
    assert parse_override("faults[1].onset_s=4.5") == (["faults", 1, "onset_s"], 4.5)
    assert parse_override("plant.initial_length_mm=[400, 500, 600]")[1] == [400, 500, 600]
    with pytest.raises(ScenarioError, match=r"key\.path=value"):
        parse_override("no_equals_sign")


def test_apply_overrides_does_not_touch_the_input() -> None:
    data = tomllib.loads(MINIMAL)
    out = apply_overrides(data, ["reference.points[1]=[3.0, 700.0]", "seed=9"])
    assert out["reference"]["points"][1] == [3.0, 700.0]
    assert out["seed"] == 9
    assert data["reference"]["points"][1] == [2.0, 600.0]
    assert "seed" not in data
    with pytest.raises(ScenarioError, match="no such list item"):
        apply_overrides(data, ["reference.points[7]=[1.0, 2.0]"])


def test_overrides_are_validated(tmp_path: Path) -> None:
    p = _write(tmp_path, MINIMAL, "mini.toml")
    s = load_scenario(p, ["coordinator.delta_mm=30", "seed=4"])
    assert (s.coordinator.delta_mm, s.seed) == (30.0, 4)
    assert "seed: must be >= 0" in _error(p, "seed=-1")


def test_from_mapping_names_source() -> None:
    data = tomllib.loads(MINIMAL)
    data["period_s"] = 0.03  # 10 s is not a whole number of 30 ms periods
    with pytest.raises(ScenarioError, match=r"^mem: .*whole number of period_s"):
        Scenario.from_mapping(data, "mem")


def test_square_needs_high_above_low(tmp_path: Path) -> None:
    text = MINIMAL.replace('kind = "steps"', 'kind = "square"\nlow_mm = 600.0\nhigh_mm = 500.0')
    msg = _error(_write(tmp_path, text))
    assert msg.startswith(f"{tmp_path / 'bad.toml'}: reference: high_mm must be > low_mm")


def test_reference_outside_rope_range(tmp_path: Path) -> None:
    msg = _error(_write(tmp_path, MINIMAL), "reference.points[1]=[2.0, 1600.0]")
    assert "reference: points[1] length must be in [200, 1500] mm, got 1600.0" in msg
