"""Worst-case quantisation error of an encoder velocity (:func:`velocity_error_bound`)."""

from __future__ import annotations

import math

import numpy as np
from scipy import signal as _sig

from .._validation import check_fs as _check_fs
from .._validation import check_window as _check_window
from ..errors import ParameterError
from ..signal import (
    butter_filter,
    butter_sos,
    padlen_for,
)

__all__ = ["velocity_error_bound"]


#: Differentiators: the two linear ones of :func:`vibelab.signal.differentiate` and the
#: encoder smoother (:func:`encoder_velocity`).
_METHODS = ("central", "savgol", "encoder")


def _kernel_bound(kernel, q):
    return 0.5 * q * float(np.sum(np.abs(kernel)))


def velocity_error_bound(counts_per_rev, fs, method="central", order=1, *, window=None,
                         polyorder=None, cutoff=None, filter_order=4, correct_cutoff=False):
    """Worst-case derivative error an encoder's quantisation can cause. [rad/s or rad/s^2]

    Parameters
    ----------
    counts_per_rev : float
        Encoder counts per revolution (2400 for 600 PPR decoded X4).
    fs : float
        Sample rate. [Hz]
    method : {"central", "savgol", "encoder"}
        The estimator (``"encoder"`` with its ``window``: the bound for that window).
    order : {1, 2}
        Derivative order.
    window, polyorder : int, optional
        As :func:`differentiate` (``"encoder"`` uses polyorder 2).
    cutoff : float, optional
        Low-pass cutoff applied after differentiation (zero-phase :func:`butter_filter`
        of ``filter_order``); the bound is then that of the combined filter. [Hz]
    filter_order : int
        Order of that low-pass (per pass).
    correct_cutoff : bool
        As :func:`butter_filter`: the low-pass's -3 dB point placed at ``cutoff``.

    Returns
    -------
    float
        ``(q / 2) sum |h|``, ``q = 2 pi / counts_per_rev``, ``h`` the impulse response of
        the whole linear estimator [1/s^order]. For the central difference this is
        ``q fs / 2 = q / T`` with ``T = 2 / fs`` the span; for a least-squares line
        over ``M`` samples ``1.5 q fs / M``.

    Notes
    -----
    A quantised angle is ``theta + e`` with ``e`` in ``[-q/2, q/2)`` (rounding) or
    ``[0, q)`` (truncating counters; the constant part drops out of a derivative
    since ``sum h = 0``). The output error is ``sum h_k e_k``, at most
    ``(q/2) sum |h_k|`` -- the "quantisation step / effective window" bound of the
    fixed-time method (Phillips and Branicky 2003), here with the effective window
    ``T_eff = 2 fs^(order-1) / sum |h|``. It bounds the quantisation part only, not
    the estimator's own smoothing (truncation) error.

    References
    ----------
    .. [1] R. H. Brown, S. C. Schneider and M. G. Mulligan, "Analysis of algorithms for
       velocity estimation from discrete position versus time data", IEEE Trans. Ind.
       Electron. 39(1), 11-19, 1992.
    .. [2] S. M. Phillips and M. S. Branicky, "Velocity estimation using quantized
       measurements", Proc. 42nd IEEE CDC, 2003.
    """
    fs = _check_fs(fs)
    if not (counts_per_rev and counts_per_rev > 0):
        raise ParameterError(f"counts_per_rev must be > 0, got {counts_per_rev!r}")
    if order not in (1, 2):
        raise ParameterError(f"order must be 1 or 2, got {order!r}")
    q = 2.0 * math.pi / float(counts_per_rev)
    if method == "central":
        h = np.array([-0.5, 0.0, 0.5]) * fs if order == 1 else np.array([1.0, -2.0, 1.0]) * fs**2
    elif method in ("savgol", "encoder"):
        if method == "encoder":
            if window is None:
                raise ParameterError("method='encoder' needs the window (samples) it used")
            polyorder = 2
        window = 21 if window is None else window
        polyorder = 3 if polyorder is None else polyorder
        window, polyorder = _check_window(window, polyorder, order, window)
        h = _sig.savgol_coeffs(window, polyorder, deriv=order, delta=1.0 / fs)
    else:
        raise ParameterError(f"method must be one of {list(_METHODS)}, got {method!r}")
    if cutoff is not None:
        sos = butter_sos(fs, cutoff, "lowpass", filter_order, correct_cutoff=correct_cutoff)
        # impulse response of the zero-phase filter, long enough to decay
        half = int(max(64, 40 * fs / float(cutoff))) + padlen_for(sos)
        imp = np.zeros(2 * half + 1)
        imp[half] = 1.0
        hz = butter_filter(imp, fs, cutoff, order=filter_order, correct_cutoff=correct_cutoff)
        h = np.convolve(hz, h)
    return _kernel_bound(h, q)


def _decay_samples(fs, cutoff, order) -> int:
    """Samples over which a zero-phase Butterworth low-pass's impulse response falls by e^-14.

    The slowest pole of an order-N Butterworth decays at ``sigma = 2 pi f_c sin(pi / 2N)``
    [1/s] (analogue prototype; the bilinear map and a corrected, higher design frequency
    only make it faster).
    """
    sigma = 2.0 * math.pi * float(cutoff) * math.sin(math.pi / (2.0 * int(order)))
    return int(math.ceil(14.0 * fs / sigma))


def _edge_row_sums(apply, n, span, weights=None):
    """``sum_k |A_ik| w_k`` for the rows near both ends of a linear operator ``A``.

    ``apply(E)`` applies ``A`` (on signals of length ``m``) to each row of ``E``
    (shape ``(b, m)``, C order, so the compiled filter runs along contiguous memory).
    Rows and columns farther apart than ``span`` samples couple by less than e^-14 of
    the peak and are left out, so the rows within ``span`` of an end are computed on a
    signal of ``m = 3 span`` samples from ``2 span`` impulse responses (all ``n`` rows
    from ``n`` impulse responses when ``n <= 3 span``).

    Returns ``(left, right)``: the sums of rows ``[0, span)`` and ``[n - span, n)``;
    ``right`` is None when ``left`` already holds all ``n`` rows.
    """
    w = None if weights is None else np.asarray(weights, dtype=np.float64)
    edge, k_cols, m = span, 2 * span, 3 * span
    full = n <= m
    if full:
        edge = k_cols = m = n

    def side(right):
        acc = np.zeros(edge)
        for a in range(0, k_cols, 64):
            cols = np.arange(a, min(a + 64, k_cols))
            imp = np.zeros((cols.size, m))
            imp[np.arange(cols.size), m - 1 - cols if right else cols] = 1.0
            out = np.abs(apply(imp))
            rows = out[:, m - edge :] if right else out[:, :edge]
            if w is None:
                acc += rows.sum(axis=0)
            else:
                acc += (w[n - 1 - cols] if right else w[cols]) @ rows
        return acc

    return (side(False), None) if full else (side(False), side(True))


# longest end region whose operator rows are computed (at most 2 x 2 span x 3 span
# samples filtered, about 0.4 s here); a longer filter start-up gets no bound (nan)
_EDGE_SPAN_MAX = 1500


def _set_edges(bound, apply, span, q_half, weights=None):
    """Replace the per-sample bound near the ends by ``q_half * sum_k |A_ik| w_k``.

    When ``span`` exceeds ``_EDGE_SPAN_MAX`` the end regions are set to nan instead:
    no bound is claimed there.
    """
    n = bound.size
    if span > _EDGE_SPAN_MAX:
        bound[: min(span, n)] = np.nan
        bound[max(n - span, 0) :] = np.nan
        return
    left, right = _edge_row_sums(apply, n, span, weights)
    if right is None:
        bound[:] = q_half * left
        return
    bound[: left.size] = q_half * left
    bound[n - right.size :] = q_half * right
