"""What every rig process shares: its signals, its ready line, its checked options."""

from __future__ import annotations

import math
import signal
import sys
import threading
from collections.abc import Sequence
from types import FrameType

from ftcnet.errors import InputError

__all__ = ["check_speed", "key_values", "part_signals", "say"]


def check_speed(speed: float) -> float:
    """``speed`` if it is a finite number >= 0; InputError naming it otherwise.

    Parameters
    ----------
    speed : float
        The ``--speed`` value: 1 real time, 0 as fast as the parts allow.

    Returns
    -------
    float
        ``speed`` as a float.

    Raises
    ------
    InputError
        ``speed`` is not a finite number >= 0.
    """
    if not isinstance(speed, int | float) or not math.isfinite(speed) or speed < 0:
        raise InputError(f"--speed must be a finite number >= 0 (0: as fast as the parts "
                         f"allow), got {speed!r}")
    return float(speed)


def key_values(items: Sequence[str], option: str) -> dict[str, str]:
    """``KEY=VALUE`` strings as a dict; InputError naming the option otherwise.

    Parameters
    ----------
    items : Sequence[str]
        The ``KEY=VALUE`` strings (keys and values stripped).
    option : str
        The option's name, for the message.

    Returns
    -------
    dict[str, str]
        Value by key (the last of a key given twice).

    Raises
    ------
    InputError
        An item without ``=`` or with an empty key.
    """
    out: dict[str, str] = {}
    for it in items:
        key, sep, value = it.partition("=")
        if not sep or not key.strip():
            raise InputError(f"{option} must be KEY=VALUE, got {it!r}")
        out[key.strip()] = value.strip()
    return out


def part_signals() -> threading.Event:
    """An event SIGTERM and SIGINT set (a part ends its run cleanly on either)."""
    stop = threading.Event()

    def _stop(_sig: int, _frame: FrameType | None) -> None:
        stop.set()

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _stop)
        signal.signal(signal.SIGINT, _stop)
    return stop


def say(line: str, quiet: bool = False) -> None:
    """Print a part's status line: stdout (the rig reads it), stderr with ``--json``.

    Parameters
    ----------
    line : str
        The line, without its newline.
    quiet : bool, optional
        Write to stderr instead (``--json``); default False.
    """
    stream = sys.stderr if quiet else sys.stdout
    stream.write(line + "\n")
    stream.flush()
