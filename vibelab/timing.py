"""Timing diagnostics for sampled time columns and timestamp channels.

The thesis found timing errors when logging at 1 kHz (Cloutier 2014, section 5.1.1):
a software-timed loop does not sample uniformly. Before a time column is turned
into one sample rate, :func:`check_timing` measures how far it is from a uniform
clock, so nothing non-uniform is silently averaged into an ``fs``.
Re-exported as :func:`vibelab.io.check_timing`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from fractions import Fraction

import numpy as np

from .errors import TimebaseError

__all__ = ["TimingReport", "check_timing"]

# A step longer than this many median steps is a gap (dropped samples), not jitter.
_GAP_FACTOR = 1.5
# More sample slots than this (2^53, where float64 stops counting whole numbers) between
# the first and the last timestamp: the column is damaged, not a clock with gaps.
_MAX_SLOTS = float(2**53)


@dataclass(frozen=True)
class TimingReport:
    """What :func:`check_timing` found. Times in [s], rates in [Hz]."""

    samples: int  #: number of timestamps
    fs_hz: float  #: mean sample rate: least-squares clock fit, exact for ticked clocks [Hz]
    dt_s: float  #: median step [s]
    jitter_rms_s: float  #: RMS deviation of the timestamps from the fitted clock [s]
    jitter_max_s: float  #: largest such deviation [s]
    gaps: tuple = field(default_factory=tuple)  #: (index, time [s], missing samples) per gap
    dropped_samples: int = 0  #: total samples missing in the gaps
    non_monotonic_steps: int = 0  #: steps with dt <= 0: ``repeated + backward``
    #: fitted rate vs the nominal (or median) rate [ppm]; 0 when the difference is within
    #: what the timestamps' resolution and jitter explain (``drift_limit_ppm``)
    drift_ppm: float = 0.0
    tolerance_s: float = 0.0  #: the deviation allowed for a uniform clock [s]
    uniform: bool = True  #: no gaps, no backward steps, jitter within tolerance
    repeated_timestamps: int = 0  #: steps with dt == 0 (a timestamp written twice)
    backward_steps: int = 0  #: steps with dt < 0 (time going back)
    #: the smallest drift the timestamps resolve [ppm]: a rate difference below it is the
    #: printed resolution's or the jitter's, not the clock's
    drift_limit_ppm: float = 0.0

    def summary(self) -> str:
        """One line for people: rate, jitter, gaps, repeated and backward steps, drift."""
        state = "uniform" if self.uniform else "NOT uniform"
        return (
            f"{state}: fs {self.fs_hz:.6g} Hz, jitter rms {self.jitter_rms_s:.3g} s "
            f"(max {self.jitter_max_s:.3g} s), {len(self.gaps)} gap(s) / "
            f"{self.dropped_samples} dropped sample(s), {self.repeated_timestamps} repeated "
            f"timestamp(s), {self.backward_steps} backward step(s), {self.drift_text()}"
        )

    def drift_text(self) -> str:
        """``"drift 100 ppm"``, or the resolution it is below (``"drift below 40 ppm, the
        timestamps' resolution"``)."""
        if self.drift_ppm == 0.0 and self.drift_limit_ppm > 0:
            return f"drift below {self.drift_limit_ppm:.3g} ppm (the timestamps' resolution)"
        return f"drift {self.drift_ppm:.3g} ppm"

    def to_dict(self) -> dict:
        """JSON-ready dict (gaps as lists)."""
        out = asdict(self)
        out["gaps"] = [list(g) for g in self.gaps]
        return out


def _simplest_between(lo: Fraction, hi: Fraction) -> Fraction:
    """The rational with the smallest denominator in ``[lo, hi]`` (``0 < lo <= hi``).

    Continued-fraction descent (the Stern-Brocot tree): take the common integer part and
    recurse on the reciprocals of what is left.
    """
    if lo <= 0:
        return Fraction(0)
    whole = lo.numerator // lo.denominator
    if Fraction(whole) == lo or whole + 1 <= hi:
        return Fraction(whole if Fraction(whole) == lo else whole + 1)
    # lo and hi share the integer part ``whole``; recurse on 1 / (x - whole), reversed.
    return whole + 1 / _simplest_between(1 / (hi - whole), 1 / (lo - whole))


def check_timing(time, *, fs_nominal=None, rtol=0.01, atol=0.0, max_gaps_listed=100,
                 span_s: Fraction | None = None, tick_s: Fraction | None = None):
    """Measure how far a time column is from a uniform sample clock.

    Parameters
    ----------
    time : array_like, shape (n,)
        Timestamps. [s] (``datetime64`` values are converted to seconds from the first.)
    fs_nominal : float, optional
        The rate the acquisition was set to, for the drift figure. [Hz]
    rtol : float
        Allowed deviation from the fitted clock, as a fraction of one sample step.
    atol : float
        Extra allowed deviation, e.g. half the last printed digit of a text file. [s]
    max_gaps_listed : int
        How many gaps to list individually (all are counted).
    span_s : fractions.Fraction, optional
        The exact time from the first to the last timestamp, when the clock is integer
        ticks (TDMS timestamps count 2^-64 s; ``datetime64`` values are used exactly
        without it). [s]
    tick_s : fractions.Fraction, optional
        The resolution of those ticks, with ``span_s``. [s]

    Returns
    -------
    TimingReport

    Notes
    -----
    The clock is fitted as ``t_k = t0 + dt * m_k`` by least squares, where ``m_k``
    counts the nominal sample slots (a gap of ``g`` missing samples advances
    ``m`` by ``g + 1``), so gaps do not bias the rate. Jitter is the residual of
    that fit. Drift is ``(dt_ref / dt_fit - 1) * 1e6`` with ``dt_ref = 1/fs_nominal``
    when given, else the median step.

    A step ``dt = 0`` is a repeated timestamp, ``dt < 0`` a backward step; both make
    the clock not uniform (``non_monotonic_steps`` counts the two together).

    Drift is reported only beyond what the timestamps resolve. Each timestamp lies within
    ``r = jitter_max + atol + tick`` of the fitted clock, so one step (the median) is
    known to ``2 r`` and the fitted step to ``2 r / m`` (``m`` the slots spanned):
    ``drift_limit_ppm = 1e6 * u / dt_fit`` with ``u = 2 r`` against the median and
    ``u = 2 r / m`` against ``fs_nominal``. A drift within it is 0 (a median step of a
    column printed to 1 us is the rounding, not the clock).

    When the timestamps are integer ticks (``datetime64``, or ``span_s`` given) and the
    clock is uniform, the rate is computed from integers, not from a float fit of seconds
    (which is a few ulps off: 999.9999999999998 for a 1 kHz clock). Each timestamp is
    within ``r = max(tick, largest fit residual)`` of the true clock (the residual covers
    writers that convert through float, as nptdms and LabVIEW do), so the sample step
    lies in ``[(span - 2r) / (n - 1), (span + 2r) / (n - 1)]``; the step reported is the
    simplest rational number in that interval (fewest digits, by continued fractions),
    and ``fs`` is its reciprocal rounded once to float64. A clock set to 1 kHz, 3 kHz or
    2^-14 s gives exactly that rate, and a clock that is not round moves by less than its
    timestamps can resolve.
    """
    t = np.asarray(time)
    if np.issubdtype(t.dtype, np.datetime64):
        if t.size >= 2 and span_s is None and not np.isnat(t[0]) and not np.isnat(t[-1]):
            unit, count = np.datetime_data(t.dtype)
            per_tick = Fraction(int(np.timedelta64(count, unit) / np.timedelta64(1, "ns")), 10**9)
            span_s = (int(t[-1].astype(np.int64)) - int(t[0].astype(np.int64))) * per_tick
            tick_s = per_tick
        t = (t - t[0]) / np.timedelta64(1, "ns") * 1e-9
    t = np.asarray(t, dtype=np.float64).ravel()
    if t.size < 2:
        raise TimebaseError(
            f"a time column needs at least 2 samples to give a rate, got {t.size}",
            hint="pass the sample rate with fs=",
        )
    if not np.all(np.isfinite(t)):
        bad = int(np.count_nonzero(~np.isfinite(t)))
        raise TimebaseError(
            f"the time column holds {bad} non-finite value(s) (first at sample "
            f"{int(np.flatnonzero(~np.isfinite(t))[0])})",
            hint="a time cell is damaged or out of range; fix it, or pass the sample rate "
                 "with fs= (--fs HZ)",
        )
    with np.errstate(over="ignore", invalid="ignore"):
        steps = np.diff(t)
    if not np.all(np.isfinite(steps)):
        raise TimebaseError(
            "the time column jumps by more than float64 can hold (from about "
            f"{float(np.min(t)):.3g} s to {float(np.max(t)):.3g} s)",
            hint="a time cell is damaged or mistyped; fix it, or pass the sample rate "
                 "with fs= (--fs HZ) if the file has no usable time column",
        )
    forward = steps[steps > 0]
    if forward.size == 0:
        raise TimebaseError(
            "the time column never increases",
            hint="it cannot be a clock; pass the sample rate with fs= (--fs HZ)",
        )
    with np.errstate(over="ignore"):  # the median of two steps near 1e308 sums them
        dt_median = float(np.median(forward))
    if not np.isfinite(dt_median):
        dt_median = float(np.sort(forward)[forward.size // 2])
    repeated = int(np.count_nonzero(steps == 0))
    backward = int(np.count_nonzero(steps < 0))
    non_monotonic = repeated + backward

    # Nominal slots per step: 1 for a normal step, g+1 across a gap of g samples.
    with np.errstate(over="ignore"):
        ratio = steps / dt_median
    slots = np.where(steps > _GAP_FACTOR * dt_median, np.rint(ratio), 1.0)
    with np.errstate(over="ignore"):
        total = float(np.sum(slots))
    if not (np.isfinite(total) and total <= _MAX_SLOTS):
        worst = int(np.argmax(steps))
        raise TimebaseError(
            f"the time column jumps by {float(steps[worst]):.3g} s at sample {worst + 1}, "
            f"{float(ratio[worst]):.3g} steps of {dt_median:.3g} s: more samples than any "
            "file holds went missing, so it is not a clock",
            hint="a time cell is damaged or mistyped; fix it, or pass the sample rate "
                 "with fs= (--fs HZ)",
        )
    gap_idx = np.flatnonzero(slots > 1)
    missing = slots[gap_idx] - 1
    m = np.concatenate(([0.0], np.cumsum(slots)))
    with np.errstate(over="ignore", invalid="ignore"):
        m_mean = m.mean()
        t_mean = t.mean()
        dm = m - m_mean
        dt_fit = float(np.dot(dm, t - t_mean) / np.dot(dm, dm))
        residual = t - (t_mean + dt_fit * dm)
        jitter_rms = float(np.sqrt(np.mean(residual**2)))
        jitter_max = float(np.max(np.abs(residual)))
    if not (np.isfinite(dt_fit) and np.isfinite(jitter_rms)):
        raise TimebaseError(
            "the time column's values are too large to fit a clock to (from "
            f"{float(np.min(t)):.3g} s to {float(np.max(t)):.3g} s)",
            hint="a time cell is damaged or mistyped; fix it, or pass the sample rate "
                 "with fs= (--fs HZ)",
        )
    dt_ref = 1.0 / fs_nominal if fs_nominal else dt_median
    drift_ppm = float((dt_ref / dt_fit - 1.0) * 1e6) if dt_fit > 0 else float("nan")
    # what the timestamps resolve: each is within r of the clock, so a step is known
    # to 2 r, the fitted step to 2 r over the slots spanned (plus float rounding)
    r = jitter_max + float(atol) + float(tick_s or 0)
    spread = 2.0 * r / (max(float(m[-1]), 1.0) if fs_nominal else 1.0)
    spread += 4 * np.finfo(float).eps * dt_ref
    drift_limit = float(spread / dt_fit * 1e6) if dt_fit > 0 else float("nan")
    if np.isfinite(drift_ppm) and abs(dt_ref - dt_fit) <= spread:
        drift_ppm = 0.0
    tolerance = rtol * dt_median + atol
    gaps = tuple(
        (int(i + 1), float(t[i + 1]), int(g))
        for i, g in zip(gap_idx[:max_gaps_listed], missing[:max_gaps_listed], strict=False)
    )
    uniform = bool(gap_idx.size == 0 and non_monotonic == 0 and jitter_max <= tolerance)
    fs_hz = 1.0 / dt_fit if dt_fit > 0 else float("nan")
    if uniform and span_s is not None and span_s > 0:
        r = max(Fraction(tick_s or 0), Fraction(jitter_max))
        steps_n = t.size - 1
        step = _simplest_between((span_s - 2 * r) / steps_n, (span_s + 2 * r) / steps_n)
        if step > 0:
            fs_hz = float(1 / step)
    return TimingReport(
        samples=int(t.size),
        fs_hz=fs_hz,
        dt_s=dt_median,
        jitter_rms_s=jitter_rms,
        jitter_max_s=jitter_max,
        gaps=gaps,
        dropped_samples=int(missing.sum()),
        non_monotonic_steps=non_monotonic,
        drift_ppm=drift_ppm,
        tolerance_s=float(tolerance),
        uniform=uniform,
        repeated_timestamps=repeated,
        backward_steps=backward,
        drift_limit_ppm=drift_limit,
    )
