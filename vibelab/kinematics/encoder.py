"""Encoder counts -> velocity: a fixed-interval Kalman (RTS) smoother with a deterministic bound.

:func:`encoder_velocity` and its gains (:func:`smoother_gains`); see
:mod:`vibelab.kinematics` for the model.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from numba import njit

from .._display import Summarised, Summary
from .._validation import check_array as _check_array
from .._validation import check_fs as _check_fs
from ..errors import ParameterError

__all__ = ["encoder_velocity", "smoother_gains", "VelocityEstimate"]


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


@njit(cache=True, inline="always")
def _transposed_times(m, v):  # pragma: no cover - compiled
    """``m.T @ v`` for a square ``m``, each element summed over ``b`` in index order."""
    d = v.size
    out = np.zeros(d)
    for a in range(d):
        acc = 0.0
        for b in range(d):
            acc += m[b, a] * v[b]
        out[a] = acc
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
        mu[j - lo] += _transposed_times(icf, lam)
        lam = _transposed_times(c, lam)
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
        gx = _transposed_times(af, g)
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


@dataclass(frozen=True, eq=False, repr=False)
class VelocityEstimate(Summarised):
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
        from ..plot.velocity import velocity_plot

        return velocity_plot(self, ax=ax)
