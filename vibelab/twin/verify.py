"""A proposed PPF checked on the rig's simulated twin: the motion suite, verdicts, margins.

Identification (:mod:`vibelab.identify`) proposes a PPF configuration from the runs; it
runs no simulation. This module takes the proposal to the rig's simulated twin (the
simulator of :mod:`vibelab.drive` built from the same ``rig.toml``) and runs the
motions the firmware will really see, each through the firmware model with the
configuration's ramp (``alpha_rate``, ramp period), dead zone and avoid bands:

* full-scale and half-scale reversals ``0 -> +u -> -u -> 0`` (the MIPPF's test,
  thesis section 4.2.3),
* a start from rest to full scale and back to rest,
* a move out and back under the chosen feedback controller (P or PD through the PPF).

A motion **holds** when the rotor's *true* angle never falls a pole pitch (4 full
steps, one electrical cycle) behind the commanded steps and ends within a full step of
them: a criterion on the twin's truth, independent of the encoder-based stall rule of
the identification. Its margin is how far the largest lag stayed from the pole slip.
:func:`verify_ppf` adjusts the proposal (bands the ramp must cross without dwelling,
a lower ``omega_max``, a gentler or steeper ramp, a larger dead zone) until every motion
holds with the stated margins, and finds how far ``omega_max`` and ``alpha_rate`` can be
pushed before a motion fails (:func:`ppf_limits`).

Every simulation goes through :func:`run_motions`, one call per batch of
(configuration, motion) pairs.

References
----------
J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014: section 3.3 (the PPF, eq. 3.13,
3.14, its dead zone), section 4.2.3 (PPF tuning with the MIPPF, controller tuning),
section 6.1 (velocities to avoid).
P. Acarnley, *Stepping Motors: A Guide to Theory and Practice*, 4th ed., IET 2002,
ch. 4 (low-speed resonance at step rates ``f_n / k``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..drive.closed_loop import run_closed_loop
from ..drive.firmware import (
    DEFAULT_CONTROLLER,
    U_MAX,
    ControllerConfig,
    ControllerState,
    FfcProgram,
    FirmwareTiming,
    PpfRunner,
    PulseTrain,
    concatenate_trains,
    controller_update,
    mippf_signal,
    pulse_angle,
    run_ppf,
)
from ..drive.firmware import PpfConfig as FirmwarePpf
from ..drive.rig import DriveParams, simulate
from ..drive.sensors import encoder_counts
from ..errors import ParameterError
from ..identify.limits import POLE_PITCH_STEPS
from ..identify.ppf import PpfConfig
from ..identify.system import union_bands
from ..mechanics.stepper import motor_resonant_velocities
from ..rig import SYSTEMS

__all__ = [
    "POLE_SLIP_STEPS",
    "MARGIN_STEPS",
    "OMEGA_MARGIN",
    "ACCEL_MARGIN",
    "Twin",
    "Motion",
    "MotionRun",
    "MotionVerdict",
    "PpfCheck",
    "motion_suite",
    "run_motions",
    "judge_motion",
    "check_config",
    "ppf_limits",
    "low_speed_bands",
    "dwell_floor",
    "dead_zone_check",
    "verify_ppf",
    "controller_config",
]

#: A pole slip: the rotor a whole electrical cycle (4 full steps) behind the commanded
#: steps, where it locks in again a pole pitch short (the identification's
#: :data:`~vibelab.identify.limits.POLE_PITCH_STEPS`). [full step]
POLE_SLIP_STEPS = float(POLE_PITCH_STEPS)
#: Lag past which a slip has begun: beyond the lag of any rotor in step (up to about
#: 2.7 full steps, :mod:`vibelab.drive`; 2.5 at 95 % of the thesis motor's pull-out).
#: [full step]
SLIP_ONSET_STEPS = 3.0
#: Margin every motion must keep between its largest lag and a pole slip. [full step]
#: A rotor in step lags by up to about 2.7 full steps (up to one between a pulse and
#: the excitation, under two behind it, :mod:`vibelab.drive`), so 1 full step of margin
#: admits every in-step motion and refuses one that came within a step of slipping.
MARGIN_STEPS = 1.0
#: A verified configuration still holds with ``omega_max`` this much higher. [1]
OMEGA_MARGIN = 1.05
#: ... and with the ramp's acceleration this much higher (``alpha_rate / 1.25``). [1]
ACCEL_MARGIN = 1.25
#: Final position error a held motion may end with, from the commanded steps. [full step]
FINAL_TOLERANCE_STEPS = 1.0
#: Time each level of a motion is held after its ramp ends. [s]
HOLD_S = 0.3
#: The top of the low-speed range, in units of the fundamental band's velocity
#: ``omega_1 = 2 pi f_n / N`` (step rate ``f_n``): up to a step rate of ``2 f_n`` the
#: rotor's ring is still excited by the steps (the 3:2 and 2:1 resonances). [1]
LOW_SPEED_TOP = 2.0
#: A slip at a low speed outside the bands adds a band this wide each side of it. [1]
BAND_GROWTH = 0.06
#: A low-speed slip within this fraction of a low-speed band's edge widens that band. [1]
BAND_JOIN = 1.0
#: The ramp is never made more than this much gentler than proposed. [1]
ALPHA_CAP = 4.0
#: A band found by the dwell scan is widened this much beyond the velocities that held
#: on each side: the ramp may land a level on the band's edge. [1]
BAND_EDGE = 0.03
#: Fewest full steps each velocity of the low-speed dwell scan is held for (at a few
#: steps a second 0.3 s would hold one or none). [1]
DWELL_STEPS = 10.0
#: The window at rest in which the dead-zone check counts reversals. [s]
SETTLED_S = 3.0
#: Output rate of the twin's truth (the judge's resolution: 0.5 ms). [Hz]
TWIN_FS_HZ = 2000.0


# --------------------------------------------------------------------------- the twin
@dataclass(frozen=True, eq=False)
class Twin:
    """The simulated twin of one system of a rig.

    Attributes
    ----------
    rig : Rig
        The rig (its ``[motor]`` is required, its ``[screw]`` for the drive).
    system : str
        ``"motor"`` or ``"drive"``.
    params : DriveParams
        The simulator's parameters (:meth:`DriveParams.from_rig`).
    pulse_angle_rad : float
        Motor angle of one STEP pulse (a microstep). [rad]
    step_angle_rad : float
        One full step. [rad]
    counts_per_rev : float
        The motor encoder's counts per revolution (the feedback's resolution). [1]
    timing : FirmwareTiming
        The firmware's timing.
    chopper : str
        The driver model (:func:`vibelab.drive.simulate`).
    sha256 : str or None
        Fingerprint of the rig the twin was built from (``results.json``'s
        ``rig.sha256``).
    """

    rig: object
    system: str
    params: DriveParams
    pulse_angle_rad: float
    step_angle_rad: float
    counts_per_rev: float
    timing: FirmwareTiming = field(default_factory=FirmwareTiming)
    chopper: str = "averaged"
    sha256: str | None = None

    @classmethod
    def of(cls, rig, system: str, *, sha256: str | None = None, chopper: str = "averaged",
           drive_overrides: Mapping | None = None) -> Twin:
        """The twin of ``system`` of ``rig``.

        Parameters
        ----------
        rig : Rig or str or os.PathLike
            The rig or its ``rig.toml``.
        system : {"motor", "drive"}
            Which system.
        sha256 : str, optional
            The rig's fingerprint, recorded with every check.
        chopper : str
            The driver model (:func:`vibelab.drive.simulate`).
        drive_overrides : mapping, optional
            :class:`~vibelab.drive.DriveParams` fields to change (SI).

        Returns
        -------
        Twin

        Raises
        ------
        ParameterError
            No rig, a rig without ``[motor]`` (nothing to simulate), a drive without
            ``[screw]``, or a system other than motor/drive.
        """
        from ..io.manifests import load_rig

        if rig is None:
            raise ParameterError("no rig to simulate: the PPF cannot be verified",
                                 hint="give the rig.toml of the bench (--rig)")
        rig = load_rig(rig)
        if system not in SYSTEMS:
            raise ParameterError(f"system must be 'motor' or 'drive', got {system!r}")
        if rig.motor is None:
            raise ParameterError("the rig has no [motor]: it cannot be simulated, so the PPF "
                                 "cannot be verified", path=rig.path,
                                 hint="add the motor's datasheet values to rig.toml")
        if system == "drive" and rig.screw is None:
            raise ParameterError("system 'drive' needs a [screw] in the rig to be simulated",
                                 path=rig.path, hint="add the ball screw to rig.toml")
        params = DriveParams.from_rig(rig, system=system, **dict(drive_overrides or {}))
        micro = int(rig.driver.microsteps)
        enc = rig.channels.get("motor_angle")
        cpr = float(enc.counts_per_rev) if enc is not None and enc.counts_per_rev else 2400.0
        return cls(rig=rig, system=system, params=params,
                   pulse_angle_rad=pulse_angle(rig.motor.steps_per_rev, micro),
                   step_angle_rad=2.0 * math.pi / rig.motor.steps_per_rev,
                   counts_per_rev=cpr, chopper=chopper, sha256=sha256)

    @property
    def steps_per_rev(self) -> int:
        """Full steps per revolution of the twin's motor. [1]"""
        return int(round(2.0 * math.pi / self.step_angle_rad))

    @property
    def microsteps(self) -> int:
        """Pulses per full step. [1]"""
        return int(round(self.step_angle_rad / self.pulse_angle_rad))


# --------------------------------------------------------------------------- motions
@dataclass(frozen=True)
class Motion:
    """One motion of the suite: an open-loop MIPPF signal or a closed-loop move.

    Attributes
    ----------
    name : str
        E.g. ``"reversal_full"``.
    t_end : float
        Length of the motion. [s]
    changes : tuple of (float, float)
        Open loop: ``(time [s], u)`` the MIPPF sets (:func:`~vibelab.drive.firmware.
        mippf_signal`); u in control-signal counts. [1]
    setpoints : tuple of (float, float)
        Closed loop: ``(time [s], motor angle [rad])`` set-points of the controller.
    controller : ControllerConfig or None
        The feedback controller (closed loop); None for an open-loop motion.
    settle_s : float
        The final window in which the motion is at rest (judged for chatter). [s]
    hold_velocity_rad_s : float or None
        An FFC plateau instead of the PPF: rest 20 ms, then this velocity until
        ``t_end`` (a jump from rest held, the low-speed bands' dwell scan). [rad/s]
    """

    name: str
    t_end: float
    changes: tuple = ()
    setpoints: tuple = ()
    controller: ControllerConfig | None = None
    settle_s: float = 0.2
    hold_velocity_rad_s: float | None = None

    @property
    def closed_loop(self) -> bool:
        """Whether a controller drives the PPF."""
        return self.controller is not None


def motion_suite(config, controller: ControllerConfig | None = None, *,
                 setpoint_rad: float = 20.0) -> tuple:
    """The motions the firmware will see with ``config``.

    Parameters
    ----------
    config : PpfConfig
        The configuration (its ``alpha_rate`` and ramp period set how long a ramp
        lasts, so how long each level is held).
    controller : ControllerConfig, optional
        The chosen feedback controller; None: a P controller with ``kp = 5`` at 50 Hz
        (the campaign's middle gain).
    setpoint_rad : float
        Distance of the closed-loop move, out and back. [rad]

    Returns
    -------
    tuple of Motion
        ``reversal_full`` and ``reversal_half`` (``0 -> +u -> -u -> 0``), ``start_full``
        (rest to full scale and back to rest) and ``move_<p|pd>`` (out to
        ``setpoint_rad`` and back to 0 under the controller).

    Notes
    -----
    A jump of the input is spread over ``alpha_rate`` ramp updates
    (eq. 3.14), ``T_r = alpha_rate T_ramp``; each level is held ``T_r + 0.3 s`` so the
    ramp ends and the rotor settles before the next change. The move takes
    ``setpoint / (omega_max / 2) + T_r + 1 s`` each way (the P loop slows as the error
    falls).
    """
    if controller is None:
        controller = DEFAULT_CONTROLLER
    if not (isinstance(setpoint_rad, int | float) and setpoint_rad > 0):
        raise ParameterError(f"setpoint_rad must be > 0, got {setpoint_rad!r}")
    t_r = float(config.alpha_rate) * float(config.ramp_period_s)
    leg = t_r + HOLD_S
    t0 = 0.05
    full, half = float(U_MAX), float(round(U_MAX / 2))
    suite = []
    for name, u in (("reversal_full", full), ("reversal_half", half)):
        suite.append(Motion(name, t0 + 3 * leg, changes=((t0, u), (t0 + leg, -u),
                                                         (t0 + 2 * leg, 0.0))))
    suite.append(Motion("start_full", t0 + 2 * leg, changes=((t0, full), (t0 + leg, 0.0))))
    v = max(float(config.k_ppf) * float(config.omega_max_rad_s), 1e-9)
    way = setpoint_rad / (0.5 * v) + t_r + 1.0
    suite.append(Motion(f"move_{controller.kind}", 2 * way,
                        setpoints=((0.0, float(setpoint_rad)), (way, 0.0)),
                        controller=controller, settle_s=0.5))
    return tuple(suite)


@dataclass(frozen=True, eq=False)
class MotionRun:
    """A motion run on the twin: the truth the verdict is judged on.

    Attributes
    ----------
    motion : Motion
    config : PpfConfig
        The firmware configuration it ran with.
    t : ndarray
        Sample times. [s]
    commanded_angle, motor_angle : ndarray
        The angle the pulses command and the rotor's true angle. [rad]
    command_velocity : ndarray
        The PPF's (ramped) velocity at each sample. [rad/s]
    pulses : PulseTrain
        The firmware's pulses.
    setpoint_angle : ndarray or None
        The controller's set-point at each sample (closed loop). [rad]
    stall_time : float or None
        The simulator's own first pole slip (:attr:`vibelab.drive.Trajectory.stall_time`),
        kept to compare with the verdict. [s]
    """

    motion: Motion
    config: object
    t: np.ndarray
    commanded_angle: np.ndarray
    motor_angle: np.ndarray
    command_velocity: np.ndarray
    pulses: PulseTrain
    setpoint_angle: np.ndarray | None = None
    stall_time: float | None = None


def _firmware(config) -> FirmwarePpf:
    if isinstance(config, PpfConfig):  # the firmware's class (identify's is the same)
        return config.firmware()
    raise ParameterError(f"config must be a PpfConfig, got {type(config).__name__}")


def _open_loop_train(twin: Twin, cfg: FirmwarePpf, motion: Motion):
    """The pulses of an open-loop motion: the MIPPF's signal through the PPF; and its
    end time. [s]"""
    send_t, send_u = mippf_signal(motion.t_end, motion.changes, cfg.ramp_period_s)
    train, _ = run_ppf(send_t, send_u, cfg, twin.pulse_angle_rad, motion.t_end, twin.timing)
    return train, motion.t_end


def _ffc_train(twin: Twin, motion: Motion):
    """The pulses of an FFC plateau (20 ms at rest, then the hold velocity); and its end
    time. [s]"""
    train = FfcProgram(twin.pulse_angle_rad, twin.timing).rest(0.02).hold(
        motion.hold_velocity_rad_s, motion.t_end - 0.02).build()
    return train, train.t_end


def _closed_loop(twin: Twin, cfg: FirmwarePpf, motion: Motion, *, _compiled: bool = True):
    """A closed-loop move: ``(t, commanded, motor angle, pulses, set-point, stall)``.

    Compiled in one call (:func:`vibelab.drive.closed_loop.run_closed_loop`); the
    chunked loop below (``_compiled=False``) is the reference it equals bit for bit, and
    runs what the compiled one does not take (it raises the error).
    """
    ctrl = motion.controller
    period = 1.0 / ctrl.feedback_rate_hz
    sp_t = np.array([s[0] for s in motion.setpoints], dtype=np.float64)
    sp_v = np.array([s[1] for s in motion.setpoints], dtype=np.float64)
    if _compiled:
        got = run_closed_loop(twin.params, ctrl, cfg, twin.pulse_angle_rad, twin.timing,
                              sp_t, sp_v, twin.counts_per_rev, motion.t_end,
                              fs_out=TWIN_FS_HZ, chopper=twin.chopper)
        if got is not None:
            t = got.t
            keep = np.concatenate([[True], np.diff(t) > 1e-12])
            t = t[keep]
            j = np.searchsorted(sp_t, t + 1e-12, side="right") - 1
            setpoint = np.where(j >= 0, sp_v[np.clip(j, 0, None)], 0.0)
            return (t, got.column("commanded_angle")[keep],
                    got.column("motor_angle")[keep], got.pulses,
                    setpoint, got.stall_time)
    runner = PpfRunner(cfg, twin.pulse_angle_rad, twin.timing)
    cstate = ControllerState()
    state, angle, stall = None, 0.0, None
    ts, cmd, mot, trains = [], [], [], []
    fs = TWIN_FS_HZ
    t_a, k = 0.0, 0
    while t_a < motion.t_end - 1e-12:
        k += 1
        t_b = min(round(k * period * fs) / fs, motion.t_end)
        if t_b <= t_a + 1e-12:
            continue
        i = int(np.searchsorted(sp_t, t_a + 1e-12, side="right")) - 1
        target = float(sp_v[max(i, 0)]) if i >= 0 else 0.0
        u, cstate = controller_update(
            ctrl, cstate, float(encoder_counts(target, twin.counts_per_rev)),
            float(encoder_counts(angle, twin.counts_per_rev)))
        runner.u_in = u
        times, dirs, kt, kv = runner.advance(t_a, t_b)
        train = PulseTrain(times, dirs, kt, kv, twin.pulse_angle_rad, t_b)
        trains.append(train)
        traj = simulate(twin.params, train.to_schedule(), t_b, fs_out=fs, chopper=twin.chopper,
                        initial_state=state, t_start=t_a)
        ts.append(np.asarray(traj.t))
        cmd.append(np.asarray(traj.commanded_angle))
        mot.append(np.asarray(traj.motor_angle))
        state = traj.final_state
        angle = float(state.motor_angle)
        if stall is None and traj.stall_time is not None:
            stall = float(traj.stall_time)
        t_a = float(traj.t_end)
    t = np.concatenate(ts)
    keep = np.concatenate([[True], np.diff(t) > 1e-12])
    t = t[keep]
    j = np.searchsorted(sp_t, t + 1e-12, side="right") - 1
    setpoint = np.where(j >= 0, sp_v[np.clip(j, 0, None)], 0.0)
    return (t, np.concatenate(cmd)[keep], np.concatenate(mot)[keep],
            concatenate_trains(trains), setpoint, stall)


def run_motions(twin: Twin, jobs: Sequence) -> list:
    """Run (configuration, motion) pairs on the twin: every simulation of this module.

    Parameters
    ----------
    twin : Twin
        The rig's simulated twin.
    jobs : sequence of (PpfConfig, Motion)
        What to run; the configuration may be identification's
        :class:`~vibelab.identify.PpfConfig` or the firmware's (None for an FFC plateau,
        ``Motion.hold_velocity_rad_s``).

    Returns
    -------
    list of MotionRun
        One per job, in order.

    Notes
    -----
    Open-loop motions are one simulation each: the MIPPF's signal
    (:func:`~vibelab.drive.firmware.mippf_signal`) through the PPF
    (:func:`~vibelab.drive.firmware.run_ppf`) to pulses, integrated by
    :func:`vibelab.drive.simulate_batch`: the open-loop motions and FFC plateaus of
    the jobs in one batch (threads over the compiled kernel, only the two angles kept),
    each bit-identical to a :func:`vibelab.drive.simulate` call. Closed-loop motions run
    in chunks of the feedback period: at each update the controller reads the twin's
    encoder count (:func:`~vibelab.drive.sensors.encoder_counts` of the true angle), the
    PPF ramps and pulses over the chunk while the physics is integrated from the
    previous chunk's final state (as :func:`vibelab.drive.experiments.step_response`);
    the whole move is one compiled call
    (:func:`vibelab.drive.closed_loop.run_closed_loop`), bit for bit the chunk-by-chunk
    loop of controller updates, PPF runs and ``simulate`` calls.
    The noise-free physics is judged, not a recording: no sensor noise enters a verdict.
    """
    from ..drive.rig import simulate_batch

    jobs = list(jobs)
    found: list = [None] * len(jobs)
    batch = []  # (job index, pulses, end time) of the open-loop motions and plateaus
    for j, (config, motion) in enumerate(jobs):
        if not isinstance(motion, Motion):
            raise ParameterError(f"a job's motion must be a Motion, got {type(motion).__name__}")
        if motion.hold_velocity_rad_s is not None:  # an FFC plateau: no PPF
            batch.append((j, *_ffc_train(twin, motion)))
            continue
        cfg = _firmware(config)
        if motion.closed_loop:
            found[j] = _closed_loop(twin, cfg, motion)
            continue
        batch.append((j, *_open_loop_train(twin, cfg, motion)))
    if batch:
        trajs = simulate_batch(twin.params, [b[1].to_schedule() for b in batch],
                               [b[2] for b in batch], fs_out=TWIN_FS_HZ, chopper=twin.chopper,
                               outputs=("commanded_angle", "motor_angle"))
        for (j, train, _), traj in zip(batch, trajs, strict=True):
            found[j] = (np.asarray(traj.t), np.asarray(traj.commanded_angle),
                        np.asarray(traj.motor_angle), train, None, traj.stall_time)
    out = []
    for (config, motion), (t, cmd, mot, train, sp, stall) in zip(jobs, found, strict=True):
        out.append(MotionRun(motion=motion, config=config, t=t, commanded_angle=cmd,
                             motor_angle=mot, command_velocity=train.command_at(t),
                             pulses=train, setpoint_angle=sp, stall_time=stall))
    return out


# --------------------------------------------------------------------------- verdicts
@dataclass(frozen=True)
class MotionVerdict:
    """Whether a motion held on the twin, and by how much.

    Attributes
    ----------
    name : str
    held : bool
        No pole slip (the true rotor never 4 full steps behind the commanded steps) and
        the rotor ends within a full step of them.
    min_margin_steps : float
        ``4 - max |lag|``: how far the largest lag stayed from a pole slip. [full step]
    max_lag_steps : float
        Largest ``|commanded - true|`` angle. [full step]
    final_lag_steps : float
        ``|commanded - true|`` at the end. [full step]
    slip_time_s, slip_velocity_rad_s : float or None
        Where the lag first passed 3 full steps (the slip's onset),
        and the PPF's velocity then; None if it never did. [s], [rad/s]
    slip_on_ramp : bool or None
        Whether the PPF's velocity was still changing then (a ramp, not a held level).
    final_error_steps : float or None
        Closed loop: ``|set-point - true angle|`` at the end. [full step]
    reversals_settled : int or None
        Closed loop: direction reversals of the pulses in the settled window (chatter).
    """

    name: str
    held: bool
    min_margin_steps: float
    max_lag_steps: float
    final_lag_steps: float
    slip_time_s: float | None = None
    slip_velocity_rad_s: float | None = None
    slip_on_ramp: bool | None = None
    final_error_steps: float | None = None
    reversals_settled: int | None = None

    @property
    def held_with_margin(self) -> bool:
        """Held, with at least :data:`MARGIN_STEPS` between the largest lag and a slip."""
        return self.held and self.min_margin_steps >= MARGIN_STEPS

    def to_dict(self) -> dict:
        """The verdict as JSON-ready values (``name``, ``held``, ``min_margin_steps`` ...)."""
        d = dataclasses.asdict(self)
        for k, v in d.items():
            if isinstance(v, float):
                d[k] = round(v, 4)
        return d


def judge_motion(run: MotionRun, twin: Twin) -> MotionVerdict:
    """Judge a motion by the twin's true rotor angle against the commanded steps.

    Parameters
    ----------
    run : MotionRun
        From :func:`run_motions`.
    twin : Twin
        Its twin (for the step angle).

    Returns
    -------
    MotionVerdict

    Notes
    -----
    The lag ``e = (theta_cmd - theta) / theta_step`` in full steps. Held:
    ``max |e| < 4`` (no pole slip: a rotor that slips falls a whole electrical cycle
    behind and locks in 4 full steps short, so a slip shows as ``|e| >= 4``) and
    ``|e(t_end)| < 1`` (at rest where commanded). The margin is ``4 - max |e|``.
    Chatter: direction reversals of the STEP pulses over the last ``settle_s``.
    """
    lag = (run.commanded_angle - run.motor_angle) / twin.step_angle_rad
    a = np.abs(lag)
    max_lag = float(np.max(a)) if a.size else 0.0
    final = float(a[-1]) if a.size else 0.0
    over = np.flatnonzero(a > SLIP_ONSET_STEPS)
    slip_t = slip_v = None
    on_ramp = None
    if over.size:
        slip_t = float(run.t[over[0]])
        slip_v = float(run.command_velocity[over[0]])
        # on a ramp: the PPF's velocity changed over the last two ramp updates
        before = run.pulses.command_at(slip_t - 2.0 * float(run.config.ramp_period_s) - 1e-9)
        on_ramp = bool(abs(float(before) - slip_v) > 1e-9)
    held = max_lag < POLE_SLIP_STEPS and final < FINAL_TOLERANCE_STEPS
    final_err = reversals = None
    if run.setpoint_angle is not None:
        final_err = float(abs(run.setpoint_angle[-1] - run.motor_angle[-1])
                          / twin.step_angle_rad)
        m = run.pulses.times >= run.t[-1] - run.motion.settle_s
        d = run.pulses.directions[m]
        reversals = int(np.count_nonzero(np.diff(d) != 0)) if d.size > 1 else 0
    return MotionVerdict(name=run.motion.name, held=bool(held),
                         min_margin_steps=POLE_SLIP_STEPS - max_lag, max_lag_steps=max_lag,
                         final_lag_steps=final, slip_time_s=slip_t, slip_velocity_rad_s=slip_v,
                         slip_on_ramp=on_ramp, final_error_steps=final_err,
                         reversals_settled=reversals)


def check_config(config, twin: Twin, motions: Sequence, *, stop_at_failure: bool = False,
                 margin: bool = False) -> list:
    """Run every motion with ``config`` on the twin and judge it.

    Parameters
    ----------
    config : PpfConfig
    twin : Twin
    motions : sequence of Motion
    stop_at_failure : bool
        Stop at the first motion that does not hold (a search needs only whether all do).
    margin : bool
        With ``stop_at_failure``: a motion held without :data:`MARGIN_STEPS` also stops.

    Returns
    -------
    list of MotionVerdict
        One per motion run, in order.
    """
    out = []
    for m in motions:
        (run,) = run_motions(twin, [(config, m)])
        v = judge_motion(run, twin)
        out.append(v)
        if stop_at_failure and not (v.held_with_margin if margin else v.held):
            break
    return out


def _holds(config, twin, motions, cache: dict | None = None) -> bool:
    if cache is None:
        verdicts = check_config(config, twin, motions, stop_at_failure=True)
        return len(verdicts) == len(motions) and all(v.held for v in verdicts)
    key = (_firmware(config), tuple(motions))
    if key not in cache:
        cache[key] = _holds(config, twin, motions)
    return cache[key]


def _search(holds, factors, tol: float):
    """First failing factor on the scan, refined by bisection: (last held, first failed)."""
    ok = 1.0
    for f in factors:
        if holds(f):
            ok = f
            continue
        bad = f
        while abs(bad - ok) > tol * ok:
            mid = 0.5 * (ok + bad)
            if holds(mid):
                ok = mid
            else:
                bad = mid
        return ok, bad
    return ok, None


def ppf_limits(config, twin: Twin, motions: Sequence, *, tolerance: float = 0.01,
               cache: dict | None = None, suite_of=None) -> dict:
    """How far ``omega_max`` and the ramp's acceleration can be pushed before a motion fails.

    Parameters
    ----------
    config : PpfConfig
        A configuration whose motions hold.
    twin : Twin
    motions : sequence of Motion
        The suite (kept fixed while the parameters move).
    tolerance : float
        Relative width of the final ``omega_max`` bracket. [1]
    cache : dict, optional
        Verdicts already found, ``(firmware config, motions) -> held``; filled in (a
        search that calls this again with the same ``omega_max`` simulates nothing
        twice).
    suite_of : callable, optional
        ``config -> motions``: each ``alpha_rate`` of the held set is judged on its own
        suite (:func:`motion_suite`: each level held ``alpha_rate T_ramp + 0.3 s``, what
        a check of that divisor runs); None: on ``motions``. A ramp that holds when the
        reversal comes 30 ms later can slip when it comes on time (the rotor still
        rings from the jump before), so the held set is that of the motions each
        divisor would really be checked with.

    Returns
    -------
    dict
        ``omega_max_rad_s`` / ``omega_max_factor``: the lowest ``omega_max`` found to fail
        (None: none up to x1.6); ``omega_max_held_rad_s``: the largest found to hold;
        ``alpha_rates_held`` / ``alpha_rates_failed``: every whole ``alpha_rate`` from 1
        to the configuration's (the held set; the configuration's own counted held);
        ``alpha_rate`` / ``alpha_rate_factor``: the largest of them below the
        configuration's that fails (the first failure met going to steeper ramps; None:
        none fails) and ``alpha_rate_held``: the smallest that holds, the steepest ramp;
        ``acceleration_held_rad_s2``: its full-scale reversal acceleration;
        ``evaluations``.

    Notes
    -----
    Holding is not monotone in the parameters: a ramp level can land on a resonance,
    and the ramp's levels, ``u_k = k delta u / alpha_rate`` (eq. 3.14), are a different
    set of velocities for each divisor, so a steeper ramp can hold where a gentler one
    slipped (rotor inertia 7.2e-5 kg m^2 at 36 V, on the suite of alpha_rate 12: held
    at 5 and 7, slipped at 6), and when each reversal comes matters too (the rotor still
    rings from the jump before: ``suite_of``). ``alpha_rate``
    is a whole number of updates, so the held set is found whole: every divisor from 1
    to the configuration's is run, and the steepest ramp that holds is the smallest
    divisor in the set; a bisection would assume the set is an interval and could
    stop at either end of a gap. ``omega_max`` is continuous; it scans outward in steps
    (x1.02, 1.05, 1.10 ... 1.6) and bisects between the last factor that held and the
    first that failed: the limit is the edge of the first failure met going outward,
    the honest meaning of "fails at omega_max x1.08".
    """
    cfg = _firmware(config)
    n = 0

    def holds(c):
        nonlocal n
        key = (c, tuple(motions))
        if cache is None or key not in cache:
            n += 1
        return _holds(c, twin, motions, cache)

    def _counted_holds(c, own):
        nonlocal n
        if cache is None or (c, tuple(own)) not in cache:
            n += 1
        return _holds(c, twin, own, cache)

    def holds_omega(f):
        return holds(dataclasses.replace(cfg, omega_max_rad_s=cfg.omega_max_rad_s * f))

    ok_w, bad_w = _search(holds_omega, (1.02, 1.05, 1.10, 1.15, 1.2, 1.3, 1.45, 1.6),
                          tolerance)
    top = float(cfg.alpha_rate)
    held_set, failed = [top], []
    for a in range(int(math.ceil(top)) - 1, 0, -1):
        c = dataclasses.replace(cfg, alpha_rate=float(a))
        ok = holds(c) if suite_of is None else _counted_holds(c, suite_of(c))
        (held_set if ok else failed).append(float(a))
    bad_a = max(failed) if failed else None
    a_held = min(held_set)
    return {
        "omega_max_rad_s": None if bad_w is None else cfg.omega_max_rad_s * bad_w,
        "omega_max_factor": bad_w,
        "omega_max_held_rad_s": cfg.omega_max_rad_s * ok_w,
        "alpha_rate": bad_a,
        "alpha_rate_factor": None if bad_a is None else bad_a / top,
        "alpha_rate_held": a_held,
        "alpha_rates_held": sorted(held_set),
        "alpha_rates_failed": sorted(failed),
        "acceleration_held_rad_s2": dataclasses.replace(
            cfg, alpha_rate=a_held).ramp_acceleration_rad_s2(),
        "evaluations": n,
    }


# --------------------------------------------------------------------------- bands
def dwell_floor(config) -> float:
    """The lowest velocity the PPF can dwell at: the edge of its dead zone. [rad/s]

    Parameters
    ----------
    config : PpfConfig
        The configuration (``omega_max``, ``K_PPF``, dead zone).

    Returns
    -------
    float
        ``K_PPF omega_max max(dz, 1) / 32767``: a control signal just past the dead zone
        ``dz`` (or of one count, without one) is the slowest level a closed loop serves
        on its way to rest (eq. 3.13 with the dead zone of Fig. 3-24). [rad/s]
    """
    return float(config.k_ppf * config.omega_max_rad_s * max(float(config.dead_zone), 1.0)
                 / U_MAX)


def low_speed_bands(twin: Twin, natural_frequency_hz: float | None = None, *,
                    dwell_s: float = 0.3, resolution: float = 0.015,
                    threshold_steps: float = 2.0, floor_rad_s: float | None = None) -> dict:
    """The low-speed bands where the twin loses step, by a fine dwell scan.

    Parameters
    ----------
    twin : Twin
    natural_frequency_hz : float, optional
        The rotor's ring frequency measured by the single-step runs; None: the twin's
        own small-signal frequency (:func:`vibelab.mechanics.stepper.motor_natural_frequency`,
        motor alone). [Hz]
    dwell_s : float
        How long each velocity is held (from rest), at least :data:`DWELL_STEPS` full
        steps. [s]
    resolution : float
        Relative spacing of the scanned velocities. [1]
    threshold_steps : float
        A velocity fails when the lag passes this: half a pole pitch, the unstable
        equilibrium of the full-step torque curve, so a band also holds the velocities
        where the rotor came near slipping (a ramp level lands on a band's edge). [full step]
    floor_rad_s : float, optional
        The lowest velocity scanned. :func:`verify_ppf` gives the lowest level its PPF
        can dwell at (:func:`dwell_floor`), so every level a closed loop serves on its
        way to rest is scanned. None: ``0.15 omega_1``. [rad/s]

    Returns
    -------
    dict
        ``bands_rad_s`` (one ``[low, high]``: from the lowest band to the highest),
        ``bands_scanned_rad_s`` (each band: the failing velocities widened to the
        neighbours that held, and by 3 %), ``predicted_rad_s`` (the step-rate resonances
        ``omega_k = 2 pi f_n / (N k)``, k = 1..4), ``predicted_electrical_rad_s`` (the
        mid-range resonances, electrical frequency ``N_r omega / 2 pi`` at ``f_n`` and
        ``f_n / 2``), ``scanned_rad_s`` (the scan's range), ``natural_frequency_hz``.

    Notes
    -----
    Each full step is a torque impulse; the rotor rings at ``f_n`` and is driven in
    phase when the step period is a whole number of ring periods, step rate
    ``f_n / k`` (Acarnley ch. 4), i.e. ``omega_k = 2 pi f_n / (N k)`` with ``N`` the
    full steps per revolution (``N = 4 N_r`` for a two-phase hybrid motor of ``N_r``
    teeth). The large-amplitude ring of a full step is slower than the small-signal one
    and the bands have a width set by damping, so the scan covers ``floor .. 2 omega_1``
    on a geometric grid and the bands are what the twin does there, not the
    prediction. The resonances ``f_n / k`` go on below ``omega_4``: as long as the ring
    (decay rate ``sigma``) has not died out between steps, ``exp(-sigma / f_s)`` not
    small, the next step meets it, and on a lightly damped rotor (``sigma`` ~ 8 1/s,
    :mod:`vibelab.drive`) that holds down to a few steps a second. So the scan goes
    down to the slowest level the firmware dwells at, each velocity held for at least
    :data:`DWELL_STEPS` steps (a resonance builds up over about ``f_s / sigma`` of them).
    The mid-range resonance, where the electrical frequency ``N_r omega / 2 pi`` meets
    ``f_n`` (Acarnley ch. 4), shows when the rotor decelerates through it, not from
    rest: :func:`verify_ppf` adds its band when a motion slips near it.
    """
    from ..mechanics.stepper import motor_natural_frequency, peak_static_torque

    p = twin.params
    if natural_frequency_hz is None or not natural_frequency_hz > 0:
        t_pk = peak_static_torque(twin.rig.motor.holding_torque_nm)
        natural_frequency_hz = float(motor_natural_frequency(
            twin.steps_per_rev // 4, t_pk, inertia_kg_m2=p.rotor_inertia_kg_m2))
    predicted = [float(v) for v in motor_resonant_velocities(natural_frequency_hz,
                                                             twin.steps_per_rev, 4)]
    # the electrical frequency N_r omega / 2 pi at f_n and f_n / 2 (mid-range resonance)
    electrical = [float(v) for v in motor_resonant_velocities(natural_frequency_hz,
                                                              twin.steps_per_rev // 4, 2)]
    w1 = predicted[0]
    hi = LOW_SPEED_TOP * w1
    if floor_rad_s is None:
        lo = 0.15 * w1
    elif not (isinstance(floor_rad_s, int | float) and 0 < floor_rad_s < hi):
        raise ParameterError(f"floor_rad_s must be > 0 and below the scan's top "
                             f"{hi:.3g} rad/s, got {floor_rad_s!r}")
    else:
        lo = float(floor_rad_s)
    grid = lo * (1.0 + resolution) ** np.arange(int(math.log(hi / lo)
                                                    / math.log1p(resolution)) + 1)
    step = twin.step_angle_rad
    motions = [Motion(f"dwell_{v:.4g}", 0.02 + max(dwell_s, DWELL_STEPS * step / v),
                      hold_velocity_rad_s=float(v)) for v in grid]
    fails = [bool(np.max(np.abs(r.commanded_angle - r.motor_angle)) / step
                  > threshold_steps) for r in run_motions(twin, [(None, m) for m in motions])]
    bands = []
    i = 0
    while i < grid.size:
        if not fails[i]:
            i += 1
            continue
        j = i
        while j + 1 < grid.size and fails[j + 1]:
            j += 1
        bands.append([float(grid[max(i - 1, 0)]) * (1.0 - BAND_EDGE),
                      float(grid[min(j + 1, grid.size - 1)]) * (1.0 + BAND_EDGE)])
        i = j + 1
    found = union_bands(bands)
    # one band from the lowest to the highest: the gaps between low-speed bands are
    # marginal themselves (a level on a band's edge still rings), and a ramp that jumps
    # from below the lowest to above the highest makes the jump the scan made from rest
    merged = [[found[0][0], found[-1][1]]] if found else []
    return {"bands_rad_s": merged, "bands_scanned_rad_s": found, "predicted_rad_s": predicted,
            "predicted_electrical_rad_s": electrical,
            "scanned_rad_s": [float(lo), float(hi)],
            "natural_frequency_hz": float(natural_frequency_hz)}


# --------------------------------------------------------------------------- dead zone
def dead_zone_check(config, twin: Twin, controller: ControllerConfig, *,
                    setpoint_rad: float = 20.0) -> dict:
    """The closed loop with ``config``'s dead zone on the twin: does it stop chattering?

    Parameters
    ----------
    config : PpfConfig
    twin : Twin
    controller : ControllerConfig
        The chosen controller.
    setpoint_rad : float
        The move's distance (out and back). [rad]

    Returns
    -------
    dict
        ``dead_zone`` [1], ``reversals_settled`` (direction reversals of the pulses in
        the settled window), ``final_error_steps`` (from the set-point) [full step],
        ``chatter`` (a reversal at rest: the loop hunts), ``held``.

    Notes
    -----
    One move to ``setpoint_rad`` (20 rad is 7639 counts of a 2400-count encoder, 7
    counts past a full step's 12: no step lands on it), then ``SETTLED_S`` at rest: a loop
    that hunts about a set-point between the steps either side of it reverses in that
    window, however slowly its last pulses come (near the set-point the PPF's velocity,
    proportional to the error, is a pulse a second or slower).
    """
    way = setpoint_rad / (0.5 * max(config.k_ppf * config.omega_max_rad_s, 1e-9)) \
        + config.alpha_rate * config.ramp_period_s + 1.0
    motion = Motion(f"dead_zone_{controller.kind}", way + SETTLED_S,
                    setpoints=((0.0, float(setpoint_rad)),), controller=controller,
                    settle_s=SETTLED_S)
    (run,) = run_motions(twin, [(config, motion)])
    v = judge_motion(run, twin)
    return {"dead_zone": float(config.dead_zone), "reversals_settled": v.reversals_settled,
            "final_error_steps": v.final_error_steps,
            "chatter": bool((v.reversals_settled or 0) >= 1), "held": v.held}


# --------------------------------------------------------------------------- the check
@dataclass(frozen=True, eq=False)
class PpfCheck:
    """A proposed PPF checked (and adjusted) on the rig's twin (:func:`verify_ppf`).

    Attributes
    ----------
    verified : bool
        Every motion holds with :data:`MARGIN_STEPS`, and still holds with ``omega_max``
        x :data:`OMEGA_MARGIN` and the ramp's acceleration x :data:`ACCEL_MARGIN`.
    config : PpfConfig or None
        The configuration to write (the proposal, adjusted); None when not verifiable.
    motions : tuple of MotionVerdict
        The suite's verdicts for ``config``.
    limits : mapping
        :func:`ppf_limits` of ``config``.
    twin : str or None
        The rig's sha256.
    reason : str or None
        Why not verified.
    adjustments : tuple of str
        What was changed from the proposal, in order.
    evidence : mapping
        The bands found, the dead-zone check, the proposal, the evaluations and time.
    """

    verified: bool
    config: PpfConfig | None
    motions: tuple = ()
    limits: Mapping = field(default_factory=dict)
    twin: str | None = None
    reason: str | None = None
    adjustments: tuple = ()
    evidence: Mapping = field(default_factory=dict)

    def to_dict(self) -> dict:
        """``results.json``'s ``ppf_check``: ``verified``, ``motions``, ``limits``, ``twin``
        (and ``reason`` when not verified), plus the adjustments and the evidence."""
        d = {"verified": bool(self.verified),
             "motions": [{"name": v.name, "held": v.held,
                          "min_margin_steps": round(float(v.min_margin_steps), 4),
                          **{k: x for k, x in v.to_dict().items()
                             if k not in ("name", "held", "min_margin_steps")}}
                         for v in self.motions],
             "limits": dict(self.limits), "twin": self.twin}
        if not self.verified:
            d["reason"] = self.reason
        d["adjustments"] = list(self.adjustments)
        d["evidence"] = dict(self.evidence)
        return d

    def summary(self) -> str:
        """One line: ``held; fails at omega_max x1.08 / alpha_rate x0.7`` or why not."""
        if self.config is None or not self.motions or not self.limits:
            return "held" if self.verified else f"not verified: {self.reason}"
        head = "held" if self.verified else f"not verified ({self.reason})"
        w = self.limits.get("omega_max_factor")
        a = self.limits.get("alpha_rate_factor")
        line = (f"{head}; fails at omega_max " + ("> x1.6" if w is None else f"x{w:.2f}")
                + " / alpha_rate " + ("< 1 (none)" if a is None else f"x{a:.2f}"))
        targets = self.limits.get("targets") or {}
        acc = targets.get("acceleration") or {}
        if acc and not acc.get("met"):
            line += (f"; alpha_rate is {acc['ratio']:.2f}x the steepest that holds "
                     f"({acc['steepest_alpha_rate_held']:g}): "
                     + ("none steeper held with the margins"
                        if acc.get("steepest_alpha_rate_with_margins", 0)
                        >= self.config.alpha_rate else
                        f"{acc['steepest_alpha_rate_with_margins']:g} held with the margins"))
        om = targets.get("omega_max") or {}
        if om and not om.get("met"):
            line += (f"; omega_max more than 10 % under the largest that held "
                     f"({om['largest_held_rad_s']:.2f} rad/s)")
        return line


def _replace(config: PpfConfig, **kw) -> PpfConfig:
    fields = {f.name: getattr(config, f.name) for f in dataclasses.fields(config)}
    fields.update(kw)
    return type(config)(**fields)


def verify_ppf(config: PpfConfig, rig, system: str | None = None, *,
               controller: ControllerConfig | Mapping | None = None,
               natural_frequency_hz: float | None = None, rig_sha256: str | None = None,
               setpoint_rad: float = 20.0, max_rounds: int = 24,
               chopper: str = "averaged") -> PpfCheck:
    """Check a proposed PPF on the rig's twin, adjust it until it holds, find its limits.

    Parameters
    ----------
    config : PpfConfig
        The proposal (:func:`vibelab.identify.summarise_system`).
    rig : Rig or str or os.PathLike or None
        The rig the runs came from; None or one without ``[motor]``: not verified.
    system : {"motor", "drive"}, optional
        Default: ``config.system``.
    controller : ControllerConfig or mapping, optional
        The chosen controller (a ``best_controller`` row: ``controller``, ``kp``,
        ``kd``, ``feedback_rate_hz``); None: P, ``kp = 5``, 50 Hz.
    natural_frequency_hz : float, optional
        The single-step ring frequency measured (where the low-speed bands are
        predicted). [Hz]
    rig_sha256 : str, optional
        Recorded as ``twin``.
    setpoint_rad : float
        The closed-loop move's distance. [rad]
    max_rounds : int
        Most adjustment rounds before giving up (not verified).
    chopper : str
        The twin's driver model.

    Returns
    -------
    PpfCheck
        ``config`` is the configuration to write: the proposal with the bands found,
        and the adjustments made (``adjustments`` says which and why).

    Raises
    ------
    ParameterError
        ``config`` is not a :class:`~vibelab.identify.PpfConfig`, or no system is given
        and the configuration names none.

    Notes
    -----
    1. Bands: the twin's low-speed bands (:func:`low_speed_bands`) join the proposal's.
    2. Dead zone (last, on the configuration that holds): the closed loop must not hunt
       at rest (:func:`dead_zone_check`); if it does the dead zone grows x1.5.
    3. Rounds: the suite runs; the first motion that fails (or holds with less than
       :data:`MARGIN_STEPS`) is diagnosed from where its lag first passed half a pole
       pitch: at a low speed (below ``2 omega_1``) a band is added around that
       velocity (``+-6 %``); near full scale (above ``0.85 omega_max``) ``omega_max`` is
       lowered 4 %; elsewhere on a ramp ``alpha_rate`` grows x1.25 (a gentler ramp).
    4. When the suite holds, :func:`ppf_limits`: ``omega_max`` is lowered to
       ``held / 1.06`` if it is not :data:`OMEGA_MARGIN` below the largest that held;
       ``alpha_rate`` moves within the held set (every whole divisor up to the
       configuration's, holding being not monotone in it) to the steepest divisor
       with no failing one within :data:`ACCEL_MARGIN` of its acceleration that holds
       with the margins, when the configuration's keeps no such margin or is more than
       1.5x the smallest that holds (a ramp needlessly gentle); then the suite runs
       again. ``omega_max`` is never raised above the proposal: the twin is a model
       and the measured stall bounds it. ``limits["targets"]`` says whether
       ``omega_max`` is within 10 % of the largest that held and ``alpha_rate`` within
       1.5x of the smallest that holds, and why not where not.
    5. The targets relative to the margins: a verified configuration holds at
       ``omega_max`` x1.05 and acceleration x1.25, so the best it can reach is 1/1.05
       of the largest ``omega_max`` and 1/1.25 of the steepest ramp that hold.
    """
    t_start = time.perf_counter()
    if not isinstance(config, PpfConfig):
        raise ParameterError(f"config must be a vibelab.identify.PpfConfig, got "
                             f"{type(config).__name__}")
    system = system or config.system
    if system is None:
        raise ParameterError("verify_ppf: the configuration names no system and none is "
                             "given", hint="pass system='motor' or 'drive'")
    try:
        twin = Twin.of(rig, system, sha256=rig_sha256, chopper=chopper)
    except ParameterError as exc:
        return PpfCheck(False, None, twin=rig_sha256, reason=exc.message,
                        evidence={"proposal": _cfg_dict(config)})
    ctrl = controller_config(controller)
    adjustments = []
    proposal = _cfg_dict(config)
    cfg = config
    if not float(cfg.alpha_rate).is_integer():
        cfg = _replace(cfg, alpha_rate=float(math.ceil(cfg.alpha_rate)))
        adjustments.append(f"alpha_rate rounded up to {cfg.alpha_rate:g} (the firmware counts "
                           "whole updates)")
    floor = dwell_floor(cfg)
    found = low_speed_bands(twin, natural_frequency_hz, floor_rad_s=floor)
    w_low = LOW_SPEED_TOP * found["predicted_rad_s"][0]
    if any(lo < floor for lo, _ in cfg.avoid_bands_rad_s):
        # below the dead zone's edge the PPF issues no pulses: a band there is no level
        # it could dwell at, and one reaching down to rest would stop a closed loop at
        # the band's top edge short of its set-point
        cfg = _replace(cfg, avoid_bands_rad_s=tuple(
            (max(lo, floor), hi) for lo, hi in cfg.avoid_bands_rad_s if hi > floor))
        adjustments.append(f"avoid bands start at {floor:.3f} rad/s, the slowest level the "
                           "PPF dwells at (the dead zone's edge)")
    if found["bands_rad_s"]:
        bands = union_bands([*map(list, cfg.avoid_bands_rad_s), *found["bands_rad_s"]])
        cfg = _replace(cfg, avoid_bands_rad_s=tuple(tuple(b) for b in bands))
        adjustments.append("avoid bands where the twin loses step at low speed: "
                           + ", ".join(f"[{a:.2f}, {b:.2f}]" for a, b in found["bands_rad_s"])
                           + " rad/s")
    dz_log: list = []
    evaluations = 1
    omega_cap = float(cfg.omega_max_rad_s)
    alpha_cap = ALPHA_CAP * max(cfg.alpha_rate, 1.0)
    counter = {"n": 0}
    top = cfg.k_ppf * cfg.omega_max_rad_s
    inside = next(((lo, hi) for lo, hi in cfg.avoid_bands_rad_s if lo < top <= hi), None)
    if inside is not None and inside[0] >= w_low:
        # a resonance band (the vibration sweep's) holds the full scale: below it, so the
        # PPF's full scale is a velocity it may dwell at
        om = inside[0] / cfg.k_ppf
        cfg = _replace(cfg, omega_max_rad_s=om)
        omega_cap = om
        adjustments.append(f"omega_max lowered to {om:.3f} rad/s, the low edge of the avoid "
                           f"band [{inside[0]:.2f}, {inside[1]:.2f}] rad/s that held it")
        inside = None
    if inside is not None:
        # the ramp never reaches a full scale inside a band: every motion would "hold" at
        # the band's edge, which proves nothing about the configuration asked for
        reason = (f"omega_max {top:.2f} rad/s lies in the avoid band [{inside[0]:.2f}, "
                  f"{inside[1]:.2f}] rad/s, so the PPF never reaches it: the stall it came "
                  "from is likely a slip crossing that low-speed resonance, not the pull-out")
        verdicts = check_config(cfg, twin, motion_suite(cfg, ctrl, setpoint_rad=setpoint_rad))
        evidence = {"proposal": proposal, "bands": found, "dead_zone_checks": dz_log,
                    "controller": dataclasses.asdict(ctrl), "config": _cfg_dict(cfg)}
        prov = {**dict(cfg.provenance), "ppf_check": {"verified": False, "twin": rig_sha256,
                                                      "reason": reason}}
        return PpfCheck(False, _replace(cfg, provenance=prov), tuple(verdicts), {},
                        rig_sha256, reason, tuple(adjustments), evidence)
    cfg, reason = _make_hold(cfg, twin, ctrl, setpoint_rad, w_low, alpha_cap, max_rounds,
                             adjustments, counter, floor)
    limits: dict = {}
    cache: dict = {}  # (firmware config, motions) -> held, for every search of this check
    margin_log: dict = {}  # _key(config) -> held with the margins
    with_margins: dict = {}  # alpha_rate -> held with the margins, at the final omega_max

    def suite_of(c):
        return motion_suite(c, ctrl, setpoint_rad=setpoint_rad)

    if reason is None:
        # bring the configuration near its limits: the first failure met going outward
        visited = {_key(cfg)}
        best = None  # the last configuration whose limits kept the margins
        stale = False
        for _ in range(6):
            motions = motion_suite(cfg, ctrl, setpoint_rad=setpoint_rad)
            limits = ppf_limits(cfg, twin, motions, cache=cache, suite_of=suite_of)
            counter["n"] += limits["evaluations"]
            stale = False
            if _margins_ok(limits):
                best = (cfg, limits, len(adjustments))
            moved = False
            for new, why in _toward_limits(cfg, limits, omega_cap):
                if _key(new) in visited:
                    continue
                visited.add(_key(new))
                if _holds_with_margins(new, twin, ctrl, setpoint_rad, counter, cache,
                                       margin_log):
                    cfg, moved, stale = new, True, True
                    adjustments.append(why)
                    break
            if not moved:
                break
        if stale:
            motions = motion_suite(cfg, ctrl, setpoint_rad=setpoint_rad)
            limits = ppf_limits(cfg, twin, motions, cache=cache, suite_of=suite_of)
            counter["n"] += limits["evaluations"]
        if not _margins_ok(limits) and best is not None and best[0] is not cfg:
            # holding is not monotone: a step toward the limits met a failure within the
            # margins; the last configuration that kept them is the one to write
            cfg, limits = best[0], best[1]
            del adjustments[best[2]:]
            adjustments.append("the steps toward the limits that followed met a failure "
                               "within the margins: undone")
        # the steeper ramps of the held set, each with the margins (the target's reference)
        failed = limits.get("alpha_rates_failed") or []
        for a in limits.get("alpha_rates_held") or []:
            if a >= cfg.alpha_rate:
                continue
            if any(a / ACCEL_MARGIN <= f < a for f in failed):
                with_margins[a] = False
            else:
                with_margins[a] = _holds_with_margins(_replace(cfg, alpha_rate=a), twin, ctrl,
                                                      setpoint_rad, counter, cache, margin_log)
    # the dead zone on the configuration that holds: a loop that hunts at rest gets a
    # larger one (a move that slipped says nothing about the chatter, so it is not judged)
    dz = dead_zone_check(cfg, twin, ctrl, setpoint_rad=setpoint_rad)
    dz_log.append(dz)
    while dz["held"] and dz["chatter"] and cfg.dead_zone * 1.5 < U_MAX and len(dz_log) < 6:
        cfg = _replace(cfg, dead_zone=float(math.ceil(max(cfg.dead_zone, 1.0) * 1.5)))
        dz = dead_zone_check(cfg, twin, ctrl, setpoint_rad=setpoint_rad)
        dz_log.append(dz)
    if len(dz_log) > 1:
        adjustments.append(f"dead_zone raised to {cfg.dead_zone:g}: the closed loop hunted "
                           "about the set-point")
    counter["n"] += len(dz_log)
    motions = motion_suite(cfg, ctrl, setpoint_rad=setpoint_rad)
    verdicts = check_config(cfg, twin, motions)
    counter["n"] += 1
    verified = bool(reason is None and all(v.held_with_margin for v in verdicts)
                    and _margins_ok(limits))
    if not verified and reason is None:
        bad = next((v for v in verdicts if not v.held_with_margin), None)
        reason = (f"{bad.name} does not hold with {MARGIN_STEPS:g} full step of margin"
                  if bad else _margins_why(cfg, limits))
    if not limits and all(v.held for v in verdicts):
        limits = ppf_limits(cfg, twin, motions, cache=cache, suite_of=suite_of)
        counter["n"] += limits["evaluations"]
    evaluations += counter["n"]
    limits = {**limits, "omega_max_rad_s": limits.get("omega_max_rad_s"),
              "alpha_rate": limits.get("alpha_rate")}
    if "omega_max_held_rad_s" in limits:
        limits["targets"] = _targets(cfg, limits, omega_cap, with_margins)
    evidence = {"proposal": proposal, "bands": found, "dead_zone_checks": dz_log,
                "controller": dataclasses.asdict(ctrl), "evaluations": evaluations,
                "elapsed_s": round(time.perf_counter() - t_start, 3),
                "criterion": (f"held: the true rotor angle never {POLE_SLIP_STEPS:g} full "
                              "steps (a pole slip) behind the commanded steps and within "
                              f"{FINAL_TOLERANCE_STEPS:g} full step of them at the end; "
                              f"verified: every motion held with {MARGIN_STEPS:g} full step "
                              f"of margin, and still held at omega_max x{OMEGA_MARGIN:g} "
                              f"and acceleration x{ACCEL_MARGIN:g}"),
                "config": _cfg_dict(cfg),
                "acceleration_rad_s2": cfg.ramp_acceleration_rad_s2()}
    prov = dict(cfg.provenance)
    prov["rules"] = _rules_after_check(prov.get("rules"), config, cfg)
    prov["ppf_check"] = {"verified": verified, "twin": rig_sha256,
                         "rig": getattr(twin.rig, "path", None) or getattr(twin.rig, "name",
                                                                          None),
                         "summary": None}
    cfg = _replace(cfg, acceleration_rad_s2=cfg.ramp_acceleration_rad_s2(), provenance=prov)
    check = PpfCheck(verified, cfg, tuple(verdicts), limits, rig_sha256,
                     None if verified else reason, tuple(adjustments), evidence)
    prov["ppf_check"]["summary"] = check.summary()
    return dataclasses.replace(check, config=_replace(cfg, provenance=prov))


def controller_config(c) -> ControllerConfig:
    """The controller a check uses: a :class:`ControllerConfig` from a ``best_controller`` row.

    Parameters
    ----------
    c : ControllerConfig or mapping or None
        A controller, a ``best_controller`` row (``controller``, ``kp``, ``kd``,
        ``feedback_rate_hz``), or None (P, ``kp = 5``, 50 Hz).

    Returns
    -------
    ControllerConfig
    """
    if c is None:
        return DEFAULT_CONTROLLER
    if isinstance(c, ControllerConfig):
        return c
    if isinstance(c, Mapping):
        kind = c.get("controller") or c.get("kind") or "p"
        kd = float(c.get("kd") or 0.0) if kind == "pd" else 0.0
        d = DEFAULT_CONTROLLER
        return ControllerConfig(kind=kind, kp=float(c.get("kp") or d.kp), kd=kd,
                                feedback_rate_hz=float(c.get("feedback_rate_hz")
                                                       or d.feedback_rate_hz))
    raise ParameterError(f"controller must be a ControllerConfig or a mapping, got "
                         f"{type(c).__name__}")


def _cfg_dict(cfg) -> dict:
    return {"omega_max_rad_s": float(cfg.omega_max_rad_s), "alpha_rate": float(cfg.alpha_rate),
            "dead_zone": float(cfg.dead_zone), "k_ppf": float(cfg.k_ppf),
            "ramp_period_s": float(cfg.ramp_period_s),
            "avoid_bands_rad_s": [list(b) for b in cfg.avoid_bands_rad_s]}


def _diagnose(cfg: PpfConfig, bad: MotionVerdict, w_low: float,
              alpha_cap: float = math.inf, floor: float = 0.0):
    v = None if bad.slip_velocity_rad_s is None else abs(bad.slip_velocity_rad_s)
    top = cfg.k_ppf * cfg.omega_max_rad_s
    if v is not None and 0 < v < w_low:
        lo, hi = max((1.0 - BAND_GROWTH) * v, floor), (1.0 + BAND_GROWTH) * v
        bands = [list(b) for b in cfg.avoid_bands_rad_s]
        # a slip just outside a band widens that band (the ring of a band's edge carries
        # over to the next levels) rather than starting a new one
        for b in bands:
            if b[0] < w_low and b[0] * (1.0 - BAND_JOIN) <= v <= b[1] * (1.0 + BAND_JOIN):
                lo, hi = min(lo, b[0]), max(hi, b[1])
        bands = union_bands([*bands, [lo, hi]])
        return (_replace(cfg, avoid_bands_rad_s=tuple(tuple(b) for b in bands)),
                f"{bad.name}: lost step at {v:.2f} rad/s (low speed): band [{lo:.2f}, "
                f"{hi:.2f}] rad/s to cross without dwelling")
    if v is not None and v > 0.85 * top and not bad.slip_on_ramp:
        om = 0.96 * cfg.omega_max_rad_s
        return (_replace(cfg, omega_max_rad_s=om),
                f"{bad.name}: lost step at {v:.2f} rad/s near full scale: omega_max lowered "
                f"to {om:.3f} rad/s")
    a = float(math.ceil(cfg.alpha_rate * 1.25))
    if a > alpha_cap:
        return None
    return (_replace(cfg, alpha_rate=a),
            f"{bad.name}: " + ("lost step" if v is not None else "did not hold")
            + (f" at {v:.2f} rad/s" if v is not None else "")
            + f" on the ramp: alpha_rate raised to {a:g} (a gentler ramp)")


def _margin_points(cfg):
    """The configuration pushed by the margins: omega_max x1.05, acceleration x1.25."""
    return (_replace(cfg, omega_max_rad_s=cfg.omega_max_rad_s * OMEGA_MARGIN),
            _replace(cfg, alpha_rate=max(1.0, cfg.alpha_rate / ACCEL_MARGIN)))


def _holds_with_margins(cfg, twin, ctrl, setpoint_rad, counter, cache=None,
                        log: dict | None = None) -> bool:
    if log is not None:
        if _key(cfg) not in log:
            log[_key(cfg)] = _holds_with_margins(cfg, twin, ctrl, setpoint_rad, counter, cache)
        return log[_key(cfg)]
    motions = motion_suite(cfg, ctrl, setpoint_rad=setpoint_rad)
    counter["n"] += 1
    if not all(v.held_with_margin for v in check_config(cfg, twin, motions,
                                                         stop_at_failure=True, margin=True)):
        return False
    for pushed in _margin_points(cfg):
        counter["n"] += 1
        if not _holds(pushed, twin, motions, cache):
            return False
    return True


def _make_hold(cfg, twin, ctrl, setpoint_rad, w_low, alpha_cap, max_rounds, adjustments,
               counter, floor=0.0):
    """Adjust until every motion holds with its margin, also pushed by the margins."""
    tried = set()
    for _ in range(max_rounds):
        tried.add(_key(cfg))
        motions = motion_suite(cfg, ctrl, setpoint_rad=setpoint_rad)
        verdicts = check_config(cfg, twin, motions, stop_at_failure=True, margin=True)
        counter["n"] += 1
        bad = next((v for v in verdicts if not v.held_with_margin), None)
        if bad is None:
            w_push, a_push = _margin_points(cfg)
            for pushed, what in ((w_push, "omega"), (a_push, "alpha")):
                counter["n"] += 1
                pv = check_config(pushed, twin, motions, stop_at_failure=True)
                pbad = next((v for v in pv if not v.held), None)
                if pbad is not None:
                    bad = dataclasses.replace(pbad, name=f"{pbad.name} (at the {what} margin)")
                    break
            if bad is None:
                return cfg, None
        fix = _diagnose(cfg, bad, w_low, alpha_cap, floor)
        if fix is None or _key(fix[0]) in tried:
            return cfg, f"{bad.name} does not hold and no adjustment is left to try"
        cfg, why = fix
        adjustments.append(why)
    return cfg, f"not held with the margins after {max_rounds} rounds of adjustment"


def _toward_limits(cfg, limits: Mapping, omega_cap: float) -> list:
    """Configurations at the margins from the limits found, in the order to try them
    (empty: it is there).

    ``omega_max`` first: if a failure lies within x:data:`OMEGA_MARGIN`, ``held / 1.06``.
    Then ``alpha_rate``, from the held set of :func:`ppf_limits`: a divisor qualifies when
    no divisor that fails lies within the acceleration margin of it (``[a / 1.25, a)``);
    when the configuration's does not qualify, or is more than 1.5x the smallest that
    holds (a ramp needlessly gentle), the qualifying ones are tried steepest first, and
    when none does, the gentlest needed, ``floor(1.25 alpha_failed) + 1``. Last,
    ``omega_max`` raised back toward the largest that held (never above the proposal).
    """
    held_w = limits["omega_max_held_rad_s"]
    if limits["omega_max_factor"] is not None and limits["omega_max_factor"] < OMEGA_MARGIN:
        # held / 1.06, and a little lower: holding is not monotone in omega_max either
        # (the ramp's levels are fractions of it), so the first may land levels badly
        out = []
        for k in range(4):
            om = held_w / 1.06 * (1.0 - 0.03 * k)
            out.append((_replace(cfg, omega_max_rad_s=om),
                        f"omega_max lowered to {om:.3f} rad/s: {limits['omega_max_rad_s']:.3f} "
                        f"rad/s failed, {held_w:.3f} rad/s is the largest that held below it, "
                        f"and a margin of x{OMEGA_MARGIN:g}"
                        + (" is kept" if k == 0 else f" (held/1.06 x{1 - 0.03 * k:.2f}: the "
                           "higher ones did not hold with the margins) is kept")))
        return out
    out = []
    a_now = float(cfg.alpha_rate)
    held = [float(a) for a in limits.get("alpha_rates_held") or (a_now,)]
    failed = [float(a) for a in limits.get("alpha_rates_failed") or ()]
    a_min = min(held)

    def qualifies(a):
        return not any(a / ACCEL_MARGIN <= f < a for f in failed)

    if not qualifies(a_now) or a_now > 1.5 * a_min:
        for a in sorted(x for x in held if x < a_now and qualifies(x)):
            out.append((_replace(cfg, alpha_rate=a),
                        f"alpha_rate set to {a:g}: the steepest ramp of the held set "
                        f"(alpha_rate {', '.join(f'{x:g}' for x in sorted(held))}) with no "
                        f"failing divisor within x{ACCEL_MARGIN:g} of its acceleration"))
        if not qualifies(a_now):
            a = float(math.floor(ACCEL_MARGIN * max(failed)) + 1)
            if a > a_now:
                out.append((_replace(cfg, alpha_rate=a),
                            f"alpha_rate raised to {a:g}: alpha_rate {max(failed):g} failed, "
                            f"and a margin of x{ACCEL_MARGIN:g} on the acceleration is kept"))
    if limits["omega_max_factor"] is not None and held_w > 1.10 * cfg.omega_max_rad_s \
            and cfg.omega_max_rad_s < omega_cap:
        om = min(omega_cap, held_w / 1.06)
        out.append((_replace(cfg, omega_max_rad_s=om),
                    f"omega_max raised back to {om:.3f} rad/s: {held_w:.3f} rad/s held (never "
                    "above the proposal, which the measured stall bounds)"))
    return out


def _targets(cfg, limits: Mapping, omega_cap: float, with_margins: Mapping) -> dict:
    """Whether ``omega_max`` is within 10 % of the largest that held and the ramp's
    acceleration within 1.5x of the steepest of the held set (and of the steepest that
    held with the margins, ``with_margins``: alpha_rate -> bool); why not where not."""
    held_w = float(limits["omega_max_held_rad_s"])
    w_met = bool(cfg.omega_max_rad_s >= held_w / 1.10)
    w_why = None
    if not w_met:
        w_why = (f"omega_max is kept at the proposal, {omega_cap:.3f} rad/s: the measured "
                 f"stall bounds it, though the twin held to {held_w:.3f} rad/s"
                 if cfg.omega_max_rad_s >= omega_cap - 1e-9 else
                 f"omega_max {cfg.omega_max_rad_s:.3f} rad/s keeps the x{OMEGA_MARGIN:g} "
                 f"margin and the acceleration's: {held_w:.3f} rad/s held")
    held = [float(a) for a in limits.get("alpha_rates_held") or (cfg.alpha_rate,)]
    failed = [float(a) for a in limits.get("alpha_rates_failed") or ()]
    a_min = min(held)
    a_met = bool(cfg.alpha_rate <= 1.5 * a_min)
    a_margin = min([float(cfg.alpha_rate)] + [a for a, ok in with_margins.items() if ok])
    a_why = None
    if not a_met:
        refused = sorted(a for a, ok in with_margins.items() if not ok)
        a_why = (f"alpha_rate {a_min:g} holds (the steepest of the held set "
                 f"{', '.join(f'{a:g}' for a in held)}), but "
                 + (f"{', '.join(f'{a:g}' for a in refused)} did not hold with the margins"
                    if refused else "no steeper divisor was checked with the margins")
                 + f" (one full step of lag, x{OMEGA_MARGIN:g} omega_max and "
                 f"x{ACCEL_MARGIN:g} acceleration with no failing divisor within it"
                 + (f"; {', '.join(f'{f:g}' for f in failed)} fail)" if failed else ")")
                 + (f": {cfg.alpha_rate:g} is the steepest that does"
                    if a_margin >= cfg.alpha_rate else f": {a_margin:g} does"))
    return {"omega_max": {"met": w_met, "largest_held_rad_s": held_w, "why": w_why},
            "acceleration": {"met": a_met, "steepest_alpha_rate_held": a_min,
                             "ratio": float(cfg.alpha_rate / a_min),
                             "steepest_alpha_rate_with_margins": a_margin,
                             "met_with_margins": bool(cfg.alpha_rate <= 1.5 * a_margin),
                             "why": a_why}}


def _rules_after_check(rules, proposal: PpfConfig, cfg: PpfConfig):
    """The provenance's rules, each value the twin check changed saying so: the rule
    that proposed it stays, then what the check set (the twin's evidence, not a run's)."""
    if not isinstance(rules, Mapping):
        return rules
    rules = dict(rules)
    if cfg.alpha_rate != proposal.alpha_rate:
        rules["alpha_rate"] = (
            f"{rules.get('alpha_rate', 'the proposal')} (proposed: {proposal.alpha_rate:g}); "
            f"then the twin check set {cfg.alpha_rate:g} (a ramp of "
            f"{cfg.ramp_acceleration_rad_s2():.1f} rad/s^2, against "
            f"{proposal.ramp_acceleration_rad_s2():.1f}): the steepest whole divisor that held "
            "on the twin with the margins (the twin's evidence, not a recorded run's)")
    if cfg.omega_max_rad_s != proposal.omega_max_rad_s:
        rules["omega_max"] = (
            f"{rules.get('omega_max', 'the proposal')} (proposed: "
            f"{proposal.omega_max_rad_s:.2f} rad/s); then the twin check lowered it to "
            f"{cfg.omega_max_rad_s:.2f} rad/s (a motion of the suite slipped above it, or "
            "did not hold at the margin x1.05)")
    return rules


def _key(cfg) -> tuple:
    return (round(cfg.omega_max_rad_s, 6), cfg.alpha_rate, cfg.avoid_bands_rad_s)


def _margins_why(cfg, limits: Mapping) -> str:
    """Which margin to the limits is not met, in one line."""
    parts = []
    w, a = limits.get("omega_max_factor"), limits.get("alpha_rate_factor")
    if w is not None and w < OMEGA_MARGIN:
        parts.append(f"omega_max x{w:.2f} fails (the margin is x{OMEGA_MARGIN:g})")
    if a is not None and a > 1.0 / ACCEL_MARGIN:
        parts.append(f"alpha_rate {limits['alpha_rate']:g} fails, within x{ACCEL_MARGIN:g} of "
                     f"the acceleration of {cfg.alpha_rate:g}")
    return "the margins to the limits are not met: " + ("; ".join(parts) or "none found")


def _margins_ok(limits: Mapping) -> bool:
    w, a = limits.get("omega_max_factor"), limits.get("alpha_rate_factor")
    return (w is None or w >= OMEGA_MARGIN) and (a is None or a <= 1.0 / ACCEL_MARGIN)
