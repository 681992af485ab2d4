"""Velocity of an angle channel (:func:`velocity`) and its derivatives (:func:`differentiate`)."""

from __future__ import annotations

import math

import numpy as np
from scipy import signal as _sig

from .._validation import channel_input as _channel_input
from .._validation import check_array as _check_array
from .._validation import check_axis as _check_axis
from .._validation import check_fs as _check_fs
from .._validation import is_recording as _is_recording
from ..errors import ParameterError
from ..signal import (
    butter_filter,
    butter_sos,
    padlen_for,
)
from ..signal import differentiate as _differentiate
from .bounds import _METHODS, _decay_samples, _set_edges, velocity_error_bound
from .cutoff import select_cutoff
from .encoder import VelocityEstimate, encoder_velocity

__all__ = ["differentiate", "velocity"]


def _refuse_fit_options(window, polyorder):
    if window is not None or polyorder is not None:
        raise ParameterError(
            "method='encoder' chooses its own window (a quadratic fit per sample); "
            "window/polyorder would be ignored",
            hint="use min_window / max_window / min_counts, or method='savgol'",
        )


def _check_encoder_options(counts_per_rev, window, polyorder, hint):
    """``method="encoder"``: no fit options to ignore, and the resolution it needs."""
    _refuse_fit_options(window, polyorder)
    if counts_per_rev is None:
        raise ParameterError("method='encoder' needs counts_per_rev", hint=hint)


def velocity(angle, fs=None, method="central", *, cutoff="auto", counts_per_rev=None,
             filter_order=4, correct_cutoff=False, cutoff_method="residual", window=None,
             polyorder=None, channel="") -> VelocityEstimate:
    """Velocity of an angle channel: differentiate, low-pass, and bound the quantisation error.

    The thesis's procedure (differentiate the encoder displacement, then a fourth-order
    Butterworth) with the cutoff chosen by a stated criterion instead of by eye.

    Parameters
    ----------
    angle : Recording or array_like, shape (n,)
        Shaft angle [rad], or a :class:`~vibelab.recording.Recording` holding it.
    fs : float or str, optional
        Sample rate of an array (required) [Hz]; with a Recording, the angle channel's
        name (or give ``channel``).
    method : {"central", "savgol", "encoder"}
        Differentiator (:func:`differentiate`; ``"encoder"`` needs ``counts_per_rev``:
        the Kalman/RTS smoother of :func:`vibelab.kinematics.encoder_velocity`, the
        method for a count-quantised encoder angle; ``"central"`` for angles that are
        not quantised in counts or whose resolution is unknown).
    cutoff : "auto", float or None
        Zero-phase low-pass after differentiating: ``"auto"`` chooses it from the angle
        with :func:`select_cutoff` (``cutoff_method``), a number is used as given [Hz],
        None means no filter. With ``"encoder"``, ``"auto"`` means no low-pass: the
        smoother's bandwidth is already chosen by maximum likelihood.
    counts_per_rev : float, optional
        Encoder resolution; without it the bound is None (``nan`` in the arrays). With a
        Recording read through a rig, default the channel's resolution the rig gave
        (``meta["counts_per_rev"]``).
    filter_order, correct_cutoff
        Of the low-pass (:func:`butter_filter`); the thesis used order 4.
    cutoff_method : str
        ``method`` of :func:`select_cutoff` for ``cutoff="auto"``.
    window, polyorder : int, optional
        Savitzky-Golay parameters.
    channel : str
        The angle's name (kept in ``parameters["channel"]``); with a Recording, the
        channel taken (when ``fs`` does not name it).

    Returns
    -------
    VelocityEstimate
        ``values`` [rad/s]; ``bound`` the per-sample quantisation bound of the whole
        chain: in the interior :func:`velocity_error_bound` (for ``"encoder"`` its
        per-sample bound convolved with ``|h|`` of the low-pass); within
        ``parameters["edge_samples"]`` of the ends, where the stencils are one-sided and
        the filter starts from its padded initial state, ``(q/2) sum_k |A_ik|`` of the
        chain's operator rows (``sum_k |F_ik| b_k`` for ``"encoder"``), computed from
        its response to impulses -- the first samples can err several times the
        interior figure. When that end region is longer than 1500 samples (a cutoff
        below about fs / 250 for order 4) it is not computed and ``bound`` is nan
        there. ``parameters`` has ``channel``, ``method``, ``cutoff_hz`` (None when not filtered),
        ``cutoff_selection`` (the evidence, or None) and ``edge_samples``.

    References
    ----------
    .. [1] J. Cloutier, MSc thesis, University of Guelph, 2014, sections 4.2.1, 5.1.3.
    """
    if counts_per_rev is None and _is_recording(angle):
        name = fs if isinstance(fs, str) else channel
        counts_per_rev = (dict(angle.meta).get("counts_per_rev") or {}).get(name)
    angle, fs, channel, _ = _channel_input(angle, fs, channel, name="angle")
    fs = _check_fs(fs)
    theta = _check_array(angle, "angle")
    if theta.ndim != 1:
        raise ParameterError(f"angle must be 1-D, got shape {theta.shape}")
    selection = None
    if method == "encoder" and isinstance(cutoff, str) and cutoff == "auto":
        # the smoother chooses its own bandwidth (maximum likelihood): no low-pass after
        _check_encoder_options(counts_per_rev, window, polyorder,
                               "give the encoder's counts per revolution (or a rig that has it)")
        est = encoder_velocity(theta, fs, counts_per_rev)
        return VelocityEstimate(
            est.values, est.bound, est.window, est.truncation, fs, float(counts_per_rev), 1,
            {"channel": channel, "method": method, "cutoff_hz": None,
             "filter_order": filter_order,
             "correct_cutoff": correct_cutoff, "cutoff_selection": None,
             "edge_samples": est.parameters["edge_samples"], "smoother": dict(est.parameters)},
        )
    if isinstance(cutoff, str):
        if cutoff != "auto":
            raise ParameterError(
                f"cutoff must be 'auto', a frequency in Hz or None, got {cutoff!r}"
            )
        selection = select_cutoff(theta, fs, cutoff_method, order=filter_order,
                                  counts_per_rev=counts_per_rev, correct_cutoff=correct_cutoff)
        fc = selection.cutoff_hz
    else:
        fc = None if cutoff is None else float(cutoff)
    n = theta.size
    if method == "encoder":
        _check_encoder_options(counts_per_rev, window, polyorder,
                               "give the encoder's counts per revolution (or a rig that has it)")
        est = encoder_velocity(theta, fs, counts_per_rev)
        values, bound, win = est.values, est.bound, est.window  # read-only views
        truncation = est.truncation
        edge = int(est.parameters["edge_samples"])
    else:
        values = _differentiate(theta, fs, method, window=window, polyorder=polyorder)
        width = 3 if method == "central" else (21 if window is None else int(window))
        edge = width // 2 + (0 if fc is None else _decay_samples(fs, fc, filter_order)
                             + padlen_for(butter_sos(fs, fc, "lowpass", filter_order)))
        # constant along the record: broadcast (zero-stride) arrays, no memory
        win = np.broadcast_to(np.int64(width), (n,))
        truncation = np.broadcast_to(np.float64(np.nan), (n,))
        bound = truncation
        if counts_per_rev is not None:
            bound = np.empty(n)
            bound[:] = velocity_error_bound(counts_per_rev, fs, method, window=window,
                                            polyorder=polyorder, cutoff=fc,
                                            filter_order=filter_order,
                                            correct_cutoff=correct_cutoff)

            # near the ends the stencils are one-sided and the filter starts from its
            # padded initial state: the rows of the chain's operator, not the interior
            # kernel, give the bound there
            def chain(imp):
                d = np.ascontiguousarray(_differentiate(imp, fs, method, window=window,
                                                       polyorder=polyorder, axis=1))
                if fc is None:
                    return d
                return butter_filter(d, fs, fc, order=filter_order, axis=1,
                                     correct_cutoff=correct_cutoff, overwrite_x=True)

            _set_edges(bound, chain, edge, math.pi / float(counts_per_rev))
    if fc is not None:
        # the derivative is this function's own array (not the encoder estimate's
        # read-only one): filter it in place
        values = butter_filter(values, fs, fc, order=filter_order, correct_cutoff=correct_cutoff,
                               overwrite_x=method != "encoder")
        if method == "encoder":
            sos = butter_sos(fs, fc, "lowpass", filter_order, correct_cutoff=correct_cutoff)
            half = int(max(64, 40 * fs / fc)) + padlen_for(sos)
            imp = np.zeros(2 * half + 1)
            imp[half] = 1.0
            habs = np.abs(butter_filter(imp, fs, fc, order=filter_order,
                                        correct_cutoff=correct_cutoff))
            # |sum h_k e_(i-k)| <= sum |h_k| b_(i-k): the bound convolved with |h|
            b_enc = bound
            bound = _sig.fftconvolve(np.pad(bound, half, mode="edge"), habs, mode="valid")
            # near the ends the filter's rows are not |h|: sum_k |F_ik| b_k there
            span = _decay_samples(fs, fc, filter_order) + padlen_for(sos)
            _set_edges(bound, lambda imp: butter_filter(imp, fs, fc, order=filter_order,
                                                        axis=1, correct_cutoff=correct_cutoff,
                                                        overwrite_x=True),
                       span, 1.0, weights=b_enc)
            edge += span
    return VelocityEstimate(
        values, bound, win, truncation, fs,
        float("nan") if counts_per_rev is None else float(counts_per_rev), 1,
        {"channel": channel, "method": method, "cutoff_hz": fc, "filter_order": filter_order,
         "correct_cutoff": correct_cutoff, "cutoff_selection": selection,
         "edge_samples": edge},
    )


def differentiate(x, fs, method="central", order=1, *, window=None, polyorder=None, axis=0,
                  counts_per_rev=None, overwrite_x=False, **encoder_options):
    """First or second time derivative, with the encoder smoother as a third method.

    Parameters
    ----------
    x : array_like
        Samples along ``axis``, finite (e.g. an angle [rad]).
    fs : float
        Sample rate. [Hz]
    method : {"central", "savgol", "encoder"}
        ``"central"`` and ``"savgol"``: :func:`vibelab.signal.differentiate`.
        ``"encoder"``: the Kalman/RTS smoother of :func:`encoder_velocity` (needs
        ``counts_per_rev``; 1-D only).
    order : {1, 2}
        Derivative order.
    window, polyorder : int, optional
        Savitzky-Golay window length (samples) and polynomial order (``"savgol"``).
    axis : int
        Time axis.
    counts_per_rev : float, optional
        Encoder resolution for ``"encoder"``.
    overwrite_x : bool
        As :func:`vibelab.signal.differentiate` (``"central"``, ``order=1`` only).
    **encoder_options
        Passed to :func:`encoder_velocity`.

    Returns
    -------
    ndarray
        Derivative in [unit of x / s^order], same shape.
    """
    if method != "encoder":
        if method not in _METHODS:
            raise ParameterError(f"method must be one of {list(_METHODS)}, got {method!r}")
        return _differentiate(x, fs, method, order, window=window, polyorder=polyorder,
                              axis=axis, overwrite_x=overwrite_x)
    fs = _check_fs(fs)
    arr = _check_array(x)
    _check_axis(arr, axis)
    if order not in (1, 2):
        raise ParameterError(f"order must be 1 or 2, got {order!r}")
    if arr.ndim != 1:
        raise ParameterError("method='encoder' works on one channel (1-D x)")
    _check_encoder_options(counts_per_rev, window, polyorder,
                           "e.g. counts_per_rev=2400 for a 600 PPR encoder decoded X4")
    return encoder_velocity(arr, fs, counts_per_rev, order=order, **encoder_options).values
