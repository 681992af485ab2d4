"""The runs to record next: where an identification is uncertain, and how to tighten it.

:func:`next_runs` reads the system summaries (:meth:`SystemSummary.to_dict
<vibelab.identify.SystemSummary.to_dict>`, as ``results.json``/``details.json`` hold them)
and proposes, per system, the runs whose outcome would narrow what the campaign left
open, each with the reason in words:

* **a finer vibration sweep around each band to avoid** (its edges are known only to the
  sweep's plateau step), and, where no sweep was run, **displacement moves around the
  full-step resonance** the single-step ring predicts (step rate = ring frequency,
  ``omega = f_n 2 pi / N_steps``; thesis section 3.3, Fig. 3-21);
* **displacement moves inside the band** where moves went from perfect to failed;
* **jumps around the max-jump boundary** of each initial velocity (the largest survived
  and the smallest stalled jump, and between them), or beyond it where one side is
  missing (thesis section 4.2.2, Tables 5-2/5-3);
* **a PPF-tuning grid around the proposed configuration** (omega_max +-5 %, alpha_rate
  x0.7 and x1.4), the thesis's trials of section 4.2.3 around the tuned point;
* **another slow max-velocity ramp** while fewer than three ramps measured the stall.

:func:`next_runs_toml` writes them as a ``runs.toml`` (:func:`vibelab.io.manifests.
parse_runs` reads it back), each run after a ``# why: ...`` comment; ``vibelab identify``
writes it to ``OUT/next_runs.toml`` and the same list to ``results.json`` as
``next_runs``.

References
----------
J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014: sections 3.3, 4.2.2, 4.2.3.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from ..errors import ParameterError
from ..experiments import PPF_DEFAULTS
from ..io.manifests import runs_toml_text
from ..rig import SYSTEMS

__all__ = ["NEXT_RUNS_FILE", "NEXT_RUNS_HEADER", "next_runs", "next_runs_toml"]

#: Name of the file ``vibelab identify`` writes the proposals to, in its output folder.
NEXT_RUNS_FILE = "next_runs.toml"

#: First line of ``next_runs.toml``.
NEXT_RUNS_HEADER = ("# Runs to record next (vibelab identify): each narrows what this "
                    "identification left uncertain; see the `why` above each run.")

#: Fewer max_velocity ramps than this that measured a stall: another ramp is proposed.
MIN_RAMPS = 3
#: Plateaus across one avoid band in the finer sweep proposed around it.
PLATEAUS_PER_BAND = 8
#: Displacement moves proposed inside an unreliable band, or around a predicted resonance.
MOVES_PER_BAND = 5


def _r(x: float, nd: int = 3) -> float:
    return float(round(float(x), nd))


def _num(value) -> float | None:
    """A finite float, else None (a summary key may be missing, null or not a number)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None


def _sweeps(system: str, summary: Mapping, steps_per_rev: int) -> list[dict]:
    out = []
    bands = summary.get("avoid_bands_rad_s")
    for band in bands or []:
        if not isinstance(band, Sequence) or len(band) != 2:
            continue
        lo, hi = _num(band[0]), _num(band[1])
        if lo is None or hi is None or hi <= lo:
            continue
        step = _r(max((hi - lo) / PLATEAUS_PER_BAND, 0.05), 2)
        start = _r(max(lo - 2 * step, step), 2)
        end = _r(hi + 2 * step, 2)
        out.append({"experiment": "vibration_sweep", "system": system,
                    "params": {"start_velocity_rad_s": start, "end_velocity_rad_s": end,
                               "velocity_step_rad_s": step, "dwell_s": 0.5},
                    "why": f"the band to avoid [{lo:.2f}, {hi:.2f}] rad/s is known only to "
                           f"the sweep's plateau step: plateaus every {step:g} rad/s from "
                           f"{start:g} to {end:g} rad/s place its edges"})
    rotor = summary.get("rotor")
    f_n = _num(rotor.get("natural_frequency_hz")) if isinstance(rotor, Mapping) else None
    if bands is None and f_n is not None and f_n > 0:
        # no sweep: the full-step rate meets the rotor's ring at omega = f_n * step angle
        omega = f_n * 2 * math.pi / steps_per_rev
        for k in range(MOVES_PER_BAND):
            v = _r(omega * (0.8 + 0.4 * k / (MOVES_PER_BAND - 1)), 2)
            out.append({"experiment": "displacement_validation", "system": system,
                        "params": {"velocity_rad_s": v, "steps": 200},
                        "why": f"no vibration sweep: the single-step ring ({f_n:.1f} Hz) puts "
                               f"the full-step resonance at {omega:.2f} rad/s (step rate = "
                               f"ring frequency), where a move may lose step; a move at "
                               f"{v:g} rad/s ({k + 1} of {MOVES_PER_BAND}, +-20 %) tests it"})
    return out


def _displacement(system: str, summary: Mapping) -> list[dict]:
    bands = summary.get("displacement_bands")
    if not isinstance(bands, Mapping):
        return []
    span = bands.get("unreliable_rad_s")
    if not isinstance(span, Sequence) or len(span) != 2:
        return []
    a, b = _num(span[0]), _num(span[1])
    if a is None or b is None or b <= a:
        return []
    out = []
    for k in range(1, MOVES_PER_BAND + 1):
        v = _r(a + (b - a) * k / (MOVES_PER_BAND + 1), 2)
        out.append({"experiment": "displacement_validation", "system": system,
                    "params": {"velocity_rad_s": v, "steps": 200},
                    "why": f"displacement moves were perfect up to {a:g} rad/s and failed "
                           f"from {b:g} rad/s: a move at {v:g} rad/s narrows where they "
                           "start to fail"})
    return out


def _jumps(system: str, summary: Mapping) -> list[dict]:
    rows = summary.get("max_jump_curve")
    out = []
    for row in rows if isinstance(rows, Sequence) else []:
        if not isinstance(row, Mapping):
            continue
        v0 = _num(row.get("initial_velocity_rad_s"))
        ok = _num(row.get("max_survived_jump_rad_s"))
        bad = _num(row.get("min_stalled_jump_rad_s"))
        if v0 is None or (ok is None and bad is None):
            continue
        if ok is not None and bad is not None:
            jumps = sorted({_r(ok), _r(0.5 * (ok + bad)), _r(bad)})
            why = (f"from {v0:g} rad/s a jump of {ok:g} rad/s survived and {bad:g} stalled: "
                   "repeating both and the jump between them shows whether the boundary "
                   "holds run to run")
        elif ok is not None:
            jumps = [_r(ok + 1.0), _r(ok + 2.0), _r(ok * 1.25 + 1.0)]
            why = (f"from {v0:g} rad/s no jump stalled (largest survived {ok:g} rad/s): "
                   "the boundary lies above, larger jumps find it")
        else:
            jumps = [_r(0.5 * bad), _r(0.75 * bad)]
            why = (f"from {v0:g} rad/s every jump tried stalled (smallest {bad:g} rad/s): "
                   "smaller jumps find the largest that survives")
        for j in jumps:
            if j <= 0:
                continue
            out.append({"experiment": "max_acceleration", "system": system,
                        "params": {"initial_velocity_rad_s": _r(v0),
                                   "target_velocity_rad_s": _r(v0 + j)},
                        "why": f"{why} (this run: a jump of {j:g} rad/s)"})
    return out


def _ppf_grid(system: str, summary: Mapping) -> list[dict]:
    ppf = summary.get("ppf")
    if not isinstance(ppf, Mapping):
        return []
    om, ar = _num(ppf.get("omega_max_rad_s")), _num(ppf.get("alpha_rate"))
    if om is None or ar is None or om <= 0 or ar <= 0:
        return []
    dz = _num(ppf.get("dead_zone"))
    gain = _num(ppf.get("k_ppf"))
    base = {"dead_zone": PPF_DEFAULTS["dead_zone"] if dz is None else _r(dz, 1),
            "ppf_gain": PPF_DEFAULTS["k_ppf"] if gain is None else _r(gain, 4),
            "control_signal": 30000.0, "hold_s": 1.0}
    out = []
    for f_om, f_ar, what in ((1.0, 1.0, "the proposed configuration itself"),
                             (0.95, 1.0, "omega_max 5 % lower"),
                             (1.05, 1.0, "omega_max 5 % higher"),
                             (1.0, 0.7, "alpha_rate x0.7 (a faster ramp)"),
                             (1.0, 1.4, "alpha_rate x1.4 (a slower ramp)")):
        out.append({"experiment": "ppf_tuning", "system": system,
                    "params": {"omega_max_rad_s": _r(f_om * om, 2),
                               "alpha_rate": _r(max(f_ar * ar, 1.0), 1), **base},
                    "why": f"the proposed PPF (omega_max {om:.2f} rad/s, alpha_rate {ar:g}) "
                           f"has not been run as a whole: {what}, a +-30000 reversal at full "
                           "scale as the thesis tuned it (section 4.2.3)"})
    return out


def _ramps(system: str, summary: Mapping) -> list[dict]:
    from ..drive.experiments import MAX_VELOCITY_APPROACH

    stalls = [v for v in (_num(x) for x in summary.get("stall_velocities_rad_s") or [])
              if v is not None]
    stall = _num(summary.get("stall_velocity_rad_s"))
    if stall is None or len(stalls) >= MIN_RAMPS:
        return []
    approach = MAX_VELOCITY_APPROACH[system]["approach_rate_rad_s2"]
    return [{"experiment": "max_velocity", "system": system,
             "params": {"start_velocity_rad_s": _r(0.95 * stall),
                        "end_velocity_rad_s": _r(1.15 * stall), "ramp_rate_rad_s2": 1.0,
                        "approach_rate_rad_s2": approach},
             "why": f"{len(stalls)} ramp(s) measured the stall ({stall:.2f} rad/s, the lowest): "
                    f"a slow ramp from 5 % below it shows its spread (the practical maximum "
                    f"is taken {MIN_RAMPS} or more ramps apart)"}]


def next_runs(summaries: Mapping[str, Mapping], *, steps_per_rev: int = 200,
              suffix: str = ".tdms") -> list[dict]:
    """The runs a user should record next to tighten what the identification left open.

    Parameters
    ----------
    summaries : mapping of str to mapping
        Per system (``"motor"``, ``"drive"``), its summary as
        :meth:`SystemSummary.to_dict <vibelab.identify.SystemSummary.to_dict>` gives it
        (keys missing or null are skipped, so a summary from an older version works).
    steps_per_rev : int
        Full steps per revolution of the motor, for the full-step resonance velocity.
    suffix : {".tdms", ".csv"}
        Suffix of the proposed file names.

    Returns
    -------
    list of dict
        ``{"file", "experiment", "system", "params", "why"}`` per run, per system in the
        order of ``summaries``: sweeps around bands, displacement moves, jumps, the PPF
        grid, ramps. ``file`` is ``next_<experiment>_<system>_NN<suffix>``; ``params``
        are the experiment's parameters (SI, the unit in the name), as in ``runs.toml``.

    Raises
    ------
    ParameterError
        A system other than motor/drive, a ``steps_per_rev`` below 1 or a suffix that is
        not ``.tdms``/``.csv``.

    Notes
    -----
    A pure function of the summaries: no file is read and nothing is simulated. The
    full-step resonance is where the step rate ``omega N / 2 pi`` (``N`` full steps per
    revolution) equals the rotor's ring frequency ``f_n`` (thesis section 3.3).
    """
    if isinstance(steps_per_rev, bool) or not isinstance(steps_per_rev, int) \
            or steps_per_rev < 1:
        raise ParameterError(f"steps_per_rev must be a whole number >= 1, got "
                             f"{steps_per_rev!r}", hint="e.g. 200 for a 1.8 degree motor")
    if suffix not in (".tdms", ".csv"):
        raise ParameterError(f"suffix must be '.tdms' or '.csv', got {suffix!r}")
    out: list[dict] = []
    for system, summary in summaries.items():
        if system not in SYSTEMS:
            raise ParameterError(
                f"system must be {' or '.join(map(repr, SYSTEMS))}, got {system!r}")
        if not isinstance(summary, Mapping):
            continue
        runs = (_sweeps(system, summary, steps_per_rev) + _displacement(system, summary)
                + _jumps(system, summary) + _ppf_grid(system, summary)
                + _ramps(system, summary))
        counters: dict = {}
        for run in runs:
            n = counters[run["experiment"]] = counters.get(run["experiment"], 0) + 1
            name = f"next_{run['experiment']}_{system}_{n:02d}{suffix}"
            out.append({"file": name, **run})
    return out


def next_runs_toml(runs: Sequence[Mapping]) -> str:
    """``next_runs.toml``: the runs of :func:`next_runs` in ``runs.toml`` form.

    Parameters
    ----------
    runs : sequence of mapping
        ``{"file", "experiment", "system", "params", "why"}`` per run.

    Returns
    -------
    str
        :data:`NEXT_RUNS_HEADER`, then each run as a ``[[runs]]`` table preceded by a
        ``# why: ...`` comment (one line); :func:`vibelab.io.manifests.parse_runs`
        reads it back. Without runs, the header and a comment saying so (no
        ``[[runs]]``, which a runs.toml reader refuses as an empty campaign).
    """
    lines = [NEXT_RUNS_HEADER, "# Record each run under its `file` name, then add it to "
             "the campaign's runs.toml.", ""]
    if not runs:
        lines.append("# nothing to propose: no summary had an uncertainty these rules "
                     "look at")
        return "\n".join(lines) + "\n"
    for run in runs:
        why = " ".join(str(run.get("why", "")).split())  # one comment line
        lines.append(f"# why: {why}")
        lines.append(runs_toml_text([run]))
    return "\n".join(lines)
