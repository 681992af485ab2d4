"""A small finite-element Euler-Bernoulli beam and rod, the independent check of mechanics.

Written for the tests only, from the textbook element matrices, sharing no code with
:mod:`vibelab.mechanics` (which uses closed forms and the roots of the frequency
equations).

* Beam: two-node Hermite-cubic elements, DOFs (w, theta) per node, consistent mass
  (Przemieniecki, *Theory of Matrix Structural Analysis*, 1968; Rao, *Mechanical
  Vibrations*, ch. 12). Boundary conditions by removing DOFs: "fixed" removes w and
  theta, "supported" removes w, "free" removes nothing. The error of the first modes
  falls as h^4; 40 elements give better than 1e-5 on modes 1-3.
* Rod: two-node linear elements (axial), consistent mass, with lumped masses and a
  fixed or free end, for the axial mode with the carriage as a lumped mass.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import eigh


def beam_matrices(n_elements: int, length: float, ei: float, rho_a: float):
    """Global stiffness and mass matrices of a uniform beam (2 DOFs per node)."""
    h = length / n_elements
    k = ei / h**3 * np.array([
        [12.0, 6 * h, -12.0, 6 * h],
        [6 * h, 4 * h * h, -6 * h, 2 * h * h],
        [-12.0, -6 * h, 12.0, -6 * h],
        [6 * h, 2 * h * h, -6 * h, 4 * h * h],
    ])
    m = rho_a * h / 420.0 * np.array([
        [156.0, 22 * h, 54.0, -13 * h],
        [22 * h, 4 * h * h, 13 * h, -3 * h * h],
        [54.0, 13 * h, 156.0, -22 * h],
        [-13 * h, -3 * h * h, -22 * h, 4 * h * h],
    ])
    n_dof = 2 * (n_elements + 1)
    kg = np.zeros((n_dof, n_dof))
    mg = np.zeros((n_dof, n_dof))
    for e in range(n_elements):
        idx = slice(2 * e, 2 * e + 4)
        kg[idx, idx] += k
        mg[idx, idx] += m
    return kg, mg


_REMOVED = {"fixed": (0, 1), "supported": (0,), "free": ()}


def beam_frequencies(diameter: float, length: float, mounting: str, youngs_modulus: float,
                     density: float, n_modes: int = 3, n_elements: int = 40) -> np.ndarray:
    """Bending natural frequencies [Hz] of a solid round beam by finite elements."""
    left, right = mounting.split("-")
    area = math.pi * diameter**2 / 4.0
    inertia = math.pi * diameter**4 / 64.0
    kg, mg = beam_matrices(n_elements, length, youngs_modulus * inertia, density * area)
    n_dof = kg.shape[0]
    removed = [i for i in _REMOVED[left]] + [n_dof - 2 + i for i in _REMOVED[right]]
    keep = np.setdiff1d(np.arange(n_dof), removed)
    w2 = eigh(kg[np.ix_(keep, keep)], mg[np.ix_(keep, keep)], eigvals_only=True)
    return np.sqrt(w2[:n_modes]) / (2.0 * math.pi)


def rod_frequencies(length: float, ea: float, rho_a: float, point_masses: dict,
                    fixed_ends=("left",), n_elements: int = 200, n_modes: int = 1):
    """Axial natural frequencies [Hz] of a uniform rod with lumped masses.

    ``point_masses`` maps a position along the rod [m] (snapped to the nearest node)
    to a mass [kg]; ``fixed_ends`` lists "left" and/or "right".
    """
    h = length / n_elements
    n = n_elements + 1
    kg = np.zeros((n, n))
    mg = np.zeros((n, n))
    ke = ea / h * np.array([[1.0, -1.0], [-1.0, 1.0]])
    me = rho_a * h / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
    for e in range(n_elements):
        kg[e:e + 2, e:e + 2] += ke
        mg[e:e + 2, e:e + 2] += me
    for pos, mass in point_masses.items():
        mg[int(round(pos / h)), int(round(pos / h))] += mass
    removed = ([0] if "left" in fixed_ends else []) + ([n - 1] if "right" in fixed_ends else [])
    keep = np.setdiff1d(np.arange(n), removed)
    w2 = eigh(kg[np.ix_(keep, keep)], mg[np.ix_(keep, keep)], eigvals_only=True)
    return np.sqrt(np.clip(w2[:n_modes], 0, None)) / (2.0 * math.pi)
