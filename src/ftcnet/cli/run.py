"""``ftcnet run SCENARIO [--out DIR] [--json] [--set key.path=value ...]``.

Runs one scenario in the lockstep engine (simulated time) and prints its summary:
J of eq. (29) and the maximum deviation over the whole run and over each of the
scenario's windows, the coordinator's events and the bus statistics. With ``--out`` the
results folder is written (traces Parquet, events JSON lines, summary JSON, optional CAN
log and figure) as one unit: into a temporary sibling folder, renamed into place; an
earlier results folder there is replaced whole, any other existing path is refused.
The metrics are computed here from the engine's result (:func:`ftcnet.analysis.score`).
"""

from __future__ import annotations

import argparse
from typing import Any

from ftcnet.cli.common import Outcome
from ftcnet.cli.validate import add_set_option
from ftcnet.errors import InputError

#: The one-line help of the subcommand (``ftcnet --help``).
HELP = "run one scenario in simulated time"

__all__ = ["register"]


def register(subparsers: Any, parent: argparse.ArgumentParser) -> None:
    """Add the ``run`` subcommand."""
    p = subparsers.add_parser(
        "run", parents=[parent], help=HELP,
        description="Run a scenario in the lockstep engine and report metrics and events.",
    )
    p.add_argument("scenario", help="scenario file, or the name of a shipped scenario")
    p.add_argument("--out", metavar="DIR", default=None, help="write the results folder here")
    p.add_argument(
        "--figures", action="store_true", help="with --out, also write response.png"
    )
    add_set_option(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> Outcome:
    from ftcnet.analysis.scoring import scored
    from ftcnet.sim.engine import run
    from ftcnet.sim.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    # the engine (layer 4) returns traces and events; the metrics are computed here
    try:
        raw = run(scenario)
    except InputError as exc:  # a limit of the engine's parts the schema does not check
        raise InputError(f"{args.scenario}: the engine refused the scenario: {exc}") from None
    try:
        result = scored(raw, scenario)
    except InputError as exc:  # the run's own output refused: a bug here, exit 1
        raise RuntimeError(f"{args.scenario}: scoring the run failed: {exc}") from exc
    if args.out is not None:
        extra = {}
        if args.figures or scenario.outputs.figures:
            from ftcnet.analysis.figures import png_writer, response_figure

            extra["response.png"] = png_writer(
                response_figure(result, delta_mm=scenario.coordinator.delta_mm)
            )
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
    return Outcome(text=_text(data, args.out), data=data)


def _text(d: dict[str, Any], out: str | None) -> str:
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
    for e in d["events"]:
        who = f" node {e['node']}" if e.get("node") else ""
        fc = f" {e['fault_class']}" if e.get("fault_class") else ""
        lines.append(f"  {e['t_s']:8.2f} s  {e['kind']}{who}{fc}")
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
