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
"""

from __future__ import annotations

import math
import numbers
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np

from .. import spectral as sp
from .._display import Summary
from .._validation import (
    channel_input,
    check_fs,
    check_int,
    check_options,
    check_positive,
    check_range,
    check_signal,
    is_recording,
    named_channel,
    recording_channel,
)
from ..errors import ChannelError, ParameterError

__all__ = [
    "KINDS",
    "Mode",
    "ModalEstimate",
    "Resonance",
    "RunupResult",
    "RunAnalysis",
    "ModesVsPosition",
    "estimate_modes",
    "vibration_channels",
    "merge_modes",
    "runup_resonances",
    "plateaus",
    "sweep_resonances",
    "classify_frequency",
    "classify_velocity",
    "analyse_run",
    "modes_vs_position",
    "modes_from_spectrum",
    "MODE_CRITERIA",
    "ResonanceCriteria",
    "RunupBlocks",
    "TRANSIENT_LINE",
    "UNRESOLVED_LINE",
    "STORED_UNRESOLVED",
    "band_envelope",
    "line_envelope",
    "drive_lines",
    "ANALYSE_RUN_DEPRECATED",
    "REMOVED_IN",
]

#: Classes a measured mode is put in (``"unclassified"`` when there is no prediction).
KINDS = ("motor_resonance", "lateral_critical_speed", "lateral", "axial", "torsional",
         "structural", "unclassified")

_ANGLE_CHANNELS = ("screw_angle", "motor_angle")


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class Mode:
    """One identified mode."""

    frequency_hz: float  #: natural (peak) frequency [Hz]
    damping_ratio: float | None  #: viscous damping ratio, None if not resolved [1]
    amplitude: float  #: fitted peak value, in the spectrum's unit (density for a PSD)
    kind: str = "unclassified"  #: one of :data:`KINDS` (``"tone"`` for a line set apart)
    channel: str = ""  #: channel the mode was found in
    frequency_std_hz: float | None = None  #: one-sigma uncertainty (free-decay fit) [Hz]
    damping_std: float | None = None  #: one-sigma uncertainty of the damping ratio [1]
    damping_ratio_logdec: float | None = None  #: log-decrement cross-check [1]
    method: str = "psd"  #: "free decay" (time-domain fit), "psd" or "frf" (spectral fit)
    note: str = ""  #: why a tone was set apart ("constant amplitude", "on the 1x line"...)

    def to_dict(self) -> dict:
        """The keys ``vibelab modes --json`` prints for a mode.

        ``frequency_hz``, ``damping_ratio``, ``kind``, ``channel``, ``amplitude``,
        ``frequency_std_hz``, ``damping_std``, ``damping_ratio_logdec``, ``method``
        (None where not known).
        """
        return {"frequency_hz": float(self.frequency_hz),
                "damping_ratio": _opt(self.damping_ratio), "kind": self.kind,
                "channel": self.channel, "amplitude": float(self.amplitude),
                "frequency_std_hz": _opt(self.frequency_std_hz),
                "damping_std": _opt(self.damping_std),
                "damping_ratio_logdec": _opt(self.damping_ratio_logdec),
                "method": self.method}

    def tone_dict(self) -> dict:
        """A line set apart: ``frequency_hz``, ``amplitude``, ``channel``, ``reason``,
        ``kind`` (``"tone"``, or ``"unresolved line"`` for a peak of a stored spectrum
        too narrow to measure, which may be a tone or a lightly damped mode)."""
        return {"frequency_hz": float(self.frequency_hz), "amplitude": float(self.amplitude),
                "channel": self.channel, "reason": self.note, "kind": self.kind}


def _opt(value):
    return None if value is None or not math.isfinite(value) else float(value)


def _mode_rows(modes, tones=()):
    """Table rows of modes and tones for a summary."""
    return [(m.frequency_hz, m.damping_ratio, m.amplitude, m.kind, m.channel, m.method,
             m.note) for m in (*modes, *tones)]


_MODE_COLUMNS = ("frequency [Hz]", "damping ratio", "amplitude", "kind", "channel", "method",
                 "note")


def _modes_frame(modes):
    import pandas as pd

    cols = list(Mode.__dataclass_fields__)
    return pd.DataFrame([{c: getattr(m, c) for c in cols} for m in modes], columns=cols)


@dataclass(frozen=True, eq=False)
class ModalEstimate:
    """Modes of one channel, with the spectrum and the peaks they came from."""

    modes: tuple  #: :class:`Mode`, ascending frequency
    spectrum: sp.Spectrum  #: PSD or FRF that was searched
    peaks: sp.Peaks  #: raw peaks from :func:`vibelab.spectral.find_peaks`
    parameters: Mapping = field(default_factory=dict)
    tones: tuple = ()  #: lines set apart (kind "tone", ``note`` says why), not modes
    refused: tuple = ()  #: ``(frequency_hz, reason)`` of peaks that are not modes

    def __post_init__(self):
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))

    def __len__(self):
        return len(self.modes)

    @property
    def frequencies_hz(self) -> np.ndarray:
        """[Hz]"""
        return np.array([m.frequency_hz for m in self.modes])

    @property
    def damping_ratios(self) -> np.ndarray:
        """NaN where not resolved. [1]"""
        return np.array([np.nan if m.damping_ratio is None else m.damping_ratio
                         for m in self.modes])

    def _summary(self) -> Summary:
        spec = self.spectrum
        cols = (*_MODE_COLUMNS[:2], f"amplitude [{spec.unit or '1'}]", *_MODE_COLUMNS[3:])
        return Summary(f"ModalEstimate of {spec.channel or '(unnamed)'}",
                       [("source", self.parameters.get("source", spec.kind)),
                        ("resolution [Hz]", spec.resolution), ("modes", len(self.modes)),
                        ("tones", len(self.tones)), ("refused", len(self.refused))],
                       cols, _mode_rows(self.modes, self.tones))

    def __repr__(self) -> str:
        return self._summary().text()

    def _repr_html_(self) -> str:
        return self._summary().html()

    def to_frame(self):
        """One row per mode."""
        return _modes_frame(self.modes)

    def plot(self, ax=None):
        """The spectrum with the identified modes marked; returns the axes.

        :meth:`vibelab.spectral.Spectrum.plot` of :attr:`spectrum`, the modes as dashed
        and the tones as dotted vertical lines, and a table of them beside the axes.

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
        from ..plot.modes import modal_estimate_plot

        return modal_estimate_plot(self, ax=ax)


@dataclass(frozen=True)
class Resonance:
    """A resonance passed in a run-up."""

    velocity_rad_s: float  #: shaft speed at the level maximum [rad/s]
    excess_db: float  #: level over the baseline there [dB]
    order: float | None  #: the tracked order strongest at the peak [1]
    frequency_hz: float | None  #: order x speed / 2 pi, the vibration frequency [Hz]
    kind: str = "unclassified"  #: one of :data:`KINDS`
    source: str = "level"  #: where it was found: "level" or "order <k>"
    speed_resolution_rad_s: float | None = None  #: speed span of the point it is read at [rad/s]

    def to_dict(self) -> dict:
        """``velocity_rad_s``, ``speed_resolution_rad_s``, ``excess_db``, ``order``,
        ``frequency_hz``, ``kind``, ``source``."""
        return {"velocity_rad_s": float(self.velocity_rad_s),
                "speed_resolution_rad_s": _opt(self.speed_resolution_rad_s),
                "excess_db": float(self.excess_db), "order": _opt(self.order),
                "frequency_hz": _opt(self.frequency_hz), "kind": self.kind,
                "source": self.source}


@dataclass(frozen=True, eq=False)
class RunupResult:
    """Vibration level against shaft speed, resonances and avoid bands of a run-up."""

    speed_rad_s: np.ndarray  #: block shaft speeds (absolute) [rad/s]
    level: np.ndarray  #: overall RMS per block [unit]
    baseline: np.ndarray  #: running-median baseline of the level [unit]
    orders: np.ndarray  #: tracked orders [1]
    order_amplitudes: np.ndarray  #: (n_blocks, n_orders) [unit]
    resonances: tuple  #: :class:`Resonance`, ascending speed
    avoid_bands_rad_s: np.ndarray  #: (n_bands, 2) [lo, hi] [rad/s]
    threshold_db: float  #: level over baseline that defines a band [dB]
    unit: str = ""
    parameters: Mapping = field(default_factory=dict)
    speed_resolution_rad_s: np.ndarray | None = None  #: per point [rad/s]
    edge_maxima: tuple = ()  #: :class:`Resonance` whose maximum sits on the first/last point

    def __post_init__(self):
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))

    @property
    def resonant_velocities_rad_s(self) -> np.ndarray:
        """[rad/s]"""
        return np.array([r.velocity_rad_s for r in self.resonances])

    @property
    def excess_db(self) -> np.ndarray:
        """Level over baseline per block. [dB]"""
        return 20.0 * np.log10(self.level / self.baseline)

    def _summary(self) -> Summary:
        facts = [("points", self.speed_rad_s.size), ("threshold [dB]", self.threshold_db)]
        if self.speed_rad_s.size:
            facts.append(("speed [rad/s]", f"{self.speed_rad_s.min():.4g}.."
                                           f"{self.speed_rad_s.max():.4g}"))
        facts.append(("avoid [rad/s]", "; ".join(f"{lo:.4g}..{hi:.4g}" for lo, hi
                                                 in self.avoid_bands_rad_s) or "none"))
        rows = [(r.velocity_rad_s, r.speed_resolution_rad_s, r.excess_db, r.order,
                 r.frequency_hz, r.kind, r.source) for r in self.resonances]
        rows += [(r.velocity_rad_s, r.speed_resolution_rad_s, r.excess_db, r.order,
                  r.frequency_hz, "edge maximum", r.source) for r in self.edge_maxima]
        channel = self.parameters.get("channel") or ""
        return Summary(f"RunupResult{' of ' + channel if channel else ''} "
                       f"[{self.unit or '1'}]", facts,
                       ("velocity [rad/s]", "resolution [rad/s]", "excess [dB]", "order",
                        "frequency [Hz]", "kind", "source"), rows)

    def __repr__(self) -> str:
        return self._summary().text()

    def _repr_html_(self) -> str:
        return self._summary().html()

    def to_frame(self):
        """One row per block: speed, level, baseline, excess, order amplitudes."""
        import pandas as pd

        cols = {"speed_rad_s": self.speed_rad_s, "level": self.level,
                "baseline": self.baseline, "excess_db": self.excess_db}
        for j, o in enumerate(self.orders):
            cols[f"order_{o:g}"] = self.order_amplitudes[:, j]
        return pd.DataFrame(cols)

    def plot(self, ax=None):
        """Level, baseline, threshold and avoid bands against speed; returns the axes.

        Log level [unit] against shaft speed [rad/s]: the overall level, its baseline,
        baseline + ``threshold_db``, each tracked order, the avoid bands shaded and the
        resonances as dashed lines, with a table of them beside the axes.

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
        from ..plot.modes import runup_plot

        return runup_plot(self, ax=ax)


@dataclass(frozen=True, eq=False)
class RunAnalysis:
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

    def __repr__(self) -> str:
        return self._summary().text()

    def _repr_html_(self) -> str:
        return self._summary().html()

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


# --------------------------------------------------------------------------- mode fit
def _fit_mode(freq, power, f0, zeta0, resolution):
    """Refine one mode by a least-squares fit of a single-mode response to a power spectrum.

    Model, in the band ``f0 +- 5`` half-power bandwidths (at least +- 20 resolutions),
    fitted to ``log(power)``::

        P(f) = c |1 / (1 - r^2 + 2 i zeta r) + rho|^2 + b,     r = f / f_n

    ``rho`` is the residual of the other modes (real: they are mass- or stiffness-line
    below or above resonance), which adds coherently when one input drives all modes,
    and ``b >= 0`` an incoherent floor. Without ``rho`` a neighbour's tail skews the
    peak; the plain half-power points of a noisy Welch estimate bias ``zeta`` low (the
    first bin under half power is taken). This is modal curve fitting (Ewins,
    *Modal Testing*, 2nd ed., sec. 4.3-4.4, single-DOF fit with residual terms),
    not a spectral estimator; the spectrum and the peak come from vibelab.spectral.

    Returns ``(f_n, zeta, peak)`` or None if the fit failed or left the band.
    """
    from scipy.optimize import least_squares

    half_bw = max(zeta0 * f0, 2.0 * resolution)
    lo, hi = f0 - 5.0 * 2.0 * half_bw, f0 + 5.0 * 2.0 * half_bw
    lo, hi = min(lo, f0 - 20 * resolution), max(hi, f0 + 20 * resolution)
    m = (freq > max(lo, 0.0)) & (freq < hi) & (power > 0)
    if np.count_nonzero(m) < 8:
        return None
    ff, lp = freq[m], np.log(power[m])
    p0 = float(np.interp(f0, ff, np.exp(lp)))
    lc0 = math.log(p0 * (2.0 * zeta0) ** 2)
    tiny = np.finfo(float).tiny

    def residual(q):
        fn, zeta, lc, rho, lb = q
        r = ff / fn
        h2 = np.abs(1.0 / (1.0 - r * r + 2j * zeta * r) + rho) ** 2
        return np.logaddexp(lc + np.log(np.maximum(h2, tiny)), lb) - lp

    start = [f0, zeta0, lc0, 0.0, lc0 - 12.0]
    bounds = ([ff[0], 1e-5, -np.inf, -50.0, -np.inf], [ff[-1], 0.5, np.inf, 50.0, np.inf])
    try:
        res = least_squares(residual, start, bounds=bounds, x_scale="jac")
    except (ValueError, np.linalg.LinAlgError):  # pragma: no cover - degenerate band
        return None
    fn, zeta, lc, rho, _ = res.x
    if not (res.success and ff[0] < fn < ff[-1]):
        return None
    peak = math.exp(lc) * abs(1.0 / (2j * zeta) + rho) ** 2
    return float(fn), float(zeta), float(peak)


# --------------------------------------------------------------------------- modes
def _bins_above_half(power, k):
    """Number of contiguous bins around bin k whose power exceeds power[k] / 2."""
    half = 0.5 * power[k]
    lo = k
    while lo > 0 and power[lo - 1] > half:
        lo -= 1
    hi = k
    while hi < power.size - 1 and power[hi + 1] > half:
        hi += 1
    return hi - lo + 1


def band_envelope(x, fs: float, frequency_hz: float, bandwidth_hz: float):
    """Amplitude envelope of ``x`` in a narrow band around ``frequency_hz``.

    Parameters
    ----------
    x : array_like, shape (n,)
        The record. [unit]
    fs : float
        Sample rate. [Hz]
    frequency_hz : float
        Centre of the band, below the Nyquist frequency. [Hz]
    bandwidth_hz : float
        Half-width of the band (the low-pass cutoff after demodulation). [Hz]

    Returns
    -------
    (times, envelope) : ndarray, ndarray
        Sample times of the decimated envelope [s] and the amplitude of the band's
        content [unit] (a sine ``A cos(2 pi f t)`` in the band reads ``A``).

    Notes
    -----
    Complex demodulation: ``y = 2 LP{x exp(-2 pi i f t)}`` with a zero-phase 4th-order
    Butterworth low-pass at ``bandwidth_hz``, decimated to about ``10 x bandwidth_hz``;
    ``|y|`` is the envelope of the band.

    References
    ----------
    .. [1] J. S. Bendat and A. G. Piersol, *Random Data*, 4th ed., Wiley 2010, sec. 13.2
       (complex demodulation and the envelope of a narrow-band signal).
    """
    from scipy import signal as _sig

    xv = check_signal(x)
    fs = check_fs(fs)
    f = float(frequency_hz)
    bw = min(float(bandwidth_hz), 0.45 * f, 0.45 * (0.5 * fs - f)) if 0 < f < fs / 2 else 0.0
    if not bw > 0:
        raise ParameterError(f"band {frequency_hz!r} +- {bandwidth_hz!r} Hz must lie between "
                             f"0 Hz and the Nyquist frequency {fs / 2:g} Hz")
    t = np.arange(xv.size) / fs
    y = (xv - xv.mean()) * np.exp(-2j * math.pi * f * t)
    sos = _sig.butter(4, bw, fs=fs, output="sos")
    yb = 2.0 * (_sig.sosfiltfilt(sos, y.real) + 1j * _sig.sosfiltfilt(sos, y.imag))
    dec = max(1, int(fs / (10.0 * bw)))
    return t[::dec], np.abs(yb[::dec])


def line_envelope(x, fs: float, frequency_hz: float, resolution_hz: float, *,
                  tolerance_db: float = 2.0, fraction: float = 0.8,
                  burst_db: float = 20.0) -> str:
    """How a spectral line's amplitude behaves in time: ``"steady"``, ``"transient"`` or
    ``"fluctuating"``.

    Parameters
    ----------
    x : array_like, shape (n,)
        The record. [unit]
    fs : float
        Sample rate. [Hz]
    frequency_hz : float
        The line's frequency. [Hz]
    resolution_hz : float
        The spectrum's resolution; the band is two resolutions either side. [Hz]
    tolerance_db : float
        How far from their median level a steady line's envelope samples stay. [dB]
    fraction : float
        Share of the time the line is present that must lie within ``tolerance_db``. [1]
    burst_db : float
        How far a transient's envelope maximum stands above its median over the
        record. [dB]

    Returns
    -------
    str
        ``"steady"``: a tone, an excitation line held at one frequency (a drive order at
        a held speed, mains), whose band envelope (:func:`band_envelope`) is flat while
        it lasts. ``"transient"``: a response that comes and goes, standing far above
        its own level elsewhere (a mode excited as an order passes it, a burst, a
        ring-down). ``"fluctuating"``: neither (the band of a random response, whose
        envelope scatters, or a line too weak over the noise to tell).

    Notes
    -----
    The envelope is smoothed by a running mean over ``1 / resolution_hz``; the line
    is present where it stands within 6 dB of its maximum. It is steady when it is
    present for at least ``4 / resolution_hz`` in all, or half the record when that
    is shorter (a line the spectrum resolves as narrower than its resolution lasted
    that long), and at least ``fraction`` of that time within ``tolerance_db`` of the
    median level there. Otherwise it is transient when its maximum stands more than
    ``burst_db`` over the median of the whole smoothed envelope: a resonance met in
    passing is near its peak only briefly, a ring-down falls evenly through its
    6 dB (half of it within 1.5 dB of the median) and far below it later, while the
    smoothed envelope of stationary band noise stays within about 10 dB of its median.
    """
    t, env = band_envelope(x, fs, frequency_hz, 2.0 * float(resolution_hz))
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0 / fs
    # the filter's start-up at both ends, and the smoothing: at most a tenth and a fifth
    # of a short record
    edge = max(1, min(int(round(0.5 / (resolution_hz * dt))), env.size // 10))
    env = env[edge:-edge] if env.size > 4 * edge else env
    w = max(1, min(int(round(1.0 / (resolution_hz * dt))), env.size // 5))
    smooth = np.convolve(env, np.ones(w) / w, mode="valid") if env.size > w else env
    top = float(np.max(smooth))
    if not top > 0:
        return "fluctuating"
    present = smooth[smooth >= 0.5 * top]
    if present.size * dt >= min(4.0 / resolution_hz, 0.5 * smooth.size * dt):
        level = 20 * np.log10(present)
        med = float(np.median(level))
        if np.mean(np.abs(level - med) <= tolerance_db) >= fraction:
            return "steady"
    median = float(np.median(smooth))
    if not median > 0 or 20 * math.log10(top / median) > burst_db:
        return "transient"
    return "fluctuating"


def drive_lines(angle, fs: float | str | None = None, *, steps_per_rev: int = 200,
                microsteps: int = 1, min_hold_s: float = 0.3, tolerance: float = 0.005):
    """The stepper's excitation lines at the speeds an encoder shows held, folded to Nyquist.

    Parameters
    ----------
    angle : Recording or array_like, shape (n,)
        Shaft angle from the encoder, on the clock of the vibration channel [rad], or
        a :class:`~vibelab.recording.Recording` holding it.
    fs : float or str, optional
        Sample rate of an array (required) [Hz]; with a Recording, the angle channel's
        name.
    steps_per_rev : int
        Full steps per revolution of the motor (the rig's ``steps_per_rev``). [1]
    microsteps : int
        Microsteps per full step of the driver. [1]
    min_hold_s : float
        Shortest time a speed must be held to make lines. [s]
    tolerance : float
        Relative speed change within which a speed counts as held. [1]

    Returns
    -------
    vibelab.spectral.ExcitationLines or None
        The lines of :func:`vibelab.spectral.excitation_lines` (shaft orders, the
        electrical frequency, the full-step rate and its harmonics) at every held
        speed, each labelled with the speed, and those above the Nyquist frequency
        at their alias ``|f - m fs|`` (labelled "aliased from"); None when no speed
        is held (a pure ramp) or the record is too short.

    Notes
    -----
    The speed is the angle's change over 50 ms blocks; consecutive blocks within
    ``tolerance`` of the first one's speed make a hold. A line the sampling folds
    (the full-step harmonics of a 200-step motor at 60 rad/s: 1910, 3820, 5730 Hz at
    5 kHz) shows up at ``|f - round(f / fs) fs|``.

    References
    ----------
    .. [1] P. Acarnley, *Stepping Motors: A Guide to Theory and Practice*, 4th ed., IET
       2002, ch. 3 (step rate and its harmonics).
    """
    angle, fs, _, _ = channel_input(angle, fs, name="angle")
    th = check_signal(angle, "angle")
    fs = check_fs(fs)
    blk = max(2, int(round(0.05 * fs)))
    nb = th.size // blk
    if nb < 4:
        return None
    ends = th[np.arange(nb + 1) * blk if nb * blk < th.size else
              np.append(np.arange(nb) * blk, th.size - 1)]
    speed = np.diff(ends) * fs / blk
    holds, i = [], 0
    while i < nb:
        j = i + 1
        ref = speed[i]
        while j < nb and abs(speed[j] - ref) <= tolerance * max(abs(ref), 1e-12):
            j += 1
        if (j - i) * blk / fs >= min_hold_s and abs(ref) > 0:
            holds.append(float(np.mean(speed[i:j])))
        i = j
    if not holds:
        return None
    nyq = fs / 2
    freqs, labels, kinds = [], [], []
    for v in holds:
        lines = sp.excitation_lines(v, steps_per_rev=steps_per_rev, microsteps=microsteps)
        for f, lab, kind in zip(lines.frequencies, lines.labels, lines.kinds, strict=True):
            g = abs(f - round(f / fs) * fs)
            if g <= 0 or g >= nyq:
                continue
            alias = "" if f < nyq else f", aliased from {f:.5g} Hz"
            freqs.append(g)
            labels.append(f"{lab} ({abs(v):.4g} rad/s{alias})")
            kinds.append(kind)
    order = np.argsort(freqs)
    return sp.ExcitationLines(np.array(freqs)[order], tuple(labels[k] for k in order),
                              tuple(kinds[k] for k in order), holds[0],
                              {"held_speeds_rad_s": holds, "steps_per_rev": int(steps_per_rev),
                               "microsteps": int(microsteps), "fs": fs})


#: Why a mode has no damping ratio: a line narrower than the resolution whose amplitude
#: comes and goes (:func:`line_envelope`), a response, not an excitation tone.
TRANSIENT_LINE = ("narrower than the resolution but not of constant amplitude: a response "
                  "met in passing, damping not measurable from the spectrum")

#: The kind of a peak of a stored spectrum narrower than its resolution, and why: a
#: stored spectrum has no time envelope, so a tone and a lightly damped mode look alike.
UNRESOLVED_LINE = "unresolved line"
STORED_UNRESOLVED = ("narrower than the resolution; a stored spectrum has no time "
                     "envelope, so whether it is a tone or a lightly damped mode cannot "
                     "be told")

#: The peak criteria of :func:`estimate_modes` by default: a mode stands 10 dB over the
#: noise floor and 6 dB over its valleys (a Welch PSD of a 120 s record has about 15
#: averages, whose false-alarm threshold is lower than that).
MODE_CRITERIA = sp.PeakCriteria(min_snr_db=10.0, min_prominence_db=6.0)


def estimate_modes(
    x,
    fs: float | None = None,
    criteria: sp.PeakCriteria | None = None,
    *,
    excitation=None,
    n_modes: int | None = None,
    resolution_hz: float | None = None,
    nperseg: int | None = None,
    fit: bool = True,
    tone_bandwidth_bins: int = 2,
    channel: str = "",
    unit: str = "",
    input_unit: str = "",
    transient: bool | None = None,
    max_damping: float = 0.2,
) -> ModalEstimate:
    """Modes (frequency, damping, amplitude) of one response channel.

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        Response, e.g. an accelerometer channel [unit], or a
        :class:`~vibelab.recording.Recording` holding it.
    fs : float or str, optional
        Sample rate of an array (required) [Hz]; with a Recording, the response
        channel's name (or give ``channel``).
    criteria : vibelab.spectral.PeakCriteria, optional
        Search band, thresholds and drive excitation lines to leave out
        (:func:`vibelab.spectral.excitation_lines`) of the peak search
        (:func:`vibelab.spectral.find_peaks`); default :data:`MODE_CRITERIA`. An unset
        (None) ``min_snr_db`` or ``min_prominence_db`` is taken from
        :data:`MODE_CRITERIA` (10 dB and 6 dB), not the false-alarm thresholds of
        :func:`~vibelab.spectral.find_peaks`, so ``PeakCriteria(fmin=5.0)`` changes
        only the band (for the false-alarm thresholds, search the spectrum with
        :func:`~vibelab.spectral.find_peaks` or :func:`modes_from_spectrum`). A free
        decay uses its ``fmin``, ``fmax`` and ``min_snr_db``.
    excitation : str or array_like, shape (n,), optional
        Excitation on the same clock (force, motor torque or command); when given,
        modes are found in the H1 FRF ``x / excitation`` instead of the PSD of ``x``.
        With a Recording, its channel's name (its unit is then ``input_unit``).
    n_modes : int, optional
        Keep at most this many (the strongest).
    resolution_hz : float, optional
        Welch resolution (see :func:`vibelab.spectral.welch_psd`); it should be a fifth
        of the narrowest half-power bandwidth ``2 zeta f_n`` or finer. [Hz]
    nperseg : int, optional
        Welch segment length instead of ``resolution_hz``. [samples]
    fit : bool
        Refine each peak by a single-mode fit (recommended); False keeps the half-power
        estimates of :func:`vibelab.spectral.find_peaks`.
    tone_bandwidth_bins : int
        A peak whose half-power bandwidth :func:`~vibelab.spectral.find_peaks` could not
        resolve and that has no more than this many contiguous bins above half its
        power is a tone (a drive excitation line, mains), not a mode: a Hann window's
        main lobe is 1.4 bins wide at half power. So is a peak whose fitted bandwidth
        ``2 zeta f_n`` is under 1.5 resolutions. Tones go to ``tones``. [1]
    channel, unit, input_unit : str
        With arrays, carried into the result. With a Recording, ``channel`` names the
        response (when ``fs`` does not) and the units are the channels' own.
    transient : bool, optional
        Whether ``x`` is a free decay (ring-down); None decides by
        :func:`vibelab.modal.decay.is_free_decay`. A free decay (without ``excitation``)
        is analysed in the time domain by :func:`vibelab.modal.decay.free_decay_modes`
        (ESPRIT and a least-squares fit of damped exponentials, with uncertainties and
        the log decrement), never by half-power bandwidth.
    max_damping : float
        Modes with a larger damping ratio are refused: half-power bandwidth is
        reliable for ``zeta`` below about 0.1 and the single-mode fit's peak is lost in
        its neighbours' and the floor's above 0.2 or so. So is a peak below five
        resolutions (its skirt runs into the window's DC lobe), or one whose peak does
        not stand ``criteria.min_snr_db`` over the noise floor. [1]

    Returns
    -------
    ModalEstimate
        Modes ascending in frequency, ``kind="unclassified"`` (the ``n_modes``
        strongest), the tones set apart (``note`` says why) and the refused peaks.

    Notes
    -----
    A response to broadband excitation has ``G_yy = |H|^2 G_xx``; near a lightly damped
    mode ``|H|^2 ~ 1 / ((1 - r^2)^2 + (2 zeta r)^2)``, whose half-power points give
    ``zeta = (f_2 - f_1) / (2 f_n)`` (half-power bandwidth; on a PSD the half-power level is
    peak/2). The fit of :func:`_fit_mode` estimates the same ``f_n, zeta`` from the whole
    peak rather than two noisy crossings.
    """
    if is_recording(x) and isinstance(excitation, str):
        excitation, _, input_unit = recording_channel(x, excitation, "excitation")
    else:
        excitation = named_channel(x, excitation, "excitation") if excitation is not None \
            else None
    x, fs, channel, unit = channel_input(x, fs, channel, unit)
    xv = np.asarray(x, dtype=np.float64)
    c = _peak_criteria(criteria, MODE_CRITERIA)
    # thresholds left unset are the modes' defaults, not the false-alarm ones: the same
    # peaks as before the criteria object, whatever else the caller set
    c = replace(c, **{name: getattr(MODE_CRITERIA, name) for name in
                      ("min_snr_db", "min_prominence_db") if getattr(c, name) is None})
    if not 0 < max_damping < 1:
        raise ParameterError(f"max_damping must be in (0, 1), got {max_damping!r}",
                             hint="e.g. 0.2: half-power and the single-mode fit resolve less")
    if transient is None:
        from .decay import is_free_decay

        transient = excitation is None and is_free_decay(xv, fs)
    if transient:
        if excitation is not None:
            raise ParameterError("a free decay is analysed without an excitation channel",
                                 hint="drop the input channel, or pass transient=False")
        return _free_decay_estimate(xv, fs, n_modes=n_modes, fmin=c.fmin, fmax=c.fmax,
                                    min_snr_db=c.min_snr_db,
                                    max_damping=max_damping, channel=channel, unit=unit)
    if excitation is not None:
        spec = sp.frf(excitation, xv, fs, nperseg=nperseg, resolution_hz=resolution_hz,
                      output_channel=channel or "output", output_unit=unit,
                      input_unit=input_unit)
        power = np.abs(spec.values) ** 2
    else:
        spec = sp.welch_psd(xv, fs, nperseg=nperseg, resolution_hz=resolution_hz,
                            channel=channel, unit=unit)
        power = spec.values
    peaks = sp.find_peaks(spec, c)
    method = "frf" if excitation is not None else "psd"
    modes, refused = [], []
    tones = [Mode(p.frequency_hz, None, p.amplitude, "tone", channel, method=method,
                  note=f"on the {p.label} excitation line") for p in peaks.excluded]
    for p in peaks:
        f_n, zeta, amp = p.frequency_hz, p.damping_ratio, p.amplitude
        if zeta is None and _bins_above_half(power, p.index) <= tone_bandwidth_bins:
            # unresolved and no wider than a window's main lobe: a tone (an excitation
            # line of the drive, mains) if its amplitude is constant while it lasts,
            # else a response that came and went (a mode met in passing): its damping
            # is not measurable from the spectrum
            if excitation is None and line_envelope(xv, fs, f_n,
                                                    spec.resolution) == "transient":
                modes.append(Mode(f_n, None, amp, "unclassified", channel, method=method,
                                  note=TRANSIENT_LINE))
            else:
                tones.append(Mode(f_n, None, amp, "tone", channel, method=method,
                                  note="narrower than the resolution: constant amplitude"))
            continue
        if fit:
            z0 = zeta if zeta is not None else 3.0 * spec.resolution / max(f_n, 1e-12)
            got = _fit_mode(spec.frequencies, power, f_n, min(max(z0, 1e-4), 0.3),
                            spec.resolution)
            if got is not None:
                f_n, zeta, peak_power = got
                amp = peak_power if spec.is_power else math.sqrt(peak_power)
                if 2.0 * zeta * f_n < 1.5 * spec.resolution:
                    if excitation is None and line_envelope(xv, fs, f_n,
                                                            spec.resolution) == "transient":
                        modes.append(Mode(f_n, None, amp, "unclassified", channel,
                                          method=method, note=TRANSIENT_LINE))
                    else:
                        tones.append(Mode(f_n, None, amp, "tone", channel, method=method,
                                          note="fitted bandwidth under 1.5 resolutions: "
                                               "constant amplitude"))
                    continue
        if f_n < 5.0 * spec.resolution:
            refused.append((float(f_n), f"below 5 resolutions ({5 * spec.resolution:.3g} Hz): "
                                        "its skirt runs into the DC lobe"))
            continue
        if zeta is not None and zeta > max_damping:
            refused.append((float(f_n), f"damping ratio {zeta:.3g} above {max_damping:g}, "
                                        "beyond what half-power or the fit resolves"))
            continue
        modes.append(Mode(f_n, zeta, amp, "unclassified", channel, method=method))
    modes.sort(key=lambda m: -m.amplitude)
    if n_modes is not None:
        modes = modes[: int(n_modes)]
    modes.sort(key=lambda m: m.frequency_hz)
    return ModalEstimate(tuple(modes), spec, peaks, {
        "fs": float(fs), "source": "frf" if excitation is not None else "psd", "fit": fit,
        "resolution_hz": spec.resolution, "fmin": c.fmin, "fmax": c.fmax,
        "min_snr_db": c.min_snr_db, "min_prominence_db": c.min_prominence_db,
        "tone_bandwidth_bins": tone_bandwidth_bins, "max_damping": max_damping,
        "criteria": c,
    }, tuple(sorted(tones, key=lambda m: m.frequency_hz)), tuple(refused))


def modes_from_spectrum(spectrum, criteria: sp.PeakCriteria | None = None, *,
                        channel: str = "", max_damping: float = 0.2) -> ModalEstimate:
    """Modes of a spectrum that was stored as such (a LabVIEW FFT result), not computed here.

    Peaks by :func:`vibelab.spectral.find_peaks` (half-power damping, SNR and prominence
    thresholds); an unresolved peak is a tone ("narrower than the resolution"), a peak
    with ``zeta > max_damping`` or below five resolutions is refused, as in
    :func:`estimate_modes`.

    Parameters
    ----------
    spectrum : vibelab.spectral.Spectrum
        The stored amplitude spectrum or PSD.
    criteria : vibelab.spectral.PeakCriteria, optional
        Search band and thresholds of the peak search; default ``PeakCriteria()`` (the
        false-alarm thresholds: a stored spectrum's averaging is not known).
    channel : str
        Carried into the modes.
    max_damping : float
        Peaks with a larger half-power damping ratio are refused. [1]

    Returns
    -------
    ModalEstimate
        Modes ascending in frequency, the tones set apart and the refused peaks.
    """
    if not 0 < max_damping < 1:
        raise ParameterError(f"max_damping must be in (0, 1), got {max_damping!r}",
                             hint="e.g. 0.2: half-power damping is reliable below 0.1")
    peaks = sp.find_peaks(spectrum, criteria)
    modes, tones, refused = [], [], []
    for p in peaks:
        if p.damping_ratio is None:
            tones.append(Mode(p.frequency_hz, None, p.amplitude, UNRESOLVED_LINE, channel,
                              method="stored spectrum", note=STORED_UNRESOLVED))
        elif p.frequency_hz < 5.0 * spectrum.resolution:
            refused.append((p.frequency_hz, "below 5 resolutions: its skirt runs into DC"))
        elif p.damping_ratio > max_damping:
            refused.append((p.frequency_hz, f"damping ratio {p.damping_ratio:.3g} above "
                                            f"{max_damping:g}"))
        else:
            modes.append(Mode(p.frequency_hz, p.damping_ratio, p.amplitude, "unclassified",
                              channel, method="stored spectrum"))
    return ModalEstimate(tuple(sorted(modes, key=lambda m: m.frequency_hz)), spectrum, peaks,
                         {"source": "stored spectrum", "resolution_hz": spectrum.resolution},
                         tuple(sorted(tones, key=lambda m: m.frequency_hz)), tuple(refused))


def _peak_criteria(criteria, default):
    """``criteria`` checked to be a PeakCriteria (None: ``default``)."""
    return check_options(criteria, sp.PeakCriteria, "criteria", default=default,
                         what="vibelab.spectral.PeakCriteria",
                         hint="e.g. PeakCriteria(fmin=5.0, min_snr_db=10.0)")


def _free_decay_estimate(xv, fs, *, n_modes, fmin, fmax, min_snr_db, max_damping, channel,
                         unit):
    """:func:`estimate_modes` for a free decay: the time-domain fit's modes."""
    from .decay import free_decay_modes

    fd = free_decay_modes(xv, fs, fmin=fmin, fmax=fmax, n_modes=n_modes,
                          min_snr_db=min_snr_db, max_damping=max_damping, channel=channel,
                          unit=unit)
    modes = tuple(Mode(m.frequency_hz, m.damping_ratio, m.amplitude, "unclassified", channel,
                       m.frequency_std_hz, m.damping_std, m.damping_ratio_logdec,
                       "free decay") for m in fd.modes)
    tones = tuple(Mode(f, None, a, "tone", channel, method="free decay", note=why)
                  for f, a, why in fd.tones)
    return ModalEstimate(modes, fd.spectrum, fd.peaks, {
        "fs": float(fs), "source": "free decay", "fit": True,
        "resolution_hz": fd.spectrum.resolution, "fmin": fmin, "fmax": fmax,
        "min_snr_db": min_snr_db, "max_damping": max_damping, **fd.parameters,
    }, tones, fd.refused)


# --------------------------------------------------------------------------- classification
def _near(value, targets):
    """Smallest relative distance of value to any finite positive target (inf if none)."""
    t = np.asarray([v for v in np.ravel(targets) if v is not None and np.isfinite(v) and v > 0])
    if t.size == 0:
        return math.inf
    return float(np.min(np.abs(value - t) / t))


def _in_range(value, values):
    """0 inside the span of the finite ``values``, else relative distance to its nearer end."""
    v = np.asarray([u for u in np.ravel(values) if np.isfinite(u) and u > 0])
    if v.size == 0:
        return math.inf
    lo, hi = float(v.min()), float(v.max())
    if lo <= value <= hi:
        return 0.0
    return min(abs(value - lo) / lo, abs(value - hi) / hi)


def classify_frequency(frequency_hz: float, predicted, tolerance: float = 0.1) -> str:
    """Which predicted mode a measured natural frequency is.

    Parameters
    ----------
    frequency_hz : float
        Measured mode frequency. [Hz]
    predicted : vibelab.modal.predict.DriveModes or None
        :func:`vibelab.modal.predict.drive_modes` of the rig; None gives "unclassified".
    tolerance : float
        Relative distance accepted (the theory's inputs -- root diameter, fixity,
        carriage mass -- are rarely known better than 10 %). [1]

    Returns
    -------
    str
        ``"motor_resonance"`` (the rotor on the stepper's stiffness), ``"lateral"``
        (a bending mode of the screw), ``"axial"`` / ``"torsional"`` (within the
        range the predictions span over the nut positions), else ``"structural"``.
        The closest match wins.
    """
    if predicted is None:
        return "unclassified"
    f = float(frequency_hz)
    cands = {
        "motor_resonance": _near(f, [predicted.motor_natural_frequency_hz]),
        "lateral": _near(f, predicted.lateral_frequencies_hz),
        "axial": _in_range(f, predicted.axial_frequencies_hz),
        "torsional": _in_range(f, predicted.torsional_frequencies_hz[:, 1:]),
    }
    kind, dist = min(cands.items(), key=lambda kv: kv[1])
    return kind if dist <= tolerance else "structural"


def classify_velocity(velocity_rad_s: float, frequency_hz: float | None, predicted,
                      tolerance: float = 0.1) -> str:
    """Which predicted mode a resonance met at a shaft speed in a run-up is.

    Parameters
    ----------
    velocity_rad_s : float
        Shaft speed of the resonance. [rad/s]
    frequency_hz : float or None
        Vibration frequency there (dominant order x speed / 2 pi), if known. [Hz]
    predicted : DriveModes or None
        None gives "unclassified".
    tolerance : float
        Relative distance accepted. [1]

    Returns
    -------
    str
        ``"lateral_critical_speed"`` when the speed is a whirl speed of the screw
        (1x unbalance at a bending mode); ``"motor_resonance"`` when the full-step rate
        (steps/rev x rev/s) or a sub-harmonic of it meets the rotor's natural
        frequency (the predicted velocities of
        :func:`vibelab.mechanics.stepper.motor_resonant_velocities`); otherwise
        :func:`classify_frequency` of ``frequency_hz`` (``"lateral"``, ``"axial"``,
        ``"torsional"`` when the vibration frequency matches), else ``"structural"``.

    Notes
    -----
    Axial and torsional modes are not matched by the full-step rate alone: their
    predictions span a factor of three over the nut positions, so almost any speed in
    the operating range would match; they need the measured vibration frequency.
    """
    if predicted is None:
        return "unclassified"
    v = abs(float(velocity_rad_s))
    cands = {
        "lateral_critical_speed": _near(v, predicted.critical_speeds_rad_s),
        "motor_resonance": _near(v, predicted.motor_resonant_velocities_rad_s),
    }
    kind, dist = min(cands.items(), key=lambda kv: kv[1])
    if dist <= tolerance:
        return kind
    if frequency_hz is not None:
        return classify_frequency(frequency_hz, predicted, tolerance)
    return "structural"


# --------------------------------------------------------------------------- run-up
def _running_percentile(values, width, q):
    """Running percentile over ``width`` points, ignoring NaN (NaN where all are)."""
    n = values.size
    half = max(1, width // 2)
    out = np.full(n, np.nan)
    for i in range(n):
        w = values[max(0, i - half): min(n, i + half + 1)]
        w = w[np.isfinite(w)]
        if w.size:
            out[i] = np.percentile(w, q)
    return out


def _merge_equal_speeds(speed, *columns, tolerance):
    """Medians of runs of points within ``tolerance`` in speed (speed first, then columns)."""
    if tolerance <= 0 or speed.size == 0:
        return (speed, *columns)
    groups, start = [], 0
    for i in range(1, speed.size + 1):
        if i == speed.size or speed[i] > speed[start] * (1 + tolerance):
            groups.append(slice(start, i))
            start = i
    out = [np.array([np.median(speed[g]) for g in groups])]
    for col in columns:
        med = np.array([np.median(col[g], axis=0) for g in groups])
        out.append(med.reshape((len(groups),) + col.shape[1:]))
    return tuple(out)


def _order_noise_floor(order_spectra, bins, half_width=6):
    """Median of the order-spectrum bins around each order's bin (the bin and its two
    neighbours, where a Hann window spreads the order, left out): the level an order
    amplitude reads from noise alone."""
    n_blocks, n_bins = order_spectra.shape
    out = np.empty((n_blocks, len(bins)))
    for m, b in enumerate(np.asarray(bins, dtype=int)):
        idx = [i for i in range(b - half_width, b + half_width + 1)
               if 0 < i < n_bins and abs(i - b) > 1]
        out[:, m] = np.median(order_spectra[:, idx], axis=1) if idx else 0.0
    return out


def _crossing(x0, y0, x1, y1, level):
    return x0 if y1 == y0 else x0 + (level - y0) * (x1 - x0) / (y1 - y0)


def _real(value) -> bool:
    """A real number, not a bool (numpy scalars included)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


@dataclass(frozen=True)
class ResonanceCriteria:
    """When a rise of the vibration level against shaft speed is a resonance to avoid.

    The criteria :func:`runup_resonances` (a ramp) and :func:`sweep_resonances` (a
    stepped sweep) share: the orders tracked, the baseline the level is compared with,
    the threshold over it, how points and bands are merged, the order-by-order search
    and the classification tolerance. Frozen: change a field with
    :func:`dataclasses.replace`. Every field is checked on construction.

    Attributes
    ----------
    threshold_db : float
        A band to avoid is where the level exceeds the baseline by more than this
        (6 dB: twice the baseline amplitude). [dB]
    orders : tuple of float
        Orders tracked (1x: unbalance, the whirl of the screw; 200x: the full-step rate
        of a 200-step motor); a sequence is kept as a tuple of float. [1]
    baseline_fraction : float
        Width of the running window that gives the baseline, as a fraction of the
        number of speed points, in (0, 1] (wider than any resonance, narrower than the
        trend). [1]
    baseline_percentile : float
        Percentile of the level (in dB) in that window taken as the baseline, in
        [0, 100]: 25 keeps a resonance's own skirts, which fill much of the window in a
        short sweep, out of the baseline. [%]
    baseline_level : float or None
        A fixed baseline instead (e.g. the RMS of a run at standstill). [unit of x]
    tolerance : float
        Relative distance to a predicted mode accepted by the classification
        (:func:`classify_velocity`), ``>= 0`` (0: only an exact match). [1]
    merge_tolerance : float
        Points whose speeds differ by less than this fraction are one point (median
        level): the plateaus of a stepped sweep become one point each. [1]
    merge_gap : float
        Avoid bands closer than this fraction of their speed are joined into one (the
        drive cannot hold a speed between them reliably). [1]
    order_peaks : bool or None
        Also search each tracked order's amplitude for resonances the overall level does
        not show (a weak 1x whirl under broadband vibration). None: the analysis's own
        choice, off for a run-up (on steeply rising order curves near their noise floor
        it can report spurious peaks) and on for a stepped sweep (a plateau is a steady
        measurement).
    order_snr_db : float
        With ``order_peaks``, an order's amplitude counts only this far above the noise
        of the neighbouring orders. [dB]

    Examples
    --------
    >>> from dataclasses import replace
    >>> replace(ResonanceCriteria(), threshold_db=12.0).orders
    (1.0, 2.0)
    """

    threshold_db: float = 6.0
    orders: tuple = (1.0, 2.0)
    baseline_fraction: float = 0.5
    baseline_percentile: float = 25.0
    baseline_level: float | None = None
    tolerance: float = 0.1
    merge_tolerance: float = 0.005
    merge_gap: float = 0.02
    order_peaks: bool | None = None
    order_snr_db: float = 10.0

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        put("threshold_db", check_positive(self.threshold_db, "threshold_db",
                                           hint="e.g. 6 dB: twice the baseline amplitude"))
        try:
            orders = np.atleast_1d(np.asarray(self.orders, dtype=np.float64))
        except (TypeError, ValueError):
            orders = np.array([np.nan])
        if orders.ndim != 1 or orders.size == 0 or not np.all(np.isfinite(orders) & (orders > 0)):
            raise ParameterError(f"orders must be one or more positive numbers, got "
                                 f"{self.orders!r}", hint="e.g. (1, 2): the 1x and 2x orders")
        put("orders", tuple(float(o) for o in orders))
        f = self.baseline_fraction
        if not (_real(f) and 0 < f <= 1):
            raise ParameterError(f"baseline_fraction must be in (0, 1], got {f!r}",
                                 hint="e.g. 0.5: half of the speed points")
        put("baseline_fraction", float(f))
        put("baseline_percentile", check_range(
            self.baseline_percentile, "baseline_percentile", 0.0, 100.0,
            hint="e.g. 25: the skirts of a resonance stay out of it"))
        if self.baseline_level is not None:
            put("baseline_level", check_positive(
                self.baseline_level, "baseline_level",
                hint="give the RMS level of a quiet run in the signal's unit"))
        put("tolerance", check_positive(self.tolerance, "tolerance", allow_zero=True,
                                        hint="e.g. 0.1: 10 %"))
        for name in ("merge_tolerance", "merge_gap"):
            put(name, check_positive(getattr(self, name), name, allow_zero=True,
                                     hint="a fraction of the speed, e.g. 0.02"))
        # bools only (a numpy bool too): 0 and 1 compare equal to False and True, but a
        # count or a flag array is a mistake, and a kept np.False_ is not ``False``
        if self.order_peaks is not None:
            if not isinstance(self.order_peaks, bool | np.bool_):
                raise ParameterError(f"order_peaks must be True, False or None, got "
                                     f"{self.order_peaks!r}",
                                     hint="None: the analysis's choice")
            put("order_peaks", bool(self.order_peaks))
        put("order_snr_db", check_positive(self.order_snr_db, "order_snr_db", allow_zero=True,
                                           hint="e.g. 10 dB"))


@dataclass(frozen=True)
class RunupBlocks:
    """How :func:`runup_resonances` cuts a ramp into speed points.

    Attributes
    ----------
    method : {"speed blocks", "order blocks"}
        ``"speed blocks"`` (default): time blocks whose length follows the speed, from
        the lowest speed the encoder resolves. ``"order blocks"``: computed order
        tracking in blocks of ``revs_per_block`` revolutions
        (:func:`vibelab.spectral.order_analysis`), which cannot start below about 5 %
        of the top speed (a block of a few revolutions lasts seconds there).
    revs_per_block : int
        Revolutions per order block (``method="order blocks"`` only). [1]
    overlap : float
        Block overlap, in [0, 1). [1]
    min_speed : float or None
        Ignore points slower than this. None: the lowest speed the encoder resolves
        (``"speed blocks"``, where 0 means the same), 5 % of the top speed
        (``"order blocks"``, where it must be ``> 0``). [rad/s]
    rel_resolution : float
        Wanted speed resolution of a point as a fraction of its speed (the speed change
        over the block; ``"speed blocks"``). [1]
    min_counts : float
        Counts a block must hold: the lowest resolvable speed is
        ``min_counts q / max_block_s``, ``q`` the encoder quantum read from the angle. [1]
    max_block_s : float
        Longest block. [s]
    smooth_hz : float
        Bandwidth of the cubic fit to the angle that gives the speed profile (the fit
        spans ``1 / smooth_hz``). [Hz]
    """

    method: str = "speed blocks"
    revs_per_block: int = 4
    overlap: float = 0.75
    min_speed: float | None = None
    rel_resolution: float = 0.005
    min_counts: float = 20.0
    max_block_s: float = 1.0
    smooth_hz: float = 2.0

    def __post_init__(self):
        if self.method not in ("speed blocks", "order blocks"):
            raise ParameterError(f"method must be 'speed blocks' or 'order blocks', got "
                                 f"{self.method!r}", hint="'speed blocks' reaches lower speeds")
        object.__setattr__(self, "revs_per_block", check_int(
            self.revs_per_block, "revs_per_block", minimum=1,
            hint="e.g. 4 revolutions per order block"))
        o = self.overlap
        if not (_real(o) and 0 <= o < 1):
            raise ParameterError(f"overlap must be in [0, 1), got {o!r}",
                                 hint="e.g. 0.75: each block starts a quarter after the last")
        object.__setattr__(self, "overlap", float(o))
        if self.min_speed is not None:
            # 0 keeps every speed block (as None does); an order block needs a floor
            order_blocks = self.method == "order blocks"
            object.__setattr__(self, "min_speed", check_positive(
                self.min_speed, "min_speed", allow_zero=not order_blocks,
                hint="a shaft speed in rad/s, or None for 5 % of the top speed"
                if order_blocks else "a shaft speed in rad/s, or None for every block"))
        hints = {"rel_resolution": "a fraction of the speed, e.g. 0.005",
                 "min_counts": "encoder counts per block, e.g. 20",
                 "max_block_s": "a block length in s, e.g. 1.0",
                 "smooth_hz": "the bandwidth of the speed profile in Hz, e.g. 2.0"}
        for name, hint in hints.items():
            object.__setattr__(self, name, check_positive(getattr(self, name), name,
                                                          hint=hint))


def _band_criteria(criteria) -> ResonanceCriteria:
    return check_options(criteria, ResonanceCriteria, "criteria", default=ResonanceCriteria(),
                         hint="e.g. ResonanceCriteria(threshold_db=6.0, orders=(1, 2))")


def _encoder_quantum(theta):
    """The angle step of a quantised encoder channel (smallest recurring |diff|). [rad]"""
    d = np.abs(np.diff(theta))
    d = d[d > 1e-12 * max(float(np.max(np.abs(theta))), 1.0)]
    if d.size == 0:
        return 0.0
    q = float(np.min(d))
    # steps are whole counts: the quantum divides the typical step
    return q if np.median(np.abs(d / q - np.round(d / q))) < 0.01 else 0.0


def _speed_blocks(x, theta, fs, orders, *, rel_resolution, min_counts, max_block_s,
                  smooth_hz, overlap, with_floors):
    """Level and order amplitudes in time blocks whose length follows the speed.

    Returns ``speed, speed_res, level, amps, floors, parameters`` (one row per block,
    blocks below the lowest resolvable speed left out).
    """
    n = x.size
    if theta.size != n:
        raise ParameterError(f"angle has {theta.size} samples and x {n}; they must match")
    th = theta - theta[0]
    if th[-1] < 0:
        th = -th
    q = _encoder_quantum(th)
    from scipy.signal import savgol_filter

    # a cubic fitted over 1 / smooth_hz around each sample (one-sided at the ends), on
    # every dec-th sample (about 200 per fit; the profile is smooth at that scale) and
    # interpolated back
    dec = max(1, int(fs / (200.0 * float(smooth_hz))))
    th_d = th[::dec]
    win = int(min(fs / dec / float(smooth_hz), th_d.size - 1 if th_d.size % 2 == 0
                  else th_d.size)) | 1
    win = max(win, 5)
    t_d = np.arange(th_d.size) * dec
    t_all = np.arange(n)
    speed_t = np.interp(t_all, t_d, savgol_filter(th_d, win, 3, deriv=1, delta=dec / fs,
                                                  mode="interp"))
    acc_t = np.interp(t_all, t_d, savgol_filter(th_d, win, 3, deriv=2, delta=dec / fs,
                                                mode="interp"))
    top = float(np.percentile(np.abs(speed_t), 99.5))
    if not top > 0:
        raise ParameterError("the shaft does not turn", hint="a run-up needs a moving encoder")
    # lowest resolvable speed: min_counts counts in the longest block (an unquantised
    # angle: 0.1 % of the top speed, where the block length still bounds the smearing)
    v_min = min_counts * q / max_block_s if q > 0 else 1e-3 * top
    min_len = max(16, int(0.005 * fs))
    rows, i = [], 0
    xm = x - np.mean(x)
    rot = [np.exp(-1j * o * th) for o in orders]  # order phasors, once per order
    while i < n - min_len:
        v = abs(float(speed_t[i]))
        al = max(abs(float(acc_t[i])), 1e-9)
        t_res = rel_resolution * max(v, v_min) / al  # speed changes by rel_res over it
        t_cnt = min_counts * q / max(v, 1e-12) if q > 0 else 0.0
        length = int(round(min(max(t_res, t_cnt, min_len / fs), max_block_s) * fs))
        length = max(min_len, min(length, n - i))
        sl = slice(i, i + length)
        i += max(1, int(round(length * (1.0 - overlap))))
        vs = np.abs(speed_t[sl])
        v_mean = float(np.mean(vs))
        if v_mean < v_min or length < min_len:
            continue
        span = float(np.max(vs) - np.min(vs))
        seg = xm[sl] - np.mean(xm[sl])
        level = math.sqrt(float(np.mean(seg**2)))
        amps, floors = [], []
        centre = sl.start + length // 2
        for m, o in enumerate(orders):
            # the order is read over at least 4 of its cycles around the block centre
            # (at most max_block_s): a short block at low speed holds less
            f_o = o * v_mean / (2 * math.pi)
            half = max(length, int(4.0 / f_o * fs)) // 2
            half = min(half, int(0.5 * max_block_s * fs))
            a, b = max(0, centre - half), min(n, centre + half)
            revs = (th[b - 1] - th[a]) / (2 * math.pi)
            if o * revs < 3.0:  # fewer than 3 cycles of the order: no amplitude
                amps.append(np.nan)
                floors.append(np.nan)
                continue
            sg = xm[a:b] - np.mean(xm[a:b])
            w = np.hanning(b - a + 2)[1:-1]
            sw = sg * w
            amps.append(2 * abs(np.dot(sw, rot[m][a:b])) / w.sum())
            if not with_floors:
                floors.append(np.nan)
                continue
            off = 2.5 / revs  # beyond the Hann main lobe (2 bins): the noise beside it
            ph = th[a:b]
            floors.append(0.5 * sum(2 * abs(np.dot(sw, rot[m][a:b] * np.exp(-1j * d * ph)))
                                    / w.sum() for d in (-off, off)))
        rows.append((v_mean, span, level, amps, floors))
    if not rows:
        raise ParameterError(f"no block reaches the lowest resolvable speed {v_min:.3g} rad/s",
                             hint="the encoder barely moves in this record")
    speed = np.array([r[0] for r in rows])
    q_speed = q / max_block_s if q > 0 else 0.0
    res = np.maximum(np.array([r[1] for r in rows]), q_speed)
    level = np.array([r[2] for r in rows])
    amps = np.array([r[3] for r in rows]).reshape(len(rows), len(orders))
    floors = np.array([r[4] for r in rows]).reshape(len(rows), len(orders))
    return speed, res, level, amps, floors, {"encoder_quantum_rad": q,
                                             "lowest_speed_rad_s": v_min}


def runup_resonances(
    x,
    angle,
    fs: float | None = None,
    criteria: ResonanceCriteria | None = None,
    *,
    blocks: RunupBlocks | None = None,
    predicted=None,
    unit: str = "",
    channel: str = "",
) -> RunupResult:
    """Resonant velocities and avoid bands from a run-up (a ``vibration_sweep`` run).

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        Vibration (accelerometer) channel [unit], or a
        :class:`~vibelab.recording.Recording` holding it and the angle.
    angle : str or array_like, shape (n,)
        Shaft angle from the encoder, same clock [rad]; with a Recording, its name.
    fs : float or str, optional
        Sample rate of an array (required) [Hz]; with a Recording, None (its rate) or
        the vibration channel's name (instead of ``channel``).
    criteria : ResonanceCriteria, optional
        Orders, baseline, threshold, merging and classification tolerance; default
        ``ResonanceCriteria()`` (``order_peaks=None`` is off here).
    blocks : RunupBlocks, optional
        How the ramp is cut into speed points; default ``RunupBlocks()``.
    predicted : DriveModes, optional
        For the classification (:func:`classify_velocity`).
    unit : str
        Unit of an array ``x`` (a Recording's channel has its own).
    channel : str
        Name of ``x`` (kept in ``parameters["channel"]``); with a Recording, the
        vibration channel taken.

    Returns
    -------
    RunupResult
        ``speed_resolution_rad_s`` per point and on each resonance; maxima on the first
        or last point are in ``edge_maxima``, not ``resonances``.

    Notes
    -----
    ``"speed blocks"``: the speed profile ``w(t)`` is the derivative of a cubic
    least-squares fitted to the angle over ``1 / smooth_hz`` around each sample
    (Savitzky-Golay; a constant-acceleration ramp passes unchanged, the ends are fitted
    one-sided). A block starting at ``t`` lasts
    ``T = clip(max(r w / |w'|, min_counts q / w), 5 ms, max_block_s)``, so each point
    spans the same fraction ``r`` of its speed wherever the count rate allows; its
    speed resolution is the speed change over the block, at least ``q / max_block_s``.
    The level is the block's RMS; each order ``k`` is read by synchronous demodulation
    on the encoder angle, ``a_k = 2 |sum w x exp(-i k theta)| / sum w`` (Hann ``w``; at
    least 3 cycles of the order per block), which is order tracking without
    resampling. The baseline is a robust (soft-L1) quadratic trend of the level in dB
    against log speed plus the running ``baseline_percentile`` of the residual over
    ``baseline_fraction`` of the points (an unbalance level rises as speed squared
    above its resonance; a running percentile alone would lag behind that rise);
    ``baseline_level`` replaces it by a constant. A run over the threshold counts once
    it holds as many points as overlap one block, and a maximum within that many
    points of either end is an edge maximum. Avoid bands are the speed intervals where
    ``20 log10(level / baseline) >
    threshold_db``, their edges interpolated linearly between points; each band's
    resonance is its level maximum, refined by a parabola through the three points
    around it. A run-up delays the response maximum past the resonance by about the
    mode's build-up time ``1 / (zeta w_n)`` times the sweep rate of the exciting
    order; that lag is not corrected.

    References
    ----------
    .. [1] K. R. Fyfe and E. D. S. Munck, "Analysis of computed order tracking",
       Mech. Syst. Signal Process. 11(2), 187-205, 1997.
    """
    angle = named_channel(x, angle, "angle")
    x, fs, channel, unit = channel_input(x, fs, channel, unit)
    c = _band_criteria(criteria)
    b = check_options(blocks, RunupBlocks, "blocks", default=RunupBlocks(),
                      hint="e.g. RunupBlocks(method='order blocks')")
    order_peaks = c.order_peaks is not None and c.order_peaks  # None: off for a ramp
    orders_arr = np.array(c.orders)
    extra, block_opts = {}, {}
    if b.method == "order blocks":
        res = sp.order_analysis(x, angle, fs, orders=orders_arr, revs_per_block=b.revs_per_block,
                                overlap=b.overlap, min_speed=b.min_speed, unit=unit)
        floors = _order_noise_floor(res.order_spectra,
                                    np.round(np.atleast_1d(res.orders) * b.revs_per_block))
        spd = np.abs(res.speed)
        # a block of revs_per_block revolutions spans its speed change
        dt = np.gradient(res.time) if res.time.size > 1 else np.ones(1)
        sres = np.abs(np.gradient(spd)) / np.maximum(dt, 1e-12) * \
            (b.revs_per_block * 2 * math.pi / np.maximum(spd, 1e-12))
        order_idx = np.argsort(spd)
        speed, level, amps, floors, sres = _merge_equal_speeds(
            spd[order_idx], res.overall[order_idx], res.amplitudes[order_idx],
            floors[order_idx], sres[order_idx], tolerance=c.merge_tolerance)
        orders_arr = res.orders
    else:
        xv = check_signal(x)
        th = check_signal(angle, "angle")
        fs = check_fs(fs)
        spd, sres, lev, amps, floors, extra = _speed_blocks(
            xv, th, fs, orders_arr, rel_resolution=b.rel_resolution, min_counts=b.min_counts,
            max_block_s=b.max_block_s, smooth_hz=b.smooth_hz, overlap=b.overlap,
            with_floors=order_peaks)
        keep = spd >= (b.min_speed or 0.0)
        idx = np.argsort(spd[keep])
        speed, level, amps, floors, sres = _merge_equal_speeds(
            spd[keep][idx], lev[keep][idx], amps[keep][idx], floors[keep][idx],
            sres[keep][idx], tolerance=c.merge_tolerance)
        # overlapping blocks: after merging, a block still spans about this many points,
        # so a run needs that many (and two at least) and an edge is that many wide
        step = max(c.merge_tolerance, b.rel_resolution * (1.0 - b.overlap))
        per_block = max(1, int(round(b.rel_resolution / step)))
        block_opts = {"detrend_level": True, "min_level_points": max(2, per_block),
                      "edge_points": per_block}
    if speed.size < 5:
        raise ParameterError(
            f"only {speed.size} distinct speeds in the run-up; at least 5 are needed",
            hint="use a longer run-up or fewer revs_per_block",
        )
    base, resonances, bands, width, edges = _resonances(
        speed, level, np.nan_to_num(amps, nan=0.0), np.nan_to_num(floors, nan=np.inf),
        orders_arr, c, order_peaks=order_peaks, predicted=predicted, speed_res=sres,
        **block_opts)
    return RunupResult(
        speed, level, base, orders_arr, amps, resonances, bands, c.threshold_db, unit,
        {"fs": float(fs), "method": b.method, "revs_per_block": b.revs_per_block,
         "overlap": b.overlap, "baseline_points": width, **_criteria_parameters(c),
         "order_peaks": order_peaks, "rel_resolution": b.rel_resolution,
         "min_counts": b.min_counts, "max_block_s": b.max_block_s, "smooth_hz": b.smooth_hz,
         "criteria": c, "blocks": b, "channel": channel, **extra},
        speed_resolution_rad_s=sres, edge_maxima=edges,
    )


def _criteria_parameters(c: ResonanceCriteria) -> dict:
    """The criteria as a result's ``parameters`` have them (one key per field)."""
    return {"threshold_db": c.threshold_db, "orders": list(c.orders),
            "baseline_fraction": c.baseline_fraction,
            "baseline_percentile": c.baseline_percentile, "baseline_level": c.baseline_level,
            "tolerance": c.tolerance, "merge_tolerance": c.merge_tolerance,
            "merge_gap": c.merge_gap, "order_snr_db": c.order_snr_db}


def _excess_runs(speed, excess, threshold_db, merge_gap):
    """(lo, hi, i, j) of each run of points above threshold, near runs joined."""
    above = excess > threshold_db
    idx = np.flatnonzero(above)
    for a, b in zip(idx[:-1], idx[1:], strict=True):
        if b > a + 1 and speed[b] - speed[a] < merge_gap * speed[a]:
            above[a:b] = True  # bands closer than merge_gap are one band
    runs, i, n = [], 0, speed.size
    while i < n:
        if not above[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and above[j + 1]:
            j += 1
        lo = speed[i] if i == 0 else _crossing(speed[i - 1], excess[i - 1], speed[i],
                                               excess[i], threshold_db)
        hi = speed[j] if j == n - 1 else _crossing(speed[j], excess[j], speed[j + 1],
                                                   excess[j + 1], threshold_db)
        runs.append((float(lo), float(hi), i, j))
        i = j + 1
    return runs


def _peak_speed(speed, curve_db, i, j):
    """Speed of the maximum of curve_db in [i, j], refined by a 3-point parabola."""
    k = i + int(np.argmax(curve_db[i:j + 1]))
    v = float(speed[k])
    if 0 < k < speed.size - 1:
        xs, ys = speed[k - 1:k + 2], curve_db[k - 1:k + 2]
        coef = np.polyfit(xs, ys, 2)
        if coef[0] < 0:
            v = float(np.clip(-coef[1] / (2 * coef[0]), xs[0], xs[2]))
    return k, v


def _robust_trend(x, y, degree=2, scale_db=3.0):
    """Quadratic trend of y(x) by a robust (soft-L1, 3 dB scale) least-squares fit, so
    that resonance peaks barely lift it; the median of y for very few points."""
    from scipy.optimize import least_squares

    if x.size < degree + 5:
        return np.full(y.size, float(np.median(y)))
    xc = (x - x.mean()) / max(float(np.ptp(x)), 1e-12)
    a = np.vander(xc, degree + 1)
    start = np.linalg.lstsq(a, y, rcond=None)[0]
    fit = least_squares(lambda c: a @ c - y, start, loss="soft_l1", f_scale=scale_db)
    return a @ fit.x


def _has_raised_neighbour(excess, i, level_db):
    """True if a point next to ``i`` stands more than ``level_db`` over its baseline."""
    return any(0 <= k < excess.size and excess[k] > level_db for k in (i - 1, i + 1))


def _union(bands):
    out = []
    for lo, hi in sorted(bands):
        if out and lo <= out[-1][1]:
            out[-1][1] = max(out[-1][1], hi)
        else:
            out.append([lo, hi])
    return np.array(out, dtype=np.float64).reshape(-1, 2)


def _resonances(speed, level, amps, floors, orders, criteria, *, order_peaks, predicted,
                min_points=2, speed_res=None, detrend_level=False, min_level_points=1,
                edge_points=1):
    """Baseline, resonances and avoid bands from level and order curves against speed.

    ``criteria`` (a :class:`ResonanceCriteria`) gives the threshold, baseline, merge gap,
    order SNR and classification tolerance; ``order_peaks`` is its ``order_peaks`` as the
    caller resolved it.

    The overall level is searched first. With ``order_peaks`` each tracked order is
    then searched against its own baseline (robust quadratic trend in log speed plus
    the running percentile of the residual: order amplitudes rise steeply with speed),
    counting only points where the order stands ``order_snr_db`` above the noise of
    the neighbouring order bins and runs of two points or more; a peak found there that
    no level band holds is added (a whirl seen only in the 1x order is still a speed to
    avoid).

    A maximum on the first or last ``edge_points`` speed points is not a resonance: the
    level may rise further beyond the analysed range (the tail of a peak outside it).
    Such a run still gives its avoid band, and its maximum goes to the edge list
    returned last.
    """
    res_at = (lambda k: None) if speed_res is None else (lambda k: float(speed_res[k]))
    edges = []
    tiny = np.finfo(float).tiny
    width = max(5, int(round(criteria.baseline_fraction * speed.size)))

    def baseline_db(curve_db):
        return _running_percentile(curve_db, width, criteria.baseline_percentile)

    def detrended_baseline_db(curve_db, mask):
        """Trend and percentile from the points in mask only (NaN elsewhere)."""
        x = np.log(speed)
        trend = np.interp(x, x[mask], _robust_trend(x[mask], curve_db[mask]))
        resid = np.where(mask, curve_db - trend, np.nan)
        return trend + _running_percentile(resid, width, criteria.baseline_percentile)

    level_db = 20.0 * np.log10(np.maximum(level, tiny))
    if criteria.baseline_level is not None:
        base_db = np.full(speed.size, 20.0 * math.log10(criteria.baseline_level))
    elif detrend_level:
        base_db = detrended_baseline_db(level_db, np.ones(speed.size, bool))
    else:
        base_db = baseline_db(level_db)
    excess = level_db - base_db
    resonances, bands = [], []

    def at_edge(k):
        return k < edge_points or k >= speed.size - edge_points

    for lo, hi, i, j in _excess_runs(speed, excess, criteria.threshold_db, criteria.merge_gap):
        if j - i + 1 < min_level_points:
            continue  # fewer points than one block spans (overlapping blocks): scatter
        k, v = _peak_speed(speed, level_db, i, j)
        order = float(orders[int(np.argmax(amps[k]))]) if amps.shape[1] else None
        freq = None if order is None else order * v / (2 * math.pi)
        kind = classify_velocity(v, freq, predicted, criteria.tolerance)
        r = Resonance(v, float(excess[k]), order, freq, kind, "level", res_at(k))
        (edges if at_edge(k) else resonances).append(r)
        bands.append((lo, hi))
    for m, order in enumerate(np.atleast_1d(orders) if order_peaks else ()):
        # an order reads its noise floor unless it stands criteria.order_snr_db above it: noise in
        # a single order bin (Rayleigh) would otherwise make peaks everywhere
        floor = np.maximum(floors[:, m], tiny)
        significant = amps[:, m] >= floor * 10 ** (criteria.order_snr_db / 20.0)
        if np.count_nonzero(amps[:, m] > 0) < 5 or not significant.any():
            continue
        curve = 20.0 * np.log10(np.maximum(amps[:, m], tiny))
        # below the noise the excess is set far under any threshold (finite, so band
        # edges still interpolate)
        with np.errstate(invalid="ignore"):
            measured = amps[:, m] > 0  # NaN (no whole revolution) came in as 0
            ex = np.where(significant, curve - detrended_baseline_db(curve, measured),
                          -100.0)
        for lo, hi, i, j in _excess_runs(speed, ex, criteria.threshold_db, criteria.merge_gap):
            if j - i + 1 < min_points:
                continue  # one block: order-bin scatter, not a resonance passed
            if j == i and not _has_raised_neighbour(ex, i, 0.5 * criteria.threshold_db):
                # a lone point whose neighbours sit at the baseline: a resonance as
                # narrow as the point spacing would be missed between points anyway,
                # so this is scatter (e.g. a whirl transient beating with the 1x line)
                continue
            k, v = _peak_speed(speed, curve, i, j)
            if any(b[0] <= v <= b[1] for b in bands):
                continue
            freq = float(order) * v / (2 * math.pi)
            kind = classify_velocity(v, freq, predicted, criteria.tolerance)
            r = Resonance(v, float(ex[k]), float(order), freq, kind, f"order {order:g}",
                          res_at(k))
            (edges if at_edge(k) else resonances).append(r)
            bands.append((lo, hi))
    resonances.sort(key=lambda r: r.velocity_rad_s)
    return 10 ** (base_db / 20.0), tuple(resonances), _union(bands), width, tuple(edges)


def plateaus(command_velocity, fs: float, *, min_dwell_s: float = 0.2,
             settle_fraction: float = 0.2) -> list[slice]:
    """Sample ranges where the commanded velocity holds still (a stepped sweep's plateaus).

    Parameters
    ----------
    command_velocity : array_like, shape (n,)
        The ``command_velocity`` channel. [rad/s]
    fs : float
        Sample rate. [Hz]
    min_dwell_s : float
        Shorter holds are ignored. [s]
    settle_fraction : float
        Leading share of each hold dropped, while the drive settles on the new speed. [1]

    Returns
    -------
    list of slice
        One per plateau with a non-zero command, in time order.
    """
    v = np.asarray(command_velocity, dtype=np.float64)
    if v.ndim != 1 or v.size < 2:
        raise ParameterError("command_velocity must be a 1-D array of at least 2 samples")
    if not 0 <= settle_fraction < 1:
        raise ParameterError(f"settle_fraction must be in [0, 1), got {settle_fraction!r}")
    tol = 1e-9 * max(float(np.max(np.abs(v))), 1.0)
    change = np.flatnonzero(np.abs(np.diff(v)) > tol) + 1
    edges = np.concatenate(([0], change, [v.size]))
    out = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if (b - a) / fs >= min_dwell_s and abs(v[a]) > tol:
            out.append(slice(a + int(settle_fraction * (b - a)), b))
    return out


def sweep_resonances(
    x,
    angle,
    command_velocity="command_velocity",
    fs: float | None = None,
    criteria: ResonanceCriteria | None = None,
    *,
    min_dwell_s: float = 0.2,
    settle_fraction: float = 0.2,
    predicted=None,
    unit: str = "",
    channel: str = "",
) -> RunupResult:
    """Resonant velocities and avoid bands of a stepped ``vibration_sweep`` (plateaus).

    The thesis's vibration sweep (section 4.2) holds the drive at a
    series of velocities. Each plateau of ``command_velocity`` (:func:`plateaus`) gives
    one point: the shaft speed measured by the encoder over it (the firmware's step
    timing makes it differ from the command), the RMS level of ``x``, and the order
    amplitudes by :func:`vibelab.spectral.order_analysis` over the whole revolutions of
    the plateau (NaN below one revolution). The points then go through the same
    baseline, band and classification steps as :func:`runup_resonances`; order peaks
    are searched by default and one plateau is enough (a plateau is a steady
    measurement, not one noisy block) provided a neighbouring plateau stands at least
    half the threshold over its baseline too: a peak narrower than the plateau spacing
    could not be located by the sweep, and a lone high point with quiet neighbours is
    scatter (a lightly damped mode's free transient beating with the order line).

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        Vibration [unit], or a :class:`~vibelab.recording.Recording` holding it, the
        angle and the command.
    angle : str or array_like, shape (n,)
        Encoder angle on the same clock [rad]; with a Recording, its name.
    command_velocity : str or array_like, shape (n,)
        Commanded velocity, same clock [rad/s]; with a Recording, its name (default
        ``"command_velocity"``).
    fs : float or str, optional
        Sample rate of an array (required) [Hz]; with a Recording, None (its rate) or
        the vibration channel's name (instead of ``channel``).
    criteria : ResonanceCriteria, optional
        Orders, baseline, threshold, merging and classification tolerance; default
        ``ResonanceCriteria()`` (``order_peaks=None`` is on here).
    min_dwell_s : float
        Shorter holds of the command are not plateaus (:func:`plateaus`). [s]
    settle_fraction : float
        Leading share of each plateau dropped while the drive settles. [1]
    predicted : DriveModes, optional
        Predicted modes of the rig, to classify each resonance against.
    unit : str
        Unit of an array ``x`` (a Recording's channel has its own).
    channel : str
        Name of ``x`` (kept in ``parameters["channel"]``); with a Recording, the
        vibration channel taken.

    Returns
    -------
    RunupResult
        One point per plateau (plateaus at one speed merged); ``speed_resolution_rad_s``
        is None.
    """
    angle = named_channel(x, angle, "angle")
    command_velocity = named_channel(x, command_velocity, "command_velocity")
    x, fs, channel, unit = channel_input(x, fs, channel, unit)
    c = _band_criteria(criteria)
    order_peaks = c.order_peaks is None or c.order_peaks  # None: on for plateaus
    xv = np.asarray(x, dtype=np.float64)
    th = np.asarray(angle, dtype=np.float64)
    if xv.shape != th.shape or xv.shape != np.shape(command_velocity):
        raise ParameterError("x, angle and command_velocity must have the same length")
    segs = plateaus(command_velocity, fs, min_dwell_s=min_dwell_s,
                    settle_fraction=settle_fraction)
    orders_arr = np.array(c.orders)
    speed, level, amps, floors = [], [], [], []
    for seg in segs:
        n = seg.stop - seg.start
        turned = th[seg.stop - 1] - th[seg.start]
        spd = abs(turned) / ((n - 1) / fs)
        xs = xv[seg] - xv[seg].mean()
        revs = int(abs(turned) / (2 * math.pi))
        a = f = np.full(orders_arr.size, np.nan)
        if revs >= 1 and np.all(np.abs(orders_arr * revs - np.round(orders_arr * revs)) < 1e-9):
            try:
                res = sp.order_analysis(xs, th[seg], fs, orders=orders_arr,
                                        revs_per_block=revs, overlap=0.0,
                                        min_speed=0.5 * spd)
                a = np.median(res.amplitudes, axis=0)
                f = np.median(_order_noise_floor(res.order_spectra,
                                                 np.round(orders_arr * revs)), axis=0)
            except ParameterError:
                pass
        speed.append(spd)
        level.append(math.sqrt(float(np.mean(xs**2))))
        amps.append(a)
        floors.append(f)
    if len(speed) < 5:
        raise ParameterError(
            f"only {len(speed)} plateaus of at least {min_dwell_s:g} s in the command",
            hint="a stepped sweep needs 5 or more; use runup_resonances for a ramp",
        )
    idx = np.argsort(speed)
    speed, level, amps, floors = _merge_equal_speeds(
        np.array(speed)[idx], np.array(level)[idx], np.array(amps)[idx],
        np.array(floors)[idx], tolerance=c.merge_tolerance)
    base, resonances, bands, width, edges = _resonances(
        speed, level, np.nan_to_num(amps, nan=0.0), np.nan_to_num(floors, nan=np.inf),
        orders_arr, c, order_peaks=order_peaks, predicted=predicted, min_points=1)
    return RunupResult(
        speed, level, base, orders_arr, amps, resonances, bands, c.threshold_db, unit,
        {"fs": float(fs), "method": "plateaus", "n_plateaus": len(segs),
         "min_dwell_s": min_dwell_s, "settle_fraction": settle_fraction,
         "baseline_points": width, **_criteria_parameters(c), "order_peaks": order_peaks,
         "criteria": c, "channel": channel},
        edge_maxima=edges,
    )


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
@dataclass(frozen=True, eq=False)
class ModesVsPosition:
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

    def __repr__(self) -> str:
        return self._summary().text()

    def _repr_html_(self) -> str:
        return self._summary().html()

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
