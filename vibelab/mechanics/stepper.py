"""The hybrid stepper as a spring: peak static torque, detent, small-signal stiffness.

The small-signal stiffness of the rotor about a rest position is
``k_m = N_r (T_pk - 4 T_d)``; with the drive line's inertia it gives the motor's
natural frequency ``sqrt(k_m / J) / 2 pi`` and the step rates and shaft velocities
that excite it and its sub-harmonics.

References
----------
.. [1] D. W. Jones, *Stepping Motor Physics*, "Resonance".
.. [2] J. Cloutier, MSc thesis, University of Guelph, 2014, sec. 3.2.
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import check_count, check_positive, check_positive_array
from ..errors import ParameterError

__all__ = ["peak_static_torque", "motor_stiffness",
           "motor_natural_frequency", "resonant_step_rates", "step_rate_velocity",
           "motor_resonant_velocities", "torque_constant", "holding_torque",
           "natural_frequency", "rotor_teeth", "step_angle", "STEPS_PER_ELECTRICAL_CYCLE"]

#: Full steps per electrical cycle of a two-phase hybrid stepper (A+, B+, A-, B-): one
#: rotor tooth pitch, so the rotor has ``steps_per_rev / 4`` teeth, and a rotor this many
#: full steps from the command has slipped a pole (D. W. Jones, *Stepping Motor Physics*,
#: "Hybrid motors"). [step]
STEPS_PER_ELECTRICAL_CYCLE = 4


def peak_static_torque(holding_torque_nm: float, microsteps: int = 1,
                       current_fraction: float = 1.0) -> float:
    """Peak of the static torque-angle curve for the excitation in use.

    Parameters
    ----------
    holding_torque_nm : float
        Datasheet holding torque, **two phases on at rated current**. [N m]
    microsteps : int
        1 for full-step two-phase-on; 2 or more for a sine/cosine current vector
        (half step "1-2 phase" on the TB6560 and the microstep modes). [1]
    current_fraction : float
        Phase-current set-point over rated current. [1]

    Returns
    -------
    float
        ``T_pk``. [N m]

    Notes
    -----
    ``T = K_m I sin(phi - N_r theta)`` per unit current vector [5]_.
    Full step, two phases at ``I``: vector magnitude ``sqrt(2) I``, ``T_pk =
    sqrt(2) K_m I = T_H``. Microstepping keeps the vector magnitude at ``I``:
    ``T_pk = K_m I = T_H / sqrt(2)``. Both scale linearly with the current.

    References
    ----------
    .. [5] D. W. Jones, *Stepping Motor Physics* (``K_m`` from the datasheet:
       two-phase-on holding torque ``sqrt(2) K_m I``).
    """
    th = check_positive(holding_torque_nm, "holding_torque_nm")
    frac = check_positive(current_fraction, "current_fraction")
    microsteps = check_count(microsteps, "microsteps")
    return th * frac if microsteps == 1 else th * frac / math.sqrt(2.0)


def motor_stiffness(rotor_teeth: int, peak_torque_nm: float, detent_torque_nm: float = 0.0,
                    two_phase_on: bool = True) -> float:
    """Small-signal stiffness of the stepper about a rest position. [N m/rad]

    Parameters
    ----------
    rotor_teeth : int
        ``N_r`` (50 for a 200 step/rev hybrid motor). [1]
    peak_torque_nm : float
        :func:`peak_static_torque`. [N m]
    detent_torque_nm : float
        Amplitude ``T_d`` of the detent torque ``-T_d sin(4 N_r theta)``. [N m]
    two_phase_on : bool
        True when the rest position is a two-phase-on (full-step) position, where the
        detent sits at an unstable point and takes stiffness away; False at a
        one-phase-on position, where it adds stiffness.

    Notes
    -----
    ``T = -T_pk sin(N_r delta)`` linearised at ``delta = 0`` gives ``N_r T_pk``
    (Jones, *Stepping Motor Physics*, "Resonance"); the detent adds
    ``-/+ 4 N_r T_d``: ``k = N_r (T_pk -/+ 4 T_d)``. Microstep rest positions lie
    between the two values.

    References
    ----------
    .. [5] D. W. Jones, *Stepping Motor Physics*, "Resonance"; detent
       ``-T_d sin(4 N_r theta)``: Zribi & Chiasson 1991.
    """
    nr = check_count(rotor_teeth, "rotor_teeth")
    td = check_positive(detent_torque_nm, "detent_torque_nm", allow_zero=True)
    k = nr * (check_positive(peak_torque_nm, "peak_torque_nm")
              + (-4.0 if two_phase_on else 4.0) * td)
    if k <= 0:
        raise ParameterError(
            f"the detent ({td} N m) is too strong for the peak torque ({peak_torque_nm} N m): "
            "no stable rest position",
            hint="two-phase-on needs T_pk > 4 T_d",
        )
    return k


def motor_natural_frequency(rotor_teeth: int, peak_torque_nm: float,
                            inertia_kg_m2: float, detent_torque_nm: float = 0.0) -> float:
    """Rotor natural frequency ``f_n = sqrt(N_r T_pk / J) / (2 pi)``.

    Parameters
    ----------
    rotor_teeth : int
        ``N_r``. [1]
    peak_torque_nm : float
        Peak static torque for the drive mode (:func:`peak_static_torque`). [N m]
    inertia_kg_m2 : float
        Everything that turns with the rotor: rotor + coupling + screw + reflected
        carriage (:func:`rig_drive_inertia`), or the rotor alone for the bare motor.
        [kg m^2]
    detent_torque_nm : float
        Detent amplitude; full-step rest positions lose ``4 N_r T_d`` of stiffness
        (:func:`motor_stiffness`). [N m]

    Returns
    -------
    float
        [Hz]

    Notes
    -----
    The rigid-drive-line limit of the lowest mode of :func:`torsional_frequencies`.

    References
    ----------
    .. [5] D. W. Jones, *Stepping Motor Physics*, "Resonance".
    """
    k = motor_stiffness(rotor_teeth, peak_torque_nm, detent_torque_nm)
    j = check_positive(inertia_kg_m2, "inertia_kg_m2")
    return math.sqrt(k / j) / (2.0 * math.pi)


def resonant_step_rates(natural_frequency_hz: float, n_subharmonics: int = 3) -> np.ndarray:
    """Full-step rates that excite the rotor resonance: ``f_n / k``, k = 1 .. n. [Hz]

    Parameters
    ----------
    natural_frequency_hz : float
        Rotor natural frequency (:func:`motor_natural_frequency`). [Hz]
    n_subharmonics : int
        How many (k = 1 is the resonance itself). [1]

    Notes
    -----
    Each step is a torque impulse; the rotor rings at ``f_n`` and is driven in phase
    when the step period is a whole number of ring periods, ``f_step = f_n / k``
    (Acarnley ch. 4, low-speed resonances and sub-harmonics; Jones, "Resonance").
    With microstepping the excitation is the residual ripple at the full-step rate,
    so the same velocities apply with smaller amplitude.

    References
    ----------
    .. [5] D. W. Jones, *Stepping Motor Physics*, "Resonance"; P. Acarnley, *Stepping
       Motors: A Guide to Theory and Practice*, 4th ed., ch. 4.
    """
    f = check_positive(natural_frequency_hz, "natural_frequency_hz")
    n = check_count(n_subharmonics, "n_subharmonics")
    return f / np.arange(1, n + 1)


def step_rate_velocity(step_rate_hz, steps_per_rev: int) -> np.ndarray:
    """Shaft velocity at a full-step rate, ``omega = 2 pi f_step / steps_per_rev``. [rad/s]

    Parameters
    ----------
    step_rate_hz : array_like
        Full steps per second. [Hz]
    steps_per_rev : int
        Full steps per revolution (200). [1]

    Notes
    -----
    One full step turns the shaft ``2 pi / steps_per_rev``.

    References
    ----------
    .. [5] D. W. Jones, *Stepping Motor Physics*; thesis section 4.1.1 (200 steps/rev).
    """
    f = check_positive_array(step_rate_hz, "step_rate_hz", allow_zero=True)
    return 2.0 * math.pi * f / check_count(steps_per_rev, "steps_per_rev")


def motor_resonant_velocities(natural_frequency_hz: float, steps_per_rev: int,
                              n_subharmonics: int = 3) -> np.ndarray:
    """Shaft velocities whose full-step rate excites the rotor resonance. [rad/s]

    Parameters
    ----------
    natural_frequency_hz : float
        The rotor's natural frequency on its magnetic spring
        (:func:`natural_frequency`). [Hz]
    steps_per_rev : int
        Full steps per revolution. [1/rev]
    n_subharmonics : int
        How many step rates ``f_n / k``, ``k = 1 ..``.

    Notes
    -----
    ``omega_k = 2 pi (f_n / k) / steps_per_rev`` for k = 1 .. n_subharmonics
    (:func:`resonant_step_rates`, :func:`step_rate_velocity`).

    References
    ----------
    .. [5] D. W. Jones, *Stepping Motor Physics*, "Resonance"; Acarnley ch. 4.
    """
    return step_rate_velocity(resonant_step_rates(natural_frequency_hz, n_subharmonics),
                              steps_per_rev)


def torque_constant(holding_torque_nm: float, rated_current_a: float) -> float:
    """Motor constant from the two-phase-on holding torque.

    Parameters
    ----------
    holding_torque_nm : float
        Datasheet holding torque, two phases at rated current. [N m]
    rated_current_a : float
        Rated phase current. [A]

    Returns
    -------
    float
        ``K_m`` [N m/A] (= back-EMF constant [V s/rad]).

    Notes
    -----
    ``K_m = T_H / (sqrt(2) I)``: two phases at ``I`` make a current vector of magnitude
    ``sqrt(2) I`` (Jones, *Stepping Motor Physics*). The thesis's eq. 3.11, ``T_H / I``,
    is ``sqrt(2)`` larger; see the module notes.
    """
    t_h = check_positive(holding_torque_nm, "holding_torque_nm")
    return t_h / (math.sqrt(2.0) * check_positive(rated_current_a, "rated_current_a"))


def holding_torque(torque_constant_nm_per_a: float, rated_current_a: float) -> float:
    """Two-phase-on holding torque from the motor constant, the inverse of
    :func:`torque_constant`.

    Parameters
    ----------
    torque_constant_nm_per_a : float
        Motor constant ``K_m``. [N m/A]
    rated_current_a : float
        Rated phase current. [A]

    Returns
    -------
    float
        ``T_H = sqrt(2) K_m I`` [N m].

    Notes
    -----
    Two phases at ``I`` make a current vector of magnitude ``sqrt(2) I`` (Jones,
    *Stepping Motor Physics*).
    """
    k_m = check_positive(torque_constant_nm_per_a, "torque_constant_nm_per_a")
    return math.sqrt(2.0) * k_m * check_positive(rated_current_a, "rated_current_a")


def natural_frequency(stiffness_nm_per_rad: float, inertia_kg_m2: float) -> float:
    """Undamped small-signal natural frequency ``sqrt(k/J) / (2 pi)``. [Hz]

    Parameters
    ----------
    stiffness_nm_per_rad : float
        Holding stiffness (:func:`small_signal_stiffness`). [N m/rad]
    inertia_kg_m2 : float
        Inertia on the rotor (rotor + everything rigidly attached). [kg m^2]
    """
    k = check_positive(stiffness_nm_per_rad, "stiffness_nm_per_rad")
    return math.sqrt(k / check_positive(inertia_kg_m2, "inertia_kg_m2")) / (2.0 * math.pi)


def rotor_teeth(steps_per_rev: int) -> int:
    """Rotor teeth of a two-phase hybrid stepper, ``N_r = steps_per_rev / 4``. [1]

    Parameters
    ----------
    steps_per_rev : int
        Full steps per revolution (200 for a 1.8 degree motor). [1]

    Notes
    -----
    A two-phase motor makes four full steps per electrical cycle and one electrical
    cycle per rotor tooth pitch, so 200 steps/rev is 50 teeth.

    References
    ----------
    .. [1] D. W. Jones, *Stepping Motor Physics*, "Hybrid motors".
    """
    return steps_per_rev // STEPS_PER_ELECTRICAL_CYCLE


def step_angle(steps_per_rev: int) -> float:
    """Full-step angle ``2 pi / steps_per_rev``. [rad]

    Parameters
    ----------
    steps_per_rev : int
        Full steps per revolution. [1]
    """
    return 2.0 * math.pi / steps_per_rev
