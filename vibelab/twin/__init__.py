"""Identification meets simulation: a proposed PPF checked on the rig's simulated twin.

:mod:`vibelab.twin.verify` runs the motions the firmware will really see (reversals,
a start from rest, a closed-loop move) through the firmware model with a proposed
:class:`~vibelab.identify.PpfConfig` on the rig's simulator, judges each by the rotor's
true angle against the commanded steps, adjusts the configuration until every motion
holds with a margin, and finds how far each parameter can be pushed before one fails.
:mod:`vibelab.twin.calibrate` fits the rig's unknowns (damping, detent, effective current,
inertias) so that the twin reproduces what a campaign (or the thesis) measured.
"""

from . import calibrate as calibrate
from . import verify as verify
from .calibrate import Calibration, Target, campaign_targets, simulate_targets, thesis_targets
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
    "calibrate",
    "Calibration",
    "Target",
    "campaign_targets",
    "simulate_targets",
    "thesis_targets",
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
