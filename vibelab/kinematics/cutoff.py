"""The low-pass cutoff after differentiating, by a stated criterion (:func:`select_cutoff`)."""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from scipy.special import expit as _expit

from .._display import Summarised, Summary
from .._validation import check_array as _check_array
from .._validation import check_fs as _check_fs
from ..errors import ParameterError
from ..signal import cutoff_correction
from ..spectral import welch_psd

__all__ = ["select_cutoff", "CutoffSelection"]


# --------------------------------------------------------------------------- cutoff choice
@dataclass(frozen=True, eq=False, repr=False)
class CutoffSelection(Summarised):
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
        from ..plot.velocity import cutoff_plot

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
