"""Fixtures of the rig tests: the driver plugin on the path, the rig's processes.

``plugin_path`` writes a distribution's metadata (``benchboard-1.0.dist-info`` with an
``entry_points.txt`` in the group ``ftcnet.drivers``) into a temporary folder; that
folder and ``tests/hil/plugin`` on ``sys.path`` / ``PYTHONPATH`` make the plugin
findable by name through :func:`importlib.metadata.entry_points`, in this process and in
the rig's child processes, in a fresh clone without installing anything.

``rig_proc`` starts ``ftcnet hil`` as a process and, whatever the test does, ends it
and every process the rig recorded in its work folder (``rig.json``), by pid.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from rigkit import PLUGIN_DIR, RigProc, child_env


@pytest.fixture(scope="session")
def plugin_path(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """A PYTHONPATH on which the ``benchboard`` driver plugin is an entry point."""
    root = tmp_path_factory.mktemp("plugin")
    info = root / "benchboard-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: benchboard\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[ftcnet.drivers]\nbenchboard = hil_benchboard:make_driver\n")
    path = os.pathsep.join([str(root), str(PLUGIN_DIR)])
    sys.path[:0] = [str(root), str(PLUGIN_DIR)]
    try:
        yield path
    finally:
        for p in (str(root), str(PLUGIN_DIR)):
            with contextlib.suppress(ValueError):
                sys.path.remove(p)


@pytest.fixture
def rig_proc(tmp_path: Path) -> Iterator[Any]:
    """``rig_proc(args, env=None, preexec_fn=None) -> RigProc``; every process is ended
    after the test."""
    made: list[RigProc] = []

    def start(args: list[str], env: dict[str, str] | None = None,
              preexec_fn: Any = None) -> RigProc:
        r = RigProc(args, tmp_path / f"work{len(made)}", env or child_env(), preexec_fn)
        made.append(r)
        return r

    try:
        yield start
    finally:
        for r in made:
            r.kill_all()
