"""ftcnet: fault-tolerant control of networked smart actuators.

Implements, and goes beyond, Kim, Lee and Veluvolu, "Accommodation of Actuator Fault
using Local Diagnosis and IMC-PID": IMC-PID design (:mod:`ftcnet.imc`), a crane plant
from physics (:mod:`ftcnet.plant`), a CAN fieldbus (:mod:`ftcnet.fieldbus`), smart
actuator nodes (:mod:`ftcnet.actuator`), the control coordinator
(:mod:`ftcnet.coordinator`), the scenario engine (:mod:`ftcnet.sim`) and analysis
(:mod:`ftcnet.analysis`).

The everyday API is here, loaded on first use (so that ``ftcnet --version`` and
``import ftcnet`` stay fast and import neither python-control, matplotlib nor pandas)::

    import ftcnet

    sc = ftcnet.load_scenario("paper_fault_paper", ["coordinator.delta_mm=30"])
    res = ftcnet.scored(ftcnet.run(sc), sc)    # traces, events, bus, metrics
    res.metrics["windows"]                      # J of eq. (29) per scoring window
    fig = res.plot()                            # the method's figure

- :func:`load_scenario`: a shipped scenario by name, or a TOML file, with overrides.
- :func:`run`: the lockstep engine, returning a :class:`Result`.
- :func:`score`: the metrics of a run; :func:`scored` attaches them to it.
- :class:`Result`: traces (``to_pandas()``), events, bus statistics, ``plot()``,
  ``plant_model(node, t)`` and ``controller(node, t)`` (python-control), ``write()``
  and ``Result.read()`` of a results folder.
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
