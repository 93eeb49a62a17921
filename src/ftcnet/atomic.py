"""Atomic file and folder writes: a temporary sibling, then a rename (docs/design.md §12).

Every file ftcnet writes goes through this module. :func:`atomic_write` opens a
temporary file next to the target and renames it over the target when the body
succeeds (text or binary); :func:`atomic_path` yields the temporary *path* for writers
that open the file themselves (pyarrow, matplotlib, python-can); :func:`atomic_folder`
yields a temporary sibling *folder* and, on success, moves the previous folder aside
and renames the new one into place, so the target holds the whole old run or the whole
new one. The temporary names start with a dot and end in ``.part`` (files) or contain
``.part-`` (folders); on failure they are removed and the target is left as it was.
:func:`remove_stale_parts` removes a killed writer's temporaries, told from a live
writer's by an ``flock`` (docs/design.md §19.4). This module is layer 1 (it imports
nothing of ftcnet but the exception tree).
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

from ftcnet.errors import ParameterError

try:
    import fcntl
except ImportError:  # not POSIX: no locks, stale temporaries are left in place
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "atomic_folder",
    "atomic_path",
    "atomic_with",
    "atomic_write",
    "remove_stale_parts",
]

#: tempfile's random part of a name: 8 characters of this alphabet
_RANDOM = "[a-z0-9_]{8}"


def _try_lock(fd: int, *, wait: bool = False) -> bool:
    """Take the exclusive flock of ``fd``; False if another process holds it."""
    if fcntl is None:
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
    except BlockingIOError:
        return False
    return True


def _same_file(fd: int, path: Path) -> bool:
    try:
        a, b = os.fstat(fd), os.stat(path, follow_symlinks=False)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def _stale(lock_path: Path) -> int | None:
    """An fd holding the lock of ``lock_path`` if its writer is gone, else None."""
    try:
        fd = os.open(lock_path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError:  # gone meanwhile (renamed into place, or cleaned by another)
        return None
    if _try_lock(fd) and _same_file(fd, lock_path):
        return fd
    os.close(fd)
    return None


def remove_stale_parts(path: str | os.PathLike[str]) -> list[Path]:
    """Remove the temporaries of ``path`` that writers which died left behind.

    A temporary is stale when its lock is free (its writer exited without renaming
    or removing it); those of live writers are kept. A folder temporary without its
    ``.lock`` sibling (a writer between creating the two) is kept too.

    Parameters
    ----------
    path : str or os.PathLike
        The final file or folder name whose temporaries to look for.

    Returns
    -------
    list[Path]
        The temporaries removed.
    """
    target = Path(path)
    parent = target.parent
    if fcntl is None:
        return []
    name = re.escape(target.name)
    file_re = re.compile(rf"\.{name}\.{_RANDOM}\.part.*", re.DOTALL)
    dir_re = re.compile(rf"\.{name}\.part-{_RANDOM}")
    lock_re = re.compile(rf"\.{name}\.part-{_RANDOM}\.lock")
    removed: list[Path] = []
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return []
    for entry in entries:
        p = Path(entry.path)
        if file_re.fullmatch(entry.name) and entry.is_file(follow_symlinks=False):
            fd = _stale(p)
            if fd is not None:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(p)
                    removed.append(p)
                os.close(fd)
        elif lock_re.fullmatch(entry.name) and entry.is_file(follow_symlinks=False):
            fd = _stale(p)
            if fd is not None:
                folder = p.with_name(p.name[: -len(".lock")])
                if folder.is_dir() and not folder.is_symlink():
                    shutil.rmtree(folder, ignore_errors=True)
                    removed.append(folder)
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(p)
                os.close(fd)
        elif dir_re.fullmatch(entry.name):
            continue  # handled through its .lock sibling
    return removed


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

    Parameters
    ----------
    path : str | os.PathLike[str]
        The file to write.
    suffix : str
        Appended to the temporary name.

    Yields
    ------
    Path
        The temporary path to write.
    """
    target = Path(path)
    remove_stale_parts(target)
    while True:
        fd, tmp_name = tempfile.mkstemp(
            prefix=f".{target.name}.", suffix=f".part{suffix}", dir=target.parent
        )
        tmp = Path(tmp_name)
        # the lock that marks this temporary as in use; a cleaner that took the
        # unlocked file in the instant before it removed it: take a new one
        _try_lock(fd, wait=True)
        if _same_file(fd, tmp):
            break
        os.close(fd)
    try:
        os.chmod(tmp, _umask_mode())
        yield tmp
        _fsync_file(tmp)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_write(
    path: str | os.PathLike[str], mode: str = "w", *, newline: str | None = None
) -> Iterator[IO[Any]]:
    """Open a temporary file next to ``path``; rename it over ``path`` on success.

    ``mode`` is ``"w"`` (UTF-8 text) or ``"wb"``. If the body raises, the temporary
    file is removed and ``path`` is left as it was: never half-written.

    Parameters
    ----------
    path : str | os.PathLike[str]
        The file to write.
    mode : str
        ``"w"`` or ``"wb"``.
    newline : str | None
        As :func:`open`'s (text mode only).

    Yields
    ------
    IO[Any]
        The open temporary file.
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
    """Call ``writer(tmp_path)``, then rename ``tmp_path`` over ``path``.

    Parameters
    ----------
    path : str | os.PathLike[str]
        The file to write.
    writer : Callable[[Path], object]
        Writes the file at the path it is given (a library's own writer).
    """
    with atomic_path(path) as tmp:
        writer(tmp)


@contextlib.contextmanager
def atomic_folder(
    path: str | os.PathLike[str], *, replace: Callable[[Path], bool] | None = None
) -> Iterator[Path]:
    """Yield an empty temporary folder next to ``path``; move it into place on success.

    Parameters
    ----------
    path : str | os.PathLike[str]
        The final folder. Its parent must exist.
    replace : Callable[[Path], bool] | None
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
    remove_stale_parts(target)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.part-", dir=target.parent))
    lock = tmp.with_name(tmp.name + ".lock")  # held while the folder is being written
    try:
        lock_fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except BaseException:
        tmp.rmdir()
        raise
    _try_lock(lock_fd, wait=True)
    try:
        yield from _fill_folder(target, tmp, replace)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(lock)
        os.close(lock_fd)


def _fill_folder(
    target: Path, tmp: Path, replace: Callable[[Path], bool] | None
) -> Iterator[Path]:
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
