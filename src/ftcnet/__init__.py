"""ftcnet: fault-tolerant control of networked smart actuators.

Implements, and goes beyond, Kim, Lee and Veluvolu, "Accommodation of Actuator Fault
using Local Diagnosis and IMC-PID": IMC-PID design, a crane plant from physics, a CAN
fieldbus, smart actuator nodes, the control coordinator, the scenario engine and
analysis (docs/design.md §1-§2). The everyday API, loaded on first use (§13, §16)::

    sc = ftcnet.load_scenario("paper_fault_paper", ["coordinator.delta_mm=30"])
    res = ftcnet.scored(ftcnet.run(sc), sc)    # traces, events, bus, metrics
    res.metrics["windows"]                      # J of eq. (29) per scoring window

:func:`load_scenario` (a shipped scenario or a TOML file, with overrides), :func:`run`,
:func:`score`, :func:`scored`, :class:`Result` (traces ``to_pandas()``, events, bus,
``plot()``, ``plant_model``/``controller`` in python-control, ``write()``, ``read()``).
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

__all__ = ["Result", "__version__", "load_scenario", "run", "score", "scored"]

#: name -> module of the lazily loaded API
_LAZY = {
    "load_scenario": "ftcnet.sim.scenario",
    "run": "ftcnet.sim.engine",
    "Result": "ftcnet.sim.result",
    "score": "ftcnet.analysis.scoring",
    "scored": "ftcnet.analysis.scoring",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'ftcnet' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # loaded once
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
