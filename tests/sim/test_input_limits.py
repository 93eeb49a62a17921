"""Scenario text limits checked before parsing (issue item 4).

The refused texts are the fuzz's findings: brackets nested past tomllib's recursion
(RecursionError), a 100,000-part dotted key (tomllib is quadratic in the parts: it
did not finish in 60 s), an integer of more than Python's 4,300 digits (ValueError).
The accepted ones must parse exactly as tomllib parses them: brackets, dots and
quotes inside strings and comments do not count.
"""

from __future__ import annotations

import tomllib

import pytest

from ftcnet.errors import ScenarioError
from ftcnet.sim.input_limits import (
    MAX_KEY_PARTS,
    MAX_NESTING,
    check_toml_text,
    loads_toml,
)
from ftcnet.sim.scenario import shipped_scenarios


@pytest.mark.parametrize(("text", "match"), [
    ("a = " + "[" * 600 + "]" * 600, "nested more than"),
    ("a = " + "[" * (MAX_NESTING + 1) + "]" * (MAX_NESTING + 1), "nested more than"),
    ("a = " + "{b = " * 40 + "1" + "}" * 40, "nested more than"),
    ("a = [1, [2, {c = [[[[" + "[" * 40 + "]" * 44 + "}]]", "nested more than"),
    (".".join(["a"] * 100_000) + " = 1", "dotted parts"),
    (".".join(["a"] * (MAX_KEY_PARTS + 1)) + " = 1", "dotted parts"),
    ("[" + ".".join(['"q"'] * 40) + "]\nx = 1", "dotted parts"),
    ("[[" + ".".join(["t"] * 40) + "]]\nx = 1", "dotted parts"),
    ("t = {" + ".".join(["a"] * 40) + " = 1}", "dotted parts"),
    ("a = " + "9" * 5000, "not valid TOML"),
    ("a = [1,", "not valid TOML"),
])
def test_over_the_limits_is_a_scenario_error(text, match):
    with pytest.raises(ScenarioError, match=match):
        loads_toml(text, "fuzz.toml")


@pytest.mark.parametrize("text", [
    "a = " + "[" * MAX_NESTING + "]" * MAX_NESTING,
    ".".join(["a"] * MAX_KEY_PARTS) + " = 1",
    'a = "' + "[" * 100 + "." * 100 + '"',
    "a = '" + "{" * 100 + "'",
    'a = """\n' + "[" * 100 + ' \\""" ' + "." * 100 + '"""\nb = [[1]]',
    "a = '''" + "[" * 100 + "''''\nb = 1",
    "# " + "[" * 100 + "." * 100 + "\na = 1",
    'a = "\\\\"\nb = ' + "[" * 3 + "]" * 3,
    '"a.b.c.d.e.f.g.h.i.j.k.l.m.n.o.p.q.r.s.t.u.v.w.x.y.z.A.B.C.D.E.F.G.H" = 1',
    "a = 1.5\nb = [1.0, 2.0, {c.d = 3, e = {}}]\n[[x.y]]\nz = 1979-05-27T07:32:00.999",
    "a = [\n  [\n    [1],\n  ],\n]\n",
])
def test_within_the_limits_parses_as_tomllib(text):
    assert loads_toml(text, "ok.toml") == tomllib.loads(text)


def test_shipped_scenarios_pass():
    for name, path in shipped_scenarios().items():
        text = path.read_text()
        check_toml_text(text, name)
        assert loads_toml(text, name) == tomllib.loads(text)
