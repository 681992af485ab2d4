"""Spectra whose scaling is stated: amplitude spectrum, Welch PSD, spectrogram, FRF, peaks, orders.

Every spectrum comes back as a :class:`Spectrum` that names its ``kind``
(``"amplitude"``, ``"psd"``, ``"spectrogram"``, ``"frf"``), its ``scaling``
(``"peak"``, ``"rms"``, ``"density"``, ``"H1"``, ``"H2"``), the window and the
frequency resolution, so nobody has to reverse-engineer a factor of 2 or sqrt(2).

Array functions take ``(x, fs, ...)`` with ``fs`` in Hz
and know nothing of files. The building blocks other modules use
(:mod:`vibelab.modal.estimate`) are

* :func:`find_peaks` / :func:`peaks_from_arrays` -- peaks with sub-bin frequency,
  half-power damping, SNR and prominence thresholds, excitation lines left out;
* :func:`excitation_lines` -- shaft orders, full-step rate and microstep lines of a
  stepper at a given shaft speed;
* :func:`order_analysis` -- order amplitudes and overall level against shaft speed
  for a run-up, with the encoder angle as the tachometer;
* overall levels: :func:`rms`, :func:`peak`, :func:`peak_to_peak`, :func:`crest_factor`
  (time domain) and :func:`band_rms` (from the spectrum, with the window's equivalent
  noise bandwidth).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np
from scipy import signal as _sig

from ._display import Summary
from ._validation import (
    channel_input,
    check_options,
    is_recording,
    named_channel,
    recording_channel,
)
from ._validation import check_fs as _check_fs
from ._validation import check_int as _check_int
from ._validation import check_positive as _check_positive
from ._validation import check_signal as _check_signal
from .errors import ParameterError
from .plot.tables import side_table  # noqa: F401 (the figures' table, where it was)
from .signal import butter_filter

__all__ = [
    "Spectrum",
    "Peak",
    "Peaks",
    "PeakCriteria",
    "ExcitationLines",
    "OrderResult",
    "amplitude_spectrum",
    "envelope_spectrum",
    "welch_psd",
    "spectrogram",
    "frf",
    "find_peaks",
    "peaks_from_arrays",
    "snr_threshold_db",
    "excitation_lines",
    "order_analysis",
    "power_unit",
    "rms",
    "peak",
    "derived_peak",
    "peak_to_peak",
    "crest_factor",
    "band_rms",
]


# --------------------------------------------------------------------------- helpers
def _frozen(a, dtype=None) -> np.ndarray:
    arr = np.array(a, dtype=dtype, copy=True)
    arr.flags.writeable = False
    return arr


def power_unit(unit: str, density: bool = True) -> str:
    """Unit of a power spectrum of a quantity in ``unit`` (``m/s^2`` -> ``(m/s^2)^2/Hz``).

    Parameters
    ----------
    unit : str
        Unit of the quantity (``""`` or ``"1"``: dimensionless).
    density : bool
        A density (per Hz) rather than a power spectrum.

    Returns
    -------
    str
        The spectrum's unit.
    """
    if not unit or unit == "1":
        base = "1"
    elif any(c in unit for c in "/ ^*"):
        base = f"({unit})^2"
    else:
        base = f"{unit}^2"
    if not density:
        return base
    return "1/Hz" if base == "1" else f"{base}/Hz"


def _hann(n: int) -> np.ndarray:
    """The periodic Hann window, the same numbers as ``get_window("hann", n)``.

    scipy builds it as ``0 + 0.5 cos(0 fac) + 0.5 cos(fac)`` over ``fac =
    linspace(-pi, pi, n + 1)[:n]``: two cosine passes over the record, the first of
    them of zeros. One pass and the same additions give the same floats, in half the
    time (at 10^7 samples the window was a third of the spectrum's cost).
    """
    w = np.linspace(-np.pi, np.pi, n + 1)[:n]
    np.cos(w, out=w)
    w *= 0.5
    w += 0.5
    return w


def _window(window, n: int) -> np.ndarray:
    if isinstance(window, str) and window in ("hann", "hanning", "han") and n > 1:
        return _hann(n)
    try:
        return _sig.get_window(window, n, fftbins=True)
    except (ValueError, TypeError) as exc:
        raise ParameterError(
            f"unknown window {window!r}: {exc}",
            hint="use a scipy.signal.get_window name such as 'hann', 'boxcar', 'flattop'",
        ) from None


def _window_name(window) -> str:
    return window if isinstance(window, str) else str(tuple(window))


# --------------------------------------------------------------------------- Spectrum
@dataclass(frozen=True, eq=False)
class Spectrum:
    """A spectrum that says what it is.

    Attributes
    ----------
    frequencies : ndarray, shape (n_freq,)
        Bin frequencies. [Hz]
    values : ndarray
        ``(n_freq,)`` for amplitude/PSD/FRF (complex for an FRF), ``(n_freq, n_times)``
        for a spectrogram. Unit in ``unit``.
    channel : str
        Channel the spectrum is of (``"out/in"`` for an FRF).
    unit : str
        Unit of ``values`` (``"m/s^2"`` for an amplitude spectrum, ``"(m/s^2)^2/Hz"``
        for a PSD, output/input unit for an FRF).
    kind : str
        ``"amplitude"``, ``"psd"``, ``"spectrogram"`` or ``"frf"``.
    scaling : str
        ``"peak"`` or ``"rms"`` (amplitude), ``"density"`` (PSD, spectrogram),
        ``"H1"`` or ``"H2"`` (FRF).
    window : str
        Window name as given to :func:`scipy.signal.get_window`.
    resolution : float
        Frequency resolution ``fs / segment length`` (the data's, not the zero-padded
        bin spacing, which is ``frequencies[1] - frequencies[0]``). [Hz]
    parameters : mapping
        Everything else that produced it (``fs``, ``nperseg``, ``nfft``, ``enbw_bins``...).
    times : ndarray or None
        Segment centre times of a spectrogram. [s]
    coherence : ndarray or None
        Ordinary coherence of an FRF, ``(n_freq,)``, in [0, 1].
    """

    frequencies: np.ndarray
    values: np.ndarray
    channel: str
    unit: str
    kind: str
    scaling: str
    window: str
    resolution: float
    parameters: Mapping = field(default_factory=dict)
    times: np.ndarray | None = None
    coherence: np.ndarray | None = None

    def __post_init__(self):
        object.__setattr__(self, "frequencies", _frozen(self.frequencies, np.float64))
        object.__setattr__(self, "values", _frozen(self.values))
        if self.times is not None:
            object.__setattr__(self, "times", _frozen(self.times, np.float64))
        if self.coherence is not None:
            object.__setattr__(self, "coherence", _frozen(self.coherence, np.float64))
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))

    @property
    def is_power(self) -> bool:
        """True when ``values`` are a power quantity (PSD, spectrogram density)."""
        return self.scaling == "density"

    @property
    def fs(self) -> float:
        """Sample rate of the data the spectrum came from. [Hz]"""
        return float(self.parameters["fs"])

    @property
    def magnitude(self) -> np.ndarray:
        """``|values|`` (the FRF gain for an FRF)."""
        return np.abs(self.values)

    def _summary(self) -> Summary:
        f = self.frequencies
        facts = [("scaling", self.scaling), ("window", self.window),
                 ("resolution [Hz]", self.resolution), ("bins", f.size)]
        if f.size:
            facts.append(("band [Hz]", f"{f[0]:.4g}..{f[-1]:.4g}"))
        if self.times is not None:
            facts.append(("segments", self.times.size))
        return Summary(f"Spectrum {self.kind} of {self.channel or '(unnamed)'} "
                       f"[{self.unit or '1'}]", facts)

    def __repr__(self) -> str:
        return self._summary().text()

    def _repr_html_(self) -> str:
        return self._summary().html()

    def to_frame(self):
        """A DataFrame indexed by ``frequency_hz``.

        One column named after ``kind`` (``amplitude``/``psd``; an FRF gives
        ``magnitude``, ``phase_rad`` and ``coherence``; a spectrogram one column per
        segment time). ``attrs`` carry unit, scaling, window, resolution, parameters.
        """
        import pandas as pd

        idx = pd.Index(self.frequencies, name="frequency_hz")
        if self.kind == "frf":
            cols = {"magnitude": np.abs(self.values), "phase_rad": np.angle(self.values)}
            if self.coherence is not None:
                cols["coherence"] = self.coherence
            df = pd.DataFrame(cols, index=idx)
        elif self.values.ndim == 2:
            df = pd.DataFrame(self.values, index=idx, columns=pd.Index(self.times, name="time_s"))
        else:
            df = pd.DataFrame({self.kind: self.values}, index=idx)
        df.attrs.update(
            channel=self.channel,
            unit=self.unit,
            kind=self.kind,
            scaling=self.scaling,
            window=self.window,
            resolution_hz=self.resolution,
            parameters=dict(self.parameters),
        )
        return df

    def plot(self, ax=None, *, db: bool | None = None):
        """Plot on ``ax`` (a new figure if None); returns the axes.

        Amplitude and PSD on a log magnitude axis (``db=True``: in dB re 1 unit), a
        spectrogram as an image, an FRF as its magnitude.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on; default None: a new figure with one axes
            (:func:`matplotlib.pyplot.subplots`).
        db : bool, optional
            True: ``|values|`` in dB re 1 :attr:`unit` on a linear axis (``10 log10`` for
            a power quantity, ``20 log10`` otherwise). Default None (as False):
            ``|values|`` on a log axis. A spectrogram is always drawn in dB
            (``10 log10``) with a colour bar.

        Returns
        -------
        matplotlib.axes.Axes
            ``ax``, or the new axes, drawn on.
        """
        from .plot.spectra import spectrum_plot

        return spectrum_plot(self, ax=ax, db=db)


# --------------------------------------------------------------------------- amplitude
def amplitude_spectrum(x, fs=None, *, window="hann", scaling="peak", nfft=None, detrend="constant",
                       channel="", unit="") -> Spectrum:
    """One-sided amplitude spectrum with the window's amplitude (coherent-gain) correction.

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        A :class:`~vibelab.recording.Recording`, or one channel's samples, finite. [unit]
    fs : float or str, optional
        With an array, its sample rate (required). [Hz] With a Recording, the channel's
        name (or give ``channel``); its rate is the recording's.
    window : str or tuple
        :func:`scipy.signal.get_window` spec (periodic). ``"hann"`` by default;
        ``"flattop"`` for amplitude accuracy between bins, ``"boxcar"`` for transients
        that decay within the record.
    scaling : {"peak", "rms"}
        ``"peak"``: a sine ``A sin(2 pi f t)`` with ``f`` on a bin reads ``A``;
        ``"rms"``: it reads ``A / sqrt(2)``. DC (and the Nyquist bin) read the mean
        value in both -- with ``detrend=None``; the default removes the mean first, so
        DC then reads about 0.
    nfft : int, optional
        FFT length >= n (zero padding interpolates the spectrum; it does not add
        resolution).
    detrend : {"constant", "linear", None}
        Removed before windowing.
    channel, unit : str
        With an array, carried into the result. With a Recording, ``channel`` names the
        channel (when ``fs`` does not) and ``unit`` is the channel's (leave it "").

    Returns
    -------
    Spectrum
        ``kind="amplitude"``, values in ``unit``, ``resolution = fs / n``.

    Notes
    -----
    With window ``w`` and DFT ``X_k = sum_n w_n x_n exp(-2 pi i k n / N)``, the
    one-sided peak amplitude is ``A_k = 2 |X_k| / sum(w)`` for ``0 < k < N/2`` and
    ``|X_k| / sum(w)`` at DC and Nyquist; ``sum(w) / n`` is the window's coherent gain.
    Between bins the reading drops by the window's scalloping loss (1.42 dB for Hann);
    :func:`find_peaks` corrects it.

    References
    ----------
    .. [1] F. J. Harris, "On the use of windows for harmonic analysis with the discrete
       Fourier transform", Proc. IEEE 66(1), 51-83, 1978.
    """
    x, fs, channel, unit = channel_input(x, fs, channel, unit)
    fs = _check_fs(fs)
    x = _check_signal(x)
    if scaling not in ("peak", "rms"):
        raise ParameterError(f"scaling must be 'peak' or 'rms', got {scaling!r}")
    n = x.size
    nfft = n if nfft is None else int(nfft)
    if nfft < n:
        raise ParameterError(f"nfft ({nfft}) must be >= the number of samples ({n})")
    if detrend:
        x = _sig.detrend(x, type=detrend)
    w = _window(window, n)
    w_sum = w.sum()
    spec = np.abs(np.fft.rfft(x * w, nfft)) / w_sum
    spec[1 : (nfft + 1) // 2] *= 2.0  # one-sided: fold the negative frequencies
    if scaling == "rms":
        spec[1 : (nfft + 1) // 2] /= math.sqrt(2.0)
    freqs = np.fft.rfftfreq(nfft, 1.0 / fs)
    w *= w  # the window is ours (a fresh array): its square in place, for the ENBW
    enbw = n * np.sum(w) / w_sum ** 2
    return Spectrum(
        freqs, spec, channel, unit, "amplitude", scaling, _window_name(window), fs / n,
        {"fs": fs, "n": n, "nfft": nfft, "detrend": detrend, "enbw_bins": float(enbw),
         "coherent_gain": float(w_sum / n)},
    )


# --------------------------------------------------------------------------- Welch PSD
def _segments(n, nperseg, noverlap):
    step = nperseg - noverlap
    nseg = 1 + (n - nperseg) // step
    return step, nseg


def _check_overlap(nperseg, noverlap, detrend) -> int:
    """Default and check ``noverlap`` and ``detrend`` (scipy would raise a bare ValueError)."""
    noverlap = nperseg // 2 if noverlap is None else int(noverlap)
    if not 0 <= noverlap < nperseg:
        raise ParameterError(f"noverlap must be in [0, nperseg), got {noverlap}")
    if detrend not in ("constant", "linear", None, False):
        raise ParameterError(f"detrend must be 'constant', 'linear' or None, got {detrend!r}")
    return noverlap


def _resolve_nperseg(n, fs, nperseg, resolution_hz):
    if nperseg is not None and resolution_hz is not None:
        raise ParameterError("give nperseg or resolution_hz, not both")
    if resolution_hz is not None:
        if not resolution_hz > 0:
            raise ParameterError(f"resolution_hz must be > 0, got {resolution_hz}")
        nperseg = int(math.ceil(fs / resolution_hz))
    if nperseg is None:
        # about 8 segments: 15 averages at 50 % overlap
        nperseg = max(min(n, 256), 2 ** int(math.floor(math.log2(max(n / 8, 1)))))
    nperseg = int(nperseg)
    if nperseg < 2:
        raise ParameterError(f"nperseg must be >= 2, got {nperseg}")
    if nperseg > n:
        raise ParameterError(
            f"segment of {nperseg} samples is longer than the signal ({n} samples)",
            hint="use a smaller nperseg (coarser resolution) or a longer record",
        )
    return nperseg


def envelope_spectrum(x, fs=None, band=None, *, order: int = 4, scaling: str = "peak", channel="",
                      unit="") -> Spectrum:
    """Envelope spectrum: band-pass, Hilbert envelope, amplitude spectrum of the envelope.

    The standard way to see the repetition rate of impacts (a bearing defect struck by
    the balls, a damaged nut track) that ring a high-frequency resonance: the impacts
    are weak in the ordinary spectrum, but the envelope of the band they excite repeats
    at their rate.

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        A :class:`~vibelab.recording.Recording`, or one channel's samples, finite. [unit]
    fs : float or str, optional
        With an array, its sample rate (required). [Hz] With a Recording, the channel's
        name (or give ``channel``); its rate is the recording's.
    band : (float, float)
        Band-pass edges ``0 < lo < hi < fs / 2``: around the resonance the impacts
        excite, well above the repetition rates looked for. [Hz]
    order : int
        Butterworth order of the band-pass (applied forward and backward: zero phase).
    scaling : {"peak", "rms"}
        Of the envelope's amplitude spectrum (:func:`amplitude_spectrum`).
    channel, unit : str
        With an array, carried into the result. With a Recording, ``channel`` names the
        channel (when ``fs`` does not) and ``unit`` is the channel's (leave it "").

    Returns
    -------
    Spectrum
        ``kind="amplitude"`` of the envelope (mean removed), in ``unit``;
        ``parameters["envelope_band_hz"]`` holds the band.

    Raises
    ------
    ParameterError
        A band that is not ``0 < lo < hi < fs / 2``.

    Notes
    -----
    ``e(t) = |x_b(t) + i H{x_b}(t)|`` with ``x_b`` the band-passed record and ``H`` the
    Hilbert transform (:func:`scipy.signal.hilbert`); the spectrum is that of
    ``e - mean(e)`` under a Hann window. Impacts at a rate ``f_d`` give lines at
    ``f_d`` and its harmonics; a modulation by the shaft (an inner-race defect turning
    through the load zone) adds sidebands at ``+- f_r``.

    References
    ----------
    .. [1] R. B. Randall and J. Antoni, "Rolling element bearing diagnostics -- a
       tutorial", Mechanical Systems and Signal Processing 25(2), 485-520, 2011, sec. 3
       (envelope analysis).
    """
    x, fs, channel, unit = channel_input(x, fs, channel, unit)
    xv = _check_signal(x)
    fs = _check_fs(fs)
    try:
        lo, hi = (float(b) for b in band)
    except (TypeError, ValueError):
        raise ParameterError(f"band must be (lo, hi) in Hz, got {band!r}",
                             hint="e.g. (2000.0, 4000.0)") from None
    if not 0.0 < lo < hi < fs / 2:
        raise ParameterError(f"envelope band {lo:g}:{hi:g} Hz must satisfy 0 < lo < hi < "
                             f"fs / 2 = {fs / 2:g} Hz",
                             hint="a band around the resonance the impacts excite")
    xb = butter_filter(xv - xv.mean(), fs, (lo, hi), "bandpass", order=order)
    env = np.abs(_sig.hilbert(xb))
    spec = amplitude_spectrum(env, fs, scaling=scaling, channel=channel, unit=unit)
    return replace(spec, parameters={**spec.parameters, "envelope_band_hz": (lo, hi),
                                     "envelope_order": int(order)})


def welch_psd(x, fs=None, *, nperseg=None, resolution_hz=None, noverlap=None, window="hann",
              detrend="constant", channel="", unit="", block_samples=2**21) -> Spectrum:
    """One-sided power spectral density by Welch's method, computed in blocks.

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        A :class:`~vibelab.recording.Recording`, or one channel's samples, finite. [unit]
    fs : float or str, optional
        With an array, its sample rate (required). [Hz] With a Recording, the channel's
        name (or give ``channel``); its rate is the recording's.
    nperseg : int, optional
        Segment length; default about n/8 (a power of two). Alternatively
    resolution_hz : float, optional
        Wanted resolution; ``nperseg = ceil(fs / resolution_hz)``. [Hz]
    noverlap : int, optional
        Overlap; default ``nperseg // 2``.
    window : str or tuple
        Segment window (periodic), ``"hann"`` by default.
    detrend : {"constant", "linear", None}
        Per-segment detrend (as :func:`scipy.signal.welch`).
    channel, unit : str
        With an array, carried into the result; the PSD unit is ``power_unit(unit)``.
        With a Recording, ``channel`` names the channel (when ``fs`` does not) and
        ``unit`` is the channel's (leave it "").
    block_samples : int
        Segments are transformed a block of about this many samples at a time, so the
        memory used is a few blocks, not several copies of ``x``.

    Returns
    -------
    Spectrum
        ``kind="psd"``, ``scaling="density"``, values in unit^2/Hz,
        ``resolution = fs / nperseg``.

    Notes
    -----
    ``P_k = c / (K fs sum(w^2)) sum_segments |X_k|^2`` with ``c = 2`` except at DC and
    Nyquist. Parseval: ``sum(P) * fs / nperseg`` equals the mean of the windowed,
    normalised segment powers, which for a stationary signal is its variance.
    Identical (to rounding) to ``scipy.signal.welch(..., scaling="density", average="mean")``.

    References
    ----------
    .. [1] P. D. Welch, "The use of fast Fourier transform for the estimation of power
       spectra", IEEE Trans. Audio Electroacoust. 15(2), 70-73, 1967.
    """
    x, fs, channel, unit = channel_input(x, fs, channel, unit)
    fs = _check_fs(fs)
    x = _check_signal(x)
    n = x.size
    nperseg = _resolve_nperseg(n, fs, nperseg, resolution_hz)
    noverlap = nperseg // 2 if noverlap is None else int(noverlap)
    if not 0 <= noverlap < nperseg:
        raise ParameterError(f"noverlap must be in [0, nperseg), got {noverlap}")
    if detrend not in ("constant", "linear", None, False):
        raise ParameterError(f"detrend must be 'constant', 'linear' or None, got {detrend!r}")
    w = _window(window, nperseg)
    step, nseg = _segments(n, nperseg, noverlap)
    acc = np.zeros(nperseg // 2 + 1)
    view = np.lib.stride_tricks.sliding_window_view(x, nperseg)[::step][:nseg]
    per_block = max(1, int(block_samples) // nperseg)
    for i in range(0, nseg, per_block):
        seg = view[i : i + per_block]
        if detrend == "constant":
            seg = seg - seg.mean(axis=1, keepdims=True)
        elif detrend == "linear":
            seg = _sig.detrend(seg, type="linear", axis=1)
        else:
            seg = np.array(seg)
        seg *= w
        spec = np.fft.rfft(seg, axis=1)
        acc += np.sum(spec.real**2 + spec.imag**2, axis=0)
    psd = acc / (nseg * fs * np.sum(w**2))
    psd[1 : (nperseg + 1) // 2] *= 2.0
    averages = _equivalent_averages(w, nseg, step)
    # variance of the power kernel |W(f)|^2 / sum w^2, in bins^2 (Parseval on w')
    kvar = nperseg**2 * np.sum(np.diff(np.append(w, w[0])) ** 2) / (4 * np.pi**2 * np.sum(w**2))
    freqs = np.fft.rfftfreq(nperseg, 1.0 / fs)
    enbw = nperseg * np.sum(w**2) / np.sum(w) ** 2
    return Spectrum(
        freqs, psd, channel, power_unit(unit), "psd", "density", _window_name(window),
        fs / nperseg,
        {"fs": fs, "n": n, "nperseg": nperseg, "noverlap": noverlap, "n_segments": nseg,
         "detrend": detrend, "enbw_bins": float(enbw), "signal_unit": unit,
         "averages": averages, "kernel_variance_bins2": float(kvar)},
    )


def _equivalent_averages(w, nseg, step) -> float:
    """Welch's equivalent number of independent averages (variance ratio 1/K_eff).

    ``K_eff = K / (1 + 2 sum_j (1 - j/K) rho_j)``, ``rho_j = (sum w_n w_{n+jD})^2 /
    (sum w^2)^2`` for overlapping segments (Welch 1967, eq. 12, white noise).
    """
    n = w.size
    corr = 0.0
    j = 1
    while j * step < n and j < nseg:
        rho = (np.dot(w[: n - j * step], w[j * step :]) / np.dot(w, w)) ** 2
        corr += (1 - j / nseg) * rho
        j += 1
    return float(nseg / (1.0 + 2.0 * corr))


def spectrogram(x, fs=None, *, nperseg=None, resolution_hz=None, noverlap=None, window="hann",
                detrend="constant", channel="", unit="") -> Spectrum:
    """Short-time PSD (density, unit^2/Hz) of one channel.

    Each column of ``values`` is the one-sided PSD of one segment; ``times`` are
    segment centres from the first sample. [s]

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        A :class:`~vibelab.recording.Recording`, or one channel's samples, finite. [unit]
    fs : float or str, optional
        With an array, its sample rate (required). [Hz] With a Recording, the channel's
        name (or give ``channel``); its rate is the recording's.
    nperseg, resolution_hz, noverlap, window, detrend
        Segments, as :func:`welch_psd` (default ``nperseg`` about n/32).
    channel, unit : str
        With an array, carried into the result.
        With a Recording, ``channel`` names the channel (when ``fs`` does not) and
        ``unit`` is the channel's (leave it "").

    Returns
    -------
    Spectrum
        ``kind="spectrogram"``, ``scaling="density"``, ``values`` shape (n_freq, n_times).

    Notes
    -----
    Wraps :func:`scipy.signal.spectrogram` with ``scaling="density"``, ``mode="psd"``.
    """
    x, fs, channel, unit = channel_input(x, fs, channel, unit)
    fs = _check_fs(fs)
    x = _check_signal(x)
    n = x.size
    if nperseg is None and resolution_hz is None:
        nperseg = max(min(n, 64), 2 ** int(math.floor(math.log2(max(n / 32, 1)))))
    nperseg = _resolve_nperseg(n, fs, nperseg, resolution_hz)
    noverlap = _check_overlap(nperseg, noverlap, detrend)
    w = _window(window, nperseg)
    f, t, sxx = _sig.spectrogram(x, fs=fs, window=w, nperseg=nperseg, noverlap=noverlap,
                                 detrend=detrend, scaling="density", mode="psd")
    return Spectrum(
        f, sxx, channel, power_unit(unit), "spectrogram", "density", _window_name(window),
        fs / nperseg,
        {"fs": fs, "n": n, "nperseg": nperseg, "noverlap": noverlap, "detrend": detrend,
         "signal_unit": unit},
        times=t,
    )


# --------------------------------------------------------------------------- FRF
def frf(x, y=None, fs=None, *, estimator="H1", nperseg=None, resolution_hz=None, noverlap=None,
        window="hann", detrend="constant", input_channel="input", output_channel="output",
        input_unit="", output_unit="") -> Spectrum:
    """Frequency response function from input ``x`` to output ``y``, with coherence.

    Parameters
    ----------
    x, y : array_like, shape (n,)
        Input (excitation) and output (response) on the same clock. [their units]
        Or ``x`` a :class:`~vibelab.recording.Recording` and ``y`` the input channel's
        name, ``fs`` the output's (or give ``input_channel`` and ``output_channel``):
        the names and units are the recording's.
    fs : float or str, optional
        Sample rate of arrays (required). [Hz] With a Recording, the output channel.
    estimator : {"H1", "H2"}
        ``H1 = G_xy / G_xx`` (unbiased by output noise, the usual choice);
        ``H2 = G_yy / G_yx`` (unbiased by input noise; better at resonances).
    nperseg, resolution_hz, noverlap, window, detrend
        Welch averaging, as :func:`welch_psd`.
    input_channel, output_channel : str
        Names of the two channels, kept in the result.
    input_unit, output_unit : str
        Their units; the FRF's unit is ``output_unit/input_unit``.

    Returns
    -------
    Spectrum
        ``kind="frf"``, complex ``values`` in output/input unit, ``scaling`` the
        estimator, ``coherence`` ``|G_xy|^2 / (G_xx G_yy)``.

    References
    ----------
    .. [1] J. S. Bendat and A. G. Piersol, *Random Data*, 4th ed., Wiley 2010, sec. 9.2.
    """
    if is_recording(x):
        rec = x
        in_name = y if isinstance(y, str) else input_channel
        out_name = fs if isinstance(fs, str) else output_channel
        if not (y is None or isinstance(y, str)) or not (fs is None or isinstance(fs, str)):
            raise ParameterError("with a Recording, frf takes the input and output "
                                 "channels' names", hint='e.g. frf(rec, "command_velocity", '
                                                         '"accel_bearing_y")')
        x, input_channel, input_unit = recording_channel(rec, in_name, "input")
        y, output_channel, output_unit = recording_channel(rec, out_name, "output")
        fs = rec.fs
    elif fs is None or isinstance(fs, str) or isinstance(y, str):
        raise ParameterError("frf of arrays needs the input, the output and fs in Hz",
                             hint="frf(x, y, fs), or frf(rec, input_name, output_name)")
    fs = _check_fs(fs)
    x = _check_signal(x, "x (input)")
    y = _check_signal(y, "y (output)")
    if x.size != y.size:
        raise ParameterError(f"input has {x.size} samples and output {y.size}; they must match")
    if estimator not in ("H1", "H2"):
        raise ParameterError(f"estimator must be 'H1' or 'H2', got {estimator!r}")
    nperseg = _resolve_nperseg(x.size, fs, nperseg, resolution_hz)
    noverlap = _check_overlap(nperseg, noverlap, detrend)
    w = _window(window, nperseg)
    kw = dict(fs=fs, window=w, nperseg=nperseg, noverlap=noverlap, detrend=detrend)
    f, gxx = _sig.welch(x, **kw)
    _, gyy = _sig.welch(y, **kw)
    _, gxy = _sig.csd(x, y, **kw)  # scipy: conj(X) * Y
    tiny = np.finfo(float).tiny
    if estimator == "H1":
        h = gxy / np.maximum(gxx, tiny)
    else:
        h = gyy / np.where(np.abs(gxy) > 0, np.conj(gxy), tiny)
    coh = np.abs(gxy) ** 2 / np.maximum(gxx * gyy, tiny)
    step, nseg = _segments(x.size, nperseg, noverlap)
    averages = _equivalent_averages(w, nseg, step)
    unit = f"({output_unit or '1'})/({input_unit or '1'})"
    return Spectrum(
        f, h, f"{output_channel}/{input_channel}", unit, "frf", estimator, _window_name(window),
        fs / nperseg,
        {"fs": fs, "n": x.size, "nperseg": nperseg, "noverlap": noverlap, "detrend": detrend,
         "input_unit": input_unit, "output_unit": output_unit, "averages": averages},
        coherence=np.clip(coh, 0.0, 1.0),
    )


# --------------------------------------------------------------------------- excitation
@dataclass(frozen=True, eq=False)
class ExcitationLines:
    """Frequencies a stepper drive excites at one shaft speed.

    Attributes
    ----------
    frequencies : ndarray
        Line frequencies, ascending. [Hz]
    labels : tuple of str
        ``"1x"``, ``"2x"`` (shaft orders), ``"electrical"``, ``"full-step"``,
        ``"full-step x2"``, ``"microstep"``...
    kinds : tuple of str
        ``"order"``, ``"electrical"``, ``"step"`` or ``"microstep"`` per line.
    shaft_speed : float
        Shaft speed. [rad/s]
    parameters : mapping
    """

    frequencies: np.ndarray
    labels: tuple
    kinds: tuple
    shaft_speed: float
    parameters: Mapping = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "frequencies", _frozen(self.frequencies, np.float64))
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))

    def __len__(self):
        return self.frequencies.size

    def near(self, frequency_hz: float, tolerance_hz: float) -> str | None:
        """Label of the line within ``tolerance_hz`` of ``frequency_hz`` (closest), or None.

        Parameters
        ----------
        frequency_hz : float
            Frequency to look up (e.g. a spectral peak). [Hz]
        tolerance_hz : float
            Largest distance from the closest line that still counts (inclusive). [Hz]

        Returns
        -------
        str or None
            The :attr:`labels` entry of the closest line (``"1x"``, ``"full-step"``...),
            or None when it is farther than ``tolerance_hz`` or there are no lines.
        """
        if self.frequencies.size == 0:
            return None
        d = np.abs(self.frequencies - frequency_hz)
        i = int(np.argmin(d))
        return self.labels[i] if d[i] <= tolerance_hz else None

    def _summary(self) -> Summary:
        rows = [(f, lab, k) for f, lab, k in zip(self.frequencies, self.labels, self.kinds,
                                                  strict=True)]
        return Summary(f"ExcitationLines at {self.shaft_speed:.4g} rad/s",
                       [("lines", len(rows))], ("frequency [Hz]", "label", "kind"), rows)

    def __repr__(self) -> str:
        return self._summary().text()

    def _repr_html_(self) -> str:
        return self._summary().html()

    def to_frame(self):
        """DataFrame with ``frequency_hz``, ``label``, ``kind``."""
        import pandas as pd

        return pd.DataFrame({"frequency_hz": self.frequencies, "label": list(self.labels),
                             "kind": list(self.kinds)})

    def plot(self, ax=None):
        """Vertical lines on ``ax`` (new figure if None); returns the axes.

        One dotted line per excitation frequency [Hz], labelled at the top; meant to be
        drawn over a spectrum plotted on the same axes.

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
        from .plot.spectra import excitation_plot

        return excitation_plot(self, ax=ax)


def excitation_lines(shaft_speed, *, steps_per_rev=200, microsteps=1, n_orders=10,
                     n_step_harmonics=3, electrical=True, fmax=None) -> ExcitationLines:
    """Known drive excitation lines at a shaft speed, to leave out of automatic mode picking.

    Parameters
    ----------
    shaft_speed : float
        Shaft speed (sign ignored). [rad/s]
    steps_per_rev : int
        Full steps per revolution (200 for a 1.8 deg hybrid stepper).
    microsteps : int
        Microsteps per full step of the driver (1 = full stepping).
    n_orders : int
        Shaft orders 1x .. n_orders x.
    n_step_harmonics : int
        Harmonics of the full-step rate (1 = the full-step rate only).
    electrical : bool
        Include the electrical (phase-current) frequency ``steps_per_rev / 4`` x rev/s.
    fmax : float, optional
        Drop lines above this. [Hz]

    Returns
    -------
    ExcitationLines

    Notes
    -----
    With shaft speed ``n = |omega| / (2 pi)`` [rev/s]: shaft orders ``k n``; the
    full-step rate ``f_step = steps_per_rev n`` (thesis section 2: the rotor advances
    one tooth pitch / 4 per full step) and its harmonics; the electrical frequency
    ``N_r n = f_step / 4`` (one current cycle per rotor tooth, four full steps);
    the microstep rate ``microsteps f_step``, where the driver's current staircase
    repeats. Lines that fall on the same frequency keep the first label in this order.

    References
    ----------
    .. [1] P. Acarnley, *Stepping Motors: A Guide to Theory and Practice*, 4th ed., IET
       2002, ch. 3 (step rate, resonance and its harmonics).
    .. [2] J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a
       Stepper Motor with Feedback*, MSc thesis, University of Guelph, 2014, Table 4-3.
    """
    speed = float(shaft_speed)
    if not math.isfinite(speed):
        raise ParameterError(f"shaft_speed must be finite, got {shaft_speed!r}")
    if int(steps_per_rev) != steps_per_rev or steps_per_rev <= 0:
        raise ParameterError(f"steps_per_rev must be a positive integer, got {steps_per_rev!r}")
    if int(microsteps) != microsteps or microsteps < 1:
        raise ParameterError(f"microsteps must be an integer >= 1, got {microsteps!r}")
    rev_s = abs(speed) / (2.0 * math.pi)
    f_step = steps_per_rev * rev_s
    lines: list[tuple[float, str, str]] = []
    for k in range(1, int(n_orders) + 1):
        lines.append((k * rev_s, f"{k}x", "order"))
    if electrical:
        lines.append((f_step / 4.0, "electrical", "electrical"))
    for k in range(1, int(n_step_harmonics) + 1):
        lines.append((k * f_step, "full-step" if k == 1 else f"full-step x{k}", "step"))
    if microsteps > 1:
        lines.append((microsteps * f_step, "microstep", "microstep"))
    out: list[tuple[float, str, str]] = []
    for f, lab, kind in lines:
        if f <= 0 or (fmax is not None and f > fmax):
            continue
        if any(abs(f - g) <= 1e-9 * max(f, 1.0) for g, _, _ in out):
            continue
        out.append((f, lab, kind))
    out.sort(key=lambda t: t[0])
    return ExcitationLines(
        np.array([o[0] for o in out]), tuple(o[1] for o in out), tuple(o[2] for o in out),
        speed,
        {"steps_per_rev": int(steps_per_rev), "microsteps": int(microsteps),
         "n_orders": int(n_orders), "n_step_harmonics": int(n_step_harmonics),
         "electrical": bool(electrical), "fmax": fmax},
    )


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


@dataclass(frozen=True, eq=False)
class Peaks:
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

    def __repr__(self) -> str:
        return self._summary().text()

    def _repr_html_(self) -> str:
        return self._summary().html()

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
        from .plot.spectra import peaks_plot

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
        Drive excitation lines (:func:`excitation_lines`) or bare frequencies to leave
        out; a sequence is kept as a sorted tuple of float (a string or a bare number
        is refused: give ``[50.0]``). [Hz]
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
                    f"got {self.exclude!r}", hint="e.g. excitation_lines(speed) or [50.0]"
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


# --------------------------------------------------------------------------- levels
def _level_input(x, channel):
    """The samples of a level: an array, or a Recording's channel ``channel``."""
    if is_recording(x):
        return _check_signal(recording_channel(x, channel)[0])
    if channel is not None:
        raise ParameterError(f"channel={channel!r} names a channel of a Recording, and x is "
                             "an array", hint="pass the Recording, or the array alone")
    return _check_signal(x)


def rms(x, channel=None, *, remove_mean=True) -> float:
    """Root-mean-square level of one channel. [unit of x]

    ``sqrt(mean((x - mean(x))^2))`` with ``remove_mean`` (the AC level, what an
    AC-coupled accelerometer channel reads), else ``sqrt(mean(x^2))``. A sine of peak
    ``A`` reads ``A / sqrt(2)``.

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        One channel's samples, or a :class:`~vibelab.recording.Recording`. [unit]
    channel : str, optional
        With a Recording, the channel (None: its only one).
    remove_mean : bool
        The RMS about the mean (the AC level); False: about zero, the mean counts.
    """
    arr = _level_input(x, channel)
    if remove_mean:
        arr = arr - arr.mean()
    return float(np.sqrt(np.mean(arr * arr)))


def peak(x, channel=None, *, remove_mean=True) -> float:
    """Peak level: the largest ``|x - mean(x)|`` (``remove_mean``), else the largest ``|x|``.

    [unit of x]

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        One channel's samples, or a :class:`~vibelab.recording.Recording`. [unit]
    channel : str, optional
        With a Recording, the channel (None: its only one).
    remove_mean : bool
        The peak from the mean (the AC peak); False: from zero.
    """
    arr = _level_input(x, channel)
    if remove_mean:
        m = arr.mean()
        return float(max(arr.max() - m, m - arr.min()))
    return float(np.max(np.abs(arr)))


def derived_peak(x, channel=None) -> float:
    """Derived peak: ``sqrt(2) x rms(x)`` (mean removed), what vibration meters report. [unit]

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        One channel's samples, or a :class:`~vibelab.recording.Recording`. [unit]
    channel : str, optional
        With a Recording, the channel (None: its only one).

    Returns
    -------
    float
        The peak of the sine that has the channel's RMS; equal to :func:`peak` for a
        pure sine, below it for an impulsive signal (crest factor above sqrt(2)).
        [unit of x]

    Notes
    -----
    ``x_pk,derived = sqrt(2) x_rms``: the peak a meter reading true RMS shows on its
    "peak" scale, exact for a sinusoid only.

    References
    ----------
    .. [1] ISO 2041:2018, *Mechanical vibration, shock and condition monitoring --
       Vocabulary*, 3.1.31 (peak value) and 3.1.33 (root-mean-square value).
    """
    return math.sqrt(2.0) * rms(x, channel)


def peak_to_peak(x, channel=None) -> float:
    """``max(x) - min(x)``. [unit of x]

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        One channel's samples, or a :class:`~vibelab.recording.Recording`. [unit]
    channel : str, optional
        With a Recording, the channel (None: its only one).
    """
    arr = _level_input(x, channel)
    return float(arr.max() - arr.min())


def crest_factor(x, channel=None, *, remove_mean=True) -> float:
    """``peak(x) / rms(x)`` (both with the same ``remove_mean``); sqrt(2) for a sine. [1]

    ``inf`` for a constant signal with ``remove_mean=False`` and zero RMS, nan for an
    all-zero one.

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        One channel's samples, or a :class:`~vibelab.recording.Recording`. [unit]
    channel : str, optional
        With a Recording, the channel (None: its only one).
    remove_mean : bool
        Both levels about the mean (the AC crest factor); False: both about zero.
    """
    r = rms(x, channel, remove_mean=remove_mean)
    p = peak(x, channel, remove_mean=remove_mean)
    if r == 0.0:
        return float("nan") if p == 0.0 else float("inf")
    return p / r


def band_rms(x, fs=None, band=None, *, window="hann", channel="") -> float:
    """RMS of the content of ``x`` between ``band = (lo, hi)`` Hz, from its spectrum. [unit]

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        A :class:`~vibelab.recording.Recording`, or one channel's samples, finite. [unit]
    fs : float or str, optional
        With an array, its sample rate (required). [Hz] With a Recording, the channel's
        name (or give ``channel``); its rate is the recording's.
    band : (float, float)
        ``0 <= lo < hi <= fs / 2``. [Hz]
    window : str
        Window of the one FFT over the record (``"hann"``).
    channel : str
        With a Recording, the channel (when ``fs`` does not name it).

    Returns
    -------
    float
        ``sqrt(sum_k a_k^2 / ENBW)`` over the bins ``lo <= f_k <= hi``, with ``a_k`` the
        RMS-scaled amplitude spectrum (:func:`amplitude_spectrum`, mean removed) and
        ``ENBW = n sum(w^2) / (sum w)^2`` the window's equivalent noise bandwidth in
        bins (1.5 for Hann).

    Notes
    -----
    An amplitude spectrum is scaled so a sine reads its amplitude on its bin; the
    window spreads the sine's power over its main lobe so that the lobe's summed
    squared amplitudes are ``ENBW`` times the sine's mean square, and broadband noise
    reads ``ENBW`` times its power per bin. Dividing the band's sum by ``ENBW`` gives its
    mean square either way (Parseval for the windowed record). The band should be
    wider than the main lobe (4 bins for Hann), or a sine at its edge is cut.

    References
    ----------
    .. [1] F. J. Harris, "On the use of windows for harmonic analysis with the discrete
       Fourier transform", Proc. IEEE 66(1), 51-83, 1978 (equivalent noise bandwidth).
    """
    x, fs, channel, _ = channel_input(x, fs, channel)
    fs = _check_fs(fs)
    try:
        lo, hi = (float(v) for v in band)
    except (TypeError, ValueError):
        raise ParameterError(f"band must be (lo, hi) in Hz, got {band!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi <= fs / 2):
        raise ParameterError(f"band must satisfy 0 <= lo < hi <= fs/2 = {fs / 2:g} Hz, "
                             f"got ({lo:g}, {hi:g})",
                             hint="e.g. 10:1000 for 10 Hz to 1 kHz")
    spec = amplitude_spectrum(x, fs, window=window, scaling="rms", detrend="constant")
    f = spec.frequencies
    sel = (f >= lo) & (f <= hi)
    if not sel.any():
        raise ParameterError(f"band ({lo:g}, {hi:g}) Hz holds no frequency bin "
                             f"(resolution {spec.resolution:.3g} Hz)",
                             hint="widen the band or use a longer record")
    a = spec.values[sel].astype(np.float64)
    # DC and Nyquist read the mean / the Nyquist component without the sqrt(2): in
    # mean-square terms they count once, the other bins' rms amplitude squared already
    # is their mean square
    return float(np.sqrt(np.sum(a * a) / spec.parameters["enbw_bins"]))


# --------------------------------------------------------------------------- orders
@dataclass(frozen=True, eq=False)
class OrderResult:
    """Order amplitudes and overall level against shaft speed (one row per block).

    Attributes
    ----------
    time : ndarray, shape (n_blocks,)
        Block centre times from the first sample. [s]
    speed : ndarray, shape (n_blocks,)
        Mean shaft speed over each block. [rad/s]
    orders : ndarray, shape (n_orders,)
        The orders asked for. [1]
    amplitudes : ndarray, shape (n_blocks, n_orders)
        Order amplitudes in ``unit``, ``scaling`` peak or rms.
    overall : ndarray, shape (n_blocks,)
        RMS of the (mean-removed) signal over each block's time span. [unit]
    order_axis : ndarray, shape (n_bins,)
        Orders of the full order spectra. [1]
    order_spectra : ndarray, shape (n_blocks, n_bins)
        Full order amplitude spectra. [unit]
    channel, unit, scaling, window : str
    parameters : mapping
        ``samples_per_rev``, ``revs_per_block``, ``overlap``, ``min_speed``...
    """

    time: np.ndarray
    speed: np.ndarray
    orders: np.ndarray
    amplitudes: np.ndarray
    overall: np.ndarray
    order_axis: np.ndarray
    order_spectra: np.ndarray
    channel: str
    unit: str
    scaling: str
    window: str
    parameters: Mapping = field(default_factory=dict)

    def __post_init__(self):
        for name in ("time", "speed", "orders", "amplitudes", "overall", "order_axis",
                     "order_spectra"):
            object.__setattr__(self, name, _frozen(getattr(self, name), np.float64))
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))

    @property
    def speed_hz(self) -> np.ndarray:
        """Shaft speed in rev/s (= the frequency of order 1). [Hz]"""
        return self.speed / (2.0 * math.pi)

    def _summary(self) -> Summary:
        rows = []
        for j, o in enumerate(self.orders):
            a = self.amplitudes[:, j]
            k = int(np.argmax(a)) if a.size else None
            rows.append((o, None if k is None else a[k],
                         None if k is None else self.speed[k]))
        facts = [("blocks", self.speed.size), ("scaling", self.scaling)]
        if self.speed.size:
            facts.append(("speed [rad/s]", f"{self.speed.min():.4g}..{self.speed.max():.4g}"))
        return Summary(f"OrderResult of {self.channel or '(unnamed)'} [{self.unit or '1'}]",
                       facts, ("order", f"max amplitude [{self.unit or '1'}]",
                               "at speed [rad/s]"), rows)

    def __repr__(self) -> str:
        return self._summary().text()

    def _repr_html_(self) -> str:
        return self._summary().html()

    def to_frame(self):
        """One row per block: ``time_s``, ``speed_rad_s``, ``overall``, ``order_<o>``."""
        import pandas as pd

        cols = {"time_s": self.time, "speed_rad_s": self.speed, "overall": self.overall}
        for j, o in enumerate(self.orders):
            cols[f"order_{o:g}"] = self.amplitudes[:, j]
        df = pd.DataFrame(cols)
        df.attrs.update(channel=self.channel, unit=self.unit, scaling=self.scaling,
                        parameters=dict(self.parameters))
        return df

    def plot(self, ax=None):
        """Order amplitudes and overall level against shaft speed; returns the axes.

        The overall RMS and each order's amplitude in [unit] against the block shaft
        speed [rad/s], on linear axes.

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
        from .plot.spectra import orders_plot

        return orders_plot(self, ax=ax)


def order_analysis(x, angle, fs=None, *, orders=(1, 2, 3), revs_per_block=8, overlap=0.5,
                   samples_per_rev=None, min_speed=None, window="hann", scaling="peak",
                   channel="", unit="") -> OrderResult:
    """Computed order tracking of a run-up with the encoder angle as the tachometer.

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        Vibration channel (e.g. ``accel_bearing_y``), or a
        :class:`~vibelab.recording.Recording` holding it (named by ``channel``). [unit]
    angle : str or array_like, shape (n,)
        Shaft angle on the same clock (encoder, quantised is fine); it must move in one
        direction overall; with a Recording, its channel's name. [rad]
    fs : float, optional
        Sample rate of an array (required); a Recording has its own. [Hz]
    orders : sequence of float
        Orders to report; each ``order * revs_per_block`` must be an integer (a bin).
    revs_per_block : int
        Revolutions per analysis block; the order resolution is ``1 / revs_per_block``.
    overlap : float
        Block overlap fraction in [0, 1).
    samples_per_rev : int, optional
        Angle-domain samples per revolution; default a power of two at least
        ``fs / n_min`` (no down-sampling at the slowest analysed speed ``n_min`` [rev/s])
        and at least 8 x the highest order.
    min_speed : float, optional
        Blocks slower than this are dropped; default 5 % of the top speed. [rad/s]
    window : str
        Block window; ``"hann"``.
    scaling : {"peak", "rms"}
        Order amplitude scaling.
    channel, unit : str
        With an array, carried into the result. With a Recording, ``channel`` names the
        channel (when ``fs`` does not) and ``unit`` is the channel's (leave it "").

    Returns
    -------
    OrderResult

    Notes
    -----
    The angle is smoothed (zero-phase 2nd-order Butterworth at ``fs / 20``) to undo the
    count staircase, made monotonic, and inverted to ``t(theta)``; ``x`` is then
    resampled (cubic spline) at equal angle steps ``2 pi / samples_per_rev``. In the
    angle domain an order is a fixed "frequency", so each block's Hann-windowed FFT
    gives order amplitudes ``2 |X_k| / sum(w)`` at ``k = order * revs_per_block``
    without the smearing a time-domain FFT has during a run-up. Content above
    ``samples_per_rev / 2`` orders is low-pass filtered out before resampling when the
    angle-domain rate at ``n_min`` is below ``fs``.

    References
    ----------
    .. [1] K. R. Fyfe and E. D. S. Munck, "Analysis of computed order tracking",
       Mech. Syst. Signal Process. 11(2), 187-205, 1997.
    """
    angle = named_channel(x, angle, "angle")
    x, fs, channel, unit = channel_input(x, fs, channel, unit)
    fs = _check_fs(fs)
    x = _check_signal(x)
    theta = _check_signal(angle, "angle")
    if theta.size != x.size:
        raise ParameterError(f"angle has {theta.size} samples and x {x.size}; they must match")
    if scaling not in ("peak", "rms"):
        raise ParameterError(f"scaling must be 'peak' or 'rms', got {scaling!r}")
    if not 0 <= overlap < 1:
        raise ParameterError(f"overlap must be in [0, 1), got {overlap}")
    revs_per_block = int(revs_per_block)
    if revs_per_block < 1:
        raise ParameterError(f"revs_per_block must be >= 1, got {revs_per_block}")
    orders = np.atleast_1d(np.asarray(orders, dtype=np.float64))
    bins = orders * revs_per_block
    if np.any(orders <= 0) or np.any(np.abs(bins - np.round(bins)) > 1e-9):
        raise ParameterError(
            f"orders {orders.tolist()} must be positive multiples of 1/revs_per_block "
            f"(1/{revs_per_block})",
            hint="choose revs_per_block so that order * revs_per_block is an integer",
        )
    bins = np.round(bins).astype(int)

    theta = theta - theta[0]
    if theta[-1] < 0:
        theta = -theta
    t = np.arange(x.size) / fs
    smooth = butter_filter(theta, fs, fs / 20.0, order=2)
    mono = np.maximum.accumulate(smooth)
    keep = np.concatenate(([True], np.diff(mono) > 0))
    th_k, t_k = mono[keep], t[keep]
    total_rev = (th_k[-1] - th_k[0]) / (2 * math.pi)
    if th_k.size < 4 or total_rev < revs_per_block:
        raise ParameterError(
            f"the shaft turns {total_rev:.3g} rev; a block needs {revs_per_block}",
            hint="use a longer run-up or fewer revs_per_block",
        )
    inst = np.gradient(smooth, 1.0 / fs)
    top = float(np.percentile(np.abs(inst), 99.5))
    min_speed = 0.05 * top if min_speed is None else float(min_speed)
    if min_speed <= 0:
        raise ParameterError(f"min_speed must be > 0 rad/s, got {min_speed}")
    n_min = min_speed / (2 * math.pi)
    if samples_per_rev is None:
        need = max(8.0 * orders.max(), fs / n_min)
        samples_per_rev = int(2 ** math.ceil(math.log2(need)))
        samples_per_rev = min(samples_per_rev, 2**16)
    samples_per_rev = int(samples_per_rev)
    if samples_per_rev < 2 * orders.max() + 2:
        raise ParameterError(
            f"samples_per_rev ({samples_per_rev}) too small for order {orders.max():g}",
            hint="use at least 2 * max(orders) + 2",
        )
    xs = x - x.mean()
    angle_rate_min = samples_per_rev * n_min
    if angle_rate_min < fs:
        cut = 0.4 * angle_rate_min
        if cut < fs / 2:
            xs = butter_filter(xs, fs, cut, order=4)
    from scipy.interpolate import CubicSpline

    dtheta = 2 * math.pi / samples_per_rev
    grid = np.arange(th_k[0], th_k[-1], dtheta)
    t_grid = np.interp(grid, th_k, t_k)
    x_grid = CubicSpline(t, xs)(t_grid)
    block = revs_per_block * samples_per_rev
    hop = max(1, int(round(block * (1 - overlap))))
    if grid.size < block:
        raise ParameterError("record shorter than one block", hint="lower revs_per_block")
    starts = np.arange(0, grid.size - block + 1, hop)
    w = _window(window, block)
    gain = w.sum() / 2.0
    rows, times, speeds, overall = [], [], [], []
    for s in starts:
        ta, tb = t_grid[s], t_grid[s + block - 1]
        if tb <= ta:
            continue
        spd = (block - 1) * dtheta / (tb - ta)
        if spd < min_speed:
            continue
        seg = x_grid[s : s + block]
        spec = np.abs(np.fft.rfft((seg - seg.mean()) * w)) / gain
        if scaling == "rms":
            spec = spec / math.sqrt(2.0)
        rows.append(spec)
        times.append(0.5 * (ta + tb))
        speeds.append(spd)
        ia, ib = int(math.ceil(ta * fs)), int(math.floor(tb * fs)) + 1
        raw = x[ia:ib] - x[ia:ib].mean()
        overall.append(math.sqrt(float(np.mean(raw**2))) if raw.size else float("nan"))
    if not rows:
        raise ParameterError(
            f"no block reaches min_speed {min_speed:g} rad/s", hint="lower min_speed"
        )
    spectra = np.array(rows)
    sign = 1.0 if angle[-1] >= angle[0] else -1.0
    return OrderResult(
        np.array(times), sign * np.array(speeds), orders, spectra[:, bins], np.array(overall),
        np.arange(spectra.shape[1]) / revs_per_block, spectra, channel, unit, scaling,
        _window_name(window),
        {"fs": fs, "samples_per_rev": samples_per_rev, "revs_per_block": revs_per_block,
         "overlap": overlap, "min_speed": min_speed},
    )
