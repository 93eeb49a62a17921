"""Atomic file and folder writes: a temporary sibling, then a rename (docs/design.md §12).

Every file ftcnet writes goes through this module, so that an interrupted run never
leaves a half-written file, or a results folder mixing two runs, under a final name.

- :func:`atomic_write` opens a temporary file next to the target and renames it over
  the target when the body succeeds (text or binary).
- :func:`atomic_path` yields the temporary *path* for writers that open the file
  themselves (pyarrow, matplotlib, python-can), and renames it the same way.
- :func:`atomic_folder` yields a temporary sibling *folder*; on success the previous
  folder (if any) is moved aside and the new one renamed into place, so the target
  holds either the whole old run or the whole new one.

The temporary names start with a dot and end in ``.part`` (files) or contain
``.part-`` (folders). On failure they are removed and the target is left as it was.
This module is layer 1 (it imports nothing of ftcnet but the exception tree).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

from ftcnet.errors import ParameterError

__all__ = ["atomic_folder", "atomic_path", "atomic_with", "atomic_write"]


def _umask_mode(base: int = 0o666) -> int:
    """The mode a new file gets under the current umask (mkstemp makes it 0600)."""
    mask = os.umask(0)
    os.umask(mask)
    return base & ~mask


def _fsync_file(path: Path) -> None:
    with open(path, "rb") as fh:
        os.fsync(fh.fileno())


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], *, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it over ``path`` on success.

    The body writes the file at the yielded path (by any means). If the body raises,
    or the process is interrupted, the temporary file is removed and ``path`` is left
    as it was. ``suffix`` is appended to the temporary name (for writers that pick
    the format by suffix, such as python-can's ``.blf``/``.asc``).
    """
    target = Path(path)
    fd, tmp_name = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=f".part{suffix}", dir=target.parent
    )
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        os.chmod(tmp, _umask_mode())
        yield tmp
        _fsync_file(tmp)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_write(
    path: str | os.PathLike[str], mode: str = "w", *, newline: str | None = None
) -> Iterator[IO[Any]]:
    """Open a temporary file next to ``path``; rename it over ``path`` on success.

    ``mode`` is ``"w"`` (UTF-8 text) or ``"wb"``. If the body raises, the temporary
    file is removed and ``path`` is left as it was: never half-written.
    """
    if mode not in ("w", "wb"):
        raise ParameterError(f"mode must be 'w' or 'wb', got {mode!r}")
    with atomic_path(path) as tmp:
        if mode == "w":
            fh: IO[Any] = open(tmp, "w", encoding="utf-8", newline=newline)
        else:
            fh = open(tmp, "wb")
        with fh:
            yield fh
            fh.flush()


def atomic_with(path: str | os.PathLike[str], writer: Callable[[Path], object]) -> None:
    """Call ``writer(tmp_path)``, then rename ``tmp_path`` over ``path``."""
    with atomic_path(path) as tmp:
        writer(tmp)


@contextlib.contextmanager
def atomic_folder(
    path: str | os.PathLike[str], *, replace: Callable[[Path], bool] | None = None
) -> Iterator[Path]:
    """Yield an empty temporary folder next to ``path``; move it into place on success.

    Parameters
    ----------
    path:
        The final folder. Its parent must exist.
    replace:
        Called with ``path`` when it already exists as a non-empty folder; return True
        to let the new folder replace it (the old one is deleted after the swap),
        False to refuse (:class:`FileExistsError`). Default: refuse. An existing empty
        folder is always replaced; an existing non-folder always refused.

    Raises
    ------
    FileExistsError
        ``path`` exists and may not be replaced.
    OSError
        The temporary folder cannot be created or renamed (read-only parent, ...).

    On failure the temporary folder is removed and ``path`` is untouched. The swap of
    an existing folder is two renames (old aside, new in): an interruption between
    them leaves the old run under ``.NAME.old-XXXX`` and no folder at ``path``, never
    a mixture.
    """
    target = Path(path)
    if target.exists() or target.is_symlink():
        if not target.is_dir() or target.is_symlink():
            raise FileExistsError(17, "exists and is not a folder", str(target))
        if any(target.iterdir()) and not (replace is not None and replace(target)):
            raise FileExistsError(17, "exists and is not empty", str(target))
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.part-", dir=target.parent))
    try:
        os.chmod(tmp, _umask_mode(0o777))
        yield tmp
        old: Path | None = None
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
            os.replace(target, old / target.name)
        try:
            os.replace(tmp, target)
        except BaseException:
            if old is not None:  # put the previous run back
                os.replace(old / target.name, target)
                old.rmdir()
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
