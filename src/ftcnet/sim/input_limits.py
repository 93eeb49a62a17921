"""Limits on scenario text checked before it is parsed: size, nesting, key depth.

:func:`check_toml_text` refuses, before any parsing, a text over
:data:`MAX_SCENARIO_BYTES`, brackets nested deeper than :data:`MAX_NESTING` or a key of
more than :data:`MAX_KEY_PARTS` dotted parts, with a
:class:`~ftcnet.errors.ScenarioError` naming the line, in one pass over the characters
that knows TOML's four string forms and comments and leaves the grammar to
:mod:`tomllib`. :func:`loads_toml` then parses and turns every failure of tomllib into a
ScenarioError. Why (tomllib's recursion, its quadratic dotted keys, Python's integer
digit limit): docs/design.md §19.1. This module is layer 4 with the rest of
ftcnet.sim (it imports only ftcnet.errors).
"""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path
from typing import Any

from ftcnet.errors import ScenarioError

__all__ = [
    "MAX_KEY_PARTS",
    "MAX_NESTING",
    "MAX_OVERRIDE_CHARS",
    "MAX_SCENARIO_BYTES",
    "check_override",
    "check_toml_text",
    "loads_toml",
    "read_scenario_text",
]

#: Largest scenario file (bytes). The shipped ones are under 8 KiB; the scan of the
#: largest takes about 0.3 s.
MAX_SCENARIO_BYTES = 256 * 1024
#: Deepest nesting of arrays and inline tables in one value (the schema uses 2).
MAX_NESTING = 32
#: Most parts of one dotted key or table header (the schema uses 3).
MAX_KEY_PARTS = 32
#: Longest ``--set`` argument (characters).
MAX_OVERRIDE_CHARS = 64 * 1024


def _line_of(text: str, i: int) -> int:
    return text.count("\n", 0, i) + 1


#: The characters the scan stops at; everything else is skipped in one step.
_SPECIAL = re.compile(r"[#\"'\n\[\]{},.=]|[^\s#\"'\[\]{},.=]+")


def _string_end(text: str, i: int) -> int:
    """The index after the string starting at ``i``; -1 if it does not end."""
    c = text[i]
    triple = text.startswith(c * 3, i)
    quote = c * 3 if triple else c
    j = i + len(quote)
    while True:
        k = text.find(quote, j)
        if k < 0:
            return -1
        if not triple and "\n" in text[j:k]:
            return -1
        if c == '"':
            m = k - 1
            while m >= j and text[m] == "\\":
                m -= 1
            if (k - 1 - m) % 2:  # an escaped quote
                j = k + 1
                continue
        end = k + len(quote)
        if triple:  # up to two more quotes close the string's content
            while end < len(text) and text[end] == c and end < k + len(quote) + 2:
                end += 1
        return end


def check_toml_text(text: str, source: str) -> None:
    """Refuse ``text`` if it exceeds the nesting or key-depth limits.

    Parameters
    ----------
    text : str
        TOML text.
    source : str
        The name used in error messages (a file name, ``--set KEY``).

    Raises
    ------
    ScenarioError
        Brackets nested deeper than :data:`MAX_NESTING`, or a key with more than
        :data:`MAX_KEY_PARTS` parts.
    """
    stack: list[str] = []  # the open "[" and "{" of the current value
    mode = "line"  # line start, "key", "header" (a table header), "value", "rest"
    parts = 1
    i, n = 0, len(text)
    while i < n:
        m = _SPECIAL.search(text, i)
        if m is None:
            return
        i = m.start()
        c = text[i]
        if c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        if c == "\n":
            if not stack:
                mode = "line"
            i += 1
            continue
        if mode == "line":
            parts = 1
            if c == "[":
                mode = "header"
                i += 2 if text.startswith("[[", i) else 1
                continue
            mode = "key"
        if c in "\"'":
            i = _string_end(text, i)
            if i < 0:
                return  # an unterminated string: tomllib reports it
            continue
        if mode in ("key", "header"):
            if c == ".":
                parts += 1
                if parts > MAX_KEY_PARTS:
                    raise ScenarioError(
                        f"{source}: line {_line_of(text, i)}: a key of more than "
                        f"{MAX_KEY_PARTS} dotted parts (the scenario schema uses 3)"
                    )
            elif mode == "key" and c == "=":
                mode = "value"
            elif mode == "header" and c == "]":
                mode = "rest"
            elif mode == "key" and c == "}" and stack and stack[-1] == "{":
                stack.pop()  # an empty inline table
                mode = "value"
        elif mode == "value":
            if c in "[{":
                stack.append(c)
                if len(stack) > MAX_NESTING:
                    raise ScenarioError(
                        f"{source}: line {_line_of(text, i)}: arrays or inline tables "
                        f"nested more than {MAX_NESTING} deep (the scenario schema uses 2)"
                    )
                if c == "{":
                    mode, parts = "key", 1
            elif c in "]}":
                if stack:
                    stack.pop()
            elif c == "," and stack and stack[-1] == "{":
                mode, parts = "key", 1
        i = m.end() if m.end() > i else i + 1


def loads_toml(text: str, source: str) -> dict[str, Any]:
    """Check the limits of ``text``, then parse it with :mod:`tomllib`.

    Parameters
    ----------
    text : str
        The TOML text.
    source : str
        Where it came from, for the messages.

    Returns
    -------
    dict[str, Any]
        The parsed table.

    Raises
    ------
    ScenarioError
        Over a limit (:func:`check_toml_text`), or not valid TOML (an integer over
        Python's 4,300-digit conversion limit included).
    """
    check_toml_text(text, source)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    except ValueError as exc:  # int() of more than 4,300 digits
        raise ScenarioError(
            f"{source}: not valid TOML: an integer of more than "
            f"{sys.get_int_max_str_digits()} digits ({str(exc).split(':')[0]})"
        ) from None
    except RecursionError:  # unreachable below MAX_NESTING; kept as the last guard
        raise ScenarioError(f"{source}: not valid TOML: nested too deeply") from None


def read_scenario_text(path: Path, source: str) -> str:
    """The text of a scenario file, refused over :data:`MAX_SCENARIO_BYTES`.

    Parameters
    ----------
    path : Path
        The scenario file.
    source : str
        How to name it in the messages.

    Returns
    -------
    str
        The text.

    Raises
    ------
    ScenarioError
        Too large (checked before reading it whole), unreadable, not UTF-8.
    """
    try:
        with path.open("rb") as fh:
            raw = fh.read(MAX_SCENARIO_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(f"{source}: cannot read: {exc.strerror or exc}") from None
    if len(raw) > MAX_SCENARIO_BYTES:
        raise ScenarioError(
            f"{source}: a scenario file must be at most {MAX_SCENARIO_BYTES} bytes "
            f"(the shipped ones are under 8 KiB), got a larger file"
        )
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            f"{source}: not valid TOML: must be UTF-8 text, got byte "
            f"0x{exc.object[exc.start]:02x} at offset {exc.start}"
        ) from None


def check_override(text: str, parts: int) -> None:
    """Refuse a ``--set`` argument over :data:`MAX_OVERRIDE_CHARS` or with a key path
    of more than :data:`MAX_KEY_PARTS` parts.

    Parameters
    ----------
    text : str
        The whole ``--set`` argument.
    parts : int
        The number of parts of its key path.

    Raises
    ------
    ScenarioError
        Naming the limit.
    """
    if len(text) > MAX_OVERRIDE_CHARS:
        raise ScenarioError(
            f"--set {text[:40]!r}...: must be at most {MAX_OVERRIDE_CHARS} characters, "
            f"got {len(text)}"
        )
    if parts > MAX_KEY_PARTS:
        raise ScenarioError(
            f"--set {text[:40]!r}...: a key path of more than {MAX_KEY_PARTS} parts "
            f"(the scenario schema uses 3), got {parts}"
        )
