"""Which predicted mode of a rig a measured frequency or resonant velocity is.

:func:`classify_frequency` and :func:`classify_velocity` against
:func:`vibelab.modal.predict.drive_modes`.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["KINDS", "classify_frequency", "classify_velocity"]


#: Classes a measured mode is put in (``"unclassified"`` when there is no prediction).
KINDS = ("motor_resonance", "lateral_critical_speed", "lateral", "axial", "torsional",
         "structural", "unclassified")


# --------------------------------------------------------------------------- classification
def _near(value, targets):
    """Smallest relative distance of value to any finite positive target (inf if none)."""
    t = np.asarray([v for v in np.ravel(targets) if v is not None and np.isfinite(v) and v > 0])
    if t.size == 0:
        return math.inf
    return float(np.min(np.abs(value - t) / t))


def _in_range(value, values):
    """0 inside the span of the finite ``values``, else relative distance to its nearer end."""
    v = np.asarray([u for u in np.ravel(values) if np.isfinite(u) and u > 0])
    if v.size == 0:
        return math.inf
    lo, hi = float(v.min()), float(v.max())
    if lo <= value <= hi:
        return 0.0
    return min(abs(value - lo) / lo, abs(value - hi) / hi)


def classify_frequency(frequency_hz: float, predicted, tolerance: float = 0.1) -> str:
    """Which predicted mode a measured natural frequency is.

    Parameters
    ----------
    frequency_hz : float
        Measured mode frequency. [Hz]
    predicted : vibelab.modal.predict.DriveModes or None
        :func:`vibelab.modal.predict.drive_modes` of the rig; None gives "unclassified".
    tolerance : float
        Relative distance accepted (the theory's inputs -- root diameter, fixity,
        carriage mass -- are rarely known better than 10 %). [1]

    Returns
    -------
    str
        ``"motor_resonance"`` (the rotor on the stepper's stiffness), ``"lateral"``
        (a bending mode of the screw), ``"axial"`` / ``"torsional"`` (within the
        range the predictions span over the nut positions), else ``"structural"``.
        The closest match wins.
    """
    if predicted is None:
        return "unclassified"
    f = float(frequency_hz)
    cands = {
        "motor_resonance": _near(f, [predicted.motor_natural_frequency_hz]),
        "lateral": _near(f, predicted.lateral_frequencies_hz),
        "axial": _in_range(f, predicted.axial_frequencies_hz),
        "torsional": _in_range(f, predicted.torsional_frequencies_hz[:, 1:]),
    }
    kind, dist = min(cands.items(), key=lambda kv: kv[1])
    return kind if dist <= tolerance else "structural"


def classify_velocity(velocity_rad_s: float, frequency_hz: float | None, predicted,
                      tolerance: float = 0.1) -> str:
    """Which predicted mode a resonance met at a shaft speed in a run-up is.

    Parameters
    ----------
    velocity_rad_s : float
        Shaft speed of the resonance. [rad/s]
    frequency_hz : float or None
        Vibration frequency there (dominant order x speed / 2 pi), if known. [Hz]
    predicted : DriveModes or None
        None gives "unclassified".
    tolerance : float
        Relative distance accepted. [1]

    Returns
    -------
    str
        ``"lateral_critical_speed"`` when the speed is a whirl speed of the screw
        (1x unbalance at a bending mode); ``"motor_resonance"`` when the full-step rate
        (steps/rev x rev/s) or a sub-harmonic of it meets the rotor's natural
        frequency (the predicted velocities of
        :func:`vibelab.mechanics.stepper.motor_resonant_velocities`); otherwise
        :func:`classify_frequency` of ``frequency_hz`` (``"lateral"``, ``"axial"``,
        ``"torsional"`` when the vibration frequency matches), else ``"structural"``.

    Notes
    -----
    Axial and torsional modes are not matched by the full-step rate alone: their
    predictions span a factor of three over the nut positions, so almost any speed in
    the operating range would match; they need the measured vibration frequency.
    """
    if predicted is None:
        return "unclassified"
    v = abs(float(velocity_rad_s))
    cands = {
        "lateral_critical_speed": _near(v, predicted.critical_speeds_rad_s),
        "motor_resonance": _near(v, predicted.motor_resonant_velocities_rad_s),
    }
    kind, dist = min(cands.items(), key=lambda kv: kv[1])
    if dist <= tolerance:
        return kind
    if frequency_hz is not None:
        return classify_frequency(frequency_hz, predicted, tolerance)
    return "structural"
