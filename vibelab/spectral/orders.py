"""Labelled excitation lines (left out of peak picking) and computed order tracking of a run-up.

The lines of a stepper drive (its step rate, shaft orders, microsteps) are made above
this layer, by :mod:`vibelab.modal.excitation`; :class:`ExcitationLines` holds any lines.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .._display import Summarised, Summary
from .._validation import (
    channel_input,
    named_channel,
)
from .._validation import check_fs as _check_fs
from .._validation import check_signal as _check_signal
from ..errors import ParameterError
from ..signal import butter_filter
from .estimators import _frozen, _window, _window_name

__all__ = ["ExcitationLines", "OrderResult", "order_analysis"]


# --------------------------------------------------------------------------- excitation
@dataclass(frozen=True, eq=False, repr=False)
class ExcitationLines(Summarised):
    """Frequencies a drive excites at one shaft speed, each with a label and a kind.

    Made for a stepper by :func:`vibelab.modal.excitation.excitation_lines` (and
    :func:`~vibelab.modal.excitation.drive_lines`); left out of the peak search by
    :class:`~vibelab.spectral.PeakCriteria` ``exclude=``.

    Attributes
    ----------
    frequencies : ndarray
        Line frequencies, ascending. [Hz]
    labels : tuple of str
        ``"1x"``, ``"2x"`` (shaft orders), ``"electrical"``, ``"full-step"``,
        ``"full-step x2"``, ``"microstep"``...
    kinds : tuple of str
        ``"order"``, ``"electrical"``, ``"step"`` or ``"microstep"`` per line.
    shaft_speed : float
        Shaft speed. [rad/s]
    parameters : mapping
    """

    frequencies: np.ndarray
    labels: tuple
    kinds: tuple
    shaft_speed: float
    parameters: Mapping = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "frequencies", _frozen(self.frequencies, np.float64))
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))

    def __len__(self):
        return self.frequencies.size

    def near(self, frequency_hz: float, tolerance_hz: float) -> str | None:
        """Label of the line within ``tolerance_hz`` of ``frequency_hz`` (closest), or None.

        Parameters
        ----------
        frequency_hz : float
            Frequency to look up (e.g. a spectral peak). [Hz]
        tolerance_hz : float
            Largest distance from the closest line that still counts (inclusive). [Hz]

        Returns
        -------
        str or None
            The :attr:`labels` entry of the closest line (``"1x"``, ``"full-step"``...),
            or None when it is farther than ``tolerance_hz`` or there are no lines.
        """
        if self.frequencies.size == 0:
            return None
        d = np.abs(self.frequencies - frequency_hz)
        i = int(np.argmin(d))
        return self.labels[i] if d[i] <= tolerance_hz else None

    def _summary(self) -> Summary:
        rows = [(f, lab, k) for f, lab, k in zip(self.frequencies, self.labels, self.kinds,
                                                  strict=True)]
        return Summary(f"ExcitationLines at {self.shaft_speed:.4g} rad/s",
                       [("lines", len(rows))], ("frequency [Hz]", "label", "kind"), rows)

    def to_frame(self):
        """DataFrame with ``frequency_hz``, ``label``, ``kind``."""
        import pandas as pd

        return pd.DataFrame({"frequency_hz": self.frequencies, "label": list(self.labels),
                             "kind": list(self.kinds)})

    def plot(self, ax=None):
        """Vertical lines on ``ax`` (new figure if None); returns the axes.

        One dotted line per excitation frequency [Hz], labelled at the top; meant to be
        drawn over a spectrum plotted on the same axes.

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
        from ..plot.spectra import excitation_plot

        return excitation_plot(self, ax=ax)
@dataclass(frozen=True, eq=False, repr=False)
class OrderResult(Summarised):
    """Order amplitudes and overall level against shaft speed (one row per block).

    Attributes
    ----------
    time : ndarray, shape (n_blocks,)
        Block centre times from the first sample. [s]
    speed : ndarray, shape (n_blocks,)
        Mean shaft speed over each block. [rad/s]
    orders : ndarray, shape (n_orders,)
        The orders asked for. [1]
    amplitudes : ndarray, shape (n_blocks, n_orders)
        Order amplitudes in ``unit``, ``scaling`` peak or rms.
    overall : ndarray, shape (n_blocks,)
        RMS of the (mean-removed) signal over each block's time span. [unit]
    order_axis : ndarray, shape (n_bins,)
        Orders of the full order spectra. [1]
    order_spectra : ndarray, shape (n_blocks, n_bins)
        Full order amplitude spectra. [unit]
    channel, unit, scaling, window : str
    parameters : mapping
        ``samples_per_rev``, ``revs_per_block``, ``overlap``, ``min_speed``...
    """

    time: np.ndarray
    speed: np.ndarray
    orders: np.ndarray
    amplitudes: np.ndarray
    overall: np.ndarray
    order_axis: np.ndarray
    order_spectra: np.ndarray
    channel: str
    unit: str
    scaling: str
    window: str
    parameters: Mapping = field(default_factory=dict)

    def __post_init__(self):
        for name in ("time", "speed", "orders", "amplitudes", "overall", "order_axis",
                     "order_spectra"):
            object.__setattr__(self, name, _frozen(getattr(self, name), np.float64))
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))

    @property
    def speed_hz(self) -> np.ndarray:
        """Shaft speed in rev/s (= the frequency of order 1). [Hz]"""
        return self.speed / (2.0 * math.pi)

    def _summary(self) -> Summary:
        rows = []
        for j, o in enumerate(self.orders):
            a = self.amplitudes[:, j]
            k = int(np.argmax(a)) if a.size else None
            rows.append((o, None if k is None else a[k],
                         None if k is None else self.speed[k]))
        facts = [("blocks", self.speed.size), ("scaling", self.scaling)]
        if self.speed.size:
            facts.append(("speed [rad/s]", f"{self.speed.min():.4g}..{self.speed.max():.4g}"))
        return Summary(f"OrderResult of {self.channel or '(unnamed)'} [{self.unit or '1'}]",
                       facts, ("order", f"max amplitude [{self.unit or '1'}]",
                               "at speed [rad/s]"), rows)

    def to_frame(self):
        """One row per block: ``time_s``, ``speed_rad_s``, ``overall``, ``order_<o>``."""
        import pandas as pd

        cols = {"time_s": self.time, "speed_rad_s": self.speed, "overall": self.overall}
        for j, o in enumerate(self.orders):
            cols[f"order_{o:g}"] = self.amplitudes[:, j]
        df = pd.DataFrame(cols)
        df.attrs.update(channel=self.channel, unit=self.unit, scaling=self.scaling,
                        parameters=dict(self.parameters))
        return df

    def plot(self, ax=None):
        """Order amplitudes and overall level against shaft speed; returns the axes.

        The overall RMS and each order's amplitude in [unit] against the block shaft
        speed [rad/s], on linear axes.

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
        from ..plot.spectra import orders_plot

        return orders_plot(self, ax=ax)


def order_analysis(x, angle, fs=None, *, orders=(1, 2, 3), revs_per_block=8, overlap=0.5,
                   samples_per_rev=None, min_speed=None, window="hann", scaling="peak",
                   channel="", unit="") -> OrderResult:
    """Computed order tracking of a run-up with the encoder angle as the tachometer.

    Parameters
    ----------
    x : Recording or array_like, shape (n,)
        Vibration channel (e.g. ``accel_bearing_y``), or a
        :class:`~vibelab.recording.Recording` holding it (named by ``channel``). [unit]
    angle : str or array_like, shape (n,)
        Shaft angle on the same clock (encoder, quantised is fine); it must move in one
        direction overall; with a Recording, its channel's name. [rad]
    fs : float, optional
        Sample rate of an array (required); a Recording has its own. [Hz]
    orders : sequence of float
        Orders to report; each ``order * revs_per_block`` must be an integer (a bin).
    revs_per_block : int
        Revolutions per analysis block; the order resolution is ``1 / revs_per_block``.
    overlap : float
        Block overlap fraction in [0, 1).
    samples_per_rev : int, optional
        Angle-domain samples per revolution; default a power of two at least
        ``fs / n_min`` (no down-sampling at the slowest analysed speed ``n_min`` [rev/s])
        and at least 8 x the highest order.
    min_speed : float, optional
        Blocks slower than this are dropped; default 5 % of the top speed. [rad/s]
    window : str
        Block window; ``"hann"``.
    scaling : {"peak", "rms"}
        Order amplitude scaling.
    channel, unit : str
        With an array, carried into the result. With a Recording, ``channel`` names the
        channel (when ``fs`` does not) and ``unit`` is the channel's (leave it "").

    Returns
    -------
    OrderResult

    Notes
    -----
    The angle is smoothed (zero-phase 2nd-order Butterworth at ``fs / 20``) to undo the
    count staircase, made monotonic, and inverted to ``t(theta)``; ``x`` is then
    resampled (cubic spline) at equal angle steps ``2 pi / samples_per_rev``. In the
    angle domain an order is a fixed "frequency", so each block's Hann-windowed FFT
    gives order amplitudes ``2 |X_k| / sum(w)`` at ``k = order * revs_per_block``
    without the smearing a time-domain FFT has during a run-up. Content above
    ``samples_per_rev / 2`` orders is low-pass filtered out before resampling when the
    angle-domain rate at ``n_min`` is below ``fs``.

    References
    ----------
    .. [1] K. R. Fyfe and E. D. S. Munck, "Analysis of computed order tracking",
       Mech. Syst. Signal Process. 11(2), 187-205, 1997.
    """
    angle = named_channel(x, angle, "angle")
    x, fs, channel, unit = channel_input(x, fs, channel, unit)
    fs = _check_fs(fs)
    x = _check_signal(x)
    theta = _check_signal(angle, "angle")
    if theta.size != x.size:
        raise ParameterError(f"angle has {theta.size} samples and x {x.size}; they must match")
    if scaling not in ("peak", "rms"):
        raise ParameterError(f"scaling must be 'peak' or 'rms', got {scaling!r}")
    if not 0 <= overlap < 1:
        raise ParameterError(f"overlap must be in [0, 1), got {overlap}")
    revs_per_block = int(revs_per_block)
    if revs_per_block < 1:
        raise ParameterError(f"revs_per_block must be >= 1, got {revs_per_block}")
    orders = np.atleast_1d(np.asarray(orders, dtype=np.float64))
    bins = orders * revs_per_block
    if np.any(orders <= 0) or np.any(np.abs(bins - np.round(bins)) > 1e-9):
        raise ParameterError(
            f"orders {orders.tolist()} must be positive multiples of 1/revs_per_block "
            f"(1/{revs_per_block})",
            hint="choose revs_per_block so that order * revs_per_block is an integer",
        )
    bins = np.round(bins).astype(int)

    theta = theta - theta[0]
    if theta[-1] < 0:
        theta = -theta
    t = np.arange(x.size) / fs
    smooth = butter_filter(theta, fs, fs / 20.0, order=2)
    mono = np.maximum.accumulate(smooth)
    keep = np.concatenate(([True], np.diff(mono) > 0))
    th_k, t_k = mono[keep], t[keep]
    total_rev = (th_k[-1] - th_k[0]) / (2 * math.pi)
    if th_k.size < 4 or total_rev < revs_per_block:
        raise ParameterError(
            f"the shaft turns {total_rev:.3g} rev; a block needs {revs_per_block}",
            hint="use a longer run-up or fewer revs_per_block",
        )
    inst = np.gradient(smooth, 1.0 / fs)
    top = float(np.percentile(np.abs(inst), 99.5))
    min_speed = 0.05 * top if min_speed is None else float(min_speed)
    if min_speed <= 0:
        raise ParameterError(f"min_speed must be > 0 rad/s, got {min_speed}")
    n_min = min_speed / (2 * math.pi)
    if samples_per_rev is None:
        need = max(8.0 * orders.max(), fs / n_min)
        samples_per_rev = int(2 ** math.ceil(math.log2(need)))
        samples_per_rev = min(samples_per_rev, 2**16)
    samples_per_rev = int(samples_per_rev)
    if samples_per_rev < 2 * orders.max() + 2:
        raise ParameterError(
            f"samples_per_rev ({samples_per_rev}) too small for order {orders.max():g}",
            hint="use at least 2 * max(orders) + 2",
        )
    xs = x - x.mean()
    angle_rate_min = samples_per_rev * n_min
    if angle_rate_min < fs:
        cut = 0.4 * angle_rate_min
        if cut < fs / 2:
            xs = butter_filter(xs, fs, cut, order=4)
    from scipy.interpolate import CubicSpline

    dtheta = 2 * math.pi / samples_per_rev
    grid = np.arange(th_k[0], th_k[-1], dtheta)
    t_grid = np.interp(grid, th_k, t_k)
    x_grid = CubicSpline(t, xs)(t_grid)
    block = revs_per_block * samples_per_rev
    hop = max(1, int(round(block * (1 - overlap))))
    if grid.size < block:
        raise ParameterError("record shorter than one block", hint="lower revs_per_block")
    starts = np.arange(0, grid.size - block + 1, hop)
    w = _window(window, block)
    gain = w.sum() / 2.0
    rows, times, speeds, overall = [], [], [], []
    for s in starts:
        ta, tb = t_grid[s], t_grid[s + block - 1]
        if tb <= ta:
            continue
        spd = (block - 1) * dtheta / (tb - ta)
        if spd < min_speed:
            continue
        seg = x_grid[s : s + block]
        spec = np.abs(np.fft.rfft((seg - seg.mean()) * w)) / gain
        if scaling == "rms":
            spec = spec / math.sqrt(2.0)
        rows.append(spec)
        times.append(0.5 * (ta + tb))
        speeds.append(spd)
        ia, ib = int(math.ceil(ta * fs)), int(math.floor(tb * fs)) + 1
        raw = x[ia:ib] - x[ia:ib].mean()
        overall.append(math.sqrt(float(np.mean(raw**2))) if raw.size else float("nan"))
    if not rows:
        raise ParameterError(
            f"no block reaches min_speed {min_speed:g} rad/s", hint="lower min_speed"
        )
    spectra = np.array(rows)
    sign = 1.0 if angle[-1] >= angle[0] else -1.0
    return OrderResult(
        np.array(times), sign * np.array(speeds), orders, spectra[:, bins], np.array(overall),
        np.arange(spectra.shape[1]) / revs_per_block, spectra, channel, unit, scaling,
        _window_name(window),
        {"fs": fs, "samples_per_rev": samples_per_rev, "revs_per_block": revs_per_block,
         "overlap": overlap, "min_speed": min_speed},
    )
