"""Identification meets simulation: a proposed PPF checked on the rig's simulated twin.

:mod:`vibelab.twin.verify` runs the motions the firmware will really see (reversals,
a start from rest, a closed-loop move) through the firmware model with a proposed
:class:`~vibelab.identify.PpfConfig` on the rig's simulator, judges each by the rotor's
true angle against the commanded steps, adjusts the configuration until every motion
holds with a margin, and finds how far each parameter can be pushed before one fails.
"""

from . import verify as verify
from .verify import (
    Motion,
    MotionRun,
    MotionVerdict,
    PpfCheck,
    Twin,
    check_config,
    controller_config,
    dead_zone_check,
    dwell_floor,
    judge_motion,
    low_speed_bands,
    motion_suite,
    ppf_limits,
    run_motions,
    verify_ppf,
)

__all__ = [
    "verify",
    "Motion",
    "MotionRun",
    "MotionVerdict",
    "PpfCheck",
    "Twin",
    "check_config",
    "controller_config",
    "dead_zone_check",
    "judge_motion",
    "low_speed_bands",
    "dwell_floor",
    "motion_suite",
    "ppf_limits",
    "run_motions",
    "verify_ppf",
]
