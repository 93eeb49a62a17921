"""``ftcnet validate SCENARIO [--set key.path=value ...]``: check a scenario file.

Exit 0 and a summary if the file is valid; exit 2 with one line naming the file, the
key and the rule otherwise.
"""

from __future__ import annotations

import argparse
from typing import Any

from ftcnet.cli.common import Outcome

#: The one-line help of the subcommand (``ftcnet --help``).
HELP = "check a scenario file"

__all__ = ["add_set_option", "register"]


def add_set_option(parser: argparse.ArgumentParser) -> None:
    """Add the repeatable ``--set key.path=value`` option.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
        help="override a scenario field (TOML value), e.g. coordinator.delta_mm=30; repeatable",
    )


def register(subparsers: Any, parent: argparse.ArgumentParser) -> None:
    """Add the ``validate`` subcommand.

    Parameters
    ----------
    subparsers : Any
        The ``add_subparsers()`` object of the ``ftcnet`` parser.
    parent : argparse.ArgumentParser
        The parser of the options every subcommand takes (:func:`ftcnet.cli.common.common_parent`).
    """
    p = subparsers.add_parser(
        "validate", parents=[parent], help=HELP,
        description="Validate a scenario TOML file (unknown keys are errors).",
    )
    p.add_argument("scenario", help="scenario file, or the name of a shipped scenario")
    add_set_option(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> Outcome:
    from ftcnet.sim.scenario import load_scenario
    from ftcnet.sim.wiring import check_fault_overlaps

    s = load_scenario(args.scenario, args.overrides)
    check_fault_overlaps(s, args.scenario)  # the crane's rule: what run would refuse
    faults = [
        {"kind": f.kind, "actuator": f.actuator, "onset_s": f.onset_s, "end_s": f.end_s}
        for f in s.faults
    ]
    data = {
        "scenario": s.name,
        "valid": True,
        "duration_s": s.duration_s,
        "period_s": s.period_s,
        "cycles": s.n_cycles,
        "seed": s.seed,
        "strategy": s.coordinator.strategy.value,
        "delta_mm": s.coordinator.delta_mm,
        "faults": faults,
        "windows": [w.model_dump() for w in s.windows],
    }
    fault_text = ", ".join(f"{f['kind']} on {f['actuator']} at {f['onset_s']:g} s" for f in faults)
    text = (
        f"{args.scenario}: valid scenario {s.name!r}: {s.duration_s:g} s at "
        f"{s.period_s * 1000:g} ms ({s.n_cycles} cycles), seed {s.seed}, "
        f"strategy {s.coordinator.strategy.value}, delta {s.coordinator.delta_mm:g} mm; "
        f"faults: {fault_text or 'none'}"
    )
    if s.notes:  # a shortened run's clipped or dropped windows and faults
        data["notes"] = s.notes
        text += "".join(f"\n  note: {n}" for n in s.notes)
    return Outcome(text=text, data=data)
