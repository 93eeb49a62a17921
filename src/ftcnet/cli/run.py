"""``ftcnet run SCENARIO [--out DIR] [--json] [--set key.path=value ...]``.

Runs one scenario in the lockstep engine (simulated time) and prints its summary:
J of eq. (29) and the maximum deviation over the whole run and over each of the
scenario's windows, the coordinator's events (repeated ones grouped: ``--quiet`` leaves
them out) and the bus statistics; progress on stderr when it is a terminal. With
``--out`` (checked before the run) the results folder is written (traces Parquet,
events JSON lines, summary JSON, optional CAN log, and with ``--figures`` the method's
figure as PNG, PDF and SVG) as one unit: into a temporary sibling folder, renamed into
place; an earlier results folder there is replaced whole, any other existing path is
refused. The metrics are computed here from the engine's result
(:func:`ftcnet.analysis.score`).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from ftcnet.cli.common import Outcome
from ftcnet.cli.validate import add_set_option
from ftcnet.errors import InputError

#: The one-line help of the subcommand (``ftcnet --help``).
HELP = "run one scenario in simulated time"

__all__ = ["register"]


def register(subparsers: Any, parent: argparse.ArgumentParser) -> None:
    """Add the ``run`` subcommand.

    Parameters
    ----------
    subparsers : Any
        The ``add_subparsers()`` object of the ``ftcnet`` parser.
    parent : argparse.ArgumentParser
        The parser of the options every subcommand takes (:func:`ftcnet.cli.common.common_parent`).
    """
    p = subparsers.add_parser(
        "run", parents=[parent], help=HELP,
        description="Run a scenario in the lockstep engine and report metrics and events.",
    )
    p.add_argument("scenario", help="scenario file, or the name of a shipped scenario")
    p.add_argument("--out", metavar="DIR", default=None, help="write the results folder here")
    p.add_argument(
        "--figures", action="store_true",
        help="with --out, also write response.png, .pdf and .svg (the method's figure)",
    )
    p.add_argument(
        "--voltages", action="store_true", help="with --figures, add the control voltages"
    )
    add_set_option(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> Outcome:
    from ftcnet.analysis.scoring import scored
    from ftcnet.progress import ProgressDisplay, progress_enabled
    from ftcnet.sim.engine import run
    from ftcnet.sim.result import is_results_folder
    from ftcnet.sim.scenario import load_scenario

    if args.out is not None:  # before any work: a bad --out is exit 2 at once
        from ftcnet.cli.outdir import check_out_folder

        check_out_folder(args.out, is_results_folder, "results folder")
    scenario = load_scenario(args.scenario, args.overrides)
    # the engine (layer 4) returns traces and events; the metrics are computed here
    try:
        with ProgressDisplay(f"run {scenario.name}",
                             enabled=progress_enabled(args)) as progress:
            update = progress.task(scenario.name, scenario.duration_s)
            raw = run(scenario, progress=lambda done, _total: update(done))
    except InputError as exc:  # a limit of the engine's parts the schema does not check
        raise InputError(f"{args.scenario}: the engine refused the scenario: {exc}") from None
    try:
        result = scored(raw, scenario)
    except InputError as exc:  # the run's own output refused: a bug here, exit 1
        raise RuntimeError(f"{args.scenario}: scoring the run failed: {exc}") from exc
    if args.out is not None:
        extra = {}
        if args.figures or scenario.outputs.figures:
            from ftcnet.analysis.figures import figure_writers, method_figure

            fig = method_figure(result, delta_mm=scenario.coordinator.delta_mm,
                                voltages=args.voltages)
            extra.update(figure_writers(fig, "response"))
        try:
            result.write(
                args.out,
                traces=scenario.outputs.traces,
                events=scenario.outputs.events,
                extra_files=extra,
            )
        except InputError as exc:
            raise InputError(f"--out {exc}") from None
    data = result.summary()
    notes = scenario_notes(scenario)
    if notes:
        data["notes"] = notes
    text = _text(data, args.out, result.events, quiet=getattr(args, "quiet", False))
    return Outcome(text=text, data=data)


def scenario_notes(scenario: Any) -> list[str]:
    """Notes on how the scenario was adjusted (windows clipped to a shortened run).

    Parameters
    ----------
    scenario : Any
        A :class:`~ftcnet.sim.scenario.Scenario` (one without ``notes`` has none).

    Returns
    -------
    list[str]
        The notes, possibly none.
    """
    return list(getattr(scenario, "notes", ()) or ())


def _text(
    d: dict[str, Any], out: str | None, events: Sequence[Any], *, quiet: bool = False
) -> str:
    from ftcnet.cli.eventtext import event_lines

    m = d["metrics"]
    lines = [
        f"{d['scenario']}: {d['simulated_s']:g} s simulated in {d['wall_s']:.2f} s "
        f"({d['simulated_s'] / max(d['wall_s'], 1e-9):.0f}x real time)",
        f"  J = {m['J_mm']:.3f} mm, max deviation {m['max_deviation_mm']:.2f} mm (whole run)",
    ]
    for w in m.get("windows", []):
        lines.append(
            f"  window {w['name']} [{w['start_s']:g}, {w['end_s']:g}) s: "
            f"J = {w['J_mm']:.3f} mm, max deviation {w['max_deviation_mm']:.2f} mm"
        )
    for note in d.get("notes", []):
        lines.append(f"  note: {note}")
    if not quiet:
        lines += event_lines(events)
    b = d["bus"]
    lines.append(
        f"  bus: {b['frames']} frames, load {b['load_pct_mean']:.1f} % mean / "
        f"{b['load_pct_max']:.1f} % max, {b['dropped']} dropped, {b['crc_errors']} CRC errors, "
        f"{b['overruns']} overruns"
    )
    if b["overruns"]:
        lines.append(
            f"  warning: {b['overruns']} cycles did not fit their frames in the period "
            "(bus overrun): the bitrate is too low for the schedule"
        )
    if out is not None:
        lines.append(f"  results written to {out}")
    return "\n".join(lines)
