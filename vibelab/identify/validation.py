"""Validation of the apparatus (thesis section 4.2.1, 5.1): DAQ timing, displacement, velocity.

* :func:`daq_validation` -- the step intervals the encoder shows against the commanded
  interval: a logger that drops samples runs its file fast (thesis 5.1.1);
* :func:`displacement_validation` -- commanded against measured displacement of an
  N-step move (thesis Fig. 5-4), and :func:`displacement_bands` over a campaign;
* :func:`velocity_validation` -- measured against commanded velocity over a steady
  window found from the data (thesis Table 5-1), and :func:`velocity_shortfall_fit`
  over a campaign with its inverse.

References
----------
J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014: sections 4.2.1, 5.1.1-5.1.3,
Table 5-1, eq. 5.1, Figs. 5-4 and 5-7.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, ParameterError
from ..experiments import register
from ._base import (
    RunAnalysis,
    RunResult,
    check_length,
    counts_per_rev,
    number_param,
    pick_recording,
    step_angle,
)

__all__ = ["DaqValidationResult", "DisplacementValidationResult", "VelocityValidationResult",
           "daq_validation", "displacement_validation", "displacement_bands",
           "encoder_scale_check", "ENCODER_SCALE_TOLERANCE",
           "velocity_validation", "steady_window", "ShortfallFit", "velocity_shortfall_fit",
           "largest_clean_rate"]


def _file(path):
    return None if path is None else str(path)


# --------------------------------------------------------------------------- DAQ timing
class DaqValidationResult(RunResult, experiment="daq_validation"):
    """What a ``daq_validation`` run gives (:func:`daq_validation`).

    Attributes
    ----------
    daq_rate_hz : float
        The run's sample rate. [Hz]
    step_interval_s, measured_interval_s : float
        Commanded and measured time between the steps. [s]
    timing_error_percent : float
        ``100 (measured - commanded) / commanded``. [%]
    clean : bool
        Mean interval within two sample periods of the commanded one.
    """

    daq_rate_hz: float | None = None
    step_interval_s: float | None = None
    measured_interval_s: float | None = None
    timing_error_percent: float | None = None
    clean: bool | None = None


@register("daq_validation", role="analyse")
def daq_validation(recordings, *, system: str, params: Mapping, rig=None,
                   path=None) -> RunAnalysis:
    """Timing error of a DAQ rate: commanded step interval vs what the encoder shows.

    Parameters
    ----------
    recordings : Recording or dict of Recording
        ``motor_angle`` [rad].
    system : str
    params : mapping
        ``step_interval_s`` [s] (required): one full step is commanded every interval.
    rig : Rig, optional
    path : str or os.PathLike, optional
        The run's file, named in the errors.

    Returns
    -------
    RunAnalysis
        ``result``: ``daq_rate_hz``, ``step_interval_s``, ``measured_interval_s`` (mean
        interval between the steps in the file's time), ``timing_error_percent``,
        ``clean``.

    Notes
    -----
    A step is the first sample at which the encoder has moved half a full step from
    where it rested, at least half a commanded interval after the previous one (a
    ringing rotor crosses the threshold more than once). With one step in the record
    its interval is measured from the record's start, where the programme begins with
    a rest of one interval. Clean: the mean measured interval is within two sample periods of
    the commanded one (the step can fall anywhere in a sample, twice per interval), so
    a logger that drops samples, whose file therefore runs fast, is not clean (thesis
    5.1.1: the timing errors at 1 kHz).
    """
    rec = pick_recording(recordings, ("motor_angle",), path)
    check_length(rec, 10, "a daq_validation analysis", path)
    interval = number_param(params, "step_interval_s", required=True, positive=True,
                            path=path)
    t = rec.time
    th = np.asarray(rec["motor_angle"], dtype=np.float64)
    alpha = step_angle(rig)
    steps = []
    ref = th[0]
    last = -np.inf
    for i in range(th.size):
        # debounced: a rotor ringing about the half-step threshold is one step, and the
        # next cannot come sooner than half the commanded interval
        if abs(th[i] - ref) >= 0.5 * alpha and t[i] - last >= 0.5 * interval:
            steps.append(i)
            last = t[i]
            ref = ref + alpha * round((th[i] - ref) / alpha)
    warnings = []
    if len(steps) == 1:
        # the programme rests one interval before its first step (thesis 4.2.1)
        steps = [0] + steps
        warnings.append("one step in the record: its interval is measured from the start")
    if len(steps) < 2:
        raise ParameterError("the encoder shows no step: no interval to measure", path=path,
                             hint="record longer (duration_s) than a step interval")
    ts = t[np.asarray(steps)]
    d = np.diff(ts)
    meas = float(np.mean(d))
    err = 100.0 * (meas - interval) / interval
    clean = abs(meas - interval) <= 2.0 / rec.fs
    res = {"daq_rate_hz": float(rec.fs), "step_interval_s": interval,
           "measured_interval_s": meas, "timing_error_percent": err, "clean": bool(clean)}
    ev = {"step_times_s": ts.tolist(), "intervals_s": d.tolist(),
          "criterion": "mean interval within two sample periods of the commanded one"}

    def plot(ax):
        ax.step(t, th / alpha, where="post", lw=1, label="encoder [full steps]", zorder=3)
        # each detected step a tick on the trace, not a line across the axes: a real
        # log holds thousands of steps, whose lines would cover the whole plot
        k = np.asarray(steps)
        ax.plot(ts, th[k] / alpha, ls="none", marker="|", ms=5, mew=0.6, color="r",
                alpha=0.7,
                label=f"{ts.size} steps detected, mean interval {meas * 1e3:.4g} ms")
        ax.set_xlabel("time in the file [s]")
        ax.set_ylabel("full steps")
        ax.legend(fontsize=7, loc="upper left")

    return RunAnalysis("daq_validation", system, res, ev, tuple(warnings), _file(path), plot)


def largest_clean_rate(run_dicts: Sequence[Mapping]) -> float | None:
    """The largest DAQ rate whose daq_validation runs are all clean (None: none). [Hz]

    Parameters
    ----------
    run_dicts : sequence of mapping
        Per-run dicts; only the daq_validation runs count, each by its result's
        ``daq_rate_hz`` [Hz] and ``clean``.
    """
    by_rate: dict = {}
    for r in run_dicts:
        if r.get("experiment") == "daq_validation":
            res = r["result"]
            by_rate.setdefault(float(res["daq_rate_hz"]), []).append(bool(res["clean"]))
    ok = [f for f, v in by_rate.items() if all(v)]
    return max(ok) if ok else None


#: Largest mismatch between the encoder's advance and the commanded steps of a rotor in
#: step before the rig's ``counts_per_rev`` is called wrong. [1]
ENCODER_SCALE_TOLERANCE = 0.005


def encoder_scale_check(angle_rad, command_steps, step_angle_rad: float,
                        counts_per_rev: float | None = None, *, fs: float | None = None,
                        tolerance: float = ENCODER_SCALE_TOLERANCE, path=None) -> dict | None:
    """Refuse a wrong encoder scale: the encoder's advance against the commanded steps.

    Parameters
    ----------
    angle_rad : array_like
        Encoder angle as the rig's ``counts_per_rev`` converts it. [rad]
    command_steps : array_like
        Cumulative full steps commanded. [step]
    step_angle_rad : float
        One full step. [rad]
    counts_per_rev : float, optional
        The rig's value, named in the error with the likely true one. [counts/rev]
    fs : float, optional
        Sample rate [Hz]: the residual is judged after a 20 ms moving mean (the ring of
        each step, up to about a step at low speed, is no slip). None: sample by sample.
    tolerance : float
        Largest ratio mismatch accepted. [1]
    path : str or os.PathLike, optional
        The run's file, named in the error.

    Returns
    -------
    dict or None
        ``ratio`` (encoder advance / commanded advance: at rest after the move, else a
        least-squares slope over the whole record), ``max_residual_steps``; None when
        the move is too short to tell (``tolerance`` of it under one full step).

    Raises
    ------
    ConfigError
        The rotor was in step (the proportional fit within one full step at every
        sample, a ratio between 0.5 and 2) and the ratio is more than ``tolerance`` from
        1: ``counts_per_rev`` is wrong.

    Notes
    -----
    With a true resolution ``c_true`` read as ``c_rig``, the angle is ``theta_true
    c_true / c_rig``, so a rotor in step advances ``r = c_true / c_rig`` times the command
    at every sample: the following error grows in proportion to the move, and a slow
    move has no other lag than a fraction of a step. A pole slip instead loses four
    whole steps at once, which a proportional fit cannot follow (its residual reaches
    about two steps; a rotor that keeps slipping makes a staircase of such steps), and a
    stalled rotor does not advance at all: only runs whose proportional fit stays
    within one full step of every sample, with a ratio between 0.5 and 2 (an X2/X4
    mix-up at the extremes), are judged; a fast move whose lag exceeds a step is not
    judged either. The
    slope ``r = sum(c x) / sum(c^2)`` (``c`` the commanded, ``x`` the measured advance),
    or, when the record ends at rest (the last 10 % at one commanded step), the final
    ratio ``x / c`` there (free of the lag of the moving rotor), gives the likely true
    value ``r c_rig`` (reported rounded to a multiple of 4, as an X4 quadrature count).
    """
    x = np.asarray(angle_rad, dtype=np.float64)
    c = np.asarray(command_steps, dtype=np.float64)
    x = (x - x[0]) / step_angle_rad
    c = c - c[0]
    span = float(np.max(np.abs(c))) if c.size else 0.0
    if span * tolerance < 1.0:
        return None
    r = float(np.dot(c, x) / np.dot(c, c))
    res = x - r * c
    n = 1 if fs is None else max(1, int(round(0.02 * fs)))
    if 1 < n < res.size:
        res = np.convolve(res, np.ones(n) / n, mode="valid")
    resid = float(np.max(np.abs(res)))
    k = max(3, c.size // 10)
    if c[-k:].min() == c[-k:].max() and c[-1] != 0:
        # the move ended and the rotor rests at its step: no dynamic lag in the ratio
        r = float(np.mean(x[-k:]) / c[-1])
    out = {"ratio": r, "max_residual_steps": resid, "commanded_steps": span}
    in_step = resid < 1.0 and 0.5 <= r <= 2.0
    out["in_step"] = bool(in_step)
    if in_step and abs(r - 1.0) > tolerance:
        likely = (f"; the encoder's likely value is about {4 * round(r * counts_per_rev / 4)} "
                  f"(measured {r * counts_per_rev:.1f}, rounded to X4: 4 x its lines)"
                  if counts_per_rev else "")
        raise ConfigError(
            f"motor_angle: the encoder advanced {r:.4f} x the commanded steps of a rotor in "
            f"step ({100 * (r - 1):+.2f} %, over {tolerance:.1%}): counts_per_rev = "
            f"{counts_per_rev:g} in the rig is wrong{likely}" if counts_per_rev else
            f"motor_angle: the encoder advanced {r:.4f} x the commanded steps of a rotor in "
            f"step ({100 * (r - 1):+.2f} %, over {tolerance:.1%}): the encoder scale "
            "(counts_per_rev) is wrong", path=path,
            hint="set [channels.motor_angle] counts_per_rev in rig.toml to the encoder's "
                 "counts per revolution")
    return out


# --------------------------------------------------------------------------- displacement
class DisplacementValidationResult(RunResult, experiment="displacement_validation"):
    """What a ``displacement_validation`` run gives (:func:`displacement_validation`).

    Attributes
    ----------
    velocity_rad_s : float
        Velocity of the move. [rad/s]
    commanded_displacement_rad, measured_displacement_rad : float
        The move commanded and measured. [rad]
    error_steps : float
        Measured - commanded. [step]
    outcome : {"perfect", "fails"}
        Within one full step of the command or not.
    """

    velocity_rad_s: float | None = None
    commanded_displacement_rad: float | None = None
    measured_displacement_rad: float | None = None
    error_steps: float | None = None
    outcome: str | None = None


@register("displacement_validation", role="analyse")
def displacement_validation(recordings, *, system: str, params: Mapping, rig=None,
                            path=None) -> RunAnalysis:
    """Commanded vs measured displacement of an N-step move (thesis Fig. 5-4).

    Parameters
    ----------
    recordings : Recording or dict of Recording
        ``motor_angle`` [rad]; ``command_steps`` when present (else ``steps``).
    system : str
    params : mapping
        ``steps`` (full steps commanded) unless ``command_steps`` is recorded;
        ``velocity_rad_s`` [rad/s] (else the largest set-point).
    rig : Rig, optional
    path : str or os.PathLike, optional
        The run's file, named in the errors.

    Returns
    -------
    RunAnalysis
        ``result``: ``velocity_rad_s``, ``commanded_displacement_rad``,
        ``measured_displacement_rad``, ``error_steps``, ``outcome`` ("perfect" or
        "fails").

    Notes
    -----
    The measured displacement is the encoder's final value (mean of the last 10 % of
    the record, after the settle) less its first. Perfect: within one full step of the
    command. A stepper that loses synchronism loses whole pole pitches (four full
    steps) or stops, so an error of a step or more is a failed move. With
    ``command_steps`` the encoder's scale is checked first
    (:func:`encoder_scale_check`): a rotor in step whose encoder advances more than
    0.5 % off the command makes the run fail with an error naming ``counts_per_rev``.

    Raises
    ------
    ConfigError
        The encoder's advance is off the commanded steps by more than 0.5 % on a rotor
        in step: the rig's ``counts_per_rev`` is wrong.
    """
    rec = pick_recording(recordings, ("motor_angle",), path)
    check_length(rec, 10, "a displacement_validation analysis", path)
    alpha = step_angle(rig)
    th = np.asarray(rec["motor_angle"], dtype=np.float64)
    if "command_steps" in rec.channels:
        n = float(rec["command_steps"][-1] - rec["command_steps"][0])
    else:
        n = number_param(params, "steps", required=True, path=path)
    v = number_param(params, "velocity_rad_s", path=path)
    if v is None:
        if "command_velocity" not in rec.channels:
            raise ParameterError("the run needs the parameter velocity_rad_s", path=path,
                                 hint="give --param velocity_rad_s=VALUE or record the "
                                      "set-point")
        v = float(np.max(np.abs(rec["command_velocity"])))
    scale = None
    if "command_steps" in rec.channels:
        scale = encoder_scale_check(th, rec["command_steps"], alpha,
                                    counts_per_rev(rig), fs=rec.fs, path=path)
    k = max(3, th.size // 10)
    meas = float(np.mean(th[-k:]) - th[0])
    cmd = n * alpha
    err = (meas - cmd) / alpha
    outcome = "perfect" if abs(err) < 1.0 else "fails"
    res = {"velocity_rad_s": v, "commanded_displacement_rad": cmd,
           "measured_displacement_rad": meas, "error_steps": err, "outcome": outcome}
    ev = {"criterion": "perfect when within one full step of the command",
          "final_window_s": [float(rec.time[-k]), float(rec.time[-1])],
          "encoder_scale": scale}
    t = rec.time

    def plot(ax):
        ax.plot(t, th - th[0], lw=1, label="encoder")
        ax.axhline(cmd, color="k", ls=":", label=f"commanded {cmd:.3f} rad")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("displacement [rad]")

    return RunAnalysis("displacement_validation", system, res, ev, (), _file(path), plot)


def displacement_bands(velocities_rad_s, outcomes) -> dict:
    """Perfect / unreliable / fails bands over velocity (thesis Fig. 5-4: 22.8, 28.6 rad/s).

    Parameters
    ----------
    velocities_rad_s : sequence of float
    outcomes : sequence of {"perfect", "fails"}

    Returns
    -------
    dict
        ``perfect_below_rad_s`` (every run at or below it was perfect: the highest such
        velocity), ``fails_above_rad_s`` (every run at or above it failed: the lowest),
        the unreliable band between them and the ``rule``.
    """
    v = np.asarray(velocities_rad_s, dtype=np.float64)
    ok = np.asarray([o == "perfect" for o in outcomes])
    if v.size == 0:
        return {"perfect_below_rad_s": None, "fails_above_rad_s": None,
                "unreliable_rad_s": None, "rule": "no runs"}
    order = np.argsort(v, kind="stable")
    v, ok = v[order], ok[order]
    first_fail = np.flatnonzero(~ok)
    perfect_to = float(v[first_fail[0] - 1]) if first_fail.size and first_fail[0] > 0 else (
        float(v[-1]) if not first_fail.size else None)
    last_ok = np.flatnonzero(ok)
    fails_from = float(v[last_ok[-1] + 1]) if last_ok.size and last_ok[-1] + 1 < v.size else (
        float(v[0]) if not last_ok.size else None)
    unrel = None
    if perfect_to is not None and fails_from is not None:
        unrel = [perfect_to, fails_from]
    return {"perfect_below_rad_s": perfect_to, "fails_above_rad_s": fails_from,
            "unreliable_rad_s": unrel,
            "rule": "perfect up to the last velocity before the first failed move; fails "
                    "from the first velocity after the last perfect move; unreliable between"}


# --------------------------------------------------------------------------- velocity
def steady_window(t, angle, setpoint, *, block_s: float = 0.05, tolerance: float = 0.01,
                  quantum_rad: float | None = None) -> tuple[int, int]:
    """Sample range ``[i0, i1)`` where the velocity is steady at a constant set-point.

    Parameters
    ----------
    t, angle, setpoint : array_like
        Times [s], encoder angle [rad], velocity set-point [rad/s].
    block_s : float
        Block length over which the mean velocity is taken. [s]
    tolerance : float
        A block is steady when its mean velocity is within ``tolerance`` of the
        set-point's magnitude (or two encoder counts per block, if larger) of the mean
        over the last half of the plateau. [1]
    quantum_rad : float, optional
        Encoder resolution. [rad]

    Notes
    -----
    The plateau is the last stretch where the set-point is constant (within 0.5 %, and
    not zero). Its
    blocks' mean velocities ``(theta_end - theta_start) / block`` are compared with the
    reference; the window starts at the first block from which every later block is
    steady: the ramp's transient and the rotor's ringing are left out by what the data
    show, not by a fixed time.
    """
    t = np.asarray(t, dtype=np.float64)
    th = np.asarray(angle, dtype=np.float64)
    sp = np.asarray(setpoint, dtype=np.float64)
    last = sp[-1]
    if last == 0:
        nz = np.flatnonzero(sp != 0)
        if nz.size == 0:
            raise ParameterError("the set-point is zero throughout: no velocity to validate")
        last = sp[nz[-1]]
    # constant: within 0.5 % of the last value (a logged analogue set-point is noisy)
    on = np.flatnonzero(np.abs(sp - last) <= 0.005 * abs(last))
    end = int(on[-1]) + 1
    brk = np.flatnonzero(np.diff(on) != 1)
    start = int(on[brk[-1] + 1]) if brk.size else int(on[0])
    fs = 1.0 / float(np.median(np.diff(t)))
    nb = max(2, int(round(block_s * fs)))
    n_blocks = (end - start) // nb
    if n_blocks < 4:
        raise ParameterError(
            f"the constant set-point lasts {(end - start) / fs:.3f} s: at least "
            f"{4 * nb / fs:.2f} s (four {block_s:g} s blocks) is needed",
            hint="hold the velocity longer (hold_s)")
    idx = start + nb * np.arange(n_blocks + 1)
    idx[-1] = min(idx[-1], end - 1)
    vb = np.diff(th[idx]) / np.diff(t[idx])
    ref = float(np.mean(vb[n_blocks // 2:]))
    q = quantum_rad or 0.0
    tol = max(tolerance * abs(last), 2 * q / block_s)
    bad = np.flatnonzero(np.abs(vb - ref) > tol)
    first = int(bad[-1]) + 1 if bad.size else 0
    if first >= n_blocks - 1:
        first = n_blocks // 2
    return int(idx[first]), int(idx[-1]) + 1


#: Largest shortfall, as a fraction of the set-point, of a rotor still in step: six times
#: the firmware's worst in-step shortfall (thesis Table 5-1), far below a stalled rotor's.
IN_STEP_SHORTFALL = 0.2


class VelocityValidationResult(RunResult, experiment="velocity_validation"):
    """What a ``velocity_validation`` run gives (:func:`velocity_validation`).

    Attributes
    ----------
    setpoint_velocity_rad_s, measured_velocity_rad_s : float
        Commanded and measured plateau velocity. [rad/s]
    shortfall_rad_s : float
        Set-point - measured. [rad/s]
    window_s : list of float
        The plateau's window ``[start, end]``. [s]
    in_step : bool
        The shortfall is below 0.2 x the set-point (the rotor kept step).
    """

    setpoint_velocity_rad_s: float | None = None
    measured_velocity_rad_s: float | None = None
    shortfall_rad_s: float | None = None
    window_s: list | None = None
    in_step: bool | None = None


@register("velocity_validation", role="analyse")
def velocity_validation(recordings, *, system: str, params: Mapping, rig=None,
                        path=None) -> RunAnalysis:
    """Measured vs commanded velocity over a steady window (thesis Table 5-1).

    Parameters
    ----------
    recordings : Recording or dict of Recording
        ``motor_angle`` [rad] and ``command_velocity`` [rad/s].
    system : str
    params : mapping
        Not needed (the set-point is recorded).
    rig : Rig, optional
        Encoder resolution for the steadiness tolerance.
    path : str or os.PathLike, optional
        The run's file, named in the errors.

    Returns
    -------
    RunAnalysis
        ``result``: ``setpoint_velocity_rad_s``, ``measured_velocity_rad_s`` (the mean
        over the steady window, ``(theta_1 - theta_0)/(t_1 - t_0)``: no filter, error one
        count over the window), ``shortfall_rad_s`` (set-point - measured),
        ``window_s``.
    """
    rec = pick_recording(recordings, ("motor_angle", "command_velocity"), path)
    check_length(rec, 20, "a velocity_validation analysis", path)
    t = rec.time
    th = np.asarray(rec["motor_angle"], dtype=np.float64)
    sp = np.asarray(rec["command_velocity"], dtype=np.float64)
    cpr = counts_per_rev(rig)
    q = 2 * math.pi / cpr if cpr else None
    try:
        i0, i1 = steady_window(t, th, sp, quantum_rad=q)
    except ParameterError as exc:
        raise ParameterError(exc.message, path=path, hint=exc.hint) from None
    v_sp = float(sp[i1 - 1])
    v_m = float((th[i1 - 1] - th[i0]) / (t[i1 - 1] - t[i0]))
    # A rotor in step turns at the step rate less the firmware's timing shortfall (3.5 %
    # at 70 rad/s in thesis Table 5-1); one that lost synchronism vibrates about a much
    # lower mean. Its "shortfall" measures the stall, not the firmware, and is kept out
    # of the shortfall fit.
    in_step = bool(abs(v_sp - v_m) <= IN_STEP_SHORTFALL * abs(v_sp))
    res = {"setpoint_velocity_rad_s": v_sp, "measured_velocity_rad_s": v_m,
           "shortfall_rad_s": v_sp - v_m, "window_s": [float(t[i0]), float(t[i1 - 1])],
           "in_step": in_step}
    ev = {"criterion": "from the first 50 ms block after which every block's mean velocity "
                       "is within 1 % (or 2 counts) of the plateau's",
          "resolution_rad_s": None if q is None else q / float(t[i1 - 1] - t[i0]),
          "in_step_rule": f"|shortfall| <= {IN_STEP_SHORTFALL:g} x set-point"}
    warnings = () if in_step else (
        f"the rotor is not in step: {v_m:.3g} rad/s measured for {v_sp:.3g} rad/s "
        "commanded (lost synchronism); left out of the shortfall fit",)

    def plot(ax):
        n = max(3, int(round(0.02 * rec.fs)))
        v = (th[n:] - th[:-n]) * rec.fs / n
        ax.plot(t[n // 2:n // 2 + v.size], v, lw=0.7, label="encoder velocity (20 ms)")
        ax.plot(t, sp, lw=1, label="set-point")
        ax.axvspan(t[i0], t[i1 - 1], color="g", alpha=0.12,
                   label=f"steady window: {v_m:.3f} rad/s")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("velocity [rad/s]")

    return RunAnalysis("velocity_validation", system, res, ev, warnings, _file(path), plot)


@dataclass(frozen=True)
class ShortfallFit:
    """Shortfall ``s(v) = sum_k c_k v^k`` (``k = 1..degree``, no constant) and its inverse.

    Attributes
    ----------
    coefficients : ndarray
        ``c_1 .. c_degree``. [rad/s per (rad/s)^k]
    degree : int
    r_squared : float
        ``1 - SS_res / SS_tot`` of the shortfall. [1]
    setpoints_rad_s, shortfalls_rad_s : ndarray
        The data. [rad/s]
    rule : str
    """

    coefficients: np.ndarray
    degree: int
    r_squared: float
    setpoints_rad_s: np.ndarray
    shortfalls_rad_s: np.ndarray
    rule: str

    def shortfall(self, v):
        """``s(v)``. [rad/s]

        Parameters
        ----------
        v : float or array_like
            Set-point velocities. [rad/s]

        Returns
        -------
        float or ndarray
            ``sum_k c_k v^k``, shaped like ``v``. [rad/s]
        """
        v = np.asarray(v, dtype=np.float64)
        return sum(c * v ** (k + 1) for k, c in enumerate(self.coefficients))

    def measured(self, v_cmd):
        """The velocity a set-point gives, ``v - s(v)``. [rad/s]

        Parameters
        ----------
        v_cmd : float or array_like
            Set-point velocities. [rad/s]

        Returns
        -------
        float or ndarray
            The measured velocity the fit predicts for each, shaped like ``v_cmd``.
            [rad/s]
        """
        return np.asarray(v_cmd, dtype=np.float64) - self.shortfall(v_cmd)

    def command_for(self, v_wanted: float) -> float:
        """The set-point that gives ``v_wanted`` (the inverse of :meth:`measured`). [rad/s]

        Parameters
        ----------
        v_wanted : float
            Velocity wanted, signed. [rad/s]

        Returns
        -------
        float
            The set-point ``v`` with ``measured(v) = |v_wanted|`` on ``v >= 0`` (root
            found by Brent's method), with the sign of ``v_wanted``; 0 for 0. [rad/s]

        Raises
        ------
        ParameterError
            ``v_wanted`` beyond what the fit reaches within twice the data's range.
        """
        from scipy.optimize import brentq

        v_w = float(v_wanted)
        if v_w == 0:
            return 0.0
        sgn = math.copysign(1.0, v_w)
        hi = 2.0 * float(np.max(np.abs(self.setpoints_rad_s))) + abs(v_w)

        def f(x):
            return float(self.measured(x)) - abs(v_w)

        if f(0.0) * f(hi) > 0:
            raise ParameterError(f"no set-point up to {hi:.3g} rad/s gives {v_w} rad/s by the "
                                 "fit", hint="validate velocities closer to the one wanted")
        return sgn * brentq(f, 0.0, hi, xtol=1e-12)


def velocity_shortfall_fit(setpoints_rad_s, shortfalls_rad_s, *,
                           degree: int | None = None) -> ShortfallFit:
    """Polynomial fit of the velocity shortfall over a campaign (thesis eq. 5.1, Fig. 5-7).

    Parameters
    ----------
    setpoints_rad_s, shortfalls_rad_s : sequence of float
        One pair per velocity_validation run. [rad/s]
    degree : int, optional
        1 to 3; default chosen by the corrected Akaike criterion (AICc) among the degrees
        the data support (``n >= degree + 2``).

    Returns
    -------
    ShortfallFit

    Notes
    -----
    The polynomial has no constant term: a zero set-point moves nothing (Table 5-1's
    first row). The firmware's overhead ``t_o`` per step makes the true velocity
    ``alpha / (alpha / v + t_o)``, a shortfall ``v^2 t_o / alpha - ...``: mostly
    quadratic, which is why the thesis saw a "non-linear growth" and fitted a cubic
    (eq. 5.1, R^2 = 0.999). AICc (``n log(SS/n) + 2k + 2k(k+1)/(n-k-1)``) stops a
    higher degree from fitting the noise.
    """
    v = np.asarray(setpoints_rad_s, dtype=np.float64)
    s = np.asarray(shortfalls_rad_s, dtype=np.float64)
    if v.shape != s.shape or v.ndim != 1:
        raise ParameterError("set-points and shortfalls must be 1-D of one length")
    n = v.size
    if degree is not None and degree not in (1, 2, 3):
        raise ParameterError(f"degree must be 1, 2 or 3, got {degree}")
    cands = [degree] if degree is not None else [d for d in (1, 2, 3) if n >= d + 2]
    if not cands or n < (degree or 1) + 1:
        raise ParameterError(f"{n} velocity_validation run(s): a shortfall fit needs at "
                             "least three set-points", hint="validate more velocities")
    best = None
    ss_tot = float(np.sum((s - s.mean()) ** 2))
    for d in cands:
        X = np.column_stack([v ** (k + 1) for k in range(d)])
        c, *_ = np.linalg.lstsq(X, s, rcond=None)
        ss = float(np.sum((s - X @ c) ** 2))
        k = d
        aicc = (n * math.log(max(ss, 1e-300) / n) + 2 * k
                + (2 * k * (k + 1) / (n - k - 1) if n - k - 1 > 0 else np.inf))
        if best is None or aicc < best[0]:
            best = (aicc, d, c, ss)
    _, d, c, ss = best
    r2 = 1.0 - ss / ss_tot if ss_tot > 0 else 1.0
    rule = (f"degree {d} given" if degree is not None else
            f"degree {d} of {cands} by AICc") + ", no constant term"
    return ShortfallFit(np.asarray(c), d, r2, v, s, rule)
