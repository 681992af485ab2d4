"""Rolling bearings: the friction of the simulated rotor's drag, and the defect frequencies.

:func:`defect_frequencies` gives the lines a damaged bearing strikes (BPFO, BPFI, BSF,
FTF) from its geometry, the frequencies an envelope spectrum is searched for.

The SKF model of the frictional moment splits it into a rolling part, which grows with
speed and lubricant viscosity, and load-dependent sliding and seal parts. For a lightly
loaded deep-groove ball bearing with non-contact shields (``-2Z``) the rolling part
dominates at speed; the load part is estimated with SKF's simplified constant
coefficient of friction. The simulator's friction law is ``B w + T_c sgn(w)``, so the
speed-dependent moment (``~ w^0.6``) is represented by its least-squares line over the
speed range of interest (:func:`linear_friction_fit`).

References
----------
.. [1] SKF, *Rolling bearings* (general catalogue, PUB BU/P1 17000/1 EN, 2018),
   "Friction": the SKF model, ``M_rr = G_rr (nu n)^0.6`` with, for deep groove ball
   bearings, ``G_rr = R_1 d_m^1.96 (F_r + R_2 / sin(alpha_F) F_a)^0.54`` and
   ``alpha_F = 24.6 (F_a / C_0)^0.24`` deg; and the estimate ``M = 0.5 mu P d`` with
   ``mu = 0.0015`` for deep groove ball bearings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import check_count, check_positive, check_range
from ..errors import ParameterError
from ..units import RAD_S_PER_RPM

__all__ = [
    "SKF_MU_DEEP_GROOVE",
    "rolling_frictional_moment",
    "load_frictional_moment",
    "linear_friction_fit",
    "DefectFrequencies",
    "defect_frequencies",
]

#: SKF's constant coefficient of friction for deep groove ball bearings (M = 0.5 mu P d).
SKF_MU_DEEP_GROOVE = 0.0015

_SI = "bearing values are SI"


def rolling_frictional_moment(speed_rad_s, mean_diameter_m: float, radial_load_n: float,
                              axial_load_n: float, static_load_rating_n: float,
                              viscosity_mm2_s: float, r1: float = 4.4e-7,
                              r2: float = 1.7):
    """Rolling frictional moment of a deep groove ball bearing (SKF model). [N m]

    Parameters
    ----------
    speed_rad_s : array_like
        Shaft speed (its magnitude is used). [rad/s]
    mean_diameter_m : float
        ``d_m = (d + D) / 2``. [m]
    radial_load_n, axial_load_n : float
        ``F_r`` and ``F_a`` (preload included). [N]
    static_load_rating_n : float
        ``C_0``. [N]
    viscosity_mm2_s : float
        Kinematic viscosity of the (grease base) oil at the operating temperature. The
        catalogue's unit; non-SI on purpose. [mm^2/s]
    r1, r2 : float
        Geometry constants of the bearing series (SKF's tables: ``R_1`` about 4.4e-7,
        ``R_2 = 1.7`` for the deep groove series). [1]

    Returns
    -------
    ndarray
        ``M_rr`` [N m].

    Notes
    -----
    ``M_rr = G_rr (nu n)^0.6`` [N mm] with ``n`` in r/min, ``d_m`` in mm and loads in N,
    ``G_rr = R_1 d_m^1.96 (F_r + R_2 / sin(alpha_F) F_a)^0.54``,
    ``alpha_F = 24.6 (F_a / C_0)^0.24`` deg (the catalogue's form; without an axial
    load, ``G_rr = R_1 d_m^1.96 F_r^0.54``). The inlet-shear and starvation factors are
    taken as 1 (low speed, grease).

    References
    ----------
    SKF, *Rolling bearings*, 2018, "Friction", the SKF model.
    """
    dm = check_positive(mean_diameter_m, "mean_diameter_m", hint=_SI) * 1e3
    fr = check_positive(radial_load_n, "radial_load_n", allow_zero=True, hint=_SI)
    fa = check_positive(axial_load_n, "axial_load_n", allow_zero=True, hint=_SI)
    c0 = check_positive(static_load_rating_n, "static_load_rating_n", hint=_SI)
    nu = check_positive(viscosity_mm2_s, "viscosity_mm2_s", hint=_SI)
    if fa > 0:
        alpha = math.radians(24.6 * (fa / c0) ** 0.24)
        load = fr + r2 / math.sin(alpha) * fa
    else:
        load = fr
    if load <= 0:
        raise ParameterError("a bearing needs a radial or axial load",
                             hint="give the rotor weight share and the preload")
    g_rr = r1 * dm**1.96 * load**0.54
    n_rpm = np.abs(np.asarray(speed_rad_s, dtype=float)) / RAD_S_PER_RPM
    return 1e-3 * g_rr * (nu * n_rpm) ** 0.6


def load_frictional_moment(equivalent_load_n: float, bore_m: float,
                           mu: float = SKF_MU_DEEP_GROOVE) -> float:
    """SKF's simplified load-dependent frictional moment ``0.5 mu P d``. [N m]

    Parameters
    ----------
    equivalent_load_n : float
        Equivalent dynamic load ``P``. [N]
    bore_m : float
        Bore diameter ``d``. [m]
    mu : float
        Constant coefficient of friction (0.0015: deep groove ball bearings). [1]
    """
    load = check_positive(equivalent_load_n, "equivalent_load_n", allow_zero=True, hint=_SI)
    return 0.5 * check_positive(mu, "mu", hint=_SI) * load * check_positive(bore_m, "bore_m",
                                                                           hint=_SI)


def linear_friction_fit(moment_fn, speed_lo_rad_s: float, speed_hi_rad_s: float,
                        n: int = 91) -> tuple[float, float]:
    """Least-squares line ``T_c + B w`` through a friction moment over a speed range.

    Parameters
    ----------
    moment_fn : callable
        ``moment_fn(w)`` [N m] for an array of speeds [rad/s].
    speed_lo_rad_s, speed_hi_rad_s : float
        Range fitted (``0 < lo < hi``). [rad/s]
    n : int
        Points, evenly spaced. [1]

    Returns
    -------
    coulomb_nm, viscous_nm_s_per_rad : float
        ``T_c`` [N m] and ``B`` [N m s/rad].
    """
    lo = check_positive(speed_lo_rad_s, "speed_lo_rad_s", hint=_SI)
    hi = check_positive(speed_hi_rad_s, "speed_hi_rad_s", hint=_SI)
    if not hi > lo:
        raise ParameterError(f"speed_hi_rad_s ({hi}) must exceed speed_lo_rad_s ({lo})")
    w = np.linspace(lo, hi, n)
    b, tc = np.polyfit(w, np.asarray(moment_fn(w), dtype=float), 1)
    return float(tc), float(b)


@dataclass(frozen=True)
class DefectFrequencies:
    """The characteristic defect frequencies of a rolling bearing at one shaft speed.

    Attributes
    ----------
    shaft_hz : float
        Shaft (inner race) rotation frequency. [Hz]
    bpfo_hz, bpfi_hz : float
        Ball pass frequencies of the outer and inner race: a defect on the race is
        struck this often. [Hz]
    bsf_hz : float
        Ball spin frequency (a ball defect strikes one race at this rate, both at
        twice it). [Hz]
    ftf_hz : float
        Fundamental train (cage) frequency. [Hz]
    """

    shaft_hz: float
    bpfo_hz: float
    bpfi_hz: float
    bsf_hz: float
    ftf_hz: float

    def as_dict(self) -> dict:
        """``{"BPFO": Hz, "BPFI": Hz, "BSF": Hz, "FTF": Hz}``, the names bearing tables use.

        Returns
        -------
        dict of str to float
            The four defect frequencies. [Hz]
        """
        return {"BPFO": self.bpfo_hz, "BPFI": self.bpfi_hz, "BSF": self.bsf_hz,
                "FTF": self.ftf_hz}


def defect_frequencies(shaft_speed_rad_s: float, n_elements: int, element_diameter_m: float,
                       pitch_diameter_m: float, contact_angle_rad: float = 0.0
                       ) -> DefectFrequencies:
    """BPFO, BPFI, BSF and FTF of a rolling bearing from its geometry (outer race fixed).

    Parameters
    ----------
    shaft_speed_rad_s : float
        Shaft (inner race) speed; its sign is ignored. [rad/s]
    n_elements : int
        Number of rolling elements (balls). [1]
    element_diameter_m : float
        Ball diameter ``d``. [m]
    pitch_diameter_m : float
        Pitch (mean) diameter ``D``, larger than ``d``. [m]
    contact_angle_rad : float
        Contact angle ``phi``, in ``[0, pi / 2]``; 0 for a radial deep-groove bearing. [rad]

    Returns
    -------
    DefectFrequencies
        The four frequencies and the shaft frequency. [Hz]

    Raises
    ------
    ParameterError
        A count below 1, a diameter not positive, ``d >= D`` or an angle outside
        ``[0, pi / 2]``.

    Notes
    -----
    With the shaft frequency ``f_r = |w| / 2 pi`` and ``r = (d / D) cos(phi)``:

    ``FTF = f_r / 2 (1 - r)``, ``BPFO = n f_r / 2 (1 - r)``,
    ``BPFI = n f_r / 2 (1 + r)``, ``BSF = D / (2 d) f_r (1 - r^2)``,

    pure rolling without slip (real bearings slip by 1-2 %, so the measured lines sit a
    little off these). A 6205-2RS (9 balls, d = 7.94 mm, D = 39.04 mm, phi = 0) gives
    BPFI = 5.415, BPFO = 3.585, BSF = 2.357 and FTF = 0.398 x the shaft frequency, the
    Case Western Reserve University bearing data centre's table.

    References
    ----------
    .. [1] R. B. Randall and J. Antoni, "Rolling element bearing diagnostics -- a
       tutorial", Mechanical Systems and Signal Processing 25(2), 485-520, 2011, eq. (1)-(4).
    .. [2] Case Western Reserve University Bearing Data Center, "Bearing information"
       (6205-2RS JEM SKF: defect frequencies in multiples of running speed).
    """
    speed = check_range(shaft_speed_rad_s, "shaft_speed_rad_s", -math.inf, math.inf,
                        hint=_SI)
    n = check_count(n_elements, "n_elements", hint="the number of balls, e.g. 9 for a 6205")
    d = check_positive(element_diameter_m, "element_diameter_m", hint=_SI)
    big = check_positive(pitch_diameter_m, "pitch_diameter_m", hint=_SI)
    phi = check_range(contact_angle_rad, "contact_angle_rad", 0.0, math.pi / 2,
                      hint="0 for a radial deep-groove ball bearing")
    if not d < big:
        raise ParameterError(f"element_diameter_m {d:g} must be below pitch_diameter_m "
                             f"{big:g}", hint="the ball sits on the pitch circle: d < D")
    fr = abs(speed) / (2.0 * math.pi)
    r = d / big * math.cos(phi)
    return DefectFrequencies(fr, n * fr / 2 * (1 - r), n * fr / 2 * (1 + r),
                             big / (2 * d) * fr * (1 - r * r), fr / 2 * (1 - r))
