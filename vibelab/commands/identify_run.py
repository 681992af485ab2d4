"""``vibelab identify-run``: identify one recorded or simulated run.

::

    vibelab identify-run PATH [--experiment E] [--rig R] [--system motor|drive]
                         [--param k=v ...] [--channel C] [--group G] [--fs HZ]
                         [--time-unit U] [--plot PNG] [--json]

The experiment, the system and the parameters come from the file's properties when it
has them (simulated runs do); the flags win. ``--json`` prints ``{"file", "experiment",
"system", "result", "evidence", "warnings"}``. A run that cannot be analysed (no
encoder, too short, a missing parameter) is one line on stderr and exit code 2. The
handler only parses and calls :func:`vibelab.identify.analyse_file`.
"""

from __future__ import annotations

import json
import math
import re
import sys

from ..errors import printable

__all__ = ["register"]

_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


def register(subparsers) -> None:
    """Add the ``identify-run`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What :func:`vibelab.cli.build_parser`'s ``add_subparsers()`` returned: ``identify-run``
        is added to it.
    """
    from ..rig import EXPERIMENTS, SYSTEMS  # light: the parser must not import the identification

    p = subparsers.add_parser(
        "identify-run",
        help="identify one run: limits, rotor, step-response metrics (JSON with --json)",
        description="Analyse one run of the thesis programme: the stall velocity of a ramp, "
        "whether a jump survived, the rotor's natural frequency, damping, inertia and "
        "friction from a single step, step-response metrics, the PPF's measured maximum, "
        "validation errors, resonances. Experiment, system and parameters come from the "
        "file's properties; the flags win.",
    )
    p.add_argument("path", metavar="PATH", help="the run (TDMS or CSV)")
    p.add_argument("--experiment", choices=EXPERIMENTS, metavar="E", default=None,
                   help=f"one of {', '.join(EXPERIMENTS)} (default: the file's)")
    p.add_argument("--rig", metavar="R", default=None,
                   help="rig.toml of the bench (default: the thesis rig)")
    p.add_argument("--system", choices=SYSTEMS, default=None,
                   help="the motor alone or with the ball screw (default: the file's, else "
                   "the experiment's: drive for vibration_sweep, else motor)")
    p.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                   help="a run parameter, e.g. --param setpoint_rad=20 (repeatable; wins "
                   "over the file's)")
    p.add_argument("--channel", metavar="C", default=None,
                   help="response channel of a step_response run (default motor_angle)")
    p.add_argument("--group", metavar="G", default=None,
                   help="read only this TDMS group (clock); default every clock")
    from .info import add_clock_arguments

    add_clock_arguments(p)
    p.add_argument("--plot", metavar="PNG", default=None, help="write the evidence figure")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=handler)


def _params(items) -> dict:
    from ..errors import ParameterError

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not key:
            raise ParameterError(f"--param {item!r} is not KEY=VALUE",
                                 hint="write e.g. --param setpoint_rad=20")
        if key in out:
            raise ParameterError(f"--param {key} given twice", hint="give each parameter once")
        if value.isascii() and _NUMBER.fullmatch(value):
            out[key] = float(value)
        else:
            out[key] = value
    return out


def _fmt(v) -> str:
    if isinstance(v, float):
        return "n/a" if not math.isfinite(v) else f"{v:.6g}"
    if v is None:
        return "n/a"
    return str(v)


def handler(args) -> int:
    """Parse the arguments, call :func:`vibelab.identify.analyse_file`, print."""
    from ..identify import analyse_file
    from ..io.output import save_figure

    params = _params(args.param)
    rig = args.rig
    if rig == "thesis":
        from ..io.manifests import thesis_rig

        rig = thesis_rig()
    if args.plot is not None:  # refuse a figure over an input before the work
        from ..io.output import check_target

        check_target(args.plot, protect=[args.path] + ([args.rig] if args.rig else []))
    analysis = analyse_file(args.path, experiment=args.experiment, system=args.system,
                            params=params or None, rig=rig, channel=args.channel,
                            group=args.group, fs=args.fs, time_unit=args.time_unit)
    if args.plot is not None:
        import matplotlib

        matplotlib.use("Agg", force=False)
        from matplotlib.figure import Figure

        fig = Figure(figsize=(8, 4.5))
        analysis.plot(fig.add_subplot(1, 1, 1))
        fig.tight_layout()
        save_figure(fig, args.plot, protect=[args.path] + ([args.rig] if args.rig else []),
                    dpi=110)
    doc = analysis.to_dict()
    for w in doc["warnings"]:
        print(f"vibelab: warning: {printable(w)}", file=sys.stderr)
    if args.json:
        print(json.dumps(doc, indent=2, allow_nan=False))
        return 0
    print(printable(f"{args.path}: {doc['experiment']} ({doc['system']})"))
    for k, v in doc["result"].items():
        if isinstance(v, list):
            v = json.dumps(v)
        print(printable(f"  {k} = {_fmt(v)}"))
    if args.plot is not None:
        print(printable(f"written: {args.plot}"))
    return 0
