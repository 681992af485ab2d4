"""Firmware timing and the feed-forward controller (FFC): pulse trains, FFC programs.

The step interval for a set-point velocity ``omega`` is ``alpha / omega`` with ``alpha``
the angle of one pulse (a full step ``2 pi / 200`` or a microstep). The ATmega waits
that long with a timer of finite resolution and spends a constant time in its loop on
every pulse, so the real interval is longer and the real velocity falls short of the
set-point at high speed (thesis Table 5-1, section 5.1.3): see :func:`realise_intervals`
and :func:`achieved_velocity`. :class:`FfcProgram` composes constant velocity, N steps,
linear ramps and jumps; :class:`PulseTrain` holds the STEP/DIR pulses with the commanded
velocity that produced them.

References
----------
J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014: sections 4.1.3, 4.2 and 5.1.3,
Table 5-1.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...errors import ParameterError

__all__ = [
    "FirmwareTiming",
    "PulseTrain",
    "FfcProgram",
    "pulse_angle",
    "realise_intervals",
    "achieved_velocity",
    "ffc_constant_velocity",
    "ffc_steps",
    "ffc_ramp",
    "ffc_jump",
    "ramp_pulse_times",
    "concatenate_trains",
]


def _positive(name, value, *, allow_zero=False):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        need = ">= 0" if allow_zero else "> 0"
        raise ParameterError(f"{name} must be finite and {need}, got {value!r}")
    return v


def _finite(name, value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    return v


#: Longest pulse interval a set-point may ask for [s]: slower than one pulse in ~11 days
#: is not a velocity the firmware can time (its 16-bit timer overflows long before).
_MAX_PULSE_INTERVAL_S = 1e6


def _set_point(name, value, alpha):
    """A signed velocity set-point: 0, or one whose pulse interval is finite."""
    v = _finite(name, value)
    if v != 0.0 and not alpha / abs(v) <= _MAX_PULSE_INTERVAL_S:
        raise ParameterError(
            f"{name} = {v!r} rad/s is too slow to issue pulses (one every "
            f"{alpha / abs(v):.3g} s)",
            hint="use 0 (rest) for a stopped motor",
        )
    return v


# --------------------------------------------------------------------------- timing
@dataclass(frozen=True)
class FirmwareTiming:
    """Timing of the microcontroller that issues the pulses.

    Parameters
    ----------
    timer_resolution_s : float
        Resolution of the timer the delays are counted in. [s] 4 us is Arduino's
        ``micros()`` on a 16 MHz AVR (on the thesis's 8 MHz ATmega328 it would
        be 8 us). ``0`` means exact delays.
    loop_overhead_s : float
        Time the loop spends per pulse on top of the delay (computing the next delay,
        toggling the STEP pin, polling I2C). [s] The default 18 us is the
        least-squares fit of this model (with 4 us rounding) to thesis Table 5-1:
        residuals below 0.025 rad/s at every set-point up to 40 rad/s.

    Notes
    -----
    A requested interval ``T`` is realised as ``q round(T / q) + t_o``
    (:func:`realise_intervals`); :meth:`ideal` gives exact timing (``q = t_o = 0``).
    """

    timer_resolution_s: float = 4e-6
    loop_overhead_s: float = 18e-6

    def __post_init__(self):
        _positive("timer_resolution_s", self.timer_resolution_s, allow_zero=True)
        _positive("loop_overhead_s", self.loop_overhead_s, allow_zero=True)

    @classmethod
    def ideal(cls) -> FirmwareTiming:
        """Exact timing: no timer quantisation and no loop overhead."""
        return cls(timer_resolution_s=0.0, loop_overhead_s=0.0)


def pulse_angle(steps_per_rev: int, microsteps: int = 1) -> float:
    """Motor angle of one STEP pulse. [rad]

    Parameters
    ----------
    steps_per_rev : int
        Full steps per revolution (200 for a 1.8 deg hybrid stepper).
    microsteps : int
        Microsteps per full step set on the driver (1, 2, 8, 16).

    Returns
    -------
    float
        ``2 pi / (steps_per_rev * microsteps)``. [rad]
    """
    spr = _whole("steps_per_rev", steps_per_rev)
    micro = _whole("microsteps", microsteps)
    return 2.0 * math.pi / (spr * micro)


def _whole(name, value) -> int:
    """A positive whole number (``int(2.5)`` would silently be 2)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = float("nan")
    if isinstance(value, bool) or not (math.isfinite(v) and v.is_integer() and v > 0):
        raise ParameterError(f"{name} must be a positive whole number, got {value!r}")
    return int(v)


def realise_intervals(intervals, timing: FirmwareTiming = FirmwareTiming()) -> np.ndarray:
    """Intervals the firmware really produces for requested intervals. [s]

    Parameters
    ----------
    intervals : array_like
        Requested pulse intervals (or delays). [s]
    timing : FirmwareTiming
        Timer resolution and loop overhead.

    Returns
    -------
    ndarray
        ``q round(T / q) + t_o`` (``T + t_o`` when ``q = 0``). [s]

    Notes
    -----
    The FFC computes each delay from its set-point, waits it out on a timer counting
    in ticks of ``q`` and then spends ``t_o`` in the rest of its loop, so the pulse
    period is ``q round(T/q) + t_o`` and the velocity ``alpha / (q round(T/q) + t_o)``:
    the shortfall ``omega^2 t_o / alpha`` grows with the square of the set-point
    (thesis section 5.1.3, Table 5-1: "the decrease in the delay makes the calculation
    time affect the actual operating velocity").
    """
    t = np.asarray(intervals, dtype=np.float64)
    if np.any(~np.isfinite(t)) or np.any(t < 0):
        raise ParameterError("intervals must be finite and >= 0 [s]")
    q = timing.timer_resolution_s
    if q > 0:
        t = q * np.round(t / q)
    return t + timing.loop_overhead_s


def achieved_velocity(velocity, alpha: float, timing: FirmwareTiming = FirmwareTiming()):
    """Velocity the FFC really commands for a constant set-point. [rad/s]

    Parameters
    ----------
    velocity : array_like
        Set-point velocity, signed. [rad/s]
    alpha : float
        Angle of one pulse (:func:`pulse_angle`). [rad]
    timing : FirmwareTiming
        Timer resolution and loop overhead.

    Returns
    -------
    ndarray
        ``sign(omega) alpha / realise(alpha / |omega|)``; 0 where ``omega = 0``. [rad/s]

    References
    ----------
    Cloutier 2014, Table 5-1 and eq. 5.1 (measured vs FFC velocity).
    """
    v = np.asarray(velocity, dtype=np.float64)
    mag = np.abs(v)
    out = np.zeros_like(mag)
    nz = mag > 0
    out[nz] = alpha / realise_intervals(alpha / mag[nz], timing)
    return np.sign(v) * out


# --------------------------------------------------------------------------- pulse train
@dataclass(frozen=True, eq=False)
class PulseTrain:
    """STEP/DIR pulses with the commanded velocity that produced them.

    Attributes
    ----------
    times : ndarray
        Pulse times, sorted. [s]
    directions : ndarray
        +1 or -1 per pulse (the DIR pin).
    command_times, command_velocity : ndarray
        The commanded (set-point) velocity, piecewise constant: ``command_velocity[i]``
        holds from ``command_times[i]`` to the next knot; 0 before the first. [s], [rad/s]
    alpha : float
        Motor angle of one pulse. [rad]
    t_end : float
        When the program ends. [s]
    """

    times: np.ndarray
    directions: np.ndarray
    command_times: np.ndarray
    command_velocity: np.ndarray
    alpha: float
    t_end: float

    def __post_init__(self):
        t = np.asarray(self.times, dtype=np.float64)
        d = np.asarray(self.directions, dtype=np.float64)
        if t.shape != d.shape:
            raise ParameterError("times and directions must have the same length")
        # array methods on the usual 1-d times (one train per feedback period of a loop)
        if (t[1:] < t[:-1]).any() if t.ndim == 1 else np.any(np.diff(t) < 0):
            raise ParameterError("pulse times must be sorted")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "directions", d)
        object.__setattr__(self, "command_times", np.asarray(self.command_times, float))
        object.__setattr__(self, "command_velocity", np.asarray(self.command_velocity, float))

    @property
    def n_pulses(self) -> int:
        """Number of pulses."""
        return self.times.size

    def command_at(self, t) -> np.ndarray:
        """Commanded velocity at times ``t`` (0 before the first knot). [rad/s]

        Parameters
        ----------
        t : array_like
            Times. [s]

        Returns
        -------
        ndarray
            The set-point holding at each time, shaped like ``t``: the value of the
            last knot at or before it, 0 before the first (or without knots). [rad/s]
        """
        t = np.asarray(t, dtype=np.float64)
        if self.command_times.size == 0:
            return np.zeros_like(t)
        i = np.searchsorted(self.command_times, t, side="right") - 1
        out = self.command_velocity[np.clip(i, 0, None)]
        return np.where(i >= 0, out, 0.0)

    def steps_at(self, t) -> np.ndarray:
        """Signed pulses issued up to and including ``t`` (cumulative). [step]

        Parameters
        ----------
        t : array_like
            Times. [s]

        Returns
        -------
        ndarray
            Sum of the DIR signs of the pulses at or before each time, shaped like
            ``t`` (float; 0 before the first pulse). [step]
        """
        t = np.asarray(t, dtype=np.float64)
        cum = np.concatenate([[0.0], np.cumsum(self.directions)])
        return cum[np.searchsorted(self.times, t, side="right")]

    def angle_at(self, t) -> np.ndarray:
        """Commanded motor angle ``alpha * steps_at(t)``. [rad]

        Parameters
        ----------
        t : array_like
            Times. [s]

        Returns
        -------
        ndarray
            The angle the pulses at or before each time command, from the angle at the
            train's start, shaped like ``t``. [rad]
        """
        return self.alpha * self.steps_at(t)

    def to_schedule(self):
        """The pulses as a :class:`vibelab.drive.StepSchedule` for the physics."""
        from ..rig import StepSchedule

        return StepSchedule(times=self.times, directions=self.directions.astype(np.int64))

    def to_frame(self):
        """A DataFrame of the pulses: ``time_s``, ``direction``, ``command_velocity``."""
        import pandas as pd

        return pd.DataFrame(
            {
                "time_s": self.times,
                "direction": self.directions,
                "command_velocity": self.command_at(self.times),
            }
        )

    def plot(self, ax=None):
        """Commanded velocity and the achieved pulse rate against time.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on. None (default): a new figure.

        Returns
        -------
        matplotlib.axes.Axes
            The axes drawn on: the set-point [rad/s] as steps, and ``alpha`` over each
            pulse interval (signed by DIR) at the interval's end [rad/s], against time
            [s].
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        if self.command_times.size:
            ax.step(self.command_times, self.command_velocity, where="post", label="command")
        if self.n_pulses > 1:
            rate = self.alpha * self.directions[1:] / np.diff(self.times)
            ax.plot(self.times[1:], rate, ".", ms=2, label="pulse rate x alpha")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("velocity [rad/s]")
        ax.legend()
        return ax


def concatenate_trains(trains: Sequence[PulseTrain]) -> PulseTrain:
    """Join pulse trains that follow each other in time (same ``alpha``).

    Parameters
    ----------
    trains : sequence of PulseTrain
        The trains in time order, each made with the same pulse angle ``alpha`` [rad]
        (e.g. the chunks of a closed-loop run).

    Returns
    -------
    PulseTrain
        Their pulses and set-points one after the other, ending at the latest ``t_end``.

    Raises
    ------
    ParameterError
        No train, or trains of different pulse angles.
    """
    if not trains:
        raise ParameterError("concatenate_trains needs at least one train")
    alpha = trains[0].alpha
    if any(p.alpha != alpha for p in trains):
        raise ParameterError(
            f"concatenate_trains needs trains of the same pulse angle, got "
            f"{sorted({p.alpha for p in trains})} rad",
            hint="build every part with the same steps_per_rev and microsteps",
        )
    return PulseTrain(
        times=np.concatenate([p.times for p in trains]),
        directions=np.concatenate([p.directions for p in trains]),
        command_times=np.concatenate([p.command_times for p in trains]),
        command_velocity=np.concatenate([p.command_velocity for p in trains]),
        alpha=alpha,
        t_end=max(p.t_end for p in trains),
    )


# --------------------------------------------------------------------------- FFC
def ramp_pulse_times(v0: float, v1: float, rate: float, alpha: float) -> np.ndarray:
    """Ideal times of the pulses of a linear velocity ramp, pulse 0 at t = 0. [s]

    Parameters
    ----------
    v0, v1 : float
        Start and end velocity magnitudes, >= 0. [rad/s]
    rate : float
        Acceleration magnitude, > 0. [rad/s^2]
    alpha : float
        Angle of one pulse. [rad]

    Returns
    -------
    ndarray
        ``t_n`` for ``n = 0 .. N`` with ``N = floor(|v1^2 - v0^2| / (2 a alpha))``, the
        pulses that fall inside the ramp (the interval into a following hold at ``v1``
        is ``alpha / v1``). [s]

    Notes
    -----
    Pulse ``n`` falls where the ideal angle ``v0 t + a t^2 / 2`` reaches ``n alpha``:
    ``t_n = (-v0 + sqrt(v0^2 + 2 a n alpha)) / a`` (Atmel AVR446
    appendix 5.1 with a non-zero start velocity). Deceleration uses ``a < 0``. This is
    the exact trapezoid, not Austin's recursion with its 0.676 first-interval factor.
    """
    v0 = _positive("v0", v0, allow_zero=True)
    v1 = _positive("v1", v1, allow_zero=True)
    rate = _positive("ramp rate", rate)
    if v1 == v0:
        return np.zeros(1)
    a = rate if v1 > v0 else -rate
    theta = (v1 * v1 - v0 * v0) / (2.0 * a)
    n_max = math.floor(theta / alpha + 1e-9)
    n = np.arange(n_max + 1, dtype=np.float64)
    disc = np.maximum(v0 * v0 + 2.0 * a * n * alpha, 0.0)
    return (-v0 + np.sqrt(disc)) / a


class FfcProgram:
    """Builder of a feed-forward (FFC) pulse program, thesis section 4.2.

    The program is a chain of segments, each continuing from the state the last left:

    * :meth:`hold` -- constant velocity for a duration or a number of pulses. A hold
      right after a hold (or ramp) at another velocity is the thesis's **jump**: the
      interval after the last pulse at ``v0`` is already ``alpha / v1`` ("jump from v0
      to v1 in one step", section 4.2.2);
    * :meth:`ramp` -- linear ramp to a velocity at a rate;
    * :meth:`rest` -- no pulses for a while (the motor is told to stop).

    Parameters
    ----------
    alpha : float
        Angle of one pulse (:func:`pulse_angle`). [rad]
    timing : FirmwareTiming
        Timer resolution and loop overhead applied to every interval.
    t_start : float
        Time of the program's start. [s]

    Examples
    --------
    >>> prog = FfcProgram(2 * np.pi / 200, FirmwareTiming.ideal())
    >>> train = prog.hold(1.0, steps=200).build()
    >>> train.n_pulses
    200
    """

    def __init__(self, alpha: float, timing: FirmwareTiming = FirmwareTiming(),
                 t_start: float = 0.0):
        self.alpha = _positive("alpha", alpha)
        self.timing = timing
        self.t_start = _finite("t_start", t_start)
        # events: ideal gap before the event [s], is it a pulse, direction, command after it
        self._gaps: list[np.ndarray] = []
        self._pulse: list[np.ndarray] = []
        self._dirs: list[np.ndarray] = []
        self._cmd: list[np.ndarray] = []
        self._v = 0.0  # signed velocity of the running chain (0: at rest)
        self._pending = 0.0  # rest time before the next event [s]

    # ---------------------------------------------------------------- internals
    def _add(self, gaps, pulse, direction, cmd):
        gaps = np.asarray(gaps, dtype=np.float64)
        self._gaps.append(gaps)
        self._pulse.append(np.full(gaps.size, bool(pulse)))
        self._dirs.append(np.full(gaps.size, float(direction)))
        self._cmd.append(np.broadcast_to(np.asarray(cmd, dtype=np.float64), gaps.shape).copy())

    def _stop(self):
        if self._v != 0.0:
            # the last interval runs out at the old velocity, then the command is 0
            self._add([self.alpha / abs(self._v)], False, 0.0, 0.0)
            self._v = 0.0

    @property
    def velocity(self) -> float:
        """Signed set-point of the running pulse chain (0 at rest). [rad/s]"""
        return self._v

    # ---------------------------------------------------------------- segments
    def hold(self, velocity: float, duration: float | None = None, *,
             steps: int | None = None, command: float | None = None) -> FfcProgram:
        """Constant velocity for ``duration`` [s] or for ``steps`` pulses.

        Parameters
        ----------
        velocity : float
            Set-point, signed (the sign sets DIR). [rad/s] 0 is a :meth:`rest`.
        duration : float, optional
            How long to hold; the number of pulses is ``max(1, round(d |v| / alpha))``. [s]
        steps : int, optional
            Number of pulses instead of a duration.
        command : float, optional
            The set-point to record instead of ``velocity`` (a single step is not a
            velocity command: 0). [rad/s]
        """
        v = _set_point("velocity", velocity, self.alpha)
        if (duration is None) == (steps is None):
            raise ParameterError("hold needs exactly one of duration= or steps=")
        if v == 0.0:
            if steps is not None:
                raise ParameterError("hold(0, steps=...) issues no pulses; use rest(duration)")
            return self.rest(duration)
        if steps is None:
            d = _positive("duration", duration, allow_zero=True)
            n = max(1, int(round(d * abs(v) / self.alpha)))
        else:
            n = int(steps)
            if n < 1 or n != steps:
                raise ParameterError(f"steps must be a positive whole number, got {steps!r}")
        period = self.alpha / abs(v)
        if self._v != 0.0 and np.sign(self._v) != np.sign(v):
            self._stop()
        first = period if self._v != 0.0 else self._pending
        gaps = np.full(n, period)
        gaps[0] = first
        self._add(gaps, True, np.sign(v), v if command is None else float(command))
        self._pending = 0.0
        self._v = v
        return self

    def ramp(self, velocity: float, rate: float) -> FfcProgram:
        """Linear ramp from the current velocity to ``velocity`` at ``rate``.

        Parameters
        ----------
        velocity : float
            End velocity, signed; same sign as the current velocity or either zero
            (a ramp through zero is two ramps). [rad/s]
        rate : float
            Acceleration magnitude. [rad/s^2]

        Notes
        -----
        Pulse times from :func:`ramp_pulse_times`; the commanded velocity after each
        pulse is the ideal velocity of the interval that starts there, ``alpha / dt``.
        """
        v1 = _set_point("velocity", velocity, self.alpha)
        rate = _positive("rate", rate)
        v0 = self._v
        if v0 != 0.0 and v1 != 0.0 and np.sign(v0) != np.sign(v1):
            raise ParameterError(
                f"ramp from {v0} to {v1} rad/s passes through zero",
                hint="ramp to 0, then ramp to the other direction",
            )
        sign = np.sign(v1) if v1 != 0.0 else np.sign(v0)
        if sign == 0:
            return self
        t = ramp_pulse_times(abs(v0), abs(v1), rate, self.alpha)
        if t.size <= 1:
            # too short for a pulse of its own: the set-point still becomes v1 (a ramp to
            # rest is then a stop, whose last interval runs out); from rest nothing runs
            if v0 != 0.0:
                if v1 == 0.0:
                    self._stop()
                else:
                    self._v = float(v1)
            return self
        gaps = np.diff(t)
        speeds = self.alpha / gaps  # ideal velocity of each interval, in order
        if v0 == 0.0:
            # from rest: pulse 0 at the ramp's start, then the ramp's pulses
            all_gaps = np.concatenate([[self._pending], gaps])
            cmd = np.concatenate([speeds, [abs(v1)]])
        else:
            # pulse 0 of the ramp is the chain's last pulse
            all_gaps = gaps
            cmd = np.concatenate([speeds[1:], [abs(v1)]])
        if v1 == 0.0:
            cmd[-1] = 0.0
        self._add(all_gaps, True, sign, sign * cmd)
        if v1 == 0.0:
            # Stopped: as in _stop, the last interval runs out before anything else can
            # happen, so a chain started next never issues a pulse on top of this one.
            self._add([gaps[-1]], False, 0.0, 0.0)
        self._pending = 0.0
        self._v = float(v1)
        return self

    def rest(self, duration: float) -> FfcProgram:
        """No pulses for ``duration`` [s] (the chain, if running, stops first).

        Parameters
        ----------
        duration : float
            How long nothing is issued, ``>= 0``; added to the wait before the next
            segment's first pulse (or to the program's end). [s] A running chain's last
            interval runs out at its velocity first, and the set-point becomes 0.

        Returns
        -------
        FfcProgram
            This program, for chaining.

        Raises
        ------
        ParameterError
            ``duration`` negative, not finite or not a number.
        """
        d = _positive("duration", duration, allow_zero=True)
        self._stop()
        self._pending += d
        return self

    # ---------------------------------------------------------------- result
    def build(self) -> PulseTrain:
        """The pulses, realised with the firmware's timing (:func:`realise_intervals`)."""
        self._stop()
        if not self._gaps:
            t_end = self.t_start + self._pending
            return PulseTrain(np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0),
                              self.alpha, t_end)
        gaps = np.concatenate(self._gaps)
        is_pulse = np.concatenate(self._pulse)
        dirs = np.concatenate(self._dirs)
        cmd = np.concatenate(self._cmd)
        real = realise_intervals(gaps, self.timing)
        # a zero gap (the first pulse of a chain from rest) is not a wait: no overhead
        real[gaps == 0] = 0.0
        times = self.t_start + np.cumsum(real)
        t_end = float(times[-1]) + self._pending
        return PulseTrain(
            times=times[is_pulse],
            directions=dirs[is_pulse],
            command_times=times,
            command_velocity=cmd,
            alpha=self.alpha,
            t_end=t_end,
        )


def ffc_constant_velocity(velocity: float, duration: float, alpha: float,
                          timing: FirmwareTiming = FirmwareTiming(),
                          t_start: float = 0.0) -> PulseTrain:
    """FFC at a constant set-point from rest, then stop.

    Parameters
    ----------
    velocity : float
        The set-point, signed. [rad/s]
    duration : float
        How long it is held. [s]
    alpha : float
        Motor angle of one pulse. [rad]
    timing : FirmwareTiming
        The firmware's timer resolution and loop overhead.
    t_start : float
        When the move starts. [s]

    Returns
    -------
    PulseTrain
        The pulses at the set-point, then the set-point 0.
    """
    return FfcProgram(alpha, timing, t_start).hold(velocity, duration).build()


def ffc_steps(n_steps: int, velocity: float, alpha: float,
              timing: FirmwareTiming = FirmwareTiming(), t_start: float = 0.0) -> PulseTrain:
    """FFC move of ``n_steps`` pulses at ``velocity`` (thesis displacement validation).

    Parameters
    ----------
    n_steps : int
        Pulses to issue (microsteps when the driver microsteps). [1]
    velocity, alpha, timing, t_start
        As for :func:`ffc_constant_velocity`: the signed set-point [rad/s], the motor
        angle of one pulse [rad], the firmware's timing and the start time [s].

    Returns
    -------
    PulseTrain
        ``n_steps`` pulses, then the set-point falls to 0.
    """
    return FfcProgram(alpha, timing, t_start).hold(velocity, steps=n_steps).build()


def ffc_ramp(v0: float, v1: float, rate: float, alpha: float,
             timing: FirmwareTiming = FirmwareTiming(), t_start: float = 0.0,
             hold_s: float = 0.0) -> PulseTrain:
    """FFC linear ramp ``v0 -> v1`` at ``rate``, holding ``v1`` for ``hold_s``.

    ``v0 > 0`` starts with one pulse at ``v0`` (the ramp's pulse 0) at ``t_start``.

    Parameters
    ----------
    v0, v1 : float
        Start and end set-points. [rad/s]
    rate : float
        Acceleration magnitude, > 0. [rad/s^2]
    alpha, timing, t_start
        As for :func:`ffc_constant_velocity`: the motor angle of one pulse [rad], the
        firmware's timing and when the ramp starts [s].
    hold_s : float
        How long ``v1`` is held after the ramp. [s]

    Returns
    -------
    PulseTrain
        The ramp's pulses and set-points, then the hold.
    """
    prog = FfcProgram(alpha, timing, t_start)
    if v0 != 0:
        prog.hold(v0, steps=1)
    prog.ramp(v1, rate)
    if hold_s > 0 and v1 != 0:
        prog.hold(v1, hold_s)
    return prog.build()


def ffc_jump(v0: float, v1: float, alpha: float, *, hold0_s: float, hold1_s: float,
             timing: FirmwareTiming = FirmwareTiming(), t_start: float = 0.0,
             approach_rate: float | None = None) -> PulseTrain:
    """FFC jump from ``v0`` to ``v1`` [rad/s] in one step (thesis section 4.2.2).

    Parameters
    ----------
    v0, v1 : float
        Initial and target velocity. [rad/s]
    alpha : float
        Angle of one pulse. [rad]
    hold0_s, hold1_s : float
        Time at ``v0`` before the jump and at ``v1`` after it. [s]
    approach_rate : float, optional
        Reach ``v0`` from rest by a ramp at this rate [rad/s^2]; None starts at ``v0``
        directly (itself a jump from 0).
    timing : FirmwareTiming
        Timer resolution and loop overhead.
    t_start : float
        Time of the first pulse. [s]
    """
    prog = FfcProgram(alpha, timing, t_start)
    if v0 != 0:
        if approach_rate is not None:
            prog.ramp(v0, approach_rate)
        prog.hold(v0, hold0_s)
    else:
        prog.rest(hold0_s)
    prog.hold(v1, hold1_s)
    return prog.build()
