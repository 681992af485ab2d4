"""Overall levels of one channel: RMS, peak, derived peak, peak-to-peak, crest factor, band RMS."""

from __future__ import annotations

import math

import numpy as np

from .._validation import (
    channel_input,
    is_recording,
    recording_channel,
)
from .._validation import check_fs as _check_fs
from .._validation import check_signal as _check_signal
from ..errors import ParameterError
from .estimators import amplitude_spectrum

__all__ = ["rms", "peak", "derived_peak", "peak_to_peak", "crest_factor", "band_rms"]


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
