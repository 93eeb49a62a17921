"""``ftcnet keys generate FILE``: a new SecOC key file for a rig (docs/design.md §20).

Writes one random AES-128 key per DBC sender (COORD, ACT_1..ACT_3) from the operating
system's random source, mode 0600, and never overwrites an existing file. Name the file
in the rig's scenarios (``[bus.secoc] key_file = ...``) or in the environment
(``FTCNET_SECOC_KEY_FILE``); every process of the rig loads it.
"""

from __future__ import annotations

import argparse
from typing import Any

from ftcnet.cli.common import OneLineArgumentParser, Outcome, UsageError

#: The one-line help of the subcommand (``ftcnet --help``).
HELP = "SecOC key files (generate)"

__all__ = ["register"]


def register(subparsers: Any, parent: argparse.ArgumentParser) -> None:
    """Add the ``keys`` command with its ``generate`` subcommand.

    Parameters
    ----------
    subparsers : Any
        The ``add_subparsers()`` object of the ``ftcnet`` parser.
    parent : argparse.ArgumentParser
        The parser of the options every subcommand takes (:func:`ftcnet.cli.common.common_parent`).
    """
    p = subparsers.add_parser("keys", parents=[parent], help=HELP,
                              description="SecOC key files.")
    p.set_defaults(func=_no_action)
    sub = p.add_subparsers(dest="keys_command", metavar="ACTION",
                           parser_class=OneLineArgumentParser)
    g = sub.add_parser("generate", parents=[parent],
                       help="write a new key file with a random key per sender",
                       description=__doc__.split("\n\n")[1])
    g.add_argument("file", help="the key file to write (must not exist)")
    g.add_argument("--rig", default="ftcnet-rig", help="the rig's name (default ftcnet-rig)")
    g.set_defaults(func=_generate)


def _no_action(args: argparse.Namespace) -> Outcome:
    raise UsageError("an action is required: generate", prog="ftcnet keys")


def _generate(args: argparse.Namespace) -> Outcome:
    from ftcnet.fieldbus.keys import generate_key_file

    ring = generate_key_file(args.file, args.rig)
    return Outcome(
        text=f"wrote {args.file}: rig {ring.rig!r}, keys for {', '.join(ring.keys)} "
             f"(keep it secret; name it in [bus.secoc] key_file or FTCNET_SECOC_KEY_FILE)",
        data={"file": str(args.file), "rig": ring.rig, "senders": list(ring.keys)},
    )
