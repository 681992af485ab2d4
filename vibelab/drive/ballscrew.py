"""Ball screw, coupling and carriage: the pure functions of the drive's mechanics, in SI.

The mechanical model of ``system="drive"`` (thesis section 3.1.1, eq. 3.1-3.7) has
three bodies:

* the motor rotor (inertia ``J_m`` plus half the coupling),
* the screw (``J_s`` plus half the coupling), tied to the rotor by the coupling and the
  screw's own torsion in series (eq. 3.1, 3.2):
  ``1/K_sc = 1/K_c + 1/K_s(x)``, ``K_s(x) = G J_p / x``, ``J_p = pi d_r^4 / 32``,
  where ``x`` is the twisted length, from the coupling to the nut (the carriage
  position); the screw turns in bearings with viscous damping ``C_BB`` (eq. 3.3) and
  a small dry drag;
* the carriage (mass ``M_C``, linear-bearing damping ``C_LB``, eq. 3.6), driven through
  the nut by the axial force ``F = k_ax(x) (gamma theta_s - (x - x_0)) + c_ax (...)``,
  with the kinematic coupling ``gamma = lead / 2 pi`` (eq. 3.5) and the axial
  stiffness of shaft, nut and thrust bearing in series (eq. 3.1 applied axially):
  ``1/k_ax = x/(E A) + 1/k_nut + 1/k_bearing`` (THK, domain-facts 2.1-2.2).

The nut's efficiency (eq. 3.7, ``zeta = F_C L / (2 pi tau)``) is realised as a
load-proportional friction torque on the screw, ``(1/eta - 1) |gamma F| sgn_eps(w_s)``
(:func:`nut_friction_torque`): when the screw drives the carriage the screw delivers
exactly ``gamma F / eta``, as eq. 3.7 says; the loss is dissipative in every quadrant
(``w_s * torque >= 0``), which a bare ratio ``F = eta tau / gamma`` is not when the
carriage back-drives the screw. Back-driving efficiency is then ``2 - 1/eta`` (0.89 for
``eta = 0.9``), close to the catalogue's ``eta'``.

Departures from the thesis: eq. 3.3 neglects the screw's twist, which we keep (the
torsional mode is one of the drive's resonances); eq. 3.4 for the lateral modes,
``f = n pi sqrt(EI/(mL))``, is not dimensionally consistent: the pinned-pinned beam has
``f_n = n^2 pi / (2 L^2) sqrt(EI/m)`` (m per unit length); we use the exact beam roots
of :func:`vibelab.modal.theory.lateral_frequencies` for every mounting.

Lateral vibration (:func:`unbalance_forcing`): the screw's first bending mode, a
modal oscillator of natural frequency ``f_1`` and damping ratio ``zeta_l``, forced
once per revolution by an unbalance (mass eccentricity / bow) ``e``:
``q'' + 2 zeta_l w_1 q' + w_1^2 q = e (w_s^2 cos theta_s + w_s' sin theta_s)``, so its
amplitude grows as ``e (W/w_1)^2 / |1 - (W/w_1)^2 + 2 i zeta_l W/w_1|`` and peaks at
the critical speed ``W = w_1`` (whirl). The default ``e`` is the residual unbalance of a
balance grade at the first critical speed, ``e = G / w_1`` (ISO 21940-11, G6.3;
:func:`balance_grade_eccentricity`). The instrumented support reacts a share of the
modal elastic force, ``R = f_s m_q w_1^2 q`` (:func:`support_reaction`; ``f_s = 2/pi``
is the end shear of the supported-supported sine mode), and the accelerometer sees it
through the frame that carries the support: ``a = R / M_w`` (the mass line of a frame on
feet, above their mount frequency), besides the bearing block's own stiff mode.

References
----------
.. [1] J. Cloutier, MSc thesis, University of Guelph, 2014, section 3.1.1, eq. 3.1-3.7.
.. [2] THK General Catalog, "Rigidity" (axial stiffness ``EA/L``, series combination).
.. [3] W. T. Thomson, *Theory of Vibration with Applications*, ch. 3 (rotating
   unbalance, whirling of shafts) and App. D (beam roots).
.. [4] ISO 21940-11:2016, *Mechanical vibration - Rotor balancing - Part 11: Procedures
   and tolerances for rotors with rigid behaviour* (balance quality grades
   ``G = e w`` in mm/s; G6.3 for general machinery and machine-tool parts).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "shaft_polar_moment",
    "screw_inertia",
    "screw_mass",
    "series_stiffness",
    "screw_torsional_stiffness",
    "screw_axial_stiffness",
    "nut_friction_torque",
    "lateral_modal_mass",
    "first_lateral_frequency",
    "unbalance_forcing",
    "whirl_amplitude",
    "balance_grade_eccentricity",
    "support_reaction",
]


def shaft_polar_moment(diameter_m: float) -> float:
    """Polar second moment of area of a solid round shaft ``pi d^4 / 32``. [m^4]"""
    return math.pi * diameter_m**4 / 32.0


def screw_inertia(diameter_m: float, length_m: float, density_kg_m3: float) -> float:
    """Mass moment of inertia of a solid screw ``rho pi d^4 L / 32``. [kg m^2]

    Parameters
    ----------
    diameter_m : float
        Diameter (the nominal one: the grooves remove a few percent of the
        inertia, domain-facts 2.4). [m]
    length_m : float
        Length. [m]
    density_kg_m3 : float
        Density. [kg/m^3]
    """
    return density_kg_m3 * shaft_polar_moment(diameter_m) * length_m


def screw_mass(diameter_m: float, length_m: float, density_kg_m3: float) -> float:
    """Mass of a solid screw ``rho pi d^2 L / 4``. [kg]"""
    return density_kg_m3 * math.pi * diameter_m**2 / 4.0 * length_m


def series_stiffness(*stiffnesses) -> float:
    """Springs in series ``1 / sum(1/k_i)`` (thesis eq. 3.1); ``inf`` entries are rigid.

    Returns
    -------
    float
        Combined stiffness [same unit as the inputs].
    """
    inv = sum(0.0 if math.isinf(k) else 1.0 / k for k in stiffnesses)
    return math.inf if inv == 0.0 else 1.0 / inv


def screw_torsional_stiffness(twist_length_m, root_diameter_m: float,
                              shear_modulus_pa: float):
    """Torsional stiffness of the screw between coupling and nut ``G J_p / x``. [N m/rad]

    Parameters
    ----------
    twist_length_m : array_like
        Length that twists: coupling to nut (carriage position). [m]
    root_diameter_m : float
        Thread root diameter (THK practice for stiffness). [m]
    shear_modulus_pa : float
        Shear modulus ``G``. [Pa]

    Notes
    -----
    Thesis eq. 3.2 ``K_T = n G J / L`` with ``n = 1`` (one twisted span).
    """
    x = np.asarray(twist_length_m, dtype=float)
    return shear_modulus_pa * shaft_polar_moment(root_diameter_m) / x


def screw_axial_stiffness(nut_position_m, root_diameter_m: float, youngs_modulus_pa: float,
                          length_m: float, mounting: str):
    """Axial stiffness of the screw shaft at the nut. [N/m]

    Parameters
    ----------
    nut_position_m : array_like
        Nut distance from the motor-end (thrust) bearing. [m]
    root_diameter_m : float
        Root diameter. [m]
    youngs_modulus_pa : float
        [Pa]
    length_m : float
        Span between the supports. [m]
    mounting : str
        ``"fixed-fixed"`` takes thrust at both ends; every other mounting at the motor
        end only.

    Notes
    -----
    ``E A / x`` (one thrust bearing) or ``E A L / (x (L - x))`` (fixed-fixed), with
    ``A = pi d_r^2 / 4`` (THK; domain-facts 2.1).
    """
    x = np.asarray(nut_position_m, dtype=float)
    ea = youngs_modulus_pa * math.pi * root_diameter_m**2 / 4.0
    if mounting == "fixed-fixed":
        return ea * length_m / (x * (length_m - x))
    return ea / x


def nut_friction_torque(axial_force_n, screw_velocity, gamma_m_per_rad: float,
                        efficiency: float, eps_rad_s: float):
    """Loss torque of the ball nut realising its efficiency ``eta`` (eq. 3.7). [N m]

    Parameters
    ----------
    axial_force_n : array_like
        Axial force the nut transmits to the carriage. [N]
    screw_velocity : array_like
        Screw velocity. [rad/s]
    gamma_m_per_rad : float
        ``lead / 2 pi``. [m/rad]
    efficiency : float
        Forward efficiency ``eta`` (0 < eta <= 1). [1]
    eps_rad_s : float
        Smoothing width of the sign. [rad/s]

    Notes
    -----
    ``tau_loss = (1/eta - 1) |gamma F| w / sqrt(w^2 + eps^2)``, opposing the screw's
    rotation. Driving torque = ``gamma F + tau_loss = gamma F / eta`` when the screw
    pushes the carriage along its motion (eq. 3.7: ``F = eta tau / gamma``).
    """
    f = np.asarray(axial_force_n, dtype=float)
    w = np.asarray(screw_velocity, dtype=float)
    return (1.0 / efficiency - 1.0) * np.abs(gamma_m_per_rad * f) * w / np.sqrt(
        w * w + eps_rad_s * eps_rad_s)


def lateral_modal_mass(diameter_m: float, length_m: float, density_kg_m3: float) -> float:
    """Modal mass of the first bending mode, normalised to its largest deflection. [kg]

    Notes
    -----
    ``m_q = rho A L / 2``: exact for the pinned-pinned sine mode
    (``int sin^2 = L/2``); within about 10 % for the other mountings' first modes
    (their mode shapes have ``int phi^2 / max phi^2`` between 0.25 L and 0.5 L), which
    only scales the force passed to the support.
    """
    return 0.5 * screw_mass(diameter_m, length_m, density_kg_m3)


def first_lateral_frequency(root_diameter_m: float, length_m: float, mounting: str,
                            youngs_modulus_pa: float, density_kg_m3: float) -> float:
    """First bending (whirl) frequency of the screw. [Hz]

    Delegates to :func:`vibelab.modal.theory.lateral_frequencies` (Euler-Bernoulli
    with the exact ``beta_1 L`` of the mounting; the thesis's eq. 3.4 is not
    dimensionally consistent, see the module notes).
    """
    from ..modal.theory import lateral_frequencies

    return float(lateral_frequencies(root_diameter_m, length_m, mounting,
                                     youngs_modulus_pa, density_kg_m3, 1)[0])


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
    th = np.asarray(theta_s, dtype=float)
    w = np.asarray(omega_s, dtype=float)
    return eccentricity_m * (w * w * np.cos(th) + np.asarray(alpha_s) * np.sin(th))


def whirl_amplitude(omega_s, natural_frequency_hz: float, damping_ratio: float,
                    eccentricity_m: float):
    """Steady-state whirl amplitude at constant speed (closed form). [m]

    ``|q| = e r^2 / sqrt((1 - r^2)^2 + (2 zeta r)^2)``, ``r = W / w_1`` (Thomson ch. 3):
    the reference the simulated whirl is tested against.
    """
    r = np.asarray(omega_s, dtype=float) / (2 * math.pi * natural_frequency_hz)
    return eccentricity_m * r * r / np.sqrt((1 - r * r) ** 2 + (2 * damping_ratio * r) ** 2)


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
    return grade_mm_s * 1e-3 / speed_rad_s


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
    w1 = 2.0 * math.pi * natural_frequency_hz
    return support_fraction * modal_mass_kg * w1 * w1 * np.asarray(q, dtype=float)
