"""The drive's limits: loss of synchronism on a ramp, and survival of a velocity jump.

Per run: :func:`max_velocity` finds when a slow velocity ramp loses synchronism and the
set-point then (thesis section 4.2.2, 5.2.1); :func:`max_acceleration` judges whether a
one-step jump survived (thesis section 4.2.2, Tables 5-2/5-3). Per system:
:func:`max_jump_curve` collects the jumps into both bounds per initial velocity and fits
the curve of thesis Figs. 5-12/5-13.

Loss of synchronism is defined physically: a hybrid stepper's rotor that falls behind
its field by more than two full steps is pulled to the *next* stable position, a pole
pitch (four full steps, one electrical cycle of ``N_r theta``) behind. So the run lost
synchronism at the first sample where the following error -- the commanded angle
(``command_steps`` times the full-step angle) minus the encoder angle -- has grown by a
pole pitch over its value at the start of the run.

References
----------
J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014: sections 4.2.2, 5.2.1, 5.2.2,
Tables 5-2 and 5-3, Figs. 5-8, 5-12, 5-13.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..experiments import register
from ..mechanics.stepper import STEPS_PER_ELECTRICAL_CYCLE
from ._base import (
    RunAnalysis,
    RunResult,
    channel,
    check_length,
    number_param,
    pick_recording,
    step_angle,
)

__all__ = ["MaxVelocityResult", "MaxAccelerationResult",
           "following_error", "loss_of_synchronism", "max_velocity", "max_acceleration",
           "MaxJumpCurve", "max_jump_curve", "POLE_PITCH_STEPS"]

#: One pole pitch of a two-phase hybrid stepper in full steps: one electrical cycle.
POLE_PITCH_STEPS = STEPS_PER_ELECTRICAL_CYCLE

#: The two stall criteria agree when the velocity collapse (a 20 ms difference below half
#: the set-point, lasting 0.1 s) is found within this of the pole slip: the centred
#: difference can see a stopped rotor 10 ms early, and a slipping rotor takes a few
#: tens of ms to fall below half the set-point. [s]
_COLLAPSE_AGREEMENT_S = 0.05


def following_error(t, motor_angle, command_velocity, command_steps=None,
                    step_angle_rad: float = 2 * math.pi / 200):
    """Commanded minus measured angle. [rad]

    Parameters
    ----------
    t : array_like
        Sample times. [s]
    motor_angle : array_like
        Encoder angle. [rad]
    command_velocity : array_like
        Velocity set-point. [rad/s]
    command_steps : array_like, optional
        Cumulative full steps issued. [step] Without it the commanded angle is the
        integral of the set-point, which drifts from the pulses by the firmware's
        velocity shortfall (thesis Table 5-1).
    step_angle_rad : float
        One full step. [rad]

    Returns
    -------
    ndarray
        ``theta_cmd - theta``, zero at the first sample. [rad]
    """
    t = np.asarray(t, dtype=np.float64)
    if command_steps is not None:
        cmd = np.asarray(command_steps, dtype=np.float64) * step_angle_rad
    else:
        v = np.asarray(command_velocity, dtype=np.float64)
        cmd = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    e = cmd - np.asarray(motor_angle, dtype=np.float64)
    return e - e[0]


def loss_of_synchronism(t, error, *, step_angle_rad: float,
                        pole_pitch_steps: float = POLE_PITCH_STEPS,
                        moving=None) -> int | None:
    """Index of the first sample where ``|error|`` has grown by a pole pitch (None: never).

    Parameters
    ----------
    t : array_like
        Sample times. [s]
    error : array_like
        Following error, zero at the start (:func:`following_error`). [rad]
    step_angle_rad : float
        One full step. [rad]
    pole_pitch_steps : float
        Growth that counts as a slip, in full steps (4: one pole pitch).
    moving : array_like of bool, optional
        Only these samples count (e.g. where the set-point is not zero: a rotor that
        overruns when the pulses stop has not stalled on the ramp).
    """
    e = np.abs(np.asarray(error, dtype=np.float64))
    hit = np.flatnonzero(e > pole_pitch_steps * step_angle_rad)
    if moving is not None:
        hit = hit[np.asarray(moving, dtype=bool)[hit]]
    return int(hit[0]) if hit.size else None


def _velocity_collapse(t, motor_angle, command_velocity, fs, fraction=0.5,
                       window_s=0.02, persist_s=0.1) -> int | None:
    """First sample of the first stretch of at least ``persist_s`` (or to the end of the
    moving set-point) where the encoder velocity stays below ``fraction`` of it."""
    n = max(3, int(round(window_s * fs)) | 1)
    th = np.asarray(motor_angle, dtype=np.float64)
    if th.size <= n:
        return None
    half = n // 2
    v = np.full(th.size, np.nan)
    v[half:-half] = (th[n - 1:] - th[:-(n - 1)]) / ((n - 1) / fs)
    sp = np.asarray(command_velocity, dtype=np.float64)
    moving = np.abs(sp) > 0
    bad = moving & (np.abs(v) < fraction * np.abs(sp))
    need = max(1, int(round(persist_s * fs)))
    i = 0
    while i < th.size:
        if not bad[i]:
            i += 1
            continue
        j = i
        while j < th.size and bad[j]:
            j += 1
        # a stretch that lasts, or that ends only because the set-point stopped
        if j - i >= need or ((j == th.size or not moving[j]) and j - i >= 3):
            return i
        i = j
    return None


def _velocity_before(t, angle, t_s, span=(0.1, 0.02)) -> float | None:
    """Encoder velocity extrapolated to ``t_s`` by a quadratic fit before it. [rad/s]"""
    sel = (t >= t_s - span[0]) & (t <= t_s - span[1])
    if np.count_nonzero(sel) < 5:
        return None
    return float(np.polyfit(t[sel] - t_s, angle[sel], 2)[1])


def _angle_and_setpoint(recordings, what: str, path):
    """The recording of a velocity run with its time [s], encoder angle [rad] and
    velocity set-point [rad/s]; at least 10 samples."""
    rec = pick_recording(recordings, ("motor_angle", "command_velocity"), path)
    check_length(rec, 10, what, path)
    return rec, rec.time, channel(rec, "motor_angle"), channel(rec, "command_velocity")


def _plot_setpoint_and_encoder(ax, t, setpoint, angle, fs, span_s):
    """The set-point and the encoder's velocity as a difference over ``span_s`` [s]
    (at least 3 samples), the evidence of both limits' figures."""
    ax.plot(t, setpoint, lw=1.0, label="set-point")
    n = max(3, int(round(span_s * fs)))
    if angle.size > n:
        v = (angle[n:] - angle[:-n]) * fs / n
        ax.plot(t[n // 2:n // 2 + v.size], v, lw=0.7,
                label=f"encoder velocity ({1e3 * span_s:g} ms)")


def _approach_slip(t, th, sp, err, k, k_ramp, alpha, pole_slip, fs):
    """An approach slip at sample ``k`` (before ``k_ramp``, where the ramp starts): its
    description, and the ramp's own slip (None: the rotor does not run the ramp in
    step, or runs it without slipping)."""
    e = np.asarray(err, dtype=np.float64) / alpha
    ok = np.flatnonzero(np.abs(e[:k]) <= 1.0)
    k_in = int(ok[-1]) if ok.size else 0
    info = {"velocity_rad_s": float(sp[k]), "time_s": float(t[k]),
            "band_rad_s": [float(min(abs(sp[k_in]), abs(sp[k]))),
                           float(max(abs(sp[k_in]), abs(sp[k])))]}
    if k_ramp >= t.size:
        return info, None
    n = max(3, int(round(0.02 * fs)))
    seg = slice(k_ramp, min(t.size, k_ramp + n))
    if seg.stop - seg.start < 3:
        return info, None
    v_enc = (th[seg.stop - 1] - th[seg.start]) / (t[seg.stop - 1] - t[seg.start])
    v_sp = float(np.mean(sp[seg]))
    if not abs(v_enc - v_sp) <= 0.1 * abs(v_sp):
        return info, None  # the rotor does not run the ramp in step
    if not pole_slip:
        later = _velocity_collapse(t[k_ramp:], th[k_ramp:], sp[k_ramp:], fs)
        return info, None if later is None else k_ramp + later
    pole = POLE_PITCH_STEPS * round(float(np.mean(e[seg])) / POLE_PITCH_STEPS)
    moving = np.abs(sp[k_ramp:]) > 0
    hit = np.flatnonzero((np.abs(e[k_ramp:] - pole) > POLE_PITCH_STEPS) & moving)
    return info, None if hit.size == 0 else k_ramp + int(hit[0])


class MaxVelocityResult(RunResult, experiment="max_velocity"):
    """What a ``max_velocity`` run gives (:func:`max_velocity`).

    Attributes
    ----------
    stalled : bool
        The rotor lost synchronism on the ramp.
    stall_velocity_rad_s, stall_velocity_uncertainty_rad_s : float or None
        Set-point at the loss of synchronism and its uncertainty. [rad/s]
    measured_velocity_at_stall_rad_s : float or None
        Encoder velocity just before the stall. [rad/s]
    stall_time_s : float or None
        When synchronism was lost. [s]
    practical_max_velocity_rad_s : float or None
        ``(1 - margin)`` x the stall velocity. [rad/s]
    margin : float
        The practical maximum's margin. [1]
    ramp_rate_rad_s2 : float
        The slow ramp's rate (given or estimated). [rad/s^2]
    slip_phase : {"ramp", "approach"} or None
        Where the rotor slipped.
    approach_slip : dict or None
        ``velocity_rad_s``, ``time_s``, ``band_rad_s`` of a slip on the approach.
    stall_velocity_collapse_rad_s, stall_time_collapse_s : float or None
        The stall found from the measured velocity collapsing. [rad/s], [s]
    stall_methods_agree : bool or None
        Both criteria within 0.05 s (None without ``command_steps`` or a stall).
    max_setpoint_reached_rad_s : float or None
        How far the ramp went in step, written only without a stall on it. [rad/s]
    """

    stalled: bool | None = None
    stall_velocity_rad_s: float | None = None
    stall_velocity_uncertainty_rad_s: float | None = None
    measured_velocity_at_stall_rad_s: float | None = None
    stall_time_s: float | None = None
    practical_max_velocity_rad_s: float | None = None
    margin: float | None = None
    ramp_rate_rad_s2: float | None = None
    slip_phase: str | None = None
    approach_slip: dict | None = None
    stall_velocity_collapse_rad_s: float | None = None
    stall_time_collapse_s: float | None = None
    stall_methods_agree: bool | None = None
    max_setpoint_reached_rad_s: float | None = None


@register("max_velocity", role="analyse")
def max_velocity(recordings, *, system: str, params: Mapping, rig=None, margin: float = 0.05,
                 path=None) -> RunAnalysis:
    """Stall velocity of a max-velocity ramp (thesis section 4.2.2, 5.2.1).

    Parameters
    ----------
    recordings : Recording or dict of Recording
        With ``motor_angle`` [rad] and ``command_velocity`` [rad/s]; ``command_steps``
        [step] used when present.
    system : str
        ``"motor"`` or ``"drive"``.
    params : mapping
        ``ramp_rate_rad_s2`` [rad/s^2] if known (else estimated from the set-point);
        ``start_velocity_rad_s`` [rad/s], where the slow ramp starts (the approach
        from rest before it is no part of the pull-out test; without it the whole
        record is taken as the ramp, with a warning).
    rig : Rig, optional
        For the full-step angle (200 steps/rev without).
    margin : float
        Practical maximum = ``(1 - margin)`` x stall velocity (thesis 5.2.1: 5 %). [1]
    path : str or os.PathLike, optional
        The run's file, named in the errors.

    Returns
    -------
    RunAnalysis
        ``result``: ``stalled``, ``stall_velocity_rad_s`` (the set-point when
        synchronism was lost), ``stall_velocity_uncertainty_rad_s`` (one sample of the
        ramp, plus twice the ramp rate times the command's alignment uncertainty when
        the command was rebuilt from the parameters), ``stall_velocity_collapse_rad_s``
        and ``stall_time_collapse_s`` (the stall found from the measured velocity
        collapsing, on the ramp), ``stall_methods_agree`` (both criteria within 0.05 s;
        None without ``command_steps`` or a stall),
        ``measured_velocity_at_stall_rad_s``, ``stall_time_s``,
        ``practical_max_velocity_rad_s``, ``slip_phase`` (``"ramp"``: the pull-out,
        ``"approach"``: a slip before the ramp started and none on it, None: no slip)
        and ``approach_slip`` (``velocity_rad_s``, ``time_s``, ``band_rad_s``: the
        set-points over which the following error grew from in step to the slip; None
        without one); without a stall on the ramp the velocity values are None and
        ``max_setpoint_reached_rad_s`` says how far the ramp went in step.

    Notes
    -----
    The stall is the first sample where the following error has grown by a pole pitch
    (:func:`loss_of_synchronism`); without ``command_steps`` it is the first sample where
    the encoder velocity (20 ms difference) falls below half the set-point and stays
    there for 0.1 s (a stalled rotor does not catch a running ramp again; a warning says
    so: that criterion fires a few ms after the slip). The set-point
    there is known to ``+/- r / fs`` (``r`` the ramp rate): the slip happened at some time
    within the sample interval before its detection. The encoder velocity at the stall is
    the slope at ``t_s`` of a quadratic least-squares fit to the encoder angle over
    ``[t_s - 0.1, t_s - 0.02]`` s, where the rotor still follows (averaging the ringing at
    the step rate).

    The stall velocity is the pull-out, which the slow ramp measures: a slip before the
    set-point reached ``start_velocity_rad_s`` happened on the fast approach, where a
    low-speed resonance (the step rate ``N_r omega / 2 pi`` near the rotor's natural
    frequency or a fraction of it) can lose step far below the pull-out. Such a slip is
    reported as ``approach_slip`` with the band of set-points from the last sample the
    following error was within one full step of its pole to the slip, and a warning.
    If the rotor locked in again and runs the ramp in step (encoder velocity over the
    20 ms at the ramp's start within 10 % of the set-point), the ramp's own slip, a
    pole pitch from the pole it runs at there, is the stall; otherwise the run gives
    no stall.
    """
    if not 0 <= margin < 1:
        raise ParameterError(f"margin must be in [0, 1), got {margin}")
    rec, t, th, sp = _angle_and_setpoint(recordings, "a max_velocity analysis", path)
    alpha = step_angle(rig)
    warnings = []
    steps = rec["command_steps"] if "command_steps" in rec.channels else None
    if steps is not None:
        err = following_error(t, th, sp, steps, alpha)
        k = loss_of_synchronism(t, err, step_angle_rad=alpha, moving=np.abs(sp) > 0)
        criterion = (f"following error (command_steps x full step - encoder) grew by a pole "
                     f"pitch ({POLE_PITCH_STEPS} full steps)")
    else:
        err = following_error(t, th, sp, None, alpha)
        k = _velocity_collapse(t, th, sp, rec.fs)
        criterion = "encoder velocity (20 ms difference) fell below half the set-point"
        warnings.append("no command_steps channel: the stall is where the velocity "
                        "collapses, a few ms after the slip itself")
    v_start = number_param(params, "start_velocity_rad_s", path=path)
    approach = None
    if v_start is not None and v_start > 0 and k is not None:
        reached = np.flatnonzero(np.abs(sp) >= abs(v_start) - 1e-9)
        k_ramp = int(reached[0]) if reached.size else t.size
        if k < k_ramp:
            approach, k = _approach_slip(t, th, sp, err, k, k_ramp, alpha, steps is not None,
                                         rec.fs)
            band = approach["band_rad_s"]
            if k is None:
                warnings.append(
                    f"the rotor slipped on the approach at {approach['velocity_rad_s']:.3g} "
                    f"rad/s set-point, before the ramp's start at {v_start:g} rad/s: a "
                    f"low-speed resonance in {band[0]:.3g}-{band[1]:.3g} rad/s, not the "
                    "pull-out; the run gives no stall velocity (start the ramp below the "
                    "band or approach it more slowly)")
            else:
                warnings.append(
                    f"the rotor slipped on the approach at {approach['velocity_rad_s']:.3g} "
                    f"rad/s set-point (a low-speed resonance in {band[0]:.3g}-"
                    f"{band[1]:.3g} rad/s), locked in again, and pulled out on the ramp")
    elif v_start is None and k is not None:
        warnings.append("start_velocity_rad_s not given: a slip anywhere in the record is "
                        "taken as the ramp's pull-out")
    rate = number_param(params, "ramp_rate_rad_s2", positive=True, path=path)
    if rate is None:
        dv = np.diff(sp) * rec.fs
        moving = dv[dv > 0]
        rate = float(np.median(moving)) if moving.size else float("nan")
        warnings.append("ramp_rate_rad_s2 not given: estimated from the set-point")
    res = {"stalled": k is not None, "stall_velocity_rad_s": None,
           "stall_velocity_uncertainty_rad_s": None,
           "measured_velocity_at_stall_rad_s": None, "stall_time_s": None,
           "practical_max_velocity_rad_s": None, "margin": margin,
           "ramp_rate_rad_s2": rate,
           "slip_phase": "ramp" if k is not None else (
               "approach" if approach is not None else None),
           "approach_slip": approach}
    ev = {"criterion": criterion, "step_angle_rad": alpha, "fs_hz": rec.fs,
          "stall_sample": k}
    # the command's alignment to the encoder when it was rebuilt from the parameters
    tau_unc = float((rec.meta.get("command") or {}).get("offset_uncertainty_s") or 0.0)
    # the stall found the other way: the measured velocity collapsing on the ramp
    k0 = 0
    if v_start is not None and v_start > 0:
        reached = np.flatnonzero(np.abs(sp) >= abs(v_start) - 1e-9)
        k0 = int(reached[0]) if reached.size else t.size
    kc = _velocity_collapse(t[k0:], th[k0:], sp[k0:], rec.fs) if k0 < t.size else None
    kc = None if kc is None else k0 + kc
    res.update(stall_velocity_collapse_rad_s=None if kc is None else float(sp[kc]),
               stall_time_collapse_s=None if kc is None else float(t[kc]),
               stall_methods_agree=None)
    if k is not None:
        ts = float(t[k])
        v_sp = float(sp[k])
        # one sample, and the offset's error twice: it moves both the command the
        # following error is taken against and the set-point read off at the stall
        unc = abs(rate) / rec.fs + 2.0 * abs(rate) * tau_unc
        v_enc = _velocity_before(t, th, ts)
        if v_enc is None:
            warnings.append("less than 0.1 s of record before the stall: no encoder velocity")
        res.update(stall_velocity_rad_s=v_sp, stall_velocity_uncertainty_rad_s=unc,
                   measured_velocity_at_stall_rad_s=v_enc, stall_time_s=ts,
                   practical_max_velocity_rad_s=(1 - margin) * v_sp)
        ev.update(following_error_at_stall_rad=float(err[k]),
                  encoder_fit_window_s=[ts - 0.1, ts - 0.02],
                  command_offset_uncertainty_s=tau_unc)
        if steps is not None:
            agree = kc is not None and abs(float(t[kc]) - ts) <= _COLLAPSE_AGREEMENT_S
            res["stall_methods_agree"] = bool(agree)
            ev["stall_time_difference_s"] = None if kc is None else float(t[kc]) - ts
            if not agree:
                warnings.append(
                    "the two stall criteria disagree: the following error grew by a pole "
                    f"pitch at {ts:.3f} s but the measured velocity "
                    + ("never collapsed" if kc is None else
                       f"collapsed at {float(t[kc]):.3f} s")
                    + f" (agreement within {_COLLAPSE_AGREEMENT_S:g} s); check the run's "
                    "parameters and the encoder")
    elif approach is None:
        res["max_setpoint_reached_rad_s"] = float(np.max(np.abs(sp)))
        warnings.append("no loss of synchronism in the run: the stall velocity is above "
                        f"{res['max_setpoint_reached_rad_s']:.3g} rad/s")
    else:
        res["max_setpoint_reached_rad_s"] = approach["velocity_rad_s"]
    ev["max_following_error_steps"] = float(np.max(np.abs(err)) / alpha)

    def plot(ax):
        _plot_setpoint_and_encoder(ax, t, sp, th, rec.fs, 0.02)
        if k is not None:
            ax.axvline(t[k], color="r", ls="--", label=f"loss of synchronism, "
                       f"{res['stall_velocity_rad_s']:.2f} rad/s set-point")
            ax.axhline(res["practical_max_velocity_rad_s"], color="g", ls=":",
                       label=f"practical max ({100 * margin:g} % margin)")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("velocity [rad/s]")

    return RunAnalysis("max_velocity", system, res, ev, tuple(warnings),
                       None if path is None else str(path), plot)


class MaxAccelerationResult(RunResult, experiment="max_acceleration"):
    """What a ``max_acceleration`` run gives (:func:`max_acceleration`).

    Attributes
    ----------
    initial_velocity_rad_s, target_velocity_rad_s : float
        Velocity before and after the one-step jump. [rad/s]
    jump_rad_s : float
        ``target - initial``. [rad/s]
    survived : bool
        No pole slip from the jump to the end of the hold.
    slip_time_s : float or None
        When the rotor slipped (None: it did not, or no ``command_steps``). [s]
    verdict_certain : bool or None
        The verdict lies outside the command's alignment uncertainty (None without
        ``command_steps``).
    """

    initial_velocity_rad_s: float | None = None
    target_velocity_rad_s: float | None = None
    jump_rad_s: float | None = None
    survived: bool | None = None
    slip_time_s: float | None = None
    verdict_certain: bool | None = None


@register("max_acceleration", role="analyse")
def max_acceleration(recordings, *, system: str, params: Mapping, rig=None,
                     window_s: float | None = None, path=None) -> RunAnalysis:
    """Whether a one-step velocity jump survived (thesis section 4.2.2, Tables 5-2/5-3).

    Parameters
    ----------
    recordings : Recording or dict of Recording
        ``motor_angle`` [rad], ``command_velocity`` [rad/s]; ``command_steps`` used
        when present.
    system : str
    params : mapping
        ``initial_velocity_rad_s``, ``target_velocity_rad_s`` [rad/s] (else read off
        the set-point: its value before the largest jump and at the end),
        ``hold_target_s`` [s].
    rig : Rig, optional
        For the full-step angle.
    window_s : float, optional
        Without ``command_steps`` only: the end window whose mean velocity is judged.
        [s] Default half of ``hold_target_s`` (0.3 s if unknown).
    path : str or os.PathLike, optional
        The run's file, named in the errors.

    Returns
    -------
    RunAnalysis
        ``result``: ``initial_velocity_rad_s``, ``target_velocity_rad_s``,
        ``jump_rad_s``, ``survived``, ``slip_time_s`` (the first pole slip after the
        jump, None without one), ``verdict_certain`` (False when the largest following
        error after the jump is within ``|v1 - v0| tau / alpha`` of the pole pitch,
        ``tau`` the uncertainty of a rebuilt command's alignment; None without
        ``command_steps``).

    Raises
    ------
    ParameterError
        The record ends before its ``hold_target_s`` after the jump (a cut record
        cannot show the target was held), or an end window of fewer than 3 samples.

    Notes
    -----
    Survived means the rotor stays in step over the whole target hold, from the jump
    to the end of the record, judged on the following error ``e = alpha n_cmd - theta``
    (``n_cmd`` the ``command_steps``, ``alpha`` a full step): no sample of it after the
    jump is a pole pitch (:data:`POLE_PITCH_STEPS` = 4 full steps, one electrical cycle)
    or more from the rotor's pole before the jump, ``4 alpha round(ebar_0 / 4 alpha)``,
    ``ebar_0`` the mean following error over the 20 ms before the jump (0 at rest). A
    rotor in step lags its excitation by less than two full steps (the torque
    ``-T_pk sin(N_r delta)`` reverses beyond) plus up to one step between a pulse and
    the excitation, so its following error stays within 3 steps of its pole; one pole
    slip moves it by 4 and a stall without bound. Every sample of the hold is judged,
    so the verdict does not depend on where the window ends. (The simulator's
    ``max_jump`` counts a jump that slips a pole pitch in its transient and locks in
    again as survived, as the thesis's "went on at the new velocity" reads; such a jump
    has lost four steps of position, which an open-loop ramp cannot make up, so here
    it is not survived.) A slip on the approach before the jump is reported in a
    warning and the jump judged from the pole the rotor ran at. Without
    ``command_steps`` the criterion is the mean encoder velocity over the last
    ``window_s`` within 5 % of the set-point (above the firmware's shortfall, < 3 % at
    60 rad/s, thesis Table 5-1; it cannot see a single slip, a warning says so).
    """
    rec, t, th, sp = _angle_and_setpoint(recordings, "a max_acceleration analysis", path)
    alpha = step_angle(rig)
    warnings = []
    dsp = np.diff(sp)
    kj = int(np.argmax(dsp)) if dsp.size else 0
    v0 = number_param(params, "initial_velocity_rad_s", path=path)
    v1 = number_param(params, "target_velocity_rad_s", path=path)
    if v0 is None:
        v0 = float(sp[kj])
        warnings.append("initial_velocity_rad_s not given: read off the set-point")
    if v1 is None:
        v1 = float(sp[-1])
        warnings.append("target_velocity_rad_s not given: read off the set-point")
    hold = number_param(params, "hold_target_s", positive=True, path=path)
    t_jump = float(t[kj + 1]) if dsp.size else float(t[0])
    held_s = float(t[-1] - t_jump) + 1.0 / rec.fs
    if hold is not None and held_s < hold - 2.0 / rec.fs - 1e-3 * hold:
        raise ParameterError(
            f"the record ends {held_s:.4g} s after the jump, short of its hold_target_s = "
            f"{hold:g} s: a cut record cannot show that the rotor held the target",
            path=path, hint="analyse the whole record, or give the hold it really has "
                            "as hold_target_s")
    if hold is None:
        warnings.append("hold_target_s not given: the record is not checked for a cut hold")
    if window_s is None:
        window_s = 0.5 * (hold if hold is not None else 0.3)
    if not window_s > 0:
        raise ParameterError(f"window_s must be > 0, got {window_s}")
    k = int(np.searchsorted(t, t[-1] - window_s))
    if k >= t.size - 2:
        raise ParameterError(f"the end window of {window_s:g} s holds fewer than three "
                             "samples", path=path, hint="record longer or sample faster")
    adv_enc = float(th[-1] - th[k])
    slip_time = None
    if "command_steps" in rec.channels:
        lag = following_error(t, th, None, rec["command_steps"], alpha) / alpha
        pre = (t >= t_jump - 0.02) & (t < t_jump)
        lag0 = float(np.mean(lag[pre])) if pre.any() else float(lag[max(kj, 0)])
        pole = POLE_PITCH_STEPS * round(lag0 / POLE_PITCH_STEPS)
        if pole != 0 or (kj > 0 and np.max(np.abs(lag[:kj + 1])) >= POLE_PITCH_STEPS):
            warnings.append(f"the rotor slipped on the approach, before the jump at "
                            f"{t_jump:.4f} s (following error {lag0:.1f} full steps there): "
                            "the jump is judged from the pole it ran at")
        after = np.flatnonzero(np.abs(lag[kj + 1:] - pole) >= POLE_PITCH_STEPS - 1e-9)
        survived = after.size == 0
        if not survived:
            slip_time = float(t[kj + 1 + after[0]])
        dev = lag[kj + 1:] - pole
        criterion = (f"no pole slip from the jump to the end of the hold: the following "
                     f"error stays within {POLE_PITCH_STEPS} full steps (a pole pitch) of "
                     "the rotor's pole before the jump")
        ev_extra = {"lag_before_jump_steps": lag0, "pole_before_jump_steps": float(pole),
                    "max_lag_after_jump_steps": float(np.max(np.abs(dev))) if dev.size
                    else None,
                    "lost_steps": float(lag[-1] - pole)}
    else:
        v_mean = adv_enc / float(t[-1] - t[k])
        v_sp = float(np.mean(sp[k:]))
        survived = abs(v_mean - v_sp) <= 0.05 * abs(v_sp)
        criterion = "mean encoder velocity over the end window within 5 % of the set-point"
        ev_extra = {"mean_encoder_velocity_rad_s": v_mean, "mean_setpoint_rad_s": v_sp,
                    "window_s": [float(t[k]), float(t[-1])]}
        warnings.append("no command_steps channel: judged by mean velocity, which cannot "
                        "see a single pole slip")
    # a rebuilt command's offset error shifts the following error after the jump by
    # (v1 - v0) tau against the pole before it
    tau_unc = float((rec.meta.get("command") or {}).get("offset_uncertainty_s") or 0.0)
    lag_unc = abs(v1 - v0) * tau_unc / alpha
    certain = None
    if "command_steps" in rec.channels:
        worst = ev_extra["max_lag_after_jump_steps"]
        certain = worst is None or abs(worst - POLE_PITCH_STEPS) > lag_unc
        ev_extra["alignment_lag_uncertainty_steps"] = lag_unc
        if not certain:
            warnings.append(
                f"the verdict is within the command's alignment uncertainty: the following "
                f"error came {worst:.2f} full steps from the pole, {POLE_PITCH_STEPS} "
                f"+/- {lag_unc:.2f} counts as a slip (record the command channels to "
                "decide)")
    res = {"initial_velocity_rad_s": v0, "target_velocity_rad_s": v1,
           "jump_rad_s": v1 - v0, "survived": bool(survived), "slip_time_s": slip_time,
           "verdict_certain": certain}
    ev = {"criterion": criterion, "hold_judged_s": [t_jump, float(t[-1])],
          "encoder_advance_rad": adv_enc, "jump_sample": kj + 1, **ev_extra}

    def plot(ax):
        _plot_setpoint_and_encoder(ax, t, sp, th, rec.fs, 0.01)
        t_a = t_jump if "command_steps" in rec.channels else t[k]
        ax.axvspan(t_a, t[-1], color="g" if survived else "r", alpha=0.15,
                   label="judged: " + ("survived" if survived else "stalled"))
        if slip_time is not None:
            ax.axvline(slip_time, color="r", ls="--", label="pole slip")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("velocity [rad/s]")

    return RunAnalysis("max_acceleration", system, res, ev, tuple(warnings),
                       None if path is None else str(path), plot)


# --------------------------------------------------------------------------- per system
@dataclass(frozen=True)
class MaxJumpCurve:
    """Max jump per initial velocity, both bounds, and the fitted curve.

    Attributes
    ----------
    initial_velocity_rad_s : ndarray
        [rad/s]
    max_survived_jump_rad_s, min_stalled_jump_rad_s : ndarray
        Largest survived and smallest stalled jump at each (nan: none). [rad/s]
    degree : int or None
        Polynomial degree fitted to the survived jumps (None: too few points).
    coefficients : ndarray
        Highest power first (numpy.polyval). [rad/s per (rad/s)^k]
    covariance : ndarray
        Of the coefficients.
    dof : int
        Residual degrees of freedom of the fit.
    confidence : float
        Level of the band. [1]
    safe_jump_rad_s : float or None
        The acceleration chosen: the lowest survived jump over the range. [rad/s]
    rule : str
        How the degree and the safe value were chosen.
    """

    initial_velocity_rad_s: np.ndarray
    max_survived_jump_rad_s: np.ndarray
    min_stalled_jump_rad_s: np.ndarray
    degree: int | None
    coefficients: np.ndarray
    covariance: np.ndarray
    dof: int
    confidence: float
    safe_jump_rad_s: float | None
    rule: str

    def predict(self, v0):
        """Fitted jump and its confidence half-width at ``v0``. [rad/s]

        Parameters
        ----------
        v0 : float or array_like
            Initial velocities. [rad/s]

        Returns
        -------
        jump : ndarray
            The fitted polynomial at each ``v0`` (at least 1-d; nan for all without a
            fit, ``degree`` None). [rad/s]
        half_width : ndarray
            Half-width of the :attr:`confidence` band of the fitted mean, Student's t
            with :attr:`dof` degrees of freedom (at least 1) times the standard error
            from :attr:`covariance`. [rad/s]
        """
        from scipy import stats

        v0 = np.atleast_1d(np.asarray(v0, dtype=np.float64))
        if self.degree is None:
            return np.full(v0.shape, np.nan), np.full(v0.shape, np.nan)
        X = np.vander(v0, self.degree + 1)
        y = X @ self.coefficients
        var = np.einsum("ij,jk,ik->i", X, self.covariance, X)
        q = stats.t.ppf(0.5 + 0.5 * self.confidence, max(self.dof, 1))
        return y, q * np.sqrt(np.maximum(var, 0.0))

    def to_rows(self) -> list[dict]:
        """One dict per initial velocity (the contract's ``max_jump_curve``)."""
        out = []
        for v, s, f in zip(self.initial_velocity_rad_s, self.max_survived_jump_rad_s,
                           self.min_stalled_jump_rad_s, strict=True):
            out.append({"initial_velocity_rad_s": float(v),
                        "max_survived_jump_rad_s": None if np.isnan(s) else float(s),
                        "min_stalled_jump_rad_s": None if np.isnan(f) else float(f)})
        return out

    def to_frame(self):
        """The bounds as a DataFrame."""
        import pandas as pd

        return pd.DataFrame(self.to_rows())

    def plot(self, ax=None):
        """Bounds per initial velocity, the fit and its band (thesis Figs. 5-12/5-13).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on. None (default): a new 7 x 4.5 in figure.

        Returns
        -------
        matplotlib.axes.Axes
            The axes drawn on: the largest survived and smallest stalled jump [rad/s
            per step] against the initial velocity [rad/s], the fit and its band over
            the measured range (when there is a fit) and the safe jump (when there is
            one). No legend is drawn; the artists are labelled for ``ax.legend()``.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(7, 4.5))
        v = self.initial_velocity_rad_s
        ax.plot(v, self.max_survived_jump_rad_s, "go", label="largest survived jump")
        ax.plot(v, self.min_stalled_jump_rad_s, "rx", label="smallest stalled jump")
        if self.degree is not None and v.size:
            x = np.linspace(v.min(), v.max(), 200)
            y, h = self.predict(x)
            ax.plot(x, y, "k-", lw=1, label=f"degree-{self.degree} fit")
            ax.fill_between(x, y - h, y + h, color="k", alpha=0.12,
                            label=f"{100 * self.confidence:g} % confidence band")
        if self.safe_jump_rad_s is not None:
            ax.axhline(self.safe_jump_rad_s, color="b", ls=":",
                       label=f"safe: {self.safe_jump_rad_s:.1f} rad/s per step")
        ax.set_xlabel("initial velocity [rad/s]")
        ax.set_ylabel("jump [rad/s per step]")
        return ax


def max_jump_curve(initial_velocity_rad_s: Sequence[float], jump_rad_s: Sequence[float],
                   survived: Sequence[bool], *, confidence: float = 0.95,
                   velocity_tolerance_rad_s: float = 1e-6) -> MaxJumpCurve:
    """Bounds of the max jump per initial velocity, a polynomial fit and its band.

    Parameters
    ----------
    initial_velocity_rad_s, jump_rad_s : sequence of float
        Each max_acceleration run's initial velocity and jump. [rad/s]
    survived : sequence of bool
        Each run's verdict (:func:`max_acceleration`).
    confidence : float
        Level of the confidence band of the fit. [1]
    velocity_tolerance_rad_s : float
        Initial velocities closer than this are one group. [rad/s]

    Returns
    -------
    MaxJumpCurve

    Notes
    -----
    For each initial velocity ``v_0`` the largest survived jump is a lower bound of the
    true max jump and the smallest stalled jump (above it) an upper bound. The curve is
    fitted to the survived jumps -- the values a configuration may use -- by ordinary
    least squares on ``1, v_0, v_0^2``: the thesis (Figs. 5-12/5-13) fits a parabola,
    and the physics gives one (the jump is bounded by the torque margin, which falls
    with the back-EMF as velocity grows, while the low-speed ringing lowers it near
    rest). With fewer than five initial velocities (less than two residual degrees of
    freedom) a straight line is fitted; with fewer than three, none. The band is the
    pointwise ``t``-interval ``y +/- t_{dof} sqrt(x^T C x)``, ``C = s^2 (X^T X)^{-1}``.
    The safe acceleration is the lowest survived jump over the measured range (as the
    thesis chose 27.5 and 25 rad/s/step from its minima, section 5.2.2): the fit shows
    the trend, but a configuration must hold at every velocity it sweeps through.
    """
    v = np.asarray(initial_velocity_rad_s, dtype=np.float64)
    j = np.asarray(jump_rad_s, dtype=np.float64)
    s = np.asarray(survived, dtype=bool)
    if not (v.shape == j.shape == s.shape):
        raise ParameterError("initial velocities, jumps and verdicts must have one length")
    if not 0 < confidence < 1:
        raise ParameterError(f"confidence must be in (0, 1), got {confidence}")
    groups: list[float] = []
    for x in np.sort(v):
        if not groups or x - groups[-1] > velocity_tolerance_rad_s:
            groups.append(float(x))
    gv = np.asarray(groups)
    hi_s = np.full(gv.size, np.nan)
    lo_f = np.full(gv.size, np.nan)
    for i, g in enumerate(gv):
        m = np.abs(v - g) <= velocity_tolerance_rad_s
        if np.any(m & s):
            hi_s[i] = float(np.max(j[m & s]))
        stalled = j[m & ~s]
        if not np.isnan(hi_s[i]):
            stalled = stalled[stalled > hi_s[i]]
        if stalled.size:
            lo_f[i] = float(np.min(stalled))
    ok = ~np.isnan(hi_s)
    n = int(np.count_nonzero(ok))
    degree = 2 if n >= 5 else (1 if n >= 3 else None)
    rule = ("parabola (thesis Figs. 5-12/5-13) by least squares on the largest survived "
            "jumps" if degree == 2 else
            "straight line: fewer than five initial velocities" if degree == 1 else
            "no fit: fewer than three initial velocities with a survived jump")
    coef = np.zeros(0)
    cov = np.zeros((0, 0))
    dof = 0
    if degree is not None:
        X = np.vander(gv[ok], degree + 1)
        coef, *_ = np.linalg.lstsq(X, hi_s[ok], rcond=None)
        dof = n - (degree + 1)
        r = hi_s[ok] - X @ coef
        s2 = float(r @ r) / max(dof, 1)
        cov = s2 * np.linalg.inv(X.T @ X)
    safe = float(np.min(hi_s[ok])) if n else None
    if safe is not None:
        rule += "; safe value the lowest survived jump over the range"
    return MaxJumpCurve(gv, hi_s, lo_f, degree, coef, cov, dof, confidence, safe, rule)
