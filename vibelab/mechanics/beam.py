"""Lateral (bending) modes of the ball screw as an Euler-Bernoulli beam, in SI.

The four mountings have the exact roots ``beta_n L`` of their characteristic
equations (:func:`beam_eigenvalues`); :func:`lateral_frequencies` and
:func:`critical_speeds` (whirl) follow from them.

Mounting names: ``"fixed"`` is a pair of angular-contact bearings (clamped: no
deflection, no slope, takes thrust), ``"supported"`` a single radial bearing
(pinned: no deflection, free slope, axially free), ``"free"`` no bearing.
The first name is the motor end; nut positions ``x`` are measured from it.

References
----------
.. [1] W. T. Thomson, *Theory of Vibration with Applications*, Appendix D (beam
   eigenvalues); S. S. Rao, *Mechanical Vibrations*, ch. 8 (beams, rods, shafts).
.. [2] J. Cloutier, MSc thesis, University of Guelph, 2014, eq. 3.4.
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import check_count, check_fraction, check_positive, check_positive_array
from ..errors import ParameterError
from .materials import STEEL_DENSITY_KG_M3, STEEL_YOUNGS_MODULUS_PA

__all__ = ["MOUNTINGS", "EULER_END_FACTOR", "beam_eigenvalues", "lateral_frequencies",
           "unbalance_forcing", "whirl_amplitude", "balance_grade_eccentricity",
           "support_reaction",
           "critical_speeds"]

MOUNTINGS = ("fixed-free", "supported-supported", "fixed-supported", "fixed-fixed")


def _check_mounting(mounting: str) -> str:
    if mounting not in MOUNTINGS:
        raise ParameterError(
            f"mounting = {mounting!r} is not a known mounting",
            hint=f"use one of {list(MOUNTINGS)} (motor end first)",
        )
    return mounting



def _characteristic(mounting: str):
    """The beam's frequency equation, scaled to stay O(1) for large arguments."""
    if mounting == "fixed-free":  # cos x cosh x + 1 = 0
        return lambda x: math.cos(x) + 1.0 / math.cosh(x)
    if mounting == "fixed-supported":  # tan x = tanh x
        return lambda x: math.sin(x) - math.cos(x) * math.tanh(x)
    if mounting == "fixed-fixed":  # cos x cosh x - 1 = 0 (x = 0 excluded)
        return lambda x: math.cos(x) - 1.0 / math.cosh(x)
    return math.sin  # supported-supported: sin x = 0


def beam_eigenvalues(mounting: str, n_modes: int = 3) -> np.ndarray:
    """Roots ``beta_n L`` of the Euler-Bernoulli frequency equation for a mounting.

    Parameters
    ----------
    mounting : str
        ``"fixed-free"``, ``"supported-supported"``, ``"fixed-supported"`` or
        ``"fixed-fixed"`` (fixed = clamped, supported = pinned).
    n_modes : int
        Number of modes.

    Returns
    -------
    ndarray
        ``beta_n L`` for modes 1..n_modes. [1]

    Notes
    -----
    The frequency equations of a uniform beam [4]_:

    * clamped-free: ``cos(bL) cosh(bL) + 1 = 0`` (1.87510, 4.69409, 7.85476 ...)
    * pinned-pinned: ``sin(bL) = 0`` (``n pi``)
    * clamped-pinned: ``tan(bL) = tanh(bL)`` (3.92660, 7.06858, 10.21018 ...)
    * clamped-clamped: ``cos(bL) cosh(bL) - 1 = 0`` (4.73004, 7.85320, 10.99561 ...)

    Each root is solved with Brent's method in the interval that holds exactly one
    root (``[(n-1) pi, n pi]``, ``[n pi, (n+1/2) pi]``, ``[n pi, (n+1) pi]``); the
    equations are divided by ``cosh`` so that they stay bounded. These are exact to
    machine precision, unlike the rounded tables (THK's 1.875/3.142/3.927/4.73).

    References
    ----------
    .. [4] W. T. Thomson, *Theory of Vibration with Applications*, Appendix D;
       S. S. Rao, *Mechanical Vibrations*, Table 8.4.
    """
    _check_mounting(mounting)
    n_modes = check_count(n_modes, "n_modes")
    n = np.arange(1, n_modes + 1)
    if mounting == "supported-supported":
        return n * math.pi
    f = _characteristic(mounting)
    if mounting == "fixed-free":
        brackets = [((k - 1) * math.pi, k * math.pi) for k in n]
    elif mounting == "fixed-supported":
        brackets = [(k * math.pi, (k + 0.5) * math.pi) for k in n]
    else:
        brackets = [(k * math.pi, (k + 1) * math.pi) for k in n]
    from scipy.optimize import brentq  # here, not at import: scipy.optimize costs 0.4 s

    return np.array([brentq(f, a, b, xtol=1e-14, rtol=1e-15) for a, b in brackets])


def lateral_frequencies(
    diameter_m: float,
    length_m: float,
    mounting: str,
    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA,
    density_kg_m3: float = STEEL_DENSITY_KG_M3,
    n_modes: int = 3,
) -> np.ndarray:
    """Bending natural frequencies of a solid round screw shaft (Euler-Bernoulli).

    Parameters
    ----------
    diameter_m : float
        Shaft diameter; use the thread root (minor) diameter, as THK does. [m]
    length_m : float
        Span between the supports (bearing to bearing). [m]
    mounting : str
        ``"fixed-free"``, ``"supported-supported"``, ``"fixed-supported"`` or
        ``"fixed-fixed"``.
    youngs_modulus_pa : float
        Young's modulus. [Pa]
    density_kg_m3 : float
        Density. [kg/m^3]
    n_modes : int
        Number of modes.

    Returns
    -------
    ndarray
        Natural frequencies of modes 1..n_modes. [Hz]

    Notes
    -----
    .. math:: f_n = \\frac{(\\beta_n L)^2}{2 \\pi L^2} \\sqrt{\\frac{E I}{\\rho A}},
              \\qquad \\sqrt{I / A} = d / 4

    with :func:`beam_eigenvalues` for ``beta_n L`` (Thomson
    App. D). The first mode's angular frequency is the shaft's first whirling
    (critical) speed, :func:`critical_speeds`. Gyroscopic, shear and rotary-inertia
    effects are neglected: for a slender screw (L/d ~ 60) they change ``f_1`` by
    well under 1 %. Like THK, both ``I`` and ``A`` are taken on the one diameter given;
    a threaded shaft's mass is nearer its nominal section, which would lower ``f`` by
    up to ``d1 / d0`` (12 % for 17.5 / 20 mm), so on the root diameter the result is
    on the high side.

    The thesis gives the simply supported case as eq. 3.4, ``f = n pi sqrt(EI/(mL))``;
    that equation is not dimensionally consistent (its right side is in m^1.5/s). The correct
    pinned-pinned form is ``f_n = n^2 pi / (2 L^2) sqrt(EI / m)``, which is what this
    function returns for ``"supported-supported"``.

    References
    ----------
    .. [1] Cloutier 2014, eq. 3.4 (departed from, see above).
    .. [4] W. T. Thomson, *Theory of Vibration with Applications*, Appendix D.

    Examples
    --------
    >>> lateral_frequencies(0.0175, 1.22, "supported-supported").round(2)
    array([ 23.65,  94.61, 212.87])
    """
    d = check_positive_array(diameter_m, "diameter_m")
    length = check_positive_array(length_m, "length_m")
    e = check_positive_array(youngs_modulus_pa, "youngs_modulus_pa")
    rho = check_positive_array(density_kg_m3, "density_kg_m3")
    bl = beam_eigenvalues(mounting, n_modes)
    radius_of_gyration = d / 4.0  # sqrt(I/A) of a solid circle
    return bl**2 / (2.0 * math.pi * length**2) * radius_of_gyration * np.sqrt(e / rho)


def critical_speeds(diameter_m: float, length_m: float, mounting: str,
                    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA,
                    density_kg_m3: float = STEEL_DENSITY_KG_M3, n_modes: int = 3) -> np.ndarray:
    """Critical (whirling) speeds of the screw: the bending natural frequencies in rad/s.

    Parameters
    ----------
    diameter_m, length_m : float
        The shaft's (thread root) diameter and its span between the supports, as in
        :func:`lateral_frequencies`. [m]
    mounting : str
        One of :data:`MOUNTINGS`.
    youngs_modulus_pa, density_kg_m3 : float
        The shaft's Young's modulus [Pa] and density [kg/m^3].
    n_modes : int
        How many speeds, from the lowest.

    Returns
    -------
    ndarray
        ``omega_n = 2 pi f_n``, undamped, with **no** safety factor. [rad/s]

    Notes
    -----
    A shaft rotating at ``Omega`` whirls when ``Omega`` equals a bending natural
    frequency (the unbalance force turns at 1x): ``Omega_c,n = (beta_n L / L)^2
    sqrt(EI / (rho A))``. Divide by ``2 pi / 60`` for rpm. The manufacturers'
    permissible speed (:func:`permissible_speed`) is 0.8 of the first one.

    References
    ----------
    .. [4] W. T. Thomson, *Theory of Vibration with Applications*, Appendix D and
       sec. on whirling of rotating shafts.
    """
    return 2.0 * math.pi * lateral_frequencies(
        diameter_m, length_m, mounting, youngs_modulus_pa, density_kg_m3, n_modes
    )
#: Euler end-fixity factors eta_1 = (L / L_eff)^2 (exact; THK rounds fixed-supported to 2).
EULER_END_FACTOR = {
    "fixed-free": 0.25,
    "supported-supported": 1.0,
    "fixed-supported": (4.493409457909064 / math.pi) ** 2,  # tan(kL) = kL: 2.0457
    "fixed-fixed": 4.0,
}


def unbalance_forcing(theta_s, omega_s, alpha_s, eccentricity_m: float):
    """Modal forcing per unit modal mass of a once-per-revolution unbalance. [m/s^2]

    Parameters
    ----------
    theta_s, omega_s, alpha_s : array_like
        Screw angle [rad], velocity [rad/s] and acceleration [rad/s^2].
    eccentricity_m : float
        Unbalance eccentricity (mass centre offset or bow) ``e``. [m]

    Notes
    -----
    The transverse (y) acceleration of an eccentric mass point ``e cos(theta)`` is
    ``-e (w^2 cos theta + w' sin theta)``; its inertial (centrifugal) force per unit
    mass, ``e (w^2 cos theta + w' sin theta)``, drives the modal coordinate.
    """
    e = check_positive(eccentricity_m, "eccentricity_m", allow_zero=True)
    th = np.asarray(theta_s, dtype=float)
    w = np.asarray(omega_s, dtype=float)
    return e * (w * w * np.cos(th) + np.asarray(alpha_s) * np.sin(th))


def whirl_amplitude(omega_s, natural_frequency_hz: float, damping_ratio: float,
                    eccentricity_m: float):
    """Steady-state whirl amplitude at constant speed (closed form). [m]

    Parameters
    ----------
    omega_s : float or array_like
        Shaft speed ``W``. [rad/s]
    natural_frequency_hz : float
        The first bending natural frequency ``f_1`` (:func:`lateral_frequencies`). [Hz]
    damping_ratio : float
        Modal damping ratio ``zeta`` of the bending mode. [1]
    eccentricity_m : float
        Unbalance eccentricity ``e`` (mass centre offset or bow). [m]

    Returns
    -------
    ndarray
        The modal deflection's amplitude ``|q|`` at each speed. [m]

    Notes
    -----
    The rotating-unbalance response of a single-degree-of-freedom mode:

    .. math:: |q| = \\frac{e r^2}{\\sqrt{(1 - r^2)^2 + (2 \\zeta r)^2}},
              \\qquad r = \\frac{W}{2 \\pi f_1}

    which tends to ``e`` far above the critical speed and peaks at ``e / (2 zeta)``
    at it; it is the reference the simulated whirl is tested against.

    References
    ----------
    .. [4] W. T. Thomson, *Theory of Vibration with Applications*, ch. 3 (rotating
       unbalance) and the section on whirling of rotating shafts.
    """
    f1 = check_positive(natural_frequency_hz, "natural_frequency_hz")
    zeta = check_positive(damping_ratio, "damping_ratio", allow_zero=True)
    e = check_positive(eccentricity_m, "eccentricity_m", allow_zero=True)
    r = np.asarray(omega_s, dtype=float) / (2 * math.pi * f1)
    return e * r * r / np.sqrt((1 - r * r) ** 2 + (2 * zeta * r) ** 2)


def balance_grade_eccentricity(grade_mm_s: float, speed_rad_s: float) -> float:
    """Permissible residual eccentricity of a balance grade at a speed. [m]

    Parameters
    ----------
    grade_mm_s : float
        Balance quality grade ``G`` (ISO 21940-11: 0.4, 1, 2.5, 6.3, 16, ...). [mm/s]
    speed_rad_s : float
        Maximum service speed; for a screw, its first critical speed (the speed it
        must never reach). [rad/s]

    Returns
    -------
    float
        ``e = G / w`` with ``G`` in m/s. [m]

    Notes
    -----
    ISO 21940-11 defines the grade as the product of the specific unbalance ``e`` and
    the maximum service angular velocity, ``G = e w`` (mm/s). G6.3 at the thesis rig's
    232 rad/s gives 27 um; at a slender screw's 30-40 rad/s, 0.15-0.2 mm, the order of
    the bow of a rolled screw over a metre or two.
    """
    grade = check_positive(grade_mm_s, "grade_mm_s", allow_zero=True)
    return grade * 1e-3 / check_positive(speed_rad_s, "speed_rad_s")


def support_reaction(q, modal_mass_kg: float, natural_frequency_hz: float,
                     support_fraction: float = 2.0 / math.pi):
    """Force on the instrumented support from the first bending mode's deflection. [N]

    Parameters
    ----------
    q : array_like
        Modal coordinate (deflection at the antinode). [m]
    modal_mass_kg : float
        ``m_q`` normalised to the antinode (:func:`lateral_modal_mass`). [kg]
    natural_frequency_hz : float
        ``f_1``. [Hz]
    support_fraction : float
        Share of the modal elastic force the support takes. [1]

    Notes
    -----
    ``R = f_s m_q w_1^2 q``. For the supported-supported sine mode
    ``phi = sin(pi x / L)``, ``m_q = m L / 2`` and the end shear is
    ``EI (d^3 phi / dx^3)(0) q = EI (pi/L)^3 q = (2/pi) m_q w_1^2 q`` (with
    ``w_1^2 = (pi/L)^4 EI/m``), so ``f_s = 2/pi``; the same value is used for the other
    mountings (their end shear differs by tens of percent, which scales the
    accelerometer's whirl line only).
    """
    w1 = 2.0 * math.pi * check_positive(natural_frequency_hz, "natural_frequency_hz")
    m_q = check_positive(modal_mass_kg, "modal_mass_kg")
    share = check_fraction(support_fraction, "support_fraction")
    return share * m_q * w1 * w1 * np.asarray(q, dtype=float)
