"""Calibrate the rig's twin to what a campaign measured.

The parameters of a rig that a user cannot look up in a datasheet (the rotor's viscous
damping, the detent torque, the effective phase current the driver delivers, the rotor
and load inertia, the screw bearings' viscous damping) are fitted so that the simulated
twin reproduces measured :class:`Target` values: the single-step ring frequency and
damping, the stall velocity of each system, the max-jump curve, the velocity shortfall,
the displacement-validation bands and the low-speed band where the rotor cannot be held.
Each evaluation simulates the experiments that measure the targets (the firmware's own
programs, :func:`vibelab.drive.experiments.command_program`) on the candidate rig, many
runs at once through :func:`vibelab.drive.simulate_batch` (threads in this process, or the
process pool / Dask client that ``vibelab identify`` uses).

The stall velocity is not monotone in the damping (mid-band instability; a Hopf-type
cliff near 5e-3 N m s/rad on the thesis rig), and the jump and stall answers are
piecewise constant in the parameters, so the fit starts from a coarse scan of the whole
bounded box (a scrambled Sobol sample of the log-parameters) and refines the best few
points with a bounded least-squares descent whose Jacobian is a finite difference at a
step wider than the answers' resolution, then glides along the manifold the smooth
ring-down targets pin the parameters to. The uncertainty of each fitted value is the
Gauss-Newton covariance ``s^2 (J^T J)^-1`` of that Jacobian.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from types import MappingProxyType

import numpy as np

from .. import thesis_data
from ..drive import DriveParams, simulate_batch
from ..drive.experiments import (
    EXPERIMENT_PARAMS,
    MAX_VELOCITY_APPROACH,
    command_program,
    holds_target,
    jump_search,
)
from ..drive.sensors import encoder_counts
from ..errors import ConfigError, ParameterError
from ..identify.motor import ringdown_fit
from ..identify.validation import displacement_bands, steady_window
from ..io.manifests import load_rig, parse_rig, toml_value
from ..mechanics.stepper import STEPS_PER_ELECTRICAL_CYCLE
from ..rig import SYSTEMS, Rig

__all__ = [
    "Target",
    "Parameter",
    "PARAMETERS",
    "TARGET_NAMES",
    "ZOOM_WIDTHS",
    "FittedParameter",
    "TargetFit",
    "Calibration",
    "CalibrationWarning",
    "campaign_targets",
    "low_speed_band",
    "thesis_targets",
    "simulate_targets",
    "calibrate",
    "calibrated_rig_text",
]

#: The targets the twin can simulate: ``name: (needs "at", what "at" is, model
#: resolution)``. The resolution is what the simulated answer can tell apart (a
#: bisection's bracket, a fit's precision), added in quadrature to a target's sigma so
#: that a tiny measurement uncertainty does not ask the twin for more than it resolves.
TARGET_NAMES = MappingProxyType({
    # the mid-band stall is chaotic: a round-off change of the parameters (1e-16)
    # moved the thesis rig's motor stall from 37.11 to 37.78 rad/s, 1.8 %
    "stall_velocity_rad_s": (False, None, ("rel", 0.01)),
    "ring_frequency_hz": (False, None, ("rel", 0.005)),
    "ring_decay_ratio": (False, None, ("rel", 0.05)),
    "max_jump_rad_s": (True, "initial velocity [rad/s]", ("abs", 0.5)),
    "velocity_shortfall_rad_s": (True, "set-point [rad/s]", ("abs", 0.005)),
    "displacement_perfect_below_rad_s": (False, None, ("abs", 0.25)),
    "displacement_fails_above_rad_s": (False, None, ("abs", 0.25)),
    "low_speed_band_low_rad_s": (False, None, ("abs", 0.25)),
    "low_speed_band_high_rad_s": (False, None, ("abs", 0.25)),
})

#: Residual (in sigmas) given to a target the twin's run could not measure (a ring-down
#: too short to fit): worse than any measured miss, finite, so the fit moves away.
UNMEASURED_RESIDUAL = 1e3
#: Residual (in sigmas) of a band edge the twin's moves do not have (no low-speed band,
#: no perfect move below the first failure): a clear miss, on the scale of the grid's
#: resolution that is its sigma, not an unmeasurable run.
ABSENT_RESIDUAL = 3.0
#: The finest bisection of the twin's max-jump search: it bisects to the target's
#: sigma (half the measured bracket), at most 1 rad/s and at least this. [rad/s]
JUMP_TOLERANCE_FLOOR = 0.25
#: Half-widths (in the normalised log-parameters ``u``) of the scan's zoomed levels
#: about the best point so far.
ZOOM_WIDTHS = (0.15, 0.05)
#: The glide along the smooth targets' manifold (:func:`calibrate`): its first and its
#: finest step, in the normalised log-parameters ``u``.
GLIDE_STEPS = (0.2, 0.0125)
#: The targets whose answers are smooth in the parameters (the ring-down's fit), which
#: the glide keeps met while it moves.
_SMOOTH = ("ring_frequency_hz", "ring_decay_ratio")
#: A target is met when the twin is within this many (combined) sigmas of it.
MET_SIGMAS = 2.0
#: Lag, in full steps, at which a max_velocity ramp's run is stopped; the stall is the
#: first pole slip (4 full steps) past the pole held when the slow ramp starts.
_STOP_LAG_STEPS = 40.0
_SLIP_STEPS = float(STEPS_PER_ELECTRICAL_CYCLE)


# --------------------------------------------------------------------------- targets
@dataclass(frozen=True)
class Target:
    """One measured value the twin must reproduce.

    Parameters
    ----------
    name : str
        What is measured, the unit in the name (:data:`TARGET_NAMES`):
        ``stall_velocity_rad_s`` (the max_velocity ramp's set-point at the stall)
        [rad/s], ``ring_frequency_hz`` (single-step natural frequency) [Hz],
        ``ring_decay_ratio`` (its damping ratio ``zeta = sigma / omega_n``) [1],
        ``max_jump_rad_s`` (largest one-step jump survived from ``at``) [rad/s],
        ``velocity_shortfall_rad_s`` (set-point minus the steady measured velocity at
        the set-point ``at``) [rad/s], ``displacement_perfect_below_rad_s`` (every
        200-step displacement_validation move up to it ends within one full step of
        the command, thesis Fig. 5-4) [rad/s], ``displacement_fails_above_rad_s``
        (every such move from it on fails) [rad/s], ``low_speed_band_low_rad_s`` /
        ``low_speed_band_high_rad_s`` (the lowest / highest velocity whose move fails
        below one that is perfect: where the rotor cannot be held at low speed,
        :func:`low_speed_band`) [rad/s].
    system : str
        ``"motor"`` or ``"drive"``.
    value : float
        The measured value, in the unit of ``name``.
    sigma : float
        Its standard uncertainty (> 0), same unit.
    at : float, optional
        The initial velocity of a ``max_jump_rad_s`` or the set-point of a
        ``velocity_shortfall_rad_s`` [rad/s]; None for the others.
    source : str
        Where the value comes from (a run file, a thesis table).
    params : mapping, optional
        Parameters of the experiment the twin runs to measure it (e.g. the ramp of a
        max_velocity run); None: the thesis procedure's defaults. A displacement band's
        may hold ``velocities_rad_s``, the campaign's grid of moves [rad/s]: the twin
        then makes those moves (without: a 1 rad/s grid, each edge bisected).

    Raises
    ------
    ParameterError
        An unknown name or system, a value or sigma that is not finite, a sigma <= 0,
        ``at`` missing where the name needs it or given where it does not.
    """

    name: str
    system: str
    value: float
    sigma: float
    at: float | None = None
    source: str = ""
    params: Mapping | None = None

    def __post_init__(self):
        if self.name not in TARGET_NAMES:
            raise ParameterError(f"target name {self.name!r} is not one the twin simulates",
                                 hint=f"use one of {list(TARGET_NAMES)}")
        if self.system not in SYSTEMS:
            raise ParameterError(f"target {self.name}: system {self.system!r} is not "
                                 "'motor' or 'drive'", hint="set system to motor or drive")
        for what in ("value", "sigma"):
            v = getattr(self, what)
            if isinstance(v, bool) or not isinstance(v, int | float | np.floating) \
                    or not math.isfinite(v):
                raise ParameterError(f"target {self.name} ({self.system}): {what} must be "
                                     f"a finite number, got {v!r}",
                                     hint=f"give {what} in the unit of the name")
            object.__setattr__(self, what, float(v))
        if not self.sigma > 0:
            raise ParameterError(f"target {self.name} ({self.system}): sigma must be > 0, "
                                 f"got {self.sigma!r}",
                                 hint="give the measurement's standard uncertainty")
        needs_at, what_at, _ = TARGET_NAMES[self.name]
        if needs_at and self.at is None:
            raise ParameterError(f"target {self.name} ({self.system}) needs 'at', the "
                                 f"{what_at}", hint="e.g. at = 8.0")
        if not needs_at and self.at is not None:
            raise ParameterError(f"target {self.name} ({self.system}) takes no 'at'",
                                 hint="leave 'at' out")
        if self.at is not None:
            if isinstance(self.at, bool) or not isinstance(self.at, int | float | np.floating) \
                    or not (math.isfinite(self.at) and self.at >= 0):
                raise ParameterError(f"target {self.name} ({self.system}): at must be a "
                                     f"velocity >= 0 in rad/s, got {self.at!r}")
            object.__setattr__(self, "at", float(self.at))
        if self.params is not None:
            if not isinstance(self.params, Mapping):
                raise ParameterError(f"target {self.name}: params must be a mapping, got "
                                     f"{type(self.params).__name__}")
            object.__setattr__(self, "params", MappingProxyType(dict(self.params)))

    @classmethod
    def from_dict(cls, d: Mapping) -> Target:
        """A target from a mapping with the constructor's keys.

        Parameters
        ----------
        d : mapping
            ``name``, ``system``, ``value``, ``sigma`` (required), ``at``, ``source``,
            ``params`` (optional).

        Returns
        -------
        Target

        Raises
        ------
        ParameterError
            Not a mapping, a key missing or unknown, or a value the constructor refuses.
        """
        if not isinstance(d, Mapping):
            raise ParameterError(f"a target must be a mapping, got {type(d).__name__}",
                                 hint="give {'name': ..., 'system': ..., 'value': ..., "
                                      "'sigma': ...}")
        keys = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(d) - set(keys))
        missing = [k for k in ("name", "system", "value", "sigma") if k not in d]
        if unknown or missing:
            what = f"unknown key(s) {unknown}" if unknown else f"no {missing}"
            raise ParameterError(f"target {dict(d).get('name', '?')!r} has {what}",
                                 hint=f"a target's keys are {keys}")
        return cls(**dict(d))

    @property
    def label(self) -> str:
        """``name (system[, at X])``: the target in words."""
        at = "" if self.at is None else f" at {self.at:g} rad/s"
        return f"{self.name} ({self.system}{at})"

    def combined_sigma(self) -> float:
        """``sqrt(sigma^2 + r^2)`` with ``r`` the twin's resolution of this quantity.

        Returns
        -------
        float
            The scale of this target's residual, in the unit of its name.
        """
        kind, r = TARGET_NAMES[self.name][2]
        res = r * abs(self.value) if kind == "rel" else r
        return math.hypot(self.sigma, res)

    def to_dict(self) -> dict:
        """The target as a JSON-ready dict (the constructor's keys)."""
        # not dataclasses.asdict: it deep-copies the params' read-only mapping, which
        # cannot be copied
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["params"] = None if self.params is None else dict(self.params)
        return d


def _number(x):
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _load_results(results) -> dict:
    import json

    if isinstance(results, str | Path):
        p = Path(results)
        if p.is_dir():
            p = p / "results.json"
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise ConfigError(f"cannot read the identification results "
                              f"({exc.strerror or exc})", path=str(p),
                              hint="give an identify output folder (vibelab identify DIR "
                                   "--out OUT) or its results.json") from None
        try:
            results = json.loads(text)
        except ValueError as exc:
            raise ConfigError(f"not a JSON file ({exc})", path=str(p),
                              hint="give the results.json that vibelab identify wrote") \
                from None
    if not isinstance(results, Mapping):
        raise ParameterError(f"results must be a mapping or a path, got "
                             f"{type(results).__name__}",
                             hint="pass results.json's path or its parsed content")
    return dict(results)


def campaign_targets(results, campaign=None) -> list[Target]:
    """The targets an identification measured, with its own uncertainties.

    Parameters
    ----------
    results : str, os.PathLike or mapping
        ``vibelab identify``'s output folder or ``results.json`` (its path, or the
        parsed mapping with ``"runs"`` and ``"systems"``), or just the ``"systems"``
        summaries (a mapping of system to summary).
    campaign : str, os.PathLike or Campaign, optional
        The campaign identified (its folder or ``runs.toml``): each target's run
        parameters (a max_velocity ramp's rate, a jump's holds) are then the runs', so
        the twin runs the same experiments. None: the runs' ``params`` in ``results``
        where given, else the thesis procedure's defaults.

    Returns
    -------
    list of Target
        Per system: ``stall_velocity_rad_s`` (the lowest stall identified on a
        max_velocity ramp, as the summary takes it; sigma the identification's
        uncertainty and the spread of the ramps), ``ring_frequency_hz`` and
        ``ring_decay_ratio`` (mean of the single_step runs; sigma the fit's standard
        error and their spread), ``max_jump_rad_s`` per initial velocity of the
        max-jump curve (sigma half the bracket between the largest survived and the
        smallest stalled jump), ``velocity_shortfall_rad_s`` per velocity_validation
        set-point in step (sigma one encoder count over the averaging window),
        ``displacement_perfect_below_rad_s`` and ``displacement_fails_above_rad_s``
        of the displacement_validation runs (the identification's rule, on their grid
        of velocities, which the targets' params carry; sigma half the grid's gap at
        the edge) and, where moves fail below a perfect one, the low-speed band's
        ``low_speed_band_low_rad_s`` and ``low_speed_band_high_rad_s``
        (:func:`low_speed_band`; sigma half the gap to the perfect move beyond each
        edge). Only what the results hold.

    Raises
    ------
    ConfigError
        A path that cannot be read or is not JSON.
    ParameterError
        ``results`` of the wrong type, or results holding no target at all.
    """
    doc = _load_results(results)
    if "systems" in doc or "runs" in doc:
        systems = doc.get("systems") or {}
        runs = doc.get("runs") or []
    else:
        systems, runs = doc, []
    if campaign is not None:
        from ..io.manifests import load_runs
        from ..rig import Campaign

        if not isinstance(campaign, Campaign):
            p = Path(campaign)
            campaign = load_runs(p / "runs.toml" if p.is_dir() else p, allow_outside=True)
        by_file = {str(spec.file): dict(spec.params) for spec in campaign}
        runs = [{**r, "params": by_file[str(r.get("file"))]}
                if isinstance(r, Mapping) and str(r.get("file")) in by_file else r
                for r in runs]
    targets: list[Target] = []
    ok = [r for r in runs if isinstance(r, Mapping) and r.get("status") == "ok"
          and isinstance(r.get("result"), Mapping)]
    for system in SYSTEMS:
        mine = [r for r in ok if r.get("system") == system]
        summary = systems.get(system) if isinstance(systems, Mapping) else None
        summary = summary if isinstance(summary, Mapping) else {}
        # stall: the lowest ramp (the summary's rule), with its run's parameters
        ramps = [r for r in mine if r.get("experiment") == "max_velocity"
                 and r["result"].get("stalled") and _number(r["result"].get(
                     "stall_velocity_rad_s"))]
        stall = summary.get("stall_velocity_rad_s")
        if ramps:
            best = min(ramps, key=lambda r: r["result"]["stall_velocity_rad_s"])
            values = [r["result"]["stall_velocity_rad_s"] for r in ramps]
            u = best["result"].get("stall_velocity_uncertainty_rad_s")
            u = u if _number(u) else 0.0
            spread = float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
            targets.append(Target(
                "stall_velocity_rad_s", system, float(best["result"]["stall_velocity_rad_s"]),
                max(math.hypot(u, spread), 1e-3), source=str(best.get("file", "")),
                params=_run_params(best, "max_velocity")))
        elif _number(stall):
            targets.append(Target("stall_velocity_rad_s", system, float(stall),
                                  max(0.01 * stall, 1e-3), source="summary"))
        # ring-down
        rings = [r for r in mine if r.get("experiment") == "single_step"
                 and _number(r["result"].get("natural_frequency_hz"))]
        if rings:
            f = np.array([r["result"]["natural_frequency_hz"] for r in rings])
            fs = np.array([r["result"].get("natural_frequency_std_hz") for r in rings],
                          dtype=float)
            z = np.array([r["result"].get("damping_ratio") for r in rings], dtype=float)
            zs = np.array([r["result"].get("damping_ratio_std") for r in rings], dtype=float)
            src = ", ".join(str(r.get("file", "")) for r in rings)
            sf = math.hypot(_rms(fs), float(np.std(f, ddof=1)) if f.size > 1 else 0.0)
            targets.append(Target("ring_frequency_hz", system, float(np.mean(f)),
                                  max(sf, 1e-3 * float(np.mean(f))), source=src,
                                  params=_run_params(rings[0], "single_step")))
            if np.all(np.isfinite(z)) and np.mean(z) > 0:
                sz = math.hypot(_rms(zs), float(np.std(z, ddof=1)) if z.size > 1 else 0.0)
                targets.append(Target("ring_decay_ratio", system, float(np.mean(z)),
                                      max(sz, 0.02 * float(np.mean(z))), source=src,
                                      params=_run_params(rings[0], "single_step")))
        # max-jump curve
        jumps = {r["result"].get("initial_velocity_rad_s"): r for r in mine
                 if r.get("experiment") == "max_acceleration"}
        for pt in summary.get("max_jump_curve") or []:
            if not isinstance(pt, Mapping):
                continue
            v0, jump = pt.get("initial_velocity_rad_s"), pt.get("max_survived_jump_rad_s")
            if not (_number(v0) and _number(jump)):
                continue
            hi = pt.get("min_stalled_jump_rad_s")
            sigma = 0.5 * (hi - jump) if _number(hi) and hi > jump else 0.5
            run = jumps.get(v0)
            targets.append(Target("max_jump_rad_s", system, float(jump), max(sigma, 0.05),
                                  at=float(v0), source="max_jump_curve",
                                  params=None if run is None else
                                  _run_params(run, "max_acceleration")))
        # displacement-validation bands, on the campaign's grid of velocities
        targets += _displacement_targets(system, [r for r in mine if r.get("experiment")
                                                  == "displacement_validation"])
        # velocity shortfall
        for r in mine:
            if r.get("experiment") != "velocity_validation":
                continue
            res = r["result"]
            sp, short = res.get("setpoint_velocity_rad_s"), res.get("shortfall_rad_s")
            win = res.get("window_s")
            if not (_number(sp) and _number(short)) or not res.get("in_step", True):
                continue
            span = (win[1] - win[0]) if isinstance(win, Sequence) and len(win) == 2 else 0.5
            q = 2 * math.pi / 2400.0  # one count of the thesis's 600 PPR X4 encoder
            targets.append(Target("velocity_shortfall_rad_s", system, float(short),
                                  q / max(span, 1e-3), at=float(sp),
                                  source=str(r.get("file", "")),
                                  params=_run_params(r, "velocity_validation")))
    if not targets:
        raise ParameterError("the identification results hold no target the twin can "
                             "simulate (no stall, ring-down, max-jump or velocity "
                             "validation result)",
                             hint="identify a campaign with max_velocity, single_step, "
                                  "max_acceleration or velocity_validation runs")
    return targets


def low_speed_band(velocities_rad_s, held) -> tuple | None:
    """The low-speed band of a grid of moves: where the rotor cannot be held below
    velocities where it can.

    Parameters
    ----------
    velocities_rad_s : sequence of float
        The moves' velocities. [rad/s]
    held : sequence of bool
        Whether each move ended perfect (displacement_validation's rule).

    Returns
    -------
    tuple of float or None
        ``(lowest, highest)`` failing velocity below the highest perfect move (one band
        from the lowest to the highest, as the twin check merges its low-speed bands)
        [rad/s]; None when no move fails below a perfect one.

    Notes
    -----
    A move that fails above every perfect one is the high-speed limit
    (``fails_above_rad_s`` of :func:`vibelab.identify.validation.displacement_bands`),
    not a low-speed band.
    """
    v = np.asarray(velocities_rad_s, dtype=np.float64)
    ok = np.asarray(held, dtype=bool)
    order = np.argsort(v, kind="stable")
    v, ok = v[order], ok[order]
    if not ok.any():
        return None
    top = int(np.flatnonzero(ok)[-1])
    bad = np.flatnonzero(~ok[:top])
    if not bad.size:
        return None
    return (float(v[bad[0]]), float(v[bad[-1]]))


def _displacement_targets(system: str, runs: Sequence[Mapping]) -> list[Target]:
    """``displacement_perfect_below_rad_s`` / ``displacement_fails_above_rad_s`` of a
    system's displacement_validation runs (:func:`vibelab.identify.validation.
    displacement_bands`), the grid of velocities in the targets' params.

    The sigma is the grid's resolution at the edge: an edge on the grid's velocity
    ``v_i`` stands for a true edge between ``v_i`` and its neighbour across the band
    boundary (the next velocity for perfect below, the previous for fails above; the
    other neighbour where the edge ends the grid), so half that gap."""
    runs = [r for r in runs if _number(r["result"].get("velocity_rad_s"))
            and r["result"].get("outcome") in ("perfect", "fails")]
    if not runs:
        return []
    v = [float(r["result"]["velocity_rad_s"]) for r in runs]
    grid = sorted(set(v))
    bands = displacement_bands(v, [r["result"]["outcome"] for r in runs])
    params = {k: val for k, val in (_run_params(runs[0], "displacement_validation")
                                    or {}).items() if k != "velocity_rad_s"}
    params["velocities_rad_s"] = tuple(grid)
    src = ", ".join(str(r.get("file", "")) for r in runs)
    out = []
    for name, key, side in (("displacement_perfect_below_rad_s", "perfect_below_rad_s", 1),
                            ("displacement_fails_above_rad_s", "fails_above_rad_s", -1)):
        edge = bands[key]
        if edge is None:
            continue
        i = grid.index(edge)
        j = i + side if 0 <= i + side < len(grid) else i - side
        gap = abs(grid[j] - grid[i]) if 0 <= j < len(grid) else 0.0
        out.append(Target(name, system, edge, max(0.5 * gap, 0.05), source=src,
                          params=params))
    held = [r["result"]["outcome"] == "perfect" for r in runs]
    band = low_speed_band(v, held)
    if band is not None:
        # each edge is known to half the gap to the perfect move beyond it (the lower
        # edge on the grid's first velocity: to half that velocity, from rest)
        ok = sorted(x for x, h in zip(v, held, strict=True) if h)
        below = [x for x in ok if x < band[0]]
        above = [x for x in ok if x > band[1]]
        s_lo = 0.5 * (band[0] - below[-1]) if below else 0.5 * band[0]
        s_hi = 0.5 * (above[0] - band[1])
        for name, edge, sig in (("low_speed_band_low_rad_s", band[0], s_lo),
                                ("low_speed_band_high_rad_s", band[1], s_hi)):
            out.append(Target(name, system, edge, max(sig, 0.05), source=src,
                              params=params))
    return out


def _rms(x) -> float:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if x.size else 0.0


def _run_params(run: Mapping, experiment: str) -> dict | None:
    """The experiment's parameters of a run entry (results.json keeps them in the
    result where it keeps them at all)."""
    p = run.get("params")
    if isinstance(p, Mapping):
        valid = EXPERIMENT_PARAMS[experiment]
        return {k: v for k, v in p.items() if k in valid} or None
    return None


def thesis_targets() -> list[Target]:
    """The thesis's published measurements as targets.

    Returns
    -------
    list of Target
        One per entry of ``vibelab.thesis_data.CALIBRATION_TARGETS`` (stall velocities,
        the max-jump tables, the ring frequencies ... with their sources) whose name
        the twin simulates (:data:`TARGET_NAMES`); the others are left out with a
        :class:`CalibrationWarning` naming them.

    Raises
    ------
    ParameterError
        ``vibelab.thesis_data`` holds no ``CALIBRATION_TARGETS`` (yet), or an entry the
        constructor refuses.
    """
    entries = getattr(thesis_data, "CALIBRATION_TARGETS", None)
    if not entries:
        raise ParameterError("vibelab.thesis_data has no CALIBRATION_TARGETS",
                             hint="calibrate to a campaign instead: vibelab calibrate DIR "
                                  "--rig R --out OUT")
    known = [d for d in entries if isinstance(d, Mapping) and d.get("name") in TARGET_NAMES]
    left = sorted({str(d.get("name")) for d in entries if isinstance(d, Mapping)}
                  - set(TARGET_NAMES))
    if left:
        warnings.warn(CalibrationWarning(
            f"the twin does not simulate the thesis targets {left}: left out of the fit "
            f"(it simulates {list(TARGET_NAMES)})"), stacklevel=2)
    if not known:
        raise ParameterError("none of the thesis's CALIBRATION_TARGETS is one the twin "
                             "simulates", hint=f"the twin simulates {list(TARGET_NAMES)}")
    return [Target.from_dict(d) for d in known]


class CalibrationWarning(UserWarning):
    """A target given that the twin cannot simulate (left out of the fit)."""


# --------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class Parameter:
    """A rig value the calibration may fit, its rig.toml key and its plausible range.

    Parameters
    ----------
    name : str
        The :class:`~vibelab.drive.DriveParams` field.
    section, key : str
        Where rig.toml holds it (``[section] key``).
    bounds : callable
        ``bounds(rig) -> (lower, upper)`` in the field's SI unit.
    source : str
        Why those bounds.
    systems : tuple of str
        The systems whose runs it changes.
    """

    name: str
    section: str
    key: str
    bounds: Callable
    source: str
    systems: tuple = SYSTEMS

    def start(self, rig: Rig) -> float:
        """The rig's value (or the simulator's documented default) of this field.

        Parameters
        ----------
        rig : Rig
            The rig to calibrate.

        Returns
        -------
        float
            ``DriveParams.from_rig(rig)``'s value, in SI.
        """
        system = "drive" if rig.screw is not None else "motor"
        return float(getattr(DriveParams.from_rig(rig, system), self.name))


def _holding(rig):
    return DriveParams.from_rig(rig, "motor").holding_torque_nm


def _default(name):
    return {f.name: f.default for f in dataclasses.fields(DriveParams)}[name]


#: The parameters a user cannot look up, with their bounds and the bounds' sources.
PARAMETERS = MappingProxyType({p.name: p for p in (
    Parameter("motor_viscous_nm_s_per_rad", "motor", "damping_nm_s_per_rad",
              lambda rig: (2e-6, 2e-2),
              "from a tenth of the rotor bearings' SKF friction (2.1e-5 N m s/rad, "
              "docs/simulator.md section 4) to twice the thesis's own Cm = 0.01 "
              "(Appendix code): bearings alone up to bearings plus a large iron loss"),
    Parameter("detent_torque_nm", "motor", "detent_torque_nm",
              lambda rig: (0.01 * _holding(rig), 0.15 * _holding(rig)),
              "1-15 % of the holding torque: Zribi & Chiasson (1991) give 5-10 % for "
              "hybrid steppers, widened by half on each side"),
    Parameter("current_a", "driver", "current_a",
              lambda rig: (0.25 * rig.motor.rated_current_a,
                           1.2 * rig.motor.rated_current_a),
              "0.25-1.2 x the rated current: a chopper driver set below the rating "
              "(TB6560AHQ selector down to 20 %) up to its maximum (TB6560AHQ 3.5 A, "
              "1.17 x a 3 A motor)"),
    Parameter("rotor_inertia_kg_m2", "motor", "rotor_inertia_kg_m2",
              lambda rig: (0.5 * _rig_value(rig, "rotor_inertia_kg_m2"),
                           4.0 * _rig_value(rig, "rotor_inertia_kg_m2")),
              "0.5-4 x the rig's (or the assumed 4.8e-5 kg m^2): NEMA 23 datasheets of "
              "2-3 N m motors give 260-800 g cm^2; a coupling or pulley on the shaft adds"),
    Parameter("carriage_mass_kg", "screw", "carriage_mass_kg",
              lambda rig: (0.25 * _rig_value(rig, "carriage_mass_kg"),
                           4.0 * _rig_value(rig, "carriage_mass_kg")),
              "0.25-4 x the rig's carriage + nut + payload (the load inertia on the "
              "screw, M (lead / 2 pi)^2): an unweighed carriage is known to a factor of "
              "a few", systems=("drive",)),
    Parameter("screw_bearing_viscous_nm_s_per_rad", "screw", "bearing_viscous_nm_s_per_rad",
              lambda rig: (1e-4, 4e-2),
              "1e-4 to 4e-2 N m s/rad, the forward scan of docs/simulator.md section 7.8 "
              "(start: the assumed 5e-4): no catalogue gives a viscous C_BB (thesis eq. "
              "3.3) for the nut, seals and bearings; 4e-2 is 2.5 N m (160 W) of drag at "
              "the thesis's 62.85 rad/s, past any plausible bench", systems=("drive",)),
)})


def _rig_value(rig: Rig, name: str) -> float:
    system = "drive" if rig.screw is not None else "motor"
    v = getattr(DriveParams.from_rig(rig, system), name)
    if v is None:
        raise ParameterError(f"the rig gives no {name} to bound the calibration of",
                             path=rig.path, hint="give it in the rig.toml")
    return float(v)


# --------------------------------------------------------------------------- the twin's runs
_PROGRAM_CACHE: dict = {}


def _program(experiment: str, params: Mapping, rig: Rig):
    """The firmware's pulses of a run (they depend on the pulse angle only, not on the
    physics: cached across the parameter sets of a fit)."""
    key = (experiment, tuple(sorted(params.items())), rig.motor.steps_per_rev,
           int(rig.driver.microsteps))
    hit = _PROGRAM_CACHE.get(key)
    if hit is None:
        if len(_PROGRAM_CACHE) > 4096:
            _PROGRAM_CACHE.clear()
        pulses, t_end, _ = command_program(experiment, params, rig)
        hit = _PROGRAM_CACHE[key] = (pulses, float(t_end))
    return hit


def _setpoint_at(pulses, t: float) -> float:
    k = int(np.searchsorted(pulses.command_times, t, side="right")) - 1
    return float(pulses.command_velocity[max(k, 0)])


def _stall(drive, target: Target, rig: Rig):
    """Generator: the set-point at the stall of a max_velocity ramp. [rad/s]"""
    p = {**EXPERIMENT_PARAMS["max_velocity"], **MAX_VELOCITY_APPROACH[target.system],
         **dict(target.params or {})}
    pulses, t_end = _program("max_velocity", p, rig)
    (traj,) = yield [(drive, pulses.to_schedule(), t_end, rig.daq.rate_hz, _STOP_LAG_STEPS)]
    lag = (traj.commanded_angle - traj.motor_angle) / drive.step_angle_rad
    v0 = p["start_velocity_rad_s"]
    # the slow ramp starts where the set-point reaches the start velocity; a slip on
    # the approach that locks in again (the drive's low-speed resonance) is not the stall
    hit = np.flatnonzero(pulses.command_velocity >= v0 - 1e-9)
    t_ramp = float(pulses.command_times[hit[0]]) if hit.size else 0.0
    k0 = int(np.searchsorted(traj.t, t_ramp))
    if k0 >= traj.t.size:  # lost on the approach, and never locked in again
        k0 = 0
    pole = _SLIP_STEPS * round(float(lag[k0]) / _SLIP_STEPS)
    over = np.flatnonzero(np.abs(lag[k0:] - pole) >= _SLIP_STEPS - 1e-9)
    if over.size == 0:  # never stalled: the ramp's end set-point bounds it below
        return float(p["end_velocity_rad_s"])
    return _setpoint_at(pulses, float(traj.t[k0 + over[0]]))


def _ring(drive, target: Target, rig: Rig):
    """Generator: ``(natural frequency [Hz], damping ratio [1])`` of a single step."""
    p = {**EXPERIMENT_PARAMS["single_step"], **dict(target.params or {})}
    pulses, t_end = _program("single_step", p, rig)
    (traj,) = yield [(drive, pulses.to_schedule(), t_end, 20000.0, None)]
    sel = traj.t >= p["step_time_s"]
    rho = (-1.0 if drive.microsteps == 1 else 1.0) * drive.detent_torque_nm \
        / drive.peak_static_torque_nm
    angle, q = _encoder(traj.motor_angle, rig)
    try:
        # a candidate far from the bench can ring oddly: scipy's trust-region solver
        # inside the fit then warns of 0/0 steps; the fit's answer (or its refusal) is
        # what counts here, not a warning to the user about a rig they did not give
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            try:
                fit = ringdown_fit(traj.t[sel], angle[sel], quantum_rad=q,
                                   rotor_teeth=drive.rotor_teeth, detent_ratio=rho)
            except ParameterError:
                if q is None:
                    raise
                # a ring too small for the encoder's counts (a light rotor): the true
                # angle's, so that the fit sees a continuous answer, not a hole
                fit = ringdown_fit(traj.t[sel], traj.motor_angle[sel],
                                   rotor_teeth=drive.rotor_teeth, detent_ratio=rho)
    except ParameterError:
        return (float("nan"), float("nan"))
    return (fit.natural_frequency_hz, fit.damping_ratio)


def _jump_tolerance(target: Target, coarsest_rad_s: float = 1.0) -> float:
    """The bisection tolerance of the twin's max-jump search for ``target``: its sigma,
    within ``[JUMP_TOLERANCE_FLOOR, coarsest_rad_s]``. [rad/s]"""
    return min(coarsest_rad_s, max(JUMP_TOLERANCE_FLOOR, target.sigma))


def _jump(drive, target: Target, rig: Rig, tolerance_rad_s: float = 1.0,
          limit_rad_s: float = 150.0):
    """Generator: the largest jump survived from ``target.at``, searched by
    :func:`vibelab.drive.experiments.jump_search` (as :func:`vibelab.drive.max_jump`),
    each trial yielded for the batch. [rad/s]"""
    base = {**EXPERIMENT_PARAMS["max_acceleration"], **dict(target.params or {})}
    base.pop("target_velocity_rad_s", None)
    v0 = target.at
    hold = base["hold_target_s"]

    def trial(v1):
        pulses, _ = _program("max_acceleration",
                             {**base, "initial_velocity_rad_s": v0,
                              "target_velocity_rad_s": v1}, rig)
        return (drive, pulses.to_schedule(), pulses.t_end, rig.daq.rate_hz, None)

    def held(traj):
        return holds_target(traj.t, traj.commanded_angle, traj.motor_angle, hold,
                            drive.step_angle_rad)

    # the bisection resolves the target's own bracket (a campaign's 1 rad/s grid: 0.5),
    # not coarser: a twin quantised at 1 rad/s misses a 1 rad/s-grid target by 1.4 sigma
    # at random, and a fit cannot tell two rigs apart closer than that
    tol = _jump_tolerance(target, tolerance_rad_s)
    search = jump_search(v0, limit_rad_s=limit_rad_s, tolerance_rad_s=tol)
    try:
        v = next(search)
        while True:
            (traj,) = yield [trial(v)]
            v = search.send(held(traj))
    except StopIteration as done:
        lo, _ = done.value
    return 0.0 if lo is None else lo - v0


def _encoder(angle, rig: Rig):
    """The angle as the rig's motor encoder reports it (counts, back in rad) and its
    quantum [rad]; the true angle and None without an encoder in the rig."""
    ch = rig.channels.get("motor_angle")
    cpr = getattr(ch, "counts_per_rev", None)
    if not cpr:
        return np.asarray(angle, dtype=np.float64), None
    q = 2 * math.pi / cpr
    return encoder_counts(angle, cpr) * q, q


def _shortfall(drive, target: Target, rig: Rig):
    """Generator: set-point minus the encoder's mean velocity over the steady window
    the identification uses (:func:`vibelab.identify.validation.steady_window`). [rad/s]"""
    p = {**EXPERIMENT_PARAMS["velocity_validation"], **dict(target.params or {}),
         "velocity_rad_s": target.at}
    pulses, t_end = _program("velocity_validation", p, rig)
    (traj,) = yield [(drive, pulses.to_schedule(), t_end, rig.daq.rate_hz, None)]
    k = np.searchsorted(pulses.command_times, traj.t, side="right") - 1
    setpoint = np.where(k >= 0, pulses.command_velocity[np.maximum(k, 0)], 0.0)
    angle, q = _encoder(traj.motor_angle, rig)
    try:
        i0, i1 = steady_window(traj.t, angle, setpoint, quantum_rad=q)
    except ParameterError:
        return float("nan")
    v = (angle[i1 - 1] - angle[i0]) / (traj.t[i1 - 1] - traj.t[i0])
    return float(setpoint[i1 - 1] - v)


def _displacement(drive, target: Target, rig: Rig, step_rad_s: float = 1.0,
                  tolerance_rad_s: float = 0.25, top_rad_s: float | None = None):
    """Generator: ``(perfect below, fails above, low-speed band's low and high edge)``
    of the displacement_validation moves [rad/s] (:func:`low_speed_band`; NaN where
    there is none), each move judged by :func:`vibelab.identify.validation.
    displacement_validation`'s rule (within one full step of the command, on the
    encoder's counts) and the bands by :func:`vibelab.identify.validation.
    displacement_bands`' rule.

    With ``velocities_rad_s`` in the target's params (a campaign's grid), the moves are
    those velocities, as the campaign ran them: an edge the rule leaves undefined is
    NaN. Without (a published band), a 1 rad/s grid from 1 rad/s, then each edge bisected
    to ``tolerance_rad_s``: the first failure (perfect below: the last velocity held
    before it; 0 when the first move fails) and the last perfect move (fails above: the
    first velocity failing after it; the grid's top when none fails); the low-speed band
    on the 1 rad/s grid. The grid's top is ``top_rad_s`` (:func:`_displacement_top`, from
    every band target the moves serve; None: from ``target`` alone). [rad/s]"""
    p = {**EXPERIMENT_PARAMS["displacement_validation"], **dict(target.params or {})}
    p.pop("velocity_rad_s", None)
    given = p.pop("velocities_rad_s", None)
    alpha = drive.step_angle_rad

    def trial(v):
        pulses, t_end = _program("displacement_validation", {**p, "velocity_rad_s": float(v)},
                                 rig)
        return (drive, pulses.to_schedule(), t_end, rig.daq.rate_hz, None)

    def perfect(traj):
        th, _ = _encoder(traj.motor_angle, rig)
        k = max(3, th.size // 10)
        err = (float(np.mean(th[-k:]) - th[0]) - p["steps"] * alpha) / alpha
        return abs(err) < 1.0

    if given is not None:
        grid = sorted(float(v) for v in given)
        trajs = yield [trial(v) for v in grid]
        ok = [perfect(tr) for tr in trajs]
        bands = displacement_bands(grid, ["perfect" if o else "fails" for o in ok])
        band = low_speed_band(grid, ok) or (float("nan"), float("nan"))
        return tuple(float("nan") if bands[k] is None else float(bands[k])
                     for k in ("perfect_below_rad_s", "fails_above_rad_s")) + band
    top = _displacement_top([target]) if top_rad_s is None else float(top_rad_s)
    grid = np.arange(step_rad_s, top + 1e-9, step_rad_s)
    trajs = yield [trial(v) for v in grid]
    ok = [perfect(tr) for tr in trajs]
    band = low_speed_band(grid, ok) or (float("nan"), float("nan"))
    # brackets [held, failed] of the first failure and of the failure after the last hold
    first = ok.index(False) if not all(ok) else None
    last = max((i for i, o in enumerate(ok) if o), default=None)
    below = (None if first is None or first == 0
             else [float(grid[first - 1]), float(grid[first])])
    above = (None if last is None or last == grid.size - 1
             else [float(grid[last]), float(grid[last + 1])])
    while any(b is not None and b[1] - b[0] > tolerance_rad_s for b in (below, above)):
        live = [b for b in (below, above) if b is not None and b[1] - b[0] > tolerance_rad_s]
        got = yield [trial(0.5 * (b[0] + b[1])) for b in live]
        for b, tr in zip(live, got, strict=True):
            mid = 0.5 * (b[0] + b[1])
            b[0 if perfect(tr) else 1] = mid
    perfect_below = (float(grid[-1]) if first is None else 0.0 if below is None
                     else below[0])
    fails_above = (float(grid[0]) if last is None else float(grid[-1]) if above is None
                   else above[1])
    return (perfect_below, fails_above) + band


def _displacement_top(targets: Sequence[Target]) -> float:
    """The top of the 1 rad/s grid of moves that serves the band ``targets`` (one
    system's, sharing their params): twice the first edge in :data:`_DISPLACEMENT`'s
    order (perfect below, fails above, the low-speed band's), at least 10 rad/s past it
    and past every other edge, at most 150 rad/s. Taken from all of them, not from the
    first listed: a low-speed band's edge alone would stop the grid below the others.
    [rad/s]"""
    ranked = sorted(targets, key=lambda t: _DISPLACEMENT.index(t.name))
    v = ranked[0].value
    return min(max(2.0 * v, v + 10.0, *(t.value + 10.0 for t in ranked)), 150.0)


_MEASURES = {"stall_velocity_rad_s": _stall, "ring_frequency_hz": _ring,
             "ring_decay_ratio": _ring, "max_jump_rad_s": _jump,
             "velocity_shortfall_rad_s": _shortfall,
             "displacement_perfect_below_rad_s": _displacement,
             "displacement_fails_above_rad_s": _displacement,
             "low_speed_band_low_rad_s": _displacement,
             "low_speed_band_high_rad_s": _displacement}


def _run_generators(gens, *, executor=None, threads=None) -> list:
    """Drive measurement generators in lock step: each round gathers every pending
    run request into one :func:`simulate_batch` call per (rate, stop) and sends each
    generator its trajectories. Returns the generators' return values."""
    out = [None] * len(gens)
    waiting = {}
    for i, g in enumerate(gens):
        try:
            waiting[i] = next(g)
        except StopIteration as stop:
            out[i] = stop.value
    while waiting:
        groups: dict = {}
        for i, reqs in waiting.items():
            for j, (params, sched, t_end, fs, stop) in enumerate(reqs):
                groups.setdefault((float(fs), stop), []).append((i, j, params, sched, t_end))
        got: dict = {i: [None] * len(reqs) for i, reqs in waiting.items()}
        for (fs, stop), items in groups.items():
            trajs = simulate_batch([it[2] for it in items], [it[3] for it in items],
                                   [it[4] for it in items], fs_out=fs,
                                   stop_lag_steps=stop, executor=executor, threads=threads)
            for it, traj in zip(items, trajs, strict=True):
                got[it[0]][it[1]] = traj
        nxt = {}
        for i in waiting:
            try:
                nxt[i] = gens[i].send(got[i])
            except StopIteration as stop:
                out[i] = stop.value
        waiting = nxt
    return out


_DISPLACEMENT = ("displacement_perfect_below_rad_s", "displacement_fails_above_rad_s",
                 "low_speed_band_low_rad_s", "low_speed_band_high_rad_s")
#: Which element of a measure's tuple each target is.
_ELEMENT = {"ring_frequency_hz": 0, "ring_decay_ratio": 1,
            **{name: i for i, name in enumerate(_DISPLACEMENT)}}


def _unique_measures(targets: Sequence[Target]):
    """The distinct runs the targets need: one ring-down per system serves both of its
    targets; ``(key, factory)`` pairs and each target's key."""
    keys, index = [], []
    for t in targets:
        if t.name in ("ring_frequency_hz", "ring_decay_ratio"):
            key = ("ring", t.system, tuple(sorted((t.params or {}).items())))
        elif t.name in _DISPLACEMENT:  # one set of moves serves both edges
            key = ("displacement", t.system, tuple(sorted((t.params or {}).items())))
        elif t.name == "max_jump_rad_s":  # searched to the target's own bracket
            key = (t.name, t.system, t.at, tuple(sorted((t.params or {}).items())),
                   _jump_tolerance(t))
        else:
            key = (t.name, t.system, t.at, tuple(sorted((t.params or {}).items())))
        if key not in keys:
            keys.append(key)
        index.append(keys.index(key))
    return keys, index


def _evaluate(rig: Rig, targets: Sequence[Target], override_sets: Sequence[Mapping], *,
              executor=None, threads=None, scattered: dict | None = None) -> np.ndarray:
    """The twin's value of every target for every set of DriveParams overrides:
    ``(n_sets, n_targets)``, NaN where a run could not measure.

    Without an executor every measurement's generator runs here, their runs batched
    (:func:`_run_generators`, ``threads`` threads); with one, the ``(set, measurement)``
    pairs are dealt into a few tasks per worker (:func:`_dispatch`), each a whole
    measurement done in the worker. Either way each run is the same
    :func:`simulate_batch` run, so the values are bit-identical. ``scattered``: the
    caller's cache of the parcels a Dask client was sent (:func:`_shared`)."""
    keys, index = _unique_measures(targets)
    jobs = [(s, n) for s in range(len(override_sets)) for n in range(len(keys))]
    if executor is None:
        values = _measure(rig, targets, override_sets, jobs, threads=threads)
    else:
        values = _dispatch(executor, rig, targets, override_sets, jobs, threads=threads,
                           scattered=scattered)
    per = np.full((len(override_sets), len(keys)), None, dtype=object)
    for (s, n), v in zip(jobs, values, strict=True):
        per[s, n] = v
    out = np.full((len(override_sets), len(targets)), np.nan)
    for s in range(len(override_sets)):
        for i, t in enumerate(targets):
            v = per[s, index[i]]
            if t.name in _ELEMENT:
                v = v[_ELEMENT[t.name]]
            out[s, i] = float(v) if v is not None else np.nan
    return out


def _measure(rig: Rig, targets: Sequence[Target], override_sets, jobs, *,
             threads=None) -> list:
    """The value of each ``(set, measurement)`` job (``override_sets`` a sequence, or a
    mapping of the sets the jobs name), its runs batched in this process."""
    keys, index = _unique_measures(targets)
    first = {k: targets[index.index(n)] for n, k in enumerate(keys)}
    # the band targets' shared moves reach every one of their edges
    extra = {n: {"top_rad_s": _displacement_top([t for t, i in zip(targets, index,
                                                                    strict=True) if i == n])}
             for n, k in enumerate(keys) if k[0] == "displacement"}
    gens, drives = [], {}
    for s, n in jobs:
        t = first[keys[n]]
        if (s, t.system) not in drives:
            # a fitted parameter of the other system only (the carriage) is left
            # out; any other DriveParams field applies to both
            ov = {k: v for k, v in override_sets[s].items()
                  if k not in PARAMETERS or t.system in PARAMETERS[k].systems}
            drives[s, t.system] = DriveParams.from_rig(rig, t.system, **ov)
        gens.append(_MEASURES[t.name](drives[s, t.system], t, rig, **extra.get(n, {})))
    return _run_generators(gens, threads=threads)


# --------------------------------------------------------------------------- the workers
#: Tasks per worker in one evaluation: more than one lets a worker that drew the short
#: measurements take another task, few enough that the per-task round trip (a Dask task
#: ~10 ms here) stays small against a task's work (one measurement: 10 ms to 1 s).
TASKS_PER_WORKER = 2


def _proxy(d: dict) -> MappingProxyType:
    """Unpickle a mapping proxy (:func:`_parcel`)."""
    return MappingProxyType(d)


def _parcel(obj) -> bytes:
    """``obj`` pickled, its read-only mappings (a Rig's channels, a Target's params)
    as :func:`_proxy` calls: ``pickle`` cannot take a ``mappingproxy``."""
    import copyreg
    import io
    import pickle

    class _Pickler(pickle.Pickler):
        dispatch_table = {**copyreg.dispatch_table,
                          MappingProxyType: lambda m: (_proxy, (dict(m),))}

    buf = io.BytesIO()
    _Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL).dump(obj)
    return buf.getvalue()


#: In a worker: the last (rig, targets) parcels unpickled, by their bytes.
_UNPARCELLED: dict = {}


def _measure_task(parcel: bytes, sets: Mapping, jobs, threads) -> list:
    """A worker's task: the values of ``jobs`` (:func:`_measure`) for the rig and the
    targets of ``parcel`` (:func:`_parcel`), unpickled once per worker."""
    import pickle

    hit = _UNPARCELLED.get(parcel)
    if hit is None:
        if len(_UNPARCELLED) >= 4:
            _UNPARCELLED.clear()
        hit = _UNPARCELLED[parcel] = pickle.loads(parcel)
    rig, targets = hit
    return _measure(rig, targets, sets, jobs, threads=threads)


def _workers(executor) -> int:
    """How many tasks ``executor`` runs at once: a Dask client's worker threads, a
    pool's processes (else the cores here)."""
    if callable(getattr(executor, "nthreads", None)):
        try:
            return max(1, sum(executor.nthreads().values()))
        except Exception:  # an unusual client: assume the cores here
            pass
    n = getattr(executor, "_max_workers", None)
    return n if isinstance(n, int) and n > 0 else (os.cpu_count() or 1)


def _shared(executor, parcel: bytes, scattered: dict | None = None):
    """What a task is given for ``parcel``: for a Dask client, a future of it scattered
    to every worker (``broadcast=True``), kept in ``scattered`` (the caller's cache,
    ``parcel -> future``: one fit's evaluations send each parcel once) when given; for a
    process pool, the bytes (a few kB, pickled with each task).

    The cache is the caller's, not this module's: a Dask future holds its client, so a
    module-level one kept every client, and its parcel on the cluster, alive for good."""
    if not callable(getattr(executor, "scatter", None)):
        return parcel
    if scattered is not None and parcel in scattered:
        return scattered[parcel]
    # a fresh key each time (hash=False): re-scattering bytes whose future was just
    # released raced the release in Dask here ("Could not find data", then a hang)
    future = executor.scatter(parcel, broadcast=True, hash=False)
    if scattered is not None:
        scattered[parcel] = future
    return future


def _dispatch(executor, rig: Rig, targets: Sequence[Target], override_sets, jobs, *,
              threads=None, scattered: dict | None = None) -> list:
    """The values of ``jobs`` computed on ``executor``: one round trip per task, not one
    per round of every measurement's runs.

    The jobs are sorted by measurement and dealt round-robin into at most
    :data:`TASKS_PER_WORKER` tasks per worker, so that each task has a share of every
    kind (a jump search's chain of trials, a ring-down's fit, a stall's long ramp);
    the rig and the targets travel once per evaluation (:func:`_shared`), the
    overrides of only the sets a task needs, and only the values come back."""
    n_tasks = max(1, min(len(jobs), TASKS_PER_WORKER * _workers(executor)))
    order = sorted(range(len(jobs)), key=lambda i: (jobs[i][1], jobs[i][0]))
    ref = _shared(executor, _parcel((rig, list(targets))), scattered)
    deals = [order[k::n_tasks] for k in range(n_tasks)]
    futures = []
    for deal in deals:
        mine = [jobs[i] for i in deal]
        sets = {s: dict(override_sets[s]) for s in sorted({s for s, _ in mine})}
        futures.append(executor.submit(_measure_task, ref, sets, mine, threads or 1))
    values = [None] * len(jobs)
    for deal, fut in zip(deals, futures, strict=True):
        for i, v in zip(deal, fut.result(), strict=True):
            values[i] = v
    return values


def simulate_targets(rig, targets: Sequence[Target], overrides: Mapping | None = None, *,
                     executor=None, threads: int | None = None) -> list[float]:
    """What the twin of ``rig`` gives for each target, measured as the calibration does.

    Parameters
    ----------
    rig : Rig or str or os.PathLike
        The rig (its ``[motor]``, and ``[screw]`` for drive targets).
    targets : sequence of Target
        What to measure (their values and sigmas are not used).
    overrides : mapping, optional
        :class:`~vibelab.drive.DriveParams` fields to change, in SI.
    executor : concurrent.futures.Executor or distributed.Client, optional
        Where the measurements run: a few tasks per worker, each measuring a share of
        the targets in full (the values are bit-identical to this process's); None:
        here, the runs batched by :func:`vibelab.drive.simulate_batch`.
    threads : int, optional
        Threads per batch (:func:`vibelab.drive.simulate_batch`; with an executor,
        per task, default 1).

    Returns
    -------
    list of float
        One per target, in its unit (NaN: the run could not measure it, e.g. a
        ring-down too short to fit).

    Raises
    ------
    ParameterError
        A bad rig, target or override.
    """
    rig = _as_rig(rig)
    targets = _check_targets(targets, rig)
    return [float(v) for v in _evaluate(rig, targets, [dict(overrides or {})],
                                        executor=executor, threads=threads)[0]]


def _as_rig(rig) -> Rig:
    if isinstance(rig, Rig):
        return rig
    if isinstance(rig, str | Path) or hasattr(rig, "__fspath__"):
        return load_rig(rig)
    raise ParameterError(f"rig must be a Rig or a path, got {type(rig).__name__}",
                         hint="pass the rig.toml's path")


def _check_targets(targets, rig: Rig) -> list[Target]:
    if isinstance(targets, Target | Mapping) or not hasattr(targets, "__len__"):
        raise ParameterError("targets must be a sequence of Target",
                             hint="e.g. campaign_targets('OUT/results.json')")
    out = [t if isinstance(t, Target) else Target.from_dict(t) for t in targets]
    if not out:
        raise ParameterError("no targets to calibrate to",
                             hint="give at least one Target (campaign_targets, "
                                  "thesis_targets)")
    if rig.motor is None:
        raise ParameterError("the rig has no [motor]", path=rig.path,
                             hint="the twin needs the motor's datasheet values")
    if rig.screw is None and any(t.system == "drive" for t in out):
        raise ParameterError("drive targets need the rig's [screw]", path=rig.path,
                             hint="add the ball screw to the rig, or give motor targets")
    return out


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class FittedParameter:
    """One fitted value.

    Attributes
    ----------
    name, section, key : str
        DriveParams field and its ``[section] key`` in rig.toml.
    value, start : float
        Fitted and starting (the rig's) value, SI.
    std : float
        Standard uncertainty (Gauss-Newton), SI; ``inf``: the targets do not determine it.
    lower, upper : float
        The bounds, SI; ``bounds_source`` says why.
    at_bound : str or None
        ``"lower"`` or ``"upper"`` when the fit ends on a bound (the targets ask for a
        value outside the plausible range), else None.
    """

    name: str
    section: str
    key: str
    value: float
    std: float
    start: float
    lower: float
    upper: float
    bounds_source: str
    at_bound: str | None

    def to_dict(self) -> dict:
        """JSON-ready (``std`` None when not determined)."""
        d = dataclasses.asdict(self)
        d["std"] = self.std if math.isfinite(self.std) else None
        return d


@dataclass(frozen=True)
class TargetFit:
    """A target and the calibrated twin's value of it.

    Attributes
    ----------
    target : Target
    model : float
        The calibrated twin's value (NaN: not measurable), in the target's unit.
    start : float
        The uncalibrated twin's value.
    residual : float
        ``model - target.value``, in the target's unit.
    normalised : float
        ``residual / target.combined_sigma()``. [1]
    met : bool
        ``|normalised| <= MET_SIGMAS``.
    """

    target: Target
    model: float
    start: float
    residual: float
    normalised: float
    met: bool

    def to_dict(self) -> dict:
        """JSON-ready."""
        def num(x):
            return float(x) if math.isfinite(x) else None
        return {**self.target.to_dict(), "model": num(self.model), "start": num(self.start),
                "residual": num(self.residual), "normalised_residual": num(self.normalised),
                "combined_sigma": self.target.combined_sigma(), "met": self.met}


@dataclass(frozen=True)
class Calibration:
    """What :func:`calibrate` found.

    Attributes
    ----------
    parameters : tuple of FittedParameter
    targets : tuple of TargetFit
    cost, start_cost : float
        ``sum(normalised^2) / 2`` at the fit and at the rig's own values. [1]
    evaluations : int
        Parameter sets simulated (each all the targets' runs).
    elapsed_s : float
        Wall time. [s]
    overrides : mapping
        The fitted DriveParams fields (what :func:`simulate_targets` takes).
    """

    parameters: tuple
    targets: tuple
    cost: float
    start_cost: float
    evaluations: int
    elapsed_s: float
    overrides: Mapping = field(default_factory=dict)

    @property
    def unmet(self) -> tuple:
        """The targets the calibrated twin does not meet (:class:`TargetFit`)."""
        return tuple(t for t in self.targets if not t.met)

    def to_dict(self) -> dict:
        """JSON-ready summary: parameters, targets (with residuals), costs, counts."""
        return {"parameters": [p.to_dict() for p in self.parameters],
                "targets": [t.to_dict() for t in self.targets],
                "unmet": [t.target.label for t in self.unmet],
                "at_bound": [p.name for p in self.parameters if p.at_bound],
                "cost": self.cost, "start_cost": self.start_cost,
                "evaluations": self.evaluations, "elapsed_s": self.elapsed_s}


# --------------------------------------------------------------------------- the fit
def calibrate(rig, targets: Sequence[Target], *, parameters: Sequence[str] | None = None,
              executor=None, threads: int | None = None, scan_points: int = 64,
              local_starts: int = 3, max_iterations: int = 8, seed: int = 0,
              progress: Callable[[int, int, str], None] | None = None) -> Calibration:
    """Fit the rig's unknown parameters so that its twin reproduces the targets.

    Parameters
    ----------
    rig : Rig or str or os.PathLike
        The rig to calibrate (its values are the starting point and scale the bounds).
    targets : sequence of Target
        What the twin must reproduce (:func:`campaign_targets`, :func:`thesis_targets`).
    parameters : sequence of str, optional
        Names of :data:`PARAMETERS` to fit; default all of them that the targets'
        systems use (``carriage_mass_kg`` and ``screw_bearing_viscous_nm_s_per_rad``
        only with drive targets).
    executor : concurrent.futures.Executor or distributed.Client, optional
        Where the runs are integrated (:func:`vibelab.drive.simulate_batch`): the
        process pool or Dask client ``vibelab identify`` uses; None: threads here.
    threads : int, optional
        Threads per batch (None: one per core; with an executor, 1 per chunk).
    scan_points : int
        Points of the coarse scan (a scrambled Sobol sample of the log-parameter box,
        rounded up to a power of two), besides the rig's own values; as many again in
        each zoomed level (:data:`ZOOM_WIDTHS`), shared among the basins.
    local_starts : int
        Basins (best scan points at least 0.1 apart in ``u``) zoomed into and refined
        by the local descent; up to as many again are descended while the best fit
        leaves a target unmet.
    max_iterations : int
        Jacobian evaluations allowed per local descent.
    seed : int
        Seed of the Sobol scrambling (the fit is deterministic for a seed).
    progress : callable, optional
        ``progress(done, total, stage)`` after each batch of parameter sets.

    Returns
    -------
    Calibration

    Raises
    ------
    ParameterError
        A bad rig, target, parameter name or count; a parameter the targets do not
        involve.

    Notes
    -----
    The fitted variables are ``u_i = ln(p_i / lo_i) / ln(hi_i / lo_i)`` in ``[0, 1]``
    (positive parameters spanning decades), the residuals ``r_j = (m_j(p) - y_j) /
    s_j`` with ``s_j`` the target's sigma and the twin's resolution in quadrature
    (:meth:`Target.combined_sigma`). The scan is repeated in boxes of half-width
    0.15 and 0.05 in ``u`` about the best point of each of the ``local_starts`` best
    basins (points at least 0.1 apart in ``u``), whose best points then start a
    bounded trust-region least squares (``scipy.optimize.least_squares``, ``trf``)
    whose Jacobian is a forward difference of step 0.03 in ``u`` (3-30 % of a
    parameter): the answers are piecewise constant at finer steps, and the
    difference's ``n`` parameter sets are simulated as one batch. The ring-down's
    frequency and damping (fitted to 0.1-2 %) then pin the parameters to a manifold
    (current, detent and inertia giving the same ring) along which only the rough
    answers (stall, jumps) differ: a glide searches along it, stepping in the null
    space of the ring residuals' Jacobian ``J_s`` (its basis vectors and, with two or
    more, the first two's diagonals, +/-; steps 0.2 halved to 0.0125 in ``u``), each
    candidate pulled back by two Gauss-Newton steps ``u <- u - J_s^+ r_s(u)`` on the
    ring targets alone (their runs are short), ``J_s`` re-linearised at each accepted
    move. A compass search (the ``2 n`` neighbours at +/- 0.05 in ``u`` as one batch,
    the step halved down to 0.0125 when none is better) then polishes the end, where
    the jump and stall answers' steps stall a gradient method. When the best end
    still leaves a target unmet (beyond :data:`MET_SIGMAS`), the next basins of the
    scan (up to ``2 local_starts`` in all) are descended too, one at a time until one
    meets every target. A band edge the twin does not have (no low-speed band) counts
    :data:`ABSENT_RESIDUAL` sigmas; a run that cannot measure
    :data:`UNMEASURED_RESIDUAL`. The uncertainty is
    ``cov(ln p) = s^2 (J_ln^T J_ln)^+`` with ``s^2 = max(1, 2 cost / (m - n))`` (the
    residuals' scatter when it exceeds the sigmas), ``std(p) = p sqrt(cov_ii)``, but
    at least half the spread of ``ln p`` over every simulated set within
    ``delta chi^2 = 1`` of the best, and at least the descent's finest step (0.0125 in
    ``u``): a difference across one of the answers' steps makes ``J`` huge and the
    Gauss-Newton value meaninglessly small. A parameter whose column of ``J`` is zero
    is not determined (``inf``).

    References
    ----------
    .. [1] J. Nocedal and S. J. Wright, *Numerical Optimization*, 2nd ed., Springer,
       2006, ch. 10 (nonlinear least squares, Gauss-Newton covariance).
    .. [2] I. M. Sobol', "On the distribution of points in a cube and the approximate
       evaluation of integrals", USSR Comput. Math. Math. Phys. 7(4):86-112, 1967.
    """
    from scipy.optimize import least_squares
    from scipy.stats import qmc

    t_wall = time.perf_counter()
    rig = _as_rig(rig)
    targets = _check_targets(targets, rig)
    for name, v, lo in (("scan_points", scan_points, 1), ("local_starts", local_starts, 1),
                        ("max_iterations", max_iterations, 1)):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise ParameterError(f"{name} must be a whole number >= {lo}, got {v!r}")
    systems = {t.system for t in targets}
    if parameters is None:
        names = [n for n, p in PARAMETERS.items() if systems & set(p.systems)]
    else:
        if isinstance(parameters, str) or not hasattr(parameters, "__iter__"):
            raise ParameterError("parameters must be a sequence of names",
                                 hint=f"choose from {list(PARAMETERS)}")
        names = list(parameters)
        unknown = [n for n in names if n not in PARAMETERS]
        if unknown or not names or len(set(names)) != len(names):
            raise ParameterError(f"cannot fit {names}: unknown or repeated names "
                                 f"{unknown}" if unknown else f"cannot fit {names}",
                                 hint=f"choose distinct names from {list(PARAMETERS)}")
        idle = [n for n in names if not systems & set(PARAMETERS[n].systems)]
        if idle:
            raise ParameterError(f"no target involves {idle} (only "
                                 f"{sorted(PARAMETERS[idle[0]].systems)} runs do)",
                                 hint="leave it out, or add targets of that system")
    params = [PARAMETERS[n] for n in names]
    start = np.array([p.start(rig) for p in params])
    lo, hi = map(np.array, zip(*(p.bounds(rig) for p in params), strict=True))
    span = np.log(hi / lo)
    u_start = np.clip(np.log(np.maximum(start, lo) / lo) / span, 0.0, 1.0)  # 0: the floor
    y = np.array([t.value for t in targets])
    absent = np.array([ABSENT_RESIDUAL if t.name in _DISPLACEMENT else UNMEASURED_RESIDUAL
                       for t in targets])
    s = np.array([t.combined_sigma() for t in targets])
    n, m = len(params), len(targets)
    n_scan = 2 ** math.ceil(math.log2(scan_points))
    budget = 1 + n_scan * (1 + len(ZOOM_WIDTHS)) + local_starts * max_iterations * (3 * n + 2)
    done = 0
    cache: dict = {}
    # the parcels a Dask client was sent (all the targets, the ring targets alone): once
    # each for the whole fit, released when it ends
    scattered: dict = {}

    def to_params(u):
        return lo * np.exp(np.clip(u, 0.0, 1.0) * span)

    start_key = tuple(np.round(u_start, 12))

    def values_at(u):
        # the rig's own values exactly at its own point (the stall is chaotic: a
        # round-off difference moves it)
        if tuple(np.round(u, 12)) == start_key and np.all((start >= lo) & (start <= hi)):
            return start
        return to_params(u)

    def residuals_many(us, stage):
        nonlocal done, budget
        todo = [u for u in us if tuple(np.round(u, 12)) not in cache]
        if todo:
            sets = [dict(zip(names, map(float, values_at(u)), strict=True)) for u in todo]
            vals = _evaluate(rig, targets, sets, executor=executor, threads=threads,
                             scattered=scattered)
            for u, v in zip(todo, vals, strict=True):
                cache[tuple(np.round(u, 12))] = v
            done += len(todo)
            if progress is not None:
                # the glide and the extra basins run while targets stay unmet, past the
                # estimate: a budget reached grows by a quarter, so the bar never stands
                # at 100 % while the fit goes on
                if done >= budget:
                    budget = done + max(1, budget // 4)
                progress(done, budget, stage)
        return [cache[tuple(np.round(u, 12))] for u in us]

    def norm(values):
        r = (values - y) / s
        return np.where(np.isfinite(r), r, absent)

    # coarse scan: the rig's own values and a Sobol sample of the whole box, then the
    # same sample shrunk about the best point so far (the answers are rough at every
    # scale: the mid-band stall and the jump verdicts), each level one batch
    sampler = qmc.Sobol(d=n, scramble=True, seed=seed)
    scan = [u_start] + list(sampler.random(n_scan))
    scan_vals = residuals_many(scan, "scan")
    costs = [0.5 * float(np.sum(norm(v) ** 2)) for v in scan_vals]
    start_values = scan_vals[0]
    def basins(k_max):
        """The best scan points at least 0.1 apart in u (not one basin twice)."""
        picked: list = []
        for k in np.argsort(costs, kind="stable"):
            if len(picked) == k_max:
                break
            if all(np.max(np.abs(scan[k] - scan[j])) >= 0.1 for j in picked):
                picked.append(int(k))
        return picked

    for width in ZOOM_WIDTHS:
        # about the best point of each of the best basins: a rough answer can put the
        # global minimum in the second-best basin of a coarse scan
        level = []
        for k in basins(local_starts):
            level += [np.clip(scan[k] + width * (2.0 * x - 1.0), 0.0, 1.0)
                      for x in sampler.random(max(1, n_scan // local_starts))]
        vals = residuals_many(level, "zoom")
        scan += level
        costs += [0.5 * float(np.sum(norm(v) ** 2)) for v in vals]
    order = np.argsort(costs, kind="stable")
    h = 0.03

    def jac_at(u):
        base = np.clip(u, 0.0, 1.0)
        steps = []
        for i in range(n):
            e = base.copy()
            # step inward at the upper bound
            e[i] = base[i] + h if base[i] + h <= 1.0 else base[i] - h
            steps.append(e)
        vals = residuals_many([base] + steps, "refine")
        r0 = norm(vals[0])
        jac = np.empty((m, n))
        for i in range(n):
            jac[:, i] = (norm(vals[i + 1]) - r0) / (steps[i][i] - base[i])
        return jac

    def cost_of(u):
        return 0.5 * float(np.sum(norm(residuals_many([u], "refine")[0]) ** 2))

    def compass(u, c):
        """Derivative-free polish: the 2n neighbours at +/- step along each axis as
        one batch, move to the best one that lowers the cost, else halve the step."""
        step = 0.05
        for _ in range(max_iterations):
            if step < 0.01:
                break
            cands = []
            for i in range(n):
                for sgn in (1.0, -1.0):
                    e = u.copy()
                    e[i] = min(1.0, max(0.0, u[i] + sgn * step))
                    if e[i] != u[i]:
                        cands.append(e)
            if not cands:
                break
            cs = [0.5 * float(np.sum(norm(v) ** 2)) for v in residuals_many(cands, "polish")]
            j = int(np.argmin(cs))
            if cs[j] < c - 1e-9:
                u, c = cands[j], cs[j]
            else:
                step *= 0.5
        return u, c

    # the smooth targets (the ring-down's frequency and decay, fitted to 0.1-2 %) pin the
    # parameters to a manifold (current, detent and inertia that give the same ring);
    # along it only the rough answers (stall, jumps) tell the candidates apart, and an
    # axis step of the compass leaves it by hundreds of sigmas. The glide moves along it:
    # steps in the null space of the smooth residuals' Jacobian, each pulled back onto
    # the manifold by Gauss-Newton on the smooth targets alone (their runs are short)
    smooth = [j for j, t in enumerate(targets) if t.name in _SMOOTH]
    smooth_targets = [targets[j] for j in smooth]
    smooth_cache: dict = {}

    def smooth_many(us):
        """Normalised smooth residuals at each u (only their runs simulated)."""
        out = []
        todo = [u for u in us if tuple(np.round(u, 12)) not in cache
                and tuple(np.round(u, 12)) not in smooth_cache]
        if todo:
            sets = [dict(zip(names, map(float, values_at(u)), strict=True)) for u in todo]
            vals = _evaluate(rig, smooth_targets, sets, executor=executor, threads=threads,
                             scattered=scattered)
            for u, v in zip(todo, vals, strict=True):
                smooth_cache[tuple(np.round(u, 12))] = v
        for u in us:
            key = tuple(np.round(u, 12))
            v = cache[key][smooth] if key in cache else smooth_cache[key]
            r = (v - y[smooth]) / s[smooth]
            out.append(np.where(np.isfinite(r), r, UNMEASURED_RESIDUAL))
        return out

    def smooth_jac(u):
        steps = []
        for i in range(n):
            e = u.copy()
            e[i] = u[i] + h if u[i] + h <= 1.0 else u[i] - h
            steps.append(e)
        r = smooth_many([u] + steps)
        return np.column_stack([(r[i + 1] - r[0]) / (steps[i][i] - u[i]) for i in range(n)])

    def glide(u, c):
        """Compass search along the smooth targets' manifold (see above): the moves
        are the null-space directions of their Jacobian (and the diagonals of the first
        two), at steps 0.2 halved to 0.0125 in u, each candidate corrected twice."""
        if not smooth:
            return u, c
        step, it = GLIDE_STEPS[0], 0
        jac_s = smooth_jac(u)
        while step >= GLIDE_STEPS[1] and it < 3 * max_iterations:
            it += 1
            _, sv, vt = np.linalg.svd(jac_s)
            rank = int(np.sum(sv > 1e-3 * sv[0])) if sv.size and sv[0] > 0 else 0
            null = list(vt[rank:])
            if not null:
                break
            dirs = null + ([(null[0] + null[1]) / math.sqrt(2),
                            (null[0] - null[1]) / math.sqrt(2)] if len(null) >= 2 else [])
            cands = [np.clip(u + sgn * step * d, 0.0, 1.0) for d in dirs for sgn in (1, -1)]
            pinv = np.linalg.pinv(jac_s)
            for _ in range(2):
                rs = smooth_many(cands)
                cands = [np.clip(e - pinv @ r, 0.0, 1.0) for e, r in zip(cands, rs,
                                                                           strict=True)]
            cs = [0.5 * float(np.sum(norm(v) ** 2)) for v in residuals_many(cands, "polish")]
            j = int(np.argmin(cs))
            if cs[j] < c - 1e-9:
                u, c = cands[j], cs[j]
                jac_s = smooth_jac(u)
            else:
                step *= 0.5
        return u, c

    def descend(k):
        res = least_squares(lambda u: norm(residuals_many([u], "refine")[0]), scan[k],
                            jac=lambda u: jac_at(u), bounds=(0.0, 1.0), method="trf",
                            x_scale=1.0, max_nfev=max_iterations, xtol=1e-3, ftol=1e-4)
        u_k = np.clip(res.x, 0.0, 1.0)
        u_k, c = glide(u_k, cost_of(u_k))
        return compass(u_k, c)

    def unmet(u):
        return bool(np.any(np.abs(norm(residuals_many([u], "refine")[0])) > MET_SIGMAS))

    best_u, best_cost = scan[order[0]], costs[order[0]]
    starts = basins(2 * local_starts)
    for i, k in enumerate(starts):
        # the further basins only while the best so far leaves a target unmet: a rough
        # answer can put the true basin below a coarse scan's best few
        if i >= local_starts and not unmet(best_u):
            break
        u_k, c = descend(k)
        if c < best_cost:
            best_u, best_cost = u_k, c
    best_u = np.clip(best_u, 0.0, 1.0)
    final = residuals_many([best_u], "refine")[0]
    jac_u = jac_at(best_u)
    jac_ln = jac_u / span  # d r / d ln p
    dof = m - n
    s2 = max(1.0, 2 * best_cost / dof) if dof > 0 else 1.0
    cov = np.linalg.pinv(jac_ln.T @ jac_ln) * s2
    value = values_at(best_u)
    # the answers are steps (a jump verdict, a stall): a difference across one makes
    # J^T J huge and the Gauss-Newton std absurdly small. The std is therefore at least
    # half the spread of every parameter set simulated within delta-chi^2 = 1 of the
    # best (cost within s^2 / 2), and at least the finest step the fit took (0.0125 u)
    near = [np.array(k) for k, v in cache.items()
            if 0.5 * float(np.sum(norm(v) ** 2)) <= best_cost + 0.5 * s2]
    spread = 0.5 * (np.max(near, axis=0) - np.min(near, axis=0)) if near else np.zeros(n)
    fitted = []
    for i, p in enumerate(params):
        determined = bool(np.any(jac_ln[:, i] != 0))
        sd_ln = max(math.sqrt(max(cov[i, i], 0.0)), float(spread[i]) * span[i],
                    0.0125 * span[i])
        std = float(value[i] * sd_ln) if determined else math.inf
        edge = "lower" if best_u[i] <= 0.005 else "upper" if best_u[i] >= 0.995 else None
        fitted.append(FittedParameter(p.name, p.section, p.key, float(value[i]), std,
                                      float(start[i]), float(lo[i]), float(hi[i]),
                                      p.source, edge))
    fits = []
    r_final = norm(final)
    for j, t in enumerate(targets):
        model = float(final[j])
        fits.append(TargetFit(t, model, float(start_values[j]), model - t.value,
                              float(r_final[j]), bool(abs(r_final[j]) <= MET_SIGMAS)))
    if progress is not None:
        progress(budget, budget, "done")
    return Calibration(tuple(fitted), tuple(fits), best_cost, costs[0], done,
                       time.perf_counter() - t_wall,
                       MappingProxyType({p.name: p.value for p in fitted}))


# --------------------------------------------------------------------------- the rig file
def _fmt(x: float) -> str:
    return f"{x:.4g}"


def calibrated_rig_text(rig_text: str, calibration: Calibration, *,
                        source: str = "") -> str:
    """The rig.toml text with the fitted values replaced, each with its uncertainty.

    Parameters
    ----------
    rig_text : str
        The input rig.toml's text (kept: its other lines, comments and order).
    calibration : Calibration
        What :func:`calibrate` found.
    source : str
        What the targets came from, named in the header comment.

    Returns
    -------
    str
        The new rig.toml: each fitted key set to its value with a comment ``calibrated:
        V +/- S (was X)`` (and ``AT ITS LOWER/UPPER BOUND`` where it ended on one), a
        header saying what was fitted, and a comment block at the end listing every
        target, the twin's value, the residual and whether it is met. Readable by
        :func:`vibelab.io.manifests.load_rig` (comments only, no new keys).

    Raises
    ------
    ConfigError
        ``rig_text`` is not a rig.toml :func:`vibelab.io.manifests.parse_rig` accepts,
        before or after the change.
    """
    parse_rig(rig_text)
    lines = rig_text.splitlines()
    for p in calibration.parameters:
        std = "not determined by the targets" if not math.isfinite(p.std) else \
            f"+/- {_fmt(p.std)}"
        edge = p.lower if p.at_bound == "lower" else p.upper
        bound = f"; AT ITS {p.at_bound.upper()} BOUND {_fmt(edge)}" if p.at_bound else ""
        new = (f"{p.key} = {toml_value(float(f'{p.value:.6g}'))}  # calibrated: "
               f"{_fmt(p.value)} {std} (was {_fmt(p.start)}; bounds {_fmt(p.lower)}-"
               f"{_fmt(p.upper)}{bound})")
        lines = _set_key(lines, p.section, p.key, new)
    when = datetime.now(UTC).isoformat(timespec="seconds").replace("+00:00", "Z")
    from .. import __version__

    head = [f"# Calibrated by vibelab {__version__} (vibelab calibrate) on {when}"
            + (f" to {source}" if source else "") + ".",
            "# Fitted: " + ", ".join(f"[{p.section}] {p.key}" for p in calibration.parameters)
            + f"; cost {calibration.cost:.4g} (uncalibrated {calibration.start_cost:.4g}), "
            f"{calibration.evaluations} parameter sets simulated."]
    for p in calibration.parameters:
        if p.at_bound:
            head.append(f"# {p.key} ended AT ITS {p.at_bound.upper()} BOUND: the targets ask "
                        f"for a value outside {_fmt(p.lower)}-{_fmt(p.upper)} "
                        f"({p.bounds_source}).")
    tail = ["", "# ---- calibration: target, measured +/- sigma, twin (uncalibrated -> "
                "calibrated), residual, met"]
    for f in calibration.targets:
        t = f.target
        tail.append(f"# {t.label}: {_fmt(t.value)} +/- {_fmt(t.sigma)}; twin "
                    f"{_fmt(f.start)} -> {_fmt(f.model)}; residual {_fmt(f.residual)} "
                    f"({f.normalised:+.2f} sigma); {'met' if f.met else 'NOT MET'}")
    if calibration.unmet:
        tail.append("# the model cannot meet: " + "; ".join(f.target.label
                                                            for f in calibration.unmet))
    text = "\n".join(head + lines + tail) + "\n"
    parse_rig(text)
    return text


def _set_key(lines: list, section: str, key: str, new: str) -> list:
    """Replace ``key = ...`` in ``[section]`` (or add it, or add the section)."""
    header = re.compile(r"^\s*\[\s*([A-Za-z0-9_.\"-]+)\s*\]\s*(#.*)?$")
    keyline = re.compile(rf"^\s*{re.escape(key)}\s*=")
    start = end = None
    for i, ln in enumerate(lines):
        m = header.match(ln)
        if m:
            if start is not None and end is None:
                end = i
            if m.group(1) == section:
                start, end = i, None
    if start is None:
        return lines + ["", f"[{section}]", new]
    end = len(lines) if end is None else end
    last = start
    for i in range(start + 1, end):
        if keyline.match(lines[i]):
            return lines[:i] + [new] + lines[i + 1:]
        if lines[i].strip() and not lines[i].lstrip().startswith("#"):
            last = i
    return lines[:last + 1] + [new] + lines[last + 1:]
