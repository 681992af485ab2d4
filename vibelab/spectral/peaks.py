"""Spectral peaks: sub-bin frequency, half-power damping, SNR and prominence thresholds.

:func:`find_peaks` / :func:`peaks_from_arrays` with the options of
:class:`PeakCriteria`; drive excitation lines are left out.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np
from scipy import signal as _sig

from .._display import Summarised, Summary
from .._validation import check_int as _check_int
from .._validation import check_options
from .._validation import check_positive as _check_positive
from ..errors import ParameterError
from .estimators import Spectrum
from .orders import ExcitationLines

__all__ = ["Peak", "Peaks", "PeakCriteria", "find_peaks", "peaks_from_arrays", "snr_threshold_db"]


# --------------------------------------------------------------------------- peaks
@dataclass(frozen=True)
class Peak:
    """One spectral peak.

    Attributes
    ----------
    frequency_hz : float
        Interpolated peak frequency. [Hz]
    amplitude : float
        Interpolated peak value in the spectrum's unit and scaling (an amplitude for an
        amplitude spectrum or FRF, a density for a PSD).
    damping_ratio : float or None
        Half-power estimate ``(f2 - f1) / (2 f_n)``; None when the peak is not resolved
        (bandwidth below ``min_bandwidth_bins`` resolutions, or a half-power point not
        reached before a neighbouring peak or the band edge). [1]
    bandwidth_hz : float or None
        ``f2 - f1``. [Hz]
    snr_db : float
        Peak power over the local noise floor. [dB]
    prominence_db : float
        Height above the higher of the two surrounding valleys. [dB]
    index : int
        Bin of the local maximum.
    label : str
        Excitation line the peak sits on ("" if none).
    """

    frequency_hz: float
    amplitude: float
    damping_ratio: float | None
    bandwidth_hz: float | None
    snr_db: float
    prominence_db: float
    index: int
    label: str = ""

    def to_dict(self) -> dict:
        """The three keys the CLI prints: frequency_hz, amplitude, damping_ratio."""
        return {"frequency_hz": self.frequency_hz, "amplitude": self.amplitude,
                "damping_ratio": self.damping_ratio}


@dataclass(frozen=True, eq=False, repr=False)
class Peaks(Summarised):
    """Peaks found in a spectrum, strongest first, and those left out as drive excitation.

    Attributes
    ----------
    peaks : tuple of Peak
        Accepted peaks, strongest (highest ``amplitude``) first.
    excluded : tuple of Peak
        Peaks on an excitation line (their ``label`` says which).
    spectrum : Spectrum or None
        The spectrum searched (for plotting).
    parameters : mapping
        Thresholds and options used.
    """

    peaks: tuple
    excluded: tuple = ()
    spectrum: Spectrum | None = None
    parameters: Mapping = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))

    def __len__(self):
        return len(self.peaks)

    def __iter__(self):
        return iter(self.peaks)

    def __getitem__(self, i):
        return self.peaks[i]

    @property
    def frequencies(self) -> np.ndarray:
        """Frequencies of the accepted peaks. [Hz]"""
        return np.array([p.frequency_hz for p in self.peaks])

    def _summary(self) -> Summary:
        spec = self.spectrum
        unit = f" [{spec.unit}]" if spec is not None and spec.unit else ""
        of = f" of {spec.channel}" if spec is not None and spec.channel else ""
        rows = [(p.frequency_hz, p.amplitude, p.damping_ratio, p.snr_db, p.prominence_db,
                 p.label or "") for p in self.peaks]
        rows += [(p.frequency_hz, p.amplitude, p.damping_ratio, p.snr_db, p.prominence_db,
                  f"excluded: {p.label}") for p in self.excluded]
        return Summary(f"Peaks{of}", [("accepted", len(self.peaks)),
                                      ("excluded", len(self.excluded))],
                       ("frequency [Hz]", f"amplitude{unit}", "damping ratio", "SNR [dB]",
                        "prominence [dB]", "line"), rows)

    def to_frame(self, include_excluded: bool = False):
        """One row per peak: the :class:`Peak` fields plus ``excluded``.

        Parameters
        ----------
        include_excluded : bool, optional
            Default False: the accepted peaks only; True: also the peaks left out as
            excitation lines, after them, with ``excluded`` True.

        Returns
        -------
        pandas.DataFrame
            One column per :class:`Peak` field (``frequency_hz`` [Hz], ``amplitude`` in
            the spectrum's unit...) and ``excluded``; the accepted peaks strongest first.
        """
        import pandas as pd

        rows = [{**p.__dict__, "excluded": False} for p in self.peaks]
        if include_excluded:
            rows += [{**p.__dict__, "excluded": True} for p in self.excluded]
        cols = list(Peak.__dataclass_fields__) + ["excluded"]
        return pd.DataFrame(rows, columns=cols)

    def plot(self, ax=None):
        """The spectrum with accepted peaks (o) and excluded lines (x); returns the axes.

        :meth:`Spectrum.plot` of :attr:`spectrum` (when there is one), the accepted peaks
        as ``o`` and the excluded ones as ``x`` at (frequency [Hz], amplitude), and a
        table of them beside the axes.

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
        from ..plot.spectra import peaks_plot

        return peaks_plot(self, ax=ax)


def _noise_floor(power: np.ndarray, floor_bins: int, averages: float = 1.0,
                 at=None) -> np.ndarray:
    """Local noise floor (median level of the noise) from a low quantile of each block.

    The 25th percentile of each block of ``floor_bins`` bins, scaled by the noise-only
    ratio median / 25th percentile of a gamma(K, 1/K) variable (K = ``averages``), and
    interpolated in log between block centres: peaks covering up to 3/4 of a block do
    not raise it, as they would raise a plain median. ``at``: the bins to evaluate it at
    (default every bin).
    """
    from scipy import stats

    n = power.size
    nb = max(1, n // floor_bins)
    edges = np.linspace(0, n, nb + 1).astype(int)
    centres = 0.5 * (edges[:-1] + edges[1:] - 1)
    tiny = np.finfo(float).tiny
    k = max(float(averages), 1.0)
    ratio = stats.gamma.median(k, scale=1 / k) / stats.gamma.ppf(0.25, k, scale=1 / k)
    low = np.array([np.percentile(power[a:b], 25.0)
                    for a, b in zip(edges[:-1], edges[1:], strict=True)])
    logm = np.log(np.maximum(low * ratio, tiny))
    return np.exp(np.interp(np.arange(n) if at is None else at, centres, logm))


def _half_power_crossing(freq, power, k, level, direction, others):
    """Frequency where ``power`` first falls below ``level`` walking from bin k, or None.

    None at the band edge, or when the walk reaches another candidate peak (bin in
    ``others``) first: the two modes overlap and the bandwidth is not this peak's.
    The crossing is interpolated linearly in power.
    """
    n = power.size
    i = k
    while True:
        j = i + direction
        if j < 0 or j >= n or j in others:
            return None
        if power[j] < level:
            frac = (power[i] - level) / (power[i] - power[j])
            return freq[i] + frac * (freq[j] - freq[i])
        i = j


#: Samples of the short window a long window's leakage envelope is computed from, and
#: the distance [bins] up to which that short window's envelope is used as it is.
_ENV_POINTS = 2**16


_ENV_NEAR = _ENV_POINTS // 32


def _periodic_resample(w: np.ndarray, m: int) -> np.ndarray:
    """``m`` samples of the shape ``w`` samples: ``f(k / m)`` from ``w[j] = f(j / n)``."""
    n = w.size
    return np.interp(np.arange(m) * (n / m), np.arange(n + 1), np.append(w, w[0]))


def _leakage_envelope(w: np.ndarray, n: int | None = None):
    """``env(d)``: largest ``|W(x)|^2 / |W(0)|^2`` for ``|x| >= d`` bins, as a function.

    Parameters
    ----------
    w : ndarray
        Samples of the window; with ``n`` larger than ``w.size``, a shorter sampling of
        the same shape (``w[k] = f(k / w.size)`` for the length-``n`` ``f(k / n)``).
    n : int, optional
        Length of the window the spectrum was made with; default ``w.size``.

    Notes
    -----
    Up to ``_ENV_POINTS`` samples the DTFT is sampled every quarter bin (an FFT of
    ``4 n`` points) and the envelope is its running maximum from far to near. A longer
    window is first resampled to ``_ENV_POINTS`` samples of the same shape: within
    ``d <= _ENV_NEAR`` bins the short window's DTFT differs from the long one's only by
    aliasing of order ``(pi d / m)^2 / 3`` in power (0.3 % at ``d = m / 32``, boxcar;
    less for smoother windows). Beyond, the sidelobes fall as a power law in the
    Dirichlet distance ``u(d) = (n / pi) sin(pi d / n)`` (the denominator of the
    length-``n`` Dirichlet kernel every window's DTFT is built from):
    ``env(d) = env(D) (u(D) / u(d))^p`` with ``p`` read from ``env(D / 2) / env(D)``,
    ``D = _ENV_NEAR`` (p = 2 for windows with a step at the ends, 4 for a kink, 6 for
    Hann). Cost: one FFT of ``4 _ENV_POINTS`` points, whatever ``n``.

    References
    ----------
    .. [1] F. J. Harris, "On the use of windows for harmonic analysis with the discrete
       Fourier transform", Proc. IEEE 66(1), 51-83, 1978 (sidelobe decay rates).
    """
    w = np.asarray(w, dtype=np.float64)
    n = w.size if n is None else int(n)
    if w.size > _ENV_POINTS:
        w = _periodic_resample(w, _ENV_POINTS)
    m = w.size
    pad = 4
    mag = np.abs(np.fft.rfft(w, pad * m)) ** 2
    mag /= mag[0]
    env = np.maximum.accumulate(mag[::-1])[::-1]  # running max from far to near
    step = 1.0 / pad
    if n == m:
        def lookup(d):
            i = int(math.floor(d / step))
            return float(env[i]) if i < env.size else float(env[-1])

        return lookup
    near = min(_ENV_NEAR, m // 32) if m >= 64 else m // 2
    e_near = float(env[pad * near])
    e_half = float(env[pad * near // 2])

    def u(d):
        return (n / math.pi) * math.sin(math.pi * min(d, 0.5 * n) / n)

    p = (math.log(e_half / e_near) / math.log(u(near) / u(near / 2))
         if e_near > 0 and e_half > e_near else 0.0)

    def lookup_long(d):
        if d <= near:
            return float(env[int(math.floor(d / step))])
        return e_near * (u(near) / u(d)) ** p

    return lookup_long


def _lorentz_fit(freq, power, f1, f2):
    """Fit ``1/P = a (f - f0)^2 + b`` to bins in [f1, f2]; (f0, half-power bandwidth) or None."""
    sel = (freq >= f1) & (freq <= f2)
    if sel.sum() < 4:
        return None
    f = freq[sel]
    y = 1.0 / power[sel]
    fc = 0.5 * (f1 + f2)
    c2, c1, c0 = np.polyfit(f - fc, y, 2, w=power[sel])  # weight ~ 1/y: relative errors
    if c2 <= 0:
        return None
    f0 = -c1 / (2.0 * c2)
    b = c0 - c1**2 / (4.0 * c2)
    if b <= 0 or abs(f0) > 0.5 * (f2 - f1):
        return None
    return float(fc + f0), float(2.0 * math.sqrt(b / c2))


def _larger_neighbour(mag, k):
    """``(|X_{k+-1}| / |X_k|, +-1)`` for the larger of the two neighbours of bin k (the
    right one on a tie): the sign is the side the true frequency lies on; the ratio is
    what a window's estimator turns into the distance from bin k (it is not a distance
    itself)."""
    left, right = mag[k - 1], mag[k + 1]
    if right >= left:
        return right / mag[k], 1.0
    return left / mag[k], -1.0


def _grandke_hann(mag, k):
    """Exact sine estimator for a periodic Hann window: (delta, amplitude factor)."""
    alpha, sign = _larger_neighbour(mag, k)
    delta = (2.0 * alpha - 1.0) / (alpha + 1.0)
    delta = min(max(delta, 0.0), 0.5)
    if delta == 0.0:
        gain = 1.0
    else:
        gain = math.sin(math.pi * delta) / (math.pi * delta * (1.0 - delta**2))
    return sign * delta, 1.0 / gain


def _grandke_boxcar(mag, k):
    """Exact sine estimator for a rectangular window: (delta, amplitude factor)."""
    alpha, sign = _larger_neighbour(mag, k)
    delta = min(max(alpha / (1.0 + alpha), 0.0), 0.5)  # |X_k+1 / X_k| = delta / (1 - delta)
    gain = 1.0 if delta == 0.0 else math.sin(math.pi * delta) / (math.pi * delta)
    return sign * delta, 1.0 / gain


def snr_threshold_db(n_bins: int, averages: float = 1.0, false_alarm: float = 0.01) -> float:
    """Peak-over-median level white noise exceeds in a fraction ``false_alarm`` of spectra. [dB]

    A PSD bin of white noise averaged over ``K`` independent segments is distributed as
    ``chi^2_{2K} / (2K)`` (gamma with shape K, scale 1/K); one of ``n_bins`` bins
    exceeds ``x`` with probability about ``n_bins P(X > x)``. The threshold is that
    ``x`` over the distribution's median, as the noise floor is a median.
    (A single FFT has K = 1: 13.7 dB for 10^5 bins.)

    Parameters
    ----------
    n_bins : int
        Bins searched for a peak.
    averages : float
        Independent segments averaged per bin ``K``.
    false_alarm : float
        Probability that the largest bin of a noise spectrum exceeds the threshold.

    Returns
    -------
    float
        The threshold over the median. [dB]
    """
    from scipy import stats

    k = max(float(averages), 1.0)
    p = min(max(false_alarm / max(int(n_bins), 1), 1e-300), 0.5)
    x = stats.gamma.isf(p, k, scale=1.0 / k)
    return float(10.0 * np.log10(x / stats.gamma.median(k, scale=1.0 / k)))


@dataclass(frozen=True)
class PeakCriteria:
    """What makes a local maximum of a spectrum a peak, and how the peak is measured.

    The acceptance criteria of :func:`find_peaks` and :func:`peaks_from_arrays` (search
    band, thresholds, the lines to leave out) and the estimators they use (sub-bin
    interpolation, half-power damping), in one frozen object: build it once, change a
    field with :func:`dataclasses.replace`. What describes the data (frequencies,
    resolution, averages, window) comes from the spectrum. Every field is checked on
    construction.

    Attributes
    ----------
    fmin, fmax : float or None
        Search band, inclusive; None: from the first bin / to the last (``fmax=inf`` is
        kept as None). [Hz]
    min_snr_db : float or None
        Minimum peak power over the local noise floor (block median). Default (None):
        :func:`snr_threshold_db` for the number of independent bins searched, the
        spectrum's averages and ``false_alarm``, so white noise gives a spurious peak in
        about ``false_alarm`` of spectra. At least 0 dB: a threshold under the floor
        would accept noise. [dB]
    min_prominence_db : float or None
        Minimum prominence of the peak in 10 log10(power). Default (None): the larger of
        6 dB and the SNR threshold, because the dips of an un-averaged noisy spectrum are
        as deep as its peaks are high. [dB]
    min_bandwidth_bins : float
        Damping is reported only when the half-power bandwidth spans at least this many
        resolutions; a narrower peak is the window's, not the structure's. [1]
    floor_bins : int or None
        Block length of the noise floor estimate (a scaled 25th percentile per block);
        None (or 0, kept as None): the whole search band (one level). Blocks must be
        much wider than the peaks *and their skirts* -- the skirts of a mode with
        zeta = 0.05 stay above a 20 dB noise floor for 10 half-bandwidths -- so give a
        block length only for a strongly sloping floor. [bins]
    false_alarm : float
        Wanted probability of a noise peak per spectrum, in (0, 1) (for the default SNR
        and prominence thresholds). [1]
    exclude : ExcitationLines or tuple of float or None
        Drive excitation lines (:func:`vibelab.modal.excitation.excitation_lines`) or
        bare frequencies to leave out; a sequence is kept as a sorted tuple of float (a
        string or a bare number is refused: give ``[50.0]``). [Hz]
    exclude_tolerance_hz : float or None
        Distance to a line that counts as on it; None: two resolutions. [Hz]
    interpolation : {"parabolic", "hann", "boxcar"} or None
        Sub-bin estimator: ``"parabolic"`` fits a parabola to 10 log10(power) at the
        three top bins (any window, resonance peaks; for a *sine* it is biased by the
        window's shape: up to 0.17 bin and -2.7 dB under a boxcar, about 0.02 bin on a
        Hann Welch PSD); ``"hann"`` / ``"boxcar"`` are Grandke's exact estimators for a
        sine under a periodic Hann / rectangular window (amplitude spectra). None:
        :func:`find_peaks` takes ``"hann"`` / ``"boxcar"`` for an un-padded Hann /
        boxcar amplitude spectrum and ``"parabolic"`` otherwise;
        :func:`peaks_from_arrays` takes ``"parabolic"``.
    damping_method : {"fit", "crossing"}
        How the half-power bandwidth is read once the raw half-power crossings show the
        peak is resolved. ``"crossing"``: the interpolated crossings themselves.
        ``"fit"``: the half-power bandwidth of a least-squares fit of
        ``1 / P = a (f - f_0)^2 + b`` (the single-mode shape near resonance) to the bins
        inside the crossings, which uses every bin of the peak instead of the noisy
        maximum and two crossings; its ``f_0`` then replaces the interpolated frequency.
        The fit uses the bins down to a quarter of the peak when no neighbour is closer.
    leakage_margin_db : float
        A candidate below a stronger peak's sidelobe envelope (the window's ``|W|^2``
        beyond that distance) plus this margin is leakage and is dropped; without noise,
        every sidelobe of a pure tone would otherwise pass the thresholds. Applies when
        the window is known. [dB]
    min_separation_hz : float
        A candidate closer than this to a stronger accepted peak is dropped (one broad or
        rippled peak, e.g. a resonance swept through in a run-up, reported once). [Hz]

    Examples
    --------
    >>> from dataclasses import replace
    >>> c = PeakCriteria(fmin=5.0, min_snr_db=10.0)
    >>> replace(c, fmax=400.0).fmax
    400.0
    """

    fmin: float | None = None
    fmax: float | None = None
    min_snr_db: float | None = None
    min_prominence_db: float | None = None
    min_bandwidth_bins: float = 4.0
    floor_bins: int | None = None
    false_alarm: float = 0.01
    exclude: ExcitationLines | tuple | None = None
    exclude_tolerance_hz: float | None = None
    interpolation: str | None = None
    damping_method: str = "fit"
    leakage_margin_db: float = 6.0
    min_separation_hz: float = 0.0

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        def optional(name, check, **kw):
            value = getattr(self, name)
            if value is not None:
                put(name, check(value, name, **kw))

        optional("fmin", _check_positive, allow_zero=True, hint="the lowest frequency, in Hz")
        if self.fmax is not None and not isinstance(self.fmax, bool) and (
                isinstance(self.fmax, numbers.Real) and self.fmax == math.inf):
            put("fmax", None)  # no upper bound, as None
        optional("fmax", _check_positive, hint="the highest frequency in Hz, or None (or inf) "
                                               "for the last bin")
        if self.fmin is not None and self.fmax is not None and not self.fmin < self.fmax:
            raise ParameterError(f"fmin={self.fmin:g} Hz must be below fmax={self.fmax:g} Hz",
                                 hint="give the search band as fmin < fmax")
        for name in ("min_snr_db", "min_prominence_db"):
            optional(name, _check_positive, allow_zero=True,
                     hint="a level in dB, or None for the false-alarm threshold; below "
                          "0 dB the threshold lies under the noise floor and accepts noise")
        put("min_bandwidth_bins", _check_positive(
            self.min_bandwidth_bins, "min_bandwidth_bins", allow_zero=True,
            hint="a number of resolutions, e.g. 4; 0 reports every damping"))
        if self.floor_bins is not None and not isinstance(self.floor_bins, bool) and (
                isinstance(self.floor_bins, numbers.Real) and self.floor_bins == 0):
            put("floor_bins", None)  # 0: the whole band, as None
        optional("floor_bins", _check_int, minimum=3,
                 hint="a block of bins much wider than the peaks, or None (or 0) for one "
                      "level")
        fa = self.false_alarm
        if not (isinstance(fa, numbers.Real) and not isinstance(fa, bool) and 0 < fa < 1):
            raise ParameterError(f"false_alarm must be a probability in (0, 1), got {fa!r}",
                                 hint="e.g. 0.01: one noise peak in a hundred spectra")
        put("false_alarm", float(fa))
        if self.exclude is not None and not isinstance(self.exclude, ExcitationLines):
            try:
                if isinstance(self.exclude, str | bytes):  # "50" is not [5.0, 0.0]
                    raise TypeError
                lines = np.sort(np.asarray(list(self.exclude), dtype=np.float64))
            except (TypeError, ValueError):
                raise ParameterError(
                    f"exclude must be ExcitationLines or a sequence of frequencies in Hz, "
                    f"got {self.exclude!r}",
                    hint="e.g. modal.excitation.excitation_lines(speed) or [50.0]"
                ) from None
            if lines.ndim != 1 or not np.all(np.isfinite(lines)):
                raise ParameterError(f"exclude must hold finite frequencies in Hz, got "
                                     f"{self.exclude!r}", hint="e.g. [50.0, 100.0]")
            put("exclude", tuple(float(f) for f in lines))
        optional("exclude_tolerance_hz", _check_positive, allow_zero=True,
                 hint="a distance in Hz, or None for two resolutions")
        if self.interpolation not in (None, "parabolic", "hann", "boxcar"):
            raise ParameterError(
                f"interpolation must be 'parabolic', 'hann' or 'boxcar', got "
                f"{self.interpolation!r}", hint="or None to pick from the spectrum's window")
        if self.damping_method not in ("fit", "crossing"):
            raise ParameterError(
                f"damping_method must be 'fit' or 'crossing', got {self.damping_method!r}",
                hint="'fit' uses every bin of the peak, 'crossing' the half-power points")
        put("leakage_margin_db", _check_positive(
            self.leakage_margin_db, "leakage_margin_db", allow_zero=True,
            hint="a level in dB over the sidelobe envelope, e.g. 6"))
        put("min_separation_hz", _check_positive(self.min_separation_hz, "min_separation_hz",
                                                 allow_zero=True,
                                                 hint="0 (every peak) or a band in Hz"))


_DEFAULT_PEAKS = PeakCriteria()


def _criteria(criteria) -> PeakCriteria:
    """``criteria`` checked to be a :class:`PeakCriteria` (None: the defaults)."""
    return check_options(criteria, PeakCriteria, "criteria", default=_DEFAULT_PEAKS,
                         hint="e.g. PeakCriteria(fmin=5.0, min_snr_db=10.0)")


def peaks_from_arrays(frequencies, values, criteria: PeakCriteria | None = None, *,
                      power: bool, resolution_hz=None, averages=1.0, kernel_var_bins2=0.0,
                      window=None, window_length=None, n_peaks=None) -> tuple:
    """Peaks of a magnitude or power curve (the array layer of :func:`find_peaks`).

    Parameters
    ----------
    frequencies : array_like, shape (n,)
        Uniformly spaced bin frequencies. [Hz]
    values : array_like, shape (n,)
        Magnitudes (``power=False``: amplitude, |FRF|) or powers (``power=True``: PSD).
    criteria : PeakCriteria, optional
        Search band, thresholds, lines to leave out and estimators; default
        ``PeakCriteria()`` (``interpolation=None`` is ``"parabolic"`` here).
    power : bool
        Whether ``values`` are a power quantity; decides the half-power level
        (``peak / 2`` for power, ``peak / sqrt(2)`` for magnitude).
    resolution_hz : float, optional
        True resolution (``fs / segment length``); default the bin spacing. [Hz]
    averages : float
        Equivalent independent averages behind each bin (1 for one FFT; Welch's
        ``parameters["averages"]``), for the default SNR threshold. [1]
    kernel_var_bins2 : float
        Variance of the spectral window's power kernel in bins^2 (Welch's
        ``parameters["kernel_variance_bins2"]``, 1/3 for Hann); the bandwidth is corrected
        to first order for the smearing, ``g = g_obs - 1.5 s^2 / g_obs`` (half-widths).
        0 for spectra of transients that decay inside a boxcar record (no smearing).
        [bins^2]
    window : array_like, optional
        The window samples the spectrum was made with, for the leakage test of
        ``criteria.leakage_margin_db``; None: no leakage test.
    window_length : int, optional
        Length of the window the spectrum was made with, when ``window`` holds a shorter
        sampling of the same shape (``find_peaks`` passes 2^16 samples of a long window);
        default ``len(window)``.
    n_peaks : int, optional
        Keep at most this many (strongest).

    Returns
    -------
    (peaks, excluded) : tuple of tuple of Peak
        Both strongest first.

    Notes
    -----
    Parabolic interpolation on log power at bins ``k-1, k, k+1`` with values
    ``a, b, c``: ``delta = (a - c) / (2 (a - 2 b + c))``, peak ``b - (a - c) delta / 4``.
    Grandke (Hann): with ``alpha = |X_{k+1}| / |X_k|`` (larger neighbour)
    ``delta = (2 alpha - 1) / (alpha + 1)``, amplitude ``|X_k| / W(delta)``,
    ``W(d) = sinc(d) / (1 - d^2)``; (rectangular) ``delta = alpha / (1 + alpha)``,
    ``W(d) = sinc(d)``. Near a lightly damped resonance
    ``1 / |H|^2 ~ 4 w_n^2 ((w - w_n)^2 + (zeta w_n)^2)``, a parabola in ``f`` whose
    half-power points are ``f_0 +/- sqrt(b/a)`` (the ``"fit"`` method).
    Half-power damping ``zeta = (f2 - f1) / (2 f_n)``
    with ``f1, f2`` where the power falls to half its peak ([3]_);
    reliable for zeta below about 0.1.

    References
    ----------
    .. [1] T. Grandke, "Interpolation algorithms for discrete Fourier transforms of
       weighted signals", IEEE Trans. Instrum. Meas. 32(2), 350-355, 1983.
    .. [2] J. O. Smith, *Spectral Audio Signal Processing*, "Quadratic Interpolation of
       Spectral Peaks", CCRMA 2011.
    .. [3] D. J. Ewins, *Modal Testing*, 2nd ed., Research Studies Press 2000, sec. 4.3
       (half-power points).
    """
    crit = _criteria(criteria)
    interpolation = crit.interpolation or "parabolic"
    freq = np.asarray(frequencies, dtype=np.float64)
    vals = np.asarray(values)
    if np.iscomplexobj(vals) or (vals.size and vals.min() < 0):  # else no copy to make
        vals = np.abs(vals)
    if freq.ndim != 1 or vals.shape != freq.shape:
        raise ParameterError(
            f"frequencies {freq.shape} and values {vals.shape} must be 1-D of the same length"
        )
    if freq.size < 3:
        raise ParameterError("a peak search needs at least 3 frequency bins")
    if n_peaks is not None:
        n_peaks = _check_int(n_peaks, "n_peaks", minimum=1, hint="or None for every peak")
    df = float(freq[1] - freq[0])
    res = df if resolution_hz is None else float(resolution_hz)
    pw = vals**2 if not power else np.asarray(vals, dtype=np.float64)  # read only below
    tiny = np.finfo(float).tiny
    logp = np.maximum(pw, tiny)
    np.log10(logp, out=logp)
    logp *= 10.0
    lo = 0 if crit.fmin is None else int(np.searchsorted(freq, crit.fmin, side="left"))
    hi = freq.size if crit.fmax is None else int(np.searchsorted(freq, crit.fmax, side="right"))
    if hi - lo < 3:
        raise ParameterError(f"band [{crit.fmin}, {crit.fmax}] Hz holds fewer than 3 bins")
    # independent bins: zero padding (bin spacing < resolution) adds none
    n_indep = max(1, int((hi - lo) * min(df / res, 1.0)))
    min_snr_db, min_prominence_db = crit.min_snr_db, crit.min_prominence_db
    if min_snr_db is None:
        min_snr_db = snr_threshold_db(n_indep, averages, crit.false_alarm)
    if min_prominence_db is None:
        min_prominence_db = max(6.0, snr_threshold_db(n_indep, averages, crit.false_alarm))
    idx, props = _sig.find_peaks(logp[lo:hi], prominence=min_prominence_db)
    # the noise floor at the candidate bins only (it is read nowhere else)
    floor = _noise_floor(pw[lo:hi], int(crit.floor_bins or (hi - lo)), averages, at=idx)
    idx = idx + lo
    if isinstance(crit.exclude, ExcitationLines):
        lines = crit.exclude
    elif crit.exclude is not None:  # PeakCriteria keeps them sorted
        fl = np.asarray(crit.exclude, dtype=np.float64)
        lines = ExcitationLines(fl, tuple(f"{f:g} Hz" for f in fl), ("given",) * fl.size, 0.0)
    else:
        lines = None
    tol = 2.0 * res if crit.exclude_tolerance_hz is None else float(crit.exclude_tolerance_hz)
    found, excluded = [], []
    strong = pw[idx] >= floor * 10.0 ** (min_snr_db / 10.0)
    candidates = set(int(i) for i in idx[strong])  # peaks that block a half-power walk
    env = None if window is None else _leakage_envelope(np.asarray(window, dtype=np.float64),
                                                        window_length)
    margin = 10.0 ** (crit.leakage_margin_db / 10.0)
    kept: list[tuple[float, float]] = []  # (frequency, power) of stronger accepted peaks
    # the loop's first test, for every candidate at once: a noise spectrum of 10^7 bins
    # has 10^5 prominent wiggles, and a Python loop over them cost seconds
    snr_all = np.maximum(pw[idx], tiny) / np.maximum(floor, tiny)
    np.log10(snr_all, out=snr_all)
    snr_all *= 10.0
    keep = np.flatnonzero((snr_all >= min_snr_db) & (idx != 0) & (idx != freq.size - 1))
    # strongest first among those only (a stable sort keeps their relative order, so
    # this is the order of sorting every candidate and then dropping the others)
    order = keep[np.argsort(-pw[idx[keep]], kind="stable")]
    for k, prom, flo in zip(idx[order], props["prominences"][order], floor[order], strict=True):
        snr = float(10.0 * np.log10(max(pw[k], tiny) / max(flo, tiny)))
        if snr < min_snr_db or k == 0 or k == freq.size - 1:
            continue
        if env is not None and any(
            pw[k] < p_i * margin * env(abs(freq[k] - f_i) / res) for f_i, p_i in kept
        ):
            continue  # a sidelobe of a stronger line, not a peak of its own
        if crit.min_separation_hz and any(abs(freq[k] - f_i) < crit.min_separation_hz
                                       for f_i, _ in kept):
            continue
        if interpolation in ("hann", "boxcar") and not power:
            est = _grandke_hann if interpolation == "hann" else _grandke_boxcar
            delta, corr = est(vals, k)
            f_pk = freq[k] + delta * df
            p_pk = (vals[k] * corr) ** 2
        else:
            a, b, c = logp[k - 1], logp[k], logp[k + 1]
            den = a - 2.0 * b + c
            delta = 0.0 if den == 0 else 0.5 * (a - c) / den
            delta = min(max(delta, -0.5), 0.5)
            f_pk = freq[k] + delta * df
            p_pk = 10.0 ** ((b - 0.25 * (a - c) * delta) / 10.0)
        level = 0.5 * p_pk
        others = candidates - {int(k)}
        f1 = _half_power_crossing(freq, pw, k, level, -1, others)
        f2 = _half_power_crossing(freq, pw, k, level, +1, others)
        if f1 is None or f2 is None or (f2 - f1) < crit.min_bandwidth_bins * res:
            zeta, bw = None, None
        else:
            bw = float(f2 - f1)
            if crit.damping_method == "fit":
                # fit over the band down to a quarter of the peak where it is clear of
                # neighbours (more bins, less scatter), else the half-power band
                g1 = _half_power_crossing(freq, pw, k, 0.25 * p_pk, -1, others)
                g2 = _half_power_crossing(freq, pw, k, 0.25 * p_pk, +1, others)
                fit = _lorentz_fit(freq, pw, g1 if g1 is not None else f1,
                                   g2 if g2 is not None else f2)
                if fit is not None:
                    f_pk, bw = fit
            if kernel_var_bins2:
                # first-order removal of the window's spectral smearing (variance s^2):
                # half-width g_obs = g + 1.5 s^2 / g for a Lorentzian
                g_obs = 0.5 * bw
                s2 = kernel_var_bins2 * res**2
                bw = 2.0 * max(g_obs - 1.5 * s2 / g_obs, 0.5 * g_obs)
            zeta = float(bw / (2.0 * f_pk))
        amp = p_pk if power else math.sqrt(p_pk)
        label = lines.near(f_pk, tol) if lines is not None else None
        pk = Peak(float(f_pk), float(amp), zeta, bw, snr, float(prom), int(k), label or "")
        (excluded if label else found).append(pk)
        kept.append((float(freq[k]), float(pw[k])))
    found.sort(key=lambda p: -p.amplitude)
    excluded.sort(key=lambda p: -p.amplitude)
    if n_peaks is not None:
        found = found[: int(n_peaks)]
    return tuple(found), tuple(excluded)


def _spectrum_window(spectrum: Spectrum):
    """``(samples, length)`` of the window behind a Spectrum, ``(None, None)`` when unknown.

    A window longer than ``_ENV_POINTS`` is given as ``_ENV_POINTS`` samples of the same
    shape (a named window scales with its length): the leakage envelope needs no more.
    """
    n = spectrum.parameters.get("nperseg", spectrum.parameters.get("n"))
    if n is None or spectrum.kind == "frf":
        return None, None
    if spectrum.window.startswith("("):
        return None, None  # a tuple window spec kept as text: no leakage test
    try:
        return _sig.get_window(spectrum.window, min(int(n), _ENV_POINTS), fftbins=True), int(n)
    except ValueError:
        return None, None


def find_peaks(spectrum: Spectrum, criteria: PeakCriteria | None = None, *,
               n_peaks: int | None = None) -> Peaks:
    """Resonance/tone peaks of a :class:`Spectrum`, strongest first.

    Parameters
    ----------
    spectrum : Spectrum
        Amplitude spectrum, PSD or FRF (a spectrogram is refused).
    criteria : PeakCriteria, optional
        Search band, thresholds, lines to leave out and estimators; default
        ``PeakCriteria()``. The default SNR threshold uses the spectrum's
        ``parameters["averages"]`` (1 for an amplitude spectrum); ``interpolation=None``
        picks the estimator from the spectrum's window.
    n_peaks : int, optional
        At most this many peaks (the strongest).

    Returns
    -------
    Peaks
        ``amplitude`` of each peak is in the spectrum's unit and scaling; for a PSD it
        is a density and the half-power points are at peak/2, for an amplitude spectrum
        at peak/sqrt(2).

    Examples
    --------
    >>> import numpy as np
    >>> from vibelab.spectral import amplitude_spectrum, find_peaks
    >>> fs = 1000.0; t = np.arange(4000) / fs
    >>> spec = amplitude_spectrum(2.0 * np.sin(2 * np.pi * 123.4 * t), fs)
    >>> p = find_peaks(spec, n_peaks=1)[0]
    >>> round(p.frequency_hz, 1), round(p.amplitude, 2)
    (123.4, 2.0)
    """
    if not isinstance(spectrum, Spectrum):
        raise ParameterError(f"find_peaks needs a Spectrum, got {type(spectrum).__name__}",
                             hint="use peaks_from_arrays for bare arrays")
    if spectrum.values.ndim != 1:
        raise ParameterError("find_peaks works on one spectrum, not a spectrogram",
                             hint="average the spectrogram or use welch_psd")
    c = _criteria(criteria)
    interpolation = c.interpolation
    if interpolation is None:
        p = spectrum.parameters
        plain = spectrum.kind == "amplitude" and p.get("nfft") == p.get("n")
        interpolation = (spectrum.window if plain and spectrum.window in ("hann", "boxcar")
                         else "parabolic")
        c = replace(c, interpolation=interpolation)
    win, win_n = _spectrum_window(spectrum)
    peaks, excluded = peaks_from_arrays(
        spectrum.frequencies, spectrum.values, c, power=spectrum.is_power,
        resolution_hz=spectrum.resolution,
        averages=float(spectrum.parameters.get("averages", 1.0)),
        kernel_var_bins2=float(spectrum.parameters.get("kernel_variance_bins2", 0.0)),
        window=win, window_length=win_n, n_peaks=n_peaks,
    )
    return Peaks(peaks, excluded, spectrum, {
        "n_peaks": n_peaks, "fmin": c.fmin, "fmax": c.fmax, "min_snr_db": c.min_snr_db,
        "min_prominence_db": c.min_prominence_db, "min_bandwidth_bins": c.min_bandwidth_bins,
        "interpolation": interpolation, "power": spectrum.is_power,
        "damping_method": c.damping_method, "false_alarm": c.false_alarm,
        "min_separation_hz": c.min_separation_hz, "criteria": c,
    })
