"""The rig in software: stepper, chopper driver, ball screw (physics), firmware, sensors.

Physics: :mod:`vibelab.drive.stepper`, :mod:`vibelab.drive.driver`,
:mod:`vibelab.drive.ballscrew`, composed and integrated in :mod:`vibelab.drive.rig`
(``DriveParams``, ``StepSchedule``, ``DriveState``, ``Trajectory``, ``simulate``).
"""

from .rig import DEFAULT_DT_S, DriveParams, DriveState, StepSchedule, Trajectory, simulate

__all__ = [
    "DEFAULT_DT_S",
    "DriveParams",
    "DriveState",
    "StepSchedule",
    "Trajectory",
    "simulate",
]
