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
  ``1/k_ax = x/(E A) + 1/k_nut + 1/k_bearing`` (THK General Catalog, "Studying the Rigidity").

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
of :func:`vibelab.mechanics.beam.lateral_frequencies` for every mounting.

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

import numpy as np

from ..mechanics.beam import lateral_frequencies

__all__ = ["nut_friction_torque", "first_lateral_frequency"]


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


def first_lateral_frequency(root_diameter_m: float, length_m: float, mounting: str,
                            youngs_modulus_pa: float, density_kg_m3: float) -> float:
    """First bending (whirl) frequency of the screw. [Hz]

    Delegates to :func:`vibelab.mechanics.beam.lateral_frequencies` (Euler-Bernoulli
    with the exact ``beta_1 L`` of the mounting; the thesis's eq. 3.4 is not
    dimensionally consistent, see the module notes).

    Parameters
    ----------
    root_diameter_m : float
        Thread root (minor) diameter, the bending section. [m]
    length_m : float
        Span between the supports. [m]
    mounting : {"fixed-free", "supported-supported", "fixed-supported", "fixed-fixed"}
        How the screw's ends are held (:data:`vibelab.mechanics.beam.MOUNTINGS`).
    youngs_modulus_pa : float
        Young's modulus of the screw. [Pa]
    density_kg_m3 : float
        Density of the screw. [kg/m^3]

    Returns
    -------
    float
        ``f_1 = (beta_1 L)^2 / (2 pi L^2) sqrt(E I / (rho A))``. [Hz]
    """
    return float(lateral_frequencies(root_diameter_m, length_m, mounting,
                                     youngs_modulus_pa, density_kg_m3, 1)[0])
