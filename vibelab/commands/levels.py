"""``vibelab levels``: overall levels of each channel (RMS, peak, peak-to-peak, crest, band RMS).

``vibelab levels PATH [--channel C] [--band LO:HI] [--unit g|m/s^2] [--rig R] [--group G]
[--fs HZ] [--time-unit U] [--plot PNG] [--json]`` prints, per channel, the time-domain
RMS (mean removed), the peak (largest ``|x - mean|``), the true peak (largest ``|x|``,
NI InsightCM's TruePeak), the derived peak (``sqrt(2)`` RMS, a vibration meter's), the
peak-to-peak, the crest factor (peak / RMS) and, with ``--band``, the RMS of the band
from the spectrum (Hann, divided by its equivalent noise bandwidth) -- the figures NI
InsightCM stores per channel. Without ``--channel`` the channels left out (not in a
vibration unit, or not read from the file) are listed with the reason. ``--json``
prints ``{"file", "channels": [{"name", "unit", "rms", "peak", "peak_to_peak",
"crest_factor", "band_rms", "true_peak", "derived_peak"}], "skipped": [{"name",
"unit", "reason"}]}`` with values in the unit asked for (``band_rms`` null without
``--band``). The functions are :func:`vibelab.spectral.rms`,
:func:`~vibelab.spectral.peak`, :func:`~vibelab.spectral.derived_peak`,
:func:`~vibelab.spectral.peak_to_peak`, :func:`~vibelab.spectral.crest_factor` and
:func:`~vibelab.spectral.band_rms`.
"""

from __future__ import annotations

import json
import math

from ..errors import printable

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the ``levels`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What :func:`vibelab.cli.build_parser`'s ``add_subparsers()`` returned: ``levels``
        is added to it.
    """
    p = subparsers.add_parser(
        "levels",
        help="overall levels per channel: RMS, peak, peak-to-peak, crest factor, band RMS",
        description=(
            "Time-domain RMS (mean removed), peak (largest |x - mean|), true peak (largest "
            "|x|), derived peak (sqrt(2) RMS), peak-to-peak and crest factor (peak / RMS) "
            "of each channel, and with --band the RMS of a frequency band from the Hann "
            "spectrum divided by its equivalent noise bandwidth. Without --channel, the "
            "channels left out are listed with the reason."
        ),
    )
    p.add_argument("path", metavar="PATH", help="recorded or simulated run (TDMS, LVM or CSV)")
    p.add_argument("--channel", action="append", metavar="C",
                   help="channel (repeatable; default every vibration channel, else all)")
    p.add_argument("--band", metavar="LO:HI", help="band for the band RMS [Hz], e.g. 10:1000")
    p.add_argument("--unit", choices=("g", "m/s^2"),
                   help="report acceleration channels in g or m/s^2 (default: as read)")
    p.add_argument("--rig", metavar="R", help="rig.toml: canonical names and SI conversion")
    p.add_argument("--group", metavar="G", help="TDMS group (clock) to read")
    from .info import add_clock_arguments

    add_clock_arguments(p)
    p.add_argument("--plot", metavar="PNG", help="write a figure of the channels and levels")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=_levels)


def _band(text):
    from ..errors import ParameterError

    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise ParameterError(f"--band must be LO:HI in Hz, got {text!r}",
                             hint="e.g. --band 10:1000") from None
    return lo, hi


def _num(v):
    return None if v is None or not math.isfinite(v) else float(v)


def _levels(args) -> int:
    from .. import io
    from .. import spectral as sp
    from ..errors import ParameterError
    from ..modal.estimate import VIBRATION_UNITS
    from .signal import acceleration_in

    band = _band(args.band) if args.band else None
    rec = io.read(args.path, rig=args.rig, group=args.group, channels=args.channel,
                  fs=args.fs, time_unit=args.time_unit, db_ref=args.db_ref)
    names = list(args.channel) if args.channel else (
        [c for c, u in zip(rec.channels, rec.units, strict=True) if u in VIBRATION_UNITS]
        or list(rec.channels))
    skipped = [] if args.channel else _skipped(rec, names)
    if band is not None and not band[1] <= rec.fs / 2:
        raise ParameterError(f"--band upper edge {band[1]:g} Hz is above the Nyquist "
                             f"frequency {rec.fs / 2:g} Hz", hint="lower the band's HI")
    rows, series = [], []
    for name in names:
        x, unit = acceleration_in(rec[name], rec.unit(name), args.unit, name)
        rows.append({
            "name": name, "unit": unit, "rms": sp.rms(x), "peak": sp.peak(x),
            "peak_to_peak": sp.peak_to_peak(x), "crest_factor": _num(sp.crest_factor(x)),
            "band_rms": None if band is None else sp.band_rms(x, rec.fs, band),
            "true_peak": sp.peak(x, remove_mean=False), "derived_peak": sp.derived_peak(x),
        })
        series.append(x)
    doc = {"file": str(args.path), "channels": rows, "skipped": skipped}
    if args.plot:
        _plot(args, rec.fs, rows, series, band)
    if args.json:
        print(json.dumps(doc))
        return 0
    print(printable(f"{args.path}: {len(rows)} channel(s), {rec.fs:g} Hz, "
                    f"{rec.n_samples} samples; RMS and peak about the mean, true peak about "
                    "zero, derived peak sqrt(2) RMS"))
    head = f"  {'channel':<20} {'unit':<7} {'rms':>11} {'peak':>11} {'true peak':>11} " \
           f"{'derived pk':>11} {'peak-peak':>11} {'crest':>7}"
    if band is not None:
        head += f" {'band rms ' + args.band + ' Hz':>20}"
    print(head)
    for r in rows:
        crest = "n/a" if r["crest_factor"] is None else f"{r['crest_factor']:.3f}"
        # channel names and units come from the file: escaped before they are padded
        line = (f"  {printable(r['name']):<20} {printable(r['unit']):<7} {r['rms']:11.5g} "
                f"{r['peak']:11.5g} {r['true_peak']:11.5g} {r['derived_peak']:11.5g} "
                f"{r['peak_to_peak']:11.5g} {crest:>7}")
        if band is not None:
            line += f" {r['band_rms']:20.5g}"
        print(line)
    for sk in skipped:
        unit = f" [{sk['unit']}]" if sk["unit"] else ""
        print(printable(f"  skipped {sk['name']}{unit}: {sk['reason']}"))
    if args.plot:
        print(f"written: {args.plot}")
    return 0


def _skipped(rec, names) -> list[dict]:
    """The channels ``levels`` leaves out without ``--channel``, each with the reason."""
    from ..modal.estimate import VIBRATION_UNITS

    out = [{"name": c, "unit": u,
            "reason": f"not in a vibration unit ({', '.join(VIBRATION_UNITS)}); "
                      f"name it with --channel {c!r} for its levels"}
           for c, u in zip(rec.channels, rec.units, strict=True) if c not in names]
    for name, why in (rec.meta.get("skipped_channels") or {}).items():
        out.append({"name": str(name), "unit": "", "reason": f"not read: {why}"})
    return out


def _plot(args, fs, rows, series, band) -> None:
    """Each channel against time with its RMS and peak levels; a table of the figures."""
    import numpy as np
    from matplotlib.figure import Figure

    from ..io.output import save_figure

    n = len(rows)
    fig = Figure(figsize=(9, 2.2 * n + 0.8), layout="constrained")
    axes = fig.subplots(n, 1, squeeze=False)[:, 0]
    for ax, r, x in zip(axes, rows, series, strict=True):
        t = np.arange(x.size) / fs
        mean = float(np.mean(x))
        ax.plot(t, x, color="0.3", lw=0.6)
        ax.axhline(mean + r["rms"], color="C0", lw=1, label="mean +/- RMS")
        ax.axhline(mean - r["rms"], color="C0", lw=1)
        ax.axhline(mean + r["peak"], color="C3", lw=1, ls="--", label="mean +/- peak")
        ax.axhline(mean - r["peak"], color="C3", lw=1, ls="--")
        ax.set_ylabel(f"{r['name']} [{r['unit']}]")
        ax.set_xlabel("time [s]")
        text = (f"RMS {r['rms']:.4g}\npeak {r['peak']:.4g}\np-p {r['peak_to_peak']:.4g}"
                + ("" if r["crest_factor"] is None else f"\ncrest {r['crest_factor']:.3g}")
                + ("" if band is None else f"\nband {band[0]:g}-{band[1]:g} Hz "
                                           f"{r['band_rms']:.4g}"))
        # the figures in a box beside the axes, so they cannot cover the trace or collide
        ax.text(1.02, 1.0, text, transform=ax.transAxes, va="top", ha="left", fontsize=8,
                family="monospace")
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 0.25), fontsize=7, frameon=False)
    fig.suptitle(f"levels: {args.path} ({', '.join(r['name'] for r in rows)})", fontsize=9)
    save_figure(fig, args.plot, protect=[args.path])
