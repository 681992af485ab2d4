"""Encoder counts -> angle -> velocity: a fixed-interval Kalman (RTS) smoother for encoders.

:func:`encoder_velocity` estimates the velocity (and acceleration) of a quantised
encoder angle with a constant-acceleration state model driven by white jerk, whose
measurement noise is the count resolution ``q^2 / 12`` and whose jerk intensity is
chosen by maximum likelihood from the record itself; the Rauch-Tung-Striebel
backward pass makes it zero-phase. Every estimate comes with a deterministic bound:
the estimator is linear in the measured angle and exact on quadratics, so its error
is at most ``q sum_j |A_ij|`` (quantisation, on the edge-interpolated angle) plus
``D sum_j |A_ij| |t_j - t_i|^d / d!`` (the Taylor remainder for a motion whose d-th
derivative is at most ``D``, the model exact on polynomials of degree ``d - 1``), with
``A`` the estimator's operator.

When to use which velocity method (:func:`velocity`): ``"encoder"``
for a quantised encoder angle whose counts per revolution are known (its noise model
is the quantisation); ``"central"`` with ``cutoff="auto"`` (the thesis's differentiate
and Butterworth) for angles that are not count-quantised (a resolver, a simulated
angle) or whose resolution is unknown; ``"savgol"`` for a polynomial fit of a chosen
window.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from numba import njit
from scipy import signal as _sig
from scipy.special import expit as _expit

from ._display import Summary
from ._validation import channel_input as _channel_input
from ._validation import check_array as _check_array
from ._validation import check_axis as _check_axis
from ._validation import check_fs as _check_fs
from ._validation import check_window as _check_window
from ._validation import is_recording as _is_recording
from .errors import ParameterError
from .signal import (
    butter_filter,
    butter_sos,
    cutoff_correction,
    padlen_for,
)
from .signal import differentiate as _differentiate
from .spectral import welch_psd

__all__ = [
    "select_cutoff",
    "CutoffSelection",
    "differentiate",
    "encoder_velocity",
    "smoother_gains",
    "VelocityEstimate",
    "velocity_error_bound",
    "velocity",
]

#: Differentiators: the two linear ones of :func:`vibelab.signal.differentiate` and the
#: encoder smoother (:func:`encoder_velocity`).
_METHODS = ("central", "savgol", "encoder")


# --------------------------------------------------------------------------- kernels
@njit(cache=True, inline="always")
def _filter_step(f, k, x, p, zi):  # pragma: no cover - compiled
    """One steady-state Kalman step in place: predict ``p = F x`` (``F`` upper
    triangular), update ``x = p + k (z_i - p[0])``; returns the innovation."""
    d = x.size
    for a in range(d):
        acc = 0.0
        for b in range(a, d):
            acc += f[a, b] * x[b]
        p[a] = acc
    e = zi - p[0]
    for a in range(d):
        x[a] = p[a] + k[a] * e
    return e


@njit(cache=True)
def _forward(z, x0, f, k, out, store=True):  # pragma: no cover - compiled
    """Steady-state Kalman filter (state dimension d); filtered states into ``out``
    when ``store`` (``out`` may then be empty: the likelihood alone needs no states).

    Returns the sum of squared innovations (for the likelihood).
    """
    d = x0.size
    x = x0.copy()
    p = np.empty(d)
    ss = 0.0
    for i in range(z.size):
        e = _filter_step(f, k, x, p, z[i])
        ss += e * e
        if store:
            for a in range(d):
                out[i, a] = x[a]
    return ss


def _innovations(z, x0, f, k):
    """Sum of squared innovations of the steady-state filter, without storing states."""
    return _forward(z, x0, f, k, np.empty((0, x0.size)), False)


@njit(cache=True)
def _backward(xs, f, c):  # pragma: no cover - compiled
    """Steady-state RTS pass in place: row i becomes x_s[i] = x_f[i] + C (x_s[i+1] - F x_f[i])."""
    n, d = xs.shape
    dlt = np.empty(d)
    for i in range(n - 2, -1, -1):
        for a in range(d):
            acc = 0.0
            for b in range(a, d):
                acc += f[a, b] * xs[i, b]
            dlt[a] = xs[i + 1, a] - acc
        for a in range(d):
            acc = 0.0
            for b in range(d):
                acc += c[a, b] * dlt[b]
            xs[i, a] += acc


@njit(cache=True)
def _smooth_blocks(z, x0, f, k, c, col, block, out):  # pragma: no cover - compiled
    """Filter forward, smooth backward, keep only state ``col``: ``out[i] = x_s[i, col]``.

    The forward pass keeps its state only at block starts (checkpoints); the backward
    pass recomputes each block's filtered states from its checkpoint, so memory is
    ``out`` plus one block, not the ``(n, d)`` state history.
    """
    n = z.size
    d = x0.size
    nb = (n + block - 1) // block
    ck = np.empty((nb, d))
    x = x0.copy()
    p = np.empty(d)
    for i in range(n):
        if i % block == 0:
            for a in range(d):
                ck[i // block, a] = x[a]
        _filter_step(f, k, x, p, z[i])
    buf = np.empty((block, d))
    xs = np.empty(d)
    dlt = np.empty(d)
    for bi in range(nb - 1, -1, -1):
        lo = bi * block
        hi = min(n, lo + block)
        for a in range(d):
            x[a] = ck[bi, a]
        for i in range(lo, hi):
            _filter_step(f, k, x, p, z[i])
            for a in range(d):
                buf[i - lo, a] = x[a]
        for i in range(hi - 1, lo - 1, -1):
            if i == n - 1:
                for a in range(d):
                    xs[a] = buf[i - lo, a]
            else:
                for a in range(d):
                    acc = 0.0
                    for b in range(a, d):
                        acc += f[a, b] * buf[i - lo, b]
                    dlt[a] = xs[a] - acc
                for a in range(d):
                    acc = 0.0
                    for b in range(d):
                        acc += c[a, b] * dlt[b]
                    xs[a] = buf[i - lo, a] + acc
            out[i] = xs[col]


@njit(cache=True)
def _edges(theta, offset, q, out):  # pragma: no cover - compiled
    """``out`` = the edge-interpolated angle of ``theta - offset`` (see
    :func:`_edge_interpolated`), in one pass and no other array."""
    n = theta.size
    prev = np.floor((theta[0] - offset) / q + 0.5)
    first = (prev + 0.5) * q  # before the first change: the centre of the first count
    last_i = -1
    last_v = 0.0
    for i in range(1, n):
        c = np.floor((theta[i] - offset) / q + 0.5)
        dc = c - prev
        if dc != 0.0:
            # a slow crossing (the last edge four or more samples back): the boundary;
            # faster: the count's centre (the plain angle, whose error is near white)
            slow = abs(dc) == 1.0 and (last_i < 0 or i - last_i >= 4)
            v = max(c, prev) * q if slow else (c + 0.5) * q
            if last_i < 0:
                for j in range(0, i):
                    out[j] = first
            else:
                span = i - last_i
                for j in range(last_i, i):
                    out[j] = last_v + (v - last_v) * (j - last_i) / span
            last_i = i
            last_v = v
        prev = c
    if last_i < 0:
        for j in range(n):
            out[j] = first
    else:
        out[last_i] = last_v
        for j in range(last_i + 1, n):  # after the last change: the last count's centre
            out[j] = (prev + 0.5) * q


def _edge_interpolated(theta, q):
    """The encoder angle (less its first sample) with its staircase replaced by the
    count edges it crossed.

    Where the count changes by one between samples, four or more samples after the last
    change, the true angle crossed the boundary between the two counts then: that
    boundary is taken as the angle there (error at most the motion over one sample).
    Where the count changes sooner, the angle at the change is the count's centre.
    Between changes the angle is interpolated linearly; before the first and after the
    last it is the count's centre. The true angle stays within the count interval the
    neighbouring changes bound, so it lies within one count ``q`` of the result.
    """
    out = np.empty(theta.size)
    _edges(theta, float(theta[0]), q, out)
    return out


@njit(cache=True)
def _adjoint_row(i, n, lo, hi, pinit, f, k, c, col, w):  # pragma: no cover - compiled
    """Row i of the smoother's operator (d output_i / d z_j) for j in [lo, hi), by the
    adjoint of the two recursions; weights beyond [lo, hi) are taken as zero."""
    d = k.size
    m = pinit.shape[1]
    # filter x_f[j] = Af x_f[j-1] + K z[j], Af = (I - K H) F; smoother
    # x_s[j] = (I - C F) x_f[j] + C x_s[j+1], x_s[n-1] = x_f[n-1]
    af = f.copy()
    for b in range(d):
        for a in range(d):
            af[a, b] = f[a, b] - k[a] * f[0, b]
    icf = np.eye(d) - c @ f
    mu = np.zeros((hi - lo, d))
    lam = np.zeros(d)
    lam[col] = 1.0
    for j in range(i, hi):
        if j == n - 1:
            for a in range(d):
                mu[j - lo, a] += lam[a]
            break
        for a in range(d):
            acc = 0.0
            for b in range(d):
                acc += icf[b, a] * lam[b]
            mu[j - lo, a] += acc
        new = np.zeros(d)
        for a in range(d):
            acc = 0.0
            for b in range(d):
                acc += c[b, a] * lam[b]
            new[a] = acc
        lam = new
    g = np.zeros(d)
    for j in range(hi - 1, lo - 1, -1):
        new = np.zeros(d)
        for a in range(d):
            acc = mu[j - lo, a]
            for b in range(d):
                acc += af[b, a] * g[b]
            new[a] = acc
        g = new
        acc = 0.0
        for a in range(d):
            acc += k[a] * g[a]
        w[j - lo] = acc
    if lo == 0:  # the start state x0 = pinit z[:m] enters through x_f[0] = Af x0 + K z0
        gx = np.zeros(d)
        for a in range(d):
            acc = 0.0
            for b in range(d):
                acc += af[b, a] * g[b]
            gx[a] = acc
        for j in range(min(m, hi)):
            acc = 0.0
            for a in range(d):
                acc += pinit[a, j] * gx[a]
            w[j] += acc


# --------------------------------------------------------------------------- model
def _model(dt, jerk_psd, d=3):
    """F and Q of a d-state chain of integrators driven by white noise of intensity
    ``jerk_psd`` in its d-th derivative (d = 3: white jerk, constant acceleration)."""
    f = np.zeros((d, d))
    for i in range(d):
        for j in range(i, d):
            f[i, j] = dt ** (j - i) / math.factorial(j - i)
    q = np.empty((d, d))
    for i in range(d):
        for j in range(d):
            e = 2 * d - 1 - i - j
            q[i, j] = jerk_psd * dt**e / (e * math.factorial(d - 1 - i)
                                          * math.factorial(d - 1 - j))
    return f, q


def smoother_gains(fs, r, jerk_psd, d=3):
    """Steady-state gains of the Kalman filter and RTS smoother of a d-state model.

    Parameters
    ----------
    fs : float
        Sample rate. [Hz]
    r : float
        Measurement noise variance (``q^2 / 12`` for an encoder of quantum ``q``). [rad^2]
    jerk_psd : float
        Intensity of the white noise driving the last state: jerk for ``d = 3``
        [rad^2/s^5], snap for ``d = 4`` [rad^2/s^7].
    d : {3, 4}
        States: angle, velocity, acceleration (and jerk).

    Returns
    -------
    dict
        ``F``, ``K`` (filter gain), ``C`` (smoother gain), ``P`` (prior covariance),
        ``S`` (innovation variance) and ``Ps`` (smoothed covariance; ``Ps[1, 1]`` the
        velocity variance the model predicts).

    Notes
    -----
    ``P`` solves the discrete algebraic Riccati equation of ``x_{k+1} = F x_k + w``,
    ``z_k = H x_k + v`` (``H = [1 0 ...]``, ``cov w = Q`` of the white-noise-driven
    chain of integrators, ``cov v = r``); ``K = P H^T / S``, ``S = H P H^T + r``, the
    filtered covariance ``Pf = (I - K H) P``, the smoother gain ``C = Pf F^T P^-1`` and
    ``Ps = Pf + C (Ps - P) C^T`` (Rauch, Tung and Striebel 1965; Bar-Shalom et al.
    2001, sec. 6.2 and 8.6).
    """
    import warnings

    from scipy.linalg import LinAlgWarning, solve_discrete_are, solve_discrete_lyapunov

    dt = 1.0 / fs
    f, q = _model(dt, jerk_psd, d)
    h = np.zeros((1, d))
    h[0, 0] = 1.0
    with warnings.catch_warnings():
        # Q spans many decades (T^5 .. T): the solvers' conditioning warning is expected
        warnings.simplefilter("ignore", LinAlgWarning)
        p = solve_discrete_are(f.T, h.T, q, np.array([[r]]))
        s = float(p[0, 0] + r)
        k = p[:, 0] / s
        pf = p - np.outer(k, p[0, :])
        c = np.linalg.solve(p.T, (pf @ f.T).T).T  # Pf F^T P^-1 (P symmetric)
        ps = solve_discrete_lyapunov(c, pf - c @ p @ c.T)
    return {"F": f, "K": k, "C": c, "P": p, "S": s, "Ps": ps}


def _start_map(fs, m, d):
    """Matrix (d x m) taking the first m samples to the start state: the least-squares
    polynomial of degree d - 1 and its derivatives at t = 0."""
    t = np.arange(m) / fs
    v = np.vander(t, d, increasing=True)  # columns 1, t, t^2 ...
    coef = np.linalg.pinv(v)  # d x m: polynomial coefficients
    fact = np.array([math.factorial(i) for i in range(d)], dtype=np.float64)
    return np.ascontiguousarray(coef * fact[:, None])


def _run(z, g, pinit, out):
    x0 = pinit @ z[: pinit.shape[1]]
    _forward(z, x0, g["F"], g["K"], out)
    _backward(out, g["F"], g["C"])
    return out


def _neg_loglik(log_q, z, fs, r, pinit, skip, d):
    g = smoother_gains(fs, r, 10.0**log_q, d)
    x0 = pinit @ z[: pinit.shape[1]]
    # the likelihood over the samples after the start-up (the steady-state gains hold)
    ss = _innovations(z, x0, g["F"], g["K"])
    if skip:
        ss -= _innovations(z[:skip], x0, g["F"], g["K"])
    n = z.size - skip
    return 0.5 * (ss / g["S"] + n * math.log(g["S"]))


def _memory(g, tol=1e-6):
    """Samples after which the smoother's velocity weights fall below tol of their peak."""
    d = g["K"].size
    n = 64
    while True:
        imp = np.zeros(2 * n + 1)
        imp[n] = 1.0
        out = np.empty((imp.size, d))
        _forward(imp, np.zeros(d), g["F"], g["K"], out)
        _backward(out, g["F"], g["C"])
        w = np.abs(out[:, 1])
        if (w[0] < tol * w.max() and w[-1] < tol * w.max()) or n > 2**20:
            above = np.flatnonzero(w >= tol * w.max())
            return int(max(n - above[0], above[-1] - n)) + 1, float(w.max())
        n *= 2


def encoder_velocity(angle, fs, counts_per_rev, *, order=1, jerk_psd=None,
                     jerk_bound=None):
    """Velocity (or acceleration) of a quantised encoder angle by a Kalman/RTS smoother.

    Parameters
    ----------
    angle : array_like, shape (n,)
        Encoder angle, quantised in steps ``q = 2 pi / counts_per_rev``. [rad]
    fs : float
        Sample rate. [Hz]
    counts_per_rev : float
        Encoder counts per revolution (2400 for a 600 PPR encoder decoded X4).
    order : {1, 2}
        1: velocity [rad/s]; 2: acceleration [rad/s^2].
    jerk_psd : float, optional
        White-jerk intensity of a constant-acceleration model [rad^2/s^5]. Default: the
        model (constant acceleration driven by white jerk, or constant jerk driven by
        white snap) and its intensity of largest likelihood for the record (the
        innovations' Gaussian likelihood, bounded scalar search over 22 decades; the
        first 0.1 s, the start-up, left out).
    jerk_bound : float, optional
        Largest d-th derivative of the motion (jerk [rad/s^3] for the 3-state model,
        snap [rad/s^4] for the 4-state one), for the model-error part of the bound;
        default twice the pilot's (the smoothed estimate's).

    Returns
    -------
    VelocityEstimate
        ``values`` the smoothed state's column (its own array, read-only);
        ``bound`` the worst-case quantisation error ``q sum_j |A_ij|`` per sample
        (the interior's steady-state figure, the exact operator rows within
        ``parameters["edge_samples"]`` of the ends); ``truncation`` the model-error
        bound ``D sum_j |A_ij| |t_j - t_i|^d / d!`` for a d-th derivative up to ``D``
        (``jerk_bound``, default twice the pilot's largest slope of its last state over
        a quarter of the smoother's memory). ``|error| <= bound + truncation`` at every
        sample when ``D`` holds.
        ``parameters`` hold ``jerk_psd``, ``model_std`` (the model's velocity standard
        deviation, from the smoothed covariance) and ``bandwidth_hz`` (where the
        smoother's velocity gain falls to half of the ideal differentiator's).

    Notes
    -----
    State ``x = (theta, omega, alpha)``, ``x_{k+1} = F x_k + w_k`` with
    ``F = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]]`` and white jerk of intensity ``s_j``:
    ``cov w = s_j [[T^5/20, T^4/8, T^3/6], [T^4/8, T^3/3, T^2/2], [T^3/6, T^2/2, T]]``;
    measurement ``z_k = theta_k + v_k`` with ``var v = q^2 / 12`` (the uniform
    quantisation error of an encoder, Widrow and Kollar 2008, ch. 4). With steady-state
    gains (:func:`smoother_gains`) the forward Kalman filter and the backward RTS pass are
    two fixed linear recursions (numba kernels, O(n); the forward pass keeps
    checkpoints every 4096 samples and the backward pass recomputes a block at a time,
    so memory is the output, the bound and the edge-interpolated angle: 3 x the input).
    Where the counts change more slowly than every 4 samples (mean), the angle is
    first edge-interpolated (:func:`_edge_interpolated`); either reading is within one
    count ``q`` of the truth, so the quantisation bound is ``q sum |A_ij|``. The start state
    is a least-squares polynomial of degree ``d - 1`` through the first 0.2 s, so the
    estimator stays linear in ``z`` and exact on polynomials of that degree; the
    model-error bound follows from Taylor's theorem with remainder
    ``x^(d) (t - t_i)^d / d!``. A constant-jerk model (white snap, ``d = 4``) is tried
    next to the constant-acceleration one and the likelier kept.

    References
    ----------
    .. [1] H. E. Rauch, F. Tung and C. T. Striebel, "Maximum likelihood estimates of
       linear dynamic systems", AIAA J. 3(8), 1445-1450, 1965.
    .. [2] Y. Bar-Shalom, X. R. Li and T. Kirubarajan, *Estimation with Applications to
       Tracking and Navigation*, Wiley 2001, sec. 6.2 (white-jerk model), 8.6.
    .. [3] B. Widrow and I. Kollar, *Quantization Noise*, Cambridge 2008, ch. 4.
    """
    fs = _check_fs(fs)
    theta = _check_array(angle, "angle")
    if theta.ndim != 1:
        raise ParameterError(f"angle must be 1-D, got shape {theta.shape}")
    if isinstance(counts_per_rev, bool) or not (isinstance(counts_per_rev, int | float)
                                               and counts_per_rev > 0):
        raise ParameterError(f"counts_per_rev must be > 0, got {counts_per_rev!r}",
                             hint="e.g. 2400 for a 600 PPR encoder decoded X4")
    if order not in (1, 2):
        raise ParameterError(f"order must be 1 or 2, got {order!r}")
    n = theta.size
    if n < 16:
        raise ParameterError(f"angle has {n} samples; the encoder smoother needs at least 16")
    q = 2.0 * math.pi / float(counts_per_rev)
    r = q * q / 12.0
    m_start = int(min(n, max(16, fs / 50)))  # 20 ms: the start state of the first samples
    skip = min(n // 4, int(fs / 10))
    if jerk_psd is not None and not (isinstance(jerk_psd, int | float) and jerk_psd > 0
                                     and math.isfinite(jerk_psd)):
        raise ParameterError(f"jerk_psd must be a positive number, got {jerk_psd!r}")
    # the reading of the angle: the plain count staircase where counts change within
    # 4 samples of each other on average (its error is close to white, q^2 / 12), the
    # edge-interpolated angle when they change more slowly (a staircase of long steps
    # is no white noise: a smoother fitted to it would follow the steps); counted in
    # blocks, so no n-sized temporary
    block = 1 << 18
    changes = sum(int(np.count_nonzero(np.diff(theta[i:i + block + 1])))
                  for i in range(0, n - 1, block))
    slow = changes < 2 or (n - 1) / changes >= 4.0
    reading = "edges" if slow else "plain"
    z = _edge_interpolated(theta, q) if slow else np.ascontiguousarray(theta - theta[0])
    best = None
    for d in (3, 4):  # white jerk (constant acceleration), white snap (constant jerk)
        pinit = _start_map(fs, m_start, d)
        if jerk_psd is None:
            from scipy.optimize import minimize_scalar

            res = minimize_scalar(_neg_loglik, bounds=(-6.0, 16.0), method="bounded",
                                  args=(z, fs, r, pinit, skip, d), options={"xatol": 0.02})
            cand = (float(res.fun), d, 10.0 ** float(res.x), pinit)
        elif d == 4:
            break
        else:
            cand = (0.0, d, float(jerk_psd), pinit)
        if best is None or cand[0] < best[0]:
            best = cand
    _, d, jerk_psd, pinit = best
    g = smoother_gains(fs, r, jerk_psd, d)
    col = order  # 1: velocity, 2: acceleration
    x0 = pinit @ z[: pinit.shape[1]]
    block = 4096
    if jerk_bound is None:
        # the model's last derivative (jerk for 3 states, snap for 4): twice the pilot's
        top = np.empty(n)
        _smooth_blocks(z, x0, g["F"], g["K"], g["C"], d - 1, block, top)
        # slopes over a quarter of the smoother's memory (the differenced estimate is
        # noisy sample to sample), doubled, in blocks (no n-sized temporary)
        w = max(1, min(n - 1, _memory(g)[0] // 4))
        jerk_bound = 2.0 * fs / w * max(
            float(np.max(np.abs(top[i + w:min(i + block, n - w) + w]
                                - top[i:min(i + block, n - w)])))
            for i in range(0, n - w, block))
        values = top  # reused: the column wanted is written over it
    else:
        values = np.empty(n)
    _smooth_blocks(z, x0, g["F"], g["K"], g["C"], col, block, values)
    del z
    values.flags.writeable = False
    memory, peak = _memory(g)
    memory = min(memory, n)
    bound, trunc = _bounds(g, fs, n, memory, pinit, q, float(jerk_bound), col, peak)
    return VelocityEstimate(
        values, bound, np.broadcast_to(np.int64(2 * memory + 1), (n,)), trunc, fs,
        float(counts_per_rev), order,
        {"method": "kalman-rts", "states": d, "jerk_psd": float(jerk_psd), "reading": reading,
         "model_std": float(math.sqrt(max(g["Ps"][col, col], 0.0))),
         "bandwidth_hz": _half_gain_frequency(g, fs), "jerk_bound": float(jerk_bound),
         "edge_samples": int(memory), "measurement_std": math.sqrt(r)},
    )


def _bounds(g, fs, n, memory, pinit, q, deriv_bound, col, peak, tol=1e-6, n_rows=48):
    """Per-sample quantisation bound and model-error bound of output col.

    Row ``i`` of the operator ``A`` (the weights of every measured sample in output
    ``i``) comes from the adjoint of the filter and smoother recursions over the
    ``3 memory`` samples around it; beyond, the weights are under ``tol`` of their peak
    and decay geometrically, which ``2 tol peak memory`` allows for. The interior rows
    are all the steady-state row; within ``memory`` of each end, rows are evaluated
    at ``n_rows`` geometrically spaced distances from the end, and each sample takes the
    larger of its two neighbouring evaluated rows (the rows change slowly and
    monotonically there). The model error of a smoother exact on polynomials of degree
    ``d - 1`` is at most ``D sum_j |A_ij| |t_j - t_i|^d / d!`` for ``|x^(d)| <= D``.
    """
    d = g["K"].size
    dt = 1.0 / fs
    span = 3 * memory
    fact = math.factorial(d)

    def row(i):
        lo, hi = max(0, i - span), min(n, i + span)
        w = np.zeros(hi - lo)
        _adjoint_row(i, n, lo, hi, pinit, g["F"], g["K"], g["C"], col, w)
        lag = np.abs(np.arange(lo, hi) - i) * dt
        aw = np.abs(w)
        return (q * (aw.sum() + 2 * tol * peak * memory),
                deriv_bound * float(np.sum(aw * lag**d)) / fact)

    mid_q, mid_t = row(n // 2)
    bound = np.full(n, mid_q)
    trunc = np.full(n, mid_t)
    edge = min(memory, n // 2)
    if edge > 0:
        dist = np.unique(np.concatenate(
            ([0], np.round(np.geomspace(1, edge, n_rows)).astype(int) - 1, [edge - 1])))
        for side in (0, 1):
            idx = dist if side == 0 else n - 1 - dist
            vals = np.array([row(int(i)) for i in idx])
            for out, col_vals in ((bound, vals[:, 0]), (trunc, vals[:, 1])):
                # each sample within `edge` of this end: the larger of its two neighbours
                upper = np.maximum(col_vals[:-1], col_vals[1:])
                for a_, b_, val in zip(dist[:-1], dist[1:], upper, strict=True):
                    sl = slice(a_, b_ + 1) if side == 0 else slice(n - 1 - b_, n - a_)
                    out[sl] = val
                out[idx] = col_vals
    bound.flags.writeable = False
    trunc.flags.writeable = False
    return bound, trunc


def _half_gain_frequency(g, fs):
    """Frequency where the smoother's velocity gain is half the ideal differentiator's. [Hz]"""
    m = 4096
    imp = np.zeros(2 * m + 1)
    imp[m] = 1.0
    d = g["K"].size
    out = np.empty((imp.size, d))
    _forward(imp, np.zeros(d), g["F"], g["K"], out)
    _backward(out, g["F"], g["C"])
    h = np.fft.rfft(np.roll(out[:, 1], -m))
    f = np.fft.rfftfreq(imp.size, 1.0 / fs)
    ratio = np.abs(h[1:]) / (2 * math.pi * f[1:])
    below = np.flatnonzero(ratio < 0.5)
    return float(f[1:][below[0]]) if below.size else float(fs / 2)


# --------------------------------------------------------------------------- cutoff choice
@dataclass(frozen=True, eq=False)
class CutoffSelection:
    """Chosen low-pass cutoff and the evidence for it.

    Attributes
    ----------
    cutoff_hz : float
        The chosen cutoff, to pass to :func:`butter_filter` with the same ``order``
        and ``correct_cutoff``. [Hz]
    method : str
        ``"residual"`` (Winter), ``"spectrum"`` (PSD meets the estimated noise floor)
        or ``"quantisation"`` (PSD meets the encoder's quantisation floor).
    cutoffs : ndarray
        Candidate cutoffs (residual method; empty otherwise). [Hz]
    residuals : ndarray
        RMS residual ``R(fc)`` at each candidate. [unit of x]
    noise_rms : float
        Estimated noise RMS: the intercept of the residual line, or
        ``sqrt(floor * fs / 2)`` for the spectrum methods. [unit of x]
    fit : tuple
        (slope [unit/Hz], intercept [unit]) of the line through the noise-only part.
    fit_range : tuple
        (low, high) frequencies the line was fitted over. [Hz]
    frequencies, psd : ndarray
        The Welch PSD used (spectrum methods; empty otherwise). [Hz], [unit^2/Hz]
    noise_floor : float
        PSD noise floor level (spectrum methods; nan otherwise). [unit^2/Hz]
    parameters : mapping
    """

    cutoff_hz: float
    method: str
    cutoffs: np.ndarray
    residuals: np.ndarray
    noise_rms: float
    fit: tuple
    fit_range: tuple
    frequencies: np.ndarray
    psd: np.ndarray
    noise_floor: float
    parameters: Mapping = field(default_factory=dict)

    def __post_init__(self):
        for name in ("cutoffs", "residuals", "frequencies", "psd"):
            arr = np.array(getattr(self, name), dtype=np.float64)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))

    def _summary(self) -> Summary:
        return Summary(f"CutoffSelection {self.cutoff_hz:.4g} Hz",
                       [("method", self.method), ("noise rms", self.noise_rms),
                        ("fit range [Hz]", "..".join(f"{v:.4g}" for v in self.fit_range)
                         if len(self.fit_range) == 2 else "-")])

    def __repr__(self) -> str:
        return self._summary().text()

    def _repr_html_(self) -> str:
        return self._summary().html()

    def to_frame(self):
        """The evidence curve: ``cutoff_hz``/``residual`` or ``frequency_hz``/``psd``."""
        import pandas as pd

        if self.method == "residual":
            df = pd.DataFrame({"cutoff_hz": self.cutoffs, "residual": self.residuals})
        else:
            df = pd.DataFrame({"frequency_hz": self.frequencies, "psd": self.psd})
        df.attrs.update(method=self.method, cutoff_hz=self.cutoff_hz, noise_rms=self.noise_rms,
                        parameters=dict(self.parameters))
        return df

    def plot(self, ax=None):
        """Why this cutoff: the residual curve with its noise line, or the PSD and its floor.

        Residual method: ``R(fc)`` against the candidate cutoffs [Hz], the fitted noise
        line, its intercept and fit range shaded; spectrum methods: the PSD on a log
        axis with the noise floor. A vertical line marks :attr:`cutoff_hz` in both.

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
        from .plot.velocity import cutoff_plot

        return cutoff_plot(self, ax=ax)


def _residual_power(arr, fs, max_bins):
    """One-sided power ``|X_k|^2`` of ``arr`` less its end-point line, and its frequencies.

    With ``max_bins`` and more bins than that, the power summed into ``max_bins`` uniform
    bands and each band's power-weighted centre frequency. Memory: the input plus one
    record-long real buffer, then the half-length complex spectrum; the bands are
    summed block by block, so no other record-long array is made.
    """
    n = arr.size
    r = np.arange(n, dtype=np.float64)  # the line through the end points, in place
    r *= arr[-1] - arr[0]
    r /= max(n - 1, 1)
    r += arr[0]
    np.subtract(arr, r, out=r)
    spec = np.fft.rfft(r)
    del r
    nf = spec.size
    df = 1.0 / (n * (1.0 / fs))  # numpy.fft.rfftfreq's bin spacing
    two_sided = (1, (n + 1) // 2)  # bins whose negative frequency is folded in
    if max_bins is None or nf <= max_bins:
        pw = np.abs(spec)
        pw *= pw
        pw[two_sided[0] : two_sided[1]] *= 2.0
        return pw, np.arange(nf) * df
    edges = np.linspace(0, nf, int(max_bins) + 1).astype(int)
    band_pw = np.empty(int(max_bins))
    band_f = np.empty(int(max_bins))
    per_block = max(1, int(max_bins) * 2**18 // nf)  # bands per block of about 2^18 bins
    for j0 in range(0, int(max_bins), per_block):
        j1 = min(j0 + per_block, int(max_bins))
        a, b = edges[j0], edges[j1]
        p = np.abs(spec[a:b])
        p *= p
        lo, hi = max(two_sided[0], a), min(two_sided[1], b)
        if lo < hi:
            p[lo - a : hi - a] *= 2.0
        starts = edges[j0:j1] - a
        band_pw[j0:j1] = np.add.reduceat(p, starts)
        p *= np.arange(a, b) * df
        band_f[j0:j1] = np.add.reduceat(p, starts)
    del spec
    # sum the power into max_bins uniform bands (centre frequency weighted by power):
    # the gain changes little across a band far narrower than the lowest candidate
    # cutoff, and the residual loop costs n_cutoffs x max_bins, not x n
    band_f /= np.maximum(band_pw, 1e-300)
    empty = band_pw <= 0
    band_f[empty] = (0.5 * (edges[:-1] + edges[1:] - 1) * df)[empty]
    return band_pw, band_f


def select_cutoff(x, fs, method="residual", *, order=4, cutoffs=None, fit_range=None,
                  counts_per_rev=None, nperseg=None, floor_factor=2.0,
                  floor_band=(0.6, 0.95), max_bins=2**16,
                  correct_cutoff=False) -> CutoffSelection:
    """Choose a low-pass cutoff for ``x`` by a stated criterion.

    Parameters
    ----------
    x : array_like, shape (n,)
        One channel (e.g. an encoder angle [rad] or a raw velocity [rad/s]).
    fs : float
        Sample rate. [Hz]
    method : {"residual", "spectrum", "quantisation"}
        ``"residual"``: Winter's residual analysis. ``"spectrum"``: the first frequency
        above the PSD maximum where the PSD falls to ``floor_factor`` x the noise floor,
        the floor being the median PSD in ``floor_band`` (fractions of Nyquist).
        ``"quantisation"``: the same crossing with the floor of uniform quantisation
        noise of an encoder, ``q^2 / (6 fs)``, ``q = 2 pi / counts_per_rev``.
    order : int
        Butterworth order of the zero-phase filter the cutoff is for (residual method).
    correct_cutoff : bool
        Whether that filter will be applied with ``correct_cutoff`` (:func:`butter_filter`);
        the residual curve is then that of the corrected filter (residual method).
    cutoffs : array_like, optional
        Candidate grid; default 200 points from ``fs/400`` to ``0.45 fs``, extended down
        to 4 cycles per record when the crossing lies below ``fs/400``. A crossing below
        the lowest candidate gives a warning and that candidate. [Hz]
    fit_range : (float, float), optional
        Band of the straight, noise-only part of ``R(fc)``; default the upper half of
        the grid. [Hz]
    counts_per_rev : float, optional
        Encoder counts per revolution (``"quantisation"``).
    nperseg : int, optional
        Welch segment (spectrum methods); default about n/8.
    floor_factor : float
        Crossing level above the floor for the spectrum methods (2 = 3 dB).
    floor_band : (float, float)
        Band of the floor estimate, fractions of Nyquist (``"spectrum"``).
    max_bins : int or None
        Residual method on long records: the FFT power is summed into this many uniform
        bands before the residual curve is evaluated (bands of ``fs / (2 max_bins)``,
        0.6 % of the lowest default candidate at 2^16); None: every bin.

    Returns
    -------
    CutoffSelection
        ``cutoff_hz`` and the evidence, with ``plot()``.

    Notes
    -----
    Residual analysis: ``R(fc) = sqrt(mean((x - x_fc)^2))`` for each candidate; a line
    fitted to ``R`` over the noise-only range is extrapolated to ``fc = 0``; its
    intercept ``a`` estimates the noise RMS, and the chosen cutoff is the lowest ``fc``
    with ``R(fc) <= a`` (Winter 2009, sec. 3.4.4). ``R`` is computed from one FFT via
    Parseval with the zero-phase gain ``|H|^4 = (1 + (tan(pi f/fs)/tan(pi fc/fs))^(2N))^-2``
    after removing the line through the end points (a lowpass passes it unchanged), which
    equals time-domain filtering apart from the edge transients. The linear part is
    a judgement (Winter 2009, sec. 3.4.4); Yu et al. (1999) found residual cutoffs low
    for second derivatives -- prefer a spectrum method there.

    Uniform quantisation with step ``q`` has variance ``q^2/12`` spread white over
    ``[0, fs/2]``: one-sided PSD ``q^2 / (6 fs)`` (Widrow & Kollar 2008, ch. 4); it
    holds when the shaft moves at least a few counts per sample.

    References
    ----------
    .. [1] D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed.,
       Wiley 2009, sec. 3.4.4.
    .. [2] B. Yu, D. Gabriel, L. Noble and K.-N. An, "Estimate of the optimum cutoff
       frequency for the Butterworth low-pass digital filter", J. Appl. Biomech. 15,
       318-329, 1999.
    .. [3] B. Widrow and I. Kollar, *Quantization Noise*, Cambridge University Press 2008.
    """
    fs = _check_fs(fs)
    arr = _check_array(x)
    if arr.ndim != 1:
        raise ParameterError(f"x must be 1-D (one channel), got shape {arr.shape}")
    n = arr.size
    if n < 16:
        raise ParameterError(f"x has {n} samples; cutoff selection needs at least 16")
    params = {"fs": fs, "order": order, "n": n, "max_bins": max_bins,
              "correct_cutoff": bool(correct_cutoff)}
    if method == "residual":
        grid = (np.linspace(fs / 400.0, 0.45 * fs, 200) if cutoffs is None
                else np.sort(np.asarray(cutoffs, dtype=np.float64)))
        if grid.size < 4 or not np.all((grid > 0) & (grid < fs / 2)):  # nan fails too
            raise ParameterError(
                "cutoffs must hold at least 4 frequencies inside (0, fs/2)",
                hint=f"fs/2 = {fs / 2:g} Hz",
            )
        pw, f = _residual_power(arr, fs, max_bins)
        banded = max_bins is not None and n // 2 + 1 > max_bins
        # 1 - |H|^2 of one candidate is r / (1 + r) = expit(ln r), ln r = 2N ln(t / t_d),
        # t = tan(pi f / fs): the tangents' logarithms once, not a tan and a power per
        # candidate
        with np.errstate(divide="ignore"):
            log_t = np.log(np.tan(np.pi * np.minimum(f, fs / 2 * (1 - 1e-12)) / fs))
        corr = cutoff_correction(order, 2) if correct_cutoff else 1.0
        work = np.empty_like(log_t)

        def residuals(cands):
            out = np.empty(cands.size)
            for i, fc in enumerate(cands):
                np.subtract(log_t, math.log(math.tan(math.pi * fc / fs) / corr), out=work)
                np.multiply(work, 2.0 * order, out=work)
                # far below the cutoff (1 - |H|^2)^2 would underflow to subnormal numbers,
                # 100x slower to compute with; e^-700 is zero next to any residual
                np.maximum(work, -350.0, out=work)
                _expit(work, out=work)
                np.multiply(work, work, out=work)
                np.multiply(work, pw, out=work)  # not np.dot: a threaded BLAS call, 20 ms busy
                out[i] = math.sqrt(float(work.sum()) / n**2)
            return out

        res = residuals(grid)
        if fit_range is None:
            fit_range = (grid[grid.size // 2], grid[-1])
        lo, hi = float(fit_range[0]), float(fit_range[1])
        sel = (grid >= lo) & (grid <= hi)
        if sel.sum() < 2:
            raise ParameterError(f"fit_range {fit_range} holds fewer than 2 candidate cutoffs")
        slope, icpt = np.polyfit(grid[sel], res[sel], 1)
        below = np.nonzero(res <= icpt)[0]
        # the default grid starts at fs/400; if R is already below the intercept there,
        # Winter's crossing lies lower: look down to 4 cycles per record (and 20 of the
        # bands the power was summed into) rather than report the grid's end as the answer
        lowest = max(4.0 * fs / n, 20.0 * fs / (2 * max_bins) if banded else 0.0)
        if cutoffs is None and below.size and below[0] == 0 and lowest < grid[0]:
            low = np.geomspace(lowest, grid[0], 41)[:-1]
            grid, res = np.concatenate([low, grid]), np.concatenate([residuals(low), res])
            below = np.nonzero(res <= icpt)[0]
        if below.size == 0:  # pragma: no cover - R is non-increasing, so the top passes
            warnings.warn(
                "residual never falls to the noise intercept; taking the highest candidate",
                stacklevel=2,
            )
            fc = float(grid[-1])
        elif below[0] == 0:
            warnings.warn(
                f"the residual is below the noise intercept already at the lowest candidate "
                f"cutoff {grid[0]:.4g} Hz: Winter's crossing is not inside the candidates "
                f"(all noise, or a record too short); taking {grid[0]:.4g} Hz",
                stacklevel=2,
            )
            fc = float(grid[0])
        else:
            j = below[0]
            # linear interpolation of the crossing between candidates j-1 and j
            r0, r1 = res[j - 1], res[j]
            fc = float(grid[j - 1] + (r0 - icpt) / (r0 - r1) * (grid[j] - grid[j - 1]))
        return CutoffSelection(fc, "residual", grid, res, float(icpt), (float(slope), float(icpt)),
                               (lo, hi), np.empty(0), np.empty(0), float("nan"), params)
    if method not in ("spectrum", "quantisation"):
        raise ParameterError(
            f"method must be 'residual', 'spectrum' or 'quantisation', got {method!r}"
        )
    spec = welch_psd(arr, fs, nperseg=nperseg, detrend="linear")
    f, p = spec.frequencies, spec.values
    if method == "quantisation":
        if counts_per_rev is None or not counts_per_rev > 0:
            raise ParameterError(
                "method='quantisation' needs counts_per_rev (encoder counts per revolution)",
                hint="e.g. counts_per_rev=2400 for a 600 PPR encoder decoded X4",
            )
        q = 2.0 * math.pi / float(counts_per_rev)
        floor = q**2 / (6.0 * fs)
        params["counts_per_rev"] = float(counts_per_rev)
    else:
        a, b = floor_band
        band = (f >= a * fs / 2) & (f <= b * fs / 2)
        if band.sum() < 3:
            raise ParameterError(f"floor_band {floor_band} holds fewer than 3 PSD bins")
        floor = float(np.median(p[band]))
    smooth = np.convolve(p, np.ones(5) / 5.0, mode="same")
    start = int(np.argmax(p[1:])) + 1
    hits = np.nonzero(smooth[start:] <= floor_factor * floor)[0]
    if hits.size == 0:
        warnings.warn("the PSD never reaches the noise floor; taking 0.45 fs", stacklevel=2)
        fc = 0.45 * fs
    else:
        fc = float(max(f[start + hits[0]], f[1]))
    params.update(nperseg=spec.parameters["nperseg"], floor_factor=floor_factor)
    return CutoffSelection(fc, method, np.empty(0), np.empty(0), math.sqrt(floor * fs / 2),
                           (0.0, math.sqrt(floor * fs / 2)), tuple(floor_band), f, p, floor,
                           params)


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


@dataclass(frozen=True, eq=False)
class VelocityEstimate:
    """Derivative of a quantised encoder angle, with its quantisation error bound.

    Attributes
    ----------
    values : ndarray
        Velocity [rad/s] (``order=1``) or acceleration [rad/s^2] (``order=2``).
    bound : ndarray
        Per-sample worst-case quantisation error ``(q/2) sum |h_i|``. [same unit]
    window : ndarray of int
        Window (samples) used at each sample.
    truncation : ndarray
        Estimated smoothing (model) error at each sample, ``|v''| T^2 / 10`` for the
        first derivative. [same unit]
    fs, counts_per_rev : float
    order : int
    parameters : mapping

    The arrays are held as read-only views of the arrays given, not copies (a record
    of 10^8 samples is 800 MB per array); a constant ``window`` or ``truncation`` may
    be a broadcast (zero-stride) array.
    """

    values: np.ndarray
    bound: np.ndarray
    window: np.ndarray
    truncation: np.ndarray
    fs: float
    counts_per_rev: float
    order: int
    parameters: Mapping = field(default_factory=dict)

    def __post_init__(self):
        for name in ("values", "bound", "window", "truncation"):
            arr = np.asarray(getattr(self, name))
            if arr.flags.writeable:  # a read-only view of the caller's array: no copy
                arr = arr.view()
                arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))

    @property
    def max_bound(self) -> float:
        """Largest per-sample quantisation bound; nan samples (no bound) skipped. [rad/s]"""
        if not np.any(np.isfinite(self.bound)):
            return float("nan")
        return float(np.nanmax(self.bound))

    @property
    def settled_bound(self) -> float:
        """Largest bound away from the ends. [rad/s or rad/s^2]

        Over the samples more than ``parameters["edge_samples"]`` from either end,
        where the one-sided end stencils and the filter's start-up no longer act (there
        the per-sample ``bound`` is larger); :attr:`max_bound` covers every sample.
        """
        e = int(self.parameters.get("edge_samples", 0))
        if self.bound.size <= 2 * e:
            return self.max_bound
        return float(np.max(self.bound[e : self.bound.size - e]))

    @property
    def time(self) -> np.ndarray:
        """Sample times from the first sample. [s]"""
        return np.arange(self.values.size) / self.fs

    def _summary(self) -> Summary:
        what = "velocity [rad/s]" if self.order == 1 else f"derivative {self.order}"
        v = self.values
        facts = [("samples", v.size), ("fs [Hz]", self.fs),
                 ("counts/rev", self.counts_per_rev), ("max bound", self.max_bound),
                 ("settled bound", self.settled_bound)]
        if v.size and np.all(np.isfinite(v)):
            facts.insert(1, ("range", f"{v.min():.4g}..{v.max():.4g}"))
        return Summary(f"VelocityEstimate ({what})", facts)

    def __repr__(self) -> str:
        return self._summary().text()

    def _repr_html_(self) -> str:
        return self._summary().html()

    def to_frame(self):
        """Columns ``value``, ``bound``, ``window``, ``truncation``, indexed by ``time_s``."""
        import pandas as pd

        return pd.DataFrame(
            {"value": self.values, "bound": self.bound, "window": self.window,
             "truncation": self.truncation},
            index=pd.Index(self.time, name="time_s"),
        )

    def plot(self, ax=None):
        """The estimate with its +/- bound band; returns the axes.

        :attr:`values` against :attr:`time` [s], with ``values +/- bound`` shaded;
        y in [rad/s] (``order=1``) or [rad/s^2] (``order=2``).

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
        from .plot.velocity import velocity_plot

        return velocity_plot(self, ax=ax)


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
