"""``vibelab velocity`` and ``vibelab spectrum``: encoder velocity, spectra with peaks.

Handlers parse the arguments, read through :func:`vibelab.io.read`, call
:func:`vibelab.kinematics.velocity` / :mod:`vibelab.spectral` and print:

* ``vibelab velocity PATH --channel C [--rig R] [--group G] [--fs HZ] [--cutoff auto|HZ|none]
  [--method M] [--counts-per-rev N] [--out FILE] [--json]`` writes the input channel and its
  velocity (``motor_angle`` -> ``motor_velocity``, rad/s; a channel in counts is made an
  angle with ``--counts-per-rev`` or the rig's ``counts_per_rev``; a position in m,
  ``carriage_position`` -> ``carriage_velocity``, gives m/s) to ``--out`` (TDMS or CSV by
  suffix); ``--json`` prints ``{"channel", "fs_hz", "cutoff_hz", "method",
  "velocity_error_bound_rad_s", "input_channel", "settled_velocity_error_bound_rad_s",
  "edge_samples", "out", "unit"}`` where ``channel`` is the velocity channel written,
  ``unit`` its unit (rad/s or m/s) and the bounds are ``null`` without an encoder
  resolution (``--counts-per-rev`` or the rig's; none for a position in m).
  The bound is the largest per-sample quantisation bound over the samples written, ends
  included (:attr:`vibelab.kinematics.VelocityEstimate.max_bound`; samples of a filter
  start-up too long to bound are left out); the settled bound is the figure more than
  ``edge_samples`` from the ends; ``out`` is the file written or ``null``. ``--cutoff``
  must be a positive frequency with at least one period in the record.
* ``vibelab spectrum PATH --channel C [--rig R] [--group G] [--fs HZ] [--fmin HZ] [--fmax HZ]
  [--peaks N] [--kind amplitude|psd] [--min-separation HZ] [--scaling peak|rms] [--unit g|m/s^2]
  [--envelope LO:HI] [--bearing N:D_BALL_MM:D_PITCH_MM[:ANGLE_DEG] --shaft-rpm RPM|--shaft-speed
  RAD_S] [--plot PNG] [--json]``; on a free decay (a ring-down) each peak's frequency and
  damping ratio come from the time-domain fit of
  :func:`vibelab.modal.decay.free_decay_modes`; ``--envelope`` gives the envelope
  spectrum (:func:`vibelab.spectral.envelope_spectrum`) and ``--bearing`` the defect
  frequencies (:func:`vibelab.mechanics.bearing.defect_frequencies`), marked on the plot
  and named beside the peaks near their harmonics; ``--json`` prints ``{"channel",
  "unit", "fs_hz", "resolution_hz", "scaling", "peaks": [{"frequency_hz", "amplitude",
  "damping_ratio"}], "kind"}`` (and ``envelope_band_hz``, ``bearing_defect_frequencies_hz``
  ``{"BPFO", "BPFI", "BSF", "FTF"}``, ``shaft_frequency_hz`` when asked for), peaks
  strongest first. ``--peaks`` is >= 1; ``--fmin``/``--fmax``/``--min-separation``/``--resolution``
  are finite and not negative, and ``--fmin`` < ``--fmax`` when both are given.

Output paths (``--out``, ``--plot``) are checked before any work and never replace an
input of the command (:mod:`vibelab.io.output`).
"""

from __future__ import annotations

import json
import math
import os
import sys

from ..errors import printable

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the ``velocity`` and ``spectrum`` sub-commands.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What :func:`vibelab.cli.build_parser`'s ``add_subparsers()`` returned:
        ``velocity`` and ``spectrum`` are added to it.
    """
    v = subparsers.add_parser(
        "velocity",
        help="velocity of an angle (encoder) channel, filtered, with its error bound",
        description=(
            "Differentiate an angle channel [rad] (central differences, Savitzky-Golay or "
            "the quantisation-aware encoder estimator), low-pass it with a zero-phase "
            "Butterworth whose cutoff is chosen by Winter's residual analysis (--cutoff auto) "
            "or given, and report the worst-case velocity error the encoder resolution allows."
        ),
    )
    _common(v)
    v.add_argument("--cutoff", default="auto", metavar="auto|HZ|none",
                   help="low-pass cutoff [Hz], 'auto' (residual analysis, default) or 'none'")
    v.add_argument("--method", default="central", choices=("central", "savgol", "encoder"),
                   help="differentiator (default central)")
    v.add_argument("--counts-per-rev", type=float, metavar="N",
                   help="encoder counts per revolution (default: the rig's channel entry)")
    v.add_argument("--out", metavar="FILE", help="write angle and velocity (.tdms or .csv)")
    v.add_argument("--json", action="store_true", help="print the summary as JSON")
    v.set_defaults(func=_velocity)

    s = subparsers.add_parser(
        "spectrum",
        help="spectrum of a channel with its peaks (frequency, amplitude, damping ratio)",
        description=(
            "One-sided amplitude spectrum (Hann, peak or RMS scaling) or Welch PSD of a "
            "channel, and its strongest peaks with sub-bin frequency and half-power damping "
            "ratio (null when the peak is not resolved); on a free decay (ring-down) the "
            "frequency and damping come from a time-domain fit of damped exponentials. A "
            "file that stores a spectrum (X in Hz) is read as one."
        ),
    )
    _common(s)
    s.add_argument("--fmin", type=float, metavar="HZ", help="lowest frequency searched [Hz]")
    s.add_argument("--fmax", type=float, metavar="HZ", help="highest frequency searched [Hz]")
    s.add_argument("--peaks", type=int, default=5, metavar="N",
                   help="peaks to report, strongest first (default 5)")
    s.add_argument("--kind", default="amplitude", choices=("amplitude", "psd"),
                   help="amplitude spectrum (default) or Welch PSD")
    s.add_argument("--resolution", type=float, metavar="HZ",
                   help="Welch resolution for --kind psd [Hz]")
    s.add_argument("--min-separation", type=float, default=0.0, metavar="HZ",
                   help="report one peak per this band (a rippled, swept resonance) [Hz]")
    s.add_argument("--scaling", default="peak", choices=("peak", "rms"),
                   help="amplitude spectrum scaling: a sine reads its peak (default) or RMS")
    s.add_argument("--unit", choices=("g", "m/s^2"),
                   help="show an acceleration channel in g or m/s^2 (default: the file's)")
    s.add_argument("--x-unit", choices=("s", "Hz"),
                   help="the file's X column: 's' a time series, 'Hz' a stored spectrum "
                        "(default: from the header, LVM X_Dimension 'Frequency')")
    s.add_argument("--envelope", metavar="LO:HI",
                   help="envelope spectrum: band-pass LO:HI [Hz], Hilbert envelope, its "
                        "amplitude spectrum (impacts' repetition rates, bearing defects)")
    s.add_argument("--bearing", metavar="N:D_BALL_MM:D_PITCH_MM[:ANGLE_DEG]",
                   help="rolling bearing geometry (balls, ball and pitch diameter [mm], "
                        "contact angle [deg], default 0): mark its BPFO, BPFI, BSF, FTF; "
                        "needs --shaft-speed or --shaft-rpm")
    speed = s.add_mutually_exclusive_group()
    speed.add_argument("--shaft-speed", type=float, metavar="RAD_S",
                       help="shaft speed for --bearing [rad/s]")
    speed.add_argument("--shaft-rpm", type=float, metavar="RPM",
                       help="shaft speed for --bearing [rev/min]")
    s.add_argument("--plot", metavar="PNG", help="write a figure of the spectrum and peaks")
    s.add_argument("--json", action="store_true", help="print the result as JSON")
    s.set_defaults(func=_spectrum)


def _common(p) -> None:
    p.add_argument("path", metavar="PATH", help="recorded or simulated run (TDMS, LVM or CSV)")
    p.add_argument("--channel", required=True, metavar="C", help="channel to analyse")
    p.add_argument("--rig", metavar="R", help="rig.toml: canonical names and SI conversion")
    p.add_argument("--group", metavar="G", help="TDMS group (clock) to read")
    from .info import add_clock_arguments

    add_clock_arguments(p)


def _num(value):
    return None if value is None or not math.isfinite(value) else float(value)


def _read(args):
    from .. import io

    return io.read(args.path, rig=args.rig, group=args.group, channels=[args.channel],
                   fs=args.fs, time_unit=args.time_unit, db_ref=args.db_ref)


def _cutoff(text: str):
    from ..errors import ParameterError

    low = text.strip().lower()
    if low == "auto":
        return "auto"
    if low == "none":
        return None
    try:
        value = float(text)
    except ValueError:
        raise ParameterError(f"--cutoff must be 'auto', 'none' or a frequency in Hz, got "
                             f"{text!r}") from None
    if not 0.0 < value < math.inf:  # also refuses nan
        raise ParameterError(f"--cutoff must be a positive, finite frequency in Hz, got "
                             f"{text!r}", hint="e.g. --cutoff 20, or --cutoff auto")
    return value


def _check_cutoff_in_record(cutoff, rec, path) -> None:
    """A cutoff needs at least one of its periods in the record.

    Below ``1 / duration`` the Butterworth's start-up (about ``1 / f_c``) is longer than
    the record, and its design degenerates (``1e-6 Hz`` at 1 kHz makes a singular
    matrix, ``3e-6 Hz`` a velocity 27 % off): refused rather than computed.
    """
    from ..errors import ParameterError

    duration = rec.n_samples / rec.fs
    if isinstance(cutoff, float) and cutoff * duration < 1.0:
        raise ParameterError(
            f"--cutoff {cutoff:g} Hz is below 1 / duration = {1.0 / duration:.4g} Hz: the "
            f"record holds less than one period of it", path=path,
            hint="use a higher cutoff, --cutoff auto, or a longer record",
        )


def _check_number(flag, value, *, low=0.0, strict=False, hint=None) -> None:
    """Refuse a flag value that is nan, infinite or below ``low`` (or at it, ``strict``)."""
    from ..errors import ParameterError

    if value is None:
        return
    ok = math.isfinite(value) and (value > low if strict else value >= low)
    if not ok:
        rel = ">" if strict else ">="
        raise ParameterError(f"{flag} must be finite and {rel} {low:g}, got {value:g}",
                             hint=hint)


def _check_data_out(path) -> None:
    from ..errors import ParameterError
    from ..io.output import check_target

    if path is None:
        return
    if os.path.splitext(path)[1].lower() not in (".tdms", ".csv"):
        # what the message says is what is accepted (.txt would be written as CSV)
        raise ParameterError(f"--out {path!r} must end in .tdms or .csv",
                             hint="the suffix chooses the file format")
    check_target(path)


def _check_counts_per_rev(value) -> None:
    """``--counts-per-rev``: an encoder's counts per revolution, a whole number >= 1."""
    from ..errors import ParameterError

    if value is None:
        return
    if not (math.isfinite(value) and value >= 1 and float(value).is_integer()):
        raise ParameterError(f"--counts-per-rev must be a whole number >= 1, got {value:g}",
                             hint="an encoder counts whole counts per revolution, e.g. "
                                  "2400 for 600 PPR read in X4")


def _velocity(args) -> int:
    import numpy as np

    from .. import io
    from ..kinematics import velocity

    cutoff = _cutoff(args.cutoff)
    _check_counts_per_rev(args.counts_per_rev)
    _check_data_out(args.out)
    rec = _read(args)
    _check_cutoff_in_record(cutoff, rec, args.path)
    unit = rec.unit(args.channel)
    counts = args.counts_per_rev
    if counts is None and args.rig is not None:
        spec = io.load_rig(args.rig).channels.get(args.channel)
        counts = spec.counts_per_rev if spec is not None else None
    x, unit = _position(rec[args.channel], unit, counts, args)
    if unit == "m":  # a linear axis: no encoder resolution in counts per revolution
        counts = None
    est = velocity(x, rec.fs, args.method, cutoff=cutoff, counts_per_rev=counts)
    name = _velocity_name(args.channel)
    vunit = f"{unit}/s"
    fc = est.parameters["cutoff_hz"]
    bound = _num(est.max_bound) if counts is not None else None
    settled = _num(est.settled_bound) if counts is not None else None
    doc = {"channel": name, "fs_hz": rec.fs, "cutoff_hz": _num(fc), "method": args.method,
           "velocity_error_bound_rad_s": bound, "input_channel": args.channel,
           "settled_velocity_error_bound_rad_s": settled,
           "edge_samples": int(est.parameters.get("edge_samples", 0)), "out": args.out,
           "unit": vunit}
    if args.out:
        out = rec.replace(
            f"velocity({args.channel} -> {name}, method={args.method}, cutoff={fc} Hz)",
            data=_columns(x, est.values),
            channels=(args.channel, name), units=(unit, vunit),
        )
        io.write(out, args.out)
    if args.json:
        print(json.dumps(doc))
        return 0
    cut = "none" if fc is None else f"{fc:.4g} Hz"
    print(printable(f"{name} [{vunit}]: from {args.channel} at {rec.fs:g} Hz, "
                    f"method {args.method}, cutoff {cut}"))
    if bound is None:
        why = ("a linear position in m has no counts per revolution" if unit == "m"
               else "no counts per revolution" if counts is None
               else f"the filter start-up spans all {rec.n_samples} samples")
        print(f"velocity error bound: unknown ({why})")
    else:
        line = f"velocity error bound: {bound:.4g} rad/s"
        edge = est.parameters["edge_samples"]
        if settled is not None and settled < bound:
            line += f" ({settled:.4g} rad/s more than {edge} samples from the ends)"
        if np.isnan(est.bound).any():
            line += f" (none within {edge} samples of the ends: the filter start-up)"
        print(line)
    if args.out:
        print(f"written: {args.out}")
    return 0


def _velocity_name(channel: str) -> str:
    """``motor_angle`` -> ``motor_velocity``, ``carriage_position`` -> ``carriage_velocity``."""
    for tail in ("_angle", "_position"):
        if channel.endswith(tail):
            return channel[: -len(tail)] + "_velocity"
    return f"{channel}_velocity"


def _position(x, unit, counts_per_rev, args):
    """``(x, unit)`` of the channel to differentiate: an angle [rad], or a position [m].

    Counts become an angle with ``counts_per_rev`` (``--counts-per-rev`` or the rig's
    channel entry), ``counts * 2 pi / counts_per_rev``; anything else is refused,
    naming what converts it.
    """
    from ..errors import ChannelError, ParameterError
    from ..signal import counts_to_angle

    if unit == "rad":
        return x, unit
    if unit == "m":
        if args.counts_per_rev is not None:
            raise ParameterError(
                f"--counts-per-rev converts counts to an angle; channel {args.channel!r} "
                "is a position in m", path=args.path,
                hint="drop --counts-per-rev: a channel in m gives a velocity in m/s")
        return x, unit
    if unit == "count":
        if counts_per_rev is None:
            raise ChannelError(
                f"channel {args.channel!r} is in counts; velocity needs the encoder's "
                "counts per revolution to make them an angle", path=args.path,
                hint="pass --counts-per-rev N (e.g. 2400 for 600 PPR in X4), or --rig "
                     "with the channel's counts_per_rev")
        return counts_to_angle(x, counts_per_rev), "rad"
    raise ChannelError(
        f"channel {args.channel!r} is in {unit!r}; velocity needs an angle (rad, or counts "
        "with --counts-per-rev) or a position in m", path=args.path,
        hint="pass an encoder or position channel, or --rig to map and convert it")


def _columns(*cols):
    """The columns side by side in a Fortran-ordered array: each column is contiguous, so
    filling it is a straight copy and the TDMS writer takes its blocks without another."""
    import numpy as np

    out = np.empty((cols[0].size, len(cols)), order="F")
    for j, c in enumerate(cols):
        out[:, j] = c
    return out


def _spectrum(args) -> int:
    from .. import spectral
    from ..errors import ParameterError

    if args.peaks < 1:
        raise ParameterError(f"--peaks must be >= 1, got {args.peaks}",
                             hint="the number of peaks to report, e.g. 5")
    _check_number("--fmin", args.fmin, hint="the lowest frequency searched, in Hz")
    _check_number("--fmax", args.fmax, strict=True, hint="the highest frequency searched, in Hz")
    if args.fmin is not None and args.fmax is not None and not args.fmin < args.fmax:
        raise ParameterError(f"--fmin {args.fmin:g} Hz must be below --fmax {args.fmax:g} Hz",
                             hint="give the search band as --fmin < --fmax")
    _check_number("--min-separation", args.min_separation,
                  hint="0 (every peak) or a band in Hz")
    _check_number("--resolution", args.resolution, strict=True,
                  hint="the Welch resolution in Hz, e.g. 1")
    envelope = _envelope_band(args.envelope)
    bearing = _bearing_lines(args)
    if args.plot:
        from ..io.output import check_figure_target

        check_figure_target(args.plot)
    rec = _read(args)
    x, unit = acceleration_in(rec[args.channel], rec.unit(args.channel), args.unit,
                              args.channel)
    stored = stored_spectrum(rec, args.channel, args.x_unit, x, unit)
    if stored is not None and envelope is not None:
        raise ParameterError("--envelope needs a time series; the file holds a spectrum",
                             path=args.path, hint="drop --envelope, or pass --x-unit s")
    if stored is not None:
        spec = stored
    elif envelope is not None:
        spec = spectral.envelope_spectrum(x, rec.fs, envelope, scaling=args.scaling,
                                          channel=args.channel, unit=unit)
    elif args.kind == "psd":
        spec = spectral.welch_psd(x, rec.fs, resolution_hz=args.resolution,
                                  channel=args.channel, unit=unit)
    else:
        spec = spectral.amplitude_spectrum(x, rec.fs, channel=args.channel, unit=unit,
                                           scaling=args.scaling)
    found = spectral.find_peaks(
        spec, spectral.PeakCriteria(fmin=args.fmin, fmax=args.fmax,
                                    min_separation_hz=args.min_separation),
        n_peaks=args.peaks)
    peaks = list(found)[: args.peaks]
    damping_from = None
    if stored is None and envelope is None:
        peaks, damping_from = _transient_damping(peaks, x, rec.fs, args, spec)
    doc = {"channel": args.channel, "unit": spec.unit,
           "fs_hz": None if stored is not None else rec.fs,
           "resolution_hz": spec.resolution, "scaling": spec.scaling,
           "peaks": [p.to_dict() for p in peaks], "kind": spec.kind}
    if envelope is not None:
        doc["envelope_band_hz"] = list(envelope)
    if bearing is not None:
        doc["bearing_defect_frequencies_hz"] = bearing.as_dict()
        doc["shaft_frequency_hz"] = bearing.shaft_hz
    if args.plot:
        _plot(found, args, rec.fs, bearing)
    if args.json:
        print(json.dumps(doc))
        return 0
    out = sys.stdout
    what = (f"envelope spectrum of {envelope[0]:g}-{envelope[1]:g} Hz" if envelope
            else f"{spec.kind} spectrum")
    print(printable(f"{args.channel}: {what} ({spec.scaling}), {rec.fs:g} Hz, "
                    f"resolution {spec.resolution:.4g} Hz, unit {spec.unit}"), file=out)
    if bearing is not None:
        print(f"bearing defect frequencies at {bearing.shaft_hz:.4g} Hz shaft: "
              + ", ".join(f"{k} {v:.4g} Hz" for k, v in bearing.as_dict().items()), file=out)
    if damping_from:
        print(f"a free decay: {printable(damping_from)}", file=out)
    if not peaks:
        print("no peaks above the noise thresholds", file=out)
    for p in peaks:
        zeta = "-" if p.damping_ratio is None else f"{p.damping_ratio:.4g}"
        near = "" if bearing is None else _nearest_defect(p.frequency_hz, bearing,
                                                          spec.resolution)
        print(f"  {p.frequency_hz:10.4f} Hz  {p.amplitude:10.4g}  damping ratio {zeta}{near}",
              file=out)
    if args.plot:
        print(f"written: {args.plot}", file=out)
    return 0


def _envelope_band(text):
    """``--envelope LO:HI`` as ``(lo, hi)`` [Hz], or None."""
    from ..errors import ParameterError

    if text is None:
        return None
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise ParameterError(f"--envelope must be LO:HI in Hz, got {text!r}",
                             hint="e.g. --envelope 2000:4000, a band around the "
                                  "resonance the impacts excite") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise ParameterError(f"--envelope {text} must have 0 < LO < HI, finite",
                             hint="e.g. --envelope 2000:4000")
    return lo, hi


def _bearing_lines(args):
    """``--bearing`` and the shaft speed as its defect frequencies (None without)."""
    from ..errors import ParameterError
    from ..mechanics.bearing import defect_frequencies
    from ..units import RAD_S_PER_RPM

    speed = (args.shaft_speed if args.shaft_speed is not None else
             None if args.shaft_rpm is None else args.shaft_rpm * RAD_S_PER_RPM)
    if args.bearing is None:
        if speed is not None:
            raise ParameterError("--shaft-speed / --shaft-rpm are for --bearing",
                                 hint="add --bearing N:D_BALL_MM:D_PITCH_MM, or drop them")
        return None
    if speed is None:
        raise ParameterError("--bearing needs the shaft speed for its defect frequencies",
                             hint="add --shaft-rpm RPM or --shaft-speed RAD_S")
    try:
        parts = [float(v) for v in args.bearing.split(":")]
        if len(parts) not in (3, 4):
            raise ValueError
    except ValueError:
        raise ParameterError(f"--bearing must be N:D_BALL_MM:D_PITCH_MM[:ANGLE_DEG], got "
                             f"{args.bearing!r}",
                             hint="e.g. --bearing 9:7.94:39.04 for a 6205-2RS") from None
    n, d_mm, big_mm = parts[:3]
    angle = math.radians(parts[3]) if len(parts) == 4 else 0.0
    try:
        return defect_frequencies(speed, n, d_mm * 1e-3, big_mm * 1e-3, angle)
    except ParameterError as exc:
        raise ParameterError(f"--bearing {args.bearing}: {exc.message}",
                             hint="N:D_BALL_MM:D_PITCH_MM[:ANGLE_DEG], e.g. 9:7.94:39.04") \
            from None


def _nearest_defect(f, bearing, resolution) -> str:
    """``"  (BPFI x1)"`` when ``f`` is within 2 % (and two resolutions) of a harmonic 1..5
    of a defect frequency (real bearings slip by 1-2 %), else ``""``."""
    best = None
    for name, fd in bearing.as_dict().items():
        for k in range(1, 6):
            err = abs(f - k * fd)
            if err <= max(0.02 * k * fd, 2 * resolution) and (best is None or err < best[0]):
                best = (err, f"{name} x{k}")
    return "" if best is None else f"  ({best[1]})"


def stored_spectrum(rec, channel, x_unit, values, unit):
    """The channel as a Spectrum when the file holds one
    (:func:`vibelab.spectral.stored_spectrum`), else None."""
    from ..spectral import stored_spectrum as _stored

    return _stored(rec, channel, x_unit, values=values, unit=unit)


def acceleration_in(x, unit, wanted, channel):
    """``(x, unit)`` of an acceleration channel converted to ``--unit`` ``wanted``
    (:func:`vibelab.signal.convert_acceleration`), the refusal naming the flag."""
    from ..errors import ChannelError
    from ..signal import convert_acceleration

    try:
        return convert_acceleration(x, unit, wanted, channel=channel)
    except ChannelError:
        raise ChannelError(f"channel {channel!r} is in {unit!r}; --unit {wanted} needs an "
                           "acceleration in m/s^2 or g",
                           hint="convert volts with a rig (sensitivity) first, or drop --unit"
                           ) from None


def _transient_damping(peaks, x, fs, args, spec):
    """``(peaks, note)``: on a free decay the peaks of
    :func:`vibelab.modal.decay.free_decay_peaks` and what they come from; the spectral
    peaks and None on a stationary record."""
    from ..modal.decay import free_decay_peaks

    found = free_decay_peaks(x, fs, spec, peaks, fmin=args.fmin, fmax=args.fmax,
                             n_peaks=args.peaks)
    if found is None:
        return peaks, None
    return found, ("frequency and damping ratio from a time-domain fit of damped exponentials "
                   "(ESPRIT + least squares), not half-power")


def _plot(found, args, fs, bearing=None) -> None:
    """Write the figure to ``--plot`` atomically (:func:`vibelab.io.output.save_figure`);
    with ``--bearing`` its defect frequencies are dotted lines, labelled."""
    from pathlib import Path

    from matplotlib.figure import Figure

    from ..io.output import save_figure

    fig = Figure(figsize=(9, 4.5))
    ax = fig.add_subplot()
    found.plot(ax=ax)
    if args.fmin is not None or args.fmax is not None:
        ax.set_xlim(args.fmin or 0.0, args.fmax or fs / 2)
    if bearing is not None:
        lo, hi = ax.get_xlim()
        for i, (name, f) in enumerate(bearing.as_dict().items()):
            if lo <= f <= hi:
                ax.axvline(f, color=f"C{i + 4}", lw=0.9, ls=":")
                ax.annotate(f"{name} {f:.4g} Hz", (f, 0.98), xycoords=("data", "axes fraction"),
                            rotation=90, va="top", ha="right", fontsize=7, color=f"C{i + 4}")
    env = f", envelope of {args.envelope} Hz" if args.envelope else ""
    ax.set_title(f"{Path(args.path).name}: {args.channel}{env}", fontsize=9, loc="left")
    fig.tight_layout()
    save_figure(fig, args.plot, protect=[args.path], dpi=120)
