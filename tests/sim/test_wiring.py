"""The wiring of a scenario into the parts' configurations (ftcnet.sim.wiring)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from ftcnet.actuator import NodeConfig
from ftcnet.coordinator import CoordinatorConfig
from ftcnet.coordinator.isolation import isolate
from ftcnet.coordinator.view import NodeView
from ftcnet.errors import ScenarioError
from ftcnet.sim import load_scenario, wiring
from ftcnet.sim.engine import Engine
from ftcnet.sim.scenario import ActuatorSpec, CoordinatorSpec


def test_eps_max_s_reaches_the_node() -> None:
    # Regression (issue 12): eps_s = 9 s with eps_max_s = 12 s passed validation, then
    # the engine failed with "eps_max = 8 s (given)": NodeConfig never got eps_max_s.
    sc = load_scenario(
        "paper_normal",
        ["actuators[0].eps_s=9.0", "actuators[0].eps_max_s=12.0", "duration_s=0.05",
         "windows=[]"],
    )
    cfg = wiring.node_config(sc, sc.actuators[0].node)
    assert cfg.eps_max_s == 12.0
    assert cfg.eps_interval.upper == 12.0  # the given bound, as admissible_eps takes it
    engine = Engine(sc)  # builds the nodes with that interval
    node = next(n for n in engine.nodes if n.node_id == sc.actuators[0].node)
    assert node.eps_s == 9.0
    engine.run()


def test_eps_above_the_default_bound_is_refused_at_validation() -> None:
    # the same rule in validation and in the node: 9 s is above NodeConfig's 8 s
    with pytest.raises(ScenarioError, match=r"actuators\[0\]\.eps_s: must lie in the"):
        load_scenario("paper_normal", ["actuators[0].eps_s=9.0"])


def test_model_tau_s_reaches_the_coordinators_nominal() -> None:
    # Regression (issue 12): with model_tau_s = 5 the nodes designed for 5 s but the
    # coordinator's nominal stayed 4 s, so isolation tested against the wrong nominal.
    overrides = [f"actuators[{i}].model_tau_s=5.0" for i in range(3)]
    sc = load_scenario("paper_normal", overrides)
    cc = wiring.coordinator_config(sc)
    for a in sc.actuators:
        assert cc.nominal(a.node) == (a.model_k_mm_s_v, 5.0)
    # node 1 reports its design model exactly (tau 5 s), confidently: no evidence of a
    # loss of effectiveness against its own nominal, but 25 % off the old 4 s one
    views = [NodeView(n) for n in (1, 2, 3)]
    for v in views:
        v.update_condition(0.0, 9.43, 5.0, 15.5, 100.0, 0, 1.0)
    assert isolate(views, cc) is None
    old = CoordinatorConfig(model_tolerance=0.2)  # nominal 4 s: |5/4 - 1| = 0.25 > 0.2
    found = isolate(views, old)
    assert found is not None and found.evidence == "model"
    assert math.isclose(found.score, 0.25)


def test_each_node_has_its_own_nominal() -> None:
    sc = load_scenario("paper_normal", ["actuators[1].model_tau_s=5.0"])
    cc = wiring.coordinator_config(sc)
    taus = {a.node: a.model_tau_s for a in sc.actuators}
    assert [cc.nominal(n)[1] for n in sorted(taus)] == [taus[n] for n in sorted(taus)]
    assert wiring.node_config(sc, sc.actuators[1].node).model_tau_s == 5.0


def test_one_default_per_value() -> None:
    # the scenario's defaults are the configurations' (one home for each)
    node_fields = {f.name: f.default for f in dataclasses.fields(NodeConfig) if f.init}
    coord_fields = {f.name: f.default for f in dataclasses.fields(CoordinatorConfig)}
    a = ActuatorSpec(node=1)
    for name in ActuatorSpec.model_fields:
        if name != "node":
            assert getattr(a, name) == node_fields[name], name
    c = CoordinatorSpec()
    for name in ("delta_mm", "max_iterations", "repeat"):
        assert getattr(c, name) == coord_fields[name], name
    assert c.strategy.value == coord_fields["strategy"] == node_fields["strategy"]
    for name in ("w1", "w2", "rho_s", "cond_every"):
        assert getattr(c, name) == node_fields[name], name
    assert node_fields["delta_mm"] == coord_fields["delta_mm"]


def test_a_config_rule_names_the_file_and_the_key() -> None:
    with pytest.raises(ScenarioError) as err:
        load_scenario("paper_normal", ["coordinator.delta_mm=-1"], source="x.toml")
    assert str(err.value) == "x.toml: coordinator.delta_mm: must be > 0 mm, got -1.0"
    with pytest.raises(ScenarioError) as err:
        load_scenario("paper_normal", ["actuators[2].noise_ratio=5"], source="x.toml")
    assert str(err.value).startswith("x.toml: actuators[2].noise_ratio: must be in [10")
    with pytest.raises(ScenarioError, match=r"^x\.toml: coordinator\.repeat: "):
        load_scenario(
            "paper_normal", ["coordinator.repeat='receding'", "coordinator.strategy='local'"],
            source="x.toml",
        )


def test_one_part_alone() -> None:
    # what a process running one part (a HIL node) builds: the same config and driver
    sc = load_scenario("paper_fault_paper")
    engine = Engine(sc)
    seeds = wiring.run_seeds(sc)
    assert seeds == wiring.run_seeds(sc)
    crane = wiring.build_crane(sc, seeds)
    for node, built in zip((1, 2, 3), engine.nodes, strict=True):
        assert wiring.node_config(sc, node) == built.config
        drv = wiring.driver_for(sc, node, crane, seeds)
        assert drv.read_length_mm() == built.driver.read_length_mm()
    assert wiring.coordinator_config(sc) == engine.coordinator.config
    assert wiring.node_config(sc, 1).retune_from == "state"  # repeat = "receding"
    with pytest.raises(ScenarioError, match="no such actuator"):
        wiring.node_config(sc, 7)
