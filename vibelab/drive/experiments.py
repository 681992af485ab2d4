"""The thesis's experiments (Cloutier 2014, section 4.2) run on the simulated rig.

Each experiment of the thesis (section 4.2) is a function ``f(rig, system, options, *,
seed, **params)`` that builds the firmware's pulse program (:mod:`vibelab.drive.firmware`),
integrates the physics (:func:`vibelab.drive.simulate`), samples it through the sensors
and the DAQ (:mod:`vibelab.drive.sensors`) and returns a :class:`SimulatedRun`: the raw
:class:`~vibelab.recording.Recording` a bench would log (the rig's source names, counts,
volts), the true state, and the parameters. ``run.write(path)`` writes it through
:func:`vibelab.io.write`, with the parameters as file properties of the same names
(``docs/formats.md``, *File contracts*), so ``vibelab.io.read(path, rig=...)`` reads it
like a recorded run.

``options`` (a :class:`SimOptions`) says how the run is simulated, the same for every
experiment: the noise, the driver's current-regulation model, the truth channels, the
sensor and firmware models, a progress callback and changes to the drive's physical
parameters. ``seed`` stays a keyword of its own: it is what changes from run to run
(a campaign gives each run its seed and all of them one ``SimOptions``).

The thesis's whole programme, written as a campaign folder, is
:func:`vibelab.drive.programme.campaign`.

Parameters every experiment takes (besides its own, :data:`EXPERIMENT_PARAMS`):
``daq_rate_hz`` (default: the rig's ``[daq] rate_hz``). Velocities are motor shaft
velocities [rad/s]; "steps" are full steps (the driver gets ``microsteps`` pulses each).

References
----------
J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014: procedures section 4.2, results
Tables 5-1 to 5-9.
"""

from __future__ import annotations

import contextvars
import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from .._validation import check_options
from ..errors import ParameterError
from ..experiments import COMMON_PARAMETERS, REGISTRY, register, role_table
from ..experiments import get as _experiment
from ..io.manifests import load_rig, thesis_rig
from ..recording import Recording
from ..rig import SYSTEMS, Rig
from ._kernel import SLIP_STEPS
from .closed_loop import run_closed_loop
from .firmware import (
    ControllerConfig,
    ControllerState,
    FfcProgram,
    FirmwareTiming,
    PpfConfig,
    PpfRunner,
    PulseTrain,
    _finite,
    controller_update,
    mippf_signal,
    pulse_angle,
    run_ppf,
)
from .rig import DriveParams, StepSchedule, _check_chopper, simulate, simulate_batch
from .sensors import (
    SensorModel,
    build_recording,
    daq_sample_times,
    encoder_counts,
    sample_at,
)

# and the procedures registered here, named as their experiments (added below EXPERIMENTS)
__all__ = [
    "EXPERIMENT_PARAMS",
    "EXPERIMENTS",
    "SimOptions",
    "SimulatedRun",
    "run_experiment",
    "run_experiments",
    "max_jump",
    "MaxJump",
    "holds_target",
    "jump_search",
    "DAQ_AGGREGATE_RATE_HZ",
    "MAX_SAMPLES",
    "MAX_STEPS",
    "command_program",
    "OPEN_LOOP_EXPERIMENTS",
]

#: Parameters of every experiment and their defaults (SI, unit in the name), derived from
#: the registry (:data:`vibelab.experiments.REGISTRY`: units, ranges and meanings there).
EXPERIMENT_PARAMS: Mapping[str, Mapping] = MappingProxyType(
    {name: entry.defaults() for name, entry in REGISTRY.items()})
#: The parameters every experiment takes; ``None`` for ``daq_rate_hz`` means the rig's
#: ``[daq] rate_hz``.
COMMON_PARAMS: Mapping = MappingProxyType({p.name: p.default for p in COMMON_PARAMETERS})

#: How a max_velocity ramp reaches its start. The drive line's full-step resonance (step
#: rate at its 105 Hz mode, 3.3 rad/s) makes the rotor slip when crossed at 100 rad/s^2,
#: so the drive starts lower (20 rad/s, below its 25 rad/s jump from rest) and faster
#: (500 rad/s^2: the band is crossed in a few ms), as the thesis's fast approach did.
MAX_VELOCITY_APPROACH = {
    "motor": {"start_velocity_rad_s": 30.0, "approach_rate_rad_s2": 100.0},
    "drive": {"start_velocity_rad_s": 20.0, "approach_rate_rad_s2": 500.0},
}

_TRUTH_UNITS = {
    "motor_angle": "rad", "motor_velocity": "rad/s", "commanded_angle": "rad",
    "phase_a_current": "A", "phase_b_current": "A", "phase_a_voltage": "V",
    "phase_b_voltage": "V", "motor_torque": "N m", "screw_angle": "rad",
    "screw_velocity": "rad/s", "carriage_position": "m", "carriage_velocity": "m/s",
    "accel": "m/s^2",
}
#: Fixed nominal start time of simulated files, so the same seed gives identical files.
SIM_START_TIME = "2014-01-01T00:00:00Z"


#: Default upper limits of one run (:class:`SimOptions` ``max_samples``, ``max_steps``):
#: 5e7 samples is 14 h at 1 kHz or 100 s at the 500 kS/s of the DAQ (the record and the
#: simulator's state at that rate hold several GB); 1e7 pulses is 14 h of full steps at
#: 37 rad/s, the thesis rig's stall, or 2.8 h of 16-microsteps there.
MAX_SAMPLES = 5e7
MAX_STEPS = 1e7


# --------------------------------------------------------------------------- the options
@dataclass(frozen=True, eq=False)
class SimOptions:
    """How a run is simulated, the same for every experiment (not what it does).

    Parameters
    ----------
    noise : bool
        True: the sensors' noise (:class:`~vibelab.drive.sensors.SensorModel`'s
        defaults: accelerometer noise, no jitter or loss); False: exact sampling
        (:meth:`SensorModel.exact <vibelab.drive.sensors.SensorModel.exact>`: no noise,
        no DAQ jitter, no random loss; the counts' quantisation stays).
    chopper : {"averaged", "switching", "ideal", "none"}
        Current-regulation model of the driver (:func:`vibelab.drive.simulate`).
    include_truth : bool
        Also write the true state as ``true_<name>`` channels, and the stall time as the
        file property ``true_stall_time_s`` (-1: none). Off by default: identification
        must find them from the data.
    with_command : bool
        Also write the firmware's state as channels: the set-point (the rig's
        ``command_velocity`` channel), ``command_steps`` and, for PPF and feedback runs,
        ``control_signal``. Off by default: a bench's DAQ records the encoders and the
        accelerometers only (thesis section 4.1.4), the command lives in the
        microcontroller; identification rebuilds it from the run's parameters
        (:func:`command_program`).
    sensor : SensorModel, optional
        The sensor and DAQ model; given, it replaces the one ``noise`` chooses.
    timing : FirmwareTiming, optional
        The firmware's timing; None: :class:`~vibelab.drive.firmware.FirmwareTiming`'s
        defaults (the ATmega's, fitted to thesis Table 5-1).
    progress : callable, optional
        Called with the fraction of the run done (a float in [0, 1]) as it proceeds
        (:func:`vibelab.drive.simulate`), e.g. to drive a progress bar.
    drive_overrides : mapping of str to value, optional
        Fields of :class:`~vibelab.drive.DriveParams` to change, in SI (e.g.
        ``{"supply_voltage_v": 36.0}``), applied by
        :meth:`DriveParams.from_rig <vibelab.drive.DriveParams.from_rig>`: the names are
        checked here, the values when the run builds its parameters.
    max_samples : float
        Largest record a run may ask for, in DAQ samples (its duration times
        ``daq_rate_hz``; default :data:`MAX_SAMPLES`): a larger one is refused before
        anything is simulated, naming the parameter that makes it long.
    max_steps : float
        Largest number of step pulses (or feedback updates) a run may ask for (default
        :data:`MAX_STEPS`), refused the same way.

    Raises
    ------
    ParameterError
        A field of the wrong type, a ``max_samples`` or ``max_steps`` that is not a
        positive number, an unknown ``chopper``, or a ``drive_overrides``
        name that is not a string, not a :class:`~vibelab.drive.DriveParams` field
        (the message lists the valid ones) or is ``"system"`` (an argument of the
        run, not an override).

    Notes
    -----
    The options are shared by the runs of a campaign; the noise ``seed`` is not among
    them because it is what changes from run to run (each experiment takes it as a
    keyword). ``eq=False``: two options are the same object or different, since a
    callable ``progress`` has no meaningful equality.

    Examples
    --------
    >>> exact = SimOptions(noise=False, chopper="ideal")
    >>> exact.noise, exact.chopper
    (False, 'ideal')
    """

    noise: bool = True
    chopper: str = "averaged"
    include_truth: bool = False
    with_command: bool = False
    sensor: SensorModel | None = None
    timing: FirmwareTiming | None = None
    progress: Callable | None = None
    drive_overrides: Mapping | None = None
    max_samples: float = MAX_SAMPLES
    max_steps: float = MAX_STEPS

    def __post_init__(self):
        for name in ("noise", "include_truth", "with_command"):
            if not isinstance(getattr(self, name), bool | np.bool_):
                raise ParameterError(f"{name} must be True or False, got {getattr(self, name)!r}",
                                     hint=f"pass {name}=True or {name}=False")
        for name in ("max_samples", "max_steps"):
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, int | float | np.number)
                    or not value > 0 or not math.isfinite(value)):
                raise ParameterError(f"{name} must be a positive number, got {value!r}",
                                     hint=f"pass e.g. {name}=1e8 (vibelab simulate: "
                                          f"--{name.replace('_', '-')})")
        _check_chopper(self.chopper)
        for name, kind in (("sensor", SensorModel), ("timing", FirmwareTiming)):
            value = getattr(self, name)
            if value is not None and not isinstance(value, kind):
                raise ParameterError(
                    f"{name} must be a {kind.__name__} or None, got {type(value).__name__}",
                    hint=f"build it with vibelab.drive.{kind.__name__}(...)")
        if self.progress is not None and not callable(self.progress):
            raise ParameterError(f"progress must be callable or None, got {self.progress!r}",
                                 hint="pass a function of the fraction done, e.g. bar.update")
        if self.drive_overrides is not None:
            if not isinstance(self.drive_overrides, Mapping):
                raise ParameterError(
                    f"drive_overrides must be a mapping of DriveParams fields, got "
                    f"{type(self.drive_overrides).__name__}",
                    hint='pass e.g. drive_overrides={"supply_voltage_v": 36.0}')
            DriveParams.check_fields(self.drive_overrides)
            if "system" in self.drive_overrides:
                raise ParameterError(
                    "drive_overrides cannot set 'system': it is an argument of the run",
                    hint="pass system='motor' or 'drive' to the experiment (vibelab "
                         "simulate: --system), not in drive_overrides")
            object.__setattr__(self, "drive_overrides",
                               MappingProxyType(dict(self.drive_overrides)))

    @property
    def sensor_model(self) -> SensorModel:
        """The sensor model the runs use: ``sensor``, else the one ``noise`` chooses."""
        if self.sensor is not None:
            return self.sensor
        return SensorModel() if self.noise else SensorModel.exact()

    def replace(self, **changes) -> SimOptions:
        """A copy with ``changes`` (fields of :class:`SimOptions`), validated again.

        Parameters
        ----------
        **changes
            New values of :class:`SimOptions` fields, by name (e.g. ``noise=False``,
            ``chopper="ideal"``); the other fields keep this object's values.

        Returns
        -------
        SimOptions
            The new options; this object is unchanged.

        Raises
        ------
        ParameterError
            A name that is not a field (the message lists the valid ones), or a value
            the constructor refuses.
        """
        valid = [f.name for f in dataclasses.fields(self)]
        unknown = sorted(set(changes) - set(valid))
        if unknown:
            raise ParameterError(f"unknown SimOptions field(s) {unknown}",
                                 hint=f"valid fields are {valid}")
        return dataclasses.replace(self, **changes)


# the names of SimOptions' fields: an experiment refuses them as **params, with a hint
_OPTION_NAMES = tuple(f.name for f in dataclasses.fields(SimOptions))


# --------------------------------------------------------------------------- the result
@dataclass(frozen=True, eq=False)
class SimulatedRun:
    """One simulated run: what the bench logs, the truth, and the parameters.

    Attributes
    ----------
    experiment, system : str
        Experiment name (one of :data:`EXPERIMENTS`) and ``"motor"`` or ``"drive"``.
    params : mapping
        The experiment's parameters, defaults filled in (these go in the file).
    recording : Recording
        Raw channels under the rig's source names (counts, V, the set-point's unit).
    truth : mapping of ndarray
        The true state at the simulator's output rate, ``t`` [s] plus ``motor_angle``
        [rad], ``motor_velocity`` [rad/s], ``commanded_angle`` [rad], phase currents [A]
        and voltages [V], ``motor_torque`` [N m] and, for the drive, ``screw_angle``,
        ``screw_velocity``, ``carriage_position`` [m], ``carriage_velocity`` [m/s] and
        ``accel`` [m/s^2].
    pulses : PulseTrain
        The firmware's STEP/DIR pulses and commanded velocity.
    sample_times : ndarray
        True times of the DAQ samples in the recording. [s]
    stall_time : float or None
        When the rotor lost synchronism (None: it never did): the first pole slip, the
        rotor 4 full steps (one electrical cycle) from the commanded angle. [s]
    seed : int or None
        Seed of the noise.
    """

    experiment: str
    system: str
    params: Mapping
    recording: Recording
    truth: Mapping
    pulses: PulseTrain
    sample_times: np.ndarray
    stall_time: float | None
    seed: int | None = None
    step_angle_rad: float = 2.0 * np.pi / 200  #: one full step of the rig's motor [rad]

    @property
    def stalled(self) -> bool:
        """Whether the rotor lost synchronism at some point (a pole slip: 4 full steps)."""
        return self.stall_time is not None

    def holds_target(self, window_s: float | None = None) -> bool:
        """Whether the rotor ends the run in synchronism with the pulses (:func:`holds_target`).

        ``window_s`` defaults to the whole ``hold_target_s`` of a ``max_acceleration``
        run (0.1 s otherwise): a jump that loses synchronism in its transient and locks
        in again at the target has lost four steps of position, which an open-loop ramp
        cannot make up, so it did not hold (the thesis, reading only whether the motor
        went on at the new velocity, counted it as survived).

        Parameters
        ----------
        window_s : float, optional
            Length of the end window judged. [s] None (default): the run's
            ``hold_target_s`` parameter, 0.1 s for a run without one.

        Returns
        -------
        bool
            True when no sample of the window is a pole pitch off the rotor's pole at
            its start (:func:`holds_target`).

        Raises
        ------
        ParameterError
            The window holds fewer than two samples of the truth.
        """
        if window_s is None:
            window_s = self.params.get("hold_target_s", 0.1)
        return holds_target(self.truth["t"], self.truth["commanded_angle"],
                            self.truth["motor_angle"], window_s, self.step_angle_rad)

    def measured(self, rig) -> Recording:
        """The run as the analyses read it: canonical channel names in SI units.

        :attr:`recording` holds what the bench logs (the rig's source names, counts,
        volts); this is what :func:`vibelab.io.read` with ``rig=`` gives for the file
        :meth:`write` makes, without writing it, so
        ``identify.analyse_run(run.measured(rig), ...)`` works on a simulated run.

        Parameters
        ----------
        rig : vibelab.rig.Rig
            The rig the run was simulated on (its channel map names the sources).

        Returns
        -------
        Recording
            :meth:`vibelab.rig.Rig.apply` of :attr:`recording`: encoders in rad,
            accelerometers in m/s^2, each encoder's ``counts_per_rev`` in ``meta``.

        Raises
        ------
        ParameterError
            ``rig`` is not a :class:`~vibelab.rig.Rig`.
        """
        if not isinstance(rig, Rig):
            raise ParameterError(f"measured() takes the run's rig, got {type(rig).__name__}",
                                 hint="e.g. run.measured(vibelab.io.manifests.thesis_rig())")
        return rig.apply(self.recording)

    def write(self, path) -> Path:
        """Write the recording with :func:`vibelab.io.write` (``.tdms`` or ``.csv``).

        Parameters
        ----------
        path : str or os.PathLike
            The file to write; its suffix (``.tdms``, or ``.csv`` / ``.txt``) sets the
            format. Written atomically (temporary file, then renamed).

        Returns
        -------
        Path
            The file written.

        Raises
        ------
        ParameterError
            A suffix that names no format, a recording without samples, or a target
            that may not be written (an input of the command, a folder, a folder that
            does not exist or cannot be written to).
        """
        from .. import io

        return io.write(self.recording, path)

    def to_frame(self):
        """The truth as a DataFrame indexed by ``time_s``, with the commanded velocity."""
        import pandas as pd

        t = np.asarray(self.truth["t"])
        cols = {k: np.asarray(v) for k, v in self.truth.items() if k != "t"}
        cols["command_velocity"] = self.pulses.command_at(t)
        return pd.DataFrame(cols, index=pd.Index(t, name="time_s"))

    def plot(self, ax=None):
        """True motor velocity and the commanded velocity against time.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on. None (default): a new figure.

        Returns
        -------
        matplotlib.axes.Axes
            The axes drawn on: velocity [rad/s] against time [s], the stall marked.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        t = np.asarray(self.truth["t"])
        ax.plot(t, self.truth["motor_velocity"], lw=0.8, label="motor velocity (true)")
        ax.plot(t, self.pulses.command_at(t), lw=1.0, label="command")
        if self.stall_time is not None:
            ax.axvline(self.stall_time, color="r", ls="--", label="stall")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("velocity [rad/s]")
        ax.set_title(f"{self.experiment} ({self.system})")
        ax.legend()
        return ax


# --------------------------------------------------------------------------- plumbing
def _check_params(experiment: str, given: Mapping, caller: str | None = None,
                  extra: Sequence[str] = (), omit: Sequence[str] = (),
                  ranges: bool = True) -> dict:
    """Defaults filled in; an unknown name is an error listing the valid ones.

    ``caller`` names the function in the messages (default: the experiment);
    ``extra`` are the caller's own keywords, listed among the valid names, ``omit``
    the experiment's parameters it sets itself, left out of that list. ``ranges``: each
    value checked against its range in the registry (:meth:`Experiment.check`).
    """
    entry = _experiment(experiment)
    valid = {**entry.defaults(), **COMMON_PARAMS}
    who = f"experiment {experiment!r}" if caller is None else caller
    unknown = sorted(set(given) - set(valid))
    options = [k for k in unknown if k in _OPTION_NAMES]
    if options:
        raise ParameterError(
            f"{', '.join(options)}: a simulation option, not a parameter of {who}",
            hint=f"pass options=SimOptions({options[0]}=...) (vibelab simulate: the flags "
                 "--no-noise, --truth, --chopper)",
        )
    if unknown:
        raise ParameterError(
            f"unknown parameter(s) {unknown} for {who}",
            hint=f"valid parameters are {sorted({*valid, *extra} - set(omit))}",
        )
    out = dict(valid)
    for k, v in given.items():
        default = valid[k]
        if isinstance(default, str):
            out[k] = str(v)
        elif v is None:
            out[k] = None
        else:
            num = _finite(f"parameter {k}", v)
            if isinstance(default, int) and not isinstance(default, bool):
                if not num.is_integer():
                    raise ParameterError(f"parameter {k} must be a whole number, got {v!r}")
                num = int(num)
            out[k] = num
    if ranges:
        entry.check(out)
    return out


def _need_positive(params: Mapping, *names, allow_zero=False):
    for n in names:
        v = params[n]
        if v is None or v < 0 or (v == 0 and not allow_zero):
            need = ">= 0" if allow_zero else "> 0"
            raise ParameterError(f"parameter {n} must be {need}, got {v!r}")


def _rig(rig) -> Rig:
    if rig is None:
        return thesis_rig()
    return load_rig(rig)


def _truth_of(traj, system: str) -> dict:
    out = {"t": np.asarray(traj.t, dtype=np.float64)}
    for name in ("motor_angle", "motor_velocity", "commanded_angle", "phase_a_current",
                 "phase_b_current", "phase_a_voltage", "phase_b_voltage", "motor_torque"):
        out[name] = np.asarray(getattr(traj, name), dtype=np.float64)
    if system == "drive":
        for name in ("screw_angle", "screw_velocity", "carriage_position",
                     "carriage_velocity"):
            out[name] = np.asarray(getattr(traj, name), dtype=np.float64)
    # at the bearing block (drive) or the motor mount (motor alone: reaction torque only)
    out["accel"] = np.asarray(traj.accel_structure, dtype=np.float64)
    return out


def _join(parts: Sequence[dict]) -> dict:
    """Concatenate chunked truths, dropping a sample repeated at a chunk boundary."""
    keep = []
    last_t = -np.inf
    for p in parts:
        m = p["t"] > last_t + 1e-12
        keep.append({k: v[m] for k, v in p.items()})
        if p["t"].size:
            last_t = max(last_t, float(p["t"][-1]))
    return {k: np.concatenate([p[k] for p in keep]) for k in parts[0]}


@dataclass(frozen=True)
class _Setup:
    rig: Rig
    system: str
    drive: object  # DriveParams
    alpha: float
    microsteps: int
    steps_per_rev: int
    timing: FirmwareTiming
    fs: float
    fs_out: float
    sensor: SensorModel
    rng: np.random.Generator
    seed: int | None
    options: SimOptions


#: The NI USB-6341's analogue-input rate, single channel and multi-channel aggregate
#: (NI X Series User Manual, Table 4-5): N channels get <= 500/N kS/s. [S/s]
DAQ_AGGREGATE_RATE_HZ = 500e3


def _check_seed(seed, allow_none: bool = True) -> None:
    """A seed is None or an integer >= 0 (what ``numpy.random.default_rng`` takes)."""
    ok = (seed is None and allow_none) or (
        isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0)
    if not ok:
        what = "None or an integer >= 0" if allow_none else "an integer >= 0"
        raise ParameterError(f"seed must be {what}, got {seed!r}",
                             hint="pass e.g. seed=0" + (", or seed=None for fresh noise"
                                                        if allow_none else ""))


def _options(options) -> SimOptions:
    """``options``, or the defaults for None; anything else is refused."""
    return check_options(options, SimOptions, "options", default=SimOptions(),
                         hint="pass options=SimOptions(noise=False, ...)")


def _setup(rig, system, params, options: SimOptions | None, seed,
           experiment: str | None = None) -> _Setup:
    options = _options(options)
    rig = _rig(rig)
    if system not in SYSTEMS:
        raise ParameterError(f"system must be {' or '.join(map(repr, SYSTEMS))}, got {system!r}")
    if rig.motor is None:
        raise ParameterError("the rig has no [motor]", path=rig.path,
                             hint="a simulation needs the motor's datasheet values")
    if system == "drive" and rig.screw is None:
        raise ParameterError("system 'drive' needs a [screw] in the rig", path=rig.path,
                             hint="add the ball screw, or simulate system='motor'")
    drive = DriveParams.from_rig(rig, system=system, **dict(options.drive_overrides or {}))
    _check_seed(seed)
    fs = params.get("daq_rate_hz")
    fs = rig.daq.rate_hz if fs is None else fs
    if not fs > 0:
        raise ParameterError(f"parameter daq_rate_hz must be > 0, got {fs!r}")
    # the USB-6341 multiplexes its AI channels into one ADC of 500 kS/s, single channel
    # and multi-channel aggregate (NI X Series User Manual, Table 4-5); the
    # encoders are counters and the set-point is the firmware's, so the AI channels are
    # the accelerometers
    n_ai = max(1, sum(1 for c in rig.channels.values() if c.kind == "accelerometer"))
    fs_max = DAQ_AGGREGATE_RATE_HZ / n_ai
    if fs > fs_max:
        raise ParameterError(
            f"parameter daq_rate_hz = {fs!r} Hz exceeds the NI USB-6341's limit: 500 kS/s "
            f"aggregate over {n_ai} AI channel(s) = {fs_max:g} Hz per channel",
            hint=f"use daq_rate_hz <= {fs_max:g}")
    sensor = options.sensor_model
    # exact samples come from an output grid that contains the DAQ grid; jitter needs a
    # finer grid to interpolate on: 10 points per sample step keep the linear
    # interpolation error (w h)^2 / 8 of a 300 Hz oscillation below 0.05 % at 1 kHz
    fs_out = float(fs) * (10.0 if sensor.jitter_rms_s > 0 else 1.0)
    micro = int(rig.driver.microsteps)
    alpha = pulse_angle(rig.motor.steps_per_rev, micro)
    if experiment is not None:
        _check_size(experiment, params, float(fs), alpha, micro, options)
    return _Setup(
        rig=rig, system=system, drive=drive,
        alpha=alpha, microsteps=micro,
        steps_per_rev=rig.motor.steps_per_rev,
        timing=options.timing if options.timing is not None else FirmwareTiming(),
        fs=float(fs), fs_out=fs_out, sensor=sensor, rng=np.random.default_rng(seed),
        seed=seed, options=options,
    )


def _size(experiment: str, p: Mapping, alpha: float, micro: int):
    """What a run asks for, from its parameters alone: its duration's terms [s] and its
    step pulses' (or feedback updates') terms, each as ``(parameters, amount)``.

    ``parameters`` are the names the term grows with (``+name``) or shrinks with
    (``-name``). Upper bounds in closed form, so a run that would take hours is refused
    in microseconds: angle / ``alpha`` pulses of a velocity profile (a ramp from ``v0``
    to ``v1`` at ``a`` turns ``(v1^2 - v0^2) / 2a`` rad, a hold at ``v`` for ``h`` s
    ``v h``).
    """
    g = p.get
    if experiment == "daq_validation":
        return ([("+duration_s", g("duration_s"))],
                [("+duration_s -step_interval_s",
                  micro * g("duration_s") / g("step_interval_s"))])
    if experiment == "single_step":
        return ([("+duration_s", g("duration_s")), ("+step_time_s", g("step_time_s"))],
                [("+steps", micro)])
    if experiment == "displacement_validation":
        n = g("steps") * micro
        return ([("+steps -velocity_rad_s", n * alpha / g("velocity_rad_s")),
                 ("+settle_s", g("settle_s"))],
                [("+steps", n)])
    if experiment == "velocity_validation":
        v, a, h = g("velocity_rad_s"), g("ramp_rate_rad_s2"), g("hold_s")
        return ([("+hold_s", h), ("+velocity_rad_s -ramp_rate_rad_s2", v / a)],
                [("+velocity_rad_s +hold_s -ramp_rate_rad_s2",
                  (v * v / (2 * a) + v * h) / alpha)])
    if experiment == "max_velocity":
        v0, v1 = g("start_velocity_rad_s"), g("end_velocity_rad_s")
        a0, a = g("approach_rate_rad_s2"), g("ramp_rate_rad_s2")
        return ([("+end_velocity_rad_s -ramp_rate_rad_s2", (v1 - v0) / a),
                 ("+start_velocity_rad_s -approach_rate_rad_s2", v0 / a0)],
                [("+end_velocity_rad_s -ramp_rate_rad_s2 -approach_rate_rad_s2",
                  (v0 * v0 / (2 * a0) + (v1 * v1 - v0 * v0) / (2 * a)) / alpha)])
    if experiment == "max_acceleration":
        v0, v1, a = (g("initial_velocity_rad_s"), g("target_velocity_rad_s"),
                     g("approach_rate_rad_s2"))
        hi, ht = g("hold_initial_s"), g("hold_target_s")
        return ([("+hold_initial_s", hi), ("+hold_target_s", ht),
                 ("+initial_velocity_rad_s -approach_rate_rad_s2", v0 / a)],
                [("+target_velocity_rad_s +initial_velocity_rad_s +hold_target_s "
                  "+hold_initial_s", (v0 * v0 / (2 * a) + v0 * hi + v1 * ht) / alpha)])
    if experiment == "vibration_sweep":
        v0, v1, dv = (g("start_velocity_rad_s"), g("end_velocity_rad_s"),
                      g("velocity_step_rad_s"))
        n = (v1 - v0) / dv + 1
        dwell, a = g("dwell_s"), g("ramp_rate_rad_s2")
        return ([("+dwell_s -velocity_step_rad_s +end_velocity_rad_s", n * dwell),
                 ("+end_velocity_rad_s -ramp_rate_rad_s2", v1 / a)],
                [("+end_velocity_rad_s +dwell_s -velocity_step_rad_s",
                  (0.5 * (v0 + v1) * n * dwell + v1 * v1 / (2 * a)) / alpha),
                 ("-velocity_step_rad_s +end_velocity_rad_s", n)])
    if experiment == "ppf_tuning":
        t = 0.6 + 2 * g("hold_s")
        v = abs(g("ppf_gain")) * g("omega_max_rad_s")
        return [("+hold_s", t)], [("+omega_max_rad_s +hold_s +ppf_gain", v * t / alpha)]
    if experiment == "step_response":
        t = g("duration_s")
        v = abs(g("ppf_gain")) * g("omega_max_rad_s")
        return ([("+duration_s", t)],
                [("+omega_max_rad_s +duration_s +ppf_gain", v * t / alpha),
                 ("+feedback_rate_hz +duration_s", t * g("feedback_rate_hz"))])
    return [], []


def _culprit(experiment: str, p: Mapping, names: str) -> str:
    """Of a term's parameters, the one furthest from its default in the direction that
    makes the term large (``duration_s=1e9``, ``step_interval_s=1e-12``)."""
    defaults = _experiment(experiment).defaults()

    def far(token: str) -> float:
        sign, name = (1.0 if token[0] == "+" else -1.0), token[1:]
        v, d = p.get(name), defaults.get(name)
        if not isinstance(v, int | float) or not isinstance(d, int | float) or v <= 0 or d <= 0:
            return -math.inf
        return sign * math.log(v / d)

    return max(names.split(), key=far)[1:]


def _check_size(experiment: str, p: Mapping, fs: float, alpha: float, micro: int,
                options: SimOptions) -> None:
    """Refuse a run longer than ``options.max_samples`` or with more pulses than
    ``options.max_steps``, naming the parameter that asks for it (:func:`_size`)."""
    with np.errstate(all="ignore"):
        try:
            durations, steps = _size(experiment, p, alpha, micro)
        except (TypeError, ZeroDivisionError, OverflowError):
            return  # a parameter the experiment's own checks refuse
    durations = [(k, float(v)) for k, v in durations if v is not None]
    steps = [(k, float(v)) for k, v in steps if v is not None]
    samples = sum(v for _, v in durations) * fs
    if samples > options.max_samples:
        name = _culprit(experiment, p, max(durations, key=lambda kv: kv[1])[0])
        if not math.isfinite(samples):
            raise ParameterError(
                f"parameter {name}={p[name]:g} asks for numbers too large to simulate (a "
                f"record of more than {options.max_samples:.3g} samples)",
                hint="give physical values, e.g. velocities of tens of rad/s")
        raise ParameterError(
            f"parameter {name}={p[name]:g} asks for a record of {samples:.3g} samples "
            f"({samples / fs:.3g} s at daq_rate_hz={fs:g}), more than the limit of "
            f"{options.max_samples:.3g}",
            hint=f"change {name} or daq_rate_hz, or raise the limit with "
                 "SimOptions(max_samples=...) or vibelab simulate --max-samples")
    total = sum(v for _, v in steps)
    if total > options.max_steps:
        term = max(steps, key=lambda kv: kv[1])[0]
        name = _culprit(experiment, p, term)
        what = {"+feedback_rate_hz +duration_s": "feedback updates",
                "-velocity_step_rad_s +end_velocity_rad_s": "plateaus"}.get(term,
                                                                             "step pulses")
        if not math.isfinite(total):
            raise ParameterError(
                f"parameter {name}={p[name]:g} asks for numbers too large to simulate "
                f"(more than {options.max_steps:.3g} {what})",
                hint="give physical values, e.g. velocities of tens of rad/s")
        raise ParameterError(
            f"parameter {name}={p[name]:g} asks for {total:.3g} {what}, more than the "
            f"limit of {options.max_steps:.3g}",
            hint=f"change {name}, or raise the limit with SimOptions(max_steps=...) or "
                 "vibelab simulate --max-steps")


def _simulate(st: _Setup, pulses: PulseTrain, t_end: float, *, initial_state=None,
              t_start: float = 0.0, fs_out: float | None = None, progress="run"):
    sched = StepSchedule(times=pulses.times, directions=pulses.directions.astype(np.int64))
    return simulate(st.drive, sched, t_end, fs_out=fs_out or st.fs_out,
                    chopper=st.options.chopper, initial_state=initial_state,
                    t_start=t_start,
                    progress=st.options.progress if progress == "run" else progress)


def _finish(st: _Setup, experiment: str, params: dict, pulses: PulseTrain, truth: dict,
            stall_time, t_end: float, *, extra_channels: Mapping | None = None,
            sensor: SensorModel | None = None) -> SimulatedRun:
    sensor = sensor or st.sensor
    n = int(math.floor(t_end * st.fs + 1e-9))
    t_s = daq_sample_times(n, st.fs, sensor, rng=st.rng)
    tt = truth["t"]
    at = {k: sample_at(tt, v, t_s) for k, v in truth.items() if k != "t"}
    # the encoders and the accelerometer are sampled; the set-point and step count are
    # the firmware's state at the sample time
    # (only with SimOptions.with_command: a bench's DAQ does not see the firmware)
    with_command = st.options.with_command
    extra = {}
    if with_command:
        extra["command_steps"] = (pulses.steps_at(t_s) / st.microsteps * 1.0, "step")
        for name, fn_unit in (extra_channels or {}).items():
            fn, unit = fn_unit
            extra[name] = (fn(t_s), unit)
    file_props = {"experiment": experiment, "system": st.system,
                  "seed": -1 if st.seed is None else int(st.seed),
                  "simulated": True}
    file_props.update({k: v for k, v in params.items() if v is not None})
    file_props["daq_rate_hz"] = st.fs
    # the firmware's timing, which the command profile is rebuilt with
    file_props["timer_resolution_s"] = float(st.timing.timer_resolution_s)
    file_props["loop_overhead_s"] = float(st.timing.loop_overhead_s)
    include_truth = st.options.include_truth
    if include_truth:  # never by default: identification must find it from the data
        file_props["true_stall_time_s"] = -1.0 if stall_time is None else float(stall_time)
    truth_for_file = at if include_truth else {k: at[k] for k in
                                               ("motor_angle", "screw_angle", "accel")
                                               if k in at}
    rec = build_recording(
        st.rig, st.system, st.fs, t_s, truth_for_file,
        pulses.command_at(t_s) if with_command else None,
        extra=extra, model=sensor, rng=st.rng,
        meta={"file_properties": file_props, "start_time": SIM_START_TIME},
        include_truth=include_truth, truth_units=_TRUTH_UNITS,
    )
    clean = {k: v for k, v in params.items() if v is not None}
    clean["daq_rate_hz"] = st.fs
    return SimulatedRun(
        experiment=experiment, system=st.system, params=MappingProxyType(clean),
        recording=rec, truth=MappingProxyType(truth), pulses=pulses,
        sample_times=t_s, stall_time=None if stall_time is None else float(stall_time),
        seed=st.seed, step_angle_rad=st.drive.step_angle_rad,
    )


#: Set by :func:`run_experiments`: a list that collects the open-loop runs' physics
#: instead of simulating each at once (None: simulate now).
_DEFERRED: contextvars.ContextVar = contextvars.ContextVar("_DEFERRED", default=None)


@dataclass
class _Pending:
    """An open-loop run whose physics :func:`run_experiments` simulates in a batch."""

    st: _Setup
    experiment: str
    params: dict
    pulses: PulseTrain
    t_end: float
    kw: dict


def _open_loop(st: _Setup, experiment: str, params: dict, pulses: PulseTrain, t_end: float,
               **kw) -> SimulatedRun:
    pending = _DEFERRED.get()
    if pending is not None:
        job = _Pending(st, experiment, params, pulses, t_end, kw)
        pending.append(job)
        return job
    traj = _simulate(st, pulses, t_end)
    truth = _truth_of(traj, st.system)
    return _finish(st, experiment, params, pulses, truth, traj.stall_time, t_end, **kw)


def _program(st: _Setup) -> FfcProgram:
    return FfcProgram(st.alpha, st.timing)


# --------------------------------------------------------------------------- experiments
@register("daq_validation", role="simulate")
def daq_validation(rig=None, system="motor", options: SimOptions | None = None, *,
                   seed: int | None = None, **params) -> SimulatedRun:
    """DAQ validation (thesis section 4.2.1): one full step every ``step_interval_s``.

    The thesis recorded at 1 kHz, 333.3 Hz and 166.7 Hz and found timing errors at 1 kHz
    (section 5.1.1): the logger here loses samples evenly above ``throughput_limit_hz``
    (an assumed value between the thesis's clean 333 Hz and faulty 1 kHz), so the file,
    which still claims ``daq_rate_hz``, runs fast.

    Parameters
    ----------
    rig, system, options, seed
        As for :func:`run_experiment` (how to simulate: :class:`SimOptions`).
    **params
        ``step_interval_s`` [s] (default 0.5), ``duration_s`` [s] (2.5),
        ``throughput_limit_hz`` [Hz] (500; 0: no limit) and ``daq_rate_hz`` [Hz] (the
        rig's ``[daq] rate_hz``).

    Returns
    -------
    SimulatedRun
        ``duration_s`` of steps, sampled through the rate-limited logger.

    Raises
    ------
    ParameterError
        A non-positive ``step_interval_s`` or ``duration_s``, a negative
        ``throughput_limit_hz``, or a bad common argument (:func:`run_experiment`).
    """
    p = _check_params("daq_validation", params)
    st = _setup(rig, system, p, options, seed, "daq_validation")
    pulses, t_end, _ = _daq_validation_program(st, p)
    limit = p["throughput_limit_hz"] or None
    sens = SensorModel(**{**asdict(st.sensor), "throughput_limit_hz": limit})
    return _open_loop(st, "daq_validation", p, pulses, t_end, sensor=sens)


def _daq_validation_program(st, p):
    prog = _program(st)
    n = int(math.floor(p["duration_s"] / p["step_interval_s"] + 1e-9))
    prog.rest(p["step_interval_s"])
    for _ in range(max(n - 1, 0)):
        _full_step(prog, st)
        prog.rest(p["step_interval_s"])
    return prog.build(), p["duration_s"], None


def _full_step(prog: FfcProgram, st: _Setup) -> None:
    """One full step: ``microsteps`` pulses at the firmware's fastest rate."""
    fastest = max(st.timing.loop_overhead_s + st.timing.timer_resolution_s, 20e-6)
    prog.hold(st.alpha / fastest, steps=st.microsteps, command=0.0)
    prog.rest(0.0)


@register("single_step", role="simulate")
def single_step(rig=None, system="motor", options: SimOptions | None = None, *,
                seed: int | None = None, **params) -> SimulatedRun:
    """One full step from rest, recorded until the rotor settles (thesis Fig. 3-21, 5-10).

    Parameters
    ----------
    rig, system, options, seed
        As for :func:`run_experiment` (how to simulate: :class:`SimOptions`).
    **params
        ``step_time_s`` [s] (default 0.02), when the step is issued, and ``duration_s``
        [s] (0.5, at least 0.5), recorded after it; ``daq_rate_hz`` [Hz].

    Returns
    -------
    SimulatedRun
        The step and the rotor's ring-down (``step_time_s + duration_s`` long).

    Raises
    ------
    ParameterError
        ``duration_s`` below 0.5 s (the rotor needs it to settle), a negative
        ``step_time_s``, or a bad common argument (:func:`run_experiment`).
    """
    p = _check_params("single_step", params)
    st = _setup(rig, system, p, options, seed, "single_step")
    pulses, t_end, _ = _single_step_program(st, p)
    return _open_loop(st, "single_step", p, pulses, t_end)


def _single_step_program(st, p):
    prog = _program(st).rest(p["step_time_s"])
    _full_step(prog, st)
    return prog.build(), p["step_time_s"] + p["duration_s"], None


@register("displacement_validation", role="simulate")
def displacement_validation(rig=None, system="motor", options: SimOptions | None = None, *,
                            seed: int | None = None, **params) -> SimulatedRun:
    """Displacement and FFC validation (thesis section 4.2.1): N full steps at a velocity.

    The move starts at 0.1 s.

    Parameters
    ----------
    rig, system, options, seed
        As for :func:`run_experiment` (how to simulate: :class:`SimOptions`).
    **params
        ``steps`` (default 200 full steps = one revolution), ``velocity_rad_s`` [rad/s]
        (1.0; the thesis ranged 1 to 60), ``settle_s`` [s] (0.5) recorded after the
        move; ``daq_rate_hz`` [Hz].

    Returns
    -------
    SimulatedRun
        The move and the settling after it.

    Raises
    ------
    ParameterError
        Non-positive ``steps`` or ``velocity_rad_s``, a negative ``settle_s``, or a bad
        common argument (:func:`run_experiment`).
    """
    p = _check_params("displacement_validation", params)
    st = _setup(rig, system, p, options, seed, "displacement_validation")
    pulses, t_end, _ = _displacement_validation_program(st, p)
    return _open_loop(st, "displacement_validation", p, pulses, t_end)


def _displacement_validation_program(st, p):
    pulses = (_program(st).rest(0.1)
              .hold(p["velocity_rad_s"], steps=int(p["steps"]) * st.microsteps).build())
    return pulses, pulses.t_end + p["settle_s"], None


@register("velocity_validation", role="simulate")
def velocity_validation(rig=None, system="motor", options: SimOptions | None = None, *,
                        seed: int | None = None, **params) -> SimulatedRun:
    """Velocity validation (thesis section 4.2.1, Table 5-1): a constant FFC set-point.

    The FFC's timing makes the true velocity fall short of the set-point (Table 5-1).

    Parameters
    ----------
    rig, system, options, seed
        As for :func:`run_experiment` (how to simulate: :class:`SimOptions`).
    **params
        ``velocity_rad_s`` [rad/s] (default 20; the thesis used 0 to 40), reached by a
        ramp at ``ramp_rate_rad_s2`` [rad/s^2] (200; a jump from rest above ~30 rad/s
        would stall, thesis Table 5-2) and held for ``hold_s`` [s] (1.0); the record
        ends at speed. ``daq_rate_hz`` [Hz].

    Returns
    -------
    SimulatedRun
        The ramp and the hold at the set-point.

    Raises
    ------
    ParameterError
        A non-positive velocity, ramp rate or hold, or a bad common argument
        (:func:`run_experiment`).
    """
    p = _check_params("velocity_validation", params)
    st = _setup(rig, system, p, options, seed, "velocity_validation")
    pulses, t_end, _ = _velocity_validation_program(st, p)
    return _open_loop(st, "velocity_validation", p, pulses, t_end)


def _velocity_validation_program(st, p):
    v, a = p["velocity_rad_s"], p["ramp_rate_rad_s2"]
    pulses = _program(st).rest(0.05).ramp(v, a).hold(v, p["hold_s"]).build()
    return pulses, pulses.t_end, None


@register("max_velocity", role="simulate")
def max_velocity(rig=None, system="motor", options: SimOptions | None = None, *,
                 seed: int | None = None, **params) -> SimulatedRun:
    """Maximum velocity (thesis section 4.2.2, Fig. 5-8): a slow ramp until the rotor stalls.

    Parameters
    ----------
    rig, system, options, seed
        As for :func:`run_experiment` (how to simulate: :class:`SimOptions`).
    **params
        ``start_velocity_rad_s`` [rad/s] (default 30) reached from rest at
        ``approach_rate_rad_s2`` [rad/s^2] (100), then a ramp at ``ramp_rate_rad_s2``
        [rad/s^2] (2.5: the thesis's 30 -> 100 rad/s in about 30 s) to
        ``end_velocity_rad_s`` [rad/s] (100), then the pulses stop; ``daq_rate_hz`` [Hz].

    Returns
    -------
    SimulatedRun
        The ramp; ``stall_time`` is when the rotor lost synchronism.

    Raises
    ------
    ParameterError
        Non-positive rates or end velocity, a negative start velocity, an end velocity
        not above the start, or a bad common argument (:func:`run_experiment`).
    """
    p = _check_params("max_velocity", params)
    if p["end_velocity_rad_s"] <= p["start_velocity_rad_s"]:
        raise ParameterError(
            f"end_velocity_rad_s ({p['end_velocity_rad_s']}) must exceed "
            f"start_velocity_rad_s ({p['start_velocity_rad_s']})")
    st = _setup(rig, system, p, options, seed, "max_velocity")
    pulses, t_end, _ = _max_velocity_program(st, p)
    return _open_loop(st, "max_velocity", p, pulses, t_end)


def _max_velocity_program(st, p):
    prog = _program(st).rest(0.05)
    if p["start_velocity_rad_s"] > 0:
        prog.ramp(p["start_velocity_rad_s"], p["approach_rate_rad_s2"])
    pulses = prog.ramp(p["end_velocity_rad_s"], p["ramp_rate_rad_s2"]).build()
    return pulses, pulses.t_end + 0.2, None


def _jump_program(st: _Setup, p: Mapping) -> tuple[PulseTrain, float]:
    """The pulses of a jump run and the time of the jump. [s]"""
    v0, v1 = p["initial_velocity_rad_s"], p["target_velocity_rad_s"]
    a = p["approach_rate_rad_s2"]
    prog = _program(st).rest(0.05)
    if v0 > 0:
        prog.ramp(v0, a).hold(v0, p["hold_initial_s"])
    else:
        prog.rest(p["hold_initial_s"])
    # the jump: the interval after the last v0 pulse is already alpha / v1
    prog.hold(v1, p["hold_target_s"])
    pulses = prog.build()
    t_jump = float(pulses.command_times[np.flatnonzero(pulses.command_velocity == v1)[0]])
    return pulses, t_jump


@register("max_acceleration", role="simulate")
def max_acceleration(rig=None, system="motor", options: SimOptions | None = None, *,
                     seed: int | None = None, **params) -> SimulatedRun:
    """Maximum acceleration (thesis section 4.2.2, Tables 5-2/5-3): a jump in one step.

    The record ends at the end of the target hold, still at speed (as the thesis's Fig.
    5-11 window does): no deceleration follows that could stall the rotor, so
    ``run.stalled`` is the verdict on the jump. :func:`max_jump` finds the largest jump
    that survives.

    Parameters
    ----------
    rig, system, options, seed
        As for :func:`run_experiment` (how to simulate: :class:`SimOptions`).
    **params
        ``initial_velocity_rad_s`` [rad/s] (default 0), reached by a ramp at
        ``approach_rate_rad_s2`` [rad/s^2] (100) and held ``hold_initial_s`` [s] (0.3);
        then the FFC jumps to ``target_velocity_rad_s`` [rad/s] (30) in one step and
        holds it ``hold_target_s`` [s] (0.3); ``daq_rate_hz`` [Hz].

    Returns
    -------
    SimulatedRun
        The approach, the jump and the target hold.

    Raises
    ------
    ParameterError
        A non-positive target, approach rate or target hold, a negative initial velocity
        or initial hold, or a bad common argument (:func:`run_experiment`).
    """
    p = _check_params("max_acceleration", params)
    st = _setup(rig, system, p, options, seed, "max_acceleration")
    pulses, t_end, _ = _max_acceleration_program(st, p)
    return _open_loop(st, "max_acceleration", p, pulses, t_end)


def _max_acceleration_program(st, p):
    pulses, _ = _jump_program(st, p)
    return pulses, pulses.t_end, None


@register("vibration_sweep", role="simulate")
def vibration_sweep(rig=None, system="drive", options: SimOptions | None = None, *,
                    seed: int | None = None, **params) -> SimulatedRun:
    """Vibration sweep: constant-velocity plateaus across a velocity range.

    The record ends on the last plateau. The commanded velocity channel tells which
    plateau a sample belongs to.

    Parameters
    ----------
    rig, system, options, seed
        As for :func:`run_experiment` (how to simulate: :class:`SimOptions`).
    **params
        Plateaus from ``start_velocity_rad_s`` to ``end_velocity_rad_s`` [rad/s]
        (default 2 to 50) every ``velocity_step_rad_s`` [rad/s] (2), each held
        ``dwell_s`` [s] (0.5), joined by ramps at ``ramp_rate_rad_s2`` [rad/s^2] (100);
        ``daq_rate_hz`` [Hz].

    Returns
    -------
    SimulatedRun
        The plateaus and the ramps between them.

    Raises
    ------
    ParameterError
        A non-positive velocity, step, dwell or rate, an end velocity below the start,
        or a bad common argument (:func:`run_experiment`).
    """
    p = _check_params("vibration_sweep", params)
    if p["end_velocity_rad_s"] < p["start_velocity_rad_s"]:
        raise ParameterError("end_velocity_rad_s must not be below start_velocity_rad_s")
    st = _setup(rig, system, p, options, seed, "vibration_sweep")
    pulses, t_end, _ = _vibration_sweep_program(st, p)
    return _open_loop(st, "vibration_sweep", p, pulses, t_end)


def _vibration_sweep_program(st, p):
    levels = np.arange(p["start_velocity_rad_s"], p["end_velocity_rad_s"] + 1e-9,
                       p["velocity_step_rad_s"])
    prog = _program(st).rest(0.05)
    for v in levels:
        prog.ramp(float(v), p["ramp_rate_rad_s2"]).hold(float(v), p["dwell_s"])
    pulses = prog.build()
    return pulses, pulses.t_end, None


def _ppf_config(p: Mapping, avoid_bands_rad_s=()) -> PpfConfig:
    return PpfConfig(omega_max_rad_s=p["omega_max_rad_s"], alpha_rate=p["alpha_rate"],
                     dead_zone=p["dead_zone"], k_ppf=p["ppf_gain"],
                     avoid_bands_rad_s=tuple(avoid_bands_rad_s or ()))


def _with_bands(p: dict, cfg: PpfConfig) -> dict:
    """The run's parameters, with the PPF's avoid bands when any: the numeric property
    ``ppf_avoid_bands_rad_s``, a flat list ``[lo1, hi1, lo2, hi2, ...]`` [rad/s] (a
    TDMS property holds no nested list; ``runs.toml`` gets the same numbers), so a
    rebuild of the run's command can run the PPF it ran with."""
    if cfg.avoid_bands_rad_s:
        p = {**p, "ppf_avoid_bands_rad_s": [float(x) for b in cfg.avoid_bands_rad_s
                                             for x in b]}
    return p


def _ppf_tuning_program(st, p, cfg: PpfConfig | None = None):
    """The PPF's pulses for ``0 -> +u -> -u -> 0``; ``cfg`` carries the avoid bands of a
    run simulated with them (the parameters alone give a PPF without bands)."""
    u, h = p["control_signal"], p["hold_s"]
    t_end = 0.1 + 2 * h + 0.5
    send_t, send_u = mippf_signal(t_end, [(0.1, u), (0.1 + h, -u), (0.1 + 2 * h, 0.0)])
    pulses, _ = run_ppf(send_t, send_u, cfg if cfg is not None else _ppf_config(p), st.alpha,
                        t_end, st.timing)
    return pulses, t_end, (send_t, send_u)


#: The experiments whose firmware program follows from their parameters alone (open
#: loop); a step_response's pulses depend on the encoder through the feedback.
_PROGRAMS = {
    "daq_validation": _daq_validation_program,
    "single_step": _single_step_program,
    "displacement_validation": _displacement_validation_program,
    "velocity_validation": _velocity_validation_program,
    "max_velocity": _max_velocity_program,
    "max_acceleration": _max_acceleration_program,
    "vibration_sweep": _vibration_sweep_program,
    "ppf_tuning": _ppf_tuning_program,
}
OPEN_LOOP_EXPERIMENTS = tuple(_PROGRAMS)


@dataclass(frozen=True)
class _ProgramSetup:
    alpha: float
    microsteps: int
    timing: FirmwareTiming


def command_program(experiment: str, params: Mapping, rig=None,
                    timing: FirmwareTiming | None = None, *, avoid_bands_rad_s=()):
    """The firmware's program of an open-loop run, rebuilt from its parameters.

    What the simulator issues for the run (the same code builds both), so a bench
    recording without the firmware's state can be given its set-point, step count and
    control signal: the program's time 0 is when the firmware starts the run.

    Parameters
    ----------
    experiment : str
        One of :data:`OPEN_LOOP_EXPERIMENTS`.
    params : mapping
        The run's parameters (:data:`EXPERIMENT_PARAMS`; missing ones take their
        defaults, names that are not the experiment's parameters -- file properties
        such as ``seed`` or ``system`` -- are ignored).
    rig : Rig, optional
        For the pulse angle (``[motor] steps_per_rev``, ``[driver] microsteps``); None:
        the thesis rig.
    timing : FirmwareTiming, optional
        The firmware's timing; None: ``timer_resolution_s`` / ``loop_overhead_s`` from
        ``params`` when given, else :class:`~vibelab.drive.firmware.FirmwareTiming`'s
        defaults.
    avoid_bands_rad_s : sequence of (float, float)
        The PPF's avoid bands of a ``ppf_tuning`` run (:func:`ppf_tuning`; the other
        programs have no PPF and ignore them). [rad/s]

    Returns
    -------
    pulses : PulseTrain
        The STEP pulses (``alpha`` one pulse [rad]) and the set-point [rad/s].
    t_end : float
        When the run's record ends in program time. [s]
    control : tuple of ndarray or None
        ``(send_times [s], u [1])`` of the control signal for ``ppf_tuning``; None
        otherwise.

    Raises
    ------
    ParameterError
        An experiment whose program depends on the measurement (``step_response``: a
        feedback loop), or a parameter the experiment refuses.
    """
    if experiment not in _PROGRAMS:
        raise ParameterError(
            f"the {experiment!r} program cannot be rebuilt from its parameters",
            hint=f"rebuildable (open loop): {list(_PROGRAMS)}")
    valid = {**_experiment(experiment).defaults(), **COMMON_PARAMS}
    given = {k: v for k, v in dict(params).items() if k in valid}
    p = _check_params(experiment, given, ranges=False)
    rig = _rig(rig)
    if rig.motor is None:
        raise ParameterError("the rig has no [motor]", path=rig.path,
                             hint="the program's pulse angle needs [motor] steps_per_rev")
    if timing is None:
        q = params.get("timer_resolution_s")
        o = params.get("loop_overhead_s")
        d = FirmwareTiming()
        timing = FirmwareTiming(d.timer_resolution_s if q is None else float(q),
                                d.loop_overhead_s if o is None else float(o))
    micro = int(rig.driver.microsteps)
    st = _ProgramSetup(pulse_angle(rig.motor.steps_per_rev, micro), micro, timing)
    if experiment == "ppf_tuning" and avoid_bands_rad_s:
        return _ppf_tuning_program(st, p, _ppf_config(p, avoid_bands_rad_s))
    return _PROGRAMS[experiment](st, p)


@register("ppf_tuning", role="simulate")
def ppf_tuning(rig=None, system="motor", options: SimOptions | None = None, *,
               seed: int | None = None, avoid_bands_rad_s=(), **params) -> SimulatedRun:
    """PPF tuning with the MIPPF (thesis section 4.2.3): +u to steady state, then -u.

    The control signal is written as the channel ``control_signal``.

    Parameters
    ----------
    rig, system, options, seed
        As for :func:`run_experiment` (how to simulate: :class:`SimOptions`).
    **params
        The PPF's ``omega_max_rad_s`` [rad/s] (default 50), ``alpha_rate`` [1] (25),
        ``dead_zone`` [1] (500) and ``ppf_gain`` [1] (1); the MIPPF's
        ``control_signal`` [1] (30000) held ``hold_s`` [s] (1.0) positive, then
        switched at once to the negative value for ``hold_s``, then 0 for 0.5 s;
        ``daq_rate_hz`` [Hz].
    avoid_bands_rad_s : sequence of (float, float)
        The PPF's avoid bands (:class:`~vibelab.drive.firmware.PpfConfig`): no ramp
        level dwells in one. [rad/s] Recorded as the property
        ``ppf_avoid_bands_rad_s``, a flat list ``[lo1, hi1, lo2, hi2, ...]``.

    Returns
    -------
    SimulatedRun
        The response to the control signal, with its ``control_signal`` channel.

    Raises
    ------
    ParameterError
        A non-positive ``hold_s`` or ``control_signal``, a PPF setting out of range
        (:class:`~vibelab.drive.firmware.PpfConfig`), or a bad common argument
        (:func:`run_experiment`).
    """
    p = _check_params("ppf_tuning", params)
    cfg = _ppf_config(p, avoid_bands_rad_s)
    st = _setup(rig, system, p, options, seed, "ppf_tuning")
    pulses, t_end, (send_t, send_u) = _ppf_tuning_program(st, p, cfg)

    def control(t):
        # as in step_response: a sample within 1e-6 output periods of a send time sees it
        # (0.1 + 2 * 0.3 s is 0.7000000000000001 in floats, and was shown at 0.701 s)
        i = np.searchsorted(send_t, np.asarray(t) + 1e-6 / st.fs_out, side="right") - 1
        return np.where(i >= 0, send_u[np.clip(i, 0, None)], 0.0)

    return _open_loop(st, "ppf_tuning", _with_bands(p, cfg), pulses, t_end,
                      extra_channels={"control_signal": (control, "1")})


@register("step_response", role="simulate")
def step_response(rig=None, system="motor", options: SimOptions | None = None, *,
                  seed: int | None = None, avoid_bands_rad_s=(), **params) -> SimulatedRun:
    """Position step response under P or PD feedback through the PPF (thesis 4.2.3).

    Parameters
    ----------
    rig, system, options, seed
        As for :func:`run_experiment` (how to simulate: :class:`SimOptions`).
    **params
        ``controller`` ("p" or "pd", default "p"), ``kp`` [1/count] (5), ``kd``
        [1/count] (0), ``feedback_rate_hz`` [Hz] (50), ``setpoint_rad`` [rad] (20,
        motor angle), ``duration_s`` [s] (2), the PPF's ``omega_max_rad_s`` [rad/s]
        (50), ``alpha_rate`` [1] (25), ``dead_zone`` [1] (500), ``ppf_gain`` [1] (1);
        ``daq_rate_hz`` [Hz].
    avoid_bands_rad_s : sequence of (float, float)
        The PPF's avoid bands (:class:`~vibelab.drive.firmware.PpfConfig`). [rad/s]
        Recorded as the property ``ppf_avoid_bands_rad_s``, a flat list ``[lo1, hi1,
        lo2, hi2, ...]``.

    Returns
    -------
    SimulatedRun
        The closed-loop response, with the controller's output as ``control_signal``.

    Raises
    ------
    ParameterError
        A non-positive ``feedback_rate_hz`` or ``duration_s``, an unknown controller or
        PPF setting out of range, or a bad common argument (:func:`run_experiment`).

    Notes
    -----
    The loop runs in chunks of the feedback period ``T``: at ``t_k = k T`` the controller
    reads the motor encoder's count (:func:`~vibelab.drive.sensors.encoder_counts`),
    computes ``u_k`` (:func:`~vibelab.drive.firmware.controller_update`) and sends it to
    the PPF, which ramps and pulses over ``[t_k, t_k + T)`` while the physics is
    integrated over the same chunk from the previous chunk's final state. The whole
    loop runs in one compiled call (:mod:`vibelab.drive.closed_loop`), bit for bit the
    chunk-by-chunk Python loop, which stays as its reference.
    """
    p = _check_params("step_response", params)
    ctrl = ControllerConfig(kind=p["controller"], kp=p["kp"], kd=p["kd"],
                            feedback_rate_hz=p["feedback_rate_hz"])
    cfg = _ppf_config(p, avoid_bands_rad_s)
    st = _setup(rig, system, p, options, seed, "step_response")
    enc = st.rig.channels.get("motor_angle")
    cpr = enc.counts_per_rev if enc is not None and enc.counts_per_rev else 2400.0
    t_end = p["duration_s"]
    got = None
    if _COMPILED_CLOSED_LOOP:
        got = _step_compiled(st, ctrl, cfg, p["setpoint_rad"], cpr, t_end)
    if got is None:  # the reference (and what the compiled loop does not take)
        got = _step_chunked(st, ctrl, cfg, p["setpoint_rad"], cpr, t_end)
    pulses, truth, stall, u_m, u_v = got
    fs_out = st.fs_out

    def control(t):
        # a sample at (or within 1e-6 output periods of) update m sees that update; the
        # tolerance is far above rounding and far below any DAQ jitter (<= 0.45 / fs)
        i = np.searchsorted(u_m, np.asarray(t) * fs_out + 1e-6, side="right") - 1
        return np.where(i >= 0, u_v[np.clip(i, 0, None)], 0.0)

    run = _finish(st, "step_response", _with_bands(p, cfg), pulses, truth, stall, t_end,
                  extra_channels={"control_signal": (control, "1")})
    return run


#: Whether :func:`step_response` runs its loop compiled (:mod:`vibelab.drive.closed_loop`);
#: the chunked Python loop (False) is the reference it equals bit for bit.
_COMPILED_CLOSED_LOOP = True


def _step_compiled(st: _Setup, ctrl, cfg, setpoint_rad: float, cpr: float, t_end: float):
    """:func:`_step_chunked` in one compiled call, or None when that refuses the input."""
    run = run_closed_loop(st.drive, ctrl, cfg, st.alpha, st.timing, [0.0], [setpoint_rad],
                          cpr, t_end, fs_out=st.fs_out, chopper=st.options.chopper)
    if run is None:
        return None
    names = ["motor_angle", "motor_velocity", "commanded_angle", "phase_a_current",
             "phase_b_current", "phase_a_voltage", "phase_b_voltage", "motor_torque"]
    if st.system == "drive":
        names += ["screw_angle", "screw_velocity", "carriage_position", "carriage_velocity"]
    part = {"t": run.t, **{n: run.column(n) for n in names},
            "accel": run.column("accel_structure")}
    truth = _regrid(_join([part]), st.fs_out, t_end)
    if st.options.progress is not None:
        st.options.progress(min(1.0, float(run.pulses.t_end) / t_end))
    return (run.pulses, truth, run.stall_time, np.rint(run.update_times * st.fs_out),
            run.control)


def _step_chunked(st: _Setup, ctrl, cfg, setpoint_rad: float, cpr: float, t_end: float):
    """The step response's loop, one :func:`simulate` per feedback period: ``(pulses,
    truth, stall time, update indices on the output grid, control values)``."""
    setpoint_counts = float(encoder_counts(setpoint_rad, cpr))
    T = 1.0 / ctrl.feedback_rate_hz
    runner = PpfRunner(cfg, st.alpha, st.timing)
    cstate = ControllerState()
    state, angle, stall = None, 0.0, None
    parts, trains, u_m, u_v = [], [], [], []
    # chunk boundaries on the simulator's output grid (multiples of 1 / fs_out), so each
    # chunk continues exactly from the last; the controller's update times are therefore
    # k T rounded to the output period, kept as integer indices m of that grid (u_m): the
    # float chunk ends differ from the sample times j / fs in the last bits
    fs_out = st.fs_out
    t_a, k = 0.0, 0
    while t_a < t_end - 1e-12:
        k += 1
        t_b = min(round(k * T * fs_out) / fs_out, t_end)
        if t_b <= t_a + 1e-12:
            continue
        u, cstate = controller_update(ctrl, cstate, setpoint_counts,
                                      float(encoder_counts(angle, cpr)))
        runner.u_in = u
        u_m.append(round(t_a * fs_out))
        u_v.append(u)
        times, dirs, kt, kv = runner.advance(t_a, t_b)
        train = PulseTrain(times, dirs, kt, kv, st.alpha, t_b)
        trains.append(train)
        traj = _simulate(st, train, t_b, initial_state=state, t_start=t_a, fs_out=fs_out,
                         progress=None)
        if st.options.progress is not None:
            st.options.progress(min(1.0, float(traj.t_end) / t_end))
        parts.append(_truth_of(traj, st.system))
        state = traj.final_state
        angle = _final_angle(traj)
        if stall is None and traj.stall_time is not None:
            stall = traj.stall_time
        t_a = float(traj.t_end)
    from .firmware import concatenate_trains

    pulses = concatenate_trains(trains)
    truth = _regrid(_join(parts), fs_out, t_end)
    u_m, u_v = np.asarray(u_m, dtype=np.float64), np.asarray(u_v, dtype=np.float64)
    return pulses, truth, stall, u_m, u_v


def _final_angle(traj) -> float:
    """True motor angle at the end of a chunk (from the state carried on). [rad]"""
    return float(traj.final_state.motor_angle)


def _regrid(truth: dict, fs: float, t_end: float) -> dict:
    """Truth on the uniform grid ``k / fs`` (chunks may start off the grid)."""
    n = int(math.floor(t_end * fs + 1e-9)) + 1
    t = np.arange(n) / fs
    t = t[t <= truth["t"][-1] + 1e-12]
    return {"t": t, **{k: sample_at(truth["t"], v, t) for k, v in truth.items() if k != "t"}}


#: The experiments' procedures by name (thesis section 4.2): the registry's ``simulate``
#: role (:func:`vibelab.experiments.register`), a live read-only view in programme order.
EXPERIMENTS: Mapping[str, Callable[..., SimulatedRun]] = role_table("simulate")
__all__ += [name for name, fn in EXPERIMENTS.items() if globals().get(name) is fn]


def run_experiment(experiment: str, rig=None, system: str = "motor",
                   params: Mapping | None = None, options: SimOptions | None = None, *,
                   seed: int | None = None, **kwargs) -> SimulatedRun:
    """Run an experiment by name with a parameter mapping (what the CLI calls).

    Parameters
    ----------
    experiment : str
        One of :data:`EXPERIMENTS` (the thesis's procedures, section 4.2).
    rig : Rig, str, os.PathLike or None
        The apparatus (a :class:`~vibelab.rig.Rig` or a ``rig.toml`` path); None: the
        thesis rig (:func:`vibelab.io.manifests.thesis_rig`). Its ``[motor]`` is
        required, and its ``[screw]`` for ``system="drive"``.
    system : {"motor", "drive"}
        The motor alone, or the motor with coupling, ball screw and carriage.
    params : mapping, optional
        The experiment's parameters (:data:`EXPERIMENT_PARAMS`, SI with the unit in the
        name, plus ``daq_rate_hz`` [Hz]); the missing ones take their defaults.
    options : SimOptions, optional
        How the run is simulated: noise, chopper model, truth channels, sensor and
        firmware models, progress callback, drive overrides. None: ``SimOptions()``.
    seed : int, optional
        Seed of the noise (None or an integer >= 0): the same seed, options and
        parameters give identical runs, byte for byte once written.
    **kwargs
        None is accepted: the parameters go in ``params``, the simulation options in
        ``options``. A keyword is refused with the error the experiment itself gives
        (a simulation option such as ``noise=False``: pass
        ``options=SimOptions(noise=False)``).

    Returns
    -------
    SimulatedRun
        The raw recording, the truth and the parameters (defaults filled in).

    Raises
    ------
    ParameterError
        An unknown experiment or parameter (the message lists the valid ones), a
        simulation option given as a parameter or keyword, an experiment parameter
        given as a keyword instead of in ``params``, a value out of range, a bad ``seed``,
        ``options`` that is not a :class:`SimOptions`, a rig without ``[motor]`` (or
        ``[screw]`` for the drive), or a ``daq_rate_hz`` above the NI USB-6341's
        500 kS/s aggregate shared by the rig's AI (accelerometer) channels.
    """
    if experiment not in EXPERIMENTS:
        raise ParameterError(
            f"unknown experiment {experiment!r}",
            hint=f"experiments are {sorted(EXPERIMENTS)} and 'campaign'",
        )
    if kwargs:
        # the experiment's own check: a simulation option or an unknown name
        _check_params(experiment, kwargs)
        raise ParameterError(
            f"run_experiment takes the parameters of {experiment!r} in params, not as "
            f"keywords: {sorted(kwargs)}",
            hint=f"pass params={{{', '.join(f'{k!r}: ...' for k in sorted(kwargs))}}}")
    return EXPERIMENTS[experiment](rig, system, options, seed=seed, **dict(params or {}))


_SPEC_KEYS = ("experiment", "system", "params", "seed", "rig")


def run_experiments(specs: Sequence[Mapping], rig=None, options: SimOptions | None = None, *,
                    threads: int | None = None, stop_on_stall: bool = False,
                    check_every_s: float = 0.05) -> list[SimulatedRun]:
    """Run many experiments, their physics simulated together (:func:`simulate_batch`).

    Each run is what :func:`run_experiment` gives for its spec, byte for byte once
    written; the open-loop experiments (all but ``step_response``, whose controller
    reads the encoder between chunks) are integrated in one parallel batch, after the
    firmware of each has built its pulses.

    Parameters
    ----------
    specs : sequence of mapping
        One per run: ``"experiment"`` (required, one of :data:`EXPERIMENTS`),
        ``"system"`` (``"motor"`` by default), ``"params"`` (the experiment's
        parameters), ``"seed"`` (the noise seed, None by default) and ``"rig"`` (this
        run's rig, default ``rig``).
    rig : Rig, str, os.PathLike or None
        The rig of the runs whose spec names none (:func:`run_experiment`).
    options : SimOptions, optional
        How every run is simulated (:class:`SimOptions`); its ``progress`` is called
        with the fraction of the runs finished.
    threads : int, optional
        Threads integrating the runs side by side (:func:`simulate_batch`); None: one
        per core.
    stop_on_stall : bool
        End an open-loop run at the first check after it lost synchronism (e.g. a
        ``max_velocity`` ramp, whose answer is the stall, or a calibration's trials):
        its recording and truth then end there (``stall_time`` is unchanged), while its
        ``params`` still describe the whole run. Off by default: the runs are then
        ``run_experiment``'s. The first slip is not always the answer
        (:func:`simulate_batch`): a ``max_acceleration`` jump can lock in again, and
        the drive's ``max_velocity`` approach slips at its low-speed resonance.
    check_every_s : float
        How often the stop is checked (simulated time); a stopped run ends at most
        this long after its slip. [s]

    Returns
    -------
    list of SimulatedRun
        In the order of ``specs``. Without ``stop_on_stall``, each is byte for byte
        the run :func:`run_experiment` gives for its spec.

    Raises
    ------
    ParameterError
        A spec that is not a mapping, lacks ``"experiment"`` or has an unknown key
        (the message names the spec), or anything :func:`run_experiment` refuses for
        it (the message names the spec).
    """
    options = _options(options)
    if isinstance(specs, Mapping) or isinstance(specs, str | bytes) \
            or not hasattr(specs, "__len__"):
        raise ParameterError("specs must be a sequence of mappings, one per run",
                             hint='e.g. [{"experiment": "single_step", "seed": 1}]')
    quiet = options.replace(progress=None)
    results: list = []
    token = _DEFERRED.set([])
    try:
        for i, spec in enumerate(specs):
            if not isinstance(spec, Mapping):
                raise ParameterError(f"spec {i} is a {type(spec).__name__}, not a mapping",
                                     hint='give e.g. {"experiment": "single_step"}')
            unknown = sorted(set(spec) - set(_SPEC_KEYS))
            if unknown or "experiment" not in spec:
                what = f"unknown key(s) {unknown}" if unknown else "no 'experiment'"
                raise ParameterError(f"spec {i} has {what}",
                                     hint=f"a spec's keys are {list(_SPEC_KEYS)}")
            try:
                results.append(run_experiment(
                    spec["experiment"], spec.get("rig", rig), spec.get("system", "motor"),
                    spec.get("params"), quiet, seed=spec.get("seed")))
            except ParameterError as exc:
                raise ParameterError(f"spec {i}: {exc.message}", path=exc.path,
                                     hint=exc.hint) from None
        pending = _DEFERRED.get()
    finally:
        _DEFERRED.reset(token)
    # one batch per (output rate, chopper): simulate_batch takes one of each
    groups: dict = {}
    for job in pending:
        groups.setdefault((job.st.fs_out, job.st.options.chopper), []).append(job)
    done = {}
    for (fs_out, chopper), jobs in groups.items():
        trajs = simulate_batch(
            [j.st.drive for j in jobs],
            [StepSchedule(times=j.pulses.times, directions=j.pulses.directions.astype(np.int64))
             for j in jobs],
            [j.t_end for j in jobs], fs_out=fs_out, chopper=chopper, threads=threads,
            stop_on_stall=stop_on_stall, check_every_s=check_every_s)
        done.update({id(j): t for j, t in zip(jobs, trajs, strict=True)})
    out = []
    for i, res in enumerate(results):
        if isinstance(res, _Pending):
            traj = done[id(res)]
            t_end = traj.t_end if traj.stopped_early else res.t_end
            res = _finish(res.st, res.experiment, res.params, res.pulses,
                          _truth_of(traj, res.st.system), traj.stall_time, t_end, **res.kw)
        out.append(res)
        if options.progress is not None:
            options.progress((i + 1) / len(results))
    return out


# --------------------------------------------------------------------------- max jump
@dataclass(frozen=True)
class MaxJump:
    """Largest one-step velocity jump the rotor survives from an initial velocity.

    Attributes
    ----------
    initial_velocity_rad_s : float
        [rad/s]
    survived_rad_s : float or None
        Largest target that survived (``initial`` itself if none above it did; None if
        the rotor cannot even hold the initial velocity). [rad/s]
    stalled_rad_s : float or None
        Smallest target found to stall (None: none up to the search limit). [rad/s]
    runs : int
        Simulations used.
    """

    initial_velocity_rad_s: float
    survived_rad_s: float | None
    stalled_rad_s: float | None
    runs: int

    @property
    def max_jump_rad_s(self) -> float | None:
        """``survived - initial``: the thesis's "difference" (rad/s per step). [rad/s]"""
        if self.survived_rad_s is None:
            return None
        return self.survived_rad_s - self.initial_velocity_rad_s


def holds_target(t, commanded_angle, motor_angle, window_s: float,
                 step_angle_rad: float) -> bool:
    """Whether the rotor stays in synchronism with the pulses over the last ``window_s``.

    Parameters
    ----------
    t, commanded_angle, motor_angle : array_like
        Sample times [s], the angle the pulses command [rad] and the rotor's true angle
        [rad] (a trajectory's or a :class:`SimulatedRun`'s truth).
    window_s : float
        Length of the end window judged. [s]
    step_angle_rad : float
        One full step. [rad]

    Returns
    -------
    bool
        True when no sample of the window has the lag ``commanded - rotor`` a pole
        pitch (4 full steps, one electrical cycle) or more from the rotor's pole at the
        window's start, ``4 round(lag_0 / 4)`` with ``lag_0`` the mean lag over the 20 ms
        before it. A rotor in step lags its excitation by under two full steps plus up
        to one between a pulse and the excitation; one slip moves the lag by four. Every
        sample counts, so the verdict does not depend on where the window ends (two end
        samples compared within two steps misjudged in-step rotors whose lag swings by
        2-3 steps, and rotors that slipped and locked in again).
    """
    t = np.asarray(t)
    k = int(np.searchsorted(t, t[-1] - window_s))
    if k >= t.size - 1:
        raise ParameterError(f"window_s = {window_s} s holds fewer than two samples")
    lag = (np.asarray(commanded_angle, dtype=np.float64)
           - np.asarray(motor_angle, dtype=np.float64)) / step_angle_rad
    pre = (t >= t[k] - 0.02) & (t <= t[k])
    pole = SLIP_STEPS * round(float(np.mean(lag[pre])) / SLIP_STEPS)
    # (1e-9: the rounding of a lag of exactly one pole pitch)
    return bool(np.all(np.abs(lag[k:] - pole) < SLIP_STEPS - 1e-9))


def max_jump(rig=None, system: str = "motor", initial_velocity_rad_s: float = 0.0,
             options: SimOptions | None = None, *, tolerance_rad_s: float = 0.5,
             limit_rad_s: float = 150.0, **params) -> MaxJump:
    """The largest jump from ``initial_velocity_rad_s`` that does not stall, by bisection.

    Parameters
    ----------
    rig, system
        As for :func:`run_experiment`.
    initial_velocity_rad_s : float
        Velocity the jump starts from. [rad/s]
    options : SimOptions, optional
        Its ``chopper``, ``timing`` and ``drive_overrides`` apply to every trial. Each
        trial is judged on the true rotor angle of a noise-free physics run, so the
        sensor fields (``noise``, ``sensor``, ``include_truth``) do not enter and
        ``progress`` is not called.
    tolerance_rad_s : float
        Bisection stops when the bracket is this narrow. [rad/s]
    limit_rad_s : float
        Highest target tried. [rad/s]
    **params
        Other :func:`max_acceleration` parameters: ``approach_rate_rad_s2`` [rad/s^2],
        ``hold_initial_s`` [s], ``hold_target_s`` [s], ``daq_rate_hz`` [Hz].

    Returns
    -------
    MaxJump
        The bracket found and the number of simulations it took.

    Raises
    ------
    ParameterError
        A non-positive ``tolerance_rad_s``, a :func:`max_acceleration` parameter out of
        range, ``target_velocity_rad_s`` (what the search finds), a simulation option
        as a keyword, or a bad ``rig``, ``system`` or ``options``.

    Notes
    -----
    The thesis found it "through several trial and error experiments" (section 4.2.2),
    judging whether the motor went on at the new velocity. Here each trial is a
    noise-free :func:`max_acceleration` physics run judged by :func:`holds_target`
    over the whole target hold: no pole slip from the jump on. A jump that slips a pole
    pitch in its transient and then locks in at the target has lost four steps of
    position and does not count as survived (the thesis, reading the velocity only,
    would have counted it). Survival is not
    monotone in the target: a target whose step rate meets a rotor mode can fail below
    larger ones that survive (the thesis's own 4 rad/s exception, Table 5-2; the
    simulated motor's band at 7-7.5 rad/s). The coarse search (8 rad/s steps) therefore
    looks one and two steps past a failure before it brackets; the bisection between the
    last survived and the first failed target then assumes monotony, and the result is
    the edge of the first failing region wider than two coarse steps.
    """
    if "target_velocity_rad_s" in params:
        raise ParameterError(
            "max_jump searches the target velocity: target_velocity_rad_s is not its "
            "parameter",
            hint="give the search's ceiling as limit_rad_s, or run max_acceleration "
                 "for one target")
    p = _check_params("max_acceleration",
                      {**params, "initial_velocity_rad_s": initial_velocity_rad_s},
                      caller="max_jump", extra=("limit_rad_s", "tolerance_rad_s"),
                      omit=("target_velocity_rad_s",))
    _need_positive(p, "approach_rate_rad_s2", "hold_target_s")
    _need_positive(p, "initial_velocity_rad_s", "hold_initial_s", allow_zero=True)
    if not tolerance_rad_s > 0:
        raise ParameterError(f"tolerance_rad_s must be > 0, got {tolerance_rad_s!r}")
    base = _options(options)
    trial = SimOptions(noise=False, chopper=base.chopper, timing=base.timing,
                       drive_overrides=base.drive_overrides)
    st = _setup(rig, system, p, trial, None)
    v0 = p["initial_velocity_rad_s"]
    runs = 0

    def survives(v1: float) -> bool:
        nonlocal runs
        runs += 1
        pulses, _ = _jump_program(st, {**p, "target_velocity_rad_s": v1})
        traj = _simulate(st, pulses, pulses.t_end, progress=None)
        return holds_target(traj.t, traj.commanded_angle, traj.motor_angle,
                            p["hold_target_s"], st.drive.step_angle_rad)

    search = jump_search(v0, limit_rad_s=limit_rad_s, tolerance_rad_s=tolerance_rad_s)
    try:
        target = next(search)
        while True:
            target = search.send(survives(target))
    except StopIteration as done:
        lo, hi = done.value
    return MaxJump(v0, lo, hi, runs)


def jump_search(initial_velocity_rad_s: float, *, limit_rad_s: float = 150.0,
                tolerance_rad_s: float = 0.5, coarse_step_rad_s: float = 8.0):
    """Generator: the max-jump search of :func:`max_jump`, apart from how a trial runs.

    It yields each target velocity to try and is sent back whether the rotor held it;
    callers that batch their trials (the twin's calibration) drive it as
    :func:`max_jump` does with one simulation per trial.

    Parameters
    ----------
    initial_velocity_rad_s : float
        Velocity the jump starts from. [rad/s]
    limit_rad_s : float
        Highest target tried. [rad/s]
    tolerance_rad_s : float
        Bisection stops when the bracket is this narrow. [rad/s]
    coarse_step_rad_s : float
        Step of the coarse search up from the initial velocity. [rad/s]

    Returns
    -------
    (float or None, float or None)
        On ``StopIteration``: the largest target held and the smallest that failed
        above it [rad/s]. ``(None, v0)``: the initial velocity itself was not held;
        ``(lo, None)``: every target up to ``limit_rad_s`` held.

    Notes
    -----
    Survival is not monotone in the target (a step rate at a rotor mode fails below
    larger targets that survive), so after a failure the coarse search looks one and
    two steps on before it brackets; the bisection then assumes monotony (the
    :func:`max_jump` Notes).
    """
    v0 = initial_velocity_rad_s
    if v0 > 0 and not (yield v0):  # the approach and hold alone already stall
        return None, v0
    lo, hi, step = v0, None, coarse_step_rad_s
    v = v0 + step
    while v <= limit_rad_s:  # bracket: coarse steps up
        if (yield v):
            lo = v
            v += step
            continue
        # a low-speed resonance band (a step rate at the rotor's natural frequency) can
        # fail a target below larger ones that survive: look one and two coarse steps on
        ahead = None
        for u in (v + step, v + 2 * step):
            if u > limit_rad_s:
                break
            if (yield u):
                ahead = u
                break
        if ahead is None:
            hi = v
            break
        lo = ahead
        v = ahead + step
    if hi is None:
        return lo, None
    while hi - lo > tolerance_rad_s:
        mid = 0.5 * (lo + hi)
        if (yield mid):
            lo = mid
        else:
            hi = mid
    return lo, hi


