"""Campaign specs: expansion into runs, draws, expressions, and errors naming the key."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from ftcnet.campaign.expressions import Expression, ExpressionError
from ftcnet.campaign.spec import (
    CampaignError,
    _draw,
    load_campaign,
    parse_campaign,
    run_key,
    shipped_campaigns,
)
from ftcnet.cli import main

from .conftest import write_spec


def _spec(text: str, tmp_path: Path):  # type: ignore[no-untyped-def]
    return load_campaign(write_spec(tmp_path, text))


HEAD = 'name = "t"\nscenario = "paper_normal"\nseed = 3\n[set]\nduration_s = 4.0\nwindows = []\n'


def test_axes_are_a_full_product_and_count_replicates(tmp_path: Path) -> None:
    # 3 deltas x 4 seeds (integers = [1, 4], inclusive) x 2 linked strategy settings
    spec = _spec(HEAD + """
[axes]
"coordinator.delta_mm" = [10, 25, 50]
seed = { integers = [1, 4] }
"coordinator.strategy, coordinator.repeat" = [["none", "resync"], ["local", "resync"]]
""", tmp_path)
    runs = spec.plan()
    assert len(runs) == 3 * 4 * 2
    points = {(r.scenario["coordinator"]["delta_mm"], r.scenario["seed"],
               r.scenario["coordinator"]["strategy"]) for r in runs}
    assert len(points) == 24
    assert {p[1] for p in points} == {1, 2, 3, 4}


def test_linspace_axis(tmp_path: Path) -> None:
    spec = _spec(HEAD + '[axes]\n"coordinator.delta_mm" = { linspace = [10, 50, 5] }\n', tmp_path)
    deltas = [r.scenario["coordinator"]["delta_mm"] for r in spec.plan()]
    assert deltas == [10.0, 20.0, 30.0, 40.0, 50.0]  # numpy.linspace(10, 50, 5)


def test_draws_are_common_random_numbers_across_the_axes(tmp_path: Path) -> None:
    # replicate r draws the same fault at every point of the axes (paired comparisons)
    spec = _spec(HEAD + """
[axes]
"coordinator.delta_mm" = [10, 25]
[[cases]]
name = "loe"
count = 3
[cases.draws]
seed = { integers = [1000, 1999] }
"faults.0" = { choice = [{ kind = "loss_of_effectiveness", gamma = { uniform = [0.3, 0.9] } }] }
"faults.0.actuator" = { integers = [1, 3] }
"faults.0.onset_s" = { uniform = [1, 3] }
""", tmp_path)
    runs = [r for r in spec.plan() if r.case == "loe"]
    assert len(runs) == 6
    by_rep: dict[int, list[tuple[int, float, int]]] = {}
    for r in runs:
        f = r.scenario["faults"][0]
        assert 0.3 <= f["gamma"] <= 0.9 and 1 <= f["onset_s"] <= 3
        by_rep.setdefault(r.replicate, []).append((r.scenario["seed"], f["gamma"], f["actuator"]))
    for draws in by_rep.values():
        assert draws[0] == draws[1]
    assert len({d[0] for d in by_rep.values()}) == 3  # the replicates differ


def test_the_plan_is_reproducible_and_depends_on_the_campaign_seed(tmp_path: Path) -> None:
    body = """
[[cases]]
name = "r"
count = 4
[cases.draws]
"faults.0" = { choice = [{ kind = "resistance", resistance_ohm = { loguniform = [7.75, 46.5] } }] }
"faults.0.actuator" = { integers = [1, 3] }
"faults.0.onset_s" = { uniform = [1, 3] }
"""
    a = [r.key for r in _spec(HEAD + body, tmp_path).plan()]
    b = [r.key for r in _spec(HEAD + body, tmp_path).plan()]
    c = [r.key for r in _spec(HEAD.replace("seed = 3", "seed = 4") + body, tmp_path).plan()]
    assert a == b
    assert not set(a[:4]) & set(c[:4])


def test_baselines_add_each_faulty_runs_fault_free_twin(tmp_path: Path) -> None:
    spec = _spec(HEAD + """
[[cases]]
name = "f"
count = 2
[cases.draws]
seed = { integers = [1, 1000] }
"faults.0" = { choice = [{ kind = "float" }] }
"faults.0.actuator" = { integers = [1, 3] }
"faults.0.onset_s" = { uniform = [1, 3] }
""", tmp_path)
    runs = spec.plan()
    faulty = [r for r in runs if r.case == "f"]
    twins = {r.key: r for r in runs if r.case == "baseline"}
    assert len(faulty) == 2 and len(twins) == 2
    for r in faulty:
        twin = twins[r.baseline_key]  # type: ignore[index]
        assert twin.scenario["faults"] == []
        assert {k: v for k, v in twin.scenario.items() if k != "faults"} == {
            k: v for k, v in r.scenario.items() if k != "faults"
        }


def test_the_plan_counts_the_duplicates_it_drops(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # seeds 1, 2, 1: one duplicate; the faulty case's two runs (seeds 1 and 2) have
    # fault-free twins that are the fault-free case's runs: both already in the plan
    text = HEAD.replace("seed = 3\n", "seed = 3\nbaselines = true\n") + """
[[cases]]
name = "free"
[cases.axes]
seed = [1, 2, 1]
[[cases]]
name = "f"
[cases.axes]
seed = [1, 2]
[cases.set]
faults = [{ kind = "float", actuator = 2, onset_s = 2.0 }]
"""
    spec = _spec(text, tmp_path)
    runs, duplicates, twins = spec.plan_and_duplicates()
    assert [r.case for r in runs] == ["free", "free", "f", "f"]
    assert (duplicates, twins) == (1, 2)
    assert spec.plan() == runs
    assert main(["campaign", "plan", str(tmp_path / "small.toml")]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.endswith("1 duplicate run dropped, 2 fault-free twins already in the plan")


def test_loguniform_and_weighted_choice_follow_their_distributions() -> None:
    # scipy.stats.loguniform is the independent reference of the log-uniform draw;
    # the weighted choice's frequencies are tested against its weights (chi-square)
    rng = np.random.default_rng(11)
    x = [_draw({"loguniform": [0.5, 3.0]}, rng) for _ in range(3000)]
    assert stats.kstest(x, stats.loguniform(0.5, 3.0).cdf).pvalue > 0.01
    u = [_draw({"integers": [1, 3]}, rng) for _ in range(3000)]
    assert set(u) == {1, 2, 3}
    c = [_draw({"choice": ["a", "b", "c"], "weights": [1, 2, 7]}, rng) for _ in range(5000)]
    counts = [c.count(k) for k in "abc"]
    assert stats.chisquare(counts, [500, 1000, 3500]).pvalue > 0.01
    # a choice of tables resolves the distributions of the option it picked only
    opt = _draw({"choice": [{"kind": "loss_of_effectiveness", "gamma": {"uniform": [0.3, 0.9]}}]},
                rng)
    assert opt["kind"] == "loss_of_effectiveness" and 0.3 <= opt["gamma"] <= 0.9


def test_derive_and_require_build_an_intermittent_and_a_two_fault_case(tmp_path: Path) -> None:
    spec = _spec(HEAD.replace("duration_s = 4.0", "duration_s = 120.0") + """
[[cases]]
name = "intermittent"
count = 5
[cases.vars]
off_s = { uniform = [5, 20] }
[cases.draws]
"faults.0" = { choice = [{ kind = "loss_of_effectiveness", gamma = { uniform = [0.3, 0.9] } }] }
"faults.0.actuator" = { integers = [1, 3] }
"faults.0.onset_s" = { uniform = [20, 60] }
[cases.derive]
"faults.1" = "faults[0]"
"faults.0.end_s" = "faults[0].onset_s + 15"
"faults.1.onset_s" = "faults[0].end_s + off_s"

[[cases]]
name = "two"
count = 5
require = [
    "faults[1].actuator != faults[0].actuator",
    "faults[1].onset_s >= faults[0].onset_s + 20",
]
[cases.draws]
"faults.0" = { choice = [{ kind = "float" }] }
"faults.0.actuator" = { integers = [1, 3] }
"faults.0.onset_s" = { uniform = [20, 80] }
"faults.1" = { choice = [{ kind = "lock_in_place" }] }
"faults.1.actuator" = { integers = [1, 3] }
"faults.1.onset_s" = { uniform = [40, 100] }
""", tmp_path)
    runs = spec.plan()
    inter = [r for r in runs if r.case == "intermittent"]
    two = [r for r in runs if r.case == "two"]
    assert len(inter) == 5 and len(two) == 5
    for r in inter:
        f0, f1 = r.scenario["faults"]
        assert f0["end_s"] == pytest.approx(f0["onset_s"] + 15.0)
        off = r.params["$off_s"]
        assert 5 <= off <= 20 and f1["onset_s"] == pytest.approx(f0["end_s"] + off)
        assert f1["end_s"] is None and f1["gamma"] == f0["gamma"]
        assert f1["actuator"] == f0["actuator"]
    for r in two:
        f0, f1 = r.scenario["faults"]
        assert f1["actuator"] != f0["actuator"] and f1["onset_s"] >= f0["onset_s"] + 20


def test_an_unsatisfiable_require_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(CampaignError, match="require 'seed < 0'"):
        _spec(HEAD.replace("[set]", 'require = ["seed < 0"]\n[set]')
              + '[draws]\nseed = { integers = [1, 9] }\n',
              tmp_path).plan()


def test_expressions_are_a_safe_subset() -> None:
    table = {"faults": [{"onset_s": 30.0}], "duration_s": 150.0}
    assert Expression("min(duration_s, faults[0].onset_s + 30)", "x").evaluate(table, {}) == 60.0
    assert Expression("1 < faults[0].onset_s <= 30", "x").evaluate(table, {}) is True
    for bad in ("__import__('os')", "faults.__class__", "(lambda: 1)()", "[x for x in faults]"):
        with pytest.raises(ExpressionError):
            Expression(bad, "x").evaluate(table, {})
    with pytest.raises(ExpressionError, match="'nope' is neither"):
        Expression("nope + 1", "x").evaluate(table, {})


def test_run_key_is_the_resolved_scenario_and_the_version() -> None:
    sc = load_campaign("smoke").plan()[0].scenario
    other_name = {**sc, "name": "renamed", "description": "x"}
    other_seed = {**sc, "seed": sc["seed"] + 1}
    assert run_key(sc) == run_key(other_name)
    assert run_key(sc) != run_key(other_seed)
    assert run_key(sc, "0.1.0") != run_key(sc, "9.9.9")


@pytest.mark.parametrize(
    ("body", "named"),
    [
        ("bogus = 1\n", "bogus: unknown key"),
        ('[axes]\n"coordinator.delta_mm" = []\n', "axes.coordinator.delta_mm: an axis must"),
        ('[axes]\n"coordinator.delta_mm" = 25\n', "axes.coordinator.delta_mm: an axis must"),
        ('[axes]\n"coordinator.delta_mm" = [25, -1]\n', "coordinator.delta_mm: must be > 0"),
        ('[axes]\n"coordinator.nonsense" = [1]\n', "coordinator.nonsense: unknown key"),
        ('[draws]\nseed = { uniform = [3, 1] }\n', "draws.seed.uniform: high must be >= low"),
        ('[draws]\nseed = { gauss = [3, 1] }\n', "draws: seed.gauss: seed is not a table"),
        ('[[cases]]\nname = "a"\ncount = 0\n', "cases[0].count: must be an integer >= 1"),
        ('[[cases]]\nname = "a"\n[cases.draws]\nseed = 1\nrequire = ["seed > 0"]\n',
         "cases[0].draws.require: 'require' belongs to the case"),
    ],
)
def test_a_bad_spec_or_axis_is_one_error_naming_it(tmp_path: Path, body: str, named: str) -> None:
    with pytest.raises(CampaignError, match=named.replace("[", r"\[").replace("]", r"\]")):
        _spec(HEAD + body, tmp_path).plan()


def test_the_command_exits_2_with_one_line_and_runs_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad_axis = write_spec(tmp_path, HEAD + '[axes]\n"coordinator.delta_mm" = [25, -1]\n', "a.toml")
    bad_key = write_spec(tmp_path, HEAD + 'colour = "red"\n', "b.toml")
    for spec, named in ((bad_axis, "coordinator.delta_mm"), (bad_key, "colour: unknown key")):
        out = tmp_path / f"out_{spec.stem}"
        assert main(["campaign", "run", str(spec), "--out", str(out), "--workers", "1"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and named in err and "error" in err
        assert not out.exists()


def test_shipped_campaigns_plan_and_every_run_is_valid() -> None:
    shipped = shipped_campaigns()
    assert {"smoke", "threshold", "envelope"} <= set(shipped)
    smoke = load_campaign("smoke").plan()
    assert len(smoke) == 12
    th = load_campaign("threshold")
    runs = th.plan()
    deltas = sorted({r.scenario["coordinator"]["delta_mm"] for r in runs})
    assert deltas == [10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0]
    kinds = {tuple(f["resistance_ohm"] for f in r.scenario["faults"]) for r in runs}
    assert kinds == {(), (8.0,), (23.0,)}  # fault-free and the paper's two faults


def test_parse_rejects_a_missing_base(tmp_path: Path) -> None:
    with pytest.raises(CampaignError, match="scenario: "):
        parse_campaign({"name": "x", "scenario": "no_such_scenario"}, "spec.toml", tmp_path)


def test_a_huge_integer_power_is_refused_not_computed() -> None:
    from ftcnet.campaign.expressions import Expression, ExpressionError

    assert Expression("2 ** 10", "x").evaluate({}, {}) == 1024  # 2^10 (small: computed)
    with pytest.raises(ExpressionError, match="more than 4096 bits"):
        Expression("2 ** 10 ** 9", "derive.x").evaluate({}, {})


def test_the_envelope_sample_stays_inside_the_envelope() -> None:
    # the README's envelope tables come from envelope_sample: the envelope's cases,
    # every draw inside the ranges the fault-envelope issue names (R_fault / R_circuit
    # 0.5-3 of the 15.5 ohm circuit, gamma 0.3-0.9, viscous x2-x5, actuator 1-3, onset
    # 20-100 s, seeds never used in development), the four strategies
    full, sample = load_campaign("envelope"), load_campaign("envelope_sample")
    runs = sample.plan()
    assert len(runs) == 600 and len(full.plan()) == 2992
    cases = {r.case for r in runs}
    assert cases == {r.case for r in full.plan()}
    strategies = {r.scenario["coordinator"]["strategy"] for r in runs}
    assert strategies == {"none", "paper", "local", "combined"}
    for r in runs:
        sc = r.scenario
        for f in sc.get("faults", []):
            assert 1 <= f["actuator"] <= 3
            assert 20.0 <= f["onset_s"] <= 100.0 or f.get("label") == "intermittent, again"
            if f["kind"] == "resistance":
                assert 0.5 * 15.5 <= f["resistance_ohm"] <= 3.0 * 15.5
            if f["kind"] == "loss_of_effectiveness":
                assert 0.3 <= f["gamma"] <= 0.9
            if f["kind"] == "friction":
                assert 2.0 <= f["viscous_factor"] <= 5.0
        if r.case != "fault_free":
            assert 10001 <= sc["seed"] <= 19999
