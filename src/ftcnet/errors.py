"""The ftcnet exception tree.

Every error ftcnet raises on purpose derives from :class:`FtcError`. Subclasses also
inherit the matching built-in exception, as python-can's ``can/exceptions.py`` and
python-control's ``control/exception.py`` do, so callers may catch either
``ftcnet.errors.ParameterError`` or plain ``ValueError``.

Messages name the parameter, its value and the rule, for example
``"tau must be > 0 s, got -4.0 (scenario.toml: actuators[1].tau)"``.

The command line maps :class:`InputError` (bad input or usage) to exit code 2 and any
other exception to exit code 1.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "BusError",
    "BusTimeoutError",
    "CodecError",
    "ConfigurationError",
    "DiagnosisError",
    "E2EError",
    "FaultError",
    "FtcError",
    "InputError",
    "ParameterError",
    "PlantError",
    "ReconfigurationError",
    "ScenarioError",
    "SimulationError",
    "TuningError",
]


class FtcError(Exception):
    """Root of every exception ftcnet raises on purpose."""


class InputError(FtcError, ValueError):
    """Bad input from a user: a parameter, a file, a command-line value.

    The command line reports these with exit code 2 and one line on stderr.
    """


class ParameterError(InputError):
    """A parameter value breaks its rule (sign, range, finiteness, type)."""


class ConfigurationError(InputError):
    """An inconsistent combination of otherwise valid parameters."""


class ScenarioError(InputError):
    """A scenario file or override is invalid: unknown key, bad value, missing field."""


class TuningError(FtcError, ValueError):
    """A controller design cannot be carried out (no admissible filter constant, ...)."""


class PlantError(FtcError, RuntimeError):
    """A failure inside the plant simulation at run time."""


class FaultError(InputError):
    """A fault specification is invalid (unknown actuator, onset after end, ...)."""


class BusError(FtcError, OSError):
    """A fieldbus failure: the transport could not send or receive."""


class BusTimeoutError(BusError, TimeoutError):
    """A fieldbus operation did not complete in time."""


class CodecError(FtcError, ValueError):
    """A frame could not be encoded or decoded (unknown id, out-of-range value, bad length)."""


class E2EError(CodecError):
    """End-to-end protection rejected a frame (bad CRC, stale or repeated counter)."""


class DiagnosisError(FtcError, RuntimeError):
    """Local diagnosis could not produce condition data."""


class ReconfigurationError(FtcError, RuntimeError):
    """The reconfiguration procedure failed (no admissible filter constant, ...)."""


class SimulationError(FtcError, RuntimeError):
    """A run-time failure in the engine, carrying its context.

    Parameters
    ----------
    message : str
        What went wrong.
    t_s : float | None
        Simulated time of the failure, in seconds, if known.
    node : int | None
        The node (1-based) involved, if any.
    **context : Any
        Further inputs worth reporting (they are appended to the message).
    """

    def __init__(
        self,
        message: str,
        *,
        t_s: float | None = None,
        node: int | None = None,
        **context: Any,
    ) -> None:
        self.t_s = t_s
        self.node = node
        self.context = context
        parts = [message]
        where = []
        if t_s is not None:
            where.append(f"t={t_s:.4f} s")
        if node is not None:
            where.append(f"node {node}")
        where.extend(f"{k}={v!r}" for k, v in context.items())
        if where:
            parts.append("(" + ", ".join(where) + ")")
        super().__init__(" ".join(parts))
