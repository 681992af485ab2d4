"""Two-phase hybrid stepper motor: the pure functions of its model, in SI.

The model is the classic two-phase permanent-magnet / hybrid stepper of Zribi &
Chiasson (1991) and Bodson et al. (1993), which is also the model
of the thesis (Cloutier 2014, eq. 3.8-3.12) written with both phases:

.. math::

    L \\frac{di_A}{dt} &= v_A - R i_A - e_A, \\qquad e_A = -K_m \\omega \\sin(N_r\\theta) \\\\
    L \\frac{di_B}{dt} &= v_B - R i_B - e_B, \\qquad e_B = +K_m \\omega \\cos(N_r\\theta) \\\\
    T_e &= -K_m i_A \\sin(N_r\\theta) + K_m i_B \\cos(N_r\\theta) - T_d \\sin(4 N_r \\theta) \\\\
    J \\dot\\omega &= T_e - B\\omega - T_c\\,\\mathrm{sgn}_\\epsilon(\\omega) - T_{load}

with ``N_r = steps_per_rev / 4`` rotor teeth (50 for a 200 step/rev motor) and the
motor constant ``K_m = T_H / (sqrt(2) I_rated)`` (:attr:`MotorSpec.torque_constant_nm_per_a`):
the datasheet holding torque ``T_H`` is measured with **two phases at rated current**, a
current vector of magnitude ``sqrt(2) I``, so the peak static torque of two-phase-on
full stepping is ``sqrt(2) K_m I = T_H``.

Departures from the thesis, and why:

* eq. 3.11 takes ``K_M = tau_H / I_R``; with the two-phase-on holding torque that
  over-states the torque of one phase by ``sqrt(2)``, so we divide by ``sqrt(2)``
  (``K_m`` from the datasheet holding torque).
* eq. 3.9/3.10 are written per phase, ``e_j = K_M sin(phi_j + N theta) omega`` and
  ``T = sum_j K_M sin(phi_j + N theta) I_j``; we use the explicit two-phase form above,
  which is eq. 3.9/3.10 with ``phi_A = pi``, ``phi_B = pi/2``. (With ``phi_A = 0``,
  ``phi_B = -pi/2`` both signs flip: the same motor with the rotor angle counted from a
  position two full steps away.)
* eq. 3.12 has viscous friction only. A real rotor also has bearing drag (Coulomb
  friction); we add it with a *smooth* sign, ``sgn_eps(w) = w / sqrt(w^2 + eps^2)``,
  so that the fixed-step integrator sees a Lipschitz right-hand side (a hard sign
  chatters at standstill).
* the detent (cogging) term ``-T_d sin(4 N_r theta)`` is not in the thesis; it is in
  Zribi & Chiasson, who put ``T_d`` at 5-10 % of ``K_m I_0``. Its stable points are the
  one-phase-on positions, so at the two-phase-on rest position it *softens* the
  electromagnetic stiffness from ``N_r T_H`` to ``N_r (T_H - 4 T_d)``
  (:func:`vibelab.mechanics.stepper.motor_stiffness`).

References
----------
.. [1] M. Zribi, J. Chiasson, "Position control of a PM stepper motor by exact
   linearization", IEEE Trans. Automatic Control 36(5):620-625, 1991.
.. [2] M. Bodson, J. Chiasson, R. Novotnak, R. Rekowski, "High-performance nonlinear
   feedback control of a permanent magnet stepper motor", IEEE Trans. Control Syst.
   Technol. 1(1):5-14, 1993.
.. [3] J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a
   Stepper Motor with Feedback*, MSc thesis, University of Guelph, 2014, eq. 3.8-3.12.
.. [4] D. W. Jones, *Stepping Motor Physics*, "Resonance".
"""

from __future__ import annotations

import numpy as np

from .._validation import check_positive

__all__ = [
    "back_emf",
    "electromagnetic_torque",
    "detent_torque",
    "smooth_sign",
    "friction_torque",
]


def back_emf(theta, omega, km: float, rotor_teeth: int):
    """Phase back-EMFs of the two-phase hybrid stepper.

    Parameters
    ----------
    theta : array_like
        Rotor angle, measured from the phase-A aligned (one-phase-on) position. [rad]
    omega : array_like
        Rotor velocity. [rad/s]
    km : float
        Motor constant. [V s/rad]
    rotor_teeth : int
        ``N_r``. [1]

    Returns
    -------
    e_a, e_b : ndarray
        Back-EMF of phases A and B. [V]

    Notes
    -----
    ``e_A = -K_m w sin(N_r theta)``, ``e_B = K_m w cos(N_r theta)`` (Zribi & Chiasson
    1991; thesis eq. 3.9).
    """
    theta = np.asarray(theta, dtype=float)
    omega = np.asarray(omega, dtype=float)
    return (-km * omega * np.sin(rotor_teeth * theta), km * omega * np.cos(rotor_teeth * theta))


def detent_torque(theta, detent_nm: float, rotor_teeth: int):
    """Detent (cogging) torque ``-T_d sin(4 N_r theta)``. [N m]

    Parameters
    ----------
    theta : array_like
        Rotor angle from the phase-A aligned position. [rad]
    detent_nm : float
        Detent torque amplitude ``T_d``. [N m]
    rotor_teeth : int
        ``N_r``. [1]
    """
    return -detent_nm * np.sin(4 * rotor_teeth * np.asarray(theta, dtype=float))


def electromagnetic_torque(theta, i_a, i_b, km: float, rotor_teeth: int,
                           detent_nm: float = 0.0):
    """Electromagnetic torque of the two phases plus detent.

    Parameters
    ----------
    theta : array_like
        Rotor angle from the phase-A aligned position. [rad]
    i_a, i_b : array_like
        Phase currents. [A]
    km : float
        Motor constant. [N m/A]
    rotor_teeth : int
        ``N_r``. [1]
    detent_nm : float
        Detent torque amplitude. [N m]

    Returns
    -------
    ndarray
        Torque on the rotor. [N m]

    Notes
    -----
    ``T = -K_m i_A sin(N_r theta) + K_m i_B cos(N_r theta) - T_d sin(4 N_r theta)``
    (Zribi & Chiasson 1991; thesis eq. 3.10 with two phases). With ``i_A = I cos(phi)``,
    ``i_B = I sin(phi)`` this is ``K_m I sin(phi - N_r theta)``: the static torque-angle
    curve, peak ``K_m |i|`` at a lag of one full step (Jones, *Stepping Motor Physics*).
    """
    theta = np.asarray(theta, dtype=float)
    x = rotor_teeth * theta
    return (-km * np.asarray(i_a) * np.sin(x) + km * np.asarray(i_b) * np.cos(x)
            + detent_torque(theta, detent_nm, rotor_teeth))


def smooth_sign(x, eps: float):
    """Smooth sign ``x / sqrt(x^2 + eps^2)`` (-> sign(x) for ``|x| >> eps``). [1]

    Parameters
    ----------
    x : array_like
        Velocity (any unit).
    eps : float
        Smoothing width, same unit as ``x``; must be positive.

    Notes
    -----
    An algebraic sigmoid with the same role as ``tanh(x/eps)``: it keeps the Coulomb
    friction force Lipschitz, with slope ``1/eps`` at zero, so the explicit fixed-step
    integrator stays stable while ``dt T_c / (eps J) < 2``. It is cheaper than ``tanh``
    in the compiled loop. ``x * sgn_eps(x) >= 0``, so the friction always dissipates.
    """
    eps = check_positive(eps, "eps", hint="the smoothing width is a velocity > 0 [rad/s]")
    x = np.asarray(x, dtype=float)
    return x / np.sqrt(x * x + eps * eps)


def friction_torque(omega, viscous_nm_s: float, coulomb_nm: float, eps_rad_s: float):
    """Bearing friction ``B w + T_c sgn_eps(w)``. [N m]

    Parameters
    ----------
    omega : array_like
        Velocity. [rad/s]
    viscous_nm_s : float
        Viscous coefficient ``B``. [N m s/rad]
    coulomb_nm : float
        Coulomb (dry) friction ``T_c``. [N m]
    eps_rad_s : float
        Smoothing width of the sign (:func:`smooth_sign`). [rad/s]
    """
    omega = np.asarray(omega, dtype=float)
    return viscous_nm_s * omega + coulomb_nm * smooth_sign(omega, eps_rad_s)
