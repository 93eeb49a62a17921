"""Every scenario value checked for type and physical range (issue item 4).

The five scenarios that passed ``validate`` and crashed ``run`` with exit 1, the
coercions the schema made against its own docstring, and the absurd magnitudes it
accepted: each is now refused by ``validate`` with exit 2 and one line naming the key,
or (for a value inside its range) runs. The base is a 1 s run with a resistance fault
at 0.5 s, so each run takes a fraction of a second.
"""

from __future__ import annotations

import pytest

from ftcnet.cli import main

BASE = """
name = "ranges"
duration_s = 1.0
period_s = 0.01
seed = 3
[plant]
initial_length_mm = [300.0, 300.0, 300.0]
[[actuators]]
node = 1
eps_s = 3.0
kf = 0.02
[[actuators]]
node = 2
eps_s = 3.0
[[actuators]]
node = 3
eps_s = 3.0
[reference]
kind = "square"
low_mm = 300.0
high_mm = 900.0
period_s = 4.0
rate_mm_s = 60.0
[coordinator]
strategy = "paper"
[[faults]]
kind = "resistance"
actuator = 1
onset_s = 0.5
resistance_ohm = 23.0
"""


@pytest.fixture()
def base(tmp_path):
    p = tmp_path / "ranges.toml"
    p.write_text(BASE)
    return p


def _validate(capsys, path, *sets):
    rc = main(["validate", str(path), *[a for s in sets for a in ("--set", s)]])
    return rc, capsys.readouterr().err


@pytest.mark.parametrize(("override", "key"), [
    # the five of the issue: validate accepted them, run crashed (exit 1)
    ("faults.0.onset_s=1.0", "faults[0].onset_s"),  # onset equal to the duration
    ('faults=[{kind = "friction", actuator = 1, onset_s = 0.5, coulomb_nm = 1e300}]',
     "faults[0].coulomb_nm"),
    ("actuators.0.model_k_mm_s_v=1e300", "actuators[0].model_k_mm_s_v"),
    ("actuators.0.model_tau_s=1e-300", "actuators[0].model_tau_s"),
    ("coordinator.rho_s=1e300", "coordinator.rho_s"),
    # absurd magnitudes it accepted
    ("plant.supply_v=1e300", "plant.supply_v"),
    ("faults.0.resistance_ohm=1e-300", "faults[0].resistance_ohm"),
    ("coordinator.delta_mm=1e-300", "coordinator.delta_mm"),
    ("coordinator.rho_s=0.001", "coordinator.rho_s"),  # shorter than a period
    ("period_s=5e-324", "duration_s / period_s must be at most"),
    ("reference.period_s=5e-324", "reference.period_s"),
    ("seed=" + "9" * 30, "seed"),
    # coercions: a string or a boolean is not a number
    ('duration_s="1.0"', "duration_s"),
    ("plant.spread_pct=true", "plant.spread_pct"),
    ("seed=false", "seed"),
    ("faults.0.actuator=1.0", "faults[0].actuator"),
    ("sensor.compensate=1", "sensor.compensate"),
    ('actuators.0.tau_range_s=["2", 6]', "actuators[0].tau_range_s[0]"),
    ("faults.0.kind=\"hard_over\"", "faults[0]"),
    ('faults=[{kind = "hard_over", actuator = 1, onset_s = 0.5, direction = true}]',
     "faults[0].direction"),
])
def test_refused_with_the_key(capsys, base, override, key):
    rc, err = _validate(capsys, base, override)
    assert rc == 2, err
    assert err.count("\n") == 1 and f": {key}" in err


@pytest.mark.parametrize("override", [
    "faults.0.onset_s=0.99",  # the last sample of the run: acts for one period
    'faults=[{kind = "friction", actuator = 1, onset_s = 0.5, coulomb_nm = 1.0}]',
    "actuators.0.model_k_mm_s_v=1000",
    "actuators.0.model_tau_s=0.01",
    "coordinator.rho_s=120",
    "plant.supply_v=48",
    "faults.0.resistance_ohm=0.1",
    "coordinator.delta_mm=0.1",
    "duration_s=1",  # an integer is a number
])
def test_edges_of_the_ranges_run(capsys, base, override):
    rc, err = _validate(capsys, base, override)
    assert rc == 0, err
    assert main(["run", str(base), "--set", override]) == 0
    assert "error" not in capsys.readouterr().err


def test_validate_refuses_what_run_refuses(capsys, base):
    # a series resistor too large for the winch's design lag, and two resistance faults
    # at once: the engine refused them after validate had passed them
    rc, err = _validate(capsys, base, "plant.external_resistor_ohm=1000")
    assert rc == 2 and "plant.external_resistor_ohm" in err
    two = ('faults=[{kind = "resistance", actuator = 1, onset_s = 0.5, resistance_ohm = 8.0},'
           ' {kind = "resistance", actuator = 1, onset_s = 0.6, resistance_ohm = 23.0}]')
    rc, err = _validate(capsys, base, two)
    assert rc == 2 and "faults[1]" in err and "at once" in err
    assert main(["run", str(base), "--set", two]) == 2  # the crane's own refusal


def test_fault_groups_are_the_cranes():
    from ftcnet.sim.scenario import FaultSpec
    from ftcnet.sim.wiring import FAULT_GROUPS, plant_fault

    extra = {"resistance": {"resistance_ohm": 8.0}, "loss_of_effectiveness": {"gamma": 0.5},
             "friction": {"coulomb_nm": 0.1}}
    for kind, group in FAULT_GROUPS.items():
        spec = FaultSpec(kind=kind, actuator=1, onset_s=0.0, **extra.get(kind, {}))
        assert plant_fault(spec).group == group
