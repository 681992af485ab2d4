"""The ball screw's axial chain and the lumped drive line: one model for simulator and prediction.

The axial chain from the thrust support(s) to the carriage is the support bearing(s),
the screw shaft between support and nut, and the nut, in series (thesis eq. 3.1 applied
axially; THK "Rigidity"). The shaft's own mass takes part in the axial vibration: by
Rayleigh's method with the static deflection shape under a force at the nut, each
segment of the shaft moves linearly between the displacements of its ends (bearing,
nut point), a segment beyond the nut that no thrust bearing holds moves with the nut
point, and the kinetic energy gives the screw's effective axial mass ``m_e`` referred
to the carriage's elastic displacement (:func:`axial_chain`).

:func:`drive_chain_matrices` assembles the lumped three-body drive line (rotor on the
motor's magnetic spring, screw, carriage) that :mod:`vibelab.drive` integrates, with
``m_e`` acting on the axial deflection ``gamma theta_s - u``;
:func:`drive_chain_frequencies` gives its natural frequencies, which
:mod:`vibelab.modal.predict` reports and the simulator reproduces.

The scalar functions use ``math`` only, so the compiled integrator calls the same code
(numba's cache of the integrator does not see edits here: touch ``vibelab/drive/_kernel.py``
after changing :func:`axial_chain`).

References
----------
.. [1] J. Cloutier, MSc thesis, University of Guelph, 2014, eq. 3.1, 3.5.
.. [2] THK General Catalog, "Rigidity" (axial stiffness of shaft, nut and support
   bearing in series).
.. [3] S. S. Rao, *Mechanical Vibrations*, sec. 2.8 (Rayleigh's energy method, the
   effect of the spring's mass).
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import (
    check_fraction,
    check_nut_position,
    check_positive,
    check_positive_array,
)
from ..errors import ParameterError
from .beam import EULER_END_FACTOR, _check_mounting
from .catalogue import THK_ALLOWABLE_STRESS_PA
from .materials import STEEL_DENSITY_KG_M3, STEEL_YOUNGS_MODULUS_PA

__all__ = ["axial_chain", "drive_chain_matrices", "drive_chain_frequencies", "buckling_load",
           "yield_axial_load", "permissible_axial_load", "series_stiffness",
           "screw_axial_stiffness", "axial_stiffness", "axial_moving_mass", "axial_frequency",
           "axial_frequencies", "screw_inertia", "kinematic_coupling", "reflected_inertia",
           "shaft_polar_moment",
           "screw_mass", "screw_torsional_stiffness", "lateral_modal_mass"]


def axial_chain(x, length, fixed_fixed, ea, k_nut, k_bearing, mass_per_length):
    """Axial stiffness at the carriage and the screw's effective axial mass.

    Parameters
    ----------
    x : float
        Nut distance from the motor-end (thrust) support, ``0 <= x <= L``. [m]
    length : float
        Span between the supports ``L``. [m]
    fixed_fixed : bool
        Thrust taken at both ends (two branches in parallel); otherwise at the motor
        end only.
    ea : float
        Axial rigidity ``E A`` of the shaft (root diameter). [N]
    k_nut, k_bearing : float
        Nut and (each) thrust bearing axial stiffness; ``inf`` for rigid. [N/m]
    mass_per_length : float
        Shaft mass per length ``rho pi d^2 / 4`` (nominal diameter). [kg/m]

    Returns
    -------
    k_ax : float
        ``1 / (c_shaft+bearings + 1/k_nut)``; ``inf`` if nothing yields. [N/m]
    m_e : float
        Effective axial mass of the screw referred to the carriage's elastic
        displacement. [kg]

    Notes
    -----
    One thrust end: compliances ``c_b = 1/k_b``, ``c_s = x / EA``, ``c_n = 1/k_n``,
    ``c = c_b + c_s + c_n``. Under a force at the nut the bearing end of the shaft moves
    ``r_b = c_b / c`` and the nut point ``r_s = (c_b + c_s) / c`` of the carriage's
    deflection, so ``m_e = m' [x (r_b^2 + r_b r_s + r_s^2) / 3 + (L - x) r_s^2]``.
    Fixed-fixed: branches ``c_L = c_b + x/EA`` and ``c_R = c_b + (L - x)/EA`` in
    parallel, ``c_sh = c_L c_R / (c_L + c_R)``, ``c = c_sh + c_n``; ``r_s = c_sh / c``,
    ``r_bL = c_sh c_b / (c_L c)``, ``r_bR = c_sh c_b / (c_R c)``, and each branch adds
    ``m' l (r_b^2 + r_b r_s + r_s^2) / 3``. Rigid bearings and nut: ``m' (x/3 + L - x)``
    (one thrust end) and ``m' L / 3`` (fixed-fixed), Rao's spring-mass result.
    """
    cb = 1.0 / k_bearing
    cn = 1.0 / k_nut
    if fixed_fixed:
        c_l = cb + x / ea
        c_r = cb + (length - x) / ea
        c_sh = c_l * c_r / (c_l + c_r) if c_l + c_r > 0.0 else 0.0
        c = c_sh + cn
        if c <= 0.0:
            return math.inf, 0.0
        rs = c_sh / c
        rbl = c_sh * cb / (c_l * c) if c_l > 0.0 else 0.0
        rbr = c_sh * cb / (c_r * c) if c_r > 0.0 else 0.0
        me = mass_per_length * (x * (rbl * rbl + rbl * rs + rs * rs)
                                + (length - x) * (rbr * rbr + rbr * rs + rs * rs)) / 3.0
        return 1.0 / c, me
    cs = x / ea
    c = cb + cs + cn
    if c <= 0.0:
        return math.inf, 0.0
    rb = cb / c
    rs = (cb + cs) / c
    me = mass_per_length * (x * (rb * rb + rb * rs + rs * rs) / 3.0 + (length - x) * rs * rs)
    return 1.0 / c, me


def drive_chain_matrices(rotor_inertia, screw_inertia, carriage_mass, motor_stiffness,
                         torsional_stiffness, axial_stiffness, gamma, screw_axial_mass):
    """Mass and stiffness matrices of the lumped drive line ``(theta_m, theta_s, u)``.

    Parameters
    ----------
    rotor_inertia, screw_inertia : float
        Rotor side and screw side inertia (each with half the coupling). [kg m^2]
    carriage_mass : float
        ``M_C``. [kg]
    motor_stiffness : float
        The motor's magnetic stiffness about the rest position. [N m/rad]
    torsional_stiffness : float
        Coupling and screw twist (coupling to nut) in series. [N m/rad]
    axial_stiffness : float
        :func:`axial_chain`'s ``k_ax``. [N/m]
    gamma : float
        ``lead / 2 pi`` (thesis eq. 3.5). [m/rad]
    screw_axial_mass : float
        :func:`axial_chain`'s ``m_e``. [kg]

    Returns
    -------
    M, K : ndarray, shape (3, 3)
        In SI (rows: rotor [kg m^2, N m/rad], screw, carriage [kg, N/m]).

    Notes
    -----
    Kinetic energy ``J_m w_m^2/2 + J_s w_s^2/2 + M_C v^2/2 + m_e (gamma w_s - v)^2/2``
    (the screw's axial mass moves with the elastic deflection, not with the travel);
    potential ``k_m th_m^2/2 + K_sc (th_m - th_s)^2/2 + k_ax (gamma th_s - u)^2/2``.
    """
    g, me = gamma, screw_axial_mass
    m = np.array([[rotor_inertia, 0.0, 0.0],
                  [0.0, screw_inertia + me * g * g, -me * g],
                  [0.0, -me * g, carriage_mass + me]])
    ks, ka = torsional_stiffness, axial_stiffness
    k = np.array([[motor_stiffness + ks, -ks, 0.0],
                  [-ks, ks + ka * g * g, -ka * g],
                  [0.0, -ka * g, ka]])
    return m, k


def drive_chain_frequencies(rotor_inertia, screw_inertia, carriage_mass, motor_stiffness,
                            torsional_stiffness, axial_stiffness, gamma,
                            screw_axial_mass) -> np.ndarray:
    """Natural frequencies of the lumped drive line, ascending. [Hz]

    Parameters
    ----------
    rotor_inertia, screw_inertia : float
        Rotor side and screw side inertia, as :func:`drive_chain_matrices`. [kg m^2]
    carriage_mass : float
        ``M_C``. [kg]
    motor_stiffness, torsional_stiffness : float
        The motor's magnetic stiffness and the coupling + screw twist. [N m/rad]
    axial_stiffness : float
        ``k_ax`` of :func:`axial_chain`. [N/m]
    gamma : float
        ``lead / 2 pi``. [m/rad]
    screw_axial_mass : float
        ``m_e`` of :func:`axial_chain`. [kg]

    Returns
    -------
    ndarray, shape (3,)
        The three natural frequencies ``f_i``. [Hz]

    Notes
    -----
    The generalised eigenproblem of the matrices of :func:`drive_chain_matrices`,
    ``K phi = w^2 M phi``, ``f_i = w_i / 2 pi``; a rigid-body mode (no motor stiffness)
    gives 0.

    References
    ----------
    .. [1] Cloutier 2014, eqs. 3.1 and 3.5 (the chain's springs in series, the lead's
       transmission ratio ``gamma``).
    .. [3] S. S. Rao, *Mechanical Vibrations*, ch. 6 (multi-degree-of-freedom systems:
       the eigenvalue problem).
    """
    from scipy.linalg import eigh

    m, k = drive_chain_matrices(rotor_inertia, screw_inertia, carriage_mass,
                                motor_stiffness, torsional_stiffness, axial_stiffness,
                                gamma, screw_axial_mass)
    w2 = eigh(k, m, eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * math.pi)


def buckling_load(
    root_diameter_m: float,
    span_m: float,
    mounting: str,
    safety_factor: float = 0.5,
    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA,
) -> float:
    """Permissible buckling load of the screw shaft (Euler), safety factor applied once.

    Parameters
    ----------
    root_diameter_m : float
        Thread root diameter. [m]
    span_m : float
        Distance between the two mounting surfaces, or from the thrust support to the
        nut for a fixed-free screw (THK ``la``). [m]
    mounting : str
        One of :data:`MOUNTINGS`.
    safety_factor : float
        THK uses 0.5. [1]
    youngs_modulus_pa : float
        [Pa]

    Returns
    -------
    float
        ``P1 = safety_factor * eta_1 pi^2 E I / la^2``. [N]

    Notes
    -----
    THK eq. (5): ``P1 = eta_1 pi^2 E I / la^2 * 0.5 = eta_2 d1^4 / la^2 10^4``.
    ``eta_1`` = 0.25 / 1 / 2.0457 / 4 (:data:`EULER_END_FACTOR`); THK rounds the
    fixed-supported factor to 2 (eta_2 = 10), which makes its catalogue value 2.3 %
    lower than this one. The catalogue form is :func:`catalogue_buckling_load`.

    References
    ----------
    .. [2] THK General Catalog 514E p. A15-30, eq. (5).
    """
    _check_mounting(mounting)
    d = check_positive(root_diameter_m, "root_diameter_m")
    la = check_positive(span_m, "span_m")
    e = check_positive(youngs_modulus_pa, "youngs_modulus_pa")
    sf = check_fraction(safety_factor, "safety_factor", hint="THK uses 0.5")
    inertia = math.pi * d**4 / 64.0
    return sf * EULER_END_FACTOR[mounting] * math.pi**2 * e * inertia / la**2


def yield_axial_load(root_diameter_m: float,
                     allowable_stress_pa: float = THK_ALLOWABLE_STRESS_PA) -> float:
    """Permissible tensile/compressive load of the shaft, ``P2 = sigma pi d1^2 / 4``.

    Parameters
    ----------
    root_diameter_m : float
        Thread root diameter. [m]
    allowable_stress_pa : float
        Allowable stress, THK 147 MPa. [Pa]

    Returns
    -------
    float
        [N] (THK: ``116 d1^2`` with d1 in mm).

    References
    ----------
    .. [2] THK General Catalog 514E p. A15-30.
    """
    d = check_positive(root_diameter_m, "root_diameter_m")
    sigma = check_positive(allowable_stress_pa, "allowable_stress_pa")
    return sigma * math.pi * d**2 / 4.0


def permissible_axial_load(
    root_diameter_m: float,
    span_m: float,
    mounting: str,
    buckling_safety_factor: float = 0.5,
    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA,
    allowable_stress_pa: float = THK_ALLOWABLE_STRESS_PA,
) -> float:
    """Permissible axial load: the smaller of buckling and yield, ``min(P1, P2)``. [N]

    Parameters
    ----------
    root_diameter_m : float
        Thread root diameter ``d1``. [m]
    span_m : float
        THK ``la``, as :func:`buckling_load`. [m]
    mounting : str
        One of :data:`MOUNTINGS`.
    buckling_safety_factor : float
        The buckling load's safety factor ``f_b`` (THK 0.5). [1]
    youngs_modulus_pa : float
        [Pa]
    allowable_stress_pa : float
        The shaft's allowable tensile/compressive stress ``sigma`` (THK 147 MPa). [Pa]

    Notes
    -----
    ``P = min(P1, P2)`` with ``P1 = f_b eta_1 pi^2 E I / la^2`` (:func:`buckling_load`)
    and ``P2 = sigma pi d1^2 / 4`` (:func:`yield_axial_load`).

    References
    ----------
    .. [2] THK General Catalog 514E p. A15-30, eq. (5) and the permissible
       tensile/compressive load.
    """
    return min(
        buckling_load(root_diameter_m, span_m, mounting, buckling_safety_factor,
                      youngs_modulus_pa),
        yield_axial_load(root_diameter_m, allowable_stress_pa),
    )


def series_stiffness(*stiffnesses) -> np.ndarray:
    """Springs in series: ``K = (sum 1 / K_i)^-1`` (thesis eq. 3.1).

    Parameters
    ----------
    *stiffnesses : array_like
        Stiffnesses, broadcast together; ``inf`` means rigid (no contribution).
        [N/m] or [N m/rad]

    Returns
    -------
    ndarray
        Combined stiffness, same unit.

    Notes
    -----
    Thesis eq. 3.1, ``K_SC = (1/K_S + 1/K_C)^-1``, generalised to THK's
    ``1/K = 1/K_S + 1/K_N + 1/K_B + 1/K_H`` (THK, "Studying the Rigidity").

    References
    ----------
    .. [1] Cloutier 2014, eq. 3.1.
    """
    if not stiffnesses:
        raise ParameterError("series_stiffness needs at least one stiffness")
    arrays = np.broadcast_arrays(*[
        check_positive_array(k, "stiffnesses", allow_inf=True,
                             hint="leave a rigid element out or pass inf")
        for k in stiffnesses])
    with np.errstate(divide="ignore"):
        compliance = sum(1.0 / k for k in arrays)
        return 1.0 / compliance


def screw_axial_stiffness(
    nut_position_m,
    length_m: float,
    mounting: str,
    diameter_m: float,
    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA,
) -> np.ndarray:
    """Axial stiffness of the screw shaft between its thrust support(s) and the nut.

    Parameters
    ----------
    nut_position_m : array_like
        Nut (load point) position ``x`` from the motor-end support, 0 <= x <= L. [m]
    length_m : float
        Span between the supports ``L``. [m]
    mounting : str
        One of :data:`MOUNTINGS`.
    diameter_m : float
        Diameter for the area ``A = pi d^2 / 4``; THK uses the root diameter. [m]
    youngs_modulus_pa : float
        [Pa]

    Returns
    -------
    ndarray
        ``K_S(x)``; ``inf`` where the nut sits on a thrust support. [N/m]

    Notes
    -----
    * Thrust taken at the motor end only (fixed-free, fixed-supported; and
      supported-supported, whose motor-end bearing is assumed to take the thrust):
      ``K_S = E A / x``; minimum ``E A / L`` with the nut at the far end.
    * Fixed-fixed (both ends take thrust): the two segments act in parallel,
      ``K_S = E A / x + E A / (L - x) = E A L / (x (L - x))``; minimum ``4 E A / L``
      at mid-span.

    References
    ----------
    .. [2] THK "Axial rigidity of the screw shaft"; ME EN 7960 notes (Univ. of Utah).
    """
    _check_mounting(mounting)
    x = check_nut_position(nut_position_m, length_m)
    length = float(length_m)
    d = check_positive(diameter_m, "diameter_m")
    ea = check_positive(youngs_modulus_pa, "youngs_modulus_pa") * math.pi * d**2 / 4.0
    with np.errstate(divide="ignore"):
        if mounting == "fixed-fixed":
            return ea / x + ea / (length - x)
        return ea / x


def axial_stiffness(
    nut_position_m,
    length_m: float,
    mounting: str,
    diameter_m: float,
    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA,
    nut_stiffness_n_per_m: float = math.inf,
    bearing_stiffness_n_per_m: float = math.inf,
    coupling_stiffness_n_per_m: float = math.inf,
) -> np.ndarray:
    """Axial stiffness at the nut: screw, support bearing(s), nut and coupling in series.

    Parameters
    ----------
    nut_position_m, length_m, mounting, diameter_m, youngs_modulus_pa
        As :func:`screw_axial_stiffness`.
    nut_stiffness_n_per_m : float
        Ball-nut axial stiffness ``K_N`` (catalogue, at the preload in use). [N/m]
    bearing_stiffness_n_per_m : float
        Axial stiffness of each thrust support bearing ``K_B``. [N/m]
    coupling_stiffness_n_per_m : float
        Axial stiffness of any further element in the thrust path (the coupling when
        the motor bearings take the thrust, THK's mounting section ``K_H``); ``inf``
        when it is not in the path. [N/m]

    Returns
    -------
    ndarray
        ``K(x)``. [N/m]

    Notes
    -----
    Thesis eq. 3.1 / THK: ``1/K = 1/K_S + 1/K_B + 1/K_N + 1/K_H``. For fixed-fixed the
    bearing at each end is in series with its own segment and the two branches act in
    parallel: ``K = [(x/EA + 1/K_B)^-1 + ((L-x)/EA + 1/K_B)^-1]`` in series with
    ``K_N`` and ``K_H``. Limits: ``K(0) = (1/K_B + 1/K_N + 1/K_H)^-1`` for one thrust
    end; ``K(L/2) = (4EA/L)`` in series with ``K_N, K_H`` for fixed-fixed and rigid
    bearings.

    References
    ----------
    .. [1] Cloutier 2014, eq. 3.1.
    .. [2] THK "Studying the Rigidity"; WY catalogue p. 53.
    """
    return _chain(nut_position_m, length_m, mounting, diameter_m, "diameter_m",
                  youngs_modulus_pa, nut_stiffness_n_per_m, bearing_stiffness_n_per_m,
                  coupling_stiffness_n_per_m, 0.0)[0]


def _chain(nut_position_m, length_m, mounting, diameter_m, diameter_name, youngs_modulus_pa,
           nut_stiffness_n_per_m, bearing_stiffness_n_per_m, coupling_stiffness_n_per_m,
           mass_per_length):
    """:func:`axial_chain` over an array of nut positions, from the public arguments
    (``diameter_m`` that of ``E A``, named ``diameter_name`` in messages)."""
    _check_mounting(mounting)
    x = check_nut_position(nut_position_m, length_m)
    d = check_positive(diameter_m, diameter_name)
    ea = check_positive(youngs_modulus_pa, "youngs_modulus_pa") * math.pi * d**2 / 4.0
    k_nut = float(series_stiffness(
        check_positive(nut_stiffness_n_per_m, "nut_stiffness_n_per_m", allow_inf=True),
        check_positive(coupling_stiffness_n_per_m, "coupling_stiffness_n_per_m",
                       allow_inf=True)))
    k_bearing = float(series_stiffness(check_positive(
        bearing_stiffness_n_per_m, "bearing_stiffness_n_per_m", allow_inf=True)))
    out = [axial_chain(float(xi), float(length_m), mounting == "fixed-fixed", ea, k_nut,
                       k_bearing, mass_per_length) for xi in np.ravel(x)]
    k = np.array([o[0] for o in out]).reshape(np.shape(x))
    m = np.array([o[1] for o in out]).reshape(np.shape(x))
    return k, m


def axial_moving_mass(
    nut_position_m,
    length_m: float,
    mounting: str,
    carriage_mass_kg: float,
    diameter_m: float,
    density_kg_m3: float = STEEL_DENSITY_KG_M3,
    *,
    stiffness_diameter_m: float | None = None,
    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA,
    nut_stiffness_n_per_m: float = math.inf,
    bearing_stiffness_n_per_m: float = math.inf,
    coupling_stiffness_n_per_m: float = math.inf,
) -> np.ndarray:
    """Effective mass of the axial mode: carriage plus the screw's share. [kg]

    Parameters
    ----------
    nut_position_m, length_m, mounting
        As :func:`screw_axial_stiffness`.
    carriage_mass_kg : float
        Carriage + nut + payload. [kg]
    diameter_m : float
        Diameter for the screw's mass (the nominal diameter is closer to the real
        mass of a threaded shaft than the root diameter). [m]
    density_kg_m3 : float
        [kg/m^3]
    stiffness_diameter_m : float, optional
        Diameter of the shaft's axial rigidity ``E A`` (the root diameter; default
        ``diameter_m``). [m]
    youngs_modulus_pa : float
        [Pa]
    nut_stiffness_n_per_m, bearing_stiffness_n_per_m, coupling_stiffness_n_per_m : float
        As :func:`axial_stiffness`; they set how much of the carriage's elastic motion
        the shaft shares (default rigid). [N/m]

    Returns
    -------
    ndarray
        ``M(x)``. [kg]

    Notes
    -----
    Rayleigh's method with the static deflection shape under a force at the nut
    (:func:`vibelab.mechanics.screw.axial_chain`, the formula the simulator uses): each
    shaft segment moves linearly between its ends' displacements, a segment beyond the
    nut that no thrust support holds moves with the nut point. With a rigid nut and
    bearings, one thrust end gives ``M = M_c + m' (x / 3 + (L - x))`` and fixed-fixed
    ``M = M_c + m' L / 3`` (``m' = rho pi d^2 / 4``); for a rod of mass ratio 0.5 to the
    tip mass this is within 0.3 % of the exact rod solution. A compliant nut carries
    less of the shaft along (the thesis rig at mid-span: 1.1 kg instead of 2.0 kg);
    compliant bearings move it bodily.

    References
    ----------
    .. [4] S. S. Rao, *Mechanical Vibrations*, sec. 2.8 (Rayleigh's energy method,
       effect of the spring's mass).
    """
    mc = check_positive(carriage_mass_kg, "carriage_mass_kg")
    d = check_positive(diameter_m, "diameter_m")
    rho = check_positive(density_kg_m3, "density_kg_m3")
    m_per_length = rho * math.pi * d**2 / 4.0
    ds, ds_name = ((diameter_m, "diameter_m") if stiffness_diameter_m is None
                   else (stiffness_diameter_m, "stiffness_diameter_m"))
    return mc + _chain(nut_position_m, length_m, mounting, ds, ds_name, youngs_modulus_pa,
                       nut_stiffness_n_per_m, bearing_stiffness_n_per_m,
                       coupling_stiffness_n_per_m, m_per_length)[1]


def axial_frequency(stiffness_n_per_m, mass_kg) -> np.ndarray:
    """Single-DOF axial natural frequency ``f = sqrt(K / M) / (2 pi)`` (thesis eq. 2.1).

    Parameters
    ----------
    stiffness_n_per_m : array_like
        Axial stiffness ``K`` (:func:`axial_stiffness`). [N/m]
    mass_kg : array_like
        Effective moving mass ``M`` (:func:`axial_moving_mass`). [kg]

    Returns
    -------
    ndarray
        [Hz]

    Notes
    -----
    Thesis eq. 2.1, ``omega_n = sqrt(K / M)``, divided by ``2 pi``. The screw is held
    in rotation here; the coupled axial-torsional modes are in
    :func:`torsional_frequencies`.

    References
    ----------
    .. [1] Cloutier 2014, eq. 2.1.
    """
    k = check_positive_array(stiffness_n_per_m, "stiffness_n_per_m", allow_inf=True)
    m = check_positive_array(mass_kg, "mass_kg")
    return np.sqrt(k / m) / (2.0 * math.pi)


def axial_frequencies(
    nut_position_m,
    length_m: float,
    mounting: str,
    diameter_m: float,
    carriage_mass_kg: float,
    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA,
    density_kg_m3: float = STEEL_DENSITY_KG_M3,
    nut_stiffness_n_per_m: float = math.inf,
    bearing_stiffness_n_per_m: float = math.inf,
    coupling_stiffness_n_per_m: float = math.inf,
    mass_diameter_m: float | None = None,
) -> np.ndarray:
    """Axial natural frequency of the carriage against nut position (thesis eq. 2.1).

    Parameters
    ----------
    nut_position_m : float or array_like
        Nut position(s) from the motor-end support. [m]
    length_m : float
        Span between the supports. [m]
    mounting : str
        One of :data:`MOUNTINGS`.
    diameter_m : float
        The diameter of the shaft's axial rigidity ``E A`` (the thread root). [m]
    carriage_mass_kg : float
        Carriage + nut + payload. [kg]
    youngs_modulus_pa, density_kg_m3 : float
        [Pa], [kg/m^3].
    nut_stiffness_n_per_m, bearing_stiffness_n_per_m, coupling_stiffness_n_per_m : float
        The nut's, each thrust bearing's and a further element's axial stiffness, as
        :func:`axial_stiffness` (``inf``: rigid). [N/m]
    mass_diameter_m : float, optional
        The diameter of the shaft's mass (the nominal one); ``diameter_m`` when None. [m]

    Returns
    -------
    ndarray
        [Hz]; ``inf`` where the nut sits on a thrust support and nothing else yields.

    Notes
    -----
    ``f(x) = sqrt(K(x) / M(x)) / (2 pi)`` with ``K`` of :func:`axial_stiffness` and
    ``M`` of :func:`axial_moving_mass` (the carriage plus the screw's Rayleigh share).

    References
    ----------
    .. [1] Cloutier 2014, eqs. 2.1 and 3.1.
    """
    k = axial_stiffness(nut_position_m, length_m, mounting, diameter_m, youngs_modulus_pa,
                        nut_stiffness_n_per_m, bearing_stiffness_n_per_m,
                        coupling_stiffness_n_per_m)
    m = axial_moving_mass(nut_position_m, length_m, mounting, carriage_mass_kg,
                          diameter_m if mass_diameter_m is None else mass_diameter_m,
                          density_kg_m3, stiffness_diameter_m=diameter_m,
                          youngs_modulus_pa=youngs_modulus_pa,
                          nut_stiffness_n_per_m=nut_stiffness_n_per_m,
                          bearing_stiffness_n_per_m=bearing_stiffness_n_per_m,
                          coupling_stiffness_n_per_m=coupling_stiffness_n_per_m)
    return np.sqrt(k / m) / (2.0 * math.pi)


def screw_inertia(diameter_m: float, length_m: float,
                  density_kg_m3: float = STEEL_DENSITY_KG_M3) -> float:
    """Polar mass moment of inertia of a solid shaft, ``rho pi d^4 L / 32``. [kg m^2]

    Parameters
    ----------
    diameter_m : float
        [m]
    length_m : float
        [m]
    density_kg_m3 : float
        [kg/m^3]

    Notes
    -----
    A solid cylinder of mass ``m = rho pi d^2 L / 4`` has ``J = m d^2 / 8`` about its
    axis; a Ø20 x 1.22 m steel shaft has 1.50e-4 kg m^2.
    """
    d = check_positive(diameter_m, "diameter_m")
    length = check_positive(length_m, "length_m")
    rho = check_positive(density_kg_m3, "density_kg_m3")
    return rho * math.pi * d**4 * length / 32.0


def kinematic_coupling(lead_m: float) -> float:
    """Carriage travel per screw radian, ``gamma = lead / (2 pi)``. [m/rad]

    Parameters
    ----------
    lead_m : float
        Screw lead: carriage travel per screw revolution. [m]

    Returns
    -------
    float
        ``gamma`` [m/rad]; a screw torque ``T`` pushes the nut with ``T / gamma``
        (lossless) and a carriage mass ``M`` is seen at the screw as ``M gamma^2``.

    References
    ----------
    .. [1] Cloutier 2014, eq. 3.5 (``gamma = L / 2 pi``, L the lead).
    """
    return check_positive(lead_m, "lead_m") / (2.0 * math.pi)


def reflected_inertia(mass_kg: float, lead_m: float) -> float:
    """Translating mass seen at the screw, ``M gamma^2`` with ``gamma = lead / 2 pi``.

    Parameters
    ----------
    mass_kg : float
        [kg]
    lead_m : float
        [m]

    Returns
    -------
    float
        [kg m^2]

    References
    ----------
    .. [1] Cloutier 2014, eq. 3.5 (``gamma = L / 2 pi``, L the lead).
    """
    return check_positive(mass_kg, "mass_kg") * kinematic_coupling(lead_m)**2


def shaft_polar_moment(diameter_m: float) -> float:
    """Polar second moment of area of a solid round shaft ``pi d^4 / 32``. [m^4]

    Parameters
    ----------
    diameter_m : float
        Shaft diameter (the thread root for a screw's torsional stiffness). [m]

    Notes
    -----
    ``J_p = pi d^4 / 32``, the ``J`` of thesis eq. 3.2 (``K_T = G J / L``).

    References
    ----------
    .. [1] Cloutier 2014, eq. 3.2.
    """
    return math.pi * check_positive(diameter_m, "diameter_m")**4 / 32.0


def screw_mass(diameter_m: float, length_m: float, density_kg_m3: float) -> float:
    """Mass of a solid screw ``rho pi d^2 L / 4``. [kg]

    Parameters
    ----------
    diameter_m : float
        Diameter (the nominal one is nearer a threaded shaft's mass). [m]
    length_m : float
        Length. [m]
    density_kg_m3 : float
        Density. [kg/m^3]
    """
    d = check_positive(diameter_m, "diameter_m")
    length = check_positive(length_m, "length_m")
    return check_positive(density_kg_m3, "density_kg_m3") * math.pi * d**2 / 4.0 * length


def screw_torsional_stiffness(twist_length_m, root_diameter_m: float,
                              shear_modulus_pa: float):
    """Torsional stiffness of the screw between coupling and nut ``G J_p / x``. [N m/rad]

    Parameters
    ----------
    twist_length_m : array_like
        Length that twists: coupling to nut (carriage position); ``0`` (the nut at the
        coupling) gives ``inf``, nothing twists. [m]
    root_diameter_m : float
        Thread root diameter (THK practice for stiffness). [m]
    shear_modulus_pa : float
        Shear modulus ``G``. [Pa]

    Notes
    -----
    Thesis eq. 3.2 ``K_T = n G J / L`` with ``n = 1`` (one twisted span).
    """
    x = check_positive_array(twist_length_m, "twist_length_m", allow_zero=True)
    g = check_positive(shear_modulus_pa, "shear_modulus_pa")
    with np.errstate(divide="ignore"):  # no twisting length: rigid (inf)
        return g * shaft_polar_moment(root_diameter_m) / x


def lateral_modal_mass(diameter_m: float, length_m: float, density_kg_m3: float) -> float:
    """Modal mass of the first bending mode, normalised to its largest deflection. [kg]

    Parameters
    ----------
    diameter_m : float
        Shaft diameter. [m]
    length_m : float
        Span between the supports. [m]
    density_kg_m3 : float
        Density. [kg/m^3]

    Notes
    -----
    ``m_q = rho A L / 2``: exact for the pinned-pinned sine mode
    (``int sin^2 = L/2``); within about 10 % for the other mountings' first modes
    (their mode shapes have ``int phi^2 / max phi^2`` between 0.25 L and 0.5 L), which
    only scales the force passed to the support.

    References
    ----------
    .. [3] S. S. Rao, *Mechanical Vibrations*, ch. 8 (the modes of a pinned-pinned
       beam, ``phi = sin(pi x / L)``).
    """
    return 0.5 * screw_mass(diameter_m, length_m, density_kg_m3)
