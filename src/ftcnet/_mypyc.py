"""What the compiled build (mypyc) reads from the source, usable without mypy installed.

``mypyc_attr`` is ``mypy_extensions.mypyc_attr`` when mypy_extensions is installed
(mypyc reads the decorator when it compiles; at run time it does nothing), else a
decorator that does nothing: the pure package does not need mypy_extensions. This
module is never compiled.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["mypyc_attr"]

try:
    from mypy_extensions import mypyc_attr
except ImportError:  # pragma: no cover - the pure package without mypy installed

    def mypyc_attr(*_attrs: str, **_kwattrs: object) -> Callable[[Any], Any]:  # type: ignore[misc]
        """Do nothing: the class (or function) as it is."""
        return lambda x: x
