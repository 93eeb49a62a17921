"""``ftcnet tune``: IMC-PID gains for a process model, and the admissible filter constant.

Examples
--------
``ftcnet tune --model integrating-lag --k 2 --tau 4 --eps 0.5 --json`` prints
``kp = 1.0``, ``kd = 4.0`` (the paper's PD (10)) with the form and the rule.
``ftcnet tune --model fopdt --k 1 --tau 10 --theta 2 --eps 1.6 --form ideal`` prints the
Rivera-Morari-Skogestad PID (Kc = 4.2308, tau_i = 11 s, tau_d = 0.9091 s).
``ftcnet tune --model integrating-lag --k 9.43 --tau 4 --uncertainty tau=1.5:6
--noise-ratio 10`` prints the admissible eps interval with the reason for each end.
"""

from __future__ import annotations

import argparse
import math
import re
from typing import Any

from ftcnet.cli.common import Outcome
from ftcnet.errors import ConfigurationError, InputError, ParameterError, TuningError

#: The one-line help of the subcommand (``ftcnet --help``).
HELP = "IMC-PID gains for a process model"

__all__ = ["parse_intervals", "register"]

#: Largest magnitude of a model parameter or eps on the command line.
_MAX_MAGNITUDE = 1e12
#: Smallest magnitude of a non-zero model parameter or eps (products such as k eps and
#: tau / eps stay inside the normal floating-point range: 1e-12 * 1e-12 = 1e-24).
_MIN_MAGNITUDE = 1e-12

_PARAMS: tuple[tuple[str, str], ...] = (
    ("k", "process gain (output units per input unit; per second for integrating models)"),
    ("tau", "time constant in s (first-order, integrating-lag, fopdt)"),
    ("tau1", "first time constant in s (sopdt)"),
    ("tau2", "second time constant in s (sopdt)"),
    ("theta", "dead time in s (fopdt, sopdt, integrator-delay)"),
)


def register(subparsers: Any, parent: argparse.ArgumentParser) -> None:
    """Add the ``tune`` subcommand.

    Parameters
    ----------
    subparsers : Any
        The ``add_subparsers()`` object of the ``ftcnet`` parser.
    parent : argparse.ArgumentParser
        The parser of the options every subcommand takes (:func:`ftcnet.cli.common.common_parent`).
    """
    from ftcnet.imc import FORMS, MODEL_TYPES, RULES

    p = subparsers.add_parser(
        "tune", parents=[parent], help=HELP,
        description=(
            "Compute IMC-PID (or SIMC) gains for a process model and filter constant eps; "
            "with --uncertainty, --noise-ratio or --eps-max also the admissible eps "
            "interval (noise criterion (15), robust stability (13)). An eps outside "
            "the interval is an analysis result (\"NOT admissible\", "
            "\"eps_admissible\": false with --json), not an error: the exit code is 0."
        ),
    )
    p.add_argument("--model", required=True, choices=list(MODEL_TYPES),
                   help="process model")
    for name, text in _PARAMS:
        p.add_argument(f"--{name}", type=float, default=None, help=text)
    p.add_argument("--eps", type=float, default=None,
                   help="IMC filter constant (closed-loop time constant) in s")
    p.add_argument("--rule", choices=list(RULES), default="imc",
                   help="rule family: imc (paper PD, Rivera et al. 1986) or simc "
                        "(Skogestad 2003); default imc")
    p.add_argument("--variant", choices=["pd", "pid", "pid-filter"], default=None,
                   help="with --rule imc: for fopdt the PID row (default) or the "
                        "PID-with-filter row; for integrating-lag the paper's PD (default) "
                        "or the type-2-filter PID of Rivera et al.")
    p.add_argument("--form", choices=list(FORMS), default=None,
                   help="report the gains in this form (default: the rule's own)")
    p.add_argument("--uncertainty", action="append", default=[], metavar="NAME=LOW:HIGH",
                   help="parameter interval of the true plant, e.g. tau=1.5:6; repeatable "
                        "or comma-separated")
    p.add_argument("--noise-ratio", type=float, default=None, metavar="N",
                   help="N of the noise criterion eps >= lambda/N, in [10, 20] "
                        "(default 20 when an interval is computed)")
    p.add_argument("--eps-max", type=float, default=None,
                   help="largest acceptable eps in s (upper end of the interval)")
    p.set_defaults(func=_run)


def parse_intervals(specs: list[str]) -> dict[str, tuple[float, float]]:
    """Parse ``["tau=1.5:6", "k=1.8:2.2,theta=0:1"]`` into intervals by name.

    Parameters
    ----------
    specs : list[str]
        The ``--uncertainty`` values: ``NAME=LOW:HIGH`` items, comma-separated.

    Returns
    -------
    dict[str, tuple[float, float]]
        ``(low, high)`` by name.

    Raises
    ------
    ParameterError
        An item not of that form, a bound not a number, or a name given twice.
    """
    out: dict[str, tuple[float, float]] = {}
    for spec in specs:
        for item in spec.split(","):
            item = item.strip()
            name, sep, rng = item.partition("=")
            low, sep2, high = rng.partition(":")
            if not sep or not sep2 or not name.strip():
                raise ParameterError(
                    f"--uncertainty must read NAME=LOW:HIGH (e.g. tau=1.5:6), got {item!r}"
                )
            try:
                lo, hi = float(low), float(high)
            except ValueError:
                raise ParameterError(
                    f"--uncertainty bounds must be numbers, got {item!r}"
                ) from None
            name = name.strip()
            if name in out:
                raise ParameterError(f"--uncertainty gives {name} twice")
            out[name] = (lo, hi)
    return out


def _run(args: argparse.Namespace) -> Outcome:
    from ftcnet.imc import (
        ParameterIntervals,
        PIDGains,
        admissible_eps,
        closed_loop,
        imc_fopdt,
        imc_integrating_lag_pid,
        make_model,
        step_metrics,
        tune,
    )
    from ftcnet.imc.models import FOPDT, IntegratingLag

    params = {name: getattr(args, name) for name, _ in _PARAMS}
    for name, value in [*params.items(), ("eps", args.eps), ("eps-max", args.eps_max)]:
        # beyond this the gains (k eps products, Pade terms) under- or overflow floats and
        # the failure would name an internal quantity instead of the option
        if value is not None and math.isfinite(value) and not abs(value) <= _MAX_MAGNITUDE:
            raise ParameterError(
                f"--{name} must be within +-{_MAX_MAGNITUDE:g} (floating-point range of the "
                f"gains), got {value!r}"
            )
        if value is not None and 0.0 < abs(value) < _MIN_MAGNITUDE:
            raise ParameterError(
                f"--{name} must be 0 or at least {_MIN_MAGNITUDE:g} in magnitude "
                f"(floating-point range of the gains), got {value!r}"
            )
    for name, value in (("noise-ratio", args.noise_ratio),):
        if value is not None and math.isfinite(value) and not abs(value) <= _MAX_MAGNITUDE:
            raise ParameterError(
                f"--{name} must be within +-{_MAX_MAGNITUDE:g}, got {value!r}"
            )
    model = make_model(args.model, **params)
    want_interval = bool(args.uncertainty) or args.noise_ratio is not None or (
        args.eps_max is not None
    )
    if args.eps is None and not want_interval:
        raise ParameterError(
            "--eps is required (the IMC filter constant in s) unless an interval is asked "
            "for with --uncertainty, --noise-ratio or --eps-max"
        )
    variants = {FOPDT: ("pid", "pid-filter"), IntegratingLag: ("pd", "pid")}
    allowed = variants.get(type(model), ()) if args.rule == "imc" else ()
    if args.variant is not None and args.variant not in allowed:
        raise ParameterError(
            f"--variant {args.variant} does not apply to --model {model.name} with --rule "
            f"{args.rule} (variants: {', '.join(allowed) or 'none'})"
        )
    data: dict[str, Any] = {
        "model": {"name": model.name, **{_edge_name(k): v for k, v in
                                         model.parameters().items()}},
    }
    lines = [f"model      {model.name}  " + "  ".join(
        f"{k}={v:g}{'' if k == 'k' else ' s'}" for k, v in model.parameters().items())]
    try:
        interval = None
        if want_interval:
            unc = ParameterIntervals.from_dict(parse_intervals(args.uncertainty)) if (
                args.uncertainty) else None
            noise = 20.0 if args.noise_ratio is None else args.noise_ratio
            try:
                interval = admissible_eps(model, noise_ratio=noise, uncertainty=unc,
                                          eps_max=args.eps_max)
            except InputError as exc:
                if not args.uncertainty:
                    raise
                # name the option as the user wrote it, not the intervals' repr
                msg = re.sub(r" \(uncertainty ParameterIntervals\(.*\)\)$", "", str(exc))
                raise ParameterError(
                    f"--uncertainty {' '.join(args.uncertainty)}: {msg}"
                ) from None
        if args.eps is not None:
            if isinstance(model, FOPDT) and args.rule == "imc" and args.variant:
                gains: PIDGains = imc_fopdt(model, args.eps, variant=args.variant)
            elif isinstance(model, IntegratingLag) and args.variant == "pid":
                gains = imc_integrating_lag_pid(model, args.eps)
            else:
                gains = tune(model, args.eps, args.rule)
            if args.form is not None:
                gains = gains.to_form(args.form)
            data.update(gains.as_dict())
            data["eps_s"] = float(args.eps)
            lines += [f"eps        {args.eps:g} s",
                      f"rule       {gains.rule}",
                      f"form       {gains.form}"]
            lines += _gain_lines(gains)
            data["closed_loop"] = _closed_loop_figures(model, gains, closed_loop, step_metrics)
            cl = data["closed_loop"]
            if "not_computed" in cl:
                lines.append(f"closed loop (nominal model): {cl['not_computed']}")
            elif cl["stable"]:
                lines.append(
                    f"closed loop (nominal model, Pade order {cl['pade_order']}): IAE "
                    f"{cl['iae_s']:.4g} s, overshoot {cl['overshoot_pct']:.3g} %, settling "
                    f"(2 %) {cl['settling_time_s']:.4g} s"
                )
            else:
                lines.append("closed loop (nominal model): NOT STABLE")
        if interval is not None:
            data["eps_interval"] = interval.as_dict()
            lb = "[" if interval.lower_inclusive else "("
            ub = "inf)" if math.isinf(interval.upper) else f"{interval.upper:.6g}]"
            lines.append(f"eps range  {lb}{interval.lower:.6g}, {ub} s")
            lines.append(f"  lower    {interval.lower_reason}")
            lines.append(f"  upper    {interval.upper_reason}")
            if args.eps is not None:
                ok = interval.contains(args.eps)
                data["eps_admissible"] = ok
                lines.append(f"  eps {args.eps:g} s is {'admissible' if ok else 'NOT admissible'}")
    except TuningError as exc:
        raise ConfigurationError(str(exc)) from exc
    return Outcome(text="\n".join(lines), data=data)


def _edge_name(name: str) -> str:
    return name if name == "k" else f"{name}_s"


def _gain_lines(gains: Any) -> list[str]:
    lines = [f"kp         {gains.kp:.6g}",
             f"ki         {gains.ki:.6g} 1/s",
             f"kd         {gains.kd:.6g} s"]
    if gains.form != "parallel":
        kc, ti, td = gains.settings()
        lines += [f"Kc         {kc:.6g}",
                  f"tau_i      {'inf' if math.isinf(ti) else f'{ti:.6g}'} s",
                  f"tau_d      {td:.6g} s"]
    if gains.tau_f > 0.0:
        lines.append(f"tau_f      {gains.tau_f:.6g} s")
    return lines


def _closed_loop_figures(model: Any, gains: Any, closed_loop: Any, step_metrics: Any
                         ) -> dict[str, Any]:
    import numpy as np

    pade_order = 5 if model.dead_time > 0.0 else 1
    try:
        with np.errstate(all="ignore"):
            t = closed_loop(model, gains, pade_order=pade_order)
            poles = np.atleast_1d(t.poles())
    except (np.linalg.LinAlgError, OverflowError, ZeroDivisionError, ValueError) as exc:
        # parameters within the options' ranges whose time scales lie too far apart for
        # the transfer-function algebra (e.g. tau 1e-12 s against eps 1e12 s)
        return {"stable": None, "pade_order": pade_order,
                "not_computed": f"the closed loop cannot be formed in floating point "
                                f"({type(exc).__name__})"}
    if not np.all(np.isfinite(poles)):
        return {"stable": None, "pade_order": pade_order,
                "not_computed": "the closed loop's poles are not finite in floating point"}
    if poles.size and np.any(poles.real >= 0.0):
        return {"stable": False, "pade_order": pade_order}
    try:
        m = step_metrics(t)
    except TuningError as exc:
        return {"stable": True, "pade_order": pade_order, "not_computed": str(exc)}
    figures = m.as_dict()
    if any(figures[k] is None for k in ("iae_s", "overshoot_pct", "settling_time_s")):
        return {"stable": True, "pade_order": pade_order,
                "not_computed": "the step figures are not finite in floating point"}
    return {"stable": True, "pade_order": pade_order, **figures}
