"""Resonant velocities and avoid bands from a vibration sweep (via :mod:`vibelab.modal.estimate`).

References
----------
J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014: section 6.1 (the motor's
resonance at an operating velocity of 13 rad/s, the critical velocity at 74 rad/s).
"""

from __future__ import annotations

from collections.abc import Mapping

from ..experiments import register
from ._base import RunAnalysis, RunResult, pick_recording

__all__ = ["VibrationSweepResult", "vibration_sweep"]


class VibrationSweepResult(RunResult, experiment="vibration_sweep"):
    """What a ``vibration_sweep`` run gives (:func:`vibration_sweep`).

    Attributes
    ----------
    resonant_velocities_rad_s : list of float
        Velocities whose vibration stands out. [rad/s]
    avoid_bands_rad_s : list of [float, float]
        Velocity bands to avoid. [rad/s]
    modes : list of dict
        ``frequency_hz`` [Hz] and ``damping_ratio`` [1] of each mode found.
    """

    resonant_velocities_rad_s: list | None = None
    avoid_bands_rad_s: list | None = None
    modes: list | None = None


@register("vibration_sweep", role="analyse")
def vibration_sweep(recordings, *, system: str, params: Mapping, rig=None, threshold_db=6.0,
                    path=None) -> RunAnalysis:
    """Resonant velocities and the bands to avoid, from a stepped sweep.

    Parameters
    ----------
    recordings : Recording or dict of Recording
        One or more ``accel_*`` channels [m/s^2], ``motor_angle`` [rad] and
        ``command_velocity`` [rad/s] (its plateaus).
    system : str
    params : mapping
        Not needed.
    rig : Rig, optional
        Classifies the resonances against the predicted modes (a rig with a screw).
    threshold_db : float
        Level over the baseline that makes a band. [dB]
    path : str or os.PathLike, optional
        The run's file, named in the errors.

    Returns
    -------
    RunAnalysis
        ``result``: ``resonant_velocities_rad_s``, ``avoid_bands_rad_s`` (motor shaft
        velocities), ``modes`` (frequency, damping of each mode found).

    Notes
    -----
    :func:`vibelab.modal.estimate.analyse_run` does the work: plateau by plateau for a
    stepped sweep, the RMS acceleration level against velocity over a running-median
    baseline; a band is where the level exceeds the baseline by ``threshold_db``.
    """
    from ..modal.estimate import ResonanceCriteria
    from ..modal.estimate import analyse_run as modal_run

    rec = None
    recs = [recordings] if not isinstance(recordings, Mapping) else list(recordings.values())
    for r in recs:
        if any(c.startswith("accel_") for c in r.channels) and "motor_angle" in r.channels:
            rec = r
            break
    if rec is None:
        rec = pick_recording(recordings, ("motor_angle", "accel_bearing_y"), path)
    out = modal_run(rec, rig, ResonanceCriteria(threshold_db=threshold_db),
                    angle_channel="motor_angle")
    d = out.to_dict()
    res = {"resonant_velocities_rad_s": d["resonant_velocities_rad_s"],
           "avoid_bands_rad_s": d["avoid_bands_rad_s"],
           "modes": [{"frequency_hz": m.get("frequency_hz"),
                      "damping_ratio": m.get("damping_ratio")} for m in d["modes"]]}
    warnings = [] if out.note is None else [out.note]
    ev = {"threshold_db": threshold_db, "method": "vibelab.modal.estimate.analyse_run",
          "parameters": {k: v for k, v in dict(out.parameters).items()
                         if isinstance(v, (int, float, str, bool))}}

    def plot(ax):
        if out.runup is not None:
            out.runup.plot(ax=ax)
        else:
            ax.text(0.5, 0.5, out.note or "no run-up result", ha="center",
                    transform=ax.transAxes)
        for lo, hi in d["avoid_bands_rad_s"]:
            ax.axvspan(lo, hi, color="r", alpha=0.1)
        ax.set_xlabel("velocity [rad/s]")

    return RunAnalysis("vibration_sweep", system, res, ev, tuple(warnings),
                       None if path is None else str(path), plot)
