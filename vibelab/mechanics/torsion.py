"""Torsional modes of the drive line: rotor, coupling, screw and reflected carriage, in SI.

The stepper's electromagnetic stiffness ties the rotor to ground; the screw is
discretised into shaft elements; the carriage's mass is reflected through the lead.

References
----------
.. [1] S. S. Rao, *Mechanical Vibrations*, ch. 6 (multi-degree-of-freedom systems) and
   ch. 8 (torsional vibration of shafts).
.. [2] J. Cloutier, MSc thesis, University of Guelph, 2014, eq. 3.1, 3.5.
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import (
    check_count,
    check_nut_position,
    check_positive,
    check_positive_array,
)
from ..errors import ParameterError
from .materials import STEEL_DENSITY_KG_M3, STEEL_SHEAR_MODULUS_PA
from .screw import kinematic_coupling

__all__ = ["chain_frequencies", "torsional_frequencies"]

def chain_frequencies(inertias, stiffnesses, ground_stiffness: float = 0.0) -> np.ndarray:
    """Natural frequencies of a chain of inertias joined by springs.

    Parameters
    ----------
    inertias : sequence of float
        ``J_1 .. J_n`` (or masses). [kg m^2]
    stiffnesses : sequence of float
        ``k_1 .. k_{n-1}``, spring ``k_i`` between ``J_i`` and ``J_{i+1}``; ``inf``
        joins the two rigidly (they are merged). [N m/rad]
    ground_stiffness : float
        Spring from ``J_1`` to ground (the stepper's ``k_m``); 0 leaves the chain free,
        and its first frequency is then 0. [N m/rad]

    Returns
    -------
    ndarray
        Ascending natural frequencies, one per remaining degree of freedom. [Hz]

    Notes
    -----
    Solves ``K v = omega^2 J v`` (``scipy.linalg.eigh``) for the tridiagonal stiffness
    matrix ``K`` and diagonal ``J``; for two inertias and no ground spring this is
    ``omega = sqrt(k (J1 + J2) / (J1 J2))`` [4]_.

    References
    ----------
    .. [4] S. S. Rao, *Mechanical Vibrations*, ch. 6 (multi-degree-of-freedom systems,
       the generalised eigenproblem).
    """
    from scipy.linalg import eigh

    j = [float(v) for v in np.atleast_1d(
        check_positive_array(inertias, "inertias", allow_zero=True))]
    k = [float(v) for v in np.atleast_1d(
        check_positive_array(stiffnesses, "stiffnesses", allow_inf=True))]
    if len(k) != len(j) - 1:
        raise ParameterError(
            f"{len(j)} inertias need {len(j) - 1} stiffnesses, got {len(k)}")
    kg = check_positive(ground_stiffness, "ground_stiffness", allow_zero=True)
    # merge rigid links
    merged_j, merged_k = [j[0]], []
    for ji, ki in zip(j[1:], k, strict=True):
        if math.isinf(ki):
            merged_j[-1] += ji
        else:
            merged_j.append(ji)
            merged_k.append(ki)
    if any(v <= 0 for v in merged_j):
        raise ParameterError(
            f"an inertia is zero after merging rigid links: {merged_j}",
            hint="a node without inertia must be joined to its neighbour by an inf spring",
        )
    n = len(merged_j)
    kmat = np.zeros((n, n))
    for i, ki in enumerate(merged_k):
        kmat[i, i] += ki
        kmat[i + 1, i + 1] += ki
        kmat[i, i + 1] -= ki
        kmat[i + 1, i] -= ki
    kmat[0, 0] += kg
    w2 = eigh(kmat, np.diag(merged_j), eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * math.pi)


def _network_frequencies(inertias, edges) -> np.ndarray:
    """Natural frequencies [Hz] of inertias joined by springs ``(i, j, k)``; ``j = -1``
    is ground. Solves ``K v = omega^2 J v`` with ``scipy.linalg.eigh``."""
    from scipy.linalg import eigh

    n = len(inertias)
    kmat = np.zeros((n, n))
    for i, j, k in edges:
        kmat[i, i] += k
        if j >= 0:
            kmat[j, j] += k
            kmat[i, j] -= k
            kmat[j, i] -= k
    w2 = eigh(kmat, np.diag(inertias), eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * math.pi)


def _add_shaft(inertias, edges, start, seg, n_el, gj, jp_mass) -> int:
    """Append ``n_el`` shaft elements from node ``start`` over ``seg`` metres (rigidity
    ``gj`` [N m^2], inertia per length ``jp_mass`` [kg m]); return the end node."""
    h = seg / n_el
    inertias[start] += jp_mass * h / 2.0
    node = start
    for i in range(n_el):
        inertias.append(jp_mass * h / (2.0 if i == n_el - 1 else 1.0))
        edges.append((node, len(inertias) - 1, gj / h))
        node = len(inertias) - 1
    return node


def torsional_frequencies(
    nut_position_m,
    length_m: float,
    diameter_m: float,
    lead_m: float,
    rotor_inertia_kg_m2: float,
    motor_stiffness_nm_per_rad: float,
    carriage_mass_kg: float,
    shear_modulus_pa: float = STEEL_SHEAR_MODULUS_PA,
    density_kg_m3: float = STEEL_DENSITY_KG_M3,
    coupling_stiffness_nm_per_rad: float = math.inf,
    coupling_inertia_kg_m2: float = 0.0,
    axial_stiffness_n_per_m=math.inf,
    inertia_diameter_m: float | None = None,
    n_modes: int = 3,
    n_elements: int = 16,
) -> np.ndarray:
    """Torsional (and coupled axial) modes of rotor + coupling + screw + carriage.

    Parameters
    ----------
    nut_position_m : array_like
        Nut position from the motor-end support. [m]
    length_m : float
        Screw length between the supports. [m]
    diameter_m : float
        Diameter for the torsional stiffness ``G J_p`` (root diameter). [m]
    lead_m : float
        Screw lead; ``gamma = lead / (2 pi)`` (thesis eq. 3.5). [m]
    rotor_inertia_kg_m2 : float
        Motor rotor inertia. [kg m^2]
    motor_stiffness_nm_per_rad : float
        Stepper electromagnetic stiffness ``k_m = N_r T_pk`` (:func:`motor_stiffness`)
        tying the rotor to ground; 0 for a free rotor. [N m/rad]
    carriage_mass_kg : float
        Carriage + nut + payload, reflected as ``M gamma^2``. [kg]
    shear_modulus_pa, density_kg_m3 : float
        [Pa], [kg/m^3]
    coupling_stiffness_nm_per_rad : float
        Coupling torsional stiffness; ``inf`` (default) for a rigid coupling. [N m/rad]
    coupling_inertia_kg_m2 : float
        Coupling inertia, split between its two hubs. [kg m^2]
    axial_stiffness_n_per_m : array_like
        Axial stiffness at the nut (:func:`axial_stiffness`), scalar or one per
        position; reflected as ``K gamma^2``. ``inf`` ties the carriage rigidly to the
        screw. [N/m]
    inertia_diameter_m : float, optional
        Diameter for the screw's inertia (default ``diameter_m``; the nominal diameter
        is closer to the real inertia of a threaded shaft). [m]
    n_modes : int
        Modes returned per position (the lowest ones). [1]
    n_elements : int
        Shaft elements on each side of the nut (the shaft is a distributed inertia;
        16 elements put the rotor mode and the first elastic mode within 0.2 % of the
        continuous shaft, the next within 0.5 %). [1]

    Returns
    -------
    ndarray, shape (n_positions, n_modes)
        Ascending natural frequencies at each nut position. [Hz] Mode 1 is the drive
        line swinging on ``k_m`` (0 with ``k_m = 0``), the next ones are elastic.

    Notes
    -----
    Lumped model of the drive line, solved as ``K v = omega^2 J v``::

        ground --k_m-- [J_r + J_c/2] --K_c-- [J_c/2] --shaft 0..x-- [nut]
                                             [nut] --shaft x..L-- (free end)
                                             [nut] --K_ax gamma^2-- [M gamma^2]

    Each shaft part (coupling to nut, nut to the free far end: a radial support does
    not restrain twist) is ``n_elements`` springs ``G J_p / h`` (``J_p = pi d^4 / 32``)
    with the element inertia ``rho J_p h`` shared by its two nodes; lumped elements
    converge from below as ``h^2``. A single spring with half the segment's inertia at
    each end and the part beyond the nut taken as rigid (this function before
    2026-12) put the first elastic mode of the thesis bench 20 % low with the nut at
    the far end and 2.5 times too high near the motor, where the free part beyond
    the nut rings on its own (``sqrt(G / rho) / (4 (L - x))``). Carriage translation
    ``u = gamma theta`` gives the reflected inertia ``M gamma^2`` and the axial spring
    ``K gamma^2`` (kinetic and strain energy are the same in both coordinates), so the
    model contains the axial-torsional coupling ``1/K_eq = 1/K_ax + gamma^2/K_theta`` of
    Vicente et al. [6]_. The thesis (eq. 3.2, ``K_T = n G J / L``) gives the shaft
    stiffness and eq. 3.1 the series with the coupling; it does not build the chain.

    The lowest mode is the rotor and drive line swinging on ``k_m`` (close to
    :func:`motor_natural_frequency` with the whole inertia); the next ones are the
    elastic twist of the shaft and the carriage's axial mode.

    References
    ----------
    .. [1] Cloutier 2014, eqs. 3.1, 3.2, 3.5.
    .. [4] S. S. Rao, *Mechanical Vibrations*, ch. 8 (torsional vibration of shafts:
       clamped-free ``f_1 = sqrt(G / rho) / (4 L)``).
    .. [6] A. Vicente et al., "Modeling and vibration mode analysis of a ball screw
       drive", Int. J. Adv. Manuf. Technol., 2012.
    """
    x = np.atleast_1d(check_nut_position(nut_position_m, length_m))
    length = float(length_m)
    d = check_positive(diameter_m, "diameter_m")
    dm = d if inertia_diameter_m is None else check_positive(
        inertia_diameter_m, "inertia_diameter_m")
    gamma = kinematic_coupling(lead_m)
    jr = check_positive(rotor_inertia_kg_m2, "rotor_inertia_kg_m2")
    km = check_positive(motor_stiffness_nm_per_rad, "motor_stiffness_nm_per_rad",
                        allow_zero=True)
    mc = check_positive(carriage_mass_kg, "carriage_mass_kg")
    g = check_positive(shear_modulus_pa, "shear_modulus_pa")
    rho = check_positive(density_kg_m3, "density_kg_m3")
    kc = check_positive(coupling_stiffness_nm_per_rad, "coupling_stiffness_nm_per_rad",
                        allow_inf=True)
    jc = check_positive(coupling_inertia_kg_m2, "coupling_inertia_kg_m2", allow_zero=True)
    kax = np.broadcast_to(check_positive_array(
        axial_stiffness_n_per_m, "axial_stiffness_n_per_m", allow_inf=True), x.shape)
    n_modes = check_count(n_modes, "n_modes")
    n_el = check_count(n_elements, "n_elements")
    gj = g * math.pi * d**4 / 32.0  # torsional rigidity [N m^2]
    jp_mass = rho * math.pi * dm**4 / 32.0  # inertia per unit length [kg m]
    out = np.empty((x.size, n_modes))
    for row, (xi, ki) in enumerate(zip(x, kax, strict=True)):
        inertias = [jr + jc / 2.0]
        edges = [(0, -1, km)] if km > 0 else []
        if math.isinf(kc):
            inertias[0] += jc / 2.0
        else:
            inertias.append(jc / 2.0)
            edges.append((0, 1, kc))
        drive = len(inertias) - 1  # the screw's drive end


        nut = _add_shaft(inertias, edges, drive, xi, n_el, gj, jp_mass) if xi > 0 else drive
        if length - xi > 0:
            _add_shaft(inertias, edges, nut, length - xi, n_el, gj, jp_mass)
        if math.isinf(ki):
            inertias[nut] += mc * gamma**2
        else:
            inertias.append(mc * gamma**2)
            edges.append((nut, len(inertias) - 1, ki * gamma**2))
        f = _network_frequencies(inertias, edges)
        if f.size < n_modes:
            raise ParameterError(
                f"n_modes = {n_modes} is more than the model's {f.size} degrees of freedom",
                hint="ask for fewer modes or more n_elements",
            )
        out[row] = f[:n_modes]
    return out
