"""Resonant velocities and avoid bands from a run-up (a ramp) or a stepped sweep (plateaus).

:func:`runup_resonances` and :func:`sweep_resonances` with the options of
:class:`ResonanceCriteria` (what makes a resonance) and :class:`RunupBlocks` (how a
ramp is cut into speed points).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .. import spectral as sp
from .._display import Summarised, Summary
from .._validation import (
    channel_input,
    check_fs,
    check_int,
    check_options,
    check_positive,
    check_range,
    check_signal,
    named_channel,
)
from ..errors import ParameterError
from .classify import classify_velocity
from .modes import _opt

__all__ = [
    "Resonance", "RunupResult", "runup_resonances", "plateaus", "sweep_resonances",
    "ResonanceCriteria", "RunupBlocks",
]


@dataclass(frozen=True)
class Resonance:
    """A resonance passed in a run-up."""

    velocity_rad_s: float  #: shaft speed at the level maximum [rad/s]
    excess_db: float  #: level over the baseline there [dB]
    order: float | None  #: the tracked order strongest at the peak [1]
    frequency_hz: float | None  #: order x speed / 2 pi, the vibration frequency [Hz]
    kind: str = "unclassified"  #: one of :data:`KINDS`
    source: str = "level"  #: where it was found: "level" or "order <k>"
    speed_resolution_rad_s: float | None = None  #: speed span of the point it is read at [rad/s]

    def to_dict(self) -> dict:
        """``velocity_rad_s``, ``speed_resolution_rad_s``, ``excess_db``, ``order``,
        ``frequency_hz``, ``kind``, ``source``."""
        return {"velocity_rad_s": float(self.velocity_rad_s),
                "speed_resolution_rad_s": _opt(self.speed_resolution_rad_s),
                "excess_db": float(self.excess_db), "order": _opt(self.order),
                "frequency_hz": _opt(self.frequency_hz), "kind": self.kind,
                "source": self.source}


@dataclass(frozen=True, eq=False, repr=False)
class RunupResult(Summarised):
    """Vibration level against shaft speed, resonances and avoid bands of a run-up."""

    speed_rad_s: np.ndarray  #: block shaft speeds (absolute) [rad/s]
    level: np.ndarray  #: overall RMS per block [unit]
    baseline: np.ndarray  #: running-median baseline of the level [unit]
    orders: np.ndarray  #: tracked orders [1]
    order_amplitudes: np.ndarray  #: (n_blocks, n_orders) [unit]
    resonances: tuple  #: :class:`Resonance`, ascending speed
    avoid_bands_rad_s: np.ndarray  #: (n_bands, 2) [lo, hi] [rad/s]
    threshold_db: float  #: level over baseline that defines a band [dB]
    unit: str = ""
    parameters: Mapping = field(default_factory=dict)
    speed_resolution_rad_s: np.ndarray | None = None  #: per point [rad/s]
    edge_maxima: tuple = ()  #: :class:`Resonance` whose maximum sits on the first/last point

    def __post_init__(self):
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))

    @property
    def resonant_velocities_rad_s(self) -> np.ndarray:
        """[rad/s]"""
        return np.array([r.velocity_rad_s for r in self.resonances])

    @property
    def excess_db(self) -> np.ndarray:
        """Level over baseline per block. [dB]"""
        return 20.0 * np.log10(self.level / self.baseline)

    def _summary(self) -> Summary:
        facts = [("points", self.speed_rad_s.size), ("threshold [dB]", self.threshold_db)]
        if self.speed_rad_s.size:
            facts.append(("speed [rad/s]", f"{self.speed_rad_s.min():.4g}.."
                                           f"{self.speed_rad_s.max():.4g}"))
        facts.append(("avoid [rad/s]", "; ".join(f"{lo:.4g}..{hi:.4g}" for lo, hi
                                                 in self.avoid_bands_rad_s) or "none"))
        rows = [(r.velocity_rad_s, r.speed_resolution_rad_s, r.excess_db, r.order,
                 r.frequency_hz, r.kind, r.source) for r in self.resonances]
        rows += [(r.velocity_rad_s, r.speed_resolution_rad_s, r.excess_db, r.order,
                  r.frequency_hz, "edge maximum", r.source) for r in self.edge_maxima]
        channel = self.parameters.get("channel") or ""
        return Summary(f"RunupResult{' of ' + channel if channel else ''} "
                       f"[{self.unit or '1'}]", facts,
                       ("velocity [rad/s]", "resolution [rad/s]", "excess [dB]", "order",
                        "frequency [Hz]", "kind", "source"), rows)

    def to_frame(self):
        """One row per block: speed, level, baseline, excess, order amplitudes."""
        import pandas as pd

        cols = {"speed_rad_s": self.speed_rad_s, "level": self.level,
                "baseline": self.baseline, "excess_db": self.excess_db}
        for j, o in enumerate(self.orders):
            cols[f"order_{o:g}"] = self.order_amplitudes[:, j]
        return pd.DataFrame(cols)

    def plot(self, ax=None):
        """Level, baseline, threshold and avoid bands against speed; returns the axes.

        Log level [unit] against shaft speed [rad/s]: the overall level, its baseline,
        baseline + ``threshold_db``, each tracked order, the avoid bands shaded and the
        resonances as dashed lines, with a table of them beside the axes.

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
        from ..plot.modes import runup_plot

        return runup_plot(self, ax=ax)


# --------------------------------------------------------------------------- run-up
def _running_percentile(values, width, q):
    """Running percentile over ``width`` points, ignoring NaN (NaN where all are)."""
    n = values.size
    half = max(1, width // 2)
    out = np.full(n, np.nan)
    for i in range(n):
        w = values[max(0, i - half): min(n, i + half + 1)]
        w = w[np.isfinite(w)]
        if w.size:
            out[i] = np.percentile(w, q)
    return out


def _merge_equal_speeds(speed, *columns, tolerance):
    """Medians of runs of points within ``tolerance`` in speed (speed first, then columns)."""
    if tolerance <= 0 or speed.size == 0:
        return (speed, *columns)
    groups, start = [], 0
    for i in range(1, speed.size + 1):
        if i == speed.size or speed[i] > speed[start] * (1 + tolerance):
            groups.append(slice(start, i))
            start = i
    out = [np.array([np.median(speed[g]) for g in groups])]
    for col in columns:
        med = np.array([np.median(col[g], axis=0) for g in groups])
        out.append(med.reshape((len(groups),) + col.shape[1:]))
    return tuple(out)


def _order_noise_floor(order_spectra, bins, half_width=6):
    """Median of the order-spectrum bins around each order's bin (the bin and its two
    neighbours, where a Hann window spreads the order, left out): the level an order
    amplitude reads from noise alone."""
    n_blocks, n_bins = order_spectra.shape
    out = np.empty((n_blocks, len(bins)))
    for m, b in enumerate(np.asarray(bins, dtype=int)):
        idx = [i for i in range(b - half_width, b + half_width + 1)
               if 0 < i < n_bins and abs(i - b) > 1]
        out[:, m] = np.median(order_spectra[:, idx], axis=1) if idx else 0.0
    return out


def _crossing(x0, y0, x1, y1, level):
    return x0 if y1 == y0 else x0 + (level - y0) * (x1 - x0) / (y1 - y0)


def _real(value) -> bool:
    """A real number, not a bool (numpy scalars included)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


@dataclass(frozen=True)
class ResonanceCriteria:
    """When a rise of the vibration level against shaft speed is a resonance to avoid.

    The criteria :func:`runup_resonances` (a ramp) and :func:`sweep_resonances` (a
    stepped sweep) share: the orders tracked, the baseline the level is compared with,
    the threshold over it, how points and bands are merged, the order-by-order search
    and the classification tolerance. Frozen: change a field with
    :func:`dataclasses.replace`. Every field is checked on construction.

    Attributes
    ----------
    threshold_db : float
        A band to avoid is where the level exceeds the baseline by more than this
        (6 dB: twice the baseline amplitude). [dB]
    orders : tuple of float
        Orders tracked (1x: unbalance, the whirl of the screw; 200x: the full-step rate
        of a 200-step motor); a sequence is kept as a tuple of float. [1]
    baseline_fraction : float
        Width of the running window that gives the baseline, as a fraction of the
        number of speed points, in (0, 1] (wider than any resonance, narrower than the
        trend). [1]
    baseline_percentile : float
        Percentile of the level (in dB) in that window taken as the baseline, in
        [0, 100]: 25 keeps a resonance's own skirts, which fill much of the window in a
        short sweep, out of the baseline. [%]
    baseline_level : float or None
        A fixed baseline instead (e.g. the RMS of a run at standstill). [unit of x]
    tolerance : float
        Relative distance to a predicted mode accepted by the classification
        (:func:`classify_velocity`), ``>= 0`` (0: only an exact match). [1]
    merge_tolerance : float
        Points whose speeds differ by less than this fraction are one point (median
        level): the plateaus of a stepped sweep become one point each. [1]
    merge_gap : float
        Avoid bands closer than this fraction of their speed are joined into one (the
        drive cannot hold a speed between them reliably). [1]
    order_peaks : bool or None
        Also search each tracked order's amplitude for resonances the overall level does
        not show (a weak 1x whirl under broadband vibration). None: the analysis's own
        choice, off for a run-up (on steeply rising order curves near their noise floor
        it can report spurious peaks) and on for a stepped sweep (a plateau is a steady
        measurement).
    order_snr_db : float
        With ``order_peaks``, an order's amplitude counts only this far above the noise
        of the neighbouring orders. [dB]

    Examples
    --------
    >>> from dataclasses import replace
    >>> replace(ResonanceCriteria(), threshold_db=12.0).orders
    (1.0, 2.0)
    """

    threshold_db: float = 6.0
    orders: tuple = (1.0, 2.0)
    baseline_fraction: float = 0.5
    baseline_percentile: float = 25.0
    baseline_level: float | None = None
    tolerance: float = 0.1
    merge_tolerance: float = 0.005
    merge_gap: float = 0.02
    order_peaks: bool | None = None
    order_snr_db: float = 10.0

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        put("threshold_db", check_positive(self.threshold_db, "threshold_db",
                                           hint="e.g. 6 dB: twice the baseline amplitude"))
        try:
            orders = np.atleast_1d(np.asarray(self.orders, dtype=np.float64))
        except (TypeError, ValueError):
            orders = np.array([np.nan])
        if orders.ndim != 1 or orders.size == 0 or not np.all(np.isfinite(orders) & (orders > 0)):
            raise ParameterError(f"orders must be one or more positive numbers, got "
                                 f"{self.orders!r}", hint="e.g. (1, 2): the 1x and 2x orders")
        put("orders", tuple(float(o) for o in orders))
        f = self.baseline_fraction
        if not (_real(f) and 0 < f <= 1):
            raise ParameterError(f"baseline_fraction must be in (0, 1], got {f!r}",
                                 hint="e.g. 0.5: half of the speed points")
        put("baseline_fraction", float(f))
        put("baseline_percentile", check_range(
            self.baseline_percentile, "baseline_percentile", 0.0, 100.0,
            hint="e.g. 25: the skirts of a resonance stay out of it"))
        if self.baseline_level is not None:
            put("baseline_level", check_positive(
                self.baseline_level, "baseline_level",
                hint="give the RMS level of a quiet run in the signal's unit"))
        put("tolerance", check_positive(self.tolerance, "tolerance", allow_zero=True,
                                        hint="e.g. 0.1: 10 %"))
        for name in ("merge_tolerance", "merge_gap"):
            put(name, check_positive(getattr(self, name), name, allow_zero=True,
                                     hint="a fraction of the speed, e.g. 0.02"))
        # bools only (a numpy bool too): 0 and 1 compare equal to False and True, but a
        # count or a flag array is a mistake, and a kept np.False_ is not ``False``
        if self.order_peaks is not None:
            if not isinstance(self.order_peaks, bool | np.bool_):
                raise ParameterError(f"order_peaks must be True, False or None, got "
                                     f"{self.order_peaks!r}",
                                     hint="None: the analysis's choice")
            put("order_peaks", bool(self.order_peaks))
        put("order_snr_db", check_positive(self.order_snr_db, "order_snr_db", allow_zero=True,
                                           hint="e.g. 10 dB"))


@dataclass(frozen=True)
class RunupBlocks:
    """How :func:`runup_resonances` cuts a ramp into speed points.

    Attributes
    ----------
    method : {"speed blocks", "order blocks"}
        ``"speed blocks"`` (default): time blocks whose length follows the speed, from
        the lowest speed the encoder resolves. ``"order blocks"``: computed order
        tracking in blocks of ``revs_per_block`` revolutions
        (:func:`vibelab.spectral.order_analysis`), which cannot start below about 5 %
        of the top speed (a block of a few revolutions lasts seconds there).
    revs_per_block : int
        Revolutions per order block (``method="order blocks"`` only). [1]
    overlap : float
        Block overlap, in [0, 1). [1]
    min_speed : float or None
        Ignore points slower than this. None: the lowest speed the encoder resolves
        (``"speed blocks"``, where 0 means the same), 5 % of the top speed
        (``"order blocks"``, where it must be ``> 0``). [rad/s]
    rel_resolution : float
        Wanted speed resolution of a point as a fraction of its speed (the speed change
        over the block; ``"speed blocks"``). [1]
    min_counts : float
        Counts a block must hold: the lowest resolvable speed is
        ``min_counts q / max_block_s``, ``q`` the encoder quantum read from the angle. [1]
    max_block_s : float
        Longest block. [s]
    smooth_hz : float
        Bandwidth of the cubic fit to the angle that gives the speed profile (the fit
        spans ``1 / smooth_hz``). [Hz]
    """

    method: str = "speed blocks"
    revs_per_block: int = 4
    overlap: float = 0.75
    min_speed: float | None = None
    rel_resolution: float = 0.005
    min_counts: float = 20.0
    max_block_s: float = 1.0
    smooth_hz: float = 2.0

    def __post_init__(self):
        if self.method not in ("speed blocks", "order blocks"):
            raise ParameterError(f"method must be 'speed blocks' or 'order blocks', got "
                                 f"{self.method!r}", hint="'speed blocks' reaches lower speeds")
        object.__setattr__(self, "revs_per_block", check_int(
            self.revs_per_block, "revs_per_block", minimum=1,
            hint="e.g. 4 revolutions per order block"))
        o = self.overlap
        if not (_real(o) and 0 <= o < 1):
            raise ParameterError(f"overlap must be in [0, 1), got {o!r}",
                                 hint="e.g. 0.75: each block starts a quarter after the last")
        object.__setattr__(self, "overlap", float(o))
        if self.min_speed is not None:
            # 0 keeps every speed block (as None does); an order block needs a floor
            order_blocks = self.method == "order blocks"
            object.__setattr__(self, "min_speed", check_positive(
                self.min_speed, "min_speed", allow_zero=not order_blocks,
                hint="a shaft speed in rad/s, or None for 5 % of the top speed"
                if order_blocks else "a shaft speed in rad/s, or None for every block"))
        hints = {"rel_resolution": "a fraction of the speed, e.g. 0.005",
                 "min_counts": "encoder counts per block, e.g. 20",
                 "max_block_s": "a block length in s, e.g. 1.0",
                 "smooth_hz": "the bandwidth of the speed profile in Hz, e.g. 2.0"}
        for name, hint in hints.items():
            object.__setattr__(self, name, check_positive(getattr(self, name), name,
                                                          hint=hint))


def _band_criteria(criteria) -> ResonanceCriteria:
    return check_options(criteria, ResonanceCriteria, "criteria", default=ResonanceCriteria(),
                         hint="e.g. ResonanceCriteria(threshold_db=6.0, orders=(1, 2))")


def _encoder_quantum(theta):
    """The angle step of a quantised encoder channel (smallest recurring |diff|). [rad]"""
    d = np.abs(np.diff(theta))
    d = d[d > 1e-12 * max(float(np.max(np.abs(theta))), 1.0)]
    if d.size == 0:
        return 0.0
    q = float(np.min(d))
    # steps are whole counts: the quantum divides the typical step
    return q if np.median(np.abs(d / q - np.round(d / q))) < 0.01 else 0.0


def _speed_blocks(x, theta, fs, orders, *, rel_resolution, min_counts, max_block_s,
                  smooth_hz, overlap, with_floors):
    """Level and order amplitudes in time blocks whose length follows the speed.

    Returns ``speed, speed_res, level, amps, floors, parameters`` (one row per block,
    blocks below the lowest resolvable speed left out).
    """
    n = x.size
    if theta.size != n:
        raise ParameterError(f"angle has {theta.size} samples and x {n}; they must match")
    th = theta - theta[0]
    if th[-1] < 0:
        th = -th
    q = _encoder_quantum(th)
    from scipy.signal import savgol_filter

    # a cubic fitted over 1 / smooth_hz around each sample (one-sided at the ends), on
    # every dec-th sample (about 200 per fit; the profile is smooth at that scale) and
    # interpolated back
    dec = max(1, int(fs / (200.0 * float(smooth_hz))))
    th_d = th[::dec]
    win = int(min(fs / dec / float(smooth_hz), th_d.size - 1 if th_d.size % 2 == 0
                  else th_d.size)) | 1
    win = max(win, 5)
    t_d = np.arange(th_d.size) * dec
    t_all = np.arange(n)
    speed_t = np.interp(t_all, t_d, savgol_filter(th_d, win, 3, deriv=1, delta=dec / fs,
                                                  mode="interp"))
    acc_t = np.interp(t_all, t_d, savgol_filter(th_d, win, 3, deriv=2, delta=dec / fs,
                                                mode="interp"))
    top = float(np.percentile(np.abs(speed_t), 99.5))
    if not top > 0:
        raise ParameterError("the shaft does not turn", hint="a run-up needs a moving encoder")
    # lowest resolvable speed: min_counts counts in the longest block (an unquantised
    # angle: 0.1 % of the top speed, where the block length still bounds the smearing)
    v_min = min_counts * q / max_block_s if q > 0 else 1e-3 * top
    min_len = max(16, int(0.005 * fs))
    rows, i = [], 0
    xm = x - np.mean(x)
    rot = [np.exp(-1j * o * th) for o in orders]  # order phasors, once per order
    while i < n - min_len:
        v = abs(float(speed_t[i]))
        al = max(abs(float(acc_t[i])), 1e-9)
        t_res = rel_resolution * max(v, v_min) / al  # speed changes by rel_res over it
        t_cnt = min_counts * q / max(v, 1e-12) if q > 0 else 0.0
        length = int(round(min(max(t_res, t_cnt, min_len / fs), max_block_s) * fs))
        length = max(min_len, min(length, n - i))
        sl = slice(i, i + length)
        i += max(1, int(round(length * (1.0 - overlap))))
        vs = np.abs(speed_t[sl])
        v_mean = float(np.mean(vs))
        if v_mean < v_min or length < min_len:
            continue
        span = float(np.max(vs) - np.min(vs))
        seg = xm[sl] - np.mean(xm[sl])
        level = math.sqrt(float(np.mean(seg**2)))
        amps, floors = [], []
        centre = sl.start + length // 2
        for m, o in enumerate(orders):
            # the order is read over at least 4 of its cycles around the block centre
            # (at most max_block_s): a short block at low speed holds less
            f_o = o * v_mean / (2 * math.pi)
            half = max(length, int(4.0 / f_o * fs)) // 2
            half = min(half, int(0.5 * max_block_s * fs))
            a, b = max(0, centre - half), min(n, centre + half)
            revs = (th[b - 1] - th[a]) / (2 * math.pi)
            if o * revs < 3.0:  # fewer than 3 cycles of the order: no amplitude
                amps.append(np.nan)
                floors.append(np.nan)
                continue
            sg = xm[a:b] - np.mean(xm[a:b])
            w = np.hanning(b - a + 2)[1:-1]
            sw = sg * w
            amps.append(2 * abs(np.dot(sw, rot[m][a:b])) / w.sum())
            if not with_floors:
                floors.append(np.nan)
                continue
            off = 2.5 / revs  # beyond the Hann main lobe (2 bins): the noise beside it
            ph = th[a:b]
            floors.append(0.5 * sum(2 * abs(np.dot(sw, rot[m][a:b] * np.exp(-1j * d * ph)))
                                    / w.sum() for d in (-off, off)))
        rows.append((v_mean, span, level, amps, floors))
    if not rows:
        raise ParameterError(f"no block reaches the lowest resolvable speed {v_min:.3g} rad/s",
                             hint="the encoder barely moves in this record")
    speed = np.array([r[0] for r in rows])
    q_speed = q / max_block_s if q > 0 else 0.0
    res = np.maximum(np.array([r[1] for r in rows]), q_speed)
    level = np.array([r[2] for r in rows])
    amps = np.array([r[3] for r in rows]).reshape(len(rows), len(orders))
    floors = np.array([r[4] for r in rows]).reshape(len(rows), len(orders))
    return speed, res, level, amps, floors, {"encoder_quantum_rad": q,
                                             "lowest_speed_rad_s": v_min}


def runup_resonances(
    x,
    angle,
    fs: float | None = None,
    criteria: ResonanceCriteria | None = None,
    *,
    blocks: RunupBlocks | None = None,
    predicted=None,
    unit: str = "",
    channel: str = "",
) -> RunupResult:
    """Resonant velocities and avoid bands from a run-up (a ``vibration_sweep`` run).

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        Vibration (accelerometer) channel [unit], or a
        :class:`~vibelab.recording.Recording` holding it and the angle.
    angle : str or array_like, shape (n,)
        Shaft angle from the encoder, same clock [rad]; with a Recording, its name.
    fs : float or str, optional
        Sample rate of an array (required) [Hz]; with a Recording, None (its rate) or
        the vibration channel's name (instead of ``channel``).
    criteria : ResonanceCriteria, optional
        Orders, baseline, threshold, merging and classification tolerance; default
        ``ResonanceCriteria()`` (``order_peaks=None`` is off here).
    blocks : RunupBlocks, optional
        How the ramp is cut into speed points; default ``RunupBlocks()``.
    predicted : DriveModes, optional
        For the classification (:func:`classify_velocity`).
    unit : str
        Unit of an array ``x`` (a Recording's channel has its own).
    channel : str
        Name of ``x`` (kept in ``parameters["channel"]``); with a Recording, the
        vibration channel taken.

    Returns
    -------
    RunupResult
        ``speed_resolution_rad_s`` per point and on each resonance; maxima on the first
        or last point are in ``edge_maxima``, not ``resonances``.

    Notes
    -----
    ``"speed blocks"``: the speed profile ``w(t)`` is the derivative of a cubic
    least-squares fitted to the angle over ``1 / smooth_hz`` around each sample
    (Savitzky-Golay; a constant-acceleration ramp passes unchanged, the ends are fitted
    one-sided). A block starting at ``t`` lasts
    ``T = clip(max(r w / |w'|, min_counts q / w), 5 ms, max_block_s)``, so each point
    spans the same fraction ``r`` of its speed wherever the count rate allows; its
    speed resolution is the speed change over the block, at least ``q / max_block_s``.
    The level is the block's RMS; each order ``k`` is read by synchronous demodulation
    on the encoder angle, ``a_k = 2 |sum w x exp(-i k theta)| / sum w`` (Hann ``w``; at
    least 3 cycles of the order per block), which is order tracking without
    resampling. The baseline is a robust (soft-L1) quadratic trend of the level in dB
    against log speed plus the running ``baseline_percentile`` of the residual over
    ``baseline_fraction`` of the points (an unbalance level rises as speed squared
    above its resonance; a running percentile alone would lag behind that rise);
    ``baseline_level`` replaces it by a constant. A run over the threshold counts once
    it holds as many points as overlap one block, and a maximum within that many
    points of either end is an edge maximum. Avoid bands are the speed intervals where
    ``20 log10(level / baseline) >
    threshold_db``, their edges interpolated linearly between points; each band's
    resonance is its level maximum, refined by a parabola through the three points
    around it. A run-up delays the response maximum past the resonance by about the
    mode's build-up time ``1 / (zeta w_n)`` times the sweep rate of the exciting
    order; that lag is not corrected.

    References
    ----------
    .. [1] K. R. Fyfe and E. D. S. Munck, "Analysis of computed order tracking",
       Mech. Syst. Signal Process. 11(2), 187-205, 1997.
    """
    angle = named_channel(x, angle, "angle")
    x, fs, channel, unit = channel_input(x, fs, channel, unit)
    c = _band_criteria(criteria)
    b = check_options(blocks, RunupBlocks, "blocks", default=RunupBlocks(),
                      hint="e.g. RunupBlocks(method='order blocks')")
    order_peaks = c.order_peaks is not None and c.order_peaks  # None: off for a ramp
    orders_arr = np.array(c.orders)
    extra, block_opts = {}, {}
    if b.method == "order blocks":
        res = sp.order_analysis(x, angle, fs, orders=orders_arr, revs_per_block=b.revs_per_block,
                                overlap=b.overlap, min_speed=b.min_speed, unit=unit)
        floors = _order_noise_floor(res.order_spectra,
                                    np.round(np.atleast_1d(res.orders) * b.revs_per_block))
        spd = np.abs(res.speed)
        # a block of revs_per_block revolutions spans its speed change
        dt = np.gradient(res.time) if res.time.size > 1 else np.ones(1)
        sres = np.abs(np.gradient(spd)) / np.maximum(dt, 1e-12) * \
            (b.revs_per_block * 2 * math.pi / np.maximum(spd, 1e-12))
        order_idx = np.argsort(spd)
        speed, level, amps, floors, sres = _merge_equal_speeds(
            spd[order_idx], res.overall[order_idx], res.amplitudes[order_idx],
            floors[order_idx], sres[order_idx], tolerance=c.merge_tolerance)
        orders_arr = res.orders
    else:
        xv = check_signal(x)
        th = check_signal(angle, "angle")
        fs = check_fs(fs)
        spd, sres, lev, amps, floors, extra = _speed_blocks(
            xv, th, fs, orders_arr, rel_resolution=b.rel_resolution, min_counts=b.min_counts,
            max_block_s=b.max_block_s, smooth_hz=b.smooth_hz, overlap=b.overlap,
            with_floors=order_peaks)
        keep = spd >= (b.min_speed or 0.0)
        idx = np.argsort(spd[keep])
        speed, level, amps, floors, sres = _merge_equal_speeds(
            spd[keep][idx], lev[keep][idx], amps[keep][idx], floors[keep][idx],
            sres[keep][idx], tolerance=c.merge_tolerance)
        # overlapping blocks: after merging, a block still spans about this many points,
        # so a run needs that many (and two at least) and an edge is that many wide
        step = max(c.merge_tolerance, b.rel_resolution * (1.0 - b.overlap))
        per_block = max(1, int(round(b.rel_resolution / step)))
        block_opts = {"detrend_level": True, "min_level_points": max(2, per_block),
                      "edge_points": per_block}
    if speed.size < 5:
        raise ParameterError(
            f"only {speed.size} distinct speeds in the run-up; at least 5 are needed",
            hint="use a longer run-up or fewer revs_per_block",
        )
    base, resonances, bands, width, edges = _resonances(
        speed, level, np.nan_to_num(amps, nan=0.0), np.nan_to_num(floors, nan=np.inf),
        orders_arr, c, order_peaks=order_peaks, predicted=predicted, speed_res=sres,
        **block_opts)
    return RunupResult(
        speed, level, base, orders_arr, amps, resonances, bands, c.threshold_db, unit,
        {"fs": float(fs), "method": b.method, "revs_per_block": b.revs_per_block,
         "overlap": b.overlap, "baseline_points": width, **_criteria_parameters(c),
         "order_peaks": order_peaks, "rel_resolution": b.rel_resolution,
         "min_counts": b.min_counts, "max_block_s": b.max_block_s, "smooth_hz": b.smooth_hz,
         "criteria": c, "blocks": b, "channel": channel, **extra},
        speed_resolution_rad_s=sres, edge_maxima=edges,
    )


def _criteria_parameters(c: ResonanceCriteria) -> dict:
    """The criteria as a result's ``parameters`` have them (one key per field)."""
    return {"threshold_db": c.threshold_db, "orders": list(c.orders),
            "baseline_fraction": c.baseline_fraction,
            "baseline_percentile": c.baseline_percentile, "baseline_level": c.baseline_level,
            "tolerance": c.tolerance, "merge_tolerance": c.merge_tolerance,
            "merge_gap": c.merge_gap, "order_snr_db": c.order_snr_db}


def _excess_runs(speed, excess, threshold_db, merge_gap):
    """(lo, hi, i, j) of each run of points above threshold, near runs joined."""
    above = excess > threshold_db
    idx = np.flatnonzero(above)
    for a, b in zip(idx[:-1], idx[1:], strict=True):
        if b > a + 1 and speed[b] - speed[a] < merge_gap * speed[a]:
            above[a:b] = True  # bands closer than merge_gap are one band
    runs, i, n = [], 0, speed.size
    while i < n:
        if not above[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and above[j + 1]:
            j += 1
        lo = speed[i] if i == 0 else _crossing(speed[i - 1], excess[i - 1], speed[i],
                                               excess[i], threshold_db)
        hi = speed[j] if j == n - 1 else _crossing(speed[j], excess[j], speed[j + 1],
                                                   excess[j + 1], threshold_db)
        runs.append((float(lo), float(hi), i, j))
        i = j + 1
    return runs


def _peak_speed(speed, curve_db, i, j):
    """Speed of the maximum of curve_db in [i, j], refined by a 3-point parabola."""
    k = i + int(np.argmax(curve_db[i:j + 1]))
    v = float(speed[k])
    if 0 < k < speed.size - 1:
        xs, ys = speed[k - 1:k + 2], curve_db[k - 1:k + 2]
        coef = np.polyfit(xs, ys, 2)
        if coef[0] < 0:
            v = float(np.clip(-coef[1] / (2 * coef[0]), xs[0], xs[2]))
    return k, v


def _robust_trend(x, y, degree=2, scale_db=3.0):
    """Quadratic trend of y(x) by a robust (soft-L1, 3 dB scale) least-squares fit, so
    that resonance peaks barely lift it; the median of y for very few points."""
    from scipy.optimize import least_squares

    if x.size < degree + 5:
        return np.full(y.size, float(np.median(y)))
    xc = (x - x.mean()) / max(float(np.ptp(x)), 1e-12)
    a = np.vander(xc, degree + 1)
    start = np.linalg.lstsq(a, y, rcond=None)[0]
    fit = least_squares(lambda c: a @ c - y, start, loss="soft_l1", f_scale=scale_db)
    return a @ fit.x


def _has_raised_neighbour(excess, i, level_db):
    """True if a point next to ``i`` stands more than ``level_db`` over its baseline."""
    return any(0 <= k < excess.size and excess[k] > level_db for k in (i - 1, i + 1))


def _union(bands):
    out = []
    for lo, hi in sorted(bands):
        if out and lo <= out[-1][1]:
            out[-1][1] = max(out[-1][1], hi)
        else:
            out.append([lo, hi])
    return np.array(out, dtype=np.float64).reshape(-1, 2)


def _resonances(speed, level, amps, floors, orders, criteria, *, order_peaks, predicted,
                min_points=2, speed_res=None, detrend_level=False, min_level_points=1,
                edge_points=1):
    """Baseline, resonances and avoid bands from level and order curves against speed.

    ``criteria`` (a :class:`ResonanceCriteria`) gives the threshold, baseline, merge gap,
    order SNR and classification tolerance; ``order_peaks`` is its ``order_peaks`` as the
    caller resolved it.

    The overall level is searched first. With ``order_peaks`` each tracked order is
    then searched against its own baseline (robust quadratic trend in log speed plus
    the running percentile of the residual: order amplitudes rise steeply with speed),
    counting only points where the order stands ``order_snr_db`` above the noise of
    the neighbouring order bins and runs of two points or more; a peak found there that
    no level band holds is added (a whirl seen only in the 1x order is still a speed to
    avoid).

    A maximum on the first or last ``edge_points`` speed points is not a resonance: the
    level may rise further beyond the analysed range (the tail of a peak outside it).
    Such a run still gives its avoid band, and its maximum goes to the edge list
    returned last.
    """
    res_at = (lambda k: None) if speed_res is None else (lambda k: float(speed_res[k]))
    edges = []
    tiny = np.finfo(float).tiny
    width = max(5, int(round(criteria.baseline_fraction * speed.size)))

    def baseline_db(curve_db):
        return _running_percentile(curve_db, width, criteria.baseline_percentile)

    def detrended_baseline_db(curve_db, mask):
        """Trend and percentile from the points in mask only (NaN elsewhere)."""
        x = np.log(speed)
        trend = np.interp(x, x[mask], _robust_trend(x[mask], curve_db[mask]))
        resid = np.where(mask, curve_db - trend, np.nan)
        return trend + _running_percentile(resid, width, criteria.baseline_percentile)

    level_db = 20.0 * np.log10(np.maximum(level, tiny))
    if criteria.baseline_level is not None:
        base_db = np.full(speed.size, 20.0 * math.log10(criteria.baseline_level))
    elif detrend_level:
        base_db = detrended_baseline_db(level_db, np.ones(speed.size, bool))
    else:
        base_db = baseline_db(level_db)
    excess = level_db - base_db
    resonances, bands = [], []

    def at_edge(k):
        return k < edge_points or k >= speed.size - edge_points

    for lo, hi, i, j in _excess_runs(speed, excess, criteria.threshold_db, criteria.merge_gap):
        if j - i + 1 < min_level_points:
            continue  # fewer points than one block spans (overlapping blocks): scatter
        k, v = _peak_speed(speed, level_db, i, j)
        order = float(orders[int(np.argmax(amps[k]))]) if amps.shape[1] else None
        freq = None if order is None else order * v / (2 * math.pi)
        kind = classify_velocity(v, freq, predicted, criteria.tolerance)
        r = Resonance(v, float(excess[k]), order, freq, kind, "level", res_at(k))
        (edges if at_edge(k) else resonances).append(r)
        bands.append((lo, hi))
    for m, order in enumerate(np.atleast_1d(orders) if order_peaks else ()):
        # an order reads its noise floor unless it stands criteria.order_snr_db above it: noise in
        # a single order bin (Rayleigh) would otherwise make peaks everywhere
        floor = np.maximum(floors[:, m], tiny)
        significant = amps[:, m] >= floor * 10 ** (criteria.order_snr_db / 20.0)
        if np.count_nonzero(amps[:, m] > 0) < 5 or not significant.any():
            continue
        curve = 20.0 * np.log10(np.maximum(amps[:, m], tiny))
        # below the noise the excess is set far under any threshold (finite, so band
        # edges still interpolate)
        with np.errstate(invalid="ignore"):
            measured = amps[:, m] > 0  # NaN (no whole revolution) came in as 0
            ex = np.where(significant, curve - detrended_baseline_db(curve, measured),
                          -100.0)
        for lo, hi, i, j in _excess_runs(speed, ex, criteria.threshold_db, criteria.merge_gap):
            if j - i + 1 < min_points:
                continue  # one block: order-bin scatter, not a resonance passed
            if j == i and not _has_raised_neighbour(ex, i, 0.5 * criteria.threshold_db):
                # a lone point whose neighbours sit at the baseline: a resonance as
                # narrow as the point spacing would be missed between points anyway,
                # so this is scatter (e.g. a whirl transient beating with the 1x line)
                continue
            k, v = _peak_speed(speed, curve, i, j)
            if any(b[0] <= v <= b[1] for b in bands):
                continue
            freq = float(order) * v / (2 * math.pi)
            kind = classify_velocity(v, freq, predicted, criteria.tolerance)
            r = Resonance(v, float(ex[k]), float(order), freq, kind, f"order {order:g}",
                          res_at(k))
            (edges if at_edge(k) else resonances).append(r)
            bands.append((lo, hi))
    resonances.sort(key=lambda r: r.velocity_rad_s)
    return 10 ** (base_db / 20.0), tuple(resonances), _union(bands), width, tuple(edges)


def plateaus(command_velocity, fs: float, *, min_dwell_s: float = 0.2,
             settle_fraction: float = 0.2) -> list[slice]:
    """Sample ranges where the commanded velocity holds still (a stepped sweep's plateaus).

    Parameters
    ----------
    command_velocity : array_like, shape (n,)
        The ``command_velocity`` channel. [rad/s]
    fs : float
        Sample rate. [Hz]
    min_dwell_s : float
        Shorter holds are ignored. [s]
    settle_fraction : float
        Leading share of each hold dropped, while the drive settles on the new speed. [1]

    Returns
    -------
    list of slice
        One per plateau with a non-zero command, in time order.
    """
    v = np.asarray(command_velocity, dtype=np.float64)
    if v.ndim != 1 or v.size < 2:
        raise ParameterError("command_velocity must be a 1-D array of at least 2 samples")
    if not 0 <= settle_fraction < 1:
        raise ParameterError(f"settle_fraction must be in [0, 1), got {settle_fraction!r}")
    tol = 1e-9 * max(float(np.max(np.abs(v))), 1.0)
    change = np.flatnonzero(np.abs(np.diff(v)) > tol) + 1
    edges = np.concatenate(([0], change, [v.size]))
    out = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if (b - a) / fs >= min_dwell_s and abs(v[a]) > tol:
            out.append(slice(a + int(settle_fraction * (b - a)), b))
    return out


def sweep_resonances(
    x,
    angle,
    command_velocity="command_velocity",
    fs: float | None = None,
    criteria: ResonanceCriteria | None = None,
    *,
    min_dwell_s: float = 0.2,
    settle_fraction: float = 0.2,
    predicted=None,
    unit: str = "",
    channel: str = "",
) -> RunupResult:
    """Resonant velocities and avoid bands of a stepped ``vibration_sweep`` (plateaus).

    The thesis's vibration sweep (section 4.2) holds the drive at a
    series of velocities. Each plateau of ``command_velocity`` (:func:`plateaus`) gives
    one point: the shaft speed measured by the encoder over it (the firmware's step
    timing makes it differ from the command), the RMS level of ``x``, and the order
    amplitudes by :func:`vibelab.spectral.order_analysis` over the whole revolutions of
    the plateau (NaN below one revolution). The points then go through the same
    baseline, band and classification steps as :func:`runup_resonances`; order peaks
    are searched by default and one plateau is enough (a plateau is a steady
    measurement, not one noisy block) provided a neighbouring plateau stands at least
    half the threshold over its baseline too: a peak narrower than the plateau spacing
    could not be located by the sweep, and a lone high point with quiet neighbours is
    scatter (a lightly damped mode's free transient beating with the order line).

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        Vibration [unit], or a :class:`~vibelab.recording.Recording` holding it, the
        angle and the command.
    angle : str or array_like, shape (n,)
        Encoder angle on the same clock [rad]; with a Recording, its name.
    command_velocity : str or array_like, shape (n,)
        Commanded velocity, same clock [rad/s]; with a Recording, its name (default
        ``"command_velocity"``).
    fs : float or str, optional
        Sample rate of an array (required) [Hz]; with a Recording, None (its rate) or
        the vibration channel's name (instead of ``channel``).
    criteria : ResonanceCriteria, optional
        Orders, baseline, threshold, merging and classification tolerance; default
        ``ResonanceCriteria()`` (``order_peaks=None`` is on here).
    min_dwell_s : float
        Shorter holds of the command are not plateaus (:func:`plateaus`). [s]
    settle_fraction : float
        Leading share of each plateau dropped while the drive settles. [1]
    predicted : DriveModes, optional
        Predicted modes of the rig, to classify each resonance against.
    unit : str
        Unit of an array ``x`` (a Recording's channel has its own).
    channel : str
        Name of ``x`` (kept in ``parameters["channel"]``); with a Recording, the
        vibration channel taken.

    Returns
    -------
    RunupResult
        One point per plateau (plateaus at one speed merged); ``speed_resolution_rad_s``
        is None.
    """
    angle = named_channel(x, angle, "angle")
    command_velocity = named_channel(x, command_velocity, "command_velocity")
    x, fs, channel, unit = channel_input(x, fs, channel, unit)
    c = _band_criteria(criteria)
    order_peaks = c.order_peaks is None or c.order_peaks  # None: on for plateaus
    xv = np.asarray(x, dtype=np.float64)
    th = np.asarray(angle, dtype=np.float64)
    if xv.shape != th.shape or xv.shape != np.shape(command_velocity):
        raise ParameterError("x, angle and command_velocity must have the same length")
    segs = plateaus(command_velocity, fs, min_dwell_s=min_dwell_s,
                    settle_fraction=settle_fraction)
    orders_arr = np.array(c.orders)
    speed, level, amps, floors = [], [], [], []
    for seg in segs:
        n = seg.stop - seg.start
        turned = th[seg.stop - 1] - th[seg.start]
        spd = abs(turned) / ((n - 1) / fs)
        xs = xv[seg] - xv[seg].mean()
        revs = int(abs(turned) / (2 * math.pi))
        a = f = np.full(orders_arr.size, np.nan)
        if revs >= 1 and np.all(np.abs(orders_arr * revs - np.round(orders_arr * revs)) < 1e-9):
            try:
                res = sp.order_analysis(xs, th[seg], fs, orders=orders_arr,
                                        revs_per_block=revs, overlap=0.0,
                                        min_speed=0.5 * spd)
                a = np.median(res.amplitudes, axis=0)
                f = np.median(_order_noise_floor(res.order_spectra,
                                                 np.round(orders_arr * revs)), axis=0)
            except ParameterError:
                pass
        speed.append(spd)
        level.append(math.sqrt(float(np.mean(xs**2))))
        amps.append(a)
        floors.append(f)
    if len(speed) < 5:
        raise ParameterError(
            f"only {len(speed)} plateaus of at least {min_dwell_s:g} s in the command",
            hint="a stepped sweep needs 5 or more; use runup_resonances for a ramp",
        )
    idx = np.argsort(speed)
    speed, level, amps, floors = _merge_equal_speeds(
        np.array(speed)[idx], np.array(level)[idx], np.array(amps)[idx],
        np.array(floors)[idx], tolerance=c.merge_tolerance)
    base, resonances, bands, width, edges = _resonances(
        speed, level, np.nan_to_num(amps, nan=0.0), np.nan_to_num(floors, nan=np.inf),
        orders_arr, c, order_peaks=order_peaks, predicted=predicted, min_points=1)
    return RunupResult(
        speed, level, base, orders_arr, amps, resonances, bands, c.threshold_db, unit,
        {"fs": float(fs), "method": "plateaus", "n_plateaus": len(segs),
         "min_dwell_s": min_dwell_s, "settle_fraction": settle_fraction,
         "baseline_points": width, **_criteria_parameters(c), "order_peaks": order_peaks,
         "criteria": c, "channel": channel},
        edge_maxima=edges,
    )
