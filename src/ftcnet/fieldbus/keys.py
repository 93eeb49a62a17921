"""SecOC key files: one 128-bit AES key per rig and per sender (docs/design.md §20.3).

A key file is TOML::

    rig = "crane-lab-1"        # the rig these keys belong to
    test_only = false          # true marks a key file that must never protect a real rig
    [keys]                     # one key per DBC sender, 32 hex digits (AES-128)
    COORD = "5f0c..."
    ACT_1 = "a3e1..."

A scenario names its file (``[bus.secoc] key_file``) or the environment does
(:data:`KEY_FILE_ENV`, which wins); ``ftcnet keys generate FILE`` writes a new one from
:func:`secrets.token_bytes`, readable by its owner only. A missing, unreadable or
malformed file is a :class:`~ftcnet.errors.ConfigurationError` naming the file.
"""

from __future__ import annotations

import os
import secrets
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ftcnet.errors import ConfigurationError

__all__ = ["DEFAULT_SENDERS", "KEY_FILE_ENV", "KeyRing", "generate_key_file"]

#: Environment variable naming a key file; it overrides the scenario's ``key_file``.
KEY_FILE_ENV = "FTCNET_SECOC_KEY_FILE"
#: The DBC's senders (``BU_``): the coordinator and the three smart actuators.
DEFAULT_SENDERS: tuple[str, ...] = ("COORD", "ACT_1", "ACT_2", "ACT_3")
_MAX_BYTES = 64 * 1024


@dataclass(frozen=True)
class KeyRing:
    """The keys of one rig, by sender.

    Attributes
    ----------
    rig : str
        Name of the rig the keys belong to.
    keys : Mapping[str, bytes]
        16-byte AES-128 key of each sender (DBC node name: ``COORD``, ``ACT_1``, ...).
    test_only : bool
        True for a key file published with the software (never for a real rig).
    source : str
        Where the keys came from (the file's path), for messages.
    """

    rig: str
    keys: Mapping[str, bytes] = field(repr=False)
    test_only: bool = False
    source: str = "<memory>"

    def key(self, sender: str) -> bytes:
        """The key of ``sender``; ConfigurationError if the file has none.

        Parameters
        ----------
        sender : str
            The sender's name in the DBC (``COORD``, ``ACT_1``...).

        Returns
        -------
        bytes
            The AES-128 key, 16 bytes.

        Raises
        ------
        ConfigurationError
            The key file has no key for ``sender``.
        """
        k = self.keys.get(sender)
        if k is None:
            raise ConfigurationError(
                f"key file {self.source}: keys.{sender} must be present (a sender of the "
                f"DBC), got keys for {sorted(self.keys)}"
            )
        return k

    @classmethod
    def load(cls, path: str | Path) -> KeyRing:
        """Read and check a key file.

        Parameters
        ----------
        path : str | Path
            The key file (TOML).

        Returns
        -------
        KeyRing
            The keys.

        Raises
        ------
        ConfigurationError
            Missing, unreadable, too large or malformed file, a key that is not 32 hex
            digits, or no ``rig``.
        """
        p = Path(path)
        src = str(p)
        try:
            with p.open("rb") as fh:
                raw = fh.read(_MAX_BYTES + 1)
        except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the name
            why = getattr(exc, "strerror", None) or str(exc)
            raise ConfigurationError(
                f"key file {src[:200]}: must be a readable file, got {why}") from None
        if len(raw) > _MAX_BYTES:
            raise ConfigurationError(f"key file {src}: must be at most {_MAX_BYTES} bytes")
        try:
            data = tomllib.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise ConfigurationError(f"key file {src}: must be UTF-8 TOML, got {exc}") from None
        return cls.from_mapping(data, src)

    @classmethod
    def from_mapping(cls, data: Mapping[str, object], source: str = "<memory>") -> KeyRing:
        """Check a parsed key table (the layout of the module's docstring).

        Parameters
        ----------
        data : Mapping[str, object]
            The parsed TOML: ``rig``, optionally ``test_only``, and the ``[keys]`` table.
        source : str, optional
            Where it came from, for the messages (default ``"<memory>"``).

        Returns
        -------
        KeyRing
            The keys.

        Raises
        ------
        ConfigurationError
            No ``rig`` string, a ``test_only`` not a bool, no ``[keys]`` table, another
            key, or a key that is not 32 hex digits.
        """
        rig = data.get("rig")
        if not isinstance(rig, str) or not rig:
            raise ConfigurationError(f"key file {source}: rig must be a non-empty string, "
                                     f"got {rig!r}")
        test_only = data.get("test_only", False)
        if not isinstance(test_only, bool):
            raise ConfigurationError(f"key file {source}: test_only must be true or false, "
                                     f"got {test_only!r}")
        table = data.get("keys")
        if not isinstance(table, Mapping) or not table:
            raise ConfigurationError(f"key file {source}: [keys] must be a table of "
                                     f"sender = \"32 hex digits\", got {type(table).__name__}")
        unknown = set(data) - {"rig", "test_only", "keys"}
        if unknown:
            raise ConfigurationError(f"key file {source}: keys must be rig, test_only and "
                                     f"[keys], got also {sorted(unknown)}")
        keys: dict[str, bytes] = {}
        for name, value in table.items():
            try:
                if not isinstance(value, str) or len(value) != 32:
                    raise ValueError
                key = bytes.fromhex(value)
            except ValueError:
                raise ConfigurationError(
                    f"key file {source}: keys.{name} must be 32 hex digits (an AES-128 "
                    f"key), got {value!r:.40}") from None
            keys[str(name)] = key
        return cls(rig=rig, keys=keys, test_only=test_only, source=source)

    @classmethod
    def resolve(cls, key_file: str | Path | None) -> KeyRing | None:
        """The key ring of :data:`KEY_FILE_ENV` if set, else of ``key_file``, else None.

        Parameters
        ----------
        key_file : str | Path | None
            The key file given on the command line, or None.

        Returns
        -------
        KeyRing | None
            The keys, or None when neither names a file.

        Raises
        ------
        ConfigurationError
            As :meth:`load`.
        """
        env = os.environ.get(KEY_FILE_ENV)
        if env:
            return cls.load(env)
        return None if key_file is None else cls.load(key_file)


def generate_key_file(
    path: str | Path, rig: str, senders: Iterable[str] = DEFAULT_SENDERS, *,
    test_only: bool = False, overwrite: bool = False,
) -> KeyRing:
    """Write a new key file with a fresh random key per sender, mode 0600.

    Parameters
    ----------
    path : str | Path
        The file to write; an existing file is kept unless ``overwrite``.
    rig : str
        The rig's name.
    senders : Iterable[str]
        The senders to make keys for (the DBC's nodes by default).
    test_only : bool
        Mark the file as a published test key file.
    overwrite : bool
        Replace an existing file.

    Returns
    -------
    KeyRing
        The keys written.
    """
    p = Path(path)
    if not rig:
        raise ConfigurationError("rig must be a non-empty name, got ''")
    if p.exists() and not overwrite:
        raise ConfigurationError(f"key file {p}: must not exist (never overwrite keys "
                                 f"silently), got an existing file")
    keys = {s: secrets.token_bytes(16) for s in senders}
    lines = [
        "# ftcnet SecOC key file (docs/design.md section 20): one AES-128 key per sender.",
        "# Keep it secret; every process of the rig loads it.",
        f"rig = {rig!r}".replace("'", '"'),
        f"test_only = {'true' if test_only else 'false'}",
        "[keys]",
        *(f'{s} = "{k.hex()}"' for s, k in keys.items()),
        "",
    ]
    try:
        fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write("\n".join(lines))
    except OSError as exc:
        raise ConfigurationError(f"key file {p}: must be writable, got {exc.strerror or exc}"
                                 ) from None
    return KeyRing(rig=rig, keys=keys, test_only=test_only, source=str(p))
