"""The firmware's pre-processing filter (PPF) and the manual-input PPF (MIPPF).

**PPF** (thesis eq. 3.13-3.14, Figs. 3-23 and 3-24) maps a control signal ``u`` in
``[-32767, 32767]`` to a velocity (linear, with ``omega_max`` at full scale, gain
``K_PPF`` and a dead-zone) and ramps its internal signal so a jump of ``delta u`` is
spread over ``alpha_rate`` ramp updates (:func:`ppf_velocity`, :func:`ppf_ramp_update`,
:func:`ppf_pulses`); :class:`PpfRunner` runs it chunk by chunk.
**MIPPF** (manual-input PPF): a user-set control signal re-sent to the PPF every 10 ms
(Appendix A's I2C loop), :func:`mippf_signal` and :func:`run_ppf`.

References
----------
J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014: section 3.3 (eq. 3.13, 3.14,
Figs. 3-23 and 3-24), Tables 5-4 and 5-5, Appendix A (the MIPPF loop).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ...errors import ParameterError
from ...experiments import CONTROL_FULL_SCALE, PPF_DEFAULTS
from ...rig import SYSTEMS
from .._ppf_kernel import _ppf_run_core
from .ffc import FirmwareTiming, PulseTrain, _finite, _positive, realise_intervals

__all__ = [
    "U_MAX",
    "RAMP_PERIOD_S",
    "PpfConfig",
    "PpfState",
    "PpfRunner",
    "ppf_velocity",
    "ppf_pulse_frequency",
    "ppf_ramp_update",
    "ppf_pulses",
    "mippf_signal",
    "run_ppf",
]

#: Full scale of the 16-bit signed control signal sent to the PPF over I2C (Fig. 3-23).
U_MAX = CONTROL_FULL_SCALE
#: Period of the PPF's ramp update and of the MIPPF's I2C loop (Appendix A: 10 ms). [s]
RAMP_PERIOD_S = 0.01


#: The version in which the deprecated names of the PPF gain (``gain``) are removed.
_GAIN_REMOVED_IN = "0.2"


def _gain_deprecated(what: str) -> None:
    warnings.warn(f"PpfConfig {what} 'gain' is deprecated and is removed in vibelab "
                  f"{_GAIN_REMOVED_IN}; use 'k_ppf' (K_PPF, as in ppf_<system>.toml and "
                  "results.json)", DeprecationWarning, stacklevel=3)


@dataclass(frozen=True, init=False)
class PpfConfig:
    """Configuration of the pre-processing filter (thesis Fig. 3-23), and what identified it.

    The firmware runs the first six parameters; the rest are what identification found
    (:mod:`vibelab.identify.ppf` writes them to ``ppf_<system>.toml``): the firmware
    ignores them, and :meth:`firmware` drops them. ``vibelab.identify.PpfConfig`` is
    this class.

    Parameters
    ----------
    omega_max_rad_s : float
        Velocity at full-scale control signal. [rad/s]
    alpha_rate : float
        Ramp divisor of eq. 3.14: a jump ``delta u`` of the input is spread over
        ``alpha_rate`` ramp updates (>= 1; 1 = no ramp). [1]
    dead_zone : float
        Control signals with ``|u| <= dead_zone`` give no motion (Fig. 3-24). [1]
    k_ppf : float
        ``K_PPF`` of eq. 3.13 (experimentally determined; 1 makes ``omega_max`` the
        full-scale velocity in rad/s). [1] The thesis's tuned PPF values (Tables 5-4,
        5-5: ``omega_max`` 80 and 60) gave 58 and 64 rad/s measured, i.e.
        ``K_PPF = 0.725`` (motor) and ``1.07`` (drive): the thesis does not report its
        gains, and blames timing in the three-stage chain (section 5.3.1). The key
        ``k_ppf`` of ``ppf_<system>.toml`` and ``results.json``, ``PPF_K_PPF`` of the C
        header; the experiments' parameter is ``ppf_gain``. None: 1.
    ramp_period_s : float
        Time between ramp updates. [s] 10 ms is the MIPPF's I2C period (Appendix A:
        ``delayMicroseconds(10000 - ...)``). With it, Table 5-4's ``alpha_rate = 25``
        spreads the +30000 -> -30000 switch at 58 rad/s full scale over 0.25 s,
        425 rad/s^2 (measured 400), and Table 5-5's 35 at 64 rad/s over 0.35 s,
        335 rad/s^2 (measured 300).
    avoid_bands_rad_s : sequence of (float, float)
        Velocity bands ``(low, high)`` (of ``|omega|``) in which no ramp level may
        dwell: the ramp crosses a band within one update (:func:`ppf_ramp_update`).
        [rad/s] Empty (default): the thesis's PPF, which has none. Overlapping bands
        are merged.
    system : {"motor", "drive"} or None
        The system the configuration was identified for; None: not said (a
        configuration that is only run, not written to a file).
    full_scale : int
        Control-signal full scale, the 16-bit signal's 32767 (the only value). [1]
    practical_max_velocity_rad_s : float or None
        Identified: the stall velocity less the margin. [rad/s]
    acceleration_rad_s_per_step : float or None
        Identified: the safe one-step velocity jump. [rad/s]
    acceleration_rad_s2 : float or None
        Identified: the acceleration of the PPF's ramp for a full-scale reversal,
        ``2 K omega_max / (alpha_rate T_ramp)``. [rad/s^2]
    provenance : mapping
        Where it came from (version, time, rig, runs, rules); not compared.
    gain : float, optional
        Deprecated name of ``k_ppf`` (removed in 0.2; a ``DeprecationWarning``). [1]

    Raises
    ------
    ParameterError
        A value out of its range, or both ``k_ppf`` and ``gain`` given.

    References
    ----------
    Cloutier 2014, section 3.3, eq. 3.13-3.14, Figs. 3-23 and 3-24, Tables 5-4 and 5-5.
    """

    omega_max_rad_s: float = PPF_DEFAULTS["omega_max_rad_s"]
    alpha_rate: float = PPF_DEFAULTS["alpha_rate"]
    dead_zone: float = PPF_DEFAULTS["dead_zone"]
    k_ppf: float = PPF_DEFAULTS["k_ppf"]
    ramp_period_s: float = RAMP_PERIOD_S
    avoid_bands_rad_s: tuple = ()
    system: str | None = None
    full_scale: int = U_MAX
    practical_max_velocity_rad_s: float | None = None
    acceleration_rad_s_per_step: float | None = None
    acceleration_rad_s2: float | None = None
    provenance: Mapping = field(default_factory=dict, compare=False)

    def __init__(self, omega_max_rad_s: float = PPF_DEFAULTS["omega_max_rad_s"],
                 alpha_rate: float = PPF_DEFAULTS["alpha_rate"],
                 dead_zone: float = PPF_DEFAULTS["dead_zone"], k_ppf: float | None = None,
                 ramp_period_s: float = RAMP_PERIOD_S, avoid_bands_rad_s=(),
                 system: str | None = None, full_scale: int = U_MAX,
                 practical_max_velocity_rad_s: float | None = None,
                 acceleration_rad_s_per_step: float | None = None,
                 acceleration_rad_s2: float | None = None, provenance: Mapping | None = None,
                 *, gain: float | None = None):
        if gain is not None:
            _gain_deprecated("keyword")
            if k_ppf is not None:
                raise ParameterError("PpfConfig got both k_ppf and gain (its old name)",
                                     hint="give k_ppf only")
            k_ppf = gain
        values = {"omega_max_rad_s": omega_max_rad_s, "alpha_rate": alpha_rate,
                  "dead_zone": dead_zone,
                  "k_ppf": PPF_DEFAULTS["k_ppf"] if k_ppf is None else k_ppf,
                  "ramp_period_s": ramp_period_s, "avoid_bands_rad_s": avoid_bands_rad_s,
                  "system": system, "full_scale": full_scale,
                  "practical_max_velocity_rad_s": practical_max_velocity_rad_s,
                  "acceleration_rad_s_per_step": acceleration_rad_s_per_step,
                  "acceleration_rad_s2": acceleration_rad_s2,
                  "provenance": {} if provenance is None else provenance}
        for name, value in values.items():
            object.__setattr__(self, name, value)
        self.__post_init__()

    def __post_init__(self):
        _positive("omega_max_rad_s", self.omega_max_rad_s)
        a = _positive("alpha_rate", self.alpha_rate)
        if a < 1:
            raise ParameterError(f"alpha_rate must be >= 1 (ramp updates), got {a}")
        dz = _positive("dead_zone", self.dead_zone, allow_zero=True)
        if dz >= U_MAX:
            raise ParameterError(f"dead_zone must be below {U_MAX}, got {dz}")
        _positive("k_ppf", self.k_ppf)
        _positive("ramp_period_s", self.ramp_period_s)
        bands = []
        try:
            given = list(self.avoid_bands_rad_s or ())
        except TypeError:
            raise ParameterError(f"avoid_bands_rad_s must be a sequence of (low, high) pairs, "
                                 f"got {self.avoid_bands_rad_s!r}") from None
        for b in given:
            try:
                lo, hi = (float(x) for x in b)
            except (TypeError, ValueError):
                raise ParameterError(f"avoid band {b!r} must be a (low, high) pair [rad/s]",
                                     hint="write e.g. [(6.5, 7.6)]") from None
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
                raise ParameterError(f"avoid band {b!r} must be [low, high] with "
                                     "0 <= low <= high [rad/s]")
            bands.append((lo, hi))
        merged: list = []  # overlapping bands are one band: the ramp crosses both at once
        for lo, hi in sorted(bands):
            if merged and lo <= merged[-1][1]:
                merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
            else:
                merged.append((lo, hi))
        object.__setattr__(self, "avoid_bands_rad_s", tuple(merged))
        if self.system is not None and self.system not in SYSTEMS:
            raise ParameterError(f"system must be 'motor' or 'drive', got {self.system!r}")
        if self.full_scale != U_MAX:
            raise ParameterError(f"full_scale must be {U_MAX} (the 16-bit signal), "
                                 f"got {self.full_scale}")
        for name in ("practical_max_velocity_rad_s", "acceleration_rad_s_per_step",
                     "acceleration_rad_s2"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise ParameterError(f"{name} must be > 0, got {v!r}")
        if not isinstance(self.provenance, Mapping):
            raise ParameterError(f"provenance must be a mapping, got "
                                 f"{type(self.provenance).__name__}")
        object.__setattr__(self, "provenance", dict(self.provenance))

    @property
    def gain(self) -> float:
        """Deprecated name of :attr:`k_ppf` (removed in 0.2). [1]"""
        _gain_deprecated("attribute")
        return self.k_ppf

    def firmware(self) -> PpfConfig:
        """Just the firmware's parameters: the identification's findings dropped.

        Returns
        -------
        PpfConfig
            The same ``omega_max_rad_s``, ``alpha_rate``, ``dead_zone``, ``k_ppf``,
            ``ramp_period_s`` and ``avoid_bands_rad_s``; no system, no findings, no
            provenance (so two proposals the firmware runs alike compare equal).
        """
        return PpfConfig(self.omega_max_rad_s, self.alpha_rate, self.dead_zone, self.k_ppf,
                         self.ramp_period_s, self.avoid_bands_rad_s)

    def ramp_acceleration_rad_s2(self) -> float:
        """The ramp's acceleration for a full-scale reversal. [rad/s^2]

        Returns
        -------
        float
            ``2 K_PPF omega_max / (alpha_rate T_ramp)``: the velocity swings from
            ``+K omega_max`` to ``-K omega_max`` over ``alpha_rate`` updates (eq. 3.14).
            [rad/s^2]
        """
        return 2.0 * self.k_ppf * self.omega_max_rad_s / (self.alpha_rate * self.ramp_period_s)

    def band_limits(self) -> tuple:
        """The avoid bands as open intervals of the internal control signal. [1]

        Returns
        -------
        tuple of (float, float)
            For each band ``(low, high)`` [rad/s] the two signed intervals
            ``(u_low, u_high)`` and ``(-u_high, -u_low)`` with
            ``u = 32767 omega / (K_PPF omega_max)``, sorted. [1]
        """
        scale = U_MAX / (self.k_ppf * self.omega_max_rad_s)
        out = []
        for lo, hi in self.avoid_bands_rad_s:
            if hi > lo:
                out += [(lo * scale, hi * scale), (-hi * scale, -lo * scale)]
        return tuple(sorted(out))


@dataclass(frozen=True)
class PpfState:
    """State of the PPF ramp: internal signal, its target and increment per update."""

    u: float = 0.0  #: ramped internal control signal [1]
    target: float = 0.0  #: last input received [1]
    increment: float = 0.0  #: change per ramp update [1]


def ppf_velocity(u, config: PpfConfig) -> np.ndarray:
    """Velocity mapping with dead-zone, thesis eq. 3.13 and Fig. 3-24. [rad/s]

    Parameters
    ----------
    u : array_like
        Control signal, clipped to ``[-32767, 32767]``. [1]
    config : PpfConfig
        ``omega_max``, ``k_ppf`` and dead-zone.

    Returns
    -------
    ndarray
        ``K_PPF omega_max u / 32767`` for ``|u| > dead_zone``, else 0. [rad/s]

    Notes
    -----
    Eq. 3.13 writes ``f_P = K_PPF (omega_MAX) |u(t)|`` with the sign of ``u`` setting
    the direction. Here the normalisation by the full scale is explicit, so
    ``omega_max`` is the velocity at ``u = 32767`` when ``K_PPF = 1``; the pulse
    frequency is :func:`ppf_pulse_frequency`. Fig. 3-24 shows the dead-zone cutting the
    line through the origin (a step up to ``K omega_max dz / 32767`` at its edge),
    which is what is implemented.
    """
    u = np.clip(np.asarray(u, dtype=np.float64), -U_MAX, U_MAX)
    v = config.k_ppf * config.omega_max_rad_s * u / U_MAX
    return np.where(np.abs(u) > config.dead_zone, v, 0.0)


def ppf_pulse_frequency(u, config: PpfConfig, alpha: float) -> np.ndarray:
    """Pulse frequency ``f_P = |omega(u)| / alpha`` of eq. 3.13. [Hz]

    Parameters
    ----------
    u : float or array_like
        Control signal, in the PPF's 16-bit counts (full scale ``U_MAX``). [1]
    config : PpfConfig
        The PPF's ``omega_max_rad_s``, ``dead_zone`` and ``k_ppf``.
    alpha : float
        Motor angle of one pulse. [rad]

    Returns
    -------
    ndarray
        The pulse frequency the PPF issues at ``u`` (0 in the dead zone). [Hz]
    """
    return np.abs(ppf_velocity(u, config)) / alpha


def ppf_ramp_update(state: PpfState, u_in: float, config: PpfConfig) -> PpfState:
    """One ramp update of the PPF, thesis eq. 3.14.

    Parameters
    ----------
    state : PpfState
        State before the update.
    u_in : float
        Control signal received (clipped to full scale). [1]
    config : PpfConfig
        ``alpha_rate``.

    Returns
    -------
    PpfState
        After the update.

    Notes
    -----
    A new input sets the increment ``delta f_size = delta u / alpha_rate`` (eq. 3.14,
    with ``delta u = u_in - u``); every update then moves the internal signal by that
    increment until it reaches the input, so any jump takes ``ceil(alpha_rate)``
    updates: a linear ramp of the velocity at
    ``K omega_max delta u / (32767 alpha_rate T_ramp)``.

    Avoid bands (``config.avoid_bands_rad_s``, open intervals of ``|omega|``): a level
    that would fall inside a band is moved to the band's far edge when the input lies
    beyond the band (the ramp jumps over it in this one update), else to its near
    edge (an input inside a band is served at the band's edge on the side the ramp
    comes from: the band is never a level the PPF dwells on). The thesis's PPF has no
    bands (section 3.3); its future work asks the PPF to avoid the resonant
    velocities (section 6.1), which is this.
    """
    u_in = float(np.clip(_finite("u_in", u_in), -U_MAX, U_MAX))
    target, inc = state.target, state.increment
    if u_in != target:
        target = u_in
        inc = (u_in - state.u) / config.alpha_rate
    if inc == 0.0:
        return PpfState(u=state.u, target=target, increment=0.0)
    u = state.u + inc
    done = (inc > 0 and u >= target) or (inc < 0 and u <= target)
    if done:
        u = target
    limits = config.band_limits() if config.avoid_bands_rad_s else ()
    for _ in range(len(limits)):  # overlapping bands: the edge of one may lie in the next
        inside = [(a, b) for a, b in limits if a < u < b]
        if not inside:
            break
        a, b = inside[0]
        near, far = (a, b) if inc > 0 else (b, a)
        beyond = target >= b if inc > 0 else target <= a
        u = far if beyond else near
        done = done or u == target
    if done:
        return PpfState(u=u, target=target, increment=0.0)
    return PpfState(u=u, target=target, increment=inc)


def ppf_pulses(t_a: float, t_b: float, velocity: float, t_last: float | None, alpha: float,
               timing: FirmwareTiming = FirmwareTiming()) -> tuple[np.ndarray, float | None]:
    """Pulses of the PPF step loop while its velocity is constant on ``[t_a, t_b)``.

    Parameters
    ----------
    t_a, t_b : float
        The interval. [s]
    velocity : float
        Commanded velocity on it, signed (sign is DIR). [rad/s]
    t_last : float or None
        Time of the previous pulse (None: none yet). [s]
    alpha : float
        Angle of one pulse. [rad]
    timing : FirmwareTiming
        Applied to the period ``alpha / |v|``.

    Returns
    -------
    times : ndarray
        Pulse times in ``[t_a, t_b)``. [s]
    t_last : float or None
        Time of the last pulse so far. [s]

    Notes
    -----
    The loop fires when the time since the last pulse reaches the current period
    ``P``, so the first pulse is at ``max(t_a, t_last + P)`` (a shorter new period fires
    at once) and the next ones ``P`` apart.
    """
    if velocity == 0.0 or t_b <= t_a:
        return np.zeros(0), t_last
    period = float(realise_intervals(alpha / abs(velocity), timing))
    first = t_a if t_last is None else max(t_a, t_last + period)
    if first >= t_b:
        return np.zeros(0), t_last
    n = int(math.ceil((t_b - first) / period - 1e-12))
    times = first + period * np.arange(max(n, 0))
    times = times[times < t_b]
    if times.size == 0:
        return times, t_last
    return times, float(times[-1])


def mippf_signal(t_end: float, changes: Sequence[tuple[float, float]],
                 send_period_s: float = RAMP_PERIOD_S, t_start: float = 0.0):
    """The control signal the MIPPF sends: user values re-sent every ``send_period_s``.

    Parameters
    ----------
    t_end : float
        End of the run. [s]
    changes : sequence of (time [s], u)
        When the user sets a new value; the value holds until the next change
        (0 before the first).
    send_period_s : float
        The MIPPF's I2C loop period (Appendix A: 10 ms). [s]
    t_start : float
        First send. [s]

    Returns
    -------
    times, u : ndarray
        Send times [s] and the value sent at each (rounded to a whole number). [1]

    Raises
    ------
    ParameterError
        A value outside ``[-32767, 32767]`` (the 16-bit signal cannot carry it).
    """
    send_period_s = _positive("send_period_s", send_period_s)
    t_end = _finite("t_end", t_end)
    t_start = _finite("t_start", t_start)
    times = t_start + send_period_s * np.arange(int(math.floor((t_end - t_start) / send_period_s
                                                               + 1e-9)) + 1)
    times = times[times < t_end]
    ch = sorted((_finite("change time", t), float(v)) for t, v in changes)
    for _, v in ch:
        if not abs(v) <= U_MAX:
            raise ParameterError(
                f"MIPPF value {v!r} is outside the control range [-{U_MAX}, {U_MAX}]",
                hint="the 16-bit signal sent over I2C cannot carry it",
            )
    kt = np.array([c[0] for c in ch])
    kv = np.array([c[1] for c in ch])
    if kt.size == 0:
        return times, np.zeros_like(times)
    i = np.searchsorted(kt, times, side="right") - 1
    u = np.where(i >= 0, kv[np.clip(i, 0, None)], 0.0)
    return times, np.round(u)


@dataclass
class PpfRunner:
    """The PPF as a running program: ramp updates and pulses, chunk by chunk.

    Used open loop by :func:`run_ppf` (MIPPF) and closed loop by the experiments
    (the controller sets :attr:`u_in` between chunks).
    """

    config: PpfConfig
    alpha: float
    timing: FirmwareTiming = field(default_factory=FirmwareTiming)
    state: PpfState = field(default_factory=PpfState)
    t_last: float | None = None
    u_in: float = 0.0
    next_tick: float = 0.0  #: time of the next ramp update [s]

    def advance(self, t_a: float, t_b: float):
        """Run from ``t_a`` to ``t_b`` [s]: pulses, and the (time, velocity) of each update.

        The runner's :attr:`state`, :attr:`next_tick` and :attr:`t_last` move on, so
        consecutive calls on adjoining intervals are one run; :attr:`u_in` is the input
        every ramp update in the interval uses.

        Parameters
        ----------
        t_a, t_b : float
            Start and end of the interval, ``[t_a, t_b)``; empty when ``t_b <= t_a``.
            [s]

        Returns
        -------
        times : ndarray
            Pulse times in ``[t_a, t_b)``. [s]
        directions : ndarray
            +1 or -1 per pulse (the DIR pin: the sign of the velocity).
        knot_times, knot_velocities : ndarray
            ``t_a`` and each ramp update's time in the interval, and the PPF velocity
            (:func:`ppf_velocity`) that holds from each. [s], [rad/s]
        """
        if not _compilable(self.u_in):
            return self._advance_python(t_a, t_b)
        st = np.array([self.state.u, self.state.target, self.state.increment,
                       math.nan if self.t_last is None else self.t_last, self.next_tick],
                      dtype=np.float64)
        times, dirs, kt, kv, ok = _ppf_run_core(
            np.array([t_a, t_b], dtype=np.float64), np.array([float(self.u_in)]), st,
            *_ppf_constants(self.config, self.alpha, self.timing))
        if not ok:  # a pulse interval the Python path refuses: let it say so
            return self._advance_python(t_a, t_b)
        self.state = PpfState(u=float(st[0]), target=float(st[1]), increment=float(st[2]))
        self.t_last = None if math.isnan(st[3]) else float(st[3])
        self.next_tick = float(st[4])
        return times, dirs, kt, kv

    def _advance_python(self, t_a: float, t_b: float):
        """:meth:`advance` in plain Python (the reference the compiled loop equals)."""
        times, dirs, kt, kv = [], [], [], []
        t = t_a
        period = self.config.ramp_period_s
        while t < t_b:
            if self.next_tick <= t + 1e-12:
                self.state = ppf_ramp_update(self.state, self.u_in, self.config)
                self.next_tick += period
                while self.next_tick <= t + 1e-12:
                    self.next_tick += period
            v = float(ppf_velocity(self.state.u, self.config))
            kt.append(t)
            kv.append(v)
            t_next = min(t_b, self.next_tick)
            p, self.t_last = ppf_pulses(t, t_next, v, self.t_last, self.alpha, self.timing)
            times.append(p)
            dirs.append(np.full(p.size, 1.0 if v >= 0 else -1.0))
            t = t_next
        return (np.concatenate(times) if times else np.zeros(0),
                np.concatenate(dirs) if dirs else np.zeros(0),
                np.asarray(kt), np.asarray(kv))


def run_ppf(send_times, u_values, config: PpfConfig, alpha: float, t_end: float,
            timing: FirmwareTiming = FirmwareTiming(), t_start: float = 0.0):
    """Run the PPF open loop on a received control signal (the MIPPF experiment).

    Parameters
    ----------
    send_times, u_values : array_like
        When each control value arrives and its value (:func:`mippf_signal`). [s], [1]
    config : PpfConfig
        PPF configuration.
    alpha : float
        Angle of one pulse. [rad]
    t_end : float
        End of the run. [s]
    timing : FirmwareTiming
        Pulse timing.
    t_start : float
        Start of the run. [s]

    Returns
    -------
    train : PulseTrain
        The pulses, with the PPF's (ramped) velocity as the command.
    control : tuple of ndarray
        ``(times, u)`` of the received signal, for a ``control_signal`` channel.

    Notes
    -----
    The PPF's loop (:meth:`PpfRunner.advance` over each interval between received
    values: ramp updates of eq. 3.14, velocities of eq. 3.13, pulses timed by
    :func:`realise_intervals`) runs compiled (numba, no fast-math), the same operations
    in the same order as the Python functions, so the pulses are theirs bit for bit; a
    non-finite input goes through the Python path, which refuses it.

    References
    ----------
    Cloutier 2014, eq. 3.13-3.14, Figs. 3-23 and 3-24, Appendix A (MIPPF loop).
    """
    st = np.asarray(send_times, dtype=np.float64)
    uv = np.asarray(u_values, dtype=np.float64)
    if st.shape != uv.shape:
        raise ParameterError("send_times and u_values must have the same length")
    edges = np.concatenate([[t_start], st[(st > t_start) & (st < t_end)], [t_end]])
    i = np.searchsorted(st, edges[:-1], side="right") - 1
    u_ins = np.where(i >= 0, uv[np.clip(i, 0, None)] if uv.size else 0.0, 0.0)
    if np.all(np.isfinite(u_ins)) and np.all(np.isfinite(edges)):
        state = np.array([0.0, 0.0, 0.0, math.nan, t_start], dtype=np.float64)
        times, dirs, kt, kv, ok = _ppf_run_core(edges, u_ins, state,
                                                *_ppf_constants(config, alpha, timing))
        if ok:
            return PulseTrain(times, dirs, kt, kv, alpha, t_end), (st, uv)
    # what the compiled loop does not take (a non-finite input), the reference refuses
    return _run_ppf_python(send_times, u_values, config, alpha, t_end, timing, t_start)


def _run_ppf_python(send_times, u_values, config: PpfConfig, alpha: float, t_end: float,
                    timing: FirmwareTiming = FirmwareTiming(), t_start: float = 0.0):
    """:func:`run_ppf` in plain Python on :class:`PpfRunner` (the reference)."""
    st = np.asarray(send_times, dtype=np.float64)
    uv = np.asarray(u_values, dtype=np.float64)
    if st.shape != uv.shape:
        raise ParameterError("send_times and u_values must have the same length")
    runner = PpfRunner(config, alpha, timing, next_tick=t_start)
    edges = np.concatenate([[t_start], st[(st > t_start) & (st < t_end)], [t_end]])
    parts = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        i = np.searchsorted(st, a, side="right") - 1
        runner.u_in = float(uv[i]) if i >= 0 else 0.0
        parts.append(runner._advance_python(float(a), float(b)))
    times = np.concatenate([p[0] for p in parts])
    dirs = np.concatenate([p[1] for p in parts])
    kt = np.concatenate([p[2] for p in parts])
    kv = np.concatenate([p[3] for p in parts])
    train = PulseTrain(times, dirs, kt, kv, alpha, t_end)
    return train, (st, uv)


def _ppf_constants(config, alpha, timing):
    """The scalars and the band array the compiled PPF reads."""
    limits = np.array(config.band_limits() if config.avoid_bands_rad_s else (),
                      dtype=np.float64).reshape(-1, 2)
    return (float(config.k_ppf * config.omega_max_rad_s), float(config.dead_zone),
            float(config.alpha_rate), float(config.ramp_period_s), limits, float(alpha),
            float(timing.timer_resolution_s), float(timing.loop_overhead_s))


def _compilable(u_in) -> bool:
    """Whether the compiled PPF takes ``u_in`` (a finite real number)."""
    return (isinstance(u_in, int | float | np.integer | np.floating)
            and not isinstance(u_in, bool) and math.isfinite(u_in))
