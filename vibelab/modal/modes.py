"""Modes of one channel: frequency, damping ratio and amplitude from a PSD, an FRF or a free decay.

:func:`estimate_modes` (peaks by :func:`vibelab.spectral.find_peaks`, each refined by a
single-mode fit), :func:`modes_from_spectrum` for a stored spectrum, and the lines the
drive excites (:func:`line_envelope`; :func:`drive_lines` is
:mod:`vibelab.modal.excitation`'s), which are tones, not modes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np

from .. import spectral as sp
from .._display import Summarised, Summary
from .._json import json_safe
from .._validation import (
    channel_input,
    check_fs,
    check_options,
    check_signal,
    is_recording,
    named_channel,
    recording_channel,
)
from ..errors import ParameterError
from .excitation import drive_lines

__all__ = [
    "Mode", "ModalEstimate", "estimate_modes", "modes_from_spectrum", "MODE_CRITERIA",
    "TRANSIENT_LINE", "UNRESOLVED_LINE", "STORED_UNRESOLVED", "band_envelope", "line_envelope",
    "drive_lines",
]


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
    """An optional number as a JSON float: None where unknown, NaN or infinite."""
    return None if value is None else json_safe(float(value))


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


@dataclass(frozen=True, eq=False, repr=False)
class ModalEstimate(Summarised):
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
        (:func:`vibelab.modal.excitation.excitation_lines`) of the peak search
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
