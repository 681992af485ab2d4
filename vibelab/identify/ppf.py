"""The tuned pre-processing filter: ``PpfConfig``, its files, and the MIPPF runs.

The PPF (thesis section 3.3, Figs. 3-23/3-24, eq. 3.13/3.14) maps a controller's
signal ``u`` (-32767..32767) to a step-pulse frequency: a dead-zone, a full-scale
velocity ``omega_max``, a gain ``K_PPF`` and a ramp that spreads a jump of ``u`` over
``alpha_rate`` updates. :class:`PpfConfig` is the firmware's
:class:`vibelab.drive.firmware.PpfConfig` (so the simulator runs it as it is), which also
holds what identification found: the system, the practical maximum velocity, the safe
acceleration and the velocities to avoid. :func:`write_ppf` writes it as
``ppf_<system>.toml`` (with a ``[provenance]`` table) and a C header for the ATmega
firmware; :func:`load_ppf` reads and validates the TOML.

:func:`ppf_tuning` analyses one MIPPF run (thesis section 4.2.3, Tables 5-4/5-5).

References
----------
J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014: section 3.3 (eq. 3.13, 3.14),
section 4.2.3, Tables 5-4 and 5-5, Appendix A (the PPF and MIPPF programs).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from ..drive import firmware as _fw
from ..errors import ConfigError, ParameterError
from ..experiments import PPF_DEFAULTS, register
from ..io.manifests import toml_key, toml_value
from ..rig import SYSTEMS
from ._base import (
    RunAnalysis,
    RunResult,
    channel,
    check_length,
    number_param,
    pick_recording,
    step_angle,
)

__all__ = ["PpfTuningResult",
           "PpfConfig", "write_ppf", "load_ppf", "ppf_header", "ppf_toml", "ppf_tuning",
           "simulation_params", "chatter_dead_zone", "FULL_SCALE", "THESIS_DEAD_ZONE"]

#: Full scale of the 16-bit control signal (thesis Appendix A). [1]
FULL_SCALE = int(_fw.U_MAX)
#: The thesis's PPF dead zone (Fig. 3-23: -500 .. 500), the PPF's default. [1]
THESIS_DEAD_ZONE = PPF_DEFAULTS["dead_zone"]


def chatter_dead_zone(kp: float, *, counts_per_rev: float = 2400.0, steps_per_rev: int = 200,
                      microsteps: int = 1, feedback_rate_hz: float = 50.0,
                      omega_max_rad_s: float | None = None, k_ppf: float | None = None,
                      ramp_period_s: float = _fw.RAMP_PERIOD_S, kd: float = 0.0,
                      gain: float | None = None) -> dict:
    """The smallest dead zone at which the closed loop stops chattering about the set-point.

    Parameters
    ----------
    kp : float
        The controller's proportional gain (control signal per encoder count). [1/count]
    counts_per_rev : float
        The motor encoder's counts per revolution (2400: 600 PPR in X4). [1]
    steps_per_rev : int
        Full steps per revolution. [1]
    microsteps : int
        Pulses per full step. [1]
    feedback_rate_hz : float
        How often the controller updates the PPF. [Hz]
    omega_max_rad_s : float, optional
        The PPF's full-scale velocity (for the loop gain). [rad/s]
    k_ppf : float, optional
        ``K_PPF``; None: 1. [1]
    ramp_period_s : float
        The ramp's update period. [s]
    kd : float
        Derivative gain (at rest it adds nothing; recorded). [1/count]
    gain : float, optional
        Deprecated name of ``k_ppf`` (removed in 0.2; a ``DeprecationWarning``). [1]

    Returns
    -------
    dict
        ``counts`` (the dead zone [1]), ``error_band_counts`` (``dead_zone / kp``: the
        position error the loop stops within [count]), ``counts_per_pulse``,
        ``loop_gain`` (None without ``omega_max``), ``thesis_counts`` (500) and
        ``criterion``.

    Raises
    ------
    ParameterError
        A gain or resolution that is not positive, or both ``k_ppf`` and ``gain``.

    Notes
    -----
    The encoder resolves finer than a step (thesis section 3.3: "the resolution of the
    encoder is greater than the precision of the PMSM thus each step results in a large
    overshoot of the setpoint"): one pulse moves the rotor ``c_p = N_enc / (N_s m)``
    counts, so a P loop with no dead zone can only land on positions ``c_p`` apart and
    steps across the set-point for ever, at the feedback rate (section 3.3). The loop
    stops when ``|u| = |K_p e| <= dz``, i.e. within ``|e| <= dz / K_p``; that band holds
    a rest position, whatever the rotor's phase, and is not stepped across by the last
    pulse, when it is a pulse wide plus one count of encoder quantisation:

    ``dz = ceil(K_p (c_p / 2 + 1))``.

    The feedback rate sets how many pulses the PPF issues after the rotor enters the
    band before the controller (period ``T = 1 / f_fb``) and the ramp (``T_r``) react:
    at the band's edge, ``g (1 + T_r / T) dz / (K_p c_p)`` pulses with the loop gain
    ``g = K_p K_PPF omega_max T N_enc / (2 pi 32767)``. That is at most the one pulse
    the band allows while ``g (1 + T_r / T) <= 1``, whatever ``dz``; above 2 the sampled
    loop itself oscillates and no dead zone stops it (the criterion says so). At rest
    the derivative term of a PD loop is zero, so ``kd`` does not enter.

    The thesis used 500 (Fig. 3-23, section 4.2.3) with gains 0.8 to 10 and the same
    2400-count encoder (12 counts a full step): 35 to 70 would have stopped the chatter,
    and 500 leaves the loop stopping up to ``500 / K_p`` counts (4 to 52 full steps)
    short of the set-point, the loss of precision section 3.3 notes.
    """
    from .._validation import check_positive

    gain = _k_ppf_keyword(k_ppf, gain, "chatter_dead_zone")
    kp = check_positive(kp, "kp")
    cpr = check_positive(counts_per_rev, "counts_per_rev")
    f_fb = check_positive(feedback_rate_hz, "feedback_rate_hz")
    spr = int(check_positive(steps_per_rev, "steps_per_rev"))
    micro = int(check_positive(microsteps, "microsteps"))
    c_p = cpr / (spr * micro)
    band = c_p / 2.0 + 1.0
    counts = float(min(math.ceil(kp * band - 1e-9), FULL_SCALE - 1))
    g = None
    crit = (f"dead zone = ceil(kp (c_p / 2 + 1)) = ceil({kp:g} x ({c_p:g} / 2 + 1)): the loop "
            "stops within half a pulse plus one encoder count of the set-point, so it "
            "neither hunts nor steps across it")
    if omega_max_rad_s is not None:
        g = kp * gain * float(omega_max_rad_s) * cpr / (f_fb * 2.0 * math.pi * FULL_SCALE)
        g_eff = g * (1.0 + ramp_period_s * f_fb)
        if g_eff > 2.0:
            crit += (f"; the sampled loop's gain {g_eff:.2f} exceeds 2: it oscillates "
                     "whatever the dead zone (lower kp or raise the feedback rate)")
    return {"counts": counts, "error_band_counts": counts / kp, "counts_per_pulse": c_p,
            "loop_gain": g, "kp": kp, "kd": float(kd), "feedback_rate_hz": f_fb,
            "thesis_counts": THESIS_DEAD_ZONE,
            "thesis_error_band_counts": THESIS_DEAD_ZONE / kp, "criterion": crit}


def _k_ppf_keyword(k_ppf: float | None, gain: float | None, where: str) -> float:
    """``K_PPF`` from a function's ``k_ppf`` keyword or its deprecated old name ``gain``.

    Parameters
    ----------
    k_ppf : float or None
        The keyword's value; None: not given. [1]
    gain : float or None
        The old keyword's value; None: not given (else a ``DeprecationWarning``: it is
        removed in vibelab 0.2). [1]
    where : str
        The function's name, for the messages.

    Returns
    -------
    float
        The one given, else 1. [1]

    Raises
    ------
    ParameterError
        Both given.
    """
    if gain is None:
        return 1.0 if k_ppf is None else k_ppf
    import warnings

    warnings.warn(f"{where}(gain=...) is deprecated and is removed in vibelab 0.2; use "
                  "k_ppf=", DeprecationWarning, stacklevel=3)
    if k_ppf is not None:
        raise ParameterError(f"{where} got both k_ppf and gain (its old name)",
                             hint="give k_ppf only")
    return gain


#: The PPF's configuration: the firmware's parameters and what identification found
#: (system, practical maximum, accelerations, provenance): one class,
#: :class:`vibelab.drive.firmware.PpfConfig`, which the simulator runs as it is.
PpfConfig = _fw.PpfConfig


def _check_system(config: PpfConfig) -> None:
    """A configuration written to a file says its system (the file's name and guard do)."""
    if config.system is None:
        raise ParameterError("the PPF configuration has no system, so no file can be "
                             "named for it", hint="give PpfConfig(system='motor') or 'drive'")


_KEYS = ("system", "omega_max_rad_s", "k_ppf", "alpha_rate", "ramp_period_s", "dead_zone",
         "full_scale", "practical_max_velocity_rad_s", "acceleration_rad_s_per_step",
         "acceleration_rad_s2", "avoid_bands_rad_s")
_COMMENTS = {"omega_max_rad_s": "full-scale velocity", "alpha_rate": "ramp divisor, eq. 3.14",
             "dead_zone": "control-signal counts"}


def _values(config: PpfConfig) -> dict:
    return {"system": config.system, "omega_max_rad_s": float(config.omega_max_rad_s),
            "k_ppf": float(config.k_ppf), "alpha_rate": float(config.alpha_rate),
            "ramp_period_s": float(config.ramp_period_s),
            "dead_zone": int(round(config.dead_zone)) if float(config.dead_zone).is_integer()
            else float(config.dead_zone),
            "full_scale": int(config.full_scale),
            "practical_max_velocity_rad_s": config.practical_max_velocity_rad_s,
            "acceleration_rad_s_per_step": config.acceleration_rad_s_per_step,
            "acceleration_rad_s2": config.acceleration_rad_s2,
            "avoid_bands_rad_s": [[lo, hi] for lo, hi in config.avoid_bands_rad_s]}


def ppf_toml(config: PpfConfig, provenance: Mapping | None = None) -> str:
    """The text of ``ppf_<system>.toml``: ``[ppf]`` and ``[provenance]``.

    Parameters
    ----------
    config : PpfConfig
        The configuration; the absent (not identified) values are left out.
    provenance : mapping, optional
        Entries added to ``[provenance]`` after the vibelab version, the creation time
        and the configuration's own provenance (later ones win).

    Returns
    -------
    str
        TOML that :func:`load_ppf` reads back to the same configuration.
    """
    from .. import __version__

    _check_system(config)
    prov = {"vibelab_version": __version__,
            "created_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")}
    prov.update(dict(config.provenance))
    prov.update(dict(provenance or {}))
    lines = ["# PPF configuration written by vibelab (vibelab.identify.write_ppf).",
             "# Read it back with vibelab.identify.load_ppf; the C header beside it is the same.",
             "[ppf]"]
    for k, v in _values(config).items():
        if v is None:
            continue  # absent = not identified
        c = _COMMENTS.get(k)
        lines.append(f"{k} = {toml_value(v)}" + (f"  # {c}" if c else ""))
    lines += ["", "[provenance]"]
    for k, v in prov.items():
        if v is None:
            continue
        lines.append(f"{toml_key(k)} = {toml_value(_plain(v))}")
    return "\n".join(lines) + "\n"


def _plain(v):
    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items() if x is not None}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v if x is not None]
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, Path):
        return str(v)
    return v


def ppf_header(config: PpfConfig) -> str:
    """A C header with the configuration for the ATmega firmware (thesis Appendix A).

    Velocities become step frequencies only on the target (it knows its step angle);
    the header gives SI values as float literals plus the integers the PPF compares.

    Parameters
    ----------
    config : PpfConfig
        The configuration to write.

    Returns
    -------
    str
        The header's text, with an include guard named for the system.
    """
    _check_system(config)
    g = f"VIBELAB_PPF_{config.system.upper()}_H"
    d = config.dead_zone
    check = dict(config.provenance).get("ppf_check")
    if isinstance(check, Mapping) and check.get("verified"):
        said = (f" * Verified on the simulated twin of the rig {check.get('rig') or ''} "
                f"(sha256 {check.get('twin')}): {check.get('summary') or 'held'}.")
    elif isinstance(check, Mapping):
        said = (" * NOT verified on a simulated twin of the rig: "
                f"{check.get('reason') or check.get('summary') or 'no reason given'}.")
    else:
        said = " * Not checked on a simulated twin of the rig."
    lines = [
        f"/* PPF configuration for the {config.system} system, written by vibelab.",
        " * The same values as ppf_" + config.system + ".toml; regenerate, do not edit.",
        said.replace("*/", "* /") + " */",
        f"#ifndef {g}", f"#define {g}", "",
        f"#define PPF_OMEGA_MAX_RAD_S      {config.omega_max_rad_s!r}f  /* full-scale velocity */",
        f"#define PPF_K_PPF                {float(config.k_ppf)!r}f",
        f"#define PPF_ALPHA_RATE           {int(round(config.alpha_rate))}     "
        "/* ramp updates per jump, eq. 3.14 */",
        f"#define PPF_RAMP_PERIOD_US       {int(round(config.ramp_period_s * 1e6))}UL",
        f"#define PPF_DEAD_ZONE            {int(round(d))}     /* |u| <= this: no motion */",
        f"#define PPF_FULL_SCALE           {int(config.full_scale)}",
    ]
    if config.practical_max_velocity_rad_s is not None:
        lines.append(f"#define PPF_PRACTICAL_MAX_RAD_S  {config.practical_max_velocity_rad_s!r}f")
    if config.acceleration_rad_s_per_step is not None:
        lines.append(f"#define PPF_ACCEL_RAD_S_PER_STEP {config.acceleration_rad_s_per_step!r}f")
    if config.acceleration_rad_s2 is not None:
        lines.append(f"#define PPF_ACCEL_RAD_S2         {config.acceleration_rad_s2!r}f")
    n = len(config.avoid_bands_rad_s)
    lines.append(f"#define PPF_N_AVOID_BANDS        {n}")
    if n:
        body = ", ".join(f"{{{lo!r}f, {hi!r}f}}" for lo, hi in config.avoid_bands_rad_s)
        lines.append(f"static const float PPF_AVOID_BANDS_RAD_S[{n}][2] = {{{body}}};")
    lines += ["", f"#endif /* {g} */", ""]
    return "\n".join(lines)


def write_ppf(config: PpfConfig, toml_path, header_path=None, *,
              provenance: Mapping | None = None) -> None:
    """Write ``ppf_<system>.toml`` (and the C header) atomically via :mod:`vibelab.io.output`.

    Parameters
    ----------
    config : PpfConfig
    toml_path : str or os.PathLike
    header_path : str or os.PathLike, optional
        ``ppf_<system>.h``; not written when None.
    provenance : mapping, optional
        Added to the ``[provenance]`` table (rig, runs used, rules applied ...).
    """
    from ..io.output import write_text

    if not isinstance(config, PpfConfig):
        raise ParameterError(f"config must be a vibelab.identify.PpfConfig, got "
                             f"{type(config).__name__}")
    text = ppf_toml(config, provenance)
    header = ppf_header(config) if header_path is not None else None
    write_text(toml_path, text)
    if header is not None:
        write_text(header_path, header)


def load_ppf(path) -> PpfConfig:
    """Read and validate a ``ppf_<system>.toml``.

    Parameters
    ----------
    path : str or os.PathLike
        The file (as :func:`write_ppf` writes it).

    Returns
    -------
    PpfConfig
        The configuration, with the file's ``[provenance]``.

    Raises
    ------
    ConfigError
        Not a regular file (a folder, a FIFO), larger than 1 MB, unreadable, not TOML,
        no ``[ppf]`` table, an unknown or missing key, a value of the wrong type or out
        of range; the message names the key and the fix.
    """
    path = Path(path)
    if path.exists() and not path.is_file():  # a folder, a FIFO, a device: never read
        what = "a folder" if path.is_dir() else "not a regular file"
        raise ConfigError(f"is {what}, not a PPF configuration", path=path,
                          hint="give the ppf_<system>.toml that vibelab identify wrote")
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read(1 << 20)  # a configuration is a few hundred bytes
            if fh.read(1):
                raise ConfigError("is larger than 1 MB, not a PPF configuration", path=path,
                                  hint="give the ppf_<system>.toml that vibelab "
                                       "identify wrote")
        data = tomllib.loads(text)
    except FileNotFoundError:
        raise ConfigError("no such file", path=path,
                          hint="give the ppf_<system>.toml that vibelab identify wrote") from None
    except PermissionError:
        raise ConfigError("cannot be read (permission denied)", path=path,
                          hint="give a ppf_<system>.toml you may read") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"not valid TOML ({exc})", path=path,
                          hint="fix the syntax or write it again with vibelab") from None
    ppf = data.get("ppf")
    if not isinstance(ppf, dict):
        raise ConfigError("no [ppf] table", path=path,
                          hint="a PPF configuration starts with a [ppf] table")
    unknown = sorted(set(ppf) - set(_KEYS))
    if unknown:
        raise ConfigError(f"unknown key(s) {unknown} in [ppf]", path=path,
                          hint=f"valid keys are {list(_KEYS)}")
    for k in ("system", "omega_max_rad_s"):
        if k not in ppf:
            raise ConfigError(f"[ppf] has no {k}", path=path, hint=f"add {k} = ...")
    kw = {}
    for k, v in ppf.items():
        if k == "system":
            if v not in SYSTEMS:
                raise ConfigError(f"[ppf] system must be \"motor\" or \"drive\", got {v!r}",
                                  path=path, hint='write system = "motor"')
            kw["system"] = v
        elif k == "avoid_bands_rad_s":
            if not (isinstance(v, list) and all(isinstance(b, list) and len(b) == 2 and all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) for x in b)
                    for b in v)):
                raise ConfigError("[ppf] avoid_bands_rad_s must be a list of [low, high] "
                                  "pairs", path=path, hint="write e.g. [[12.0, 14.5]] or []")
            kw[k] = tuple((float(a), float(b)) for a, b in v)
        else:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ConfigError(f"[ppf] {k} must be a number, got {v!r}", path=path,
                                  hint=f"write {k} = <number>")
            kw[k] = int(v) if k == "full_scale" else float(v)
    prov = data.get("provenance", {})
    if not isinstance(prov, dict):
        raise ConfigError("[provenance] must be a table", path=path)
    try:
        return PpfConfig(**kw, provenance=prov)
    except ParameterError as exc:
        raise ConfigError(f"[ppf] {exc.message}", path=path,
                          hint="correct the value (or identify the system again)") from None




def simulation_params(config: PpfConfig, experiment: str, given=None) -> dict:
    """The simulated experiment's parameters that run ``config`` (``simulate --ppf``).

    Parameters
    ----------
    config : PpfConfig
    experiment : {"ppf_tuning", "step_response"}
    given : mapping, optional
        Parameters given besides (``--param``); they must not set the PPF's again.

    Returns
    -------
    dict
        ``given`` plus ``omega_max_rad_s``, ``alpha_rate``, ``dead_zone``, ``ppf_gain``,
        ``avoid_bands_rad_s`` when the configuration has bands and, for ppf_tuning
        without a ``control_signal``, the full scale (the run then tests the
        configuration's maximum).

    Raises
    ------
    ParameterError
        Another experiment, a PPF parameter given twice, or a ramp period the simulated
        firmware does not have.
    """
    if experiment not in ("ppf_tuning", "step_response"):
        raise ParameterError(f"--ppf applies to ppf_tuning and step_response, not {experiment}",
                             hint="drop --ppf, or simulate ppf_tuning / step_response")
    given = dict(given or {})
    keys = ("omega_max_rad_s", "alpha_rate", "dead_zone", "ppf_gain")
    twice = sorted(k for k in keys if k in given)
    if twice:
        raise ParameterError(f"--param {', '.join(twice)} given besides --ppf",
                             hint="the PPF configuration file sets them; edit it instead")
    if not math.isclose(config.ramp_period_s, _fw.RAMP_PERIOD_S, rel_tol=1e-9):
        raise ParameterError(
            f"ramp_period_s = {config.ramp_period_s} s: the simulated firmware's ramp runs "
            f"every {_fw.RAMP_PERIOD_S} s (the MIPPF's I2C period)",
            hint=f"set ramp_period_s = {_fw.RAMP_PERIOD_S} in the file")
    out = {**given, "omega_max_rad_s": float(config.omega_max_rad_s),
           "alpha_rate": float(config.alpha_rate), "dead_zone": float(config.dead_zone),
           "ppf_gain": float(config.k_ppf)}
    if config.avoid_bands_rad_s:  # the firmware honours them (a ramp never dwells in one)
        out["avoid_bands_rad_s"] = tuple(tuple(b) for b in config.avoid_bands_rad_s)
    if experiment == "ppf_tuning" and "control_signal" not in given:
        out["control_signal"] = float(config.full_scale)
    return out


# --------------------------------------------------------------------------- ppf_tuning run
class PpfTuningResult(RunResult, experiment="ppf_tuning"):
    """What a ``ppf_tuning`` (MIPPF) run gives (:func:`ppf_tuning`).

    Attributes
    ----------
    measured_max_velocity_rad_s : float
        The +u plateau's velocity. [rad/s]
    measured_acceleration_rad_s2 : float or None
        10-90 % of the +u -> -u reversal. [rad/s^2]
    stalled : bool
        The rotor lost synchronism.
    k_ppf : float or None
        Measured ``K_PPF`` = plateau / ``omega_max``. [1]
    omega_max_rad_s : float
        The PPF's full-scale velocity. [rad/s]
    """

    measured_max_velocity_rad_s: float | None = None
    measured_acceleration_rad_s2: float | None = None
    stalled: bool | None = None
    k_ppf: float | None = None
    omega_max_rad_s: float | None = None


@register("ppf_tuning", role="analyse")
def ppf_tuning(recordings, *, system: str, params: Mapping, rig=None,
               steady_fraction: float = 0.02, path=None) -> RunAnalysis:
    """Measured max velocity and acceleration under the PPF (thesis 4.2.3, Tables 5-4/5-5).

    Parameters
    ----------
    recordings : Recording or dict of Recording
        ``motor_angle`` [rad] and ``control_signal`` [1]; ``command_steps`` when present.
    system : str
    params : mapping
        ``omega_max_rad_s`` [rad/s] (required), ``ppf_gain`` [1] (1 if absent).
    rig : Rig, optional
        For the full-step angle.
    steady_fraction : float
        Steady state: where the encoder velocity stays within this fraction of its
        plateau value. [1]
    path : str or os.PathLike, optional
        The run's file, named in the errors.

    Returns
    -------
    RunAnalysis
        ``result``: ``measured_max_velocity_rad_s`` (the steady velocity under ``+u``),
        ``measured_acceleration_rad_s2`` (the mean acceleration of the reversal from
        ``+v`` to ``-v``, between 10 % and 90 % of the swing), ``stalled``, ``k_ppf``
        (measured / ``omega_max``, the thesis's ratio, e.g. 58/80 in Table 5-4).

    Notes
    -----
    The MIPPF holds ``+u`` until steady state, then switches to ``-u`` (section 4.2.3).
    The plateau is the median of a 20 ms-difference velocity over the last quarter of the
    ``+u`` hold (steady: every value there within ``steady_fraction``). Stalled: the
    encoder lost synchronism with the commanded steps (a pole pitch, as in
    :func:`vibelab.identify.limits.max_velocity`) when ``command_steps`` is there, else
    the ``-u`` plateau is not within 10 % of minus the ``+u`` one.
    ``k_ppf`` is what eq. 3.13's ``K_PPF`` must be for ``omega_max`` to be the velocity
    at full scale: ``measured / omega_max`` (``evidence`` also gives it normalised by
    the control signal used, ``measured / (omega_max u / 32767)``).
    """
    from .limits import following_error, loss_of_synchronism

    rec = pick_recording(recordings, ("motor_angle", "control_signal"), path)
    check_length(rec, 20, "a ppf_tuning analysis", path)
    om = number_param(params, "omega_max_rad_s", required=True, positive=True, path=path)
    t = rec.time
    th = channel(rec, "motor_angle")
    u = channel(rec, "control_signal")
    warnings = []
    n = max(3, int(round(0.02 * rec.fs)))
    if th.size <= 2 * n:
        raise ParameterError("the run is too short for a ppf_tuning analysis", path=path)
    v = np.full(th.size, np.nan)
    v[n // 2:n // 2 + th.size - n] = (th[n:] - th[:-n]) * rec.fs / n
    pos = np.flatnonzero(u > 0)
    neg = np.flatnonzero(u < 0)
    if pos.size == 0:
        raise ParameterError("the run's control_signal is never positive: no MIPPF +u hold",
                             path=path, hint="a ppf_tuning run holds +u, then -u")
    u_max = float(np.max(u))
    p0, p1 = pos[0], pos[-1]
    # the plateau: the last quarter of the +u hold (the ramp and any ringing are over)
    # (less the last half window, whose difference already sees the switch)
    plateau = v[p1 - max(2 + n, (p1 - p0) // 4):p1 - n // 2 - 1]
    v_plus = float(np.nanmedian(plateau)) if np.isfinite(plateau).any() else float("nan")
    steady = bool(np.nanmax(np.abs(plateau - v_plus)) <= max(steady_fraction * abs(v_plus),
                                                             0.5)) if np.isfinite(v_plus) else False
    if not steady:
        warnings.append("the velocity over the last quarter of the +u hold is not steady "
                        "(ringing, a slip, or too short a hold)")
    accel = None
    v_minus = None
    if neg.size:
        n0, n1 = neg[0], neg[-1]
        pl = v[n1 - max(2 + n, (n1 - n0) // 4):n1 - n // 2 - 1]
        v_minus = float(np.nanmedian(pl)) if np.isfinite(pl).any() else None
        if v_minus is not None and np.isfinite(v_plus):
            seg = slice(p1, n0 + (n1 - n0) // 2)
            vs, ts = v[seg], t[seg]
            hi = v_plus - 0.1 * (v_plus - v_minus)
            lo = v_plus - 0.9 * (v_plus - v_minus)
            i_hi = np.flatnonzero(vs <= hi)
            i_lo = np.flatnonzero(vs <= lo)
            if i_hi.size and i_lo.size and ts[i_lo[0]] > ts[i_hi[0]]:
                accel = float(0.8 * (v_plus - v_minus) / (ts[i_lo[0]] - ts[i_hi[0]]))
    else:
        warnings.append("no -u hold: no acceleration measured")
    alpha = step_angle(rig)
    if "command_steps" in rec.channels:
        err = following_error(t, th, None, rec["command_steps"], alpha)
        k = loss_of_synchronism(t, err, step_angle_rad=alpha)
        stalled = k is not None
        crit = "following error grew by a pole pitch (4 full steps)"
    else:
        k = None
        stalled = not (v_minus is not None and abs(v_minus + v_plus) <= 0.1 * abs(v_plus))
        crit = "-u plateau not within 10 % of minus the +u plateau"
        warnings.append("no command_steps channel: stall judged from the plateaus")
    res = {"measured_max_velocity_rad_s": v_plus, "measured_acceleration_rad_s2": accel,
           "stalled": bool(stalled), "k_ppf": v_plus / om if np.isfinite(v_plus) else None,
           "omega_max_rad_s": om}
    ev = {"criterion": crit, "control_signal": u_max,
          "k_ppf_per_control_signal": v_plus / (om * u_max / FULL_SCALE)
          if np.isfinite(v_plus) else None,
          "velocity_minus_rad_s": v_minus, "steady": steady,
          "stall_time_s": None if k is None else float(t[k])}

    def plot(ax):
        ax.plot(t, v, lw=0.8, label="encoder velocity (20 ms)")
        ax.plot(t, om * np.clip(u, -FULL_SCALE, FULL_SCALE) / FULL_SCALE, lw=1,
                label="omega_max u / 32767")
        ax.axhline(v_plus, color="g", ls=":", label=f"measured max {v_plus:.2f} rad/s")
        if k is not None:
            ax.axvline(t[k], color="r", ls="--", label="loss of synchronism")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("velocity [rad/s]")

    return RunAnalysis("ppf_tuning", system, res, ev, tuple(warnings),
                       None if path is None else str(path), plot)
