"""The ``--out`` folder of a command, checked before any work is done.

``run`` and ``reproduce`` write their folder as one unit (a temporary sibling, then a
rename: :func:`ftcnet.atomic.atomic_folder`), replacing only an empty folder or one
they wrote before. :func:`check_out_folder` applies the same rule at the start, so that
``--out`` naming a file, or a folder of the user's other files, fails at once with
exit 2 instead of after the whole computation.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from ftcnet.errors import InputError

__all__ = ["check_out_folder"]


def check_out_folder(out: str, replaceable: Callable[[Path], bool], what: str) -> None:
    """Raise :class:`InputError` if ``out`` cannot take the command's folder.

    Parameters
    ----------
    out : str
        The ``--out`` value.
    replaceable : callable
        True for an existing folder the command may replace whole (one it wrote).
    what : str
        What the folder is, for the message (``"results folder"``).

    Raises
    ------
    InputError
        ``out`` is a file, a non-empty folder that ``replaceable`` refuses, or lies
        under a file or a folder that cannot be written.
    """
    p = Path(out)
    if p.is_symlink() or (p.exists() and not p.is_dir()):
        raise InputError(f"--out {out}: exists and is not a folder (the {what} is a folder)")
    if p.is_dir():
        try:
            entries = [e.name for e in p.iterdir()]
        except OSError as exc:
            raise InputError(f"--out {out}: cannot be read: {exc.strerror or exc}") from None
        if entries and not replaceable(p):
            raise InputError(
                f"--out {out}: is a folder of other files (only an empty folder or an earlier "
                f"{what} is replaced; {len(entries)} entries, e.g. {sorted(entries)[0]!r})"
            )
    # the nearest existing ancestor must be a writable folder
    parent = p.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(f"--out {out}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"--out {out}: {parent} is not writable")
