"""Firmware of the bench: step timing (FFC), pre-processing filter (PPF, MIPPF), P/PD controllers.

Everything here is pure: it turns what the firmware is asked (a velocity profile, a
control signal, an encoder reading) into STEP/DIR pulse times, with the timing
imperfections of the ATmega that generated them. No physics is integrated here; the
closed loop that couples a controller to the simulated motor is
:mod:`vibelab.drive.closed_loop` (compiled in one call; used by
:func:`vibelab.drive.experiments.step_response` and :mod:`vibelab.twin.verify`).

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

The firmware is three modules: :mod:`~vibelab.drive.firmware.ffc` (timing, pulse trains,
FFC programs), :mod:`~vibelab.drive.firmware.ppf` (PPF, MIPPF and their runner) and
:mod:`~vibelab.drive.firmware.controller` (the FBC); every name is importable from
:mod:`vibelab.drive.firmware` as well.
"""

from . import controller as controller
from . import ffc as ffc
from . import ppf as ppf
from .controller import DEFAULT_CONTROLLER, ControllerConfig, ControllerState, controller_update
from .ffc import _MAX_PULSE_INTERVAL_S as _MAX_PULSE_INTERVAL_S
from .ffc import (
    FfcProgram,
    FirmwareTiming,
    PulseTrain,
    achieved_velocity,
    concatenate_trains,
    ffc_constant_velocity,
    ffc_jump,
    ffc_ramp,
    ffc_steps,
    pulse_angle,
    ramp_pulse_times,
    realise_intervals,
)
from .ffc import _finite as _finite
from .ffc import _positive as _positive
from .ffc import _set_point as _set_point
from .ffc import _whole as _whole
from .ppf import (
    RAMP_PERIOD_S,
    U_MAX,
    PpfConfig,
    PpfRunner,
    PpfState,
    mippf_signal,
    ppf_pulse_frequency,
    ppf_pulses,
    ppf_ramp_update,
    ppf_velocity,
    run_ppf,
)
from .ppf import _compilable as _compilable
from .ppf import _ppf_constants as _ppf_constants
from .ppf import _run_ppf_python as _run_ppf_python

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
    "DEFAULT_CONTROLLER",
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
