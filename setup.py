"""The compiled modules of ftcnet's opt-in compiled build; everything else is pyproject.toml.

Only ``FTCNET_COMPILE=1`` adds extension modules (build_backend/ftcnet_build.py says
why and how); without it this is a plain ``setup()``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from setuptools import setup

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT / "build_backend"))

from ftcnet_build import HOT_PATH, MYPY_OPTIONS, REQUIRES_ONLY, compile_requested  # noqa: E402


def _ext_modules() -> list[object]:
    if not compile_requested() or os.environ.get(REQUIRES_ONLY):
        return []
    from mypyc.build import mypycify

    # paths relative to the project root, so mypyc names the modules ftcnet.* (src layout)
    return list(mypycify([*MYPY_OPTIONS, *(f"src/ftcnet/{m}" for m in HOT_PATH)]))


setup(ext_modules=_ext_modules())
