"""``ftcnet log decode FILE``: the decoded signals of a BLF, ASC or MF4 CAN log.

Prints one line per frame (time, message, signals, enum names for enumerated
signals) and the frames the codec rejects with the reason; ``--trace OUT.parquet``
(or ``.csv``) also writes the decoded trace, one row per signal.

Damage is reported, never passed over: lines the reader could not parse, a file that
ends mid-record, frames the codec rejects (unknown id, length, range, E2E CRC) and
frames whose E2E alive counter repeats or skips are listed and counted (``damage``
in the JSON) with one warning line on stderr; under ``--strict`` the command exits
with 2 instead (and writes no trace). A BLF whose object structure is damaged is an
error (exit 2) either way.
"""

from __future__ import annotations

import argparse
import math
from enum import IntEnum
from typing import Any

from ftcnet.cli.common import OneLineArgumentParser, Outcome, UsageError

#: The one-line help of the subcommand (``ftcnet --help``).
HELP = "CAN log tools (decode)"

__all__ = ["register"]


def register(subparsers: Any, parent: argparse.ArgumentParser) -> None:
    """Add the ``log`` command with its ``decode`` subcommand.

    Parameters
    ----------
    subparsers : Any
        The ``add_subparsers()`` object of the ``ftcnet`` parser.
    parent : argparse.ArgumentParser
        The parser of the options every subcommand takes (:func:`ftcnet.cli.common.common_parent`).
    """
    p = subparsers.add_parser("log", parents=[parent], help=HELP,
                              description="CAN log tools.")
    p.set_defaults(func=_no_action)
    sub = p.add_subparsers(dest="log_command", metavar="ACTION",
                           parser_class=OneLineArgumentParser)
    d = sub.add_parser("decode", parents=[parent], help="print the decoded signals of a log",
                       description="Decode a BLF, ASC or MF4 CAN log with the ftcnet DBC.")
    d.add_argument("file", metavar="FILE", help="a .blf, .asc or .mf4 log")
    d.add_argument("--message", action="append", default=[], metavar="NAME",
                   help="only this message (base name STATUS or DBC name STATUS_1); repeatable")
    d.add_argument("--limit", type=int, default=None, metavar="N",
                   help="print at most N frames (the counts still cover the whole log)")
    d.add_argument("--trace", default=None, metavar="OUT",
                   help="also write the decoded trace to OUT (.parquet or .csv)")
    d.add_argument("--key-file", default=None, metavar="KEYS",
                   help="SecOC key file: verify every MAC and freshness value (default: "
                        "$FTCNET_SECOC_KEY_FILE; without keys the MACs are not checked)")
    d.add_argument("--strict", action="store_true",
                   help="exit with 2 if the log is damaged (unparsed lines, cut short, "
                        "rejected frames, E2E failures) instead of warning")
    d.set_defaults(func=_decode)


def _no_action(args: argparse.Namespace) -> Outcome:
    raise UsageError("an action is required: decode", prog="ftcnet log")


def _decimals(scale: float) -> int:
    return max(0, -math.floor(math.log10(abs(scale)) + 1e-9)) if scale else 0


def _decode(args: argparse.Namespace) -> Outcome:
    from ftcnet.checks import require_int_in_range
    from ftcnet.fieldbus.canlog import (
        decode_frames,
        e2e_faults,
        read_log_report,
        write_decoded_trace,
    )
    from ftcnet.fieldbus.codec import Codec

    limit = None if args.limit is None else require_int_in_range(
        "--limit", args.limit, 0, 1 << 62)
    codec = Codec()
    read = read_log_report(args.file)
    frames, damage = read.frames, read.damage
    if not frames:  # exit 0 (an empty log is valid), but do not pass silently
        import sys

        sys.stderr.write(
            f"ftcnet log decode: warning: {args.file}: no CAN frames "
            "(an empty log, or not a CAN log)\n"
        )
    decoded, rejected = decode_frames(frames, codec)
    counter_faults = e2e_faults([f for f, _, _ in decoded], codec)
    mac_faults, mac_checked = _secoc_faults(frames, codec, args.key_file)
    wanted = set(args.message)
    known = {s.base for s in codec.specs} | {s.name for s in codec.specs}
    unknown = sorted(wanted - known)
    if unknown:
        from ftcnet.errors import ParameterError

        raise ParameterError(f"--message must name messages of the DBC, got {unknown}")
    lines: list[str] = []
    out_rows: list[dict[str, Any]] = []
    shown = 0
    for f, name, sig in decoded:
        spec = codec.spec_by_id(f.arbitration_id)
        if wanted and name not in wanted and spec.base not in wanted:
            continue
        if limit is not None and shown >= limit:
            break
        shown += 1
        parts = []
        values: dict[str, Any] = {}
        for s in spec.signals:
            v = sig[s.name]
            if isinstance(v, IntEnum):
                parts.append(f"{s.name}={v.name}")
                values[s.name] = v.name
            elif s.integer:
                parts.append(f"{s.name}={int(v)}")
                values[s.name] = int(v)
            else:
                n = _decimals(s.scale)
                parts.append(f"{s.name}={v:.{n}f}")
                values[s.name] = round(float(v), n)
        lines.append(f"{f.timestamp:12.6f}  {name:<12} " + " ".join(parts))
        out_rows.append({"t_s": f.timestamp, "arbitration_id": f.arbitration_id,
                         "message": name, "signals": values})
    for f, reason in rejected:
        lines.append(f"{f.timestamp:12.6f}  0x{f.arbitration_id:03X} rejected: {reason}")
    for f, reason in counter_faults:
        lines.append(f"{f.timestamp:12.6f}  0x{f.arbitration_id:03X} E2E: {reason}")
    for ev in mac_faults:
        lines.append(f"{ev.t_s:12.6f}  0x{ev.arbitration_id:03X} SecOC: {ev.reason}")
    if not mac_checked and any(f.arbitration_id in _sec_ids() for f in frames):
        lines.append("SecOC PDUs present, MACs not verified (no --key-file)")
    for number, why in damage.examples:
        lines.append(f"line {number}: unparsed: {why}")
    if damage.unparsed > len(damage.examples):
        lines.append(f"... {damage.unparsed - len(damage.examples)} more unparsed lines")
    if damage.truncated is not None:
        lines.append(f"ends mid-record: {damage.truncated}")
    problems = []
    if damage.unparsed:
        problems.append(f"{damage.unparsed} unparsed line(s)")
    if damage.truncated is not None:
        problems.append(f"ends mid-record ({damage.truncated})")
    if damage.out_of_order:
        problems.append(f"{damage.out_of_order} frame(s) stamped before the frame before them")
    if rejected:
        problems.append(f"{len(rejected)} frame(s) rejected by the codec")
    if counter_faults:
        problems.append(f"{len(counter_faults)} frame(s) fail the E2E counter check")
    if mac_faults:
        problems.append(f"{len(mac_faults)} frame(s) fail the SecOC MAC/freshness check")
    damaged = bool(problems)
    n_rows = None
    if args.trace and not (damaged and args.strict):
        n_rows = write_decoded_trace(frames, args.trace, codec)
    summary = (
        f"{args.file}: {len(frames)} frames, {len(decoded)} decoded, {len(rejected)} rejected"
        + ("" if not damaged else "; DAMAGED: " + "; ".join(problems))
        + (f"; {n_rows} trace rows written to {args.trace}" if n_rows is not None else "")
    )
    data = {
        "file": str(args.file), "frames": len(frames), "decoded": len(decoded),
        "rejected": [{"t_s": f.timestamp, "arbitration_id": f.arbitration_id,
                      "data": f.data.hex(), "reason": r} for f, r in rejected],
        "shown": out_rows, "trace": args.trace, "trace_rows": n_rows,
        "damage": {
            "clean": not damaged,
            "unparsed_lines": damage.unparsed,
            "unparsed": [{"line": n, "reason": why} for n, why in damage.examples],
            "truncated": damage.truncated,
            "out_of_order": damage.out_of_order,
            "rejected_frames": len(rejected),
            "e2e_failures": len(counter_faults),
            "e2e": [{"t_s": f.timestamp, "arbitration_id": f.arbitration_id,
                     "data": f.data.hex(), "reason": r} for f, r in counter_faults],
            "secoc_checked": mac_checked,
            "mac_failures": len(mac_faults),
            "secoc": [{"t_s": e.t_s, "arbitration_id": e.arbitration_id, "reason": e.reason}
                      for e in mac_faults],
        },
        "warnings": [] if not damaged else [f"{args.file}: damaged log: " + "; ".join(problems)],
    }
    exit_code = 0
    if damaged:
        import sys

        kind = "error" if args.strict else "warning"
        sys.stderr.write(f"ftcnet log decode: {kind}: {args.file}: damaged log: "
                         + "; ".join(problems) + "\n")
        exit_code = 2 if args.strict else 0
    return Outcome(text="\n".join([*lines, summary]), data=data, exit_code=exit_code)


def _sec_ids() -> frozenset[int]:
    from ftcnet.fieldbus.database import message_specs

    return frozenset(s.arbitration_id for s in message_specs() if s.base.startswith("SEC"))


def _secoc_faults(frames: list[Any], codec: Any, key_file: str | None) -> tuple[list[Any], bool]:
    """The SecOC rejections of a log (docs/design.md §20), and whether keys were given."""
    from ftcnet.fieldbus.keys import KeyRing
    from ftcnet.fieldbus.secoc import SecOC, SecOCReceiver

    ring = KeyRing.load(key_file) if key_file else KeyRing.resolve(None)
    if ring is None:
        return [], False
    rx = SecOCReceiver(SecOC(ring, codec.specs), max_events=1 << 62)
    for f in frames:
        rx.receive(f)
    rx.flush()
    return list(rx.events), True
