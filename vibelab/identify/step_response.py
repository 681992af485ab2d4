"""Step-response metrics of a position move, and the controller tables of thesis 5.3.

:func:`step_metrics` is the pure function on arrays: time to peak, rise time
(10-90 %), settling time (2 % band, configurable), overshoot, steady-state value and a
stability verdict, for moves in either direction and from any starting value, with the
crossings interpolated between samples. It also gives the thesis's saturation-corrected
overshoot (section 4.2.3): the displacement made while the controller was saturated
at maximum velocity is taken out of the move the overshoot is relative to.
:func:`step_response_run` applies it to a simulated or recorded ``step_response`` run;
:func:`controller_table` lays runs out as thesis Tables 5-6 to 5-9 and
:func:`best_controller` picks the gains by a stated criterion.

Every metric is relative to the *move* ``y_ss - y_0``: an overshoot is
``(y_peak - y_ss) / (y_ss - y_0)``. (python-control 0.10.2's ``step_info`` divides by
``y_ss`` instead, which is the move only when the response starts at zero: for a
``zeta = 0.4`` move from 1 to 3 it reports 16.9 % where the response overshoots its move
by 25.4 %.)

References
----------
J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014: section 4.2.3 (metrics, the
saturation correction, stability), Tables 5-6 to 5-9.
K. Ogata, *Modern Control Engineering*, 5th ed., Prentice Hall, 2010, section 5-3
(definitions of rise, peak and settling time and maximum overshoot).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..experiments import register
from ._base import (
    RunAnalysis,
    RunResult,
    check_length,
    counts_per_rev,
    json_safe,
    number_param,
    pick_recording,
    step_angle,
)

__all__ = ["StepResponseResult",
           "StepMetrics", "step_metrics", "step_response_run", "controller_table",
           "best_controller"]


@dataclass(frozen=True)
class StepMetrics:
    """Metrics of one step response (all times from the step). [s]

    Attributes
    ----------
    peak_time_s : float or None
        Time of the first maximum beyond the final value (None: no overshoot).
    rise_time_s : float or None
        From 10 % to 90 % of the move (configurable); None if not reached.
    settling_time_s : float or None
        Last exit from the ``+/- settling_band`` of the move; None if it never settles
        in the record.
    overshoot_percent : float or None
        ``100 (y_peak - y_ss) / (y_ss - y_0)``; 0 without overshoot (None from
        :func:`step_response_run` when the move is too small to measure it).
    overshoot_saturation_corrected_percent : float or None
        The same over the move less the displacement made while saturated (None: no
        saturation information).
    steady_state : float
        Final value ``y_ss``.
    initial_value : float
        ``y_0``.
    peak_value : float or None
    stable : bool or None
        None: neither settled nor shown unstable within the record.
    stability : str
        ``"stable"``, ``"stall"``, ``"divergent"``, ``"limit cycle"`` or ``"not settled"``
        (and, from :func:`step_response_run`, ``"offset"``: in step, but the final
        error is more than a full step).
    saturated_displacement : float
        Displacement made while saturated.
    """

    peak_time_s: float | None
    rise_time_s: float | None
    settling_time_s: float | None
    overshoot_percent: float
    overshoot_saturation_corrected_percent: float | None
    steady_state: float
    initial_value: float
    peak_value: float | None
    stable: bool | None
    stability: str
    saturated_displacement: float = 0.0

    def to_dict(self) -> dict:
        """The metrics as a JSON-safe dict (NaN and inf as None)."""
        return json_safe(self.__dict__)


def _crossing(t, z, level, start=0):
    """First time at or after index ``start`` where ``z`` reaches ``level`` (interpolated)."""
    above = np.flatnonzero(z[start:] >= level)
    if above.size == 0:
        return None
    i = start + int(above[0])
    if i == 0 or z[i - 1] >= level:
        return float(t[i])
    return float(t[i - 1] + (level - z[i - 1]) / (z[i] - z[i - 1]) * (t[i] - t[i - 1]))


def _peak(t, z, i):
    """Parabolic interpolation of the maximum at sample ``i``: (time, value)."""
    if 0 < i < z.size - 1:
        a, b, c = z[i - 1], z[i], z[i + 1]
        den = a - 2 * b + c
        if den < 0 and b > a and b > c:  # a strict maximum (not the edge of a plateau)
            d = 0.5 * (a - c) / den
            if abs(d) <= 1:
                dt = t[i + 1] - t[i]
                return float(t[i] + d * dt), float(b - 0.25 * (a - c) * d)
    return float(t[i]), float(z[i])


def _settling(t, z, band):
    """Time of the last exit from ``|z - 1| <= band`` (interpolated); t[0] if never out."""
    out = np.abs(z - 1.0) > band
    if out[-1]:
        return None
    idx = np.flatnonzero(out)
    if idx.size == 0:
        return float(t[0])
    i = int(idx[-1])  # last sample outside; i + 1 is inside
    # interpolate the crossing of the band edge on the side it crossed
    s0 = z[i] - 1.0
    level = band if s0 > 0 else -band
    d0, d1 = s0 - level, (z[i + 1] - 1.0) - level
    if d0 == d1:
        return float(t[i + 1])
    return float(t[i] + d0 / (d0 - d1) * (t[i + 1] - t[i]))


def step_metrics(t, y, *, step_time_s: float | None = None, final_value: float | None = None,
                 settling_band: float = 0.02, rise_limits=(0.1, 0.9),
                 saturated=None, final_fraction: float = 0.1,
                 stalled: bool = False) -> StepMetrics:
    """Metrics of a step response.

    Parameters
    ----------
    t, y : array_like
        Sample times [s] and the response (any unit; a position in rad here).
    step_time_s : float, optional
        When the move starts. [s] Default: the first sample.
    final_value : float, optional
        ``y_ss``; default the median of the last ``final_fraction`` of the record.
    settling_band : float
        Half-width of the settling band as a fraction of the move (0.02: 2 %). [1]
    rise_limits : (float, float)
        Fractions of the move between which the rise time is measured. [1]
    saturated : array_like of bool, optional
        Samples where the controller was saturated (at maximum velocity); gives the
        saturation-corrected overshoot.
    final_fraction : float
        Share of the record that defines the steady state (and is checked for a limit
        cycle). [1]
    stalled : bool
        The drive lost synchronism in the run (known from elsewhere): unstable.

    Returns
    -------
    StepMetrics

    Notes
    -----
    With ``z = (y - y_0)/(y_ss - y_0)`` (``y_0`` the value at the step), the rise time is
    ``t(z = 0.9) - t(z = 0.1)`` at the first crossings, linearly interpolated; the peak
    is the maximum of ``z`` after the step, located by a parabola through it and its two
    neighbours; the overshoot is ``100 (z_peak - 1)`` when positive, else 0 and no peak
    time; the settling time is the last exit from ``|z - 1| <= band``, interpolated. The
    saturation-corrected overshoot (thesis 4.2.3) is
    ``100 (y_peak - y_ss) / (y_ss - y_0 - d_sat)``, ``d_sat`` the displacement over the
    saturated samples. When the final value is estimated from the data, the response
    must stay in the band for at least twice the final window (else the flat top of a
    slow swing would pass for a steady state). Stability: ``"stall"`` if ``stalled``;
    ``"divergent"`` if the error at the end exceeds the move or the oscillation over the
    final window grows (second half over first half > 1.2); ``"limit cycle"`` if it
    oscillates beyond the band without decaying (ratio > 0.8); ``"stable"`` if it
    settled; else ``"not settled"`` (stable None).
    """
    t = np.asarray(t, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if t.ndim != 1 or t.shape != y.shape:
        raise ParameterError("t and y must be 1-D arrays of one length")
    if t.size < 5:
        raise ParameterError(f"a step response needs at least 5 samples, got {t.size}")
    if not np.all(np.isfinite(y)):
        raise ParameterError("the response holds NaN or inf samples",
                             hint="drop or fill them before computing step metrics")
    if not 0 < settling_band < 1:
        raise ParameterError(f"settling_band must be in (0, 1), got {settling_band}")
    lo, hi = rise_limits
    if not 0 <= lo < hi <= 1:
        raise ParameterError(f"rise_limits must be 0 <= low < high <= 1, got {rise_limits}")
    if not 0 < final_fraction < 0.5:
        raise ParameterError(f"final_fraction must be in (0, 0.5), got {final_fraction}")
    t_step = float(t[0]) if step_time_s is None else float(step_time_s)
    k0 = int(np.searchsorted(t, t_step - 1e-12 * max(1.0, abs(t_step))))
    if k0 >= t.size - 4:
        raise ParameterError(f"step_time_s = {t_step} s leaves fewer than 5 samples",
                             hint="give the time the move starts, inside the record")
    tt, yy = t[k0:], y[k0:]
    y0 = float(yy[0])
    n_fin = max(3, int(round(final_fraction * tt.size)))
    yss = float(np.median(yy[-n_fin:])) if final_value is None else float(final_value)
    move = yss - y0
    if move == 0:
        raise ParameterError("the response ends where it started: no move to measure",
                             hint="check the channel and the step time")
    z = (yy - y0) / move
    rel = tt - t_step
    t_lo = _crossing(rel, z, lo)
    t_hi = _crossing(rel, z, hi)
    rise = None if (t_lo is None or t_hi is None) else t_hi - t_lo
    i_pk = int(np.argmax(z))
    tp, zp = _peak(rel, z, i_pk)
    if zp > 1.0 and i_pk < z.size - 1:
        os_pct = 100.0 * (zp - 1.0)
        peak_time, peak_value = tp, y0 + zp * move
    else:
        os_pct, peak_time, peak_value = 0.0, None, None
    settle = _settling(rel, z, settling_band)
    tail_s = float(rel[-1] - rel[-n_fin])
    if final_value is None and settle is not None and rel[-1] - settle < 2 * tail_s:
        # in the band only over about the window that defined the final value: a swing's
        # flat top or trough, not a steady state
        settle = None
    d_sat = 0.0
    os_corr = None
    if saturated is not None:
        sat = np.asarray(saturated, dtype=bool)
        if sat.shape != t.shape:
            raise ParameterError("saturated must have one flag per sample")
        sat = sat[k0:]
        dy = np.diff(yy)
        d_sat = float(np.sum(dy[sat[:-1]]))
        eff = move - d_sat
        if peak_value is None:
            os_corr = 0.0
        elif eff * move > 0:
            os_corr = 100.0 * (peak_value - yss) / eff
        else:
            os_corr = None
    # stability
    tail = z[-n_fin:] - 1.0
    half = tail.size // 2
    a1 = float(np.ptp(tail[:half])) if half >= 2 else 0.0
    a2 = float(np.ptp(tail[half:])) if half >= 2 else 0.0
    if stalled:
        stability, stable = "stall", False
    elif abs(z[-1] - 1.0) > 1.0 or (a1 > 2 * settling_band and a2 > 1.2 * a1):
        stability, stable = "divergent", False
    elif a2 > 2 * settling_band and a2 > 0.8 * a1:
        stability, stable = "limit cycle", False
    elif settle is not None:
        stability, stable = "stable", True
    else:
        stability, stable = "not settled", None
    return StepMetrics(peak_time, rise, settle, os_pct, os_corr, yss, y0, peak_value, stable,
                       stability, d_sat)


class StepResponseResult(RunResult, experiment="step_response"):
    """What a ``step_response`` run gives (:func:`step_response_run`).

    Attributes
    ----------
    peak_time_s, rise_time_s, settling_time_s : float or None
        From the step (None: not reached or not measurable). [s]
    overshoot_percent, overshoot_saturation_corrected_percent : float or None
        Overshoot over the final value, and corrected for the PPF's saturation. [%]
    steady_state_rad, setpoint_rad : float
        Final value and set-point of the response channel. [rad]
    steady_state_error_rad, steady_state_error_steps : float
        Set-point - final value. [rad], [step]
    stable : bool or None
        Settled at the set-point (None: not settled).
    stability : str
        ``stable``, ``not settled``, ``offset`` or ``stall``...
    stall_reason : str or None
        Why the run counts as a stall.
    not_measurable : dict or None
        Metrics left null, with the reason.
    controller : str
        ``p`` or ``pd`` (written when the run's parameters give it, as the next four).
    kp, kd : float
        Gains. [1/count]
    feedback_rate_hz : float
        Controller rate. [Hz]
    omega_max_rad_s : float
        The PPF's full-scale velocity. [rad/s]
    """

    peak_time_s: float | None = None
    rise_time_s: float | None = None
    settling_time_s: float | None = None
    overshoot_percent: float | None = None
    overshoot_saturation_corrected_percent: float | None = None
    steady_state_rad: float | None = None
    steady_state_error_rad: float | None = None
    steady_state_error_steps: float | None = None
    setpoint_rad: float | None = None
    stable: bool | None = None
    stability: str | None = None
    stall_reason: str | None = None
    not_measurable: dict | None = None
    controller: str | None = None
    kp: float | None = None
    kd: float | None = None
    feedback_rate_hz: float | None = None
    omega_max_rad_s: float | None = None


@register("step_response", role="analyse")
def step_response_run(recordings, *, system: str, params: Mapping, rig=None,
                      channel: str | None = None,
                      settling_band: float = 0.02, path=None) -> RunAnalysis:
    """A ``step_response`` run: the move of the motor angle (or ``channel``) to the set-point.

    Parameters
    ----------
    recordings : Recording or dict of Recording
        The response channel (``motor_angle`` [rad] by default); ``control_signal`` [1]
        (saturation correction) and ``command_steps`` (stall) when present.
    system : str
    params : mapping
        ``setpoint_rad`` [rad] (required), ``step_time_s`` [s] (default: the first
        sample); ``controller``, ``kp``, ``kd``, ``feedback_rate_hz`` are carried into
        the result for the controller tables.
    rig : Rig, optional
    channel : str, optional
        Response channel.
    settling_band : float
        Settling band, fraction of the move. [1]
    path : str or os.PathLike, optional
        The run's file, named in the errors.

    Returns
    -------
    RunAnalysis
        ``result``: ``peak_time_s``, ``rise_time_s``, ``settling_time_s``,
        ``overshoot_percent``, ``overshoot_saturation_corrected_percent``,
        ``steady_state_rad``, ``steady_state_error_rad``, ``steady_state_error_steps``
        (in full steps), ``stable``, ``stability``, ``stall_reason`` (None unless a
        stall), ``not_measurable`` (``{metric: reason}`` for the metrics left None, or
        None) and the controller's parameters.

    Notes
    -----
    Saturated samples are those with ``|control_signal| >= 32767`` (the PPF then runs at
    its maximum velocity, thesis 4.2.3). The run is a ``"stall"`` (never ``"stable"``)
    when the rotor slipped, shown by any of: the encoder fell a pole pitch behind the
    commanded steps (:func:`vibelab.identify.limits.loss_of_synchronism` on the
    following error, when ``command_steps`` is there); the steady state is more than
    one full step ``alpha`` from the set-point, ``|theta_sp - theta_ss| > alpha``
    (a rotor in step is positioned to within a step, so a larger final error means
    pulses were lost: the thesis's unstable runs "would stall and skip"); or it stopped
    short of the set-point. ``result["stall_reason"]`` says which. When
    ``command_steps`` shows the rotor followed every step, a final error over a full
    step is the loop's, not a slip (the commands stopped short: the dead zone or the
    gain): ``"offset"``, not stable either.
    A response still moving at the end of the record (neither settled nor unstable)
    is measured against the set-point, with a warning; its steady state and error are
    where the rotor is at the end (the median of the last three samples), and if that
    is more than a full step from the set-point while the rotor followed every
    commanded step, it is ``"not settled"`` (stable None, no settling time): inside
    the settling band but still being driven toward the set-point, so no settled
    position is shown. So is a final error over a full step of a rotor in step while
    the loop still issues steps toward the set-point over the final tenth of the
    record (``command_steps``): the record ended before the loop did; ``"offset"`` is
    a loop that stopped commanding short of it.

    A metric the record cannot resolve is None, with the reason in
    ``result["not_measurable"]``: every move metric (overshoot, rise, peak and
    settling times) when the set-point move ``|theta_sp - theta_0|`` is below
    ``max(alpha, 10 q)`` (``q`` the encoder count; a smaller move is within the
    quantisation and the lag of a rotor in step, and a ratio to it is noise, e.g.
    a set-point of zero), and a rise or peak time shorter than one sample period
    ``1 / fs`` (the crossings are interpolated between samples, but an interval below
    a sample is not resolved).
    """
    from .limits import POLE_PITCH_STEPS, following_error, loss_of_synchronism
    from .ppf import FULL_SCALE

    name = channel or "motor_angle"
    rec = pick_recording(recordings, (name,), path)
    check_length(rec, 5, "a step_response analysis", path)
    sp = number_param(params, "setpoint_rad", required=True, path=path)
    t_step = number_param(params, "step_time_s", path=path)
    t = rec.time
    y = np.asarray(rec[name], dtype=np.float64)
    warnings = []
    saturated = None
    if "control_signal" in rec.channels:
        u = np.asarray(rec["control_signal"], dtype=np.float64)
        saturated = np.abs(u) >= FULL_SCALE - 0.5
    else:
        warnings.append("no control_signal channel: no saturation-corrected overshoot")
    alpha = step_angle(rig)
    cpr = counts_per_rev(rig, name) if name == "motor_angle" else None
    quantum = 2 * math.pi / cpr if cpr else None
    k0 = 0 if t_step is None else int(np.searchsorted(t, t_step - 1e-12 * max(1.0, abs(t_step))))
    y0 = float(y[min(k0, y.size - 1)])
    min_move = max(alpha, 10 * quantum) if quantum else alpha
    not_measurable: dict = {}
    if abs(sp - y0) < min_move:
        why = (f"the set-point move |{sp:g} - {y0:.4g}| rad is below {min_move:.3g} rad "
               "(one full step, ten encoder counts): no move to measure against")
        for key in ("overshoot_percent", "overshoot_saturation_corrected_percent",
                    "rise_time_s", "peak_time_s", "settling_time_s"):
            not_measurable[key] = why
    stalled = False
    k_stall = None
    if "command_steps" in rec.channels and name == "motor_angle":
        err = following_error(t, y, None, rec["command_steps"], alpha)
        k_stall = loss_of_synchronism(t, err, step_angle_rad=alpha)
        stalled = k_stall is not None
    try:
        m = step_metrics(t, y, step_time_s=t_step, settling_band=settling_band,
                         saturated=saturated)
    except ParameterError:
        if not not_measurable:
            raise
        # no move in the response either: measure against the set-point
        m = None
    against_setpoint = False
    if m is None or m.stable is None:
        # still moving at the end: its last values are no steady state; measure against
        # the set-point instead
        if not not_measurable:
            m = step_metrics(t, y, step_time_s=t_step, settling_band=settling_band,
                             saturated=saturated, final_value=sp)
            against_setpoint = True
        elif m is None:
            m = StepMetrics(None, None, None, float("nan"), None,
                            float(np.median(y[-max(3, y.size // 10):])), y0, None, None,
                            "not settled")
        if not stalled and not not_measurable:
            warnings.append("the response neither settled nor went unstable within the "
                            "record: metrics are relative to the set-point")
    stall_reason = None
    if stalled:
        stall_reason = (f"the rotor slipped a pole pitch ({POLE_PITCH_STEPS} full steps "
                        f"off the commanded steps) at {t[k_stall]:.4f} s")
    y_end = m.steady_state
    if against_setpoint:
        # the set-point stood in for a steady state the record does not reach: the error
        # is where the rotor is at the end (the last samples), not the set-point's zero
        y_end = float(np.median(y[-3:]))
        m = dataclasses.replace(m, steady_state=y_end)
    ss_err = sp - y_end
    offset = None
    creeping = None
    followed = "command_steps" in rec.channels and name == "motor_angle"
    if (stall_reason is None and followed and against_setpoint
            and m.stability == "stable" and abs(ss_err) > alpha):
        # inside the settling band, but still moving and more than a step from the
        # set-point when the record ends: not settled (a rotor in step, still commanded)
        creeping = (f"still {ss_err / alpha:.1f} full steps from the set-point when the "
                    "record ends, and moving")
    elif (stall_reason is None and m.stability not in ("divergent", "limit cycle")
            and abs(ss_err) > alpha):
        short = (sp - y0) * ss_err > 0 and abs(sp - y0) >= min_move
        what = (f"{'stopped short of' if short else 'ended away from'} the set-point: "
                f"steady-state error {ss_err:.4g} rad = {ss_err / alpha:.1f} full steps, "
                "more than one")
        tail_n = max(3, y.size // 10)
        issued = 0.0
        if followed:
            cs = np.asarray(rec["command_steps"], dtype=np.float64)
            issued = float(cs[-1] - cs[-tail_n])
        if followed and issued * ss_err > 0:
            # in step and the loop still issuing steps toward the set-point over the
            # final window: the record ends before the loop does (an offset is at rest)
            creeping = (f"still {ss_err / alpha:.1f} full steps from the set-point when the "
                        f"record ends, the loop still stepping toward it ({abs(issued):g} "
                        f"full steps over the last {float(t[-1] - t[-tail_n]):.3g} s)")
        elif followed:
            # the encoder followed every commanded step: the commands stopped short
            offset = (f"the rotor stayed in step but {what}: the loop stopped commanding "
                      "(dead zone or gain)")
        else:
            stall_reason = f"the rotor {what}"
    if stall_reason is not None:
        m = dataclasses.replace(m, stable=False, stability="stall")
        warnings.append(f"stall: {stall_reason}")
    elif offset is not None:
        m = dataclasses.replace(m, stable=False, stability="offset")
        warnings.append(f"offset: {offset}")
    if stall_reason is None and offset is None and creeping is not None:
        m = dataclasses.replace(m, stable=None, stability="not settled", settling_time_s=None)
        warnings.append(f"not settled: {creeping}")
    if not not_measurable and m.rise_time_s is not None and m.rise_time_s < 1.0 / rec.fs:
        not_measurable["rise_time_s"] = (f"{m.rise_time_s:.3g} s is shorter than one sample "
                                         f"period (1/{rec.fs:g} Hz): not resolved")
    if not not_measurable and m.peak_time_s is not None and m.peak_time_s < 1.0 / rec.fs:
        not_measurable["peak_time_s"] = (f"{m.peak_time_s:.3g} s is shorter than one sample "
                                         f"period (1/{rec.fs:g} Hz): not resolved")
    if not_measurable:
        m = dataclasses.replace(m, **{k: None for k in not_measurable})
        by_reason: dict = {}
        for k, why in not_measurable.items():
            by_reason.setdefault(why, []).append(k)
        for why, keys in by_reason.items():
            warnings.append(f"{', '.join(keys)} not measurable (null): {why}")
    res = {"peak_time_s": m.peak_time_s, "rise_time_s": m.rise_time_s,
           "settling_time_s": m.settling_time_s, "overshoot_percent": m.overshoot_percent,
           "overshoot_saturation_corrected_percent": m.overshoot_saturation_corrected_percent,
           "steady_state_rad": m.steady_state, "steady_state_error_rad": ss_err,
           "steady_state_error_steps": ss_err / alpha,
           "setpoint_rad": sp, "stable": m.stable, "stability": m.stability,
           "stall_reason": stall_reason, "not_measurable": not_measurable or None}
    for k in ("controller", "kp", "kd", "feedback_rate_hz", "omega_max_rad_s"):
        if params.get(k) is not None:
            res[k] = params[k] if k == "controller" else float(params[k])
    ev = {"channel": name, "settling_band": settling_band, "initial_value": m.initial_value,
          "peak_value": m.peak_value, "saturated_displacement": m.saturated_displacement,
          "saturated_samples": None if saturated is None else int(np.count_nonzero(saturated)),
          "stall_time_s": None if k_stall is None else float(t[k_stall])}

    def plot(ax):
        ax.plot(t, y, lw=1, label=name)
        ax.axhline(sp, color="k", ls=":", lw=0.8, label="set-point")
        yss, y0 = m.steady_state, m.initial_value
        band = settling_band * abs(yss - y0)
        ax.axhspan(yss - band, yss + band, color="g", alpha=0.12,
                   label=f"{100 * settling_band:g} % band")
        t0 = t[0] if t_step is None else t_step
        if m.peak_time_s is not None:
            ax.plot(t0 + m.peak_time_s, m.peak_value, "rv",
                    label=f"peak, OS {m.overshoot_percent:.1f} %")
        if m.settling_time_s is not None:
            ax.axvline(t0 + m.settling_time_s, color="g", ls="--",
                       label=f"settled {m.settling_time_s:.3f} s")
        if saturated is not None and saturated.any():
            ax.fill_between(t, y.min(), y.max(), where=saturated, color="orange", alpha=0.15,
                            label="saturated")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"{name} [{rec.unit(name)}]")

    return RunAnalysis("step_response", system, res, ev, tuple(warnings),
                       None if path is None else str(path), plot)


def controller_table(run_dicts: Sequence[Mapping]):
    """Step-response runs as thesis Tables 5-6 to 5-9: one row per controller setting.

    Columns: ``controller``, ``kp``, ``kd``, ``feedback_rate_hz``, ``peak_time_s``,
    ``settling_time_s``, ``overshoot_percent``,
    ``overshoot_saturation_corrected_percent``, ``stable``, ``stability``,
    ``steady_state_error_steps`` (set-point minus final angle [full steps]), ``file``;
    sorted by controller, ``kp``, ``kd``. (The thesis prints "NA" where there is no
    overshoot; here the overshoot is 0 and the peak time empty.)

    Parameters
    ----------
    run_dicts : sequence of mapping
        Per-run dicts (``experiment``, ``result``, ``file``); runs of other experiments
        are ignored.

    Returns
    -------
    pandas.DataFrame
        One row per step_response run, with the columns above.
    """
    import pandas as pd

    rows = []
    for r in run_dicts:
        if r.get("experiment") != "step_response":
            continue
        res = r.get("result") or {}
        rows.append({"controller": res.get("controller"), "kp": res.get("kp"),
                     "kd": res.get("kd", 0.0), "feedback_rate_hz": res.get("feedback_rate_hz"),
                     "peak_time_s": res.get("peak_time_s"),
                     "settling_time_s": res.get("settling_time_s"),
                     "overshoot_percent": res.get("overshoot_percent"),
                     "overshoot_saturation_corrected_percent":
                         res.get("overshoot_saturation_corrected_percent"),
                     "stable": res.get("stable"), "stability": res.get("stability"),
                     "steady_state_error_steps": res.get("steady_state_error_steps"),
                     "file": r.get("file")})
    cols = ["controller", "kp", "kd", "feedback_rate_hz", "peak_time_s", "settling_time_s",
            "overshoot_percent", "overshoot_saturation_corrected_percent", "stable",
            "stability", "steady_state_error_steps", "file"]
    df = pd.DataFrame(rows, columns=cols)
    if len(df):
        df = df.sort_values(["controller", "kp", "kd"], na_position="last",
                            kind="stable").reset_index(drop=True)
    return df


def _missing(value) -> bool:
    """None or NaN (what a DataFrame makes of a missing number)."""
    return value is None or (isinstance(value, float) and math.isnan(value))


def best_controller(run_dicts: Sequence[Mapping], *, max_overshoot_percent: float = 5.0):
    """The best gains: the shortest settling time among stable runs within an overshoot limit.

    Parameters
    ----------
    run_dicts : sequence of mapping
        Per-run dicts of step_response runs.
    max_overshoot_percent : float
        Largest acceptable overshoot (saturation-corrected when known). [%]

    Returns
    -------
    dict or None
        The row of :func:`controller_table` with ``criterion``; None without a
        qualifying run.

    Notes
    -----
    The thesis ranked by "fastest response, minimum overshoot, settling time, and
    stability" (section 4.2.3) and chose, for the motor, the gain with the shortest
    settling time that was stable (kp = 7, 1.095 s, Table 5-6). Here: stable (the
    verdict ``"stable"``, and a steady-state error of at most one full step where the
    run gives it: a rotor that slipped and stopped short is no candidate, whatever an
    older analysis called it), overshoot at most ``max_overshoot_percent``, then the
    shortest settling time; ties go to the smaller gains (the gentler controller).
    """
    if not max_overshoot_percent >= 0:
        raise ParameterError(f"max_overshoot_percent must be >= 0, got {max_overshoot_percent}")
    df = controller_table(run_dicts)
    best = None
    for row in df.to_dict("records"):
        if row["stable"] is not True or row["stability"] not in (None, "stable") or \
                _missing(row["settling_time_s"]):
            continue
        ess = row.get("steady_state_error_steps")
        if not _missing(ess) and abs(ess) > 1.0:
            continue
        os_ = row["overshoot_saturation_corrected_percent"]
        if _missing(os_):
            os_ = row["overshoot_percent"]
        if _missing(os_) or os_ > max_overshoot_percent:
            continue
        key = (row["settling_time_s"], row["kp"] or 0.0, row["kd"] or 0.0)
        if best is None or key < best[0]:
            best = (key, row)
    if best is None:
        return None
    out = json_safe(best[1])
    out["criterion"] = (f"stable (no pole slip, final error <= 1 full step), overshoot <= "
                        f"{max_overshoot_percent:g} % (saturation-corrected where known), "
                        "then the shortest settling time")
    return out
