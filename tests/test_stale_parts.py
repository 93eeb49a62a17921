"""Stale temporaries are removed on the next write; a live writer's are kept.

A real writer process enters :func:`atomic_folder` (or :func:`atomic_path`), writes a
file, reports ready and waits; the test SIGKILLs it, so no cleanup of its own runs,
and the next write of the same target in this process must remove what it left. A
writer that is still alive keeps its temporary (its lock is held). The waits are for
the other process's I/O (a line on a pipe), never a sleep.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from ftcnet.atomic import atomic_folder, atomic_path, atomic_write, remove_stale_parts

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="flock and SIGKILL")

_WRITER = r"""
import sys
from pathlib import Path
from ftcnet.atomic import atomic_folder, atomic_path
target, kind = Path(sys.argv[1]), sys.argv[2]
ctx = atomic_folder(target) if kind == "folder" else atomic_path(target, suffix=".asc")
with ctx as tmp:
    if kind == "folder":
        (tmp / "table.csv").write_text("half a run\n")
    else:
        tmp.write_text("half a log\n")
    print(tmp, flush=True)
    sys.stdin.readline()  # killed here, or told to finish
print("done", flush=True)
"""


def _start(target, kind):
    proc = subprocess.Popen([sys.executable, "-c", _WRITER, str(target), kind],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    tmp = proc.stdout.readline().strip()
    assert tmp, "writer did not start"
    return proc, tmp


def _parts(folder, name):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(f".{name}."))


@pytest.mark.parametrize("kind", ["folder", "file"])
def test_killed_writer_leaves_a_part_that_the_next_write_removes(tmp_path, kind):
    target = tmp_path / ("results" if kind == "folder" else "can.asc")
    proc, tmp = _start(target, kind)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(10)
    left = _parts(tmp_path, target.name)
    assert os.path.basename(tmp) in left  # what the SIGKILL left behind
    if kind == "folder":
        with atomic_folder(target) as new:
            (new / "table.csv").write_text("the whole run\n")
        assert (target / "table.csv").read_text() == "the whole run\n"
    else:
        with atomic_write(target) as fh:
            fh.write("a whole log\n")
        assert target.read_text() == "a whole log\n"
    assert _parts(tmp_path, target.name) == []
    assert not target.with_name(target.name + ".lock").exists()


@pytest.mark.parametrize("kind", ["folder", "file"])
def test_live_writer_keeps_its_part(tmp_path, kind):
    target = tmp_path / ("results" if kind == "folder" else "can.asc")
    proc, tmp = _start(target, kind)
    try:
        assert remove_stale_parts(target) == []
        if kind == "file":  # another writer of the same file meanwhile
            with atomic_path(target, suffix=".asc") as mine:
                mine.write_text("other\n")
        assert os.path.exists(tmp)  # the live writer's temporary survived
        assert proc.stdin is not None and proc.stdout is not None
        proc.stdin.write("finish\n")
        proc.stdin.flush()
        assert proc.stdout.readline().strip() == "done"
        assert proc.wait(10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    assert _parts(tmp_path, target.name) == []  # it renamed its own into place
    if kind == "folder":
        assert (target / "table.csv").read_text() == "half a run\n"


def test_other_targets_are_not_touched(tmp_path):
    proc, tmp = _start(tmp_path / "a", "folder")
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(10)
    (tmp_path / ".ab.part-zzzzzzzz").mkdir()  # another target's, and no lock
    assert remove_stale_parts(tmp_path / "b") == []
    assert remove_stale_parts(tmp_path / "ab") == []  # no .lock: kept
    assert [p.name for p in remove_stale_parts(tmp_path / "a")] == [os.path.basename(tmp)]
    assert (tmp_path / ".ab.part-zzzzzzzz").is_dir()
