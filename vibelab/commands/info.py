"""``vibelab info PATH [--rig RIG] [--fs HZ] [--time-unit U] [--db-ref REF] [--json]``: what a
run holds (a stored spectrum: its frequency axis, ``frequency_axis`` ``{"start_hz",
"step_hz", "bins", "span_hz"}``, instead of a rate and duration).

The handler parses the arguments, calls :func:`vibelab.io.describe` (metadata only for
TDMS, so it is instant on big files) and prints: per clock, the group, sample rate,
``t0``, samples, duration, start time, channels (name, source in the file, unit, the
file's unit, the NI channel, a flag when its values cannot be right), skipped channels
and the timing diagnostics; then the rig channels the file does not hold (with
``--rig``) and the file's properties. Every text from the file is printed through
:func:`vibelab.errors.printable` (a terminal control in a group, channel or property is
shown escaped, ``\\x1b``, ``\\n``, never obeyed; ``--json`` escapes them as JSON
does). ``--json`` prints the same under the same names:
``{"path", "format", "recordings": [{"group", "fs_hz", "t0_s", "samples",
"duration_s", "start_time", "channels": [{"name", "source", "unit", "file_unit",
"ni_channel", "flag", "skew_s"}], "timing": {...}, "skipped": {...}, "frequency_axis"}],
"file_properties": {...},
"notes": [...], "rig_missing": {...}}`` (``rig_missing`` only with ``--rig``).
"""

from __future__ import annotations

import json
import sys

from .._json import json_safe
from ..errors import printable

__all__ = ["register", "add_clock_arguments", "add_db_ref_argument"]


def add_clock_arguments(p) -> None:
    """``--fs HZ``, ``--time-unit U`` and ``--db-ref REF``, meaning the same on every
    command that reads a run (passed to :func:`vibelab.io.read` /
    :func:`vibelab.io.describe` as ``fs=``, ``time_unit=``, ``db_ref=``).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The sub-command's parser the three options are added to.
    """
    p.add_argument("--fs", type=float, metavar="HZ",
                   help="sample rate [Hz]: for data without a usable time base, and "
                        "overriding the file's own (a warning says when they disagree)")
    p.add_argument("--time-unit", choices=("s", "ms", "us", "ns"), metavar="s|ms|us|ns",
                   help="unit of a text file's time column when its header does not say "
                        "(default s)")
    add_db_ref_argument(p)


def add_db_ref_argument(p) -> None:
    """``--db-ref REF``: the level 0 dB stands for in a stored spectrum in dB
    (:func:`vibelab.io.read`'s ``db_ref=``).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The sub-command's parser the option is added to.
    """
    p.add_argument("--db-ref", metavar="REF",
                   help="for a stored spectrum in dB: the level 0 dB stands for, with its "
                        "unit, e.g. 1g (dB re 1 g) or 1V")


def register(subparsers) -> None:
    """Add the ``info`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What :func:`vibelab.cli.build_parser`'s ``add_subparsers()`` returned: ``info``
        is added to it.
    """
    p = subparsers.add_parser(
        "info",
        help="describe a recorded run: clocks, channels, units, timing, properties",
        description=(
            "Describe a TDMS, LabVIEW text (LVM) or CSV file: per clock (TDMS group), the "
            "sample rate, start, samples, duration, the channels with their source name and "
            "SI unit, timing diagnostics of time columns, and the file properties. TDMS "
            "files are described from their metadata only."
        ),
    )
    p.add_argument("path", metavar="PATH", help="the file to describe")
    p.add_argument("--rig", metavar="RIG", help="rig.toml: show canonical names and SI units")
    add_clock_arguments(p)
    p.add_argument("--json", action="store_true", help="print the description as JSON")
    p.set_defaults(func=_info)


def _fmt_s(value) -> str:
    if value is None:
        return "-"
    if value == 0:
        return "0 s"
    if abs(value) < 1e-9:  # rounding-level residuals of a fit
        return f"{value:.2g} s"
    if abs(value) < 1e-3:
        return f"{value * 1e6:.4g} us"
    if abs(value) < 1:
        return f"{value * 1e3:.4g} ms"
    return f"{value:.6g} s"


def _fmt_skew(value: float) -> str:
    """A channel's start after its clock's [s], signed, in us (one DAQ task's skew)."""
    return f"{value * 1e6:+.4g} us"


def _timing_line(timing: dict) -> str:
    source = timing.get("source")
    if source is None:
        return "no time base (pass --fs HZ)"
    if timing.get("error"):
        return f"{source} cannot be a clock: {timing['error']} (pass --fs HZ)"
    if "jitter_rms_s" not in timing:
        return f"from {source}"
    state = "uniform" if timing.get("uniform") else "NOT uniform"
    gaps = timing.get("gaps") or []
    return (f"{source}: {state}, fs {timing['fs_hz']:.9g} Hz, jitter rms "
            f"{_fmt_s(timing['jitter_rms_s'])} (max {_fmt_s(timing['jitter_max_s'])}), "
            f"{len(gaps)} gap(s) / {timing.get('dropped_samples', 0)} dropped, "
            f"{_steps_text(timing)}, {_drift_text(timing)}")


def _steps_text(timing: dict) -> str:
    """Repeated timestamps and backward steps, each for what it is (a report from before
    they were told apart gives its non-monotonic count as backward steps)."""
    if "backward_steps" not in timing:
        return f"{timing.get('non_monotonic_steps', 0)} backward step(s)"
    return (f"{timing.get('repeated_timestamps', 0)} repeated timestamp(s), "
            f"{timing['backward_steps']} backward step(s)")


def _drift_text(timing: dict) -> str:
    drift, limit = timing.get("drift_ppm", 0.0), timing.get("drift_limit_ppm") or 0.0
    if drift == 0.0 and limit > 0:
        return f"drift below {limit:.3g} ppm (the timestamps' resolution)"
    return f"drift {drift:.3g} ppm"


def _print_text(summary, out) -> None:
    # every text from the file (group, channel, unit, property names and values, notes,
    # the path) goes through printable(): a terminal control in it is shown escaped,
    # never obeyed; the fields are escaped before they are padded, so columns align
    w = out.write
    e = printable
    w(f"{e(summary.path)}  ({e(summary.format.upper())}, {len(summary.recordings)} "
      "clock(s))\n")
    for note in summary.notes:
        w(f"  note: {e(note)}\n")
    for r in summary.recordings:
        axis = r.frequency_axis
        if axis is not None:
            w(f"\n[{e(r.group)}]  stored spectrum: {axis['bins']} bins from "
              f"{axis['start_hz']:.9g} Hz, step {axis['step_hz']:.9g} Hz, span "
              f"{axis['span_hz']:.9g} Hz\n")
        else:
            fs = "no time base" if r.fs_hz is None else f"{r.fs_hz:.9g} Hz"
            w(f"\n[{e(r.group)}]  {fs}, {r.samples} samples, duration "
              f"{_fmt_s(r.duration_s)}, t0 {_fmt_s(r.t0_s)}\n")
            w(f"  start time  {e(r.start_time or '-')}\n")
            timing = ("none: the group is empty" if r.samples == 0
                      else _timing_line(r.timing))
            w(f"  timing      {e(timing)}\n")
        if r.channels:
            chans = [{k: (e(v) if isinstance(v, str) else v) for k, v in c.items()}
                     for c in r.channels]
            width_n = max(len(c["name"]) for c in chans)
            width_s = max(len(c["source"]) for c in chans)
            w("  channels\n")
            for c in chans:
                file_unit = c.get("file_unit") or ""
                conv = f"  (file: {file_unit})" if file_unit and file_unit != c["unit"] else ""
                ni = f"  [{c['ni_channel']}]" if c.get("ni_channel") else ""
                flag = f"  FLAG: {c['flag']}" if c.get("flag") else ""
                skew = (f"  skew {_fmt_skew(c['skew_s'])}" if c.get("skew_s") is not None
                        and any(d.get("skew_s") for d in r.channels) else "")
                w(f"    {c['name']:<{width_n}}  <- {c['source']:<{width_s}}  "
                  f"{c['unit']}{conv}{ni}{skew}{flag}\n")
        for name, why in r.skipped.items():
            w(f"  skipped     {e(name)}: {e(why)}\n")
    if summary.rig_missing:
        w("\nrig channels not in this file\n")
        width = max(len(e(k)) for k in summary.rig_missing)
        for name, source in summary.rig_missing.items():
            w(f"  {e(name):<{width}}  source {e(repr(source))}\n")
    if summary.file_properties:
        w("\nfile properties\n")
        width = max(len(e(k)) for k in summary.file_properties)
        for k, v in summary.file_properties.items():
            w(f"  {e(k):<{width}}  {e(v)}\n")


def _info(args) -> int:
    from ..io import describe

    summary = describe(args.path, rig=args.rig, fs=args.fs, time_unit=args.time_unit,
                       db_ref=args.db_ref)
    if args.json:
        json.dump(json_safe(summary.to_dict()), sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        _print_text(summary, sys.stdout)
    return 0
