"""Per system: a campaign's runs of one system summarised into limits and a PPF.

:func:`summarise_system` takes the per-run dicts (:meth:`RunAnalysis.to_dict`, what a
pipeline caches) of one system and gives the stall velocity over the max-velocity runs
(with its spread), the practical maximum, the max-jump curve with both bounds, the safe
acceleration, the dead-zone, the avoid bands, the controller table and the best gains,
and from them the tuned :class:`~vibelab.identify.ppf.PpfConfig`. Experiments that are
missing give None, never an error.

References
----------
J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014: sections 5.2 and 5.3, Tables 5-2
to 5-9.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .._display import Summarised, Summary
from ..drive.firmware import DEFAULT_CONTROLLER, RAMP_PERIOD_S
from ..errors import ParameterError
from ..rig import SYSTEMS
from ._base import KeyedResult, _cell, fit_title, json_safe, unit_of
from .limits import MaxJumpCurve, max_jump_curve
from .ppf import FULL_SCALE, PpfConfig, _k_ppf_keyword
from .validation import displacement_bands, largest_clean_rate, velocity_shortfall_fit

__all__ = ["SystemSummary", "SystemLimits", "BestController", "DeadZone", "summarise_system",
           "choose_alpha_rate", "dead_zone",
           "safe_jump_for_range", "union_bands"]

#: Ramp divisor used when no run constrains it: the PPF's default, the thesis's 25
#: (Table 5-4).
DEFAULT_ALPHA_RATE = PpfConfig.alpha_rate


def _runs(run_dicts, experiment):
    return [r for r in run_dicts if r.get("experiment") == experiment
            and isinstance(r.get("result"), Mapping)]


def choose_alpha_rate(omega_max_rad_s: float, *, safe_jump_rad_s: float | None = None,
                      max_acceleration_rad_s2: float | None = None,
                      k_ppf: float | None = None, ramp_period_s: float = RAMP_PERIOD_S,
                      gain: float | None = None) -> tuple[float, str]:
    """The smallest whole ramp divisor that keeps a full-scale reversal safe.

    Parameters
    ----------
    omega_max_rad_s : float
        Full-scale velocity. [rad/s]
    safe_jump_rad_s : float, optional
        Safe one-step jump (max-jump curve). [rad/s]
    max_acceleration_rad_s2 : float, optional
        Highest ramp acceleration the PPF runs survived. [rad/s^2]
    k_ppf : float, optional
        ``K_PPF``; None: 1. [1]
    ramp_period_s : float
        Ramp update period. [s]
    gain : float, optional
        Deprecated name of ``k_ppf`` (removed in 0.2; a ``DeprecationWarning``). [1]

    Returns
    -------
    alpha_rate : float
    rule : str

    Notes
    -----
    Eq. 3.14 spreads a jump ``delta u`` over ``alpha_rate`` updates; the worst jump is
    the reversal ``+full scale -> -full scale``, a velocity change ``2 K omega_max``.
    Each update then changes the velocity by ``2 K omega_max / alpha_rate`` in one
    step of the ramp: at most the safe jump. The ramp's mean acceleration
    ``2 K omega_max / (alpha_rate T)`` must not exceed what the PPF runs survived (the
    caller passes the highest acceleration a ppf_tuning run held in step; a run that
    stalled gives none: its encoder shows a slipping rotor's acceleration, and one whose
    ``omega_max`` was above the pull-out stalled for its velocity).
    Without either constraint the thesis's 25 (Table 5-4) is kept, and without PPF runs
    it is a floor: a ramp is a staircase of jumps one ramp period apart, about a rotor
    ring-down time, so the single-jump limit alone does not show that a ramp holds.
    """
    gain = _k_ppf_keyword(k_ppf, gain, "choose_alpha_rate")
    span = 2.0 * gain * omega_max_rad_s
    need, why = 1.0, []
    if safe_jump_rad_s is not None and safe_jump_rad_s > 0:
        need = max(need, math.ceil(span / safe_jump_rad_s))
        why.append(f"per-update jump 2 K omega_max / alpha_rate <= {safe_jump_rad_s:.3g} "
                   "rad/s (safe jump)")
    if max_acceleration_rad_s2 is not None and max_acceleration_rad_s2 > 0:
        need = max(need, math.ceil(span / (max_acceleration_rad_s2 * ramp_period_s)))
        why.append(f"ramp acceleration <= {max_acceleration_rad_s2:.4g} rad/s^2 (the "
                   "highest a ppf_tuning run held in step)")
    if not why:
        return DEFAULT_ALPHA_RATE, "no jump or PPF runs: the thesis's 25 (Table 5-4)"
    rule = "smallest whole alpha_rate with " + " and ".join(why)
    if max_acceleration_rad_s2 is None and need < DEFAULT_ALPHA_RATE:
        # a ramp is a staircase of jumps 10 ms apart, about one ring-down time: the
        # single-jump limit alone does not show that a sustained ramp holds
        need = DEFAULT_ALPHA_RATE
        rule += ("; no ppf_tuning run shows a steeper ramp holds, so not below the "
                 "thesis's 25 (Table 5-4)")
    return float(need), rule


def union_bands(bands) -> list[list[float]]:
    """The union of velocity bands: overlapping or touching bands merged, sorted.

    Parameters
    ----------
    bands : iterable of (float, float)
        Bands ``(low, high)``. [rad/s]

    Returns
    -------
    list of [float, float]
        Disjoint bands in increasing order. [rad/s]
    """
    out = []
    for lo, hi in sorted((float(a), float(b)) for a, b in bands):
        if out and lo <= out[-1][1]:
            out[-1][1] = max(out[-1][1], hi)
        else:
            out.append([lo, hi])
    return out


def dead_zone(velocities_rad_s, outcomes, full_scale_velocity_rad_s, avoid_bands_rad_s=(),
              *, k_ppf: float | None = None, gain: float | None = None) -> dict | None:
    """The smallest control signal that gives reliable motion. [counts]

    Parameters
    ----------
    velocities_rad_s, outcomes : sequence
        The displacement_validation runs' velocities [rad/s] and outcomes.
    full_scale_velocity_rad_s : float or None
        The PPF's ``omega_max`` (velocity at 32767). [rad/s] None: no counts.
    avoid_bands_rad_s : sequence of (lo, hi)
        Resonance bands. [rad/s]
    k_ppf : float, optional
        ``K_PPF``; None: 1. [1]
    gain : float, optional
        Deprecated name of ``k_ppf`` (removed in 0.2; a ``DeprecationWarning``). [1]

    Returns
    -------
    dict or None
        ``counts``, ``velocity_rad_s``, ``criterion``, ``evidence``; None if no run was
        perfect.

    Notes
    -----
    Criterion: the lowest validated velocity ``v_dz`` whose move was perfect, with every
    validated velocity from it up to the perfect band's top perfect too, raised to the
    top of any resonance band that contains it (the rotor must not be asked to creep
    inside a resonance, thesis 6.1: 13 rad/s); the dead-zone is the control signal of
    that velocity, ``ceil(32767 v_dz / (K_PPF omega_max))``. Below ``v_dz`` nothing shows
    the motion is reliable, so the PPF gives none (thesis Fig. 3-24).
    """
    gain = _k_ppf_keyword(k_ppf, gain, "dead_zone")
    v = np.asarray(velocities_rad_s, dtype=np.float64)
    ok = np.asarray([o == "perfect" for o in outcomes])
    if not ok.any():
        return None
    order = np.argsort(v, kind="stable")
    v, ok = v[order], ok[order]
    k = int(np.flatnonzero(ok)[0])
    v_dz = float(v[k])
    raised = None
    for lo, hi in avoid_bands_rad_s:
        if lo <= v_dz <= hi:
            v_dz, raised = float(hi), [float(lo), float(hi)]
    counts = (None if not full_scale_velocity_rad_s else
              float(math.ceil(FULL_SCALE * v_dz / (gain * full_scale_velocity_rad_s))))
    return {"counts": counts, "velocity_rad_s": v_dz,
            "criterion": "the lowest velocity whose displacement_validation move was perfect "
                         "(within one full step), raised out of any resonance band; counts "
                         "= ceil(32767 v / (K_PPF omega_max))",
            "evidence": {"velocities_rad_s": v.tolist(),
                         "perfect": ok.tolist(), "raised_out_of_band_rad_s": raised}}


def safe_jump_for_range(initial_velocity_rad_s, max_survived_jump_rad_s,
                        omega_max_rad_s: float) -> tuple[float | None, list]:
    """The largest per-update jump the max-jump evidence shows safe up to ``omega_max``.

    Parameters
    ----------
    initial_velocity_rad_s : sequence of float
        Initial velocities of the max-jump curve. [rad/s]
    max_survived_jump_rad_s : sequence of float
        The largest survived jump at each (nan or None: none survived). [rad/s]
    omega_max_rad_s : float
        The PPF's full-scale velocity: no ramp level exceeds it. [rad/s]

    Returns
    -------
    jump : float or None
        The safe jump ``delta``. [rad/s] None: no evidence, or no jump is safe.
    binding : list of float
        The initial velocities that limit it. [rad/s]

    Notes
    -----
    A ramp of per-update jump ``delta`` (a full-scale reversal sweeps every level from
    ``+omega_max`` to ``-omega_max``) jumps from a velocity ``v_0`` by ``min(delta,
    omega_max - v_0)``: the last step is cut at full scale. So a measured ``v_0`` limits
    ``delta`` only where its largest survived jump ``s(v_0)`` is short of the ceiling,
    ``s(v_0) < omega_max - v_0``; a point whose survived jump reaches it (it stalled at
    the pull-out, not for the jump) limits nothing. ``delta = min s(v_0)`` over the
    limiting points (a point without a survived jump limits it to nothing: 0, returned
    as None); with none, ``omega_max`` (the whole range in one update is shown to
    hold). The thesis took the lowest survived jump over the whole range (section
    5.2.2), which near the stall velocity is the ceiling, not an acceleration limit.
    The jumps are measured as accelerations from ``v_0 >= 0``; the reversal's
    decelerations are taken to hold the same, as the thesis did.
    """
    v = np.asarray(initial_velocity_rad_s, dtype=np.float64)
    sj = np.asarray([np.nan if x is None else float(x) for x in max_survived_jump_rad_s])
    if v.size == 0 or not omega_max_rad_s > 0:
        return None, []
    sj0 = np.where(np.isfinite(sj), sj, 0.0)  # nothing survived there: no jump is shown
    bind = (v < omega_max_rad_s) & (sj0 < omega_max_rad_s - v - 1e-9)
    binding = sorted(float(x) for x in v[bind])
    if not bind.any():
        return float(omega_max_rad_s), []
    jump = float(np.min(sj0[bind]))
    return (jump if jump > 0 else None), binding


def _acceleration_evidence(pt, stall, margin):
    """The ppf_tuning runs that fit the acceleration question: the highest in-step
    acceleration [rad/s^2] (None without one), its velocity range [rad/s], and the runs
    left out with the reason."""
    used, excluded = [], []
    for r in pt:
        res = r["result"]
        om = res.get("omega_max_rad_s")
        a = res.get("measured_acceleration_rad_s2")
        if res.get("stalled"):
            if stall is not None and om is not None and om >= (1 - margin) * stall:
                why = (f"stalled for its velocity: omega_max {om:g} rad/s is at or above "
                       f"the practical maximum {(1 - margin) * stall:.4g} rad/s")
            else:
                why = ("stalled: the acceleration its encoder shows is a slipping rotor's, "
                       "no limit of one in step")
            excluded.append({"file": r.get("file"), "reason": why})
        elif a is None:
            excluded.append({"file": r.get("file"), "reason": "no acceleration measured"})
        else:
            v = res.get("measured_max_velocity_rad_s")
            used.append((float(a), abs(float(v)) if v is not None else None, r.get("file")))
    if not used:
        return None, None, [], excluded
    a, v, f = max(used)
    return a, v, [u[2] for u in used], excluded


def _closed_loop_dead_zone(best, rig, omega_max_rad_s, reliable) -> dict:
    """The dead zone of the chosen controller (:func:`~vibelab.identify.ppf.chatter_dead_zone`)."""
    from .ppf import chatter_dead_zone

    if isinstance(best, Mapping) and best.get("kp"):
        kp, kd = float(best["kp"]), float(best.get("kd") or 0.0)
        f_fb = float(best.get("feedback_rate_hz") or DEFAULT_CONTROLLER.feedback_rate_hz)
        which = f"the best controller ({best.get('controller')}, kp {kp:g})"
    else:
        d = DEFAULT_CONTROLLER
        kp, kd, f_fb = d.kp, d.kd, d.feedback_rate_hz
        which = (f"no step_response run chose a controller: a P loop with kp {kp:g} at "
                 f"{f_fb:g} Hz")
    enc = getattr(rig, "channels", {}).get("motor_angle") if rig is not None else None
    cpr = float(enc.counts_per_rev) if enc is not None and enc.counts_per_rev else 2400.0
    motor = getattr(rig, "motor", None)
    spr = int(motor.steps_per_rev) if motor is not None else 200
    driver = getattr(rig, "driver", None)
    micro = int(driver.microsteps) if driver is not None else 1
    out = chatter_dead_zone(kp, counts_per_rev=cpr, steps_per_rev=spr, microsteps=micro,
                            feedback_rate_hz=f_fb, omega_max_rad_s=omega_max_rad_s, kd=kd)
    out["velocity_rad_s"] = (None if not omega_max_rad_s else
                             float(omega_max_rad_s) * out["counts"] / FULL_SCALE)
    out["criterion"] = f"{which}; {out['criterion']}"
    out["evidence"] = {"lowest_reliable_velocity": reliable,
                       "encoder_counts_per_rev": cpr, "steps_per_rev": spr,
                       "microsteps": micro}
    return out


class BestController(KeyedResult):
    """The best controller of a system's step_response runs (:func:`best_controller`).

    Attributes
    ----------
    controller : {"p", "pd"}
        Controller kind.
    kp, kd : float
        Gains. [1/count]
    feedback_rate_hz : float
        Controller rate. [Hz]
    peak_time_s, settling_time_s : float or None
        Of its step response. [s]
    overshoot_percent, overshoot_saturation_corrected_percent : float or None
        Overshoot, and corrected for the PPF's saturation. [%]
    stable : bool
        Settled at the set-point.
    stability : str
        The verdict (``stable``).
    steady_state_error_steps : float or None
        Set-point - final angle. [step]
    file : str or None
        The run it comes from.
    criterion : str
        How it was chosen.
    """

    controller: str | None = None
    kp: float | None = None
    kd: float | None = None
    feedback_rate_hz: float | None = None
    peak_time_s: float | None = None
    settling_time_s: float | None = None
    overshoot_percent: float | None = None
    overshoot_saturation_corrected_percent: float | None = None
    stable: bool | None = None
    stability: str | None = None
    steady_state_error_steps: float | None = None
    file: str | None = None
    criterion: str | None = None


class DeadZone(KeyedResult):
    """The PPF's dead zone for the chosen controller (:func:`.ppf.chatter_dead_zone`).

    Attributes
    ----------
    counts : float
        The dead zone of the control signal. [count]
    error_band_counts : float
        Encoder error it spans, ``counts / kp``. [count]
    counts_per_pulse : float
        Encoder counts per step pulse. [count]
    loop_gain : float
        Pulses per count per feedback period. [1]
    kp, kd : float
        The controller's gains. [1/count]
    feedback_rate_hz : float
        Controller rate. [Hz]
    thesis_counts, thesis_error_band_counts : float
        The thesis's 500 and its error band, for comparison. [count]
    criterion : str
        The rule.
    velocity_rad_s : float or None
        The velocity the dead zone commands. [rad/s]
    evidence : dict
        The lowest reliable velocity and the rig's resolutions used.
    """

    counts: float | None = None
    error_band_counts: float | None = None
    counts_per_pulse: float | None = None
    loop_gain: float | None = None
    kp: float | None = None
    kd: float | None = None
    feedback_rate_hz: float | None = None
    thesis_counts: float | None = None
    thesis_error_band_counts: float | None = None
    criterion: str | None = None
    velocity_rad_s: float | None = None
    evidence: dict | None = None


class SystemLimits(KeyedResult):
    """A system's limits as :func:`summarise_system` found them (SI, units in the names).

    Every key of :meth:`SystemSummary.to_dict` but ``ppf``, in its order; None (or
    absent) for what the runs do not give. ``dead_zone`` is a :class:`DeadZone` and
    ``best_controller`` a :class:`BestController`, both mappings too.

    Attributes
    ----------
    system : str
        ``motor`` or ``drive``.
    n_runs : int
        Runs of the system.
    stall_velocity_rad_s, practical_max_velocity_rad_s : float or None
        Lowest set-point at loss of synchronism, and ``(1 - margin)`` x it. [rad/s]
    stall_velocities_rad_s, measured_velocities_at_stall_rad_s : list of float
        Per max_velocity run. [rad/s]
    stall_velocity_spread_rad_s : float or None
        Max - min stall velocity. [rad/s]
    margin : float
        [1]
    max_jump_curve : list of dict or None
        Both bounds per initial velocity. [rad/s]
    max_jump_fit : dict or None
        The curve's fit.
    acceleration_rad_s_per_step : float or None
        The safe one-update jump over the PPF's range. [rad/s]
    acceleration_range : dict
        How far the jump evidence reaches (written with a PPF range).
    acceleration_rad_s2 : float or None
        The PPF ramp's acceleration. [rad/s^2]
    ppf_runs, ppf_acceleration_evidence : list or dict or None
        The ppf_tuning runs and what their accelerations show.
    largest_clean_daq_rate_hz : float or None
        [Hz]
    displacement_bands, velocity_fit, rotor : dict or None
        The apparatus validation and the rotor from single steps.
    avoid_bands_rad_s : list of [float, float] or None
        [rad/s]
    resonant_velocities_rad_s : list of float or None
        [rad/s]
    dead_zone : DeadZone or None
        The dead zone (counts) and its rule.
    controller_table : list of dict or None
        The step_response runs (thesis Tables 5-6 to 5-9).
    best_controller : BestController or None
        The chosen gains.
    rules : dict
        Each value's rule, in words.
    """

    system: str | None = None
    n_runs: int | None = None
    dead_zone: DeadZone | None = None
    avoid_bands_rad_s: list | None = None
    stall_velocities_rad_s: list | None = None
    measured_velocities_at_stall_rad_s: list | None = None
    stall_velocity_rad_s: float | None = None
    stall_velocity_spread_rad_s: float | None = None
    practical_max_velocity_rad_s: float | None = None
    margin: float | None = None
    max_jump_curve: list | None = None
    max_jump_fit: dict | None = None
    acceleration_rad_s_per_step: float | None = None
    acceleration_range: dict | None = None
    ppf_runs: list | None = None
    ppf_acceleration_evidence: dict | None = None
    largest_clean_daq_rate_hz: float | None = None
    displacement_bands: dict | None = None
    velocity_fit: dict | None = None
    rotor: dict | None = None
    resonant_velocities_rad_s: list | None = None
    controller_table: list | None = None
    best_controller: BestController | None = None
    acceleration_rad_s2: float | None = None
    rules: dict | None = None


@dataclass(frozen=True, eq=False, repr=False)
class SystemSummary(Summarised):
    """A system's limits and its tuned PPF (:func:`summarise_system`).

    Attributes
    ----------
    system : str
        ``motor`` or ``drive``.
    values : SystemLimits
        The limits (a mapping given is turned into one); also :attr:`limits`.
    ppf : PpfConfig or None
        The tuned PPF (None without a stall velocity).
    jump_curve : MaxJumpCurve or None
        The max-jump curve.
    extras : mapping
        What the figures draw beyond the values.
    """

    system: str
    values: Mapping
    ppf: PpfConfig | None
    jump_curve: MaxJumpCurve | None = None
    extras: Mapping = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "values", SystemLimits.from_mapping(self.values))

    @property
    def limits(self) -> SystemLimits:
        """The limits: ``summary.limits.stall_velocity_rad_s``, ``summary.limits["rules"]``."""
        return self.values

    @property
    def best_controller(self) -> BestController | None:
        """The best controller of the step_response runs (None without one)."""
        return self.values.best_controller

    @property
    def dead_zone(self) -> DeadZone | None:
        """The PPF's dead zone and its rule (None without a PPF or a controller)."""
        return self.values.dead_zone

    def _summary(self) -> Summary:
        rows = [(k, _cell(v), unit_of(k)) for k, v in self.values.items()
                if k not in ("system", "n_runs", "rules")]
        facts = [("runs", self.values.n_runs),
                 ("PPF", "none" if self.ppf is None else
                  f"omega_max {self.ppf.omega_max_rad_s:.4g} rad/s, alpha_rate "
                  f"{self.ppf.alpha_rate:g}, dead zone {self.ppf.dead_zone:g}")]
        return Summary(f"SystemSummary of {self.system}", facts=facts,
                       columns=("key", "value", "unit"), rows=rows, max_rows=40)

    def to_dict(self) -> dict:
        """The contract's keys (None for what the runs do not give) and more, JSON-safe."""
        d = dict(self.values)
        d["ppf"] = None if self.ppf is None else json_safe({
            "system": self.ppf.system, "omega_max_rad_s": self.ppf.omega_max_rad_s,
            "k_ppf": self.ppf.k_ppf, "alpha_rate": self.ppf.alpha_rate,
            "ramp_period_s": self.ppf.ramp_period_s, "dead_zone": self.ppf.dead_zone,
            "full_scale": self.ppf.full_scale,
            "practical_max_velocity_rad_s": self.ppf.practical_max_velocity_rad_s,
            "acceleration_rad_s_per_step": self.ppf.acceleration_rad_s_per_step,
            "acceleration_rad_s2": self.ppf.acceleration_rad_s2,
            "avoid_bands_rad_s": [list(b) for b in self.ppf.avoid_bands_rad_s]})
        return json_safe(d)

    def figures(self) -> dict:
        """``{"stall", "velocity", "displacement", "max_jump"}: Figure`` for what the runs
        give, titled (``displacement``: each displacement_validation move's error against
        its velocity, with the unreliable band, as thesis Fig. 5-4).

        Bare :class:`matplotlib.figure.Figure` objects (``fig.savefig`` works; no pyplot
        state is touched, so a long pipeline does not collect open figures)."""
        from matplotlib.figure import Figure  # not pyplot: no global figure to close

        def new(size):
            fig = Figure(figsize=size)
            return fig, fig.add_subplot(1, 1, 1)

        figs = {}
        sv = self.values.get("stall_velocities_rad_s") or []
        if sv:
            fig, ax = new((6, 4))
            unc = self.extras.get("stall_uncertainties") or [0.0] * len(sv)
            ax.errorbar(range(1, len(sv) + 1), sv, yerr=unc, fmt="o", capsize=3,
                        label="set-point at loss of synchronism")
            if self.values.get("stall_velocity_rad_s") is not None:
                ax.axhline(self.values["stall_velocity_rad_s"], color="r", ls="--",
                           label="stall velocity (lowest)")
            if self.values.get("practical_max_velocity_rad_s") is not None:
                ax.axhline(self.values["practical_max_velocity_rad_s"], color="g", ls=":",
                           label="practical maximum")
            ax.set_xlabel("max_velocity run")
            ax.set_ylabel("velocity [rad/s]")
            fit_title(ax, f"{self.system}: stall velocity over the max_velocity runs")
            ax.legend(fontsize=8)
            figs["stall"] = fig
        fit = self.extras.get("velocity_fit")
        if fit is not None:
            fig, ax = new((6, 4))
            ax.plot(fit.setpoints_rad_s, fit.shortfalls_rad_s, "o", label="velocity_validation")
            x = np.linspace(0, float(np.max(fit.setpoints_rad_s)), 200)
            ax.plot(x, fit.shortfall(x), "-",
                    label=f"degree-{fit.degree} fit, R^2 = {fit.r_squared:.4f}")
            ax.set_xlabel("set-point [rad/s]")
            ax.set_ylabel("set-point - measured [rad/s]")
            fit_title(ax, f"{self.system}: velocity shortfall (thesis Fig. 5-7)")
            ax.legend(fontsize=8)
            figs["velocity"] = fig
        moves = [m for m in self.extras.get("displacement") or [] if m[1] is not None]
        if moves:
            fig, ax = new((6, 4))
            for outcome, style in (("perfect", "o"), ("fails", "x")):
                pts = [(v, err) for v, err, o in moves if (o == "perfect") == (
                    outcome == "perfect")]
                if pts:
                    ax.plot(*zip(*pts, strict=True), style, label=outcome)
            bands = self.values.get("displacement_bands") or {}
            if bands.get("unreliable_rad_s"):
                ax.axvspan(*bands["unreliable_rad_s"], color="0.85", label="unreliable")
            ax.set_yscale("symlog", linthresh=1.0)
            ax.set_xlabel("velocity [rad/s]")
            ax.set_ylabel("displacement error [steps]")
            fit_title(ax, f"{self.system}: displacement error vs velocity (thesis Fig. 5-4)")
            ax.legend(fontsize=8)
            figs["displacement"] = fig
        if self.jump_curve is not None and self.jump_curve.initial_velocity_rad_s.size:
            fig, ax = new((7, 4.5))
            self.jump_curve.plot(ax)
            fit_title(ax, f"{self.system}: max jump vs initial velocity")
            ax.legend(fontsize=8)
            figs["max_jump"] = fig
        return figs


def summarise_system(system: str, run_dicts: Sequence[Mapping], *, rig=None,
                     margin: float = 0.05) -> SystemSummary:
    """Summarise one system's runs (dicts from :meth:`RunAnalysis.to_dict`).

    Parameters
    ----------
    system : {"motor", "drive"}
    run_dicts : sequence of mapping
        Per-run dicts; runs of other systems are ignored.
    rig : Rig, optional
        Recorded in the provenance.
    margin : float
        Practical maximum = ``(1 - margin)`` x stall velocity (thesis 5.2.1). [1]

    Returns
    -------
    SystemSummary
        ``to_dict()`` holds ``stall_velocity_rad_s`` (the lowest set-point at loss of
        synchronism over the max_velocity runs: a configuration must hold on every
        run; the thesis took the highest, 56.7 rad/s), ``stall_velocities_rad_s``,
        ``stall_velocity_spread_rad_s`` (max - min), ``practical_max_velocity_rad_s``,
        ``max_jump_curve`` (both bounds per initial velocity), ``max_jump_fit``,
        ``acceleration_rad_s_per_step`` (the safe jump over the PPF's range,
        :func:`safe_jump_for_range`), ``acceleration_range`` (how far the jump evidence
        reaches against the PPF's ``omega_max``), ``ppf_acceleration_evidence`` (the
        ppf_tuning runs used for the ramp's acceleration and those left out, with the
        reason) and ``acceleration_rad_s2``, ``dead_zone``,
        ``avoid_bands_rad_s``, ``controller_table``, ``best_controller``; ``ppf`` is
        None without a stall velocity.
    """
    if system not in SYSTEMS:
        raise ParameterError(f"system must be {' or '.join(map(repr, SYSTEMS))}, got {system!r}")
    if not 0 <= margin < 1:
        raise ParameterError(f"margin must be in [0, 1), got {margin}")
    runs = [r for r in run_dicts if isinstance(r, Mapping) and r.get("system") == system]
    values: dict = {"system": system, "n_runs": len(runs)}
    extras: dict = {}
    rules: dict = {}
    used: list = []
    values["dead_zone"] = None
    values["avoid_bands_rad_s"] = None

    # --- max velocity
    mv = [r for r in _runs(runs, "max_velocity") if r["result"].get("stalled")
          and r["result"].get("stall_velocity_rad_s") is not None]
    sv = [float(r["result"]["stall_velocity_rad_s"]) for r in mv]
    values["stall_velocities_rad_s"] = sv
    extras["stall_uncertainties"] = [r["result"].get("stall_velocity_uncertainty_rad_s") or 0.0
                                     for r in mv]
    values["measured_velocities_at_stall_rad_s"] = [
        r["result"].get("measured_velocity_at_stall_rad_s") for r in mv]
    stall = min(sv) if sv else None
    values["stall_velocity_rad_s"] = stall
    values["stall_velocity_spread_rad_s"] = (max(sv) - min(sv)) if sv else None
    values["practical_max_velocity_rad_s"] = None if stall is None else (1 - margin) * stall
    values["margin"] = margin
    if sv:
        used += [r.get("file") for r in mv]
        rules["stall_velocity"] = ("lowest set-point at loss of synchronism (pole slip) "
                                   f"over {len(sv)} max_velocity run(s); practical maximum "
                                   f"{100 * margin:g} % below it")

    # --- max jump
    ma = _runs(runs, "max_acceleration")
    curve = None
    if ma:
        curve = max_jump_curve([r["result"]["initial_velocity_rad_s"] for r in ma],
                               [r["result"]["jump_rad_s"] for r in ma],
                               [bool(r["result"]["survived"]) for r in ma])
        values["max_jump_curve"] = curve.to_rows()
        values["max_jump_fit"] = {"degree": curve.degree,
                                  "coefficients": list(curve.coefficients),
                                  "confidence": curve.confidence, "rule": curve.rule}
        values["acceleration_rad_s_per_step"] = curve.safe_jump_rad_s
        used += [r.get("file") for r in ma]
        rules["acceleration"] = curve.rule
        om_ppf = values["practical_max_velocity_rad_s"]
        if om_ppf is not None:
            jump, binding = safe_jump_for_range(curve.initial_velocity_rad_s,
                                                curve.max_survived_jump_rad_s, om_ppf)
            values["acceleration_rad_s_per_step"] = jump
            none_at = [float(v) for v, x in zip(curve.initial_velocity_rad_s,
                                                 curve.max_survived_jump_rad_s, strict=True)
                       if np.isnan(x) and v < om_ppf]
            ok_s = np.isfinite(curve.max_survived_jump_rad_s)
            reach = float(np.max(curve.initial_velocity_rad_s[ok_s]
                                 + curve.max_survived_jump_rad_s[ok_s])) if ok_s.any() else 0.0
            rules["acceleration"] = (
                "the largest jump safe from every measured initial velocity the ramp jumps "
                f"from (min(jump, omega_max - v0) <= survived jump, omega_max {om_ppf:.4g} "
                f"rad/s), limited at v0 = {binding} rad/s; points whose survived jump "
                "reaches the velocity ceiling limit nothing (the pull-out stalled them, "
                "not the jump)")
            if jump is None and none_at:
                rules["acceleration"] += (f"; no jump is shown safe: no max_acceleration "
                                          f"run survived from v0 = {none_at} rad/s (record "
                                          "smaller jumps there)")
            values["acceleration_range"] = {
                "measured_up_to_rad_s": reach, "ppf_omega_max_rad_s": om_ppf,
                "covers_ppf_range": bool(reach >= om_ppf - 1e-9),
                "binding_initial_velocities_rad_s": binding}
            if reach < om_ppf - 1e-9:
                rules["acceleration"] += (f"; measured only up to {reach:.4g} rad/s: the "
                                          f"PPF's range to {om_ppf:.4g} rad/s is beyond "
                                          "the evidence")
    else:
        values["max_jump_curve"] = None
        values["max_jump_fit"] = None
        values["acceleration_rad_s_per_step"] = None

    # --- PPF runs
    pt = _runs(runs, "ppf_tuning")
    values["ppf_runs"] = [{"omega_max_rad_s": r["result"].get("omega_max_rad_s"),
                           "measured_max_velocity_rad_s":
                               r["result"].get("measured_max_velocity_rad_s"),
                           "measured_acceleration_rad_s2":
                               r["result"].get("measured_acceleration_rad_s2"),
                           "stalled": r["result"].get("stalled"),
                           "k_ppf": r["result"].get("k_ppf")} for r in pt] or None
    survived_acc, acc_range, acc_used, acc_excluded = _acceleration_evidence(pt, stall, margin)
    if pt:
        values["ppf_acceleration_evidence"] = {
            "acceleration_rad_s2": survived_acc, "velocity_range_rad_s": acc_range,
            "runs_used": acc_used, "runs_excluded": acc_excluded}
        om_ppf = values["practical_max_velocity_rad_s"]
        if survived_acc is not None and acc_range is not None and om_ppf is not None \
                and acc_range < om_ppf - 1e-9:
            values["ppf_acceleration_evidence"]["note"] = (
                f"measured over +/-{acc_range:.4g} rad/s; the PPF runs to +/-{om_ppf:.4g} "
                "rad/s, beyond the evidence")
    used += [r.get("file") for r in pt]

    # --- apparatus validation
    dv = _runs(runs, "daq_validation")
    values["largest_clean_daq_rate_hz"] = largest_clean_rate(dv) if dv else None
    dp = _runs(runs, "displacement_validation")
    values["displacement_bands"] = (displacement_bands(
        [r["result"]["velocity_rad_s"] for r in dp], [r["result"]["outcome"] for r in dp])
        if dp else None)
    if dp:
        extras["displacement"] = [(r["result"]["velocity_rad_s"], r["result"].get("error_steps"),
                                   r["result"]["outcome"]) for r in dp]
    # runs whose rotor lost synchronism measure the stall, not the firmware's shortfall
    vv = [r for r in _runs(runs, "velocity_validation") if r["result"].get("in_step", True)]
    values["velocity_fit"] = None
    if len(vv) >= 3:
        fit = velocity_shortfall_fit([r["result"]["setpoint_velocity_rad_s"] for r in vv],
                                     [r["result"]["shortfall_rad_s"] for r in vv])
        values["velocity_fit"] = {"coefficients": list(fit.coefficients),
                                  "degree": fit.degree, "r_squared": fit.r_squared,
                                  "rule": fit.rule,
                                  "form": "shortfall = sum_k c_k v^k, k = 1..degree"}
        extras["velocity_fit"] = fit

    # --- rotor from single steps
    ss = _runs(runs, "single_step")
    values["rotor"] = None
    if ss:
        keys = ("natural_frequency_hz", "damping_ratio", "rotor_inertia_kg_m2",
                "viscous_damping_nm_s_per_rad")
        values["rotor"] = {k: float(np.mean([r["result"][k] for r in ss])) for k in keys}
        values["rotor"]["runs"] = len(ss)

    # --- vibration: resonances and bands
    vs = _runs(runs, "vibration_sweep")
    bands = []
    res_v = []
    for r in vs:
        bands += [tuple(b) for b in (r["result"].get("avoid_bands_rad_s") or [])]
        res_v += list(r["result"].get("resonant_velocities_rad_s") or [])
    values["avoid_bands_rad_s"] = union_bands(bands) if vs else None
    values["resonant_velocities_rad_s"] = sorted(res_v) if vs else None

    # --- dead-zone: the lowest reliable velocity is evidence; the dead zone itself comes
    # from its purpose (the closed loop's chatter), once the controller is known
    reliable = None
    if dp:
        reliable = dead_zone(
            [r["result"]["velocity_rad_s"] for r in dp], [r["result"]["outcome"] for r in dp],
            values["practical_max_velocity_rad_s"], values["avoid_bands_rad_s"] or [])

    # --- controllers (thesis Tables 5-6 to 5-9)
    sr = _runs(runs, "step_response")
    values["controller_table"] = None
    values["best_controller"] = None
    if sr:
        from .step_response import best_controller, controller_table

        values["controller_table"] = json_safe(controller_table(sr).to_dict("records"))
        best = best_controller(sr)
        values["best_controller"] = None if best is None else BestController.from_mapping(best)

    if stall is not None or sr:  # a PPF to configure, or a controller to configure it for
        values["dead_zone"] = DeadZone.from_mapping(_closed_loop_dead_zone(
            values.get("best_controller"), rig, values["practical_max_velocity_rad_s"],
            reliable))
        rules["dead_zone"] = values["dead_zone"]["criterion"]

    ppf = None
    values["acceleration_rad_s2"] = None
    if stall is not None:
        om = values["practical_max_velocity_rad_s"]
        alpha_rate, why = choose_alpha_rate(om, safe_jump_rad_s=values[
            "acceleration_rad_s_per_step"], max_acceleration_rad_s2=survived_acc)
        if curve is not None and values["acceleration_rad_s_per_step"] is None:
            why += ("; the max_acceleration runs show no safe jump over the PPF's range, "
                    "so they do not constrain it")
        rules["alpha_rate"] = why
        dz_counts = values["dead_zone"]["counts"]
        # the ramp's acceleration for a full-scale reversal: the PPF's own formula
        accel = PpfConfig(omega_max_rad_s=om, alpha_rate=alpha_rate, k_ppf=1.0,
                          ramp_period_s=RAMP_PERIOD_S).ramp_acceleration_rad_s2()
        values["acceleration_rad_s2"] = accel
        bands = values["avoid_bands_rad_s"] or []
        rules["omega_max"] = ("full scale = practical maximum (K_PPF = 1): no control "
                              "signal can command more")
        prov = {"system": system, "rig": getattr(rig, "name", None),
                "rig_file": getattr(rig, "path", None),
                "runs": [u for u in used if u], "rules": rules}
        ppf = PpfConfig(omega_max_rad_s=om, alpha_rate=alpha_rate,
                        dead_zone=float(min(dz_counts, FULL_SCALE - 1)), k_ppf=1.0,
                        ramp_period_s=RAMP_PERIOD_S, system=system,
                        practical_max_velocity_rad_s=om,
                        acceleration_rad_s_per_step=values["acceleration_rad_s_per_step"],
                        acceleration_rad_s2=accel,
                        avoid_bands_rad_s=tuple(tuple(b) for b in bands), provenance=prov)
    values["rules"] = rules
    return SystemSummary(system, values, ppf, curve, extras)
