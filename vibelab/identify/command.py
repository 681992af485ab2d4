"""The firmware's command of a run recorded without it, rebuilt and aligned to the encoder.

A bench's DAQ records the encoders and the accelerometers (thesis section 4.1.4: the
NI USB-6341 logged the optical encoders and the accelerometers); the commanded velocity
and the step count live in the ATmega's FFC/PPF. For an open-loop experiment the
firmware's program follows from the run's parameters alone
(:func:`vibelab.drive.experiments.command_program`, the code the simulator issues its
pulses with), so it is rebuilt here and placed on the recording's clock where the
encoder shows the first step: :func:`rebuild_command`. A ``step_response``'s pulses
depend on the rotor through its feedback; they are rebuilt by running the firmware's
controller and PPF on the recorded encoder counts (no physics is simulated).
:func:`with_command` gives the recording with the ``command_velocity``,
``command_steps`` (and, for ``ppf_tuning`` and ``step_response``, ``control_signal``)
channels the analyses use: recorded ones are kept and checked
against the rebuilt profile (a mismatch is a warning naming the channel), missing ones
are added from it.

References
----------
J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014: sections 4.1.4 (data
acquisition), 4.2 (procedures), Appendix A (the firmware).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import ChannelError, ParameterError
from ..recording import Recording
from ._base import channel, counts_per_rev

__all__ = ["CommandProfile", "rebuild_command", "with_command", "avoid_bands",
           "REBUILDABLE", "RESPONSE_DELAY_S", "AVOID_BANDS_PROPERTY"]

#: Experiments whose command is rebuilt when the run has no command channels
#: (``daq_validation`` needs none: its analysis reads the steps off the encoder).
REBUILDABLE = ("single_step", "displacement_validation", "velocity_validation",
               "max_velocity", "max_acceleration", "vibration_sweep", "ppf_tuning",
               "step_response")

#: Of those, the ones whose analysis cannot go without the command (the others use
#: ``command_steps`` when there is one).
_NEEDS_COMMAND = ("velocity_validation", "max_velocity", "max_acceleration",
                  "vibration_sweep", "ppf_tuning")

#: Longest time from the firmware's first STEP pulse to the encoder's first count. [s]
#: The winding current reverses in ``L I / V`` = 7 mH x 3 A / 24 V = 0.9 ms at most
#: (thesis rig, Table 4-3) and the rotor then covers one count (2 pi / 2400 rad) in
#: ``sqrt(2 theta J / T_h)`` = 0.3 ms; the current has built up part of its torque
#: before the reversal ends, so 1 ms bounds the delay (the simulated rig's is below 1 ms).
RESPONSE_DELAY_S = 1e-3

#: The run parameter (a file property) that holds a PPF run's avoid bands. [rad/s]
AVOID_BANDS_PROPERTY = "ppf_avoid_bands_rad_s"

#: A recorded command channel that differs from the rebuilt one by more than this
#: (relative to its largest value) on more than 1 % of the samples is a mismatch. [1]
_MISMATCH_FRACTION = 0.02


@dataclass(frozen=True, eq=False)
class CommandProfile:
    """The firmware's program of a run, placed on the recording's clock.

    Attributes
    ----------
    pulses : vibelab.drive.PulseTrain
        The rebuilt program in program time (0: when the firmware starts the run).
    offset_s : float
        Recording time minus program time: a pulse at program time ``t_p`` is at
        ``t_p + offset_s`` on the recording's clock. [s]
    offset_uncertainty_s : float
        Half-width of the interval the offset is known to. [s]
    microsteps : int
        Pulses per full step.
    control : tuple of ndarray or None
        ``(send_times [s], u [1])`` of a ``ppf_tuning`` run's control signal, in program
        time; None for the other experiments.
    onset_time_s : float
        The first sample where the encoder has moved half a count. [s]
    """

    pulses: object
    offset_s: float
    offset_uncertainty_s: float
    microsteps: int
    control: tuple | None
    onset_time_s: float

    def velocity_at(self, t) -> np.ndarray:
        """The set-point at recording times ``t``. [rad/s]

        Parameters
        ----------
        t : array_like
            Times on the recording's clock. [s]

        Returns
        -------
        ndarray
            The firmware's commanded velocity there (0 before the program). [rad/s]
        """
        return self.pulses.command_at(np.asarray(t, dtype=np.float64) - self.offset_s)

    def steps_at(self, t) -> np.ndarray:
        """Full steps issued up to recording times ``t`` (cumulative, signed). [step]

        Parameters
        ----------
        t : array_like
            Times on the recording's clock. [s]

        Returns
        -------
        ndarray
            The pulses issued at or before each time over the microsteps. [step]
        """
        tt = np.asarray(t, dtype=np.float64) - self.offset_s
        return self.pulses.steps_at(tt) / self.microsteps

    def control_at(self, t) -> np.ndarray | None:
        """The control signal at recording times ``t`` (None without one). [1]

        Parameters
        ----------
        t : array_like
            Times on the recording's clock. [s]

        Returns
        -------
        ndarray or None
            The last value sent at or before each time (0 before the first).
        """
        if self.control is None:
            return None
        send_t, send_u = self.control
        tt = np.asarray(t, dtype=np.float64) - self.offset_s
        i = np.searchsorted(send_t, tt + 1e-9, side="right") - 1
        return np.where(i >= 0, send_u[np.clip(i, 0, None)], 0.0)

    def evidence(self) -> dict:
        """The alignment as plain numbers (for a result's ``evidence``)."""
        return {"source": "rebuilt from the run's parameters",
                "offset_s": self.offset_s,
                "offset_uncertainty_s": self.offset_uncertainty_s,
                "first_pulse_program_time_s": float(self.pulses.times[0])
                if self.pulses.n_pulses else None,
                "onset_time_s": self.onset_time_s,
                "response_delay_bound_s": RESPONSE_DELAY_S}


def avoid_bands(params: Mapping, path=None) -> tuple:
    """The PPF's avoid bands a run was made with, from its ``ppf_avoid_bands_rad_s``.

    Parameters
    ----------
    params : mapping
        The run's parameters (file properties and manifest). The property may be the
        text the simulator writes (the flat list's JSON, ``"[3.0, 7.8, 10.5, 12.0]"``),
        older runs' text of pairs (``"[[3.0, 7.8], [10.5, 12.0]]"``), a flat array
        ``[lo1, hi1, lo2, hi2, ...]`` (a TDMS or TOML array), or a list of pairs. [rad/s]
    path : str, optional
        The run's file, for messages.

    Returns
    -------
    tuple of (float, float)
        The bands in order, ``()`` when the run has none. [rad/s]

    Raises
    ------
    ParameterError
        A value that is none of those forms (not numbers, an odd count, a band whose
        low edge is above its high one, a negative or non-finite edge). A zero-width
        band is taken, as the firmware's ``PpfConfig`` takes it.
    """
    import ast

    raw = params.get(AVOID_BANDS_PROPERTY)
    if raw is None:
        return ()
    bad = ParameterError(
        f"the run's {AVOID_BANDS_PROPERTY} is not a list of [low, high] bands: "
        f"{str(raw)[:80]!r}", path=path,
        hint="write it as [[lo1, hi1], ...] or a flat array [lo1, hi1, lo2, hi2] in rad/s")
    if isinstance(raw, str):
        try:
            raw = ast.literal_eval(raw.strip() or "[]")
        except (ValueError, SyntaxError, MemoryError, RecursionError):
            raise bad from None
    try:
        arr = np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError):
        raise bad from None
    if arr.size == 0:
        return ()
    if arr.ndim == 1 and arr.size % 2 == 0:
        arr = arr.reshape(-1, 2)
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.all(np.isfinite(arr)) \
            or np.any(arr < 0) or np.any(arr[:, 0] > arr[:, 1]):
        raise bad
    return tuple((float(lo), float(hi)) for lo, hi in arr)


def rebuild_command(rec: Recording, experiment: str, params: Mapping, rig=None,
                    path=None) -> CommandProfile:
    """Rebuild a run's command from its parameters and align it to the encoder.

    Parameters
    ----------
    rec : Recording
        The clock with ``motor_angle`` [rad].
    experiment : str
        One of :data:`REBUILDABLE`.
    params : mapping
        The run's parameters (file properties and manifest): the experiment's (start and
        end velocity, ramp and approach rates, step count, holds), the firmware's
        ``timer_resolution_s`` / ``loop_overhead_s`` [s] when known, and a PPF run's
        avoid bands ``ppf_avoid_bands_rad_s`` [rad/s] (:func:`avoid_bands`).
    rig : Rig, optional
        Steps per revolution, microsteps and the encoder's counts per revolution.
    path : str, optional
        The run's file, for messages.

    Returns
    -------
    CommandProfile

    Raises
    ------
    ChannelError
        The encoder never moves (nothing to align the program to), or the program
        issues no pulse.
    ParameterError
        A ``ppf_avoid_bands_rad_s`` that is not a list of bands (:func:`avoid_bands`).

    Notes
    -----
    The first STEP pulse, at program time ``t_p``, moves the rotor; the encoder shows
    it at the first sample ``k`` where ``|theta - theta_0|`` exceeds half a count. The
    rotor starts at ``t_p + tau + d`` with ``d`` in ``[0, d_max]`` the response delay
    (:data:`RESPONSE_DELAY_S`), after sample ``k - 1`` and at or before sample ``k``, so
    the offset ``tau`` lies in ``[t_{k-1} - t_p - d_max, t_k - t_p]``; its centre is
    the estimate and its half-width ``(1 / f_s + d_max) / 2`` the uncertainty. At
    constant velocity a time offset and a constant lag angle cannot be told apart, so
    only the start from rest fixes the offset.
    """
    from ..drive.experiments import command_program

    if experiment == "step_response":
        return _closed_loop(rec, params, rig, path)
    pulses, _t_end, control = command_program(experiment, params, rig,
                                              avoid_bands_rad_s=avoid_bands(params, path))
    if pulses.n_pulses == 0:
        raise ChannelError(f"the {experiment} program issues no pulse", path=path,
                           hint="check the run's parameters")
    offset, unc, t_on = _align(rec, float(pulses.times[0]), rig, path)
    return CommandProfile(pulses=pulses, offset_s=offset, offset_uncertainty_s=unc,
                          microsteps=_microsteps(rig), control=control, onset_time_s=t_on)


def _microsteps(rig) -> int:
    return int(rig.driver.microsteps) if rig is not None and rig.driver is not None else 1


def _align(rec: Recording, t_first: float, rig, path) -> tuple[float, float, float]:
    """The offset [s], its half-width [s] and the onset's time [s] (see
    :func:`rebuild_command`) for a first pulse at program time ``t_first``."""
    t = rec.time
    th = channel(rec, "motor_angle", path)
    cpr = counts_per_rev(rig)
    spr = rig.motor.steps_per_rev if rig is not None and rig.motor is not None else 200
    thr = 0.5 * 2.0 * math.pi / cpr if cpr else 0.1 * 2.0 * math.pi / spr
    moved = np.flatnonzero(np.abs(th - th[0]) > thr)
    if moved.size == 0:
        raise ChannelError("the encoder motor_angle never moves: the run's command cannot "
                           "be aligned to it", path=path,
                           hint="record the command channels, or check the encoder")
    k = int(moved[0])
    dt = 1.0 / rec.fs
    hi = float(t[k]) - t_first
    lo = (float(t[k - 1]) if k > 0 else float(t[0]) - dt) - t_first - RESPONSE_DELAY_S
    return 0.5 * (lo + hi), 0.5 * (hi - lo), float(t[k])


def _closed_loop(rec: Recording, params: Mapping, rig, path) -> CommandProfile:
    """A step_response's pulses, rebuilt by running its controller on the encoder.

    The controller reads the motor encoder's count at each update ``t_k = k T``
    (``T = 1 / feedback_rate_hz``), computes ``u_k``
    (:func:`vibelab.drive.firmware.controller_update`) and the PPF ramps and pulses
    over ``[t_k, t_{k+1})`` (:class:`vibelab.drive.firmware.PpfRunner`): the firmware's
    loop, fed with the recorded counts (the sample at ``t_k`` on the recording's
    clock) instead of the simulated rotor. The first update's pulses do not depend on
    the encoder (it reads 0), so they align the program as for an open-loop run.
    """
    from ..drive.experiments import EXPERIMENT_PARAMS
    from ..drive.firmware import (
        ControllerConfig,
        ControllerState,
        FirmwareTiming,
        PpfConfig,
        PpfRunner,
        PulseTrain,
        controller_update,
        pulse_angle,
    )

    p = {**EXPERIMENT_PARAMS["step_response"],
         **{k: v for k, v in params.items() if k in EXPERIMENT_PARAMS["step_response"]}}
    ctrl = ControllerConfig(kind=str(p["controller"]), kp=float(p["kp"]), kd=float(p["kd"]),
                            feedback_rate_hz=float(p["feedback_rate_hz"]))
    cfg = PpfConfig(omega_max_rad_s=float(p["omega_max_rad_s"]),
                    alpha_rate=float(p["alpha_rate"]), dead_zone=float(p["dead_zone"]),
                    k_ppf=float(p["ppf_gain"]), avoid_bands_rad_s=avoid_bands(params, path))
    d = FirmwareTiming()
    q, o = params.get("timer_resolution_s"), params.get("loop_overhead_s")
    timing = FirmwareTiming(d.timer_resolution_s if q is None else float(q),
                            d.loop_overhead_s if o is None else float(o))
    spr = rig.motor.steps_per_rev if rig is not None and rig.motor is not None else 200
    micro = _microsteps(rig)
    alpha = pulse_angle(spr, micro)
    cpr = counts_per_rev(rig) or 2400.0
    setpoint = math.floor(float(p["setpoint_rad"]) * cpr / (2 * math.pi) + 1e-9)
    T = 1.0 / ctrl.feedback_rate_hz
    t_end = float(p["duration_s"])
    th = channel(rec, "motor_angle", path)
    counts = np.floor((th - th[0]) * cpr / (2 * math.pi) + 0.5)
    t = rec.time

    def run(offset):
        runner = PpfRunner(cfg, alpha, timing)
        cstate = ControllerState()
        parts, u_t, u_v = [], [], []
        t_a, k = 0.0, 0
        while t_a < t_end - 1e-12:
            k += 1
            t_b = min(k * T, t_end)
            reading = 0.0  # the rotor is at rest until the first pulse
            if offset is not None:
                i = int(np.clip(np.searchsorted(t, t_a + offset + 0.5 / rec.fs) - 1, 0,
                                t.size - 1))
                reading = float(counts[i])
            u, cstate = controller_update(ctrl, cstate, setpoint, reading)
            runner.u_in = u
            u_t.append(t_a)
            u_v.append(u)
            parts.append(runner.advance(t_a, t_b))
            t_a = t_b
            if offset is None and parts[-1][0].size:
                break  # the first pulse is all the alignment needs
        train = PulseTrain(np.concatenate([x[0] for x in parts]),
                           np.concatenate([x[1] for x in parts]),
                           np.concatenate([x[2] for x in parts]),
                           np.concatenate([x[3] for x in parts]), alpha, t_end)
        return train, (np.asarray(u_t), np.asarray(u_v))

    first, _ = run(None)
    if first.n_pulses == 0:
        raise ChannelError("the step_response's controller issues no pulse", path=path,
                           hint="check setpoint_rad and the PPF's dead_zone")
    offset, unc, t_on = _align(rec, float(first.times[0]), rig, path)
    pulses, control = run(offset)
    return CommandProfile(pulses=pulses, offset_s=offset, offset_uncertainty_s=unc,
                          microsteps=micro, control=control, onset_time_s=t_on)


def _mismatch(recorded, rebuilt) -> float:
    """Fraction of samples where two channels differ by more than the tolerance."""
    r = np.asarray(recorded, dtype=np.float64)
    b = np.asarray(rebuilt, dtype=np.float64)
    scale = max(float(np.max(np.abs(b))) if b.size else 0.0, 1e-12)
    return float(np.mean(np.abs(r - b) > _MISMATCH_FRACTION * scale + 1e-9))


def with_command(recordings, experiment: str, params: Mapping, rig=None, path=None):
    """The run's recordings with its command channels, recorded or rebuilt.

    Parameters
    ----------
    recordings : Recording or mapping of str to Recording
        The run (every clock of it).
    experiment : str
        The experiment; outside :data:`REBUILDABLE` nothing is rebuilt.
    params : mapping
        The run's parameters (:func:`rebuild_command`).
    rig : Rig, optional
        The apparatus.
    path : str, optional
        The run's file, for messages.

    Returns
    -------
    recordings : Recording or dict of Recording
        As given, the clock with ``motor_angle`` completed by the missing
        ``command_velocity`` [rad/s], ``command_steps`` [step] and (``ppf_tuning``)
        ``control_signal`` [1] channels.
    info : dict or None
        The alignment (:meth:`CommandProfile.evidence`) plus ``rebuilt_channels`` and
        ``checked_channels`` (recorded channels compared with the rebuilt profile, the
        fraction of samples that differ); None when nothing was rebuilt or checked.
    warnings : list of str
        A recorded channel that does not match the rebuilt profile, by name.
    profile : CommandProfile or None
        The aligned program (None when nothing was rebuilt or checked).
    """
    if experiment not in REBUILDABLE:
        return recordings, None, [], None
    single = isinstance(recordings, Recording)
    recs = {"": recordings} if single else dict(recordings)
    key = next((k for k, r in recs.items() if "motor_angle" in r.channels), None)
    if key is None:
        return recordings, None, [], None
    rec = recs[key]
    wanted = ["command_velocity", "command_steps"]
    if experiment in ("ppf_tuning", "step_response"):
        wanted.append("control_signal")
    missing = [c for c in wanted if c not in rec.channels]
    if rec.n_samples < 10:
        return recordings, None, [], None  # the analysis refuses a record that short
    try:
        prof = rebuild_command(rec, experiment, params, rig, path)
    except ChannelError:
        if missing and experiment in _NEEDS_COMMAND:
            raise
        return recordings, None, [], None  # the analysis goes without it
    t = rec.time
    built = {"command_velocity": (prof.velocity_at(t), "rad/s"),
             "command_steps": (prof.steps_at(t), "step")}
    if prof.control is not None:
        built["control_signal"] = (prof.control_at(t), "1")
    warnings = []
    checked = {}
    for name in wanted:
        if name in rec.channels:
            frac = _mismatch(rec[name], built[name][0])
            if name == "command_steps":  # an offset of the count is not a mismatch
                d = np.asarray(rec[name], float) - built[name][0]
                frac = float(np.mean(np.abs(d - np.median(d)) > 1.0 + 1e-9))
            checked[name] = frac
            if frac > 0.01:
                warnings.append(
                    f"the recorded {name} channel differs from the command rebuilt from "
                    f"the run's parameters on {100 * frac:.1f} % of the samples: the "
                    "recorded channel is used; check the run's parameters")
    info = {**prof.evidence(), "rebuilt_channels": missing, "checked_channels": checked}
    if missing:
        data = np.column_stack([rec.data, *[built[c][0] for c in missing]])
        rec = rec.replace("command rebuilt from the run's parameters",
                          data=data, channels=(*rec.channels, *missing),
                          units=(*rec.units, *[built[c][1] for c in missing]),
                          meta={"command": info})
        recs[key] = rec
    return (recs[key] if single else recs), info, warnings, prof
