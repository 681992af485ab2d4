"""The rotor from a single step: natural frequency, damping, inertia and viscous damping.

A full step from rest makes the rotor ring about its new rest position (thesis
Figs. 3-21, 5-10). :func:`ringdown_fit` fits that ring-down with a damped oscillation whose
frequency depends on its amplitude as the torque-angle curve makes it
(:func:`backbone_ratio`: the period in the sinusoidal well with its detent term, an
elliptic-integral-like function of the amplitude; a full step rings at up to one step,
far from the small-signal limit), and takes the small-amplitude limit; :func:`single_step` turns the
natural frequency and damping into the inertia and viscous damping on the rotor, given
the motor's small-signal stiffness from the rig (datasheet holding torque and detent).
This is how the ``J`` and ``B`` a simulator otherwise has to assume are pinned down.

References
----------
J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014: eq. 3.8-3.12, Figs. 3-21, 5-10.
D. W. Jones, *Stepping Motor Physics* (University of Iowa), "Resonance": the
small-signal stiffness ``N_r T_pk`` and the rotor natural frequency.
M. Zribi, J. Chiasson, "Position control of a PM stepper motor by exact linearization",
IEEE Trans. Automatic Control 36(5):620-625, 1991: the detent term ``T_d sin(4 N_r theta)``.
A. H. Nayfeh, D. T. Mook, *Nonlinear Oscillations*, Wiley, 1979, section 4.1: the
amplitude-dependent frequency ``omega (1 + c a^2)`` of a weakly nonlinear oscillator.
L. D. Landau, E. M. Lifshitz, *Mechanics*, 3rd ed., Pergamon, 1976, section 11: the period
of motion in a potential well.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..experiments import register
from ._base import RunAnalysis, RunResult, check_length, json_safe, number_param, pick_recording

__all__ = ["SingleStepResult",
           "RingdownFit", "ringdown_fit", "backbone_ratio", "rotor_stiffness", "single_step"]


@dataclass(frozen=True)
class RingdownFit:
    """A fitted ring-down ``theta_f + A e^{-sigma tau} cos(phase(tau))``.

    Attributes
    ----------
    natural_frequency_hz : float
        Undamped small-amplitude natural frequency ``sqrt(omega_d^2 + sigma^2) / 2 pi``. [Hz]
    damping_ratio : float
        ``sigma / omega_n``. [1]
    damped_frequency_hz : float
        ``omega_d / 2 pi`` at zero amplitude. [Hz]
    decay_rate_s : float
        ``sigma``. [1/s]
    amplitude_coefficient : float
        ``c`` of ``omega(a) = omega_d (1 + c a^2)``. [1/rad^2]
    amplitude_rad : float
        ``A`` at the start of the fit window. [rad]
    final_value_rad : float
        ``theta_f``. [rad]
    window_s : (float, float)
        Fitted span. [s]
    rms_residual_rad : float
        [rad]
    natural_frequency_std_hz, decay_rate_std_s : float
        Least-squares standard errors ``s^2 (J^T J)^{-1}`` (white residuals assumed; an
        encoder's quantisation error is not white, so take them as a lower bound).
        [Hz], [1/s]
    rotor_teeth : int or None
        ``N_r`` of the exact backbone (:func:`backbone_ratio`); None: the first-order
        ``c a^2`` backbone.
    detent_ratio : float
        ``s T_d / T_pk`` of the exact backbone (``s = -1`` two-phase-on, ``+1``
        one-phase-on). [1]
    """

    natural_frequency_hz: float
    damping_ratio: float
    damped_frequency_hz: float
    decay_rate_s: float
    amplitude_coefficient: float
    amplitude_rad: float
    final_value_rad: float
    phase_rad: float
    window_s: tuple
    rms_residual_rad: float
    natural_frequency_std_hz: float = float("nan")
    decay_rate_std_s: float = float("nan")
    rotor_teeth: int | None = None
    detent_ratio: float = 0.0

    def model(self, t):
        """The fitted curve at times ``t`` [s]. [rad]

        Parameters
        ----------
        t : array_like
            Times on the clock of the fitted samples; ``tau = t - window_s[0]``. [s]

        Returns
        -------
        ndarray
            ``theta_f + A e^{-sigma tau} cos(phase(tau))`` at each time, shaped like
            ``t``. [rad]
        """
        tau = np.asarray(t, dtype=np.float64) - self.window_s[0]
        if self.rotor_teeth is None:
            return _model(tau, self._p())
        # the exact backbone integrates the phase along tau: on a sorted fine grid
        grid = np.linspace(min(0.0, float(np.min(tau))), float(np.max(tau)),
                           max(2000, tau.size))
        table = _backbone_table(self.detent_ratio)
        y = _model_exact(grid, self._p()[:5], self.rotor_teeth, table)
        return np.interp(tau, grid, y)

    def _p(self):
        wd = 2 * math.pi * self.damped_frequency_hz
        return np.array([self.final_value_rad, self.amplitude_rad, self.decay_rate_s, wd,
                         self.phase_rad, self.amplitude_coefficient])


def _model(tau, p):
    thf, a, sigma, wd, phi, c = p
    if abs(sigma) > 1e-9:
        growth = (1 - np.exp(-2 * sigma * tau)) / (2 * sigma)
    else:
        growth = tau
    phase = wd * (tau + c * a * a * growth) + phi
    return thf + a * np.exp(-sigma * tau) * np.cos(phase)


def backbone_ratio(amplitude_electrical_rad, detent_ratio: float = 0.0):
    """Frequency of the rotor's free swing at an amplitude over its small-signal value. [1]

    Parameters
    ----------
    amplitude_electrical_rad : float or array_like
        Swing amplitude ``X = N_r a`` in electrical radians (``a`` the mechanical
        amplitude [rad]), below the well's edge. [rad]
    detent_ratio : float
        ``rho = s T_d / T_pk``: ``s = -1`` for the two-phase-on rest of a full step, ``+1``
        for a one-phase-on rest (microstep index 0). [1]

    Returns
    -------
    ndarray
        ``R(X) = omega(X) / omega_0``. [1]

    Notes
    -----
    With ``x = N_r delta`` the undamped rotor obeys ``x'' = -omega_0^2 f(x)``,
    ``f(x) = (sin x + rho sin 4x) / (1 + 4 rho)`` (the torque ``-T_pk sin(N_r delta) +
    s T_d sin(4 N_r delta)``, normalised so that ``f'(0) = 1``). Its potential is
    ``U(x) = (2 sin^2(x/2) + (rho/2) sin^2(2x)) / (1 + 4 rho)`` and the period at
    amplitude ``X`` is ``T = (4 / omega_0) int_0^X dx / sqrt(2 (U(X) - U(x)))``; with
    ``x = X sin(phi)`` the integrand is regular, ``I(X) = int_0^{pi/2} X cos(phi) /
    sqrt(2 (U(X) - U(X sin phi))) dphi`` (Gauss-Legendre, 96 nodes), and ``R = (pi/2) /
    I(X)``. Without detent this is the pendulum's ``R = pi / (2 K(sin(X/2)))``, ``K`` the
    complete elliptic integral of the first kind. A full step's ring starts near one
    step (``X ~ pi/2``), where ``R`` is 0.85-1.1: the small-signal frequency is not what
    the rotor rings at.

    References
    ----------
    .. [1] L. D. Landau, E. M. Lifshitz, *Mechanics*, 3rd ed., Pergamon, 1976, section 11
       (the period of one-dimensional motion in a potential well).
    """
    x = np.atleast_1d(np.asarray(amplitude_electrical_rad, dtype=np.float64))
    rho = float(detent_ratio)
    nodes, weights = np.polynomial.legendre.leggauss(96)
    phi = 0.25 * math.pi * (nodes + 1.0)
    w = 0.25 * math.pi * weights

    def u(v):
        return (2.0 * np.sin(0.5 * v) ** 2 + 0.5 * rho * np.sin(2.0 * v) ** 2) / (1 + 4 * rho)

    out = np.ones_like(x)
    big = np.abs(x) > 1e-6
    X = np.abs(x[big])[:, None]
    diff = 2.0 * (u(X) - u(X * np.sin(phi)[None, :]))
    integrand = X * np.cos(phi)[None, :] / np.sqrt(np.maximum(diff, 1e-300))
    out[big] = 0.5 * math.pi / (integrand @ w)
    return out


_TABLES: dict = {}


def _backbone_table(detent_ratio: float):
    """``(X, R(X))`` on 0..3 electrical rad for interpolation (cached per ratio)."""
    key = round(float(detent_ratio), 12)
    if key not in _TABLES:
        xs = np.linspace(0.0, 3.0, 601)
        _TABLES[key] = (xs, backbone_ratio(xs, key))
    return _TABLES[key]


def _model_exact(tau, p, rotor_teeth, table):
    """The ring-down with the exact backbone: phase ``omega_d int R(N_r a(s)) ds``."""
    thf, a, sigma, wd, phi = p
    env = a * np.exp(-sigma * tau)
    r = np.interp(rotor_teeth * np.abs(env), table[0], table[1])
    dtau = np.diff(tau)
    phase = np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * dtau)])
    phase = phase - np.interp(0.0, tau, phase) if tau[0] < 0 else phase
    return thf + env * np.cos(wd * phase + phi)


def _small_signal_from_periods(tau, d, rotor_teeth, table):
    """Median small-signal ``omega_d`` [rad/s] from the full periods between alternate
    zero crossings of the deviation ``d``, each divided by ``R`` at its amplitude (the
    largest ``|d|`` over the period); None with fewer than three periods."""
    s = np.signbit(d)
    zc = np.flatnonzero(s[1:] != s[:-1])
    if zc.size < 4:
        return None
    tz = tau[zc] - d[zc] * (tau[zc + 1] - tau[zc]) / (d[zc + 1] - d[zc])
    est = []
    for i in range(zc.size - 2):
        period = tz[i + 2] - tz[i]
        amp = float(np.max(np.abs(d[zc[i]:zc[i + 2] + 1])))
        r = float(np.interp(rotor_teeth * amp, table[0], table[1]))
        if period > 0:
            est.append(2 * math.pi / period / r)
    return float(np.median(est)) if len(est) >= 3 else None


def ringdown_fit(t, angle, *, start_s: float | None = None, quantum_rad: float | None = None,
                 max_cycles: int = 40, rotor_teeth: int | None = None,
                 detent_ratio: float = 0.0) -> RingdownFit:
    """Fit the ring-down of an angle after a step.

    Parameters
    ----------
    t, angle : array_like
        Sample times [s] and the angle [rad], from the step onward.
    start_s : float, optional
        Start the fit here [s]; default: the largest extremum of the deviation from the
        final value (the first overshoot; the swing of the step itself is left out).
    quantum_rad : float, optional
        Encoder resolution; the window ends where the envelope falls to a third of it
        (a quantised sinusoid still changes sign there). [rad]
    max_cycles : int
        At most this many cycles are fitted.
    rotor_teeth : int, optional
        ``N_r``: given, the frequency's dependence on the amplitude is the exact one of
        the stepper's torque-angle curve (:func:`backbone_ratio`), not fitted.
    detent_ratio : float
        ``s T_d / T_pk`` for that curve (:func:`backbone_ratio`). [1]

    Returns
    -------
    RingdownFit

    Raises
    ------
    ParameterError
        Too few samples per cycle or too few cycles to fit.

    Notes
    -----
    The model is ``theta(tau) = theta_f + A e^{-sigma tau} cos(omega_d (tau + c A^2
    (1 - e^{-2 sigma tau}) / (2 sigma)) + phi)``: a damped oscillation whose
    instantaneous frequency is ``omega_d (1 + c a(tau)^2)`` for the envelope
    ``a(tau) = A e^{-sigma tau}``, the first-order (Lindstedt-Poincare) backbone of an
    oscillator with a cubic stiffness term. A stepper's restoring torque
    ``-T_pk sin(N_r delta) + T_d sin(4 N_r delta)`` (two-phase-on) has such a term, and at
    a third of a step the frequency is a few per cent off its small-signal value; ``c``
    fitted with the rest makes ``omega_d`` the small-amplitude limit. The six parameters
    are found by nonlinear least squares (scipy ``least_squares``, trust region) from
    initial values read off the extrema: half-periods give ``omega_d``, the logarithmic
    decrement ``sigma``. Then ``omega_n = sqrt(omega_d^2 + sigma^2)``,
    ``zeta = sigma / omega_n``.

    The first-order backbone holds for swings of a fraction of a step. A full step's
    ring starts near one full step (a quarter of the electrical cycle), where the
    frequency is off its small-signal value by -15 to +10 % and not quadratic in the
    amplitude (the detent term stiffens the well at half a step, the sine softens it near
    one). Given ``rotor_teeth`` the model is therefore ``theta_f + a(tau) cos(omega_d
    int_0^tau R(N_r a(s)) ds + phi)``, ``a = A e^{-sigma tau}``, with the exact backbone
    ``R`` of the torque-angle curve (:func:`backbone_ratio`), and five parameters.
    """
    from scipy.optimize import least_squares
    from scipy.signal import find_peaks

    t = np.asarray(t, dtype=np.float64)
    x = np.asarray(angle, dtype=np.float64)
    if t.shape != x.shape or t.ndim != 1:
        raise ParameterError("t and angle must be 1-D arrays of one length")
    if t.size < 20:
        raise ParameterError(f"a ring-down fit needs at least 20 samples, got {t.size}")
    fs = 1.0 / float(np.median(np.diff(t)))
    thf0 = float(np.median(x[-max(5, t.size // 5):]))
    d = x - thf0
    q = quantum_rad or 0.0
    # extrema of the deviation, above the quantisation
    prom = max(2 * q, 1e-3 * float(np.max(np.abs(d))))
    pk_hi, _ = find_peaks(d, prominence=prom)
    pk_lo, _ = find_peaks(-d, prominence=prom)
    ext = np.sort(np.concatenate([pk_hi, pk_lo]))
    if ext.size < 5:
        raise ParameterError(
            f"the ring-down shows {ext.size} extrema above the encoder resolution; at least "
            "5 are needed", hint="sample faster (the run's daq_rate_hz) or use a finer encoder")
    half = np.diff(t[ext])
    wd0 = math.pi / float(np.median(half))
    if fs < 6 * wd0 / (2 * math.pi):
        raise ParameterError(
            f"{fs:g} Hz gives {fs / (wd0 / (2 * math.pi)):.1f} samples per ring-down cycle "
            f"({wd0 / (2 * math.pi):.0f} Hz); at least 6 are needed",
            hint=f"record the single step at >= {12 * wd0 / (2 * math.pi):.0f} Hz")
    i0 = int(np.argmax(np.abs(d[ext])))
    if start_s is None:
        k0 = int(ext[i0])
    else:
        k0 = int(np.searchsorted(t, start_s))
    sel = ext[ext >= k0]
    if sel.size >= 3:
        ratios = np.abs(d[sel[1:]]) / np.abs(d[sel[:-1]])
        ratios = ratios[(ratios > 0) & (ratios < 1)]
        sigma0 = (-math.log(float(np.median(ratios))) * wd0 / math.pi) if ratios.size else 1.0
    else:
        sigma0 = 1.0
    a0 = float(abs(d[k0]))
    # end: envelope down to the encoder quantum, or max_cycles
    t_env = (math.log(max(3 * a0 / max(q, 1e-12), 1.0)) / sigma0) if q > 0 else np.inf
    t_end = min(t[-1], t[k0] + min(t_env, max_cycles * 2 * math.pi / wd0))
    k1 = int(np.searchsorted(t, t_end))
    if (t[k1 - 1] - t[k0]) * wd0 / (2 * math.pi) < 3:
        raise ParameterError("fewer than 3 ring-down cycles above the encoder resolution",
                             hint="sample faster or use a finer encoder")
    tau = t[k0:k1] - t[k0]
    y = x[k0:k1]
    p0 = np.array([thf0, float(d[k0]), sigma0, wd0, 0.0, 0.0])
    if p0[1] < 0:
        p0[1], p0[4] = -p0[1], math.pi

    scale = np.array([max(a0, 1e-6), max(a0, 1e-6), max(sigma0, 1.0), wd0, 1.0,
                      1.0 / max(a0, 1e-6) ** 2])
    if rotor_teeth is None:
        def resid(p):
            return _model(tau, p) - y

        sol = least_squares(resid, p0, x_scale=scale, method="trf")
        thf, a, sigma, wd, phi, c = sol.x
    else:
        table = _backbone_table(detent_ratio)
        # start from the small-signal frequency the observed periods give, each period
        # corrected for its amplitude (a phase fit over tens of cycles started from the
        # raw period converges to a neighbouring minimum)
        wd_start = _small_signal_from_periods(tau, y - thf0, rotor_teeth, table)
        if wd_start is not None:
            p0[3] = wd_start
        else:
            p0[3] = wd0 / float(np.interp(rotor_teeth * a0, table[0], table[1]))

        def resid(p):
            return _model_exact(tau, p, rotor_teeth, table) - y

        sol = least_squares(resid, p0[:5], x_scale=scale[:5], method="trf")
        thf, a, sigma, wd, phi = sol.x
        c = 0.0
    if a < 0:
        a, phi = -a, phi + math.pi
    wn = math.hypot(wd, sigma)
    rms = float(np.sqrt(np.mean(sol.fun**2)))
    dof = max(tau.size - sol.x.size, 1)
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * float(sol.fun @ sol.fun) / dof
        std_wd, std_sigma = math.sqrt(abs(cov[3, 3])), math.sqrt(abs(cov[2, 2]))
    except np.linalg.LinAlgError:
        std_wd = std_sigma = float("nan")
    return RingdownFit(natural_frequency_std_hz=std_wd / (2 * math.pi),
                       decay_rate_std_s=std_sigma,
                       natural_frequency_hz=wn / (2 * math.pi), damping_ratio=sigma / wn,
                       damped_frequency_hz=wd / (2 * math.pi), decay_rate_s=float(sigma),
                       amplitude_coefficient=float(c), amplitude_rad=float(a),
                       final_value_rad=float(thf), phase_rad=float(phi),
                       window_s=(float(t[k0]), float(t[k1 - 1])), rms_residual_rad=rms,
                       rotor_teeth=rotor_teeth, detent_ratio=float(detent_ratio))


def rotor_stiffness(rig) -> tuple[float, dict]:
    """Small-signal electromagnetic stiffness from the rig's datasheet values. [N m/rad]

    Parameters
    ----------
    rig : Rig
        The rig: its ``[motor]`` holding torque [N m], rated current [A], rotor teeth and
        detent torque [N m], and its driver's microsteps and set-point current [A].

    Returns
    -------
    k : float
        ``N_r (T_pk - 4 T_d)`` (full step, two-phase-on rest) or ``N_r (T_pk + 4 T_d)``
        (microstepping's one-phase-on rest of index 0). [N m/rad]
    evidence : dict
        ``N_r``, ``T_pk``, ``T_d`` and where they came from.

    Notes
    -----
    ``T_pk = T_H I / I_rated`` in full step (two phases at the set-point current ``I``),
    ``T_H I / (sqrt 2 I_rated)`` microstepping; the detent amplitude ``T_d`` is the rig's,
    else 5 % of ``T_H`` (Zribi & Chiasson: 5-10 %), which a warning must report. The
    linearised torque ``-T_pk sin(N_r delta) + T_d sin(4 N_r delta)`` at ``delta = 0`` gives
    ``k = N_r T_pk - 4 N_r T_d`` (Jones; Zribi & Chiasson).

    References
    ----------
    .. [1] D. W. Jones, *Stepping Motor Physics*, "Static torque" and "Resonance".
    .. [2] M. Zribi and J. Chiasson, "Position control of a PM stepper motor by exact
       linearization", IEEE Trans. Automatic Control 36(5):620-625, 1991.
    """
    from ..modal.predict import motor_stiffness, peak_static_torque

    if rig is None or rig.motor is None:
        raise ParameterError("the inertia needs the motor's datasheet values",
                             hint="give the rig (rig.toml with a [motor] table)")
    m = rig.motor
    micro = int(rig.driver.microsteps)
    current = rig.driver.current_a if rig.driver.current_a is not None else m.rated_current_a
    t_pk = peak_static_torque(m.holding_torque_nm, micro, current / m.rated_current_a)
    td_given = m.detent_torque_nm is not None
    t_d = m.detent_torque_nm if td_given else 0.05 * m.holding_torque_nm
    k = motor_stiffness(m.rotor_teeth, t_pk, t_d, two_phase_on=micro == 1)
    return k, {"rotor_teeth": m.rotor_teeth, "peak_torque_nm": t_pk, "detent_torque_nm": t_d,
               "detent_from": "rig" if td_given else "assumed 5 % of the holding torque",
               "stiffness_nm_per_rad": k}


class SingleStepResult(RunResult, experiment="single_step"):
    """What a ``single_step`` run gives (:func:`single_step`).

    Attributes
    ----------
    natural_frequency_hz, damped_frequency_hz, natural_frequency_std_hz : float
        The rotor's ring-down: natural and damped frequency, standard error. [Hz]
    damping_ratio, damping_ratio_std : float
        Damping ratio and its standard error. [1]
    rotor_inertia_kg_m2 : float
        Inertia from the stiffness and the natural frequency. [kg m^2]
    viscous_damping_nm_s_per_rad : float
        Viscous friction. [N m s/rad]
    """

    natural_frequency_hz: float | None = None
    damping_ratio: float | None = None
    rotor_inertia_kg_m2: float | None = None
    viscous_damping_nm_s_per_rad: float | None = None
    damped_frequency_hz: float | None = None
    natural_frequency_std_hz: float | None = None
    damping_ratio_std: float | None = None


@register("single_step", role="analyse")
def single_step(recordings, *, system: str, params: Mapping, rig=None,
                path=None) -> RunAnalysis:
    """Rotor natural frequency, damping, inertia and viscous damping from a single step.

    Parameters
    ----------
    recordings : Recording or dict of Recording
        ``motor_angle`` [rad] at a rate that resolves the ring-down (>= 6 samples per
        cycle; the thesis motor rings near 240 Hz); ``command_steps`` locates the step.
    system : str
    params : mapping
        ``step_time_s`` [s] when there is no ``command_steps`` (default: the first
        encoder change).
    rig : Rig
        Motor datasheet values (holding torque, detent, current) for the stiffness.
    path : str or os.PathLike, optional
        The run's file, named in the errors.

    Returns
    -------
    RunAnalysis
        ``result``: ``natural_frequency_hz``, ``damping_ratio``, ``rotor_inertia_kg_m2``
        (the inertia on the rotor: rotor plus what is rigidly coupled to it),
        ``viscous_damping_nm_s_per_rad``.

    Notes
    -----
    ``omega_n^2 = k / J`` with the small-signal stiffness ``k = N_r (T_pk - 4 T_d)``
    (:func:`rotor_stiffness`), so ``J = N_r (T_pk - 4 T_d) / omega_n^2``; the viscous term
    ``B omega`` of eq. 3.12 gives ``2 zeta omega_n = B / J``, so ``B = 2 zeta omega_n J``.
    For the drive the ring-down is the low torsional mode, the rotor turning the screw
    through the coupling: ``J`` is then close to the total inertia on the rotor. The
    damping includes whatever else dissipates in the ring-down (the driver's current
    loop, bearing drag), as a measured equivalent viscous damping must.
    """
    rec = pick_recording(recordings, ("motor_angle",), path)
    check_length(rec, 20, "a single_step analysis", path)
    t = rec.time
    th = np.asarray(rec["motor_angle"], dtype=np.float64)
    warnings = []
    if "command_steps" in rec.channels:
        st = np.asarray(rec["command_steps"], dtype=np.float64)
        ch = np.flatnonzero(np.diff(st) != 0)
        t_step = float(t[ch[0] + 1]) if ch.size else None
    else:
        t_step = number_param(params, "step_time_s", path=path)
    if t_step is None:
        moved = np.flatnonzero(th != th[0])
        if moved.size == 0:
            raise ParameterError("the encoder never moves: no step to analyse", path=path,
                                 hint="check the run and the encoder channel")
        t_step = float(t[max(moved[0] - 1, 0)])
        warnings.append("step time taken from the first encoder change")
    sel = t >= t_step
    cpr = None
    if rig is not None and rig.channels.get("motor_angle") is not None:
        cpr = rig.channels["motor_angle"].counts_per_rev
    q = 2 * math.pi / cpr if cpr else None
    k, kev = rotor_stiffness(rig)
    sign = -1.0 if int(rig.driver.microsteps) == 1 else 1.0  # two- or one-phase-on rest
    rho = sign * kev["detent_torque_nm"] / kev["peak_torque_nm"]
    try:
        fit = ringdown_fit(t[sel], th[sel], quantum_rad=q, rotor_teeth=int(kev["rotor_teeth"]),
                           detent_ratio=rho)
    except ParameterError as exc:
        raise ParameterError(exc.message, path=path, hint=exc.hint) from None
    if kev["detent_from"] != "rig":
        warnings.append("the rig gives no detent torque: assumed 5 % of the holding torque")
    wn = 2 * math.pi * fit.natural_frequency_hz
    j = k / wn**2
    b = 2 * fit.damping_ratio * wn * j
    if q is not None and fit.amplitude_rad < 10 * q:
        warnings.append(f"the ring-down spans {fit.amplitude_rad / q:.1f} encoder counts: "
                        "expect errors of several per cent (sample a finer encoder)")
    res = {"natural_frequency_hz": fit.natural_frequency_hz, "damping_ratio": fit.damping_ratio,
           "rotor_inertia_kg_m2": j, "viscous_damping_nm_s_per_rad": b,
           "damped_frequency_hz": fit.damped_frequency_hz,
           "natural_frequency_std_hz": fit.natural_frequency_std_hz,
           "damping_ratio_std": fit.decay_rate_std_s / wn}
    ev = {"step_time_s": t_step, "fit_window_s": list(fit.window_s),
          "amplitude_rad": fit.amplitude_rad,
          "amplitude_coefficient_per_rad2": fit.amplitude_coefficient,
          "rms_residual_rad": fit.rms_residual_rad, "encoder_quantum_rad": q,
          "estimator": "damped ring-down with the exact amplitude-frequency backbone of "
                       "the torque-angle curve (detent included), least squares",
          "detent_ratio": rho,
          **json_safe(kev)}

    def plot(ax):
        w0, w1 = fit.window_s
        m = (t >= t_step - 0.002) & (t <= w1 + 0.2 * (w1 - w0))
        ax.plot(t[m] * 1e3, th[m] * 1e3, ".", ms=2, label="encoder")
        tm = np.linspace(w0, w1, 2000)
        ax.plot(tm * 1e3, fit.model(tm) * 1e3, "r-", lw=0.8,
                label=f"fit: {fit.natural_frequency_hz:.1f} Hz, zeta {fit.damping_ratio:.3f}")
        ax.set_xlabel("time [ms]")
        ax.set_ylabel("motor angle [mrad]")

    return RunAnalysis("single_step", system, res, ev, tuple(warnings),
                       None if path is None else str(path), plot)
