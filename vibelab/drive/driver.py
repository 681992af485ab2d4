"""Chopper driver (TB6560-like): step modes, current tables, current regulation.

One STEP pulse advances the driver's microstep index by one (DIR gives the sign).
The index selects the phase-current set-points from a table (:func:`current_table`);
a chopper then regulates the phase currents to them. Four fidelities of current
regulation are simulated (``chopper=`` of :func:`vibelab.drive.simulate`):

``"ideal"``
    ideal current source, ``i = i_ref`` at once (the simplest of the driver models).
    The phase voltage reported is ``R i + e``.
``"averaged"``
    the chopper averaged over its period: a fast current loop whose phase voltage
    saturates at the supply, :func:`averaged_phase_voltage`
    ``v = clip(e + R i + L (i_ref - i) / tau_c, -V, +V)`` with ``tau_c`` about one
    chopping period. Below saturation the current follows its set-point with the lag
    ``tau_c``; at speed the supply limits ``di/dt`` and the current amplitude falls
    (back EMF and inductance), the physics of pull-out (Acarnley, ch. 4). Decay modes
    are not resolved: a fast-enough decay is assumed (the bridge can apply ``-V``).
``"switching"``
    cycle-by-cycle PWM: each phase bridge applies ``+V`` (charge) until the current
    reaches the set-point (peak-current comparator), then decays until the next
    period (fixed frequency, TB6560) or for a fixed off-time. Decay ``"slow"``
    (bridge shorted, ``v = 0``), ``"fast"`` (``v = -V sgn(i)`` through the
    freewheeling diodes, stopping at zero current) or ``"mixed"`` (TB6560 order: slow
    decay, then fast decay for the last ``fast_decay_fraction`` of the period; the
    fixed off-time chopper uses the DRV8452 order: fast first, then slow). A charge
    is skipped when the current is already above the set-point at the start of the
    period (TB6560 datasheet p. 17). Blanking time and FET drops are not modelled.
``"none"``
    no chopper: a constant-voltage (L/R) drive whose phase voltage is ``R i_ref``,
    so the current rises to its set-point with the time constant ``L/R``
    (thesis Fig. 3-13).

Current tables (ideal sine/cosine): full step is **two-phase-on at 100 %/100 %** of
the set-point, so its peak static torque is ``sqrt(2) K_m I`` = the holding torque at
rated current; half, 1/8 and 1/16 step follow the ideal sine/cosine table
``i_A = I cos(k pi / 2n)``, ``i_B = I sin(k pi / 2n)`` (peak static torque ``K_m I``,
``1/sqrt(2)`` of the two-phase-on value). The TB6560's own rounded table was not
available (TB6560 datasheet); the ideal one is used.

Standstill current reduction: when no pulse has arrived for
``standstill_delay_s`` the set-point is multiplied by ``standstill_current_fraction``
(1.0 = no reduction). Disabled driver (``enabled=False``): the bridge is off (outputs
high-impedance): a leftover winding current decays through the body diodes against the
supply, then no current flows and the terminals float at the back EMF.

References
----------
.. [1] Toshiba, TB6560AHQ/AFG datasheet, 2014-10-01 (excitation modes, mixed decay).
.. [2] TI, DRV8452 datasheet (fixed off-time, mixed decay order).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError
from ..rig import MICROSTEPS

__all__ = [
    "MICROSTEPS",
    "CHOPPERS",
    "DECAYS",
    "CHOPPER_MODES",
    "current_table",
    "distorted_table",
    "rest_electrical_angle",
    "phase_current_setpoints",
    "averaged_phase_voltage",
]

CHOPPERS = ("averaged", "switching", "ideal", "none")
DECAYS = ("slow", "fast", "mixed")
CHOPPER_MODES = ("fixed_frequency", "fixed_off_time")


def _check_microsteps(microsteps) -> int:
    if isinstance(microsteps, bool) or microsteps not in MICROSTEPS:
        raise ParameterError(
            f"microsteps = {microsteps!r} is not a step mode of the driver",
            hint=f"use one of {list(MICROSTEPS)} (1 = full step)",
        )
    return int(microsteps)


def current_table(microsteps: int) -> tuple[np.ndarray, np.ndarray]:
    """Phase-current set-points per microstep, as fractions of the set-point current.

    Parameters
    ----------
    microsteps : int
        Microsteps per full step: 1 (full, two-phase-on), 2, 8 or 16.

    Returns
    -------
    a, b : ndarray
        ``4 * microsteps`` entries (one electrical cycle); index ``k`` (the driver's
        microstep counter modulo ``4 n``) gives ``i_A = I a[k]``, ``i_B = I b[k]``. [1]

    Notes
    -----
    Full step: ``(a, b) = (1, 1), (-1, 1), (-1, -1), (1, -1)`` (two-phase-on 100 %/100 %,
    electrical angle ``pi/4 + k pi/2``). Microstep ``n``: ``a = cos(k pi / 2n)``,
    ``b = sin(k pi / 2n)`` (ideal sine/cosine), rounded to exact 0 and 1 where they are.
    """
    n = _check_microsteps(microsteps)
    k = np.arange(4 * n)
    if n == 1:
        a = np.array([1.0, -1.0, -1.0, 1.0])
        b = np.array([1.0, 1.0, -1.0, -1.0])
        return a, b
    phi = k * (math.pi / (2 * n))
    a, b = np.cos(phi), np.sin(phi)
    a[np.abs(a) < 1e-12] = 0.0
    b[np.abs(b) < 1e-12] = 0.0
    return a, b


def distorted_table(microsteps: int, third_harmonic: float = 0.0):
    """The current table with a third-harmonic error, as a real driver's table has. [1]

    Parameters
    ----------
    microsteps : int
        1, 2, 8 or 16.
    third_harmonic : float
        ``h``: ``a = cos(phi) + h cos(3 phi)``, ``b = sin(phi) - h sin(3 phi)`` (a flattened
        sine for ``h > 0``). Full step is returned unchanged (its table has only +/-1). [1]

    Returns
    -------
    a, b : ndarray
        As :func:`current_table`. [1]

    Notes
    -----
    The current vector's magnitude is ``sqrt(1 + h^2 + 2 h cos(4 phi))``: a torque ripple
    at four times the electrical frequency (the full-step rate) and a position error of
    the microsteps, the classic microstep-table error (Jones, *Control of Stepping
    Motors*, "Microstepping": sine tables are rounded or compensated for the motor's
    detent).
    """
    a, b = current_table(microsteps)
    if microsteps == 1 or third_harmonic == 0.0:
        return a, b
    phi = np.arange(a.size) * (math.pi / (2 * microsteps))
    return a + third_harmonic * np.cos(3 * phi), b - third_harmonic * np.sin(3 * phi)


def rest_electrical_angle(microsteps: int) -> float:
    """Electrical angle ``N_r theta`` of the rest position of index 0. [rad]

    ``pi/4`` for two-phase-on full stepping, 0 for the sine/cosine tables. The
    simulator measures ``motor_angle`` from this position, so the rotor starts at 0.

    Parameters
    ----------
    microsteps : int
        Driver step mode, microsteps per full step (one of
        :data:`vibelab.rig.MICROSTEPS`; 1 is two-phase-on full stepping). [1]

    Returns
    -------
    float
        The electrical angle of the rest position. [rad]
    """
    return math.pi / 4 if _check_microsteps(microsteps) == 1 else 0.0


def phase_current_setpoints(index, microsteps: int, current_a: float):
    """Phase-current set-points of microstep indices.

    Parameters
    ----------
    index : array_like of int
        Microstep counter (cumulative STEP pulses with their DIR sign).
    microsteps : int
        1, 2, 8 or 16.
    current_a : float
        Set-point current ``I``. [A]

    Returns
    -------
    i_a, i_b : ndarray
        Set-points of phases A and B. [A]
    """
    a, b = current_table(microsteps)
    k = np.mod(np.asarray(index, dtype=np.int64), a.size)
    return current_a * a[k], current_a * b[k]


def averaged_phase_voltage(i, i_ref, back_emf_v, resistance_ohm: float, inductance_h: float,
                           supply_v: float, loop_time_constant_s: float):
    """Phase voltage of the averaged chopper. [V]

    Parameters
    ----------
    i, i_ref : array_like
        Phase current and its set-point. [A]
    back_emf_v : array_like
        Back-EMF of the phase. [V]
    resistance_ohm, inductance_h : float
        Phase resistance [ohm] and inductance [H].
    supply_v : float
        Bridge supply; the average phase voltage saturates at ``+/- supply_v``. [V]
    loop_time_constant_s : float
        Time constant ``tau_c`` of the closed current loop (about one chopping period). [s]

    Notes
    -----
    ``v = clip(e + R i + L (i_ref - i) / tau_c, -V, V)``: the voltage that makes
    ``L di/dt = v - R i - e = L (i_ref - i) / tau_c``. The simulator integrates this
    law exactly over each step (the current is exponential within it).
    """
    v = (np.asarray(back_emf_v) + resistance_ohm * np.asarray(i)
         + inductance_h * (np.asarray(i_ref) - np.asarray(i)) / loop_time_constant_s)
    return np.clip(v, -supply_v, supply_v)
