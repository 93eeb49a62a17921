"""SecOC in the HIL rig's processes (docs/design.md §20).

Every process of the rig (the coordinator and each node) loads the scenario's key file
(``[bus.secoc] key_file`` or ``FTCNET_SECOC_KEY_FILE``), protects what it sends and
verifies what it consumes, exactly as the lockstep engine's endpoints do
(:class:`~ftcnet.fieldbus.secoc.SecureEndpoint`); the MAC is deterministic, so the rig
and the lockstep run see the same frames.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ftcnet.fieldbus.frame import Frame
from ftcnet.fieldbus.secoc import SEC_ID_OFFSET, SecOCReceiver, SecOCTransmitter

__all__ = ["FRESHNESS_DIR_ENV", "check_freshness_dir", "freshness_store", "secoc_for",
           "with_sec_ids"]


#: The environment variable naming the folder of the rig's freshness files (§20.6).
FRESHNESS_DIR_ENV = "FTCNET_SECOC_FRESHNESS_DIR"


def check_freshness_dir(scenario: Any = None) -> Path | None:
    """The folder ``FTCNET_SECOC_FRESHNESS_DIR`` names, checked; None when it is unset
    or empty, or when ``scenario`` is given and has no ``[bus.secoc]`` (nothing to
    keep).

    Parameters
    ----------
    scenario : Any
        The :class:`~ftcnet.sim.scenario.Scenario` about to run, or None.

    Returns
    -------
    Path | None
        The folder of the rig's freshness files.

    Raises
    ------
    ConfigurationError
        It names something that is not a folder.
    """
    import os

    from ftcnet.errors import ConfigurationError

    if scenario is not None and scenario.bus.secoc is None:
        return None
    folder = os.environ.get(FRESHNESS_DIR_ENV, "")
    if not folder:
        return None
    d = Path(folder)
    if not d.is_dir():
        raise ConfigurationError(f"{FRESHNESS_DIR_ENV}={folder!r}: not a folder (the "
                                 "rig's SecOC freshness files go there)")
    return d


def freshness_store(participant: str) -> Any:
    """The participant's :class:`~ftcnet.fieldbus.freshness.FreshnessStore` in the folder
    ``FTCNET_SECOC_FRESHNESS_DIR`` names (``<participant>.freshness.json``), or None
    when the variable is unset or empty.

    Parameters
    ----------
    participant : str
        ``"coordinator"`` or ``"node1"`` .. ``"nodeN"``.

    Returns
    -------
    FreshnessStore | None
        The store.

    Raises
    ------
    ConfigurationError
        The folder does not exist, or the participant's file is bad.
    """
    from ftcnet.fieldbus.freshness import FreshnessStore

    d = check_freshness_dir()
    return None if d is None else FreshnessStore(d / f"{participant}.freshness.json")


def secoc_for(
    scenario: Any, consumes: Iterable[int], participant: str | None = None,
) -> tuple[SecOCTransmitter | None, SecOCReceiver | None]:
    """The participant's SecOC sides, or ``(None, None)`` without ``[bus.secoc]``.

    With ``FTCNET_SECOC_FRESHNESS_DIR`` set and a ``participant`` named, both sides keep
    their freshness values in that participant's file across sessions
    (:func:`freshness_store`, docs/design.md §20.6).

    Parameters
    ----------
    scenario : Any
        The :class:`~ftcnet.sim.scenario.Scenario`.
    consumes : Iterable[int]
        The ids of the authentic PDUs the participant receives.
    participant : str | None
        ``"coordinator"`` or ``"node<N>"``: the freshness file's name.

    Returns
    -------
    tuple[SecOCTransmitter | None, SecOCReceiver | None]
        The transmitter and the receiver.

    Raises
    ------
    ConfigurationError
        The key file is missing or bad, or the freshness folder or file is.
    """
    if scenario.bus.secoc is None:
        return None, None
    from ftcnet.fieldbus.keys import KeyRing
    from ftcnet.fieldbus.secoc import SecOC
    from ftcnet.sim.attacks import key_path

    ring = KeyRing.resolve(key_path(scenario.bus.secoc.key_file))
    assert ring is not None
    secoc = SecOC(ring)
    store = None if participant is None else freshness_store(participant)
    return SecOCTransmitter(secoc, store), SecOCReceiver(
        secoc, consumes=consumes, expire_s=0.5 * float(scenario.period_s),
        # a transport may stamp frames with wall-clock receive times at any rig speed:
        # no bound of the counter's run by time here (SecOCReceiver.period_s)
        period_s=1e-9, store=store)


def with_sec_ids(ids: Iterable[int], on: bool) -> list[int]:
    """``ids`` and, when ``on``, the ids of their cryptographic PDUs.

    Parameters
    ----------
    ids : Iterable[int]
        Ids of authentic PDUs.
    on : bool
        Whether SecOC is on.

    Returns
    -------
    list[int]
        ``ids``, then ``id + SEC_ID_OFFSET`` of each when ``on``.
    """
    ids = list(ids)
    return ids + [i + SEC_ID_OFFSET for i in ids] if on else ids


def protected(tx: SecOCTransmitter | None, frame: Frame) -> tuple[Frame, ...]:
    """What to send for ``frame``: itself, and its cryptographic PDU under SecOC.

    Parameters
    ----------
    tx : SecOCTransmitter | None
        The participant's transmitter; None without SecOC.
    frame : Frame
        The authentic frame.

    Returns
    -------
    tuple[Frame, ...]
        The frames to send, in order.
    """
    return (frame,) if tx is None else tx.protect(frame)
