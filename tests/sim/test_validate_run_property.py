"""Property: every scenario that ``validate`` accepts, ``run`` accepts (issue item 4).

Hypothesis draws scenarios around a 1 s base run: up to three keys from every table
of the schema, each set to a value of any TOML type, with numbers from the whole float
range (subnormals, huge, negative, non-finite) and from a neighbourhood of the key's
default. ``validate`` must answer 0 or 2, never 1; when it answers 0, ``run`` must
answer 0. Derandomized (the same examples every run) and short, so that it runs in
seconds.
"""

from __future__ import annotations

import json
import math
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_scenario_ranges import BASE

from ftcnet.cli import main

#: (key, a typical value) of every table: the neighbourhood draws are around it.
KEYS: tuple[tuple[str, Any], ...] = (
    ("duration_s", 1.0), ("period_s", 0.01), ("seed", 3),
    ("plant.spread_pct", 3.0), ("plant.initial_length_mm.1", 300.0),
    ("plant.external_resistor_ohm", 7.5), ("plant.supply_v", 12.0),
    ("sensor.noise_v", 0.003), ("sensor.compensate", True),
    ("actuators.0.eps_s", 3.0), ("actuators.1.model_k_mm_s_v", 9.43),
    ("actuators.2.model_tau_s", 4.0), ("actuators.0.noise_ratio", 20.0),
    ("actuators.0.eps_max_s", 8.0), ("actuators.0.kf", 0.02),
    ("actuators.1.ref_filter_s", 1.0), ("actuators.0.tau_range_s", [1.5, 6.0]),
    ("faults.0.onset_s", 0.5), ("faults.0.end_s", 0.8), ("faults.0.resistance_ohm", 23.0),
    ("faults.0.actuator", 1),
    ("reference.low_mm", 300.0), ("reference.high_mm", 900.0),
    ("reference.period_s", 4.0), ("reference.rate_mm_s", 60.0), ("reference.start_s", 0.0),
    ("coordinator.delta_mm", 25.0), ("coordinator.w1", 1.0), ("coordinator.w2", 1.0),
    ("coordinator.rho_s", 5.0), ("coordinator.max_iterations", 8),
    ("coordinator.cond_every", 10), ("coordinator.confirm_cycles", 3),
    ("coordinator.resync_s", 1.0), ("coordinator.evaluation_period_s", 5.0),
    ("coordinator.model_tolerance", 0.25),
    ("bus.bitrate", 500_000), ("bus.drop_prob", 0.0), ("bus.corrupt_prob", 0.0),
)


def toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v) if ("." in repr(v) or "e" in repr(v)) else repr(v) + ".0"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(v)


def _near(typical: Any) -> st.SearchStrategy[Any]:
    if isinstance(typical, bool):
        return st.booleans()
    if isinstance(typical, int):
        return st.integers(min_value=-10, max_value=max(20, 4 * typical))
    if isinstance(typical, float):
        return st.floats(min_value=-abs(typical) - 1.0, max_value=10.0 * abs(typical) + 1.0)
    return st.lists(st.floats(min_value=0.0, max_value=20.0), min_size=0, max_size=3)


ANY_VALUE = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.booleans(),
    st.text(max_size=5),
    st.lists(st.floats(allow_nan=False, allow_infinity=False), max_size=3),
)


@st.composite
def overrides(draw: st.DrawFn) -> list[str]:
    n = draw(st.integers(min_value=1, max_value=3))
    out = []
    for _ in range(n):
        key, typical = draw(st.sampled_from(KEYS))
        value = draw(st.one_of(_near(typical), ANY_VALUE))
        out.append(f"{key}={toml_value(value)}")
    return out


@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(sets=overrides())
def test_validate_accepts_then_run_accepts(tmp_path_factory, sets):
    path = tmp_path_factory.getbasetemp() / "property_base.toml"
    if not path.exists():
        path.write_text(BASE)
    args = [a for s in sets for a in ("--set", s)]
    rc = main(["validate", str(path), *args])
    assert rc in (0, 2), sets
    if rc == 0:
        assert main(["run", str(path), *args]) == 0, sets
