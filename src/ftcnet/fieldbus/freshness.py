"""SecOC freshness values kept across sessions (docs/design.md §20.6).

Without them a receiver takes any authentic frame as its sender's first: frames
recorded in an earlier session under the same keys could be replayed at the start of
the next, obeyed, and lock the genuine sender out. :class:`FreshnessStore` is the
non-volatile memory of AUTOSAR's freshness value manager for one participant of a rig:
a JSON file of the values it reserved as a sender (in blocks, written before a block's
first value goes out: a killed session skips at most a block, never reuses one) and of
the last one it accepted per id as a receiver (saved every ``save_every_s`` of frame
time and at the end). It is written atomically (:mod:`ftcnet.atomic`); a damaged file
is an error, never an empty state, since an empty state is the hole this closes.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from ftcnet.atomic import atomic_write
from ftcnet.errors import ConfigurationError
from ftcnet.fieldbus.secoc import FV_MAX as _FV_MAX

__all__ = ["FRESHNESS_VERSION", "FreshnessStore"]

#: The file format's version.
FRESHNESS_VERSION = 1
_MAX_BYTES = 1 << 20


def _table(doc: dict[str, object], key: str, path: Path) -> dict[int, int]:
    raw = doc.get(key, {})
    if not isinstance(raw, dict):
        raise ConfigurationError(f"freshness file {path}: {key!r} must be a table of id: "
                                 f"value, got {type(raw).__name__}")
    out: dict[int, int] = {}
    for k, v in raw.items():
        try:
            aid = int(k, 0) if isinstance(k, str) else -1
        except ValueError:
            aid = -1
        if not 0 <= aid <= 0x7FF:
            raise ConfigurationError(f"freshness file {path}: {key} id must be an 11-bit "
                                     f"CAN id, got {k!r}")
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= _FV_MAX:
            raise ConfigurationError(f"freshness file {path}: {key}[{k}] must be an "
                                     f"integer in [0, 2^32 - 1], got {v!r}")
        out[aid] = v
    return out


class FreshnessStore:
    """The freshness values of one participant, kept in a file across sessions.

    Parameters
    ----------
    path : str or os.PathLike
        The participant's file (created on the first write; its folder must exist).
    block : int
        Freshness values a sender reserves at a time, >= 1 (default 1024: a file write
        every ~10 s for a 100 Hz message).
    save_every_s : float
        The receiver's last accepted values are saved at most this often, s of frame
        time, > 0 (default 2.0).

    Attributes
    ----------
    tx : dict[int, int]
        Per id, the highest freshness value reserved (used or not) as a sender.
    rx : dict[int, int]
        Per id, the last freshness value accepted as a receiver (as saved).
    writes : int
        Files written in this session.

    Raises
    ------
    ConfigurationError
        The file exists but cannot be read, is larger than 1 MiB, or is not a
        freshness file of this version.
    """

    def __init__(self, path: str | Path, *, block: int = 1024,
                 save_every_s: float = 2.0) -> None:
        if isinstance(block, bool) or not isinstance(block, int) or block < 1:
            raise ConfigurationError(f"block must be an integer >= 1, got {block!r}")
        if not (isinstance(save_every_s, int | float) and not isinstance(save_every_s, bool)
                and math.isfinite(save_every_s) and save_every_s > 0):
            raise ConfigurationError(f"save_every_s must be a number > 0, got {save_every_s!r}")
        self.path = Path(path)
        self.block = block
        self.save_every_s = float(save_every_s)
        self.tx: dict[int, int] = {}
        self.rx: dict[int, int] = {}
        self.writes = 0
        self._t_saved = -math.inf
        if self.path.exists():
            self._load()

    def _load(self) -> None:
        p = self.path
        try:
            if p.stat().st_size > _MAX_BYTES:
                raise ConfigurationError(f"freshness file {p}: larger than 1 MiB")
            doc = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ConfigurationError(f"freshness file {p}: cannot be read ({exc})") from None
        if not isinstance(doc, dict) or doc.get("version") != FRESHNESS_VERSION:
            raise ConfigurationError(f"freshness file {p}: not a version-"
                                     f"{FRESHNESS_VERSION} freshness file")
        self.tx = _table(doc, "tx", p)
        self.rx = _table(doc, "rx", p)

    def save(self) -> None:
        """Write the file now (atomically)."""
        doc = {"version": FRESHNESS_VERSION,
               "tx": {f"0x{k:03X}": v for k, v in sorted(self.tx.items())},
               "rx": {f"0x{k:03X}": v for k, v in sorted(self.rx.items())}}
        with atomic_write(self.path) as fh:
            json.dump(doc, fh, indent=1)
            fh.write("\n")
        self.writes += 1

    def reserve(self, arbitration_id: int, fv: int) -> None:
        """Reserve the block of values from ``fv`` for a sender's id, and save.

        Parameters
        ----------
        arbitration_id : int
            The authentic PDU's id.
        fv : int
            The value about to be used (above the id's reservation).
        """
        self.tx[arbitration_id] = min(_FV_MAX, fv + self.block - 1)
        self.save()

    def accepted(self, last: dict[int, int], t_s: float) -> None:
        """Note a receiver's last accepted values; saved every ``save_every_s``.

        Parameters
        ----------
        last : dict[int, int]
            Per id, the last freshness value accepted.
        t_s : float
            The accepted frame's time, s.
        """
        if t_s - self._t_saved >= self.save_every_s:
            self._t_saved = t_s
            self.rx.update(last)
            self.save()

    def close(self, last: dict[int, int] | None = None) -> None:
        """Save the receiver's ``last`` values (if given) and the reservations.

        Parameters
        ----------
        last : dict[int, int] or None
            Per id, the last freshness value accepted by the participant's receiver.
        """
        if last:
            self.rx.update(last)
        self.save()
