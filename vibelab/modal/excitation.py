"""A stepper drive's excitation lines: the shaft orders, the step rate and its harmonics.

The stepper-specific part of the spectra, above the generic spectral layer (it knows
steps per revolution and microsteps): :func:`excitation_lines` at one shaft speed and
:func:`drive_lines` at the speeds an encoder shows held, folded to Nyquist. Both give a
:class:`vibelab.spectral.ExcitationLines`, which :class:`vibelab.spectral.PeakCriteria`
(``exclude=``) leaves out of the peak search.
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import channel_input, check_fs, check_signal
from ..errors import ParameterError
from ..mechanics.stepper import STEPS_PER_ELECTRICAL_CYCLE
from ..spectral import ExcitationLines

__all__ = ["excitation_lines", "drive_lines"]


def excitation_lines(shaft_speed, *, steps_per_rev=200, microsteps=1, n_orders=10,
                     n_step_harmonics=3, electrical=True, fmax=None) -> ExcitationLines:
    """Known drive excitation lines at a shaft speed, to leave out of automatic mode picking.

    Parameters
    ----------
    shaft_speed : float
        Shaft speed (sign ignored). [rad/s]
    steps_per_rev : int
        Full steps per revolution (200 for a 1.8 deg hybrid stepper).
    microsteps : int
        Microsteps per full step of the driver (1 = full stepping).
    n_orders : int
        Shaft orders 1x .. n_orders x.
    n_step_harmonics : int
        Harmonics of the full-step rate (1 = the full-step rate only).
    electrical : bool
        Include the electrical (phase-current) frequency ``steps_per_rev / 4`` x rev/s.
    fmax : float, optional
        Drop lines above this. [Hz]

    Returns
    -------
    ExcitationLines

    Notes
    -----
    With shaft speed ``n = |omega| / (2 pi)`` [rev/s]: shaft orders ``k n``; the
    full-step rate ``f_step = steps_per_rev n`` (thesis section 2: the rotor advances
    one tooth pitch / 4 per full step) and its harmonics; the electrical frequency
    ``N_r n = f_step / 4`` (one current cycle per rotor tooth, four full steps);
    the microstep rate ``microsteps f_step``, where the driver's current staircase
    repeats. Lines that fall on the same frequency keep the first label in this order.

    References
    ----------
    .. [1] P. Acarnley, *Stepping Motors: A Guide to Theory and Practice*, 4th ed., IET
       2002, ch. 3 (step rate, resonance and its harmonics).
    .. [2] J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a
       Stepper Motor with Feedback*, MSc thesis, University of Guelph, 2014, Table 4-3.
    """
    speed = float(shaft_speed)
    if not math.isfinite(speed):
        raise ParameterError(f"shaft_speed must be finite, got {shaft_speed!r}")
    if int(steps_per_rev) != steps_per_rev or steps_per_rev <= 0:
        raise ParameterError(f"steps_per_rev must be a positive integer, got {steps_per_rev!r}")
    if int(microsteps) != microsteps or microsteps < 1:
        raise ParameterError(f"microsteps must be an integer >= 1, got {microsteps!r}")
    rev_s = abs(speed) / (2.0 * math.pi)
    f_step = steps_per_rev * rev_s
    lines: list[tuple[float, str, str]] = []
    for k in range(1, int(n_orders) + 1):
        lines.append((k * rev_s, f"{k}x", "order"))
    if electrical:
        lines.append((f_step / STEPS_PER_ELECTRICAL_CYCLE, "electrical", "electrical"))
    for k in range(1, int(n_step_harmonics) + 1):
        lines.append((k * f_step, "full-step" if k == 1 else f"full-step x{k}", "step"))
    if microsteps > 1:
        lines.append((microsteps * f_step, "microstep", "microstep"))
    out: list[tuple[float, str, str]] = []
    for f, lab, kind in lines:
        if f <= 0 or (fmax is not None and f > fmax):
            continue
        if any(abs(f - g) <= 1e-9 * max(f, 1.0) for g, _, _ in out):
            continue
        out.append((f, lab, kind))
    out.sort(key=lambda t: t[0])
    return ExcitationLines(
        np.array([o[0] for o in out]), tuple(o[1] for o in out), tuple(o[2] for o in out),
        speed,
        {"steps_per_rev": int(steps_per_rev), "microsteps": int(microsteps),
         "n_orders": int(n_orders), "n_step_harmonics": int(n_step_harmonics),
         "electrical": bool(electrical), "fmax": fmax},
    )



def drive_lines(angle, fs: float | str | None = None, *, steps_per_rev: int = 200,
                microsteps: int = 1, min_hold_s: float = 0.3, tolerance: float = 0.005):
    """The stepper's excitation lines at the speeds an encoder shows held, folded to Nyquist.

    Parameters
    ----------
    angle : Recording or array_like, shape (n,)
        Shaft angle from the encoder, on the clock of the vibration channel [rad], or
        a :class:`~vibelab.recording.Recording` holding it.
    fs : float or str, optional
        Sample rate of an array (required) [Hz]; with a Recording, the angle channel's
        name.
    steps_per_rev : int
        Full steps per revolution of the motor (the rig's ``steps_per_rev``). [1]
    microsteps : int
        Microsteps per full step of the driver. [1]
    min_hold_s : float
        Shortest time a speed must be held to make lines. [s]
    tolerance : float
        Relative speed change within which a speed counts as held. [1]

    Returns
    -------
    vibelab.spectral.ExcitationLines or None
        The lines of :func:`excitation_lines` (shaft orders, the
        electrical frequency, the full-step rate and its harmonics) at every held
        speed, each labelled with the speed, and those above the Nyquist frequency
        at their alias ``|f - m fs|`` (labelled "aliased from"); None when no speed
        is held (a pure ramp) or the record is too short.

    Notes
    -----
    The speed is the angle's change over 50 ms blocks; consecutive blocks within
    ``tolerance`` of the first one's speed make a hold. A line the sampling folds
    (the full-step harmonics of a 200-step motor at 60 rad/s: 1910, 3820, 5730 Hz at
    5 kHz) shows up at ``|f - round(f / fs) fs|``.

    References
    ----------
    .. [1] P. Acarnley, *Stepping Motors: A Guide to Theory and Practice*, 4th ed., IET
       2002, ch. 3 (step rate and its harmonics).
    """
    angle, fs, _, _ = channel_input(angle, fs, name="angle")
    th = check_signal(angle, "angle")
    fs = check_fs(fs)
    blk = max(2, int(round(0.05 * fs)))
    nb = th.size // blk
    if nb < 4:
        return None
    ends = th[np.arange(nb + 1) * blk if nb * blk < th.size else
              np.append(np.arange(nb) * blk, th.size - 1)]
    speed = np.diff(ends) * fs / blk
    holds, i = [], 0
    while i < nb:
        j = i + 1
        ref = speed[i]
        while j < nb and abs(speed[j] - ref) <= tolerance * max(abs(ref), 1e-12):
            j += 1
        if (j - i) * blk / fs >= min_hold_s and abs(ref) > 0:
            holds.append(float(np.mean(speed[i:j])))
        i = j
    if not holds:
        return None
    nyq = fs / 2
    freqs, labels, kinds = [], [], []
    for v in holds:
        lines = excitation_lines(v, steps_per_rev=steps_per_rev, microsteps=microsteps)
        for f, lab, kind in zip(lines.frequencies, lines.labels, lines.kinds, strict=True):
            g = abs(f - round(f / fs) * fs)
            if g <= 0 or g >= nyq:
                continue
            alias = "" if f < nyq else f", aliased from {f:.5g} Hz"
            freqs.append(g)
            labels.append(f"{lab} ({abs(v):.4g} rad/s{alias})")
            kinds.append(kind)
    order = np.argsort(freqs)
    return ExcitationLines(np.array(freqs)[order], tuple(labels[k] for k in order),
                              tuple(kinds[k] for k in order), holds[0],
                              {"held_speeds_rad_s": holds, "steps_per_rev": int(steps_per_rev),
                               "microsteps": int(microsteps), "fs": fs})
