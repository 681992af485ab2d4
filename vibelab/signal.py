"""Signal conditioning on arrays: filter, differentiate, integrate, detrend, resample.

Array functions ``(x, fs, ...)`` with ``fs`` in Hz, SI values, no files.
:class:`vibelab.recording.Recording` wraps :func:`butter_filter` as
``Recording.filter``; ``Recording.differentiate`` is
:func:`vibelab.kinematics.differentiate` (this module's :func:`differentiate` and the
encoder smoother).

The thesis (Cloutier 2014, sections 4.2.1 and 5.1.3) differentiated the encoder
displacement and applied a fourth-order Butterworth filter "tuned until the velocity
setpoint could be identified". Here the double-pass cutoff shift is documented and can
be corrected (:func:`butter_filter`). This module is a leaf of the analysis layer: it
imports nothing from :mod:`vibelab.spectral` or :mod:`vibelab.kinematics`; the encoder
velocity (cutoff selection, quantisation bounds, the Kalman/RTS smoother) is
:mod:`vibelab.kinematics`, built on this module.
"""

from __future__ import annotations

import math
import sys
import warnings

import numpy as np
from scipy import signal as _sig

from ._validation import as_float as _as_float
from ._validation import check_array as _check_array
from ._validation import check_axis as _check_axis
from ._validation import check_fs as _check_fs
from ._validation import check_window as _check_window
from .errors import ChannelError, ParameterError, TimebaseError
from .units import STANDARD_GRAVITY, counts_to_rad

__all__ = [
    "butter_sos",
    "butter_filter",
    "cutoff_correction",
    "padlen_for",
    "differentiate",
    "integrate",
    "detrend",
    "resample",
    "counts_to_angle",
    "convert_acceleration",
]

_BTYPES = ("lowpass", "highpass", "bandpass", "bandstop")


# --------------------------------------------------------------------------- checks
# --------------------------------------------------------------------------- Butterworth
def cutoff_correction(order: int, n_passes: int = 2) -> float:
    """Butterworth cutoff correction factor ``C`` for ``n_passes`` passes of an ``order`` filter.

    Parameters
    ----------
    order : int
        Order ``N`` of the Butterworth filter run in each pass.
    n_passes : int
        Number of passes (2 for forward-backward, zero-phase filtering).

    Returns
    -------
    float
        ``C = (2**(1/n_passes) - 1)**(1/(2 N))``; 0.802 for N = 2, 0.8957 for N = 4
        (two passes). The design frequency on the pre-warped axis is
        ``tan(pi f_c / fs) / C`` for a low-pass.

    Notes
    -----
    ``n`` passes of ``|H|^2 = 1 / (1 + (W / W_d)^(2N))`` give
    ``|H|^(2n) = 1/2`` (-3 dB) at ``W / W_d = (2^(1/n) - 1)^(1/(2N))``.
    The often-quoted exponent 1/4 (Winter) holds only for N = 2 sections
    (Robertson and Dowling 2003).

    References
    ----------
    .. [1] D. G. E. Robertson and J. J. Dowling, "Design and responses of Butterworth and
       critically damped digital filters", J. Electromyogr. Kinesiol. 13, 569-573, 2003.
    .. [2] D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed.,
       Wiley 2009, sec. 3.4.4.
    """
    order = int(order)
    n_passes = int(n_passes)
    if order < 1 or n_passes < 1:
        raise ParameterError(f"order and n_passes must be >= 1, got {order}, {n_passes}")
    return (2.0 ** (1.0 / n_passes) - 1.0) ** (1.0 / (2.0 * order))


def _cutoffs(cutoff, btype, fs):
    if btype not in _BTYPES:
        raise ParameterError(f"btype must be one of {list(_BTYPES)}, got {btype!r}")
    edges = np.atleast_1d(np.asarray(cutoff, dtype=np.float64))
    need = 1 if btype in ("lowpass", "highpass") else 2
    if edges.size != need:
        raise ParameterError(
            f"{btype} needs {'one cutoff' if need == 1 else 'two cutoffs (low, high)'} in Hz, "
            f"got {cutoff!r}"
        )
    nyq = fs / 2.0
    if not np.all(np.isfinite(edges)) or np.any(edges <= 0):
        raise ParameterError(f"cutoff must be positive and finite, got {cutoff!r} Hz")
    if np.any(edges >= nyq):
        raise ParameterError(
            f"cutoff {cutoff!r} Hz is at or above the Nyquist frequency {nyq:g} Hz "
            f"(fs = {fs:g} Hz)",
            hint="use a cutoff below fs/2, or a higher sample rate",
        )
    if need == 2 and not edges[0] < edges[1]:
        raise ParameterError(f"{btype} cutoffs must be (low, high) with low < high, got {cutoff!r}")
    return edges


def _corrected_edges(edges, btype, fs, order, n_passes):
    """Design frequencies so that ``n_passes`` passes are -3 dB at ``edges`` (warped axis)."""
    c = cutoff_correction(order, n_passes)
    w = np.tan(np.pi * edges / fs)  # pre-warped analogue frequencies
    if btype == "lowpass":
        wd = w / c
    elif btype == "highpass":
        wd = w * c
    else:
        w0 = math.sqrt(w[0] * w[1])
        bw = (w[1] - w[0]) / c if btype == "bandpass" else (w[1] - w[0]) * c
        hi = 0.5 * bw + math.sqrt(0.25 * bw**2 + w0**2)
        wd = np.array([w0**2 / hi, hi])
    # arctan maps the warped axis back below Nyquist, so a corrected edge never reaches it
    return np.arctan(wd) * fs / np.pi


def butter_sos(fs, cutoff, btype="lowpass", order=4, *, zero_phase=True, correct_cutoff=False):
    """Second-order sections of the Butterworth filter :func:`butter_filter` applies.

    Parameters
    ----------
    fs : float
        Sample rate. [Hz]
    cutoff : float or (float, float)
        Cutoff [Hz] (a pair for ``"bandpass"`` / ``"bandstop"``), as :func:`butter_filter`.
    btype : {"lowpass", "highpass", "bandpass", "bandstop"}
        Filter type.
    order : int
        Order of one pass.
    zero_phase : bool
        Whether the filter will run forward and backward (for ``correct_cutoff``).
    correct_cutoff : bool
        Shift the design frequency so that the applied filter's -3 dB point is ``cutoff``
        (:func:`cutoff_correction`).

    Returns
    -------
    ndarray, shape (n_sections, 6)
        ``sos`` (:func:`scipy.signal.butter` with ``output="sos"``).
    """
    fs = _check_fs(fs)
    if int(order) != order or order < 1:
        raise ParameterError(f"order must be a positive integer, got {order!r}")
    order = int(order)
    edges = _cutoffs(cutoff, btype, fs)
    if correct_cutoff:
        edges = _corrected_edges(edges, btype, fs, order, 2 if zero_phase else 1)
    wn = float(edges[0]) if edges.size == 1 else edges.tolist()
    return _sig.butter(order, wn, btype=btype, fs=fs, output="sos")


def padlen_for(sos) -> int:
    """Edge padding (samples) forward-backward filtering uses, as :func:`scipy.signal.sosfiltfilt`.

    ``3 * (2 n_sections + 1 - min(#b2 == 0, #a2 == 0))``; a signal must be longer.

    Parameters
    ----------
    sos : array_like, shape (n_sections, 6)
        Second-order sections (:func:`butter_sos`).

    Returns
    -------
    int
        Padding at each end. [samples]
    """
    sos = np.asarray(sos)
    ntaps = 2 * sos.shape[0] + 1
    ntaps -= min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    return 3 * ntaps


def _kernels():
    """The compiled kernels (:mod:`vibelab._kernels`), imported on first use: numba and
    the cached machine code load only when a filter or in-place derivative runs."""
    from . import _kernels as kernels

    return kernels


#: Samples (rows x columns) from which a zero-phase filter (or an in-place derivative)
#: loads the compiled kernel when it is not loaded yet: importing numba and loading the
#: cached kernel costs about 1 s of CPU once per process, and the kernel saves about
#: 0.2 s per 10^7 samples over scipy's sosfilt run in blocks -- it pays from about
#: 5 x 10^7 samples; 2^26 is 6.7 x 10^7.
_COMPILED_FROM = 2**26
_BLOCK = 2**16  # samples per call of the block-wise paths


def _use_compiled(size) -> bool:
    return "vibelab._kernels" in sys.modules or size >= _COMPILED_FROM


def _central_blocks(x, fs):
    """First derivative by central differences of the columns of ``x`` (n >= 3, m), in
    place, in blocks: the arithmetic of :func:`vibelab._kernels.central_cols`."""
    n = x.shape[0]
    half = 0.5 * fs
    prev = x[0].copy()  # the original sample before the block being written
    x[0] = (x[1] - prev) * fs
    for a in range(1, n - 1, _BLOCK):
        b = min(a + _BLOCK, n - 1)
        blk = np.empty((b - a,) + x.shape[1:])
        blk[0] = (x[a + 1] - prev) * half
        np.subtract(x[a + 2 : b + 1], x[a : b - 1], out=blk[1:])
        blk[1:] *= half
        prev = x[b - 1].copy()
        x[a:b] = blk
    x[n - 1] = (x[n - 1] - prev) * fs


def _filtfilt_blocks(sos, zi, x, out, pad):
    """:func:`scipy.signal.sosfiltfilt` of the columns of ``x`` (n, m) into ``out``, in blocks.

    The odd extension, initial states and passes of ``sosfiltfilt`` (and of
    :func:`vibelab._kernels.filtfilt_cols`), each pass a chain of
    :func:`scipy.signal.sosfilt` calls on ``_BLOCK`` rows carrying the state: the same
    recursion, so the same numbers, with block-sized temporaries only. ``out`` may be
    ``x``.
    """
    n = x.shape[0]
    k = np.arange(pad)
    left = 2.0 * x[0] - x[pad - k]  # (pad, m): extension before the first sample
    right = 2.0 * x[n - 1] - x[n - 2 - k]  # and after the last
    zi3 = zi[:, :, None]
    z = zi3 * (left[0] if pad else x[0])
    if pad:
        _, z = _sig.sosfilt(sos, left, axis=0, zi=z)
    for a in range(0, n, _BLOCK):
        out[a : a + _BLOCK], z = _sig.sosfilt(sos, x[a : a + _BLOCK], axis=0, zi=z)
    if pad:
        right, z = _sig.sosfilt(sos, right, axis=0, zi=z)
    z = zi3 * (right[pad - 1] if pad else out[n - 1])
    if pad:
        _, z = _sig.sosfilt(sos, right[::-1], axis=0, zi=z)
    for b in range(n, 0, -_BLOCK):
        a = max(b - _BLOCK, 0)
        y, z = _sig.sosfilt(sos, out[a:b][::-1], axis=0, zi=z)
        out[a:b] = y[::-1]


def _inplace_2d(arr, ax):
    """``arr`` with ``ax`` first as an (n, m) view sharing memory, or None if that needs a copy."""
    if not (isinstance(arr, np.ndarray) and arr.dtype == np.float64 and arr.flags.writeable):
        return None
    moved = np.moveaxis(arr, ax, 0)
    try:
        view = moved.view()
        view.shape = (moved.shape[0], -1)  # raises instead of copying
    except AttributeError:
        return None
    return view


def _filtfilt_2d(sos, x2, out2, pad, compiled=None):
    """Zero-phase filtering of the columns of ``x2`` into ``out2``: the compiled kernel when
    numba is loaded already or the data is long enough to pay for loading it (``compiled``
    forces the choice), else scipy's sosfilt in blocks. Both give sosfiltfilt's numbers."""
    zi = np.ascontiguousarray(_sig.sosfilt_zi(sos), dtype=np.float64)
    sos = np.ascontiguousarray(sos, dtype=np.float64)
    if compiled is None:
        compiled = _use_compiled(x2.size)
    if compiled:
        _kernels().filtfilt_cols(sos, zi, x2, out2, int(pad))
    else:
        _filtfilt_blocks(sos, zi, x2, out2, int(pad))


def butter_filter(x, fs, cutoff, btype="lowpass", order=4, zero_phase=True, axis=0, *,
                  correct_cutoff=False, overwrite_x=False):
    """Butterworth filter in second-order sections, zero-phase by default.

    Parameters
    ----------
    x : array_like
        Samples, finite; filtered along ``axis``. [any unit]
    fs : float
        Sample rate. [Hz]
    cutoff : float or (float, float)
        -3 dB frequency of one pass (``correct_cutoff=False``) or of the whole filter
        (``correct_cutoff=True``); two values (low, high) for band-pass/band-stop. [Hz]
    btype : {"lowpass", "highpass", "bandpass", "bandstop"}
    order : int
        Order ``N`` of the Butterworth design (per pass). The thesis used N = 4.
    zero_phase : bool
        Forward-backward filtering (no phase shift, magnitude ``|H|^2``); else one
        causal pass (:func:`scipy.signal.sosfilt`, zero initial state).
    axis : int
        Time axis.
    correct_cutoff : bool
        Move the design frequency so that the filter as applied (both passes when
        ``zero_phase``) is -3 dB exactly at ``cutoff``.
    overwrite_x : bool
        Filter a float64 array in place and return it (zero phase only; saves the
        output copy for long records). Otherwise ``x`` is never modified.

    Returns
    -------
    ndarray
        Filtered samples, same shape, float64 (a new array unless ``overwrite_x``).

    Raises
    ------
    ParameterError
        Cutoff at or above Nyquist, bad btype/order, non-finite samples, or a signal
        not longer than the edge padding (the message gives the length needed).

    Notes
    -----
    Zero phase applies ``|H(f)|^2``: the roll-off doubles to ``40 N`` dB/decade
    (like order 2N, though it is not a 2N-order Butterworth) and at the design cutoff
    the response is -6 dB, not -3 dB; the -3 dB point of N = 4 lies at 0.897 x
    cutoff (44.9 Hz for 50 Hz at 1 kHz). With ``correct_cutoff`` the design
    frequency on the bilinear (pre-warped) axis is
    ``tan(pi f_d / fs) = tan(pi f_c / fs) / C``, ``C = (2^(1/n) - 1)^(1/(2N))``
    (:func:`cutoff_correction`; C = 0.8957 for N = 4 and two passes, 0.802 for N = 2);
    for band filters the bandwidth on the warped axis is divided (band-pass) or
    multiplied (band-stop) by C about the same geometric centre. One pass:
    ``C = 1``, no change.

    The zero-phase pass is a forward-backward recursion with the same odd edge
    extension and initial conditions as :func:`scipy.signal.sosfiltfilt` (the same
    numbers), but it writes straight into the output, so the memory used is the output
    plus a few small arrays: a compiled (numba) loop for long records or once numba is
    loaded, else :func:`scipy.signal.sosfilt` over blocks of 2^16 samples (a fresh
    process then does not pay about 1 s to load numba for a record that filters in less).

    References
    ----------
    .. [1] D. G. E. Robertson and J. J. Dowling, J. Electromyogr. Kinesiol. 13, 569-573,
       2003 (the correction factor).
    .. [2] F. Gustafsson, "Determining the initial states in forward-backward filtering",
       IEEE Trans. Signal Process. 44(4), 988-992, 1996.
    .. [3] J. Cloutier, MSc thesis, University of Guelph, 2014, sections 4.2.1, 5.1.3
       (fourth-order Butterworth on the differentiated encoder signal).
    """
    fs = _check_fs(fs)
    arr = _check_array(x)
    ax = _check_axis(arr, axis)
    sos = butter_sos(fs, cutoff, btype, order, zero_phase=zero_phase,
                     correct_cutoff=correct_cutoff)
    n = arr.shape[ax]
    if not zero_phase:
        if n < 1:
            raise ParameterError("x has no samples")
        return _sig.sosfilt(sos, arr, axis=ax)
    pad = padlen_for(sos)
    if n <= pad:
        raise ParameterError(
            f"signal of {n} samples is too short for zero-phase filtering with this "
            f"filter: it needs more than {pad} samples (the edge padding)",
            hint=f"use at least {pad + 1} samples, a lower order, or zero_phase=False",
        )
    if overwrite_x and arr is x:
        view = _inplace_2d(arr, ax)
        if view is not None:
            _filtfilt_2d(sos, view, view, pad)
            return arr
    moved = np.moveaxis(arr, ax, 0)
    shape = moved.shape
    x2 = moved.reshape(n, -1)
    out = np.empty(shape, dtype=np.float64)
    _filtfilt_2d(sos, x2, out.reshape(n, -1), pad)
    return np.moveaxis(out, 0, ax)


# --------------------------------------------------------------------------- derivatives
_METHODS = ("central", "savgol")


def _central(arr, fs, ax, deriv):
    x = np.moveaxis(arr, ax, 0)
    n = x.shape[0]
    if n < deriv + 2:
        raise ParameterError(
            f"central differences of order {deriv} need at least {deriv + 2} samples, got {n}"
        )
    out = np.empty(x.shape, dtype=np.float64)
    if deriv == 1:
        np.subtract(x[2:], x[:-2], out=out[1:-1])
        out[1:-1] *= 0.5 * fs
        out[0] = (x[1] - x[0]) * fs
        out[-1] = (x[-1] - x[-2]) * fs
    else:
        np.subtract(x[2:], x[1:-1], out=out[1:-1])
        out[1:-1] -= x[1:-1]
        out[1:-1] += x[:-2]
        out[1:-1] *= fs * fs
        out[0] = out[1]
        out[-1] = out[-2]
    return np.moveaxis(out, 0, ax)


def differentiate(x, fs, method="central", order=1, *, window=None, polyorder=None, axis=0,
                  overwrite_x=False):
    """First or second time derivative of sampled data.

    Parameters
    ----------
    x : array_like
        Samples along ``axis``, finite (e.g. an angle [rad]).
    fs : float
        Sample rate. [Hz]
    method : {"central", "savgol"}
        ``"central"``: central differences (one-sided at the ends), as
        :func:`numpy.gradient` for ``order=1``; three-point ``x[i+1] - 2 x[i] + x[i-1]``
        for ``order=2``. ``"savgol"``: Savitzky-Golay derivative (``window`` samples,
        odd, default 21; ``polyorder`` default 3). The encoder smoother
        (``"encoder"``) is :func:`vibelab.kinematics.differentiate`.
    order : {1, 2}
        Derivative order.
    window, polyorder : int, optional
        Savitzky-Golay window length (samples) and polynomial order.
    axis : int
        Time axis.
    overwrite_x : bool
        ``"central"``, ``order=1`` only: compute in place in a float64 ``x`` and return
        it (no output copy for long records). Otherwise ``x`` is never modified.

    Returns
    -------
    ndarray
        Derivative in [unit of x / s^order], same shape.

    Notes
    -----
    Central difference ``(x[i+1] - x[i-1]) fs / 2`` has gain ``sin(w)/w`` relative to an
    ideal differentiator (w = 2 pi f / fs) and amplifies white noise by ``fs / sqrt(2)``.
    Savitzky-Golay: least-squares polynomial over the window, derivative at the centre
    (Savitzky & Golay 1964), :func:`scipy.signal.savgol_filter` with ``delta = 1/fs``.

    References
    ----------
    .. [1] A. Savitzky and M. J. E. Golay, Anal. Chem. 36(8), 1627-1639, 1964.
    """
    fs = _check_fs(fs)
    arr = _check_array(x)
    ax = _check_axis(arr, axis)
    if order not in (1, 2):
        raise ParameterError(f"order must be 1 or 2, got {order!r}")
    if method == "central":
        if overwrite_x and order == 1 and arr is x and arr.shape[ax] >= 3:
            view = _inplace_2d(arr, ax)
            if view is not None:
                if _use_compiled(view.size):
                    _kernels().central_cols(view, float(fs))
                else:
                    _central_blocks(view, float(fs))
                return arr
        return _central(arr, fs, ax, order)
    if method == "savgol":
        window = 21 if window is None else window
        polyorder = 3 if polyorder is None else polyorder
        window, polyorder = _check_window(window, polyorder, order, arr.shape[ax])
        return _sig.savgol_filter(arr, window, polyorder, deriv=order, delta=1.0 / fs, axis=ax,
                                  mode="interp")
    hint = ("method='encoder' is vibelab.kinematics.differentiate"
            if method == "encoder" else None)
    raise ParameterError(f"method must be one of {list(_METHODS)}, got {method!r}", hint=hint)


# --------------------------------------------------------------------------- integration
def integrate(x, fs, *, detrend=None, highpass=None, highpass_order=2, initial=0.0, axis=0):
    """Cumulative time integral (acceleration -> velocity -> displacement).

    Parameters
    ----------
    x : array_like
        Samples along ``axis``, finite. [unit]
    fs : float
        Sample rate. [Hz]
    detrend : {None, "constant", "linear"}
        Removed from ``x`` *before* integrating (an accelerometer offset integrates
        to a ramp). Not done unless asked.
    highpass : float, optional
        Zero-phase Butterworth high-pass cutoff applied *after* integrating, to remove
        the drift integration of low-frequency noise causes. Not done unless asked. [Hz]
    highpass_order : int
        Order of that high-pass (per pass).
    initial : float
        Value of the integral at the first sample. [unit s]
    axis : int
        Time axis.

    Returns
    -------
    ndarray
        Integral in [unit s], same shape.

    Notes
    -----
    Trapezoidal rule ``y[i] = y[i-1] + (x[i] + x[i-1]) / (2 fs)``
    (:func:`scipy.integrate.cumulative_trapezoid`); its gain relative to ``1/(i w)``
    is ``(w/2) / tan(w/2)``, w = 2 pi f / fs.
    """
    from scipy.integrate import cumulative_trapezoid

    fs = _check_fs(fs)
    arr = _check_array(x)
    ax = _check_axis(arr, axis)
    if arr.shape[ax] < 2:
        raise ParameterError("integration needs at least 2 samples")
    if detrend is not None:
        if detrend not in ("constant", "linear"):
            raise ParameterError(f"detrend must be None, 'constant' or 'linear', got {detrend!r}")
        arr = _sig.detrend(arr, type=detrend, axis=ax)
    y = cumulative_trapezoid(arr, dx=1.0 / fs, axis=ax, initial=0.0) + float(initial)
    if highpass is not None:
        y = butter_filter(y, fs, highpass, btype="highpass", order=highpass_order, axis=ax)
    return y


def detrend(x, type="linear", axis=0):  # noqa: A002 - scipy's name
    """Remove the mean (``type="constant"``) or least-squares line (``"linear"``) along ``axis``.

    Parameters
    ----------
    x : array_like
        Samples along ``axis``, finite. [unit]
    type : {"linear", "constant"}
        What is removed.
    axis : int
        Time axis.

    Returns
    -------
    ndarray
        A new float64 array (:func:`scipy.signal.detrend`); ``x`` is not modified. [unit]
    """
    arr = _check_array(x)
    ax = _check_axis(arr, axis)
    if type not in ("constant", "linear"):
        raise ParameterError(f"type must be 'constant' or 'linear', got {type!r}")
    return _sig.detrend(arr, type=type, axis=ax)


def resample(time, values, fs, *, method="linear", t0=None, max_gap=None):
    """Interpolate samples at non-uniform timestamps onto a uniform clock.

    Parameters
    ----------
    time : array_like, shape (n,)
        Timestamps, strictly increasing. [s]
    values : array_like, shape (n,) or (n, n_channels)
        Samples at those times.
    fs : float
        Sample rate of the new clock. [Hz]
    method : {"linear", "cubic"}
        Linear interpolation, or a not-a-knot cubic spline.
    t0 : float, optional
        First sample time of the new clock; default ``time[0]``. [s]
    max_gap : float, optional
        Largest step allowed to interpolate across; default 5 median steps (a longer gap
        gives a warning: the values in it are invented). [s]

    Returns
    -------
    uniform_time : ndarray, shape (m,)
        ``t0 + arange(m) / fs`` up to ``time[-1]``. [s]
    values : ndarray, shape (m,) or (m, n_channels)
        Interpolated values.

    Notes
    -----
    This is the explicit step :meth:`vibelab.recording.Recording.from_frame` asks for
    when timestamps are not uniform (a recording's clock is uniform): nothing is averaged into an
    ``fs`` behind the user's back. Interpolation does not low-pass; if ``fs`` is below
    the original rate, filter first.
    """
    fs = _check_fs(fs)
    t = _check_array(time, "time")
    v = _check_array(values, "values")
    if t.ndim != 1 or t.size < 2:
        raise TimebaseError(f"time must be 1-D with at least 2 timestamps, got shape {t.shape}")
    if v.shape[0] != t.size or v.ndim > 2:
        raise ParameterError(
            f"values shape {v.shape} does not match {t.size} timestamps (n,) or (n, channels)"
        )
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0))
        raise TimebaseError(
            f"time is not strictly increasing at index {k + 1} ({t[k]!r} -> {t[k + 1]!r} s)",
            hint="sort the samples and drop duplicate timestamps before resampling",
        )
    gap_limit = 5.0 * float(np.median(steps)) if max_gap is None else float(max_gap)
    if np.max(steps) > gap_limit:
        warnings.warn(
            f"resample interpolates across a gap of {np.max(steps):.3g} s "
            f"(> {gap_limit:.3g} s) at t = {t[int(np.argmax(steps))]:.6g} s",
            stacklevel=2,
        )
    start = t[0] if t0 is None else float(t0)
    if start < t[0] or start > t[-1]:
        raise ParameterError(f"t0 = {start} s is outside the data [{t[0]}, {t[-1]}] s")
    m = int(math.floor((t[-1] - start) * fs + 1e-9)) + 1
    tu = start + np.arange(m) / fs
    if method == "linear":
        if v.ndim == 1:
            out = np.interp(tu, t, v)
        else:
            out = np.column_stack([np.interp(tu, t, v[:, j]) for j in range(v.shape[1])])
    elif method == "cubic":
        from scipy.interpolate import CubicSpline

        out = CubicSpline(t, v, axis=0)(tu)
    else:
        raise ParameterError(f"method must be 'linear' or 'cubic', got {method!r}")
    return tu, out


def counts_to_angle(counts, counts_per_rev, *, counter_bits=None):
    """Encoder counts to shaft angle. [rad]

    Parameters
    ----------
    counts : array_like
        Counter values (X4-decoded counts).
    counts_per_rev : float
        Counts per revolution (4 x PPR for X4; 2400 for the thesis's 600 PPR encoder).
    counter_bits : int, optional
        Width of a counter that wraps (32 for NI X-series counters read as unsigned);
        jumps of more than half the range are unwrapped before conversion.

    Returns
    -------
    ndarray
        ``counts * 2 pi / counts_per_rev``. [rad]
    """
    c = _as_float(counts, "counts")
    if not np.all(np.isfinite(c)):
        raise ParameterError("counts contain NaN or inf")
    if not (counts_per_rev and counts_per_rev > 0):
        raise ParameterError(f"counts_per_rev must be > 0, got {counts_per_rev!r}")
    if counter_bits is not None:
        if int(counter_bits) != counter_bits or not 1 <= counter_bits <= 64:
            raise ParameterError(f"counter_bits must be an integer 1..64, got {counter_bits!r}")
        c = np.unwrap(c, period=float(2 ** int(counter_bits)), axis=0)
    return counts_to_rad(c, float(counts_per_rev))


#: The acceleration units :func:`convert_acceleration` converts between.
_ACCELERATION_UNITS = ("m/s^2", "g")


def convert_acceleration(x, unit, to=None, *, channel=""):
    """An acceleration in ``unit`` expressed in ``to`` (``"g"`` or ``"m/s^2"``).

    Parameters
    ----------
    x : array_like or float
        The acceleration. [unit]
    unit : str
        Its unit: ``"m/s^2"`` or ``"g"`` (anything else is refused unless ``to`` is
        None or equals it).
    to : {None, "g", "m/s^2"}
        The unit wanted; None (or ``unit`` itself) returns ``x`` unchanged.
    channel : str
        The channel's name, for the error message.

    Returns
    -------
    x : ndarray or float
        The acceleration in ``to``; ``x`` itself (not a copy) when nothing converts. [to]
    unit : str
        ``to`` (or ``unit`` when ``to`` is None).

    Raises
    ------
    ChannelError
        ``unit`` or ``to`` is not an acceleration (m/s^2 or g), e.g. volts before the
        sensitivity of a rig converted them.

    Notes
    -----
    ``a [m/s^2] = a [g] * g_n`` with the standard acceleration of gravity
    ``g_n = 9.80665 m/s^2`` (exact by definition), and ``a [g] = a [m/s^2] / g_n``.

    References
    ----------
    .. [1] BIPM, *The International System of Units (SI)*, 9th ed., 2019, section 5.4
       (``g_n = 9.80665 m/s^2``, adopted by the 3rd CGPM, 1901).
    """
    if to is None or to == unit:
        return x, unit
    if unit == "m/s^2" and to == "g":
        return x / STANDARD_GRAVITY, "g"
    if unit == "g" and to == "m/s^2":
        return x * STANDARD_GRAVITY, "m/s^2"
    name = f"channel {channel!r}" if channel else "the acceleration"
    raise ChannelError(f"{name} is in {unit!r}; converting it to {to!r} needs both units "
                       f"to be accelerations ({' or '.join(_ACCELERATION_UNITS)})",
                       hint="convert volts with a rig (sensitivity) first, or leave the "
                            "unit as it is")
