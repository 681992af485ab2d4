"""``vibelab critical-speed`` and ``vibelab modes``: predicted and measured modes.

Handlers only parse arguments, call :mod:`vibelab.modal` and print.

``--json`` holds every figure the text prints, under the text's names: for
``critical-speed`` the keys of :meth:`vibelab.modal.predict.DriveModes.to_dict` and
``rig``, ``mounting``, ``critical_permissible_speed_rad_s``,
``motor_resonant_velocities_rad_s`` and ``parameters`` (the flags and the screw
dimensions used); for ``modes`` the keys of
:meth:`vibelab.modal.estimate.RunAnalysis.to_dict` and ``tones`` (the lines set apart
from the modes), ``resonances`` (velocity, kind and where it was found) and
``threshold_db``. A ``--plot`` path is checked before the analysis.
"""

from __future__ import annotations

import json
import math
import sys

from ..errors import printable

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the ``critical-speed`` and ``modes`` sub-commands.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What :func:`vibelab.cli.build_parser`'s ``add_subparsers()`` returned:
        ``critical-speed`` and ``modes`` are added to it.
    """
    p = subparsers.add_parser(
        "critical-speed",
        help="predicted lateral, axial and torsional modes and speed limits of a rig",
        description=(
            "Lateral (whirl) critical speeds of the screw for its mounting, the permissible "
            "speed (safety factor applied once, and the DN limit), the buckling load, the "
            "axial and torsional natural frequencies against nut position and the stepper "
            "rotor's natural frequency, from the rig's [motor], [driver] and [screw]."
        ),
    )
    p.add_argument("--rig", required=True, metavar="R", help="rig.toml with a [screw] section")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--modes", type=int, default=3, metavar="N",
                   help="lateral modes to list (default 3)")
    p.add_argument("--safety-factor", type=float, default=0.8, metavar="F",
                   help="fraction of the first critical speed allowed (default 0.8, THK)")
    p.add_argument("--dn", type=float, default=70000.0, metavar="DN",
                   help="DN value [mm rpm] of the nut (default 70000, THK precision screws)")
    p.set_defaults(func=_critical_speed)

    m = subparsers.add_parser(
        "modes",
        help="modes, resonant velocities and velocities to avoid from a recorded run",
        description=(
            "Modes (frequency, damping ratio, kind) of the accelerometer channels of a run; "
            "with an encoder channel, the vibration level against shaft speed, the resonant "
            "velocities and the bands to avoid (rad/s). Modes are classified against the "
            "rig's predicted modes when --rig is given."
        ),
    )
    m.add_argument("path", metavar="PATH", help="recorded or simulated run (TDMS or CSV)")
    m.add_argument("--rig", metavar="R", help="rig.toml: channel map and predicted modes")
    m.add_argument("--group", metavar="G", help="TDMS group to read")
    from .info import add_clock_arguments

    add_clock_arguments(m)
    m.add_argument("--plot", metavar="PNG", help="write a figure of the result")
    m.add_argument("--json", action="store_true", help="print the result as JSON")
    m.add_argument("--threshold-db", type=float, default=6.0, metavar="DB",
                   help="avoid-band threshold over the baseline level (default 6 dB)")
    m.add_argument("--channel", action="append", metavar="C",
                   help="vibration channel to search (m/s^2, V or g; repeatable; default "
                        "every accel_* channel, else every channel in m/s^2 or g)")
    m.add_argument("--x-unit", choices=("s", "Hz"),
                   help="the file's X column: 's' a time series, 'Hz' a stored spectrum "
                        "(default: from the file's header)")
    m.set_defaults(func=_modes)


#: Most lateral modes ``critical-speed`` lists. Euler-Bernoulli bending theory needs a
#: half wavelength ``L / n`` well above the screw's diameter (``L / d = 61`` for the
#: thesis screw), so mode numbers in the hundreds are already outside it; the bound also
#: keeps ``--modes 100000000`` from solving for minutes until memory runs out.
MAX_MODES = 100


def _critical_speed(args) -> int:
    from ..io.manifests import load_rig
    from ..modal.predict import drive_modes

    _check_flags(args)
    rig = load_rig(args.rig)
    result = drive_modes(rig, n_modes=args.modes, safety_factor=args.safety_factor,
                         dn_value=args.dn)
    doc = result.to_dict()
    par = result.parameters
    doc.update({
        "rig": rig.name, "mounting": result.mounting,
        "critical_permissible_speed_rad_s": float(result.critical_permissible_speed_rad_s),
        "motor_resonant_velocities_rad_s": [float(v) for v in
                                            result.motor_resonant_velocities_rad_s],
        "parameters": {k: (v if isinstance(v, str) else float(v)) for k, v in par.items()},
    })
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    out = sys.stdout
    print(f"{rig.name}: {result.mounting} screw, span {par['span_m']:g} m, "
          f"root diameter {par['root_diameter_m'] * 1e3:g} mm", file=out)
    print("lateral (bending) modes, undamped, no safety factor:", file=out)
    for row in doc["lateral"]:
        print(f"  mode {row['mode']}: {row['frequency_hz']:9.2f} Hz  "
              f"{row['critical_speed_rad_s']:9.1f} rad/s  {row['critical_speed_rpm']:9.0f} rpm",
              file=out)
    print(f"permissible speed: {doc['permissible_speed_rad_s']:.1f} rad/s, the smaller of "
          f"{args.safety_factor:g} x the first critical speed "
          f"({result.critical_permissible_speed_rad_s:.1f} rad/s) and the DN limit "
          f"({doc['dn_limit_speed_rad_s']:.1f} rad/s = {args.dn:g} mm rpm / "
          f"{result.parameters['dn_diameter_m'] * 1e3:g} mm)", file=out)
    print(f"buckling load: {doc['buckling_load_n']:.0f} N (safety factor "
          f"{par['buckling_safety_factor']:g})", file=out)
    print("nut position [m]   axial [Hz]   torsional [Hz]  (axial: eq. 2.1 with the screw's "
          "mass share; torsional: first elastic mode of rotor-coupling-screw-carriage)",
          file=out)
    for a, t in zip(doc["axial"], doc["torsional"], strict=True):
        print(f"  {a['nut_position_m']:8.3f}      {_fmt(a['frequency_hz'])}   "
              f"{_fmt(t['frequency_hz'])}", file=out)
    print(f"motor natural frequency: {_fmt(doc['motor_natural_frequency_hz']).strip()} Hz "
          "(rotor + coupling + screw + carriage on the stepper's stiffness)", file=out)
    v = result.motor_resonant_velocities_rad_s
    if v.size:
        print(f"  met by the full-step rate at {v[0]:.2f} rad/s, sub-harmonics "
              + ", ".join(f"{w:.2f}" for w in v[1:]) + " rad/s", file=out)
    return 0


def _check_flags(args) -> None:
    """Refuse bad flag values by the flag's name, before any work (one line, exit 2)."""
    from ..errors import ParameterError

    if not 1 <= args.modes <= MAX_MODES:
        raise ParameterError(f"--modes must be between 1 and {MAX_MODES}, got {args.modes}",
                             hint="the number of lateral modes to list, e.g. 3; bending "
                                  "theory does not hold for high modes")
    if not 0.0 < args.safety_factor <= 1.0:  # also refuses nan
        raise ParameterError(f"--safety-factor must be in (0, 1], got {args.safety_factor:g}",
                             hint="THK and MISUMI use 0.8; 1 gives the undamped critical speed")
    if not 0.0 < args.dn < math.inf:
        raise ParameterError(f"--dn must be positive and finite, got {args.dn:g}",
                             hint="a DN value in mm x rpm, e.g. 70000 (THK precision screws)")


def _fmt(value) -> str:
    return "      n/a" if value is None or not math.isfinite(value) else f"{value:9.1f}"


def _modes(args) -> int:
    from ..modal.estimate import ResonanceCriteria, analyse_run

    if not 0.0 < args.threshold_db < math.inf:  # estimate turns this into a note, exit 0
        from ..errors import ParameterError

        raise ParameterError(f"--threshold-db must be positive and finite, got "
                             f"{args.threshold_db:g}",
                             hint="the level over the baseline that makes a band to avoid, "
                                  "e.g. 6 (dB)")
    if args.plot:
        from ..io.output import check_figure_target

        check_figure_target(args.plot)
    rig = None
    if args.rig:
        from ..io.manifests import load_rig

        rig = load_rig(args.rig)
    rec = _read_one_clock(args, rig)
    result = _stored(rec, args) or analyse_run(
        rec, rig, ResonanceCriteria(threshold_db=args.threshold_db),
        accel_channels=args.channel)
    if args.plot:
        from ..io.output import save_figure

        save_figure(result.figure(), args.plot, dpi=110)
    doc = result.to_dict()
    # the avoid-band threshold the text prints, besides the library's dict
    doc.setdefault("threshold_db", args.threshold_db)
    if result.runup is not None:
        doc.setdefault("runup_speed_range_rad_s", [float(result.runup.speed_rad_s[0]),
                                                   float(result.runup.speed_rad_s[-1])])
        doc.setdefault("lowest_resolved_speed_rad_s",
                       result.runup.parameters.get("lowest_speed_rad_s"))
    resampled = _resampled_line(rec)
    if resampled:
        doc["resampled"] = dict(rec.meta["resampled"])
        print(f"vibelab: note: {resampled}", file=sys.stderr)
    if result.note:  # a run without an encoder: say why there are no velocities
        print(f"vibelab: note: {printable(result.note)}", file=sys.stderr)
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    n_tones = sum(t["kind"] == "tone" for t in doc["tones"])
    n_lines = len(doc["tones"]) - n_tones
    print(printable(f"{args.path}: {len(doc['modes'])} mode(s), {n_tones} tone(s) set apart"
                    + (f", {n_lines} unresolved line(s)" if n_lines else "")))
    for mode in doc["modes"]:
        zeta = mode["damping_ratio"]
        z = "  n/a " if zeta is None else f"{zeta:.4f}"
        if mode["damping_std"] is not None:
            z += f" +/- {mode['damping_std']:.1g}"
        print(printable(f"  {mode['frequency_hz']:9.2f} Hz  damping {z}  {mode['kind']}  "
                        f"[{mode['channel']}, {mode['method']}]"
                        + (f": {mode['note']}" if mode.get("note") else "")))
    for tone in doc["tones"]:
        word = "tone" if tone["kind"] == "tone" else "line"
        print(printable(f"  {word} {tone['frequency_hz']:9.2f} Hz  amplitude "
                        f"{tone['amplitude']:.4g} {tone['unit']}  [{tone['channel']}]: "
                        f"{tone['reason']}"))
    for ref in doc["refused"]:
        print(printable(f"  not a mode: {ref['frequency_hz']:.2f} Hz [{ref['channel']}]: "
                        f"{ref['reason']}"))
    if result.runup is not None:
        v = ", ".join(f"{r.velocity_rad_s:.2f} (resolution {_resolution(r)}, "
                      f"{r.kind}, {r.source}"
                      + (f", order {r.order:g}" if r.order is not None else "") + ")"
                      for r in result.runup.resonances) or "none"
        print(f"resonant velocities [rad/s]: {v}")
        for e in result.runup.edge_maxima:
            print(f"  level maximum at the edge of the run ({e.velocity_rad_s:.2f} rad/s): "
                  "not a resonance, the level may rise further outside the run")
        b = ", ".join(f"[{lo:.2f}, {hi:.2f}]" for lo, hi in doc["avoid_bands_rad_s"])
        print(f"avoid bands [rad/s] (level > baseline + {args.threshold_db:g} dB): "
              f"{b or 'none'}")
        lowest = result.runup.parameters.get("lowest_speed_rad_s")
        if lowest is not None:
            print(f"analysed from {result.runup.speed_rad_s[0]:.3g} rad/s (the lowest speed "
                  f"the encoder resolves: {lowest:.3g} rad/s) to "
                  f"{result.runup.speed_rad_s[-1]:.4g} rad/s")
    if args.plot:
        print(f"written: {args.plot}")
    return 0


def _read_one_clock(args, rig):
    """The run on one clock: ``--group``'s, or every clock resampled onto the fastest.

    Without ``--group`` a file of several clocks (a 5 kHz accelerometer beside a 1 kHz
    encoder) is read whole and its slower clocks interpolated onto the fastest one
    (:func:`vibelab.recording.on_one_clock`), so the vibration can be order-tracked
    against the encoder; the output says so.
    """
    from .. import io as vio
    from ..errors import ParameterError
    from ..recording import on_one_clock

    if args.group is not None:
        return vio.read(args.path, rig=rig, group=args.group, fs=args.fs,
                        time_unit=args.time_unit, db_ref=args.db_ref)
    recs = vio.read_all(args.path, rig=rig, fs=args.fs, time_unit=args.time_unit,
                        db_ref=args.db_ref)
    if len(recs) == 1:
        return next(iter(recs.values()))
    try:
        return on_one_clock(list(recs.values()))
    except ParameterError as exc:
        raise ParameterError(exc.message, path=args.path,
                             hint=f"pass --group, one of {list(recs)}") from None


def _resampled_line(rec) -> str | None:
    """What :func:`_read_one_clock` did to the clocks, as one line (None: nothing)."""
    info = rec.meta.get("resampled")
    if not info:
        return None
    slow = ", ".join(f"{g} ({f:g} Hz)" for g, f in info["interpolated"].items())
    lo, hi = info["span_s"]
    return (f"resampled for the analysis: {slow} interpolated ({info['method']}) onto "
            f"{info['onto']}'s {info['fs_hz']:g} Hz clock, {lo:.4g} to {hi:.4g} s "
            "(pass --group to analyse one clock as recorded)")


def _stored(rec, args):
    """A :class:`RunAnalysis` of channels the file stores as spectra (X in Hz), else None."""
    from ..modal.estimate import RunAnalysis, merge_modes, modes_from_spectrum, vibration_channels
    from .signal import stored_spectrum

    channels = vibration_channels(rec, args.channel)
    specs = {c: stored_spectrum(rec, c, args.x_unit, rec[c], rec.unit(c)) for c in channels}
    if any(v is None for v in specs.values()):
        return None
    estimates = {c: modes_from_spectrum(s, channel=c) for c, s in specs.items()}
    modes = merge_modes([m for e in estimates.values() for m in e.modes])
    return RunAnalysis(tuple(modes), estimates, None,
                       "the file holds a spectrum (X in Hz): no time series, no run-up", None,
                       {"threshold_db": args.threshold_db, "accel_channels": channels,
                        "source": rec.meta.get("source"), "angle_channel": None})


def _resolution(resonance) -> str:
    """The speed resolution of a resonant velocity, as text."""
    res = resonance.speed_resolution_rad_s
    return "n/a" if res is None else f"{res:.2g}"
