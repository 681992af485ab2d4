"""Spectrum estimators whose scaling is stated: amplitude spectrum, Welch PSD, spectrogram, FRF.

Each returns a :class:`Spectrum` naming its kind, scaling, window and resolution
(see :mod:`vibelab.spectral`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np
from scipy import signal as _sig

from .._display import Summarised, Summary
from .._validation import (
    channel_input,
    check_axis,
    is_recording,
    recording_channel,
)
from .._validation import check_fs as _check_fs
from .._validation import check_signal as _check_signal
from ..errors import ParameterError
from ..signal import butter_filter

__all__ = [
    "Spectrum", "amplitude_spectrum", "envelope_spectrum", "welch_psd", "spectrogram", "frf",
    "power_unit", "stored_spectrum",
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
@dataclass(frozen=True, eq=False, repr=False)
class Spectrum(Summarised):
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
        from ..plot.spectra import spectrum_plot

        return spectrum_plot(self, ax=ax, db=db)


def _per_channel(fn, x, fs, axis, channel, unit, **kw):
    """``fn`` of each channel of an array along ``axis``: a tuple of Spectrum."""
    if is_recording(x):
        raise ParameterError("axis= is for arrays; a Recording's channels are named",
                             hint='e.g. welch_psd(rec, "accel_bearing_y")')
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim == 0:
        raise ParameterError("x is a single number; give samples along an axis")
    ax = check_axis(arr, axis)
    cols = np.moveaxis(arr, ax, -1).reshape(-1, arr.shape[ax])
    m = cols.shape[0]

    def each(value, what):
        if isinstance(value, str):
            return [value if m == 1 or not value else f"{value}[{i}]" for i in range(m)]
        value = [str(v) for v in value]
        if len(value) != m:
            raise ParameterError(f"{len(value)} {what} for {m} channels along axis {ax}",
                                 hint=f"give one {what[:-1]} per channel, or one string")
        return value

    return tuple(fn(c, fs, channel=nm, unit=u, **kw)
                 for c, nm, u in zip(cols, each(channel, "channels"), each(unit, "units"),
                                     strict=True))


# --------------------------------------------------------------------------- stored
def stored_spectrum(rec, channel, x_unit=None, *, values=None, unit=None) -> Spectrum | None:
    """The channel as a :class:`Spectrum` when the file holds a spectrum, else None.

    A LabVIEW FFT result is an LVM file whose X axis is frequency (``X_Dimension`` =
    ``Frequency``; ``X0`` the first bin and ``Delta_X`` the bin spacing, which the reader
    takes as the time base ``t0`` and ``1 / fs``).

    Parameters
    ----------
    rec : Recording
        The recording read from the file (its ``meta``, ``fs`` and ``t0``).
    channel : str
        The channel's name in ``rec``.
    x_unit : {None, "Hz", "s"}
        ``"Hz"``: the X axis is frequency whatever the header says; ``"s"``: a time
        series (None is returned); None: as the file's header says (``x_dimension`` of
        the recording or the channel's ``X_Dimension`` property).
    values : array_like, optional
        The channel's values to use (e.g. converted to another unit). [unit] Default:
        ``rec[channel]``.
    unit : str, optional
        The unit of ``values``. Default: ``rec.unit(channel)``.

    Returns
    -------
    Spectrum or None
        ``kind="amplitude"``, ``scaling="peak"`` (LabVIEW's default), ``window="stored"``,
        bins ``X0 + k Delta_X`` [Hz], magnitudes ``|values|`` [unit], ``resolution =
        Delta_X`` [Hz], ``parameters = {"fs": 2 f_last, "n": n, "stored": True}``. None when
        the X axis is time.

    Raises
    ------
    ParameterError
        ``x_unit`` is not None, ``"Hz"`` or ``"s"``.

    Notes
    -----
    Bin ``k`` of a stored spectrum of ``n`` bins is at ``f_k = X0 + k Delta_X`` for
    ``k = 0 .. n - 1``; the sample rate it stands for is ``2 f_{n-1}`` (the last bin
    taken as Nyquist).

    References
    ----------
    .. [1] National Instruments, "Specification for the LabVIEW Measurement File (.lvm)",
       the header keys ``X_Dimension``, ``X0`` and ``Delta_X``.
    """
    if x_unit not in (None, "Hz", "s"):
        raise ParameterError(f"x_unit must be None, 'Hz' or 's', got {x_unit!r}",
                             hint="'Hz' for a stored spectrum, 's' for a time series")
    props = (rec.meta.get("channel_properties") or {}).get(channel) or {}
    in_hz = (x_unit == "Hz" or (x_unit is None and (
        rec.meta.get("x_dimension") == "frequency"
        or str(props.get("X_Dimension", "")).strip().lower() in ("frequency", "hz"))))
    if not in_hz:
        return None
    if values is None:
        values = rec[channel]
    if unit is None:
        unit = rec.unit(channel)
    values = np.asarray(values)
    df = 1.0 / rec.fs
    f = rec.t0 + df * np.arange(values.size)
    return Spectrum(f, np.abs(values), channel, unit, "amplitude", "peak", "stored", df,
                    {"fs": 2.0 * float(f[-1]), "n": values.size, "stored": True})


# --------------------------------------------------------------------------- amplitude
def amplitude_spectrum(x, fs=None, *, window="hann", scaling="peak", nfft=None, detrend="constant",
                       channel="", unit="", axis=None) -> Spectrum | tuple:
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
    axis : int, optional
        With an array of several channels, the axis along which the samples run (0 for
        a ``(n_samples, n_channels)`` array such as ``Recording.data``): the result is
        then a tuple of Spectrum, one per channel, named by ``channel`` and ``unit``
        (a sequence, one per channel, or one string). None (default): one channel.

    Returns
    -------
    Spectrum
        ``kind="amplitude"``, values in ``unit``, ``resolution = fs / n``.
        With ``axis``, a tuple of them, one per channel.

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
    if axis is not None:
        return _per_channel(amplitude_spectrum, x, fs, axis, channel, unit,
                            window=window, scaling=scaling, nfft=nfft, detrend=detrend)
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
                      unit="", axis=None) -> Spectrum | tuple:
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
    axis : int, optional
        With an array of several channels, the axis along which the samples run (0 for
        a ``(n_samples, n_channels)`` array such as ``Recording.data``): the result is
        then a tuple of Spectrum, one per channel, named by ``channel`` and ``unit``
        (a sequence, one per channel, or one string). None (default): one channel.

    Returns
    -------
    Spectrum
        ``kind="amplitude"`` of the envelope (mean removed), in ``unit``;
        ``parameters["envelope_band_hz"]`` holds the band.
        With ``axis``, a tuple of them, one per channel.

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
    if axis is not None:
        return _per_channel(envelope_spectrum, x, fs, axis, channel, unit,
                            band=band, order=order, scaling=scaling)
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
              detrend="constant", channel="", unit="", block_samples=2**21,
              axis=None) -> Spectrum | tuple:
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

    axis : int, optional
        With an array of several channels, the axis along which the samples run (0 for
        a ``(n_samples, n_channels)`` array such as ``Recording.data``): the result is
        then a tuple of Spectrum, one per channel, named by ``channel`` and ``unit``
        (a sequence, one per channel, or one string). None (default): one channel.

    Returns
    -------
    Spectrum
        ``kind="psd"``, ``scaling="density"``, values in unit^2/Hz,
        ``resolution = fs / nperseg``.
        With ``axis``, a tuple of them, one per channel.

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
    if axis is not None:
        return _per_channel(welch_psd, x, fs, axis, channel, unit,
                            nperseg=nperseg, resolution_hz=resolution_hz, noverlap=noverlap,
                            window=window, detrend=detrend, block_samples=block_samples)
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
                detrend="constant", channel="", unit="", axis=None) -> Spectrum | tuple:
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
    axis : int, optional
        With an array of several channels, the axis along which the samples run (0 for
        a ``(n_samples, n_channels)`` array such as ``Recording.data``): the result is
        then a tuple of Spectrum, one per channel, named by ``channel`` and ``unit``
        (a sequence, one per channel, or one string). None (default): one channel.

    Returns
    -------
    Spectrum
        ``kind="spectrogram"``, ``scaling="density"``, ``values`` shape (n_freq, n_times).
        With ``axis``, a tuple of them, one per channel.

    Notes
    -----
    Wraps :func:`scipy.signal.spectrogram` with ``scaling="density"``, ``mode="psd"``.
    """
    if axis is not None:
        return _per_channel(spectrogram, x, fs, axis, channel, unit,
                            nperseg=nperseg, resolution_hz=resolution_hz, noverlap=noverlap,
                            window=window, detrend=detrend)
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
