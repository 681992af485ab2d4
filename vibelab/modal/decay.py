"""Modes of a free decay (ring-down): damped complex exponentials fitted in the time domain.

A record that starts with a strike (the thesis's single-step test, an impact, a drive
stopped abruptly) and rings down is a *transient*: its spectrum's peaks are shaped by
the window and the record length as much as by the structure, and half-power bandwidth
is the wrong estimator there. This module

* :func:`is_free_decay` -- decides whether a record is a decaying transient (its RMS
  envelope falls from an early maximum by a stated margin);
* :func:`free_decay_modes` -- frequency, damping ratio, initial amplitude and a one-sigma
  uncertainty of each mode, by ESPRIT on the complex-demodulated band of each spectral
  peak, with the model order chosen from the Hankel singular values, refined by a
  variable-projection least-squares fit of damped exponentials, and cross-checked by
  the logarithmic decrement of the band envelope.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np
from scipy import signal as _sig

from .. import spectral as sp
from .._display import Summarised, Summary
from .._validation import channel_input, check_count, check_fs, check_signal
from ..errors import ParameterError

__all__ = ["DecayMode", "FreeDecay", "decay_envelope_db", "is_free_decay", "free_decay_modes",
           "free_decay_peaks"]


@dataclass(frozen=True)
class DecayMode:
    """One mode of a free decay.

    Attributes
    ----------
    frequency_hz : float
        Undamped natural frequency ``f_n = |s| / 2 pi``. [Hz]
    damping_ratio : float
        ``zeta = -Re(s) / |s|``. [1]
    amplitude : float
        Initial amplitude of the mode at the record's first sample (the ``A`` of
        ``A exp(-zeta w_n t) cos(w_d t + phi)``). [unit of the signal]
    frequency_std_hz, damping_std : float
        One-sigma uncertainties from the least-squares covariance: the noise's share.
        The band-pass adds a small bias of its own (up to about 2 % in ``zeta`` for a
        heavily damped mode next to strong light ones, 0.1 % in ``f``, measured on
        synthetic decays) that they do not include. [Hz], [1]
    damping_ratio_logdec : float or None
        Cross-check from the logarithmic decrement of the band envelope (None when the
        band holds more than one mode, whose beating makes the envelope no exponential). [1]
    snr_db : float
        Initial amplitude over the band's noise RMS. [dB]
    """

    frequency_hz: float
    damping_ratio: float
    amplitude: float
    frequency_std_hz: float
    damping_std: float
    damping_ratio_logdec: float | None
    snr_db: float


@dataclass(frozen=True, eq=False, repr=False)
class FreeDecay(Summarised):
    """Modes of a free decay, with what was refused and why."""

    modes: tuple  #: :class:`DecayMode`, ascending frequency
    refused: tuple  #: ``(frequency_hz, reason)`` of candidates that are not modes
    tones: tuple  #: ``(frequency_hz, amplitude, reason)`` of constant-amplitude lines
    spectrum: sp.Spectrum  #: boxcar amplitude spectrum of the decaying part
    peaks: sp.Peaks  #: its peaks, the candidates
    parameters: Mapping = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))

    def _summary(self) -> Summary:
        rows = [(m.frequency_hz, m.frequency_std_hz, m.damping_ratio, m.damping_std,
                 m.damping_ratio_logdec, m.amplitude, m.snr_db) for m in self.modes]
        return Summary(f"FreeDecay of {self.spectrum.channel or '(unnamed)'}",
                       [("modes", len(self.modes)), ("tones", len(self.tones)),
                        ("refused", len(self.refused))],
                       ("frequency [Hz]", "std [Hz]", "damping ratio", "std",
                        "log decrement", f"amplitude [{self.spectrum.unit or '1'}]",
                        "SNR [dB]"), rows)


# --------------------------------------------------------------------------- detection
def decay_envelope_db(x, fs, n_blocks: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """RMS level of ``x`` (mean removed) in ``n_blocks`` equal blocks.

    Parameters
    ----------
    x : array_like, shape (n,)
        The record, e.g. an accelerometer channel; its mean is removed. [unit]
    fs : float
        Sample rate, for the block times. [Hz]
    n_blocks : int
        Number of blocks, at least 4; fewer are taken when a block would hold fewer
        than 8 samples (at most ``n // 8`` blocks), so ``x`` needs 32 samples or more. [1]

    Returns
    -------
    (times, level_db) : ndarray, ndarray
        Block centre times [s] and ``20 log10`` of the block RMS [dB re 1 unit].
    """
    xv = np.asarray(x, dtype=np.float64)
    n = xv.size
    if xv.ndim != 1 or n < 32:
        raise ParameterError(f"x must be one channel of at least 32 samples (4 blocks of 8), "
                             f"got shape {xv.shape}", hint="give a longer record")
    nb = min(check_count(n_blocks, "n_blocks", minimum=4, hint="e.g. 32 blocks"), n // 8)
    edges = np.linspace(0, n, nb + 1).astype(int)
    xm = xv - xv.mean()
    rms = np.array([math.sqrt(float(np.mean(xm[a:b] ** 2))) for a, b in
                    zip(edges[:-1], edges[1:], strict=True)])
    tiny = np.finfo(float).tiny
    return 0.5 * (edges[:-1] + edges[1:]) / fs, 20 * np.log10(np.maximum(rms, tiny))


def is_free_decay(x, fs, *, margin_db: float = 10.0, max_rise_db: float = 3.0) -> bool:
    """True when ``x`` is a decaying transient (a ring-down), not a stationary response.

    The record's RMS envelope in 32 blocks (:func:`decay_envelope_db`) must have its
    maximum in the first third of the record and fall from there by more than
    ``margin_db`` to the median level of the last quarter, and it may not rise again:
    after the maximum, no level may stand more than ``max_rise_db`` above the lowest
    level before it (levels smoothed by a running median of three blocks, so one
    block's scatter is no rise). A stationary random response, a tone or a noise floor
    has a flat envelope (block scatter of about 1 dB for 1000 samples per block); a
    run-up rises; a ramp up and down through a resonance (a run whose step rate passes
    a mode twice) falls after its first pass and rises again at the second, and a
    ramp-up's level rises after the pass: none of them is a ring-down.

    Parameters
    ----------
    x : array_like, shape (n,)
        The record to test; one that is not 1-D or has fewer than 64 samples is not a
        decay. [unit]
    fs : float
        Sample rate of ``x``. [Hz]
    margin_db : float
        Fall of the envelope that makes a decay. [dB]
    max_rise_db : float
        Largest rise of the smoothed envelope after its maximum over the lowest level
        reached since: a ring-down's envelope only falls (to the noise floor, whose
        smoothed scatter is well under 3 dB). [dB]

    Returns
    -------
    bool
        Whether ``x`` is analysed as a free decay.

    Notes
    -----
    With ``L_j`` the block levels [dB], ``S_j = median(L_{j-1}, L_j, L_{j+1})`` and
    ``k = argmax L``: a decay has ``k <= n / 3``, ``L_k - median(last quarter) >
    margin_db`` and ``S_j - min_{k <= i < j} S_i <= max_rise_db`` for every ``j > k``.

    References
    ----------
    .. [1] D. J. Ewins, *Modal Testing*, 2nd ed., Research Studies Press 2000, sec. 4.2
       (a free vibration decays monotonically in its envelope).
    """
    xv = np.asarray(x, dtype=np.float64)
    if xv.ndim != 1 or xv.size < 64:
        return False
    _, lev = decay_envelope_db(xv, fs)
    k = int(np.argmax(lev))
    if k > lev.size // 3:
        return False
    tail = float(np.median(lev[-max(2, lev.size // 4):]))
    if not lev[k] - tail > margin_db:
        return False
    pad = np.concatenate([lev[:1], lev, lev[-1:]])
    smooth = np.median(np.lib.stride_tricks.sliding_window_view(pad, 3), axis=1)
    after = smooth[k:]
    rise = after - np.minimum.accumulate(after)
    return bool(np.max(rise) <= max_rise_db)


# --------------------------------------------------------------------------- fitting
def _esprit(y, p_max, L=None):
    """Poles (z) of ``y`` by least-squares ESPRIT, order from the Hankel singular values.

    The order is the number of singular values above ``4 x`` the median of those past
    ``p_max`` (noise singular values of a Hankel matrix of white noise cluster about
    their median; 4 x keeps a 12 dB margin), at least 1.
    """
    m = y.size
    L = min(max(2 * p_max + 2, m // 3), 80) if L is None else L
    k = m - L + 1
    h = np.ascontiguousarray(np.lib.stride_tricks.sliding_window_view(y, L)[:k].T)
    # left singular vectors of the L x k Hankel matrix from its L x L Gram matrix
    lam, u = np.linalg.eigh(h @ h.conj().T)
    lam, u = lam[::-1], u[:, ::-1]
    s = np.sqrt(np.maximum(lam, 0.0))
    noise = float(np.median(s[p_max:])) if s.size > p_max + 2 else float(s[-1])
    p = int(np.count_nonzero(s[:p_max] > 4.0 * noise))
    p = max(p, 1)
    us = u[:, :p]
    phi = np.linalg.lstsq(us[:-1], us[1:], rcond=None)[0]
    return np.linalg.eigvals(phi), p


def _refine(y, z0):
    """Variable-projection least squares of ``y[n] = sum_k a_k z_k^n``.

    Returns (z, a, cov_params, sigma2) with params ``(-log|z|, angle z)`` per pole
    (decay and frequency per sample), their covariance ``sigma^2 (J^T J)^-1`` and the
    residual variance per real component (the covariance inflated for correlated
    residuals by their correlation sum). The Jacobian is Kaufman's approximation of
    the projected residual's, ``J = -P_perp (dV/dq) a``.
    """
    from scipy.optimize import least_squares

    m = y.size
    p = z0.size
    nn = np.arange(m)[:, None]
    q0 = np.concatenate([-np.log(np.abs(z0)), np.angle(z0)])

    def model(q):
        # a growing pole may not overflow the segment (at most e^5 over it)
        v = np.exp(nn * (-np.maximum(q[:p], -5.0 / m) + 1j * q[p:])[None, :])
        qm, _ = np.linalg.qr(v)
        a = np.linalg.lstsq(v, y, rcond=None)[0]
        return v, qm, a

    def resid(q):
        v, _, a = model(q)
        r = y - v @ a
        return np.concatenate([r.real, r.imag])

    def jac(q):
        v, qm, a = model(q)
        dv = np.concatenate([-nn * v * a, 1j * nn * v * a], axis=1)
        pj = dv - qm @ (qm.conj().T @ dv)
        return np.concatenate([-pj.real, -pj.imag])

    try:
        res = least_squares(resid, q0, jac=jac, method="lm", x_scale="jac")
        q = res.x
    except (ValueError, np.linalg.LinAlgError):  # pragma: no cover - degenerate
        q = q0
    v, _, a = model(q)
    z = np.exp(-q[:p] + 1j * q[p:])
    r = y - v @ a
    dof = max(2 * m - 4 * p, 1)
    sigma2 = float(np.sum(np.abs(r) ** 2) / dof)
    jm = jac(q)
    # band-passed noise is correlated from sample to sample: inflate the white-noise
    # covariance by the residual's correlation sum 1 + 2 sum_k rho_k (10 lags)
    rr = r - r.mean()
    c0 = float(np.vdot(rr, rr).real)
    rho = [float(np.vdot(rr[:-k], rr[k:]).real) / c0 for k in range(1, min(11, m // 4))] \
        if c0 > 0 else []
    inflate = max(1.0, 1.0 + 2.0 * float(np.sum(rho)))
    try:
        cov = inflate * sigma2 * np.linalg.inv(jm.T @ jm)
    except np.linalg.LinAlgError:  # pragma: no cover
        cov = None
    return z, a, cov, sigma2


def _logdec(env, fs_d, decay_db):
    """Damping decay rate sigma [1/s] from a straight line through ln|envelope|."""
    n = env.size
    if n < 8:
        return None
    t = np.arange(n) / fs_d
    le = np.log(np.maximum(env, np.finfo(float).tiny))
    top = le[0]
    keep = le > top - decay_db / 20 * math.log(10)
    if np.count_nonzero(keep) < 8:
        return None
    slope = np.polyfit(t[keep], le[keep], 1)[0]
    return -float(slope)


def free_decay_modes(x, fs=None, *, fmin=None, fmax=None, n_modes=None, min_snr_db=10.0,
                     max_damping=0.2, min_cycles=3.0, max_order=6,
                     max_band_samples=4000, channel="", unit="") -> FreeDecay:
    """Modes of a free decay by band-wise ESPRIT and a least-squares exponential fit.

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        The ring-down, starting at or before the strike [unit], or a
        :class:`~vibelab.recording.Recording` holding it.
    fs : float or str, optional
        Sample rate of an array (required) [Hz]; with a Recording, the channel's name
        (or give ``channel``).
    fmin, fmax : float, optional
        Band searched for modes. [Hz]
    n_modes : int, optional
        Keep at most this many (largest initial amplitude).
    min_snr_db : float
        A mode's initial amplitude must stand this far above the noise RMS of its band
        (what is left when the fitted exponentials are removed). [dB]
    max_damping : float
        Larger fitted damping ratios are refused: such a mode dies within a cycle or
        two and the fit cannot tell it from the strike itself. [1]
    min_cycles : float
        A mode must ring at least this many cycles before it falls to its band's noise
        (``f_d ln(A / sigma) / (zeta w_n)``); fewer cannot define a frequency and a
        decay rate. [1]
    max_order : int
        Most exponentials fitted in one band. [1]
    max_band_samples : int
        The band's decimated signal is cut to at most this many samples (hundreds of
        decay constants at the band rate chosen here).
    channel, unit : str
        With an array, carried into the spectrum. With a Recording, ``channel`` names
        the channel (when ``fs`` does not) and the unit is the channel's.

    Returns
    -------
    FreeDecay
        ``modes`` ascending in frequency; ``tones`` the candidates whose amplitude does
        not decay over the record (``zeta`` below three times its uncertainty, or its
        decay over the record under 1 dB); ``refused`` with the reason.

    Notes
    -----
    1. The decaying part is the record from the envelope maximum to where the 32-block
       RMS envelope falls to within 6 dB of its minimum; its boxcar amplitude spectrum
       (zero-padded 4 x) gives the candidate peaks (:func:`vibelab.spectral.find_peaks`).
    2. Each candidate ``f_c`` with half-power bandwidth ``b`` (two resolutions when
       unresolved) is demodulated, ``y = x exp(-2 pi i f_c t)``, low-passed (zero-phase
       6th-order Butterworth at ``B = max(20 b, 10 / T)``, at most ``0.8 f_c``) and
       decimated to ``f_d >= 2.5 B`` (4th order when ``B`` had to be narrowed below
       ``20 b``: a heavily damped mode, which the shorter filter transient spares).
       A linear time-invariant filter maps a damped exponential ``exp(s t)`` to
       ``H(s) exp(s t)`` once its own transient has died, so the poles ``s`` survive
       the band-pass; the filter's own transient is skipped: 8 time constants of its
       slowest pole, ``1 / (2 pi B sin(pi / 2N))`` (``0.61 / B`` for ``N = 6``).
    3. ESPRIT (Roy and Kailath 1989) on the band signal gives the poles
       ``z_k = exp(s_k / f_d)``; the model order is the number of Hankel singular values
       above 4 x the noise singular values' median. A variable-projection least-squares
       fit of ``y[n] = sum a_k z_k^n`` (Golub and Pereyra 2003) refines them; its
       covariance ``sigma^2 (J^T J)^-1`` gives the uncertainties. The pole nearest
       ``f_c`` is the candidate's mode:
       ``w_n = |s|``, ``zeta = -Re(s) / |s|`` with ``s = f_d ln z + 2 pi i f_c``.
    4. Cross-check: the logarithmic decrement. For a lone exponential the band envelope
       ``|y|`` falls as ``exp(-zeta w_n t)``; a straight line through ``ln |y|`` over its
       first 20 dB (or to the noise) gives ``sigma``, and ``zeta = sigma / w_n`` (the
       per-cycle decrement ``delta = sigma T_d``, ``zeta = delta / sqrt(4 pi^2 + delta^2)``).

    References
    ----------
    .. [1] R. Roy and T. Kailath, "ESPRIT -- estimation of signal parameters via
       rotational invariance techniques", IEEE Trans. ASSP 37(7), 984-995, 1989.
    .. [2] G. Golub and V. Pereyra, "Separable nonlinear least squares: the variable
       projection method and its applications", Inverse Problems 19(2), R1-R26, 2003.
    .. [3] D. J. Ewins, *Modal Testing*, 2nd ed., Research Studies Press 2000, sec. 4.2
       (logarithmic decrement of a free vibration).
    """
    x, fs, channel, unit = channel_input(x, fs, channel, unit)
    fs = check_fs(fs)
    xv = check_signal(x, min_len=64)
    if not 0 < max_damping < 1:
        raise ParameterError(f"max_damping must be in (0, 1), got {max_damping!r}")
    n = xv.size
    xv = xv - np.median(xv[-max(n // 4, 1):])  # the rest position: where it decays to
    times, lev = decay_envelope_db(xv, fs)
    k0 = int(np.argmax(lev))
    start = max(0, int(round((times[k0] - 0.5 * (times[1] - times[0])) * fs)))
    floor_db = float(np.min(lev[k0:]))
    above = np.flatnonzero(lev[k0:] > floor_db + 6.0)
    stop_t = times[k0 + above[-1]] + (times[1] - times[0]) if above.size else times[-1]
    stop = min(n, max(start + 64, int(stop_t * fs)))
    seg = xv[start:stop]
    spec = sp.amplitude_spectrum(seg, fs, window="boxcar", nfft=4 * seg.size, detrend=None,
                                 channel=channel, unit=unit)
    fmax_eff = 0.45 * fs if fmax is None else min(float(fmax), 0.45 * fs)
    fmin_eff = 2.0 * spec.resolution if fmin is None else max(float(fmin), 2.0 * spec.resolution)
    peaks = sp.find_peaks(spec, sp.PeakCriteria(fmin=fmin_eff, fmax=fmax_eff))
    t_rec = seg.size / fs
    t_all = np.arange(n) / fs
    modes, refused, tones = [], [], []
    for pk in peaks:
        fc = pk.frequency_hz
        b = pk.bandwidth_hz if pk.bandwidth_hz else 2.0 * spec.resolution
        want = max(20.0 * b, 10.0 / t_rec)
        band = min(want, 0.8 * fc, 0.9 * (0.5 * fs - fc))
        if band <= 0:
            refused.append((fc, "too close to 0 Hz or Nyquist to isolate"))
            continue
        # a band narrower than 20 bandwidths (a heavily damped mode): a 4th-order filter,
        # whose transient is 1.5 x sooner, so the skip below costs the mode less (its
        # image at -2 f_c, at least 2.5 B away, stays 32 dB down)
        order = 6 if band >= want else 4
        dec = max(1, int(fs / (2.5 * band)))
        fs_d = fs / dec
        sos = _sig.butter(order, band, fs=fs, output="sos")
        y = xv[start:] * np.exp(-2j * math.pi * fc * t_all[: n - start])
        yb = _sig.sosfiltfilt(sos, y.real) + 1j * _sig.sosfiltfilt(sos, y.imag)
        # 8 time constants of the filter's slowest pole, 1 / (2 pi B sin(pi / 2N))
        skip = int(math.ceil(8.0 / (2 * math.pi * band * math.sin(math.pi / (2 * order)))
                             * fs))
        yd = yb[skip::dec]
        # keep the band signal until its envelope falls to 6 dB over its floor
        blk = max(4, yd.size // 64)
        nb = yd.size // blk
        if nb < 4:
            refused.append((fc, "record too short for the band"))
            continue
        benv = np.sqrt(np.mean(np.abs(yd[: nb * blk].reshape(nb, blk)) ** 2, axis=1))
        bfloor = float(np.min(benv))
        last = np.flatnonzero(benv > 2.0 * bfloor)
        m_use = (int(last[-1]) + 1) * blk if last.size else nb * blk
        m_use = int(min(max(m_use, 8 * max_order + 16), yd.size, max_band_samples))
        yu = yd[:m_use]
        z0, p = _esprit(yu, max_order)
        z0 = z0[np.abs(z0) > 1e-6]
        if z0.size == 0:  # pragma: no cover - degenerate
            refused.append((fc, "no pole found"))
            continue
        z, a, cov, sigma2 = _refine(yu, z0)
        s = fs_d * np.log(z) + 2j * math.pi * fc
        j = int(np.argmin(np.abs(s.imag / (2 * math.pi) - fc)))
        sj = s[j]
        wn = abs(sj)
        f_n = wn / (2 * math.pi)
        zeta = -sj.real / wn
        # the amplitude at the record's first sample: the mode at the band's n = 0
        # (time (start + skip) / fs) grown back, and |a| of exp(i w t) doubled for a
        # real cosine
        t0 = (start + skip) / fs
        amp = 2.0 * abs(a[j]) * math.exp(-sj.real * t0) / abs(_gain(sos, sj.imag - 2 * math.pi
                                                                    * fc, fs)) ** 2
        noise_rms = math.sqrt(2.0 * sigma2)
        a_band = abs(a[j])
        snr = 20 * math.log10(max(a_band, 1e-300) / max(noise_rms, 1e-300))
        if cov is not None:
            sd_decay = math.sqrt(max(cov[j, j], 0.0)) * fs_d
            sd_w = math.sqrt(max(cov[z.size + j, z.size + j], 0.0)) * fs_d
        else:  # pragma: no cover
            sd_decay = sd_w = float("nan")
        f_std = sd_w / (2 * math.pi)
        z_std = sd_decay / wn
        if not abs(f_n - fc) < band:
            refused.append((fc, "the fitted pole left the band"))
            continue
        if snr < min_snr_db:
            refused.append((f_n, f"{snr:.1f} dB over the band noise, under {min_snr_db:g} dB"))
            continue
        decay_over_record = -sj.real * (n / fs) * 20 / math.log(10)  # dB
        if zeta <= 0 or zeta < 3 * z_std or decay_over_record < 1.0:
            tones.append((f_n, 2.0 * a_band / abs(_gain(sos, 0.0, fs)) ** 2,
                          "constant amplitude"))
            continue
        if zeta > max_damping:
            refused.append((f_n, f"damping ratio {zeta:.3g} above {max_damping:g}: "
                                 "dies before the fit can resolve it"))
            continue
        cycles = (wn * math.sqrt(max(1 - zeta**2, 0.0)) / (2 * math.pi)) * \
            math.log(10 ** (snr / 20)) / (zeta * wn)
        if cycles < min_cycles:
            refused.append((f_n, f"rings {cycles:.1f} cycles above the noise, under "
                                 f"{min_cycles:g}"))
            continue
        zld = None
        if p == 1 or np.count_nonzero(np.abs(np.abs(a) / max(abs(a[j]), 1e-300)) > 0.1) == 1:
            sig_ld = _logdec(np.abs(yu), fs_d, min(20.0, max(snr - 6.0, 6.0)))
            zld = None if sig_ld is None else float(sig_ld / wn)
        modes.append(DecayMode(float(f_n), float(zeta), float(amp), float(f_std),
                               float(z_std), zld, float(snr)))
    modes = _dedupe(modes)
    if n_modes is not None:
        modes = sorted(modes, key=lambda m: -m.amplitude)[: int(n_modes)]
    modes.sort(key=lambda m: m.frequency_hz)
    return FreeDecay(tuple(modes), tuple(refused), tuple(_dedupe_tones(tones)), spec, peaks, {
        "fs": fs, "start_s": start / fs, "stop_s": stop / fs, "min_snr_db": min_snr_db,
        "max_damping": max_damping, "min_cycles": min_cycles, "max_order": max_order,
        "method": "ESPRIT + least-squares exponential fit",
    })


def free_decay_peaks(x, fs, spectrum, peaks=(), *, fmin=None, fmax=None, n_peaks=None):
    """The peaks of a free decay, frequency and damping from the time-domain fit.

    Half-power bandwidth on the spectrum of a transient measures the window and the
    record as much as the structure. On a free decay (:func:`is_free_decay`) each mode
    of :func:`free_decay_modes` becomes a peak: its frequency and damping ratio, and the
    amplitude the spectrum shows there; a spectral peak further than two resolutions
    (and 1 %) from every mode stays, with no damping. Strongest first.

    Parameters
    ----------
    x : array_like, shape (n,)
        The record, starting at or before the strike. [unit]
    fs : float
        Its sample rate. [Hz]
    spectrum : Spectrum
        The spectrum of ``x`` the peaks were found in (its bins give each mode's
        amplitude). [unit]
    peaks : sequence of Peak
        The spectral peaks (:func:`vibelab.spectral.find_peaks`).
    fmin, fmax : float, optional
        Band searched for modes. [Hz]
    n_peaks : int, optional
        Keep at most this many (the strongest); None keeps all.

    Returns
    -------
    list of Peak or None
        None when ``x`` is not a free decay (a stationary record: keep ``peaks``).
        Otherwise the modes as peaks (``label="free decay"``, ``damping_ratio = zeta``,
        ``bandwidth_hz = 2 zeta f_n``, ``snr_db`` the mode's, ``prominence_db`` NaN,
        ``index`` the bin nearest ``f_n``), then the spectral peaks no mode explains
        (``damping_ratio`` and ``bandwidth_hz`` None), by amplitude, largest first.

    Notes
    -----
    A mode's amplitude is the largest spectrum value in bins ``k - 2 .. k + 2`` about
    ``k = round(f_n / Delta f)`` (the top of the peak near ``f_n``). A damping ratio
    ``zeta`` gives the half-power bandwidth ``f_2 - f_1 = 2 zeta f_n`` [1]_.

    References
    ----------
    .. [1] D. J. Ewins, *Modal Testing: Theory, Practice and Application*, 2nd ed.,
       Research Studies Press, 2000, section 4.3 (half-power points).
    """
    if not is_free_decay(x, fs):
        return None
    fd = free_decay_modes(x, fs, fmin=fmin, fmax=fmax)
    mag = spectrum.magnitude
    out = []
    for m in fd.modes:
        k = int(round(m.frequency_hz / (spectrum.frequencies[1] - spectrum.frequencies[0])))
        k = min(max(k, 0), mag.size - 1)
        lo, hi = max(k - 2, 0), min(k + 3, mag.size)  # the top of the peak near f_n
        out.append(sp.Peak(m.frequency_hz, float(np.max(mag[lo:hi])), m.damping_ratio,
                           2 * m.damping_ratio * m.frequency_hz, m.snr_db, float("nan"), k,
                           "free decay"))
    for p in peaks:
        tol = max(2 * spectrum.resolution, 0.01 * p.frequency_hz)
        if all(abs(m.frequency_hz - p.frequency_hz) > tol for m in fd.modes):
            out.append(replace(p, damping_ratio=None, bandwidth_hz=None))
    out.sort(key=lambda p: -p.amplitude)
    return out[:n_peaks] if n_peaks else out


def _gain(sos, w_offset, fs):
    """|H| of one pass of the band filter at an angular offset from the band centre."""
    _, h = _sig.sosfreqz(sos, worN=[abs(w_offset) / (2 * math.pi)], fs=fs)
    return complex(h[0])


def _dedupe(modes):
    out = []
    for m in sorted(modes, key=lambda m: -m.snr_db):
        tol = max(0.005 * m.frequency_hz, 3 * m.damping_ratio * m.frequency_hz)
        if all(abs(m.frequency_hz - o.frequency_hz) > tol for o in out):
            out.append(m)
    return out


def _dedupe_tones(tones):
    out = []
    for t in sorted(tones, key=lambda t: -t[1]):
        if all(abs(t[0] - o[0]) > 0.005 * o[0] for o in out):
            out.append(t)
    return sorted(out)
