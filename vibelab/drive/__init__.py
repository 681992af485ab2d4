"""The rig in software: stepper, chopper driver, ball screw (physics), firmware, sensors.

Physics: :mod:`vibelab.drive.stepper`, :mod:`vibelab.drive.driver`,
:mod:`vibelab.drive.ballscrew`, composed and integrated in :mod:`vibelab.drive.rig`
(``DriveParams``, ``StepSchedule``, ``DriveState``, ``Trajectory``, ``simulate``). The
thesis's procedures on it: :mod:`vibelab.drive.experiments` (each run made as
:class:`SimOptions` say); its whole programme as a campaign folder:
:func:`campaign` (:mod:`vibelab.drive.programme`).
"""

from . import experiments as experiments
from . import firmware as firmware
from . import programme as programme
from . import sensors as sensors
from .experiments import (
    EXPERIMENT_PARAMS,
    EXPERIMENTS,
    SimOptions,
    SimulatedRun,
    max_jump,
    run_experiment,
    run_experiments,
)
from .firmware import ControllerConfig, FfcProgram, FirmwareTiming, PpfConfig, PulseTrain
from .programme import campaign
from .rig import (
    DEFAULT_DT_S,
    DriveParams,
    DriverParams,
    DriveState,
    MotorParams,
    ScrewParams,
    StepSchedule,
    StructureParams,
    Trajectory,
    WhirlParams,
    kernel_cached,
    simulate,
    simulate_batch,
)
from .sensors import SensorModel

__all__ = [
    "DEFAULT_DT_S",
    "DriveParams",
    "MotorParams",
    "DriverParams",
    "ScrewParams",
    "WhirlParams",
    "StructureParams",
    "DriveState",
    "StepSchedule",
    "Trajectory",
    "simulate",
    "simulate_batch",
    "kernel_cached",
    "EXPERIMENT_PARAMS",
    "EXPERIMENTS",
    "SimOptions",
    "SimulatedRun",
    "max_jump",
    "run_experiment",
    "run_experiments",
    "campaign",
    "ControllerConfig",
    "FfcProgram",
    "FirmwareTiming",
    "PpfConfig",
    "PulseTrain",
    "SensorModel",
]
