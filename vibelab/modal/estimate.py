"""Measured modes of the feed drive: modes from accelerometer records, critical speeds from run-ups.

Spectra, peaks, FRFs and order tracking come from :mod:`vibelab.spectral`; this module
adds what makes them *modal*:

* :func:`estimate_modes` -- frequency, damping ratio and amplitude of each mode of one
  channel (Welch PSD, or the H1 FRF when an input channel is given), peaks picked by
  :func:`vibelab.spectral.find_peaks` and each refined by a single-mode curve fit
  (private helper :func:`_fit_mode`, see its Notes);
* :func:`runup_resonances` (a ramp) and :func:`sweep_resonances` (the plateaus of a
  stepped ``vibration_sweep``) -- vibration level and chosen orders against shaft speed
  from the encoder (:func:`vibelab.spectral.order_analysis`), the resonant velocities
  where the level rises above a running baseline by a stated threshold, and the bands
  to avoid, in rad/s;
* :func:`classify_frequency` / :func:`classify_velocity` -- which predicted mode of
  :func:`vibelab.modal.predict.drive_modes` a measured one is (motor resonance, screw
  lateral critical speed, axial, torsional, or structural);
* peaks narrower than the analysis resolution are tones (drive excitation lines), set
  apart from the modes;
* :func:`analyse_run` -- all of it for a :class:`~vibelab.recording.Recording` and a rig
  (what ``vibelab modes`` prints);
* :func:`modes_vs_position` -- measured modes against carriage position, overlaid on
  the predicted curves.

The work is split along its seams: :mod:`~vibelab.modal.modes` (modes of a channel),
:mod:`~vibelab.modal.runup` (resonances against shaft speed) and
:mod:`~vibelab.modal.classify` (which predicted mode a measured one is); this module
puts them together for a run (:func:`analyse_run`) and still exports every name.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np

from .. import spectral as sp
from .._display import Summarised, Summary
from .._validation import check_options
from ..errors import ChannelError, ParameterError
from .classify import KINDS, classify_frequency, classify_velocity
from .excitation import drive_lines, excitation_lines
from .modes import (
    _MODE_COLUMNS,
    MODE_CRITERIA,
    STORED_UNRESOLVED,
    TRANSIENT_LINE,
    UNRESOLVED_LINE,
    ModalEstimate,
    Mode,
    _mode_rows,
    _modes_frame,
    _peak_criteria,
    band_envelope,
    estimate_modes,
    line_envelope,
    modes_from_spectrum,
)
from .runup import (
    Resonance,
    ResonanceCriteria,
    RunupBlocks,
    RunupResult,
    _band_criteria,
    plateaus,
    runup_resonances,
    sweep_resonances,
)

__all__ = [
    "KINDS", "Mode", "ModalEstimate", "Resonance", "RunupResult", "RunAnalysis",
    "ModesVsPosition", "estimate_modes", "vibration_channels", "merge_modes",
    "runup_resonances", "plateaus", "sweep_resonances", "classify_frequency",
    "classify_velocity", "analyse_run", "modes_vs_position", "modes_from_spectrum",
    "MODE_CRITERIA", "ResonanceCriteria", "RunupBlocks", "TRANSIENT_LINE", "UNRESOLVED_LINE",
    "STORED_UNRESOLVED", "band_envelope", "line_envelope", "drive_lines", "excitation_lines",
    "ANALYSE_RUN_DEPRECATED", "REMOVED_IN",
]


_ANGLE_CHANNELS = ("screw_angle", "motor_angle")


@dataclass(frozen=True, eq=False, repr=False)
class RunAnalysis(Summarised):
    """What ``vibelab modes`` reports for one run."""

    modes: tuple  #: :class:`Mode` over all accelerometer channels, ascending frequency
    estimates: Mapping  #: channel -> :class:`ModalEstimate`
    runup: RunupResult | None  #: None without an encoder channel
    note: str | None  #: why there is no run-up result, if there is none
    predicted: object | None = None  #: :class:`vibelab.modal.predict.DriveModes` or None
    parameters: Mapping = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "estimates", MappingProxyType(dict(self.estimates)))
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))

    @property
    def tones(self) -> tuple:
        """Tones set apart over all channels (:class:`Mode`, kind "tone"), by frequency."""
        return tuple(sorted((t for e in self.estimates.values() for t in e.tones),
                            key=lambda m: m.frequency_hz))

    @property
    def refused(self) -> tuple:
        """``(channel, frequency_hz, reason)`` of peaks that were not taken as modes."""
        return tuple((ch, f, why) for ch, e in self.estimates.items()
                     for f, why in e.refused)

    def to_dict(self) -> dict:
        """What ``vibelab modes --json`` prints.

        ``{"modes": [...], "resonant_velocities_rad_s": [...], "avoid_bands_rad_s":
        [...], "tones": [...], "refused": [...]}`` (each mode and tone with the
        ``unit`` of its amplitude, the spectrum's: a density for a PSD, and each mode
        with its ``note``, empty unless its damping is unknown for a stated
        reason), and with a run-up ``"resonances"``
        (velocity, its speed resolution, order, frequency, kind, source) and
        ``"edge_maxima"`` (level maxima on the first or last speed point, which are
        not resonances).
        """
        doc = {"modes": [{**m.to_dict(), "unit": self._unit(m), "note": m.note}
                         for m in self.modes]}
        if self.runup is None:
            doc.update(resonant_velocities_rad_s=[], avoid_bands_rad_s=[])
        else:
            doc["resonant_velocities_rad_s"] = [
                float(v) for v in self.runup.resonant_velocities_rad_s]
            doc["avoid_bands_rad_s"] = [[float(lo), float(hi)]
                                        for lo, hi in self.runup.avoid_bands_rad_s]
        doc["tones"] = [{**t.tone_dict(), "unit": self._unit(t)} for t in self.tones]
        doc["refused"] = [{"channel": ch, "frequency_hz": float(f), "reason": why}
                          for ch, f, why in self.refused]
        if self.runup is not None:
            doc["resonances"] = [r.to_dict() for r in self.runup.resonances]
            doc["edge_maxima"] = [e.to_dict() for e in self.runup.edge_maxima]
        return doc

    def _unit(self, mode) -> str:
        """Unit of a mode's or tone's amplitude: its channel's spectrum's."""
        est = self.estimates.get(mode.channel)
        return "" if est is None else str(est.spectrum.unit)

    def _summary(self) -> Summary:
        facts = [("channels", ", ".join(self.estimates) or "none"), ("modes", len(self.modes)),
                 ("tones", len(self.tones)), ("refused", len(self.refused))]
        if self.runup is not None:
            facts.append(("resonant velocities [rad/s]", ", ".join(
                f"{v:.4g}" for v in self.runup.resonant_velocities_rad_s) or "none"))
            facts.append(("avoid [rad/s]", "; ".join(
                f"{lo:.4g}..{hi:.4g}" for lo, hi in self.runup.avoid_bands_rad_s) or "none"))
        elif self.note:
            facts.append(("note", self.note))
        source = self.parameters.get("source")
        return Summary(f"RunAnalysis{' of ' + str(source) if source else ''}", facts,
                       _MODE_COLUMNS, _mode_rows(self.modes))

    def to_frame(self):
        """One row per mode."""
        return _modes_frame(self.modes)

    def plot(self, fig=None):
        """Spectra with modes (top) and, with an encoder, level vs speed (bottom).

        Parameters
        ----------
        fig : matplotlib.figure.Figure, optional
            Figure to add the axes to (one row, two with a run-up); default None: a new
            :func:`matplotlib.pyplot.figure` 8 in wide and 3.5 in per row.
            :meth:`figure` passes a bare :class:`~matplotlib.figure.Figure`.

        Returns
        -------
        matplotlib.figure.Figure
            ``fig``, or the new figure, laid out (``tight_layout``).
        """
        from ..plot.modes import run_analysis_plot

        return run_analysis_plot(self, fig=fig)

    def figure(self):
        """:meth:`plot` on a new bare :class:`matplotlib.figure.Figure` (no GUI backend).

        Returns
        -------
        matplotlib.figure.Figure
            8 in wide, 3.5 in per row of axes; the caller saves it (the ``modes``
            command through :func:`vibelab.io.output.save_figure`, which writes it
            atomically and refuses an input as the target).
        """
        from matplotlib.figure import Figure

        rows = 2 if self.runup is not None else 1
        return self.plot(fig=Figure(figsize=(8, 3.5 * rows)))


# --------------------------------------------------------------------------- recordings
#: Units a vibration channel may be in: acceleration (SI or g) or a sensor's raw volts.
VIBRATION_UNITS = ("m/s^2", "g", "V")


def vibration_channels(rec, wanted=None) -> list[str]:
    """The channels of ``rec`` to search for modes.

    Parameters
    ----------
    rec : vibelab.Recording
        The run.
    wanted : str or sequence of str, optional
        The channels asked for (``--channel``); each must be in a unit of
        :data:`VIBRATION_UNITS`. None: every ``accel_*`` channel, else every channel
        in m/s^2 or g.

    Returns
    -------
    list of str
        Channel names, in the order asked for or of the recording.

    Raises
    ------
    ChannelError
        A channel asked for is missing or not a vibration channel, or (``wanted``
        None) the recording has no accelerometer channel.
    """
    if wanted is not None:
        wanted = [wanted] if isinstance(wanted, str) else list(wanted)
        missing = [c for c in wanted if c not in rec.channels]
        if missing:
            raise ChannelError(f"the recording has no channel {missing}",
                               path=rec.meta.get("source"),
                               hint=f"channels are {list(rec.channels)}")
        for c in wanted:
            unit = rec.units[rec.channels.index(c)]
            if unit not in VIBRATION_UNITS:
                raise ChannelError(
                    f"channel {c!r} is in {unit!r}; modes are searched in a vibration "
                    f"channel in {', '.join(VIBRATION_UNITS)}", path=rec.meta.get("source"),
                    hint="pass an accelerometer channel (a rig converts counts and volts)")
        return wanted
    found = [c for c in rec.channels if c.startswith("accel_")]
    if not found:
        found = [c for c, u in zip(rec.channels, rec.units, strict=True)
                 if u in ("m/s^2", "g")]
    if not found:
        raise ChannelError(
            "the recording has no accelerometer channel (accel_<place>_<axis>, or any "
            "channel in m/s^2 or g)",
            path=rec.meta.get("source"),
            hint=f"channels are {list(rec.channels)}; name one with --channel or map one "
                 "in the rig's [channels]",
        )
    return found


def merge_modes(modes, tolerance: float = 0.02) -> list:
    """One mode per frequency cluster across channels: the strongest in each.

    Parameters
    ----------
    modes : iterable of Mode
        The modes found in every channel.
    tolerance : float, optional
        Relative distance ``|f - f_kept| / f_kept`` within which a weaker mode is the
        same mode as a stronger one already kept. [1]

    Returns
    -------
    list of Mode
        The strongest mode of each cluster, by rising frequency.
    """
    out = []
    for m in sorted(modes, key=lambda m: -m.amplitude):
        if all(abs(m.frequency_hz - o.frequency_hz) > tolerance * o.frequency_hz for o in out):
            out.append(m)
    return sorted(out, key=lambda m: m.frequency_hz)


#: Keywords :func:`analyse_run` took before its option objects, and what replaces each;
#: they still work with a DeprecationWarning and go in vibelab 0.2.
ANALYSE_RUN_DEPRECATED = MappingProxyType({
    "threshold_db": "criteria=ResonanceCriteria(threshold_db=...)",
    "orders": "criteria=ResonanceCriteria(orders=...) with step_order=False",
    "tolerance": "criteria=ResonanceCriteria(tolerance=...)",
    "fmin": "peak_criteria=PeakCriteria(fmin=...)",
    "fmax": "peak_criteria=PeakCriteria(fmax=...)",
    "revs_per_block": "blocks=RunupBlocks(revs_per_block=...)",
})


#: The release in which the deprecated keywords of :func:`analyse_run` are removed.
REMOVED_IN = "0.2"


def _old_keywords(deprecated, criteria, peak_criteria, blocks, step_order):
    """The option objects that the deprecated keywords of :func:`analyse_run` stand for."""
    unknown = sorted(set(deprecated) - set(ANALYSE_RUN_DEPRECATED))
    if unknown:
        raise TypeError(f"analyse_run() got unexpected keyword argument(s) {unknown}")
    for name in deprecated:
        warnings.warn(f"analyse_run({name}=...) is deprecated and is removed in vibelab "
                      f"{REMOVED_IN}; pass {ANALYSE_RUN_DEPRECATED[name]}",
                      DeprecationWarning, stacklevel=3)
    band = {k: deprecated[k] for k in ("threshold_db", "orders", "tolerance") if k in deprecated}
    peak = {k: deprecated[k] for k in ("fmin", "fmax") if k in deprecated}
    for given, obj, arg in ((band, criteria, "criteria"), (peak, peak_criteria, "peak_criteria"),
                            ({"revs_per_block": 1} if "revs_per_block" in deprecated else {},
                             blocks, "blocks")):
        if given and obj is not None:
            raise ParameterError(f"{', '.join(sorted(given))} given with {arg}=; they are "
                                 f"fields of {arg}", hint=f"set them in {arg} only")
    if band:
        criteria = ResonanceCriteria(**band)
        if "orders" in band:
            step_order = False
    if peak:
        peak_criteria = replace(MODE_CRITERIA, **peak)
    if "revs_per_block" in deprecated:
        blocks = RunupBlocks(revs_per_block=deprecated["revs_per_block"])
    return criteria, peak_criteria, blocks, step_order


def analyse_run(
    rec,
    rig=None,
    criteria: ResonanceCriteria | None = None,
    peak_criteria: sp.PeakCriteria | None = None,
    *,
    blocks: RunupBlocks | None = None,
    accel_channels=None,
    input_channel: str | None = None,
    angle_channel: str | None = None,
    n_modes: int | None = None,
    resolution_hz: float | None = None,
    step_order: bool = True,
    **deprecated,
) -> RunAnalysis:
    """Modes, resonant velocities and avoid bands of one recorded or simulated run.

    Parameters
    ----------
    rec : vibelab.recording.Recording
        With one or more ``accel_*`` channels (m/s^2) and, for velocities, an encoder
        angle (``screw_angle`` or ``motor_angle``, rad).
    rig : vibelab.rig.Rig, optional
        For classification against :func:`vibelab.modal.predict.drive_modes` (needs a
        ``[screw]``; a rig without one classifies nothing).
    criteria : ResonanceCriteria, optional
        What makes a resonance against shaft speed: the avoid-band threshold over the
        baseline, the orders tracked, the classification tolerance...; default
        ``ResonanceCriteria()`` (6 dB, 1x and 2x, 10 %).
    peak_criteria : vibelab.spectral.PeakCriteria, optional
        What makes a mode's peak (band, thresholds); default :data:`MODE_CRITERIA`. The
        drive's lines at the speeds the encoder shows held are left out unless it
        names its own ``exclude``.
    blocks : RunupBlocks, optional
        How a ramp is cut into speed points (:func:`runup_resonances`); default
        ``RunupBlocks()``.
    accel_channels : str or sequence of str, optional
        Default: every ``accel_*`` channel.
    input_channel : str, optional
        Excitation channel; modes then come from the FRF.
    angle_channel : str, optional
        Default ``screw_angle``, else ``motor_angle``.
    n_modes, resolution_hz
        See :func:`estimate_modes`.
    step_order : bool
        For a ramp, also track the full-step order (the rig's ``steps_per_rev``, 200
        without a rig), whose resonances are the low-speed ones, besides
        ``criteria.orders`` (a stepped sweep keeps ``criteria.orders``: its order peaks
        may rest on single plateaus, too few points to tell a step-rate resonance from
        scatter).
    **deprecated
        The keywords of :data:`ANALYSE_RUN_DEPRECATED` (``threshold_db``, ``orders``,
        ``tolerance``, ``fmin``, ``fmax``, ``revs_per_block``), taken with a
        DeprecationWarning until vibelab 0.2.

    Returns
    -------
    RunAnalysis
        ``runup`` is None and ``note`` says why when the run has no encoder channel
        or the shaft does not turn enough for order tracking. A run whose
        ``command_velocity`` holds five or more plateaus (a stepped ``vibration_sweep``)
        is analysed plateau by plateau (:func:`sweep_resonances`), any other in speed
        blocks (:func:`runup_resonances`).

    Raises
    ------
    ParameterError
        A ``rig`` that is not a Rig, an option object of the wrong type, or a
        deprecated keyword given with the option object it belongs to.
    ChannelError
        A channel asked for that the recording lacks.
    """
    if rig is not None and not hasattr(rig, "screw"):
        raise ParameterError(f"rig must be a vibelab.rig.Rig or None, got "
                             f"{type(rig).__name__}",
                             hint="option objects follow it: analyse_run(rec, rig, criteria) "
                                  "or analyse_run(rec, criteria=...)")
    if deprecated:
        criteria, peak_criteria, blocks, step_order = _old_keywords(
            deprecated, criteria, peak_criteria, blocks, step_order)
    # Checked here, before the run-up step turns data problems into a note: a bad
    # option is the caller's mistake, not a property of the run.
    criteria = _band_criteria(criteria)
    peak_criteria = _peak_criteria(peak_criteria, MODE_CRITERIA)
    blocks = check_options(blocks, RunupBlocks, "blocks", default=RunupBlocks(),
                           hint="e.g. RunupBlocks(method='order blocks')")
    threshold_db, tolerance = criteria.threshold_db, criteria.tolerance
    step = None
    if step_order:
        motor = getattr(rig, "motor", None)
        step = int(motor.steps_per_rev) if motor is not None else 200
    predicted = None
    if rig is not None:
        if rig.screw is not None:
            from .predict import drive_modes

            predicted = drive_modes(rig)
    channels = vibration_channels(rec, accel_channels)
    angle_name = angle_channel or next((c for c in _ANGLE_CHANNELS if c in rec.channels), None)
    lines = None
    if angle_name is not None and angle_name in rec.channels:
        # the stepper's lines at the speeds the encoder shows held: tones, not modes
        motor, driver = getattr(rig, "motor", None), getattr(rig, "driver", None)
        lines = drive_lines(rec[angle_name], rec.fs,
                            steps_per_rev=int(getattr(motor, "steps_per_rev", 200) or 200),
                            microsteps=int(getattr(driver, "microsteps", 1) or 1))
        if lines is not None and peak_criteria.exclude is None:
            peak_criteria = replace(peak_criteria, exclude=lines)
    inp = None
    if input_channel is not None:
        if input_channel not in rec.channels:
            raise ChannelError(f"the recording has no input channel {input_channel!r}",
                               hint=f"channels are {list(rec.channels)}")
        inp = rec.data[:, rec.channels.index(input_channel)]
    estimates, modes = {}, []
    for ch in channels:
        i = rec.channels.index(ch)
        est = estimate_modes(rec.data[:, i], rec.fs, peak_criteria, excitation=inp,
                             n_modes=n_modes, resolution_hz=resolution_hz, channel=ch,
                             unit=rec.units[i])
        estimates[ch] = est
        modes += [replace(m, kind=classify_frequency(m.frequency_hz, predicted, tolerance),
                          channel=ch) for m in est.modes]
    modes = merge_modes(modes)
    runup, note = None, None
    if angle_name is None:
        note = ("the run has no encoder channel (screw_angle or motor_angle), so the shaft "
                "speed is unknown and no resonant velocities can be given")
    elif angle_name not in rec.channels:
        raise ChannelError(f"the recording has no channel {angle_name!r}",
                           hint=f"channels are {list(rec.channels)}")
    else:
        ia = rec.channels.index(angle_name)
        ix = rec.channels.index(channels[0]) if len(channels) == 1 else \
            rec.channels.index(max(channels, key=lambda c: float(
                np.std(rec.data[:, rec.channels.index(c)]))))
        x, ang = rec.data[:, ix], rec.data[:, ia]
        cmd = (rec.data[:, rec.channels.index("command_velocity")]
               if "command_velocity" in rec.channels else None)
        try:
            if cmd is not None and len(plateaus(cmd, rec.fs)) >= 5:
                runup = sweep_resonances(x, ang, cmd, rec.fs, criteria, predicted=predicted,
                                         unit=rec.units[ix])
            else:
                if step is not None and step not in criteria.orders:
                    # a ramp passes the low-speed step-rate ones
                    criteria = replace(criteria, orders=(*criteria.orders, step))
                runup = runup_resonances(x, ang, rec.fs, criteria, blocks=blocks,
                                         predicted=predicted, unit=rec.units[ix])
        except ParameterError as exc:
            note = f"no run-up analysis on {angle_name}: {exc.message}"
    return RunAnalysis(tuple(modes), estimates, runup, note, predicted, {
        "threshold_db": threshold_db, "accel_channels": channels, "criteria": criteria,
        "peak_criteria": peak_criteria, "blocks": blocks,
        "source": rec.meta.get("source"),
        "level_channel": None if runup is None else rec.channels[ix],
        "angle_channel": angle_name, "input_channel": input_channel, "tolerance": tolerance,
        "held_speeds_rad_s": [] if lines is None else list(lines.parameters["held_speeds_rad_s"]),
        "resampled": rec.meta.get("resampled"),
    })


# --------------------------------------------------------------------------- vs position
@dataclass(frozen=True, eq=False, repr=False)
class ModesVsPosition(Summarised):
    """Measured modes at several carriage positions, with the predicted curves."""

    nut_positions_m: np.ndarray  #: [m]
    estimates: tuple  #: one :class:`ModalEstimate` (or sequence of Mode) per position
    predicted: object | None = None  #: DriveModes, for the overlay

    def _summary(self) -> Summary:
        rows = [(float(x), m.frequency_hz, m.damping_ratio, m.kind)
                for x, est in zip(self.nut_positions_m, self.estimates, strict=True)
                for m in getattr(est, "modes", est)]
        return Summary("ModesVsPosition", [("positions", len(self.nut_positions_m))],
                       ("nut position [m]", "frequency [Hz]", "damping ratio", "kind"), rows)

    def to_frame(self):
        """One row per (position, mode)."""
        import pandas as pd

        rows = []
        for x, est in zip(self.nut_positions_m, self.estimates, strict=True):
            for m in getattr(est, "modes", est):
                rows.append({"nut_position_m": float(x), "frequency_hz": m.frequency_hz,
                             "damping_ratio": m.damping_ratio, "kind": m.kind})
        return pd.DataFrame(rows, columns=["nut_position_m", "frequency_hz",
                                           "damping_ratio", "kind"])

    def plot(self, ax=None):
        """Predicted curves (lines) with measured modes (markers); returns the axes.

        Each measured mode as an ``x`` at its nut position [m] and frequency [Hz], over
        :meth:`vibelab.modal.predict.DriveModes.plot` of :attr:`predicted` when there
        is one.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on; default None: a new figure with one axes
            (:func:`matplotlib.pyplot.subplots`).

        Returns
        -------
        matplotlib.axes.Axes
            ``ax``, or the new axes, drawn on.
        """
        from ..plot.modes import modes_vs_position_plot

        return modes_vs_position_plot(self, ax=ax)


def modes_vs_position(nut_positions_m: Sequence[float], estimates: Sequence,
                      predicted=None, tolerance: float = 0.1) -> ModesVsPosition:
    """Collect measured modes against carriage (nut) position for comparison with theory.

    Parameters
    ----------
    nut_positions_m : sequence of float
        Nut position of each measurement, from the motor-end support. [m]
    estimates : sequence
        One :class:`ModalEstimate` (or sequence of :class:`Mode`) per position.
    predicted : DriveModes, optional
        ``drive_modes(rig, nut_positions_m=...)``; the modes are classified against it.
    tolerance : float
        Classification tolerance. [1]

    Returns
    -------
    ModesVsPosition
    """
    x = np.asarray(nut_positions_m, dtype=np.float64)
    if x.ndim != 1 or x.size != len(estimates):
        raise ParameterError(
            f"{x.size} positions for {len(estimates)} estimates; give one position each")
    out = []
    for est in estimates:
        modes = tuple(getattr(est, "modes", est))
        out.append(tuple(Mode(m.frequency_hz, m.damping_ratio, m.amplitude,
                              classify_frequency(m.frequency_hz, predicted, tolerance)
                              if predicted is not None else m.kind, m.channel)
                         for m in modes))
    return ModesVsPosition(x, tuple(out), predicted)
