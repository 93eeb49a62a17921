"""ftcnet's PEP 517 build backend: setuptools, plus an opt-in compiled build (mypyc).

Without ``FTCNET_COMPILE=1`` this is ``setuptools.build_meta`` unchanged: a pure-Python
wheel, nothing to compile, no C compiler needed. With ``FTCNET_COMPILE=1`` in the
environment of ``pip install .`` (or ``pip wheel .``), building the wheel also needs
mypy (mypyc ships with it) and numpy (so mypy sees numpy's types as the project's
checks do), and ``setup.py`` compiles the modules of :data:`HOT_PATH` with
``mypyc.build.mypycify``; the wheel then holds each of them as an extension module
next to its ``.py`` (the extension is the one imported). An editable install is never
compiled: extension modules in ``src/`` would shadow the ``.py`` files a developer
edits, so ``FTCNET_COMPILE=1`` with ``pip install -e`` is an error.

setuptools documents this mechanism ("build-backend" with "backend-path": an in-tree
backend that wraps ``setuptools.build_meta``).
"""

from __future__ import annotations

import os
from typing import Any

from setuptools import build_meta as _setuptools
from setuptools.build_meta import (  # noqa: F401 - the hooks this backend passes on
    build_sdist,
    get_requires_for_build_sdist,
    prepare_metadata_for_build_editable,
    prepare_metadata_for_build_wheel,
)

#: The engine's hot path, relative to ``src/ftcnet``: the modules a compiled build
#: compiles (benchmarks/bench_compiled.py and tests/test_compiled_build.py build the same
#: list), with the modules whose classes these subclass (an interpreted class may
#: subclass a compiled one only where it says so: the buses' bases FieldBus, Endpoint and
#: LockstepBus do). The python-can adapter (fieldbus/pycan.py) stays interpreted: its
#: time is python-can's, and compiled its ``super().__init__(**bus_options)`` fails.
HOT_PATH = [
    "fieldbus/bus.py", "fieldbus/lockstep.py", "fieldbus/codec.py",
    "fieldbus/e2e.py", "fieldbus/crc.py", "fieldbus/timing.py", "fieldbus/frame.py",
    "fieldbus/_generated_codec.py", "fieldbus/_generated_stuffing.py",
    "fieldbus/bitstuffing.py", "fieldbus/secoc.py",
    "actuator/node.py", "actuator/driver.py", "actuator/controller.py",
    "actuator/diagnosis.py", "actuator/supervisor.py", "actuator/reconfig.py",
    "actuator/measurement.py", "actuator/accommodation.py",
    "coordinator/coordinator.py", "coordinator/monitor.py", "coordinator/reference.py",
    "coordinator/view.py", "coordinator/isolation.py", "coordinator/procedure.py",
    "plant/crane.py", "plant/sensor.py", "sim/engine.py", "rounding.py",
]

#: What building the compiled wheel needs besides setuptools.
COMPILE_REQUIRES = ["mypy>=1.8", "numpy>=1.24"]

#: mypy's options for the build: the project's own settings come from pyproject.toml;
#: libraries the build environment does not have (cantools, scipy, pydantic, ...) are
#: Any, as they would be to any mypy without them installed.
MYPY_OPTIONS = ["--ignore-missing-imports"]


def compile_requested() -> bool:
    """True when ``FTCNET_COMPILE`` asks for the compiled build (``1``, ``true``, ``yes``)."""
    return os.environ.get("FTCNET_COMPILE", "").strip().lower() in {"1", "true", "yes"}


#: Set while setuptools runs setup.py only to list its requirements: mypy is not
#: installed yet then, so setup.py must not compile.
REQUIRES_ONLY = "FTCNET_BUILD_REQUIRES_ONLY"


def get_requires_for_build_wheel(config_settings: dict[str, Any] | None = None) -> list[str]:
    """setuptools' requirements, plus mypy and numpy for a compiled build."""
    extra = COMPILE_REQUIRES if compile_requested() else []
    os.environ[REQUIRES_ONLY] = "1"
    try:
        base = _setuptools.get_requires_for_build_wheel(config_settings)
    finally:
        del os.environ[REQUIRES_ONLY]
    return [*base, *extra]


def _refuse_a_compiled_editable() -> None:
    if compile_requested():
        raise RuntimeError(
            "FTCNET_COMPILE=1 builds a compiled wheel, which cannot be editable (compiled "
            "modules in src/ would shadow the .py files you edit): use "
            "`FTCNET_COMPILE=1 pip install .` without -e"
        )


def get_requires_for_build_editable(config_settings: dict[str, Any] | None = None) -> list[str]:
    """setuptools' requirements; refused with ``FTCNET_COMPILE=1`` (see the module)."""
    _refuse_a_compiled_editable()
    return _setuptools.get_requires_for_build_editable(config_settings)


def build_wheel(
    wheel_directory: str,
    config_settings: dict[str, Any] | None = None,
    metadata_directory: str | None = None,
) -> str:
    """setuptools' wheel; setup.py adds the compiled modules when asked for."""
    return _setuptools.build_wheel(wheel_directory, config_settings, metadata_directory)


def build_editable(
    wheel_directory: str,
    config_settings: dict[str, Any] | None = None,
    metadata_directory: str | None = None,
) -> str:
    """setuptools' editable wheel; refused with ``FTCNET_COMPILE=1`` (see the module)."""
    _refuse_a_compiled_editable()
    return _setuptools.build_editable(wheel_directory, config_settings, metadata_directory)
