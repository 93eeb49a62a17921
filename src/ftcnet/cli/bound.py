"""``ftcnet bound [SCENARIO] [--receding] [--set key.path=value ...]``: what eps alone can do.

For each resistance fault of the scenario (default ``paper_fault_paper``), the best IMC
filter constant of the healthy loops against the faulty one on the linear loops, and
how much of the two-loop J of (29) it removes (:mod:`ftcnet.analysis.limits`); with
``--receding`` also what an eps chosen again every period leaves. Exit 2
with one line for a bad scenario or one without a resistance fault.
"""

from __future__ import annotations

import argparse
from typing import Any

from ftcnet.cli.common import Outcome
from ftcnet.cli.validate import add_set_option

#: The one-line help of the subcommand (``ftcnet --help``).
HELP = "the best eps of the healthy loops against each resistance fault"

__all__ = ["register"]


def register(subparsers: Any, parent: argparse.ArgumentParser) -> None:
    """Add the ``bound`` subcommand.

    Parameters
    ----------
    subparsers : Any
        The ``add_subparsers()`` object of the ``ftcnet`` parser.
    parent : argparse.ArgumentParser
        The parser of the options every subcommand takes (:func:`ftcnet.cli.common.common_parent`).
    """
    p = subparsers.add_parser(
        "bound", parents=[parent],
        help=HELP,
        description=(
            "Retune only the healthy loops' eps (the paper's strategy) against each "
            "resistance fault of a scenario, on the linear IMC-PD loops without the "
            "synchronisation term (28): the best eps and how much of the deviation it "
            "removes."
        ),
    )
    p.add_argument(
        "scenario", nargs="?", default="paper_fault_paper",
        help="scenario file, or the name of a shipped scenario (default paper_fault_paper)",
    )
    p.add_argument(
        "--receding", action="store_true",
        help="also the eps chosen again every period over a short horizon (the nodes' "
        "receding horizon), on the same linear loops",
    )
    add_set_option(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> Outcome:
    from ftcnet.analysis.limits import paper_fault_bounds
    from ftcnet.sim.scenario import load_scenario

    sc = load_scenario(args.scenario, args.overrides)
    matches = paper_fault_bounds(sc)
    lines = [
        f"{m.label}: two-loop J {m.J_same_mm:.2f} mm with eps {m.eps_s:g} s unchanged; "
        f"the best eps of the healthy loops, {m.best_eps_s:.3f} s, leaves "
        f"{m.J_best_mm:.2f} mm ({m.reduction_pct:.1f} % lower)"
        for m in matches
    ]
    data: dict[str, Any] = {"scenario": sc.name, "faults": [m.to_dict() for m in matches]}
    if args.receding:
        from ftcnet.analysis.limits import paper_fault_receding
        from ftcnet.progress import ProgressDisplay, progress_enabled

        with ProgressDisplay("bound --receding", enabled=progress_enabled(args)) as display:
            tasks: dict[str, Any] = {}

            def report(label: str, done: float, total: float) -> None:
                if label not in tasks:
                    tasks[label] = display.task(f"{label}: receding eps", total)
                tasks[label](done)

            rec = paper_fault_receding(sc, progress=report if display.enabled else None)
        lines += [
            f"{m.label}: eps chosen every {m.period_s:g} s over the next {m.horizon_s:g} s "
            f"(from {m.eps_range_s[0]:.2f} to {m.eps_range_s[1]:.2f} s) leaves "
            f"{m.J_receding_mm:.2f} mm of {m.J_same_mm:.2f} mm ({m.reduction_pct:.1f} % lower)"
            for m in rec
        ]
        data["receding"] = [m.to_dict() for m in rec]
    return Outcome(text="\n".join(lines), data=data)
