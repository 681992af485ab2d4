"""Firmware of the bench: step timing (FFC), pre-processing filter (PPF, MIPPF), P/PD controllers.

Everything here is pure: it turns what the firmware is asked (a velocity profile, a
control signal, an encoder reading) into STEP/DIR pulse times, with the timing
imperfections of the ATmega that generated them. No physics is integrated here; the
closed loop that couples a controller to the simulated motor lives in
:mod:`vibelab.drive.experiments`.

Three programs of the thesis (Cloutier 2014, sections 3.3, 4.1.3 and Appendix A):

**FFC** (feed-forward controller)
    The step interval for a set-point velocity ``omega`` is ``alpha / omega`` with
    ``alpha`` the angle of one pulse (a full step ``2 pi / 200`` or a microstep). The
    ATmega waits that long with a timer of finite resolution and spends a constant time
    in its loop on every pulse, so the real interval is longer and the real velocity
    falls short of the set-point at high speed (thesis Table 5-1, section 5.1.3):
    see :func:`realise_intervals` and :func:`achieved_velocity`. :class:`FfcProgram`
    composes constant velocity, N steps, linear ramps and jumps.
**PPF** (pre-processing filter, thesis eq. 3.13-3.14, Figs. 3-23 and 3-24)
    maps a control signal ``u`` in ``[-32767, 32767]`` to a velocity (linear, with
    ``omega_max`` at full scale, gain ``K_PPF`` and a dead-zone) and ramps its internal
    signal so a jump of ``delta u`` is spread over ``alpha_rate`` ramp updates
    (:func:`ppf_velocity`, :func:`ppf_ramp_update`, :func:`ppf_pulses`).
**MIPPF** (manual-input PPF)
    a user-set control signal re-sent to the PPF every 10 ms (Appendix A's I2C loop),
    :func:`mippf_signal` and :func:`run_ppf`.
**FBC** (feedback controller, P or PD on the encoder counts)
    :func:`controller_update`, run at its own, slower rate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..experiments import CONTROL_FULL_SCALE
from ._ppf_kernel import _ppf_run_core

__all__ = [
    "U_MAX",
    "RAMP_PERIOD_S",
    "FirmwareTiming",
    "PulseTrain",
    "PpfRunner",
    "FfcProgram",
    "PpfConfig",
    "PpfState",
    "ControllerConfig",
    "ControllerState",
    "pulse_angle",
    "realise_intervals",
    "achieved_velocity",
    "ffc_constant_velocity",
    "ffc_steps",
    "ffc_ramp",
    "ffc_jump",
    "ramp_pulse_times",
    "concatenate_trains",
    "ppf_velocity",
    "ppf_pulse_frequency",
    "ppf_ramp_update",
    "ppf_pulses",
    "mippf_signal",
    "run_ppf",
    "controller_update",
]

#: Full scale of the 16-bit signed control signal sent to the PPF over I2C (Fig. 3-23).
U_MAX = CONTROL_FULL_SCALE
#: Period of the PPF's ramp update and of the MIPPF's I2C loop (Appendix A: 10 ms). [s]
RAMP_PERIOD_S = 0.01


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
        from .rig import StepSchedule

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


# --------------------------------------------------------------------------- PPF
@dataclass(frozen=True)
class PpfConfig:
    """Configuration of the pre-processing filter (thesis Fig. 3-23).

    Parameters
    ----------
    omega_max_rad_s : float
        Velocity at full-scale control signal. [rad/s]
    alpha_rate : float
        Ramp divisor of eq. 3.14: a jump ``delta u`` of the input is spread over
        ``alpha_rate`` ramp updates (>= 1; 1 = no ramp). [1]
    dead_zone : float
        Control signals with ``|u| <= dead_zone`` give no motion (Fig. 3-24). [1]
    gain : float
        ``K_PPF`` of eq. 3.13 (experimentally determined; 1 makes ``omega_max`` the
        full-scale velocity in rad/s). [1] The thesis's tuned PPF values (Tables 5-4,
        5-5: ``omega_max`` 80 and 60) gave 58 and 64 rad/s measured, i.e.
        ``K_PPF = 0.725`` (motor) and ``1.07`` (drive): the thesis does not report its
        gains, and blames timing in the three-stage chain (section 5.3.1).
    ramp_period_s : float
        Time between ramp updates. [s] 10 ms is the MIPPF's I2C period (Appendix A:
        ``delayMicroseconds(10000 - ...)``). With it, Table 5-4's ``alpha_rate = 25``
        spreads the +30000 -> -30000 switch at 58 rad/s full scale over 0.25 s,
        425 rad/s^2 (measured 400), and Table 5-5's 35 at 64 rad/s over 0.35 s,
        335 rad/s^2 (measured 300).
    avoid_bands_rad_s : sequence of (float, float)
        Velocity bands ``(low, high)`` (of ``|omega|``) in which no ramp level may
        dwell: the ramp crosses a band within one update (:func:`ppf_ramp_update`).
        [rad/s] Empty (default): the thesis's PPF, which has none.
    """

    omega_max_rad_s: float = 50.0
    alpha_rate: float = 25.0
    dead_zone: float = 500.0
    gain: float = 1.0
    ramp_period_s: float = RAMP_PERIOD_S
    avoid_bands_rad_s: tuple = ()

    def __post_init__(self):
        _positive("omega_max_rad_s", self.omega_max_rad_s)
        a = _positive("alpha_rate", self.alpha_rate)
        if a < 1:
            raise ParameterError(f"alpha_rate must be >= 1 (ramp updates), got {a}")
        dz = _positive("dead_zone", self.dead_zone, allow_zero=True)
        if dz >= U_MAX:
            raise ParameterError(f"dead_zone must be below {U_MAX}, got {dz}")
        _positive("gain", self.gain)
        _positive("ramp_period_s", self.ramp_period_s)
        bands = []
        try:
            given = list(self.avoid_bands_rad_s or ())
        except TypeError:
            raise ParameterError(f"avoid_bands_rad_s must be a sequence of (low, high) pairs, "
                                 f"got {self.avoid_bands_rad_s!r}") from None
        for b in given:
            try:
                lo, hi = (float(x) for x in b)
            except (TypeError, ValueError):
                raise ParameterError(f"avoid band {b!r} must be a (low, high) pair [rad/s]",
                                     hint="write e.g. [(6.5, 7.6)]") from None
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
                raise ParameterError(f"avoid band {b!r} must be [low, high] with "
                                     "0 <= low <= high [rad/s]")
            bands.append((lo, hi))
        merged: list = []  # overlapping bands are one band: the ramp crosses both at once
        for lo, hi in sorted(bands):
            if merged and lo <= merged[-1][1]:
                merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
            else:
                merged.append((lo, hi))
        object.__setattr__(self, "avoid_bands_rad_s", tuple(merged))

    def band_limits(self) -> tuple:
        """The avoid bands as open intervals of the internal control signal. [1]

        Returns
        -------
        tuple of (float, float)
            For each band ``(low, high)`` [rad/s] the two signed intervals
            ``(u_low, u_high)`` and ``(-u_high, -u_low)`` with
            ``u = 32767 omega / (K_PPF omega_max)``, sorted. [1]
        """
        scale = U_MAX / (self.gain * self.omega_max_rad_s)
        out = []
        for lo, hi in self.avoid_bands_rad_s:
            if hi > lo:
                out += [(lo * scale, hi * scale), (-hi * scale, -lo * scale)]
        return tuple(sorted(out))


@dataclass(frozen=True)
class PpfState:
    """State of the PPF ramp: internal signal, its target and increment per update."""

    u: float = 0.0  #: ramped internal control signal [1]
    target: float = 0.0  #: last input received [1]
    increment: float = 0.0  #: change per ramp update [1]


def ppf_velocity(u, config: PpfConfig) -> np.ndarray:
    """Velocity mapping with dead-zone, thesis eq. 3.13 and Fig. 3-24. [rad/s]

    Parameters
    ----------
    u : array_like
        Control signal, clipped to ``[-32767, 32767]``. [1]
    config : PpfConfig
        ``omega_max``, gain and dead-zone.

    Returns
    -------
    ndarray
        ``K_PPF omega_max u / 32767`` for ``|u| > dead_zone``, else 0. [rad/s]

    Notes
    -----
    Eq. 3.13 writes ``f_P = K_PPF (omega_MAX) |u(t)|`` with the sign of ``u`` setting
    the direction. Here the normalisation by the full scale is explicit, so
    ``omega_max`` is the velocity at ``u = 32767`` when ``K_PPF = 1``; the pulse
    frequency is :func:`ppf_pulse_frequency`. Fig. 3-24 shows the dead-zone cutting the
    line through the origin (a step up to ``K omega_max dz / 32767`` at its edge),
    which is what is implemented.
    """
    u = np.clip(np.asarray(u, dtype=np.float64), -U_MAX, U_MAX)
    v = config.gain * config.omega_max_rad_s * u / U_MAX
    return np.where(np.abs(u) > config.dead_zone, v, 0.0)


def ppf_pulse_frequency(u, config: PpfConfig, alpha: float) -> np.ndarray:
    """Pulse frequency ``f_P = |omega(u)| / alpha`` of eq. 3.13. [Hz]

    Parameters
    ----------
    u : float or array_like
        Control signal, in the PPF's 16-bit counts (full scale ``U_MAX``). [1]
    config : PpfConfig
        The PPF's ``omega_max_rad_s``, ``dead_zone`` and ``gain``.
    alpha : float
        Motor angle of one pulse. [rad]

    Returns
    -------
    ndarray
        The pulse frequency the PPF issues at ``u`` (0 in the dead zone). [Hz]
    """
    return np.abs(ppf_velocity(u, config)) / alpha


def ppf_ramp_update(state: PpfState, u_in: float, config: PpfConfig) -> PpfState:
    """One ramp update of the PPF, thesis eq. 3.14.

    Parameters
    ----------
    state : PpfState
        State before the update.
    u_in : float
        Control signal received (clipped to full scale). [1]
    config : PpfConfig
        ``alpha_rate``.

    Returns
    -------
    PpfState
        After the update.

    Notes
    -----
    A new input sets the increment ``delta f_size = delta u / alpha_rate`` (eq. 3.14,
    with ``delta u = u_in - u``); every update then moves the internal signal by that
    increment until it reaches the input, so any jump takes ``ceil(alpha_rate)``
    updates: a linear ramp of the velocity at
    ``K omega_max delta u / (32767 alpha_rate T_ramp)``.

    Avoid bands (``config.avoid_bands_rad_s``, open intervals of ``|omega|``): a level
    that would fall inside a band is moved to the band's far edge when the input lies
    beyond the band (the ramp jumps over it in this one update), else to its near
    edge (an input inside a band is served at the band's edge on the side the ramp
    comes from: the band is never a level the PPF dwells on). The thesis's PPF has no
    bands (section 3.3); its future work asks the PPF to avoid the resonant
    velocities (section 6.1), which is this.
    """
    u_in = float(np.clip(_finite("u_in", u_in), -U_MAX, U_MAX))
    target, inc = state.target, state.increment
    if u_in != target:
        target = u_in
        inc = (u_in - state.u) / config.alpha_rate
    if inc == 0.0:
        return PpfState(u=state.u, target=target, increment=0.0)
    u = state.u + inc
    done = (inc > 0 and u >= target) or (inc < 0 and u <= target)
    if done:
        u = target
    limits = config.band_limits() if config.avoid_bands_rad_s else ()
    for _ in range(len(limits)):  # overlapping bands: the edge of one may lie in the next
        inside = [(a, b) for a, b in limits if a < u < b]
        if not inside:
            break
        a, b = inside[0]
        near, far = (a, b) if inc > 0 else (b, a)
        beyond = target >= b if inc > 0 else target <= a
        u = far if beyond else near
        done = done or u == target
    if done:
        return PpfState(u=u, target=target, increment=0.0)
    return PpfState(u=u, target=target, increment=inc)


def ppf_pulses(t_a: float, t_b: float, velocity: float, t_last: float | None, alpha: float,
               timing: FirmwareTiming = FirmwareTiming()) -> tuple[np.ndarray, float | None]:
    """Pulses of the PPF step loop while its velocity is constant on ``[t_a, t_b)``.

    Parameters
    ----------
    t_a, t_b : float
        The interval. [s]
    velocity : float
        Commanded velocity on it, signed (sign is DIR). [rad/s]
    t_last : float or None
        Time of the previous pulse (None: none yet). [s]
    alpha : float
        Angle of one pulse. [rad]
    timing : FirmwareTiming
        Applied to the period ``alpha / |v|``.

    Returns
    -------
    times : ndarray
        Pulse times in ``[t_a, t_b)``. [s]
    t_last : float or None
        Time of the last pulse so far. [s]

    Notes
    -----
    The loop fires when the time since the last pulse reaches the current period
    ``P``, so the first pulse is at ``max(t_a, t_last + P)`` (a shorter new period fires
    at once) and the next ones ``P`` apart.
    """
    if velocity == 0.0 or t_b <= t_a:
        return np.zeros(0), t_last
    period = float(realise_intervals(alpha / abs(velocity), timing))
    first = t_a if t_last is None else max(t_a, t_last + period)
    if first >= t_b:
        return np.zeros(0), t_last
    n = int(math.ceil((t_b - first) / period - 1e-12))
    times = first + period * np.arange(max(n, 0))
    times = times[times < t_b]
    if times.size == 0:
        return times, t_last
    return times, float(times[-1])


def mippf_signal(t_end: float, changes: Sequence[tuple[float, float]],
                 send_period_s: float = RAMP_PERIOD_S, t_start: float = 0.0):
    """The control signal the MIPPF sends: user values re-sent every ``send_period_s``.

    Parameters
    ----------
    t_end : float
        End of the run. [s]
    changes : sequence of (time [s], u)
        When the user sets a new value; the value holds until the next change
        (0 before the first).
    send_period_s : float
        The MIPPF's I2C loop period (Appendix A: 10 ms). [s]
    t_start : float
        First send. [s]

    Returns
    -------
    times, u : ndarray
        Send times [s] and the value sent at each (rounded to a whole number). [1]

    Raises
    ------
    ParameterError
        A value outside ``[-32767, 32767]`` (the 16-bit signal cannot carry it).
    """
    send_period_s = _positive("send_period_s", send_period_s)
    t_end = _finite("t_end", t_end)
    t_start = _finite("t_start", t_start)
    times = t_start + send_period_s * np.arange(int(math.floor((t_end - t_start) / send_period_s
                                                               + 1e-9)) + 1)
    times = times[times < t_end]
    ch = sorted((_finite("change time", t), float(v)) for t, v in changes)
    for _, v in ch:
        if not abs(v) <= U_MAX:
            raise ParameterError(
                f"MIPPF value {v!r} is outside the control range [-{U_MAX}, {U_MAX}]",
                hint="the 16-bit signal sent over I2C cannot carry it",
            )
    kt = np.array([c[0] for c in ch])
    kv = np.array([c[1] for c in ch])
    if kt.size == 0:
        return times, np.zeros_like(times)
    i = np.searchsorted(kt, times, side="right") - 1
    u = np.where(i >= 0, kv[np.clip(i, 0, None)], 0.0)
    return times, np.round(u)


@dataclass
class PpfRunner:
    """The PPF as a running program: ramp updates and pulses, chunk by chunk.

    Used open loop by :func:`run_ppf` (MIPPF) and closed loop by the experiments
    (the controller sets :attr:`u_in` between chunks).
    """

    config: PpfConfig
    alpha: float
    timing: FirmwareTiming = field(default_factory=FirmwareTiming)
    state: PpfState = field(default_factory=PpfState)
    t_last: float | None = None
    u_in: float = 0.0
    next_tick: float = 0.0  #: time of the next ramp update [s]

    def advance(self, t_a: float, t_b: float):
        """Run from ``t_a`` to ``t_b`` [s]: pulses, and the (time, velocity) of each update.

        The runner's :attr:`state`, :attr:`next_tick` and :attr:`t_last` move on, so
        consecutive calls on adjoining intervals are one run; :attr:`u_in` is the input
        every ramp update in the interval uses.

        Parameters
        ----------
        t_a, t_b : float
            Start and end of the interval, ``[t_a, t_b)``; empty when ``t_b <= t_a``.
            [s]

        Returns
        -------
        times : ndarray
            Pulse times in ``[t_a, t_b)``. [s]
        directions : ndarray
            +1 or -1 per pulse (the DIR pin: the sign of the velocity).
        knot_times, knot_velocities : ndarray
            ``t_a`` and each ramp update's time in the interval, and the PPF velocity
            (:func:`ppf_velocity`) that holds from each. [s], [rad/s]
        """
        if not _compilable(self.u_in):
            return self._advance_python(t_a, t_b)
        st = np.array([self.state.u, self.state.target, self.state.increment,
                       math.nan if self.t_last is None else self.t_last, self.next_tick],
                      dtype=np.float64)
        times, dirs, kt, kv, ok = _ppf_run_core(
            np.array([t_a, t_b], dtype=np.float64), np.array([float(self.u_in)]), st,
            *_ppf_constants(self.config, self.alpha, self.timing))
        if not ok:  # a pulse interval the Python path refuses: let it say so
            return self._advance_python(t_a, t_b)
        self.state = PpfState(u=float(st[0]), target=float(st[1]), increment=float(st[2]))
        self.t_last = None if math.isnan(st[3]) else float(st[3])
        self.next_tick = float(st[4])
        return times, dirs, kt, kv

    def _advance_python(self, t_a: float, t_b: float):
        """:meth:`advance` in plain Python (the reference the compiled loop equals)."""
        times, dirs, kt, kv = [], [], [], []
        t = t_a
        period = self.config.ramp_period_s
        while t < t_b:
            if self.next_tick <= t + 1e-12:
                self.state = ppf_ramp_update(self.state, self.u_in, self.config)
                self.next_tick += period
                while self.next_tick <= t + 1e-12:
                    self.next_tick += period
            v = float(ppf_velocity(self.state.u, self.config))
            kt.append(t)
            kv.append(v)
            t_next = min(t_b, self.next_tick)
            p, self.t_last = ppf_pulses(t, t_next, v, self.t_last, self.alpha, self.timing)
            times.append(p)
            dirs.append(np.full(p.size, 1.0 if v >= 0 else -1.0))
            t = t_next
        return (np.concatenate(times) if times else np.zeros(0),
                np.concatenate(dirs) if dirs else np.zeros(0),
                np.asarray(kt), np.asarray(kv))


def run_ppf(send_times, u_values, config: PpfConfig, alpha: float, t_end: float,
            timing: FirmwareTiming = FirmwareTiming(), t_start: float = 0.0):
    """Run the PPF open loop on a received control signal (the MIPPF experiment).

    Parameters
    ----------
    send_times, u_values : array_like
        When each control value arrives and its value (:func:`mippf_signal`). [s], [1]
    config : PpfConfig
        PPF configuration.
    alpha : float
        Angle of one pulse. [rad]
    t_end : float
        End of the run. [s]
    timing : FirmwareTiming
        Pulse timing.
    t_start : float
        Start of the run. [s]

    Returns
    -------
    train : PulseTrain
        The pulses, with the PPF's (ramped) velocity as the command.
    control : tuple of ndarray
        ``(times, u)`` of the received signal, for a ``control_signal`` channel.

    Notes
    -----
    The PPF's loop (:meth:`PpfRunner.advance` over each interval between received
    values: ramp updates of eq. 3.14, velocities of eq. 3.13, pulses timed by
    :func:`realise_intervals`) runs compiled (numba, no fast-math), the same operations
    in the same order as the Python functions, so the pulses are theirs bit for bit; a
    non-finite input goes through the Python path, which refuses it.

    References
    ----------
    Cloutier 2014, eq. 3.13-3.14, Figs. 3-23 and 3-24, Appendix A (MIPPF loop).
    """
    st = np.asarray(send_times, dtype=np.float64)
    uv = np.asarray(u_values, dtype=np.float64)
    if st.shape != uv.shape:
        raise ParameterError("send_times and u_values must have the same length")
    edges = np.concatenate([[t_start], st[(st > t_start) & (st < t_end)], [t_end]])
    i = np.searchsorted(st, edges[:-1], side="right") - 1
    u_ins = np.where(i >= 0, uv[np.clip(i, 0, None)] if uv.size else 0.0, 0.0)
    if np.all(np.isfinite(u_ins)) and np.all(np.isfinite(edges)):
        state = np.array([0.0, 0.0, 0.0, math.nan, t_start], dtype=np.float64)
        times, dirs, kt, kv, ok = _ppf_run_core(edges, u_ins, state,
                                                *_ppf_constants(config, alpha, timing))
        if ok:
            return PulseTrain(times, dirs, kt, kv, alpha, t_end), (st, uv)
    # what the compiled loop does not take (a non-finite input), the reference refuses
    return _run_ppf_python(send_times, u_values, config, alpha, t_end, timing, t_start)


def _run_ppf_python(send_times, u_values, config: PpfConfig, alpha: float, t_end: float,
                    timing: FirmwareTiming = FirmwareTiming(), t_start: float = 0.0):
    """:func:`run_ppf` in plain Python on :class:`PpfRunner` (the reference)."""
    st = np.asarray(send_times, dtype=np.float64)
    uv = np.asarray(u_values, dtype=np.float64)
    if st.shape != uv.shape:
        raise ParameterError("send_times and u_values must have the same length")
    runner = PpfRunner(config, alpha, timing, next_tick=t_start)
    edges = np.concatenate([[t_start], st[(st > t_start) & (st < t_end)], [t_end]])
    parts = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        i = np.searchsorted(st, a, side="right") - 1
        runner.u_in = float(uv[i]) if i >= 0 else 0.0
        parts.append(runner._advance_python(float(a), float(b)))
    times = np.concatenate([p[0] for p in parts])
    dirs = np.concatenate([p[1] for p in parts])
    kt = np.concatenate([p[2] for p in parts])
    kv = np.concatenate([p[3] for p in parts])
    train = PulseTrain(times, dirs, kt, kv, alpha, t_end)
    return train, (st, uv)


def _ppf_constants(config, alpha, timing):
    """The scalars and the band array the compiled PPF reads."""
    limits = np.array(config.band_limits() if config.avoid_bands_rad_s else (),
                      dtype=np.float64).reshape(-1, 2)
    return (float(config.gain * config.omega_max_rad_s), float(config.dead_zone),
            float(config.alpha_rate), float(config.ramp_period_s), limits, float(alpha),
            float(timing.timer_resolution_s), float(timing.loop_overhead_s))


def _compilable(u_in) -> bool:
    """Whether the compiled PPF takes ``u_in`` (a finite real number)."""
    return (isinstance(u_in, int | float | np.integer | np.floating)
            and not isinstance(u_in, bool) and math.isfinite(u_in))


# --------------------------------------------------------------------------- FBC
@dataclass(frozen=True)
class ControllerConfig:
    """Feedback controller on the encoder position (thesis section 4.2.3).

    Parameters
    ----------
    kind : {"p", "pd"}
        Proportional or proportional-derivative.
    kp : float
        Proportional gain, control units per encoder count (thesis: 0.8 to 10). [1/count]
    kd : float
        Derivative gain on the change of the error over one feedback period
        (thesis: 0.1 to 40). [1/count]
    feedback_rate_hz : float
        How often the controller reads the encoder and updates the PPF. [Hz]
    """

    kind: str = "p"
    kp: float = 1.0
    kd: float = 0.0
    feedback_rate_hz: float = 50.0

    def __post_init__(self):
        if self.kind not in ("p", "pd"):
            raise ParameterError(f"controller kind must be 'p' or 'pd', got {self.kind!r}")
        _positive("kp", self.kp, allow_zero=True)
        _positive("kd", self.kd, allow_zero=True)
        _positive("feedback_rate_hz", self.feedback_rate_hz)
        if self.kind == "p" and self.kd != 0:
            raise ParameterError(
                f"a P controller has no derivative gain, got kd={self.kd}",
                hint="use kind='pd' or kd=0",
            )


@dataclass(frozen=True)
class ControllerState:
    """What the controller remembers between updates."""

    previous_error: float | None = None  #: error at the previous update [count]


def controller_update(config: ControllerConfig, state: ControllerState, setpoint_counts: float,
                      measured_counts: float) -> tuple[int, ControllerState]:
    """One update of the P or PD controller.

    Parameters
    ----------
    config : ControllerConfig
        Gains and kind.
    state : ControllerState
        The previous error.
    setpoint_counts, measured_counts : float
        Position set-point and encoder reading. [count]

    Returns
    -------
    u : int
        Control signal sent to the PPF, rounded and saturated to ``[-32767, 32767]``. [1]
    state : ControllerState
        For the next update.

    Notes
    -----
    ``e_k = r - y_k``; P: ``u_k = K_p e_k``; PD: ``u_k = K_p e_k + K_d (e_k - e_{k-1})``
    (the first update has no derivative term). The thesis does not give the units of
    its gains; taking the error in encoder counts makes its range of ``K_p`` (0.8 to
    10) drive the PPF from a fraction of full scale to saturation for its set-points.
    """
    e = _finite("setpoint_counts", setpoint_counts) - _finite("measured_counts",
                                                               measured_counts)
    u = config.kp * e
    if config.kind == "pd" and state.previous_error is not None:
        u += config.kd * (e - state.previous_error)
    u = int(np.clip(round(u), -U_MAX, U_MAX))
    return u, ControllerState(previous_error=e)
