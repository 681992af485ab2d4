"""Manufacturers' limits of a ball screw: THK / MISUMI permissible speed, DN limit, buckling.

The catalogue formulas carry their safety factors inside their constants
(:data:`THK_LAMBDA2`, :data:`THK_ETA2`); the functions apply them once.

References
----------
.. [1] THK General Catalog, "Point of Selection: Permissible Rotational Speed",
   eq. (7), and "Buckling Load on the Screw Shaft", eq. (5) (catalogues 510E/513-1E/514E).
.. [2] MISUMI, "Selection of Ball Screws 2", Economy Series e-catalog 2025 p. 1676-1677.
"""

from __future__ import annotations

from .._validation import check_fraction, check_nut_position, check_positive
from ..errors import ParameterError
from ..units import RAD_S_PER_RPM  # the catalogues give speeds in rpm
from .beam import _check_mounting, critical_speeds
from .materials import STEEL_DENSITY_KG_M3, STEEL_YOUNGS_MODULUS_PA

__all__ = ["THK_LAMBDA2", "THK_ETA2", "THK_ALLOWABLE_STRESS_PA", "THK_PRECISION_DN",
           "thk_span", "catalogue_permissible_speed", "permissible_speed", "dn_limit_speed",
           "catalogue_buckling_load"]

#: THK's lambda_2 (eq. 7) per mounting. **The 0.8 safety factor is already inside.**
THK_LAMBDA2 = {
    "fixed-free": 3.4,
    "supported-supported": 9.7,
    "fixed-supported": 15.1,
    "fixed-fixed": 21.9,
}
#: THK's eta_2 (buckling, eq. 5, 514E; supported-supported from older editions). The
#: 0.5 safety factor is already inside.
THK_ETA2 = {
    "fixed-free": 1.3,
    "supported-supported": 5.0,
    "fixed-supported": 10.0,
    "fixed-fixed": 20.0,
}
#: Allowable tensile/compressive stress of the screw shaft (THK). [Pa]
THK_ALLOWABLE_STRESS_PA = 147e6
#: THK's DN constant for precision, standard-lead ball screws (N2 = 70000 / D). [mm rpm]
THK_PRECISION_DN = 70000.0


def catalogue_permissible_speed(root_diameter_m: float, span_m: float, mounting: str) -> float:
    """The THK / MISUMI catalogue permissible speed ``N1 = lambda_2 d1 / lb^2 10^7``.

    Parameters
    ----------
    root_diameter_m : float
        Thread root (minor) diameter ``d1``. [m]
    span_m : float
        Distance between the mounting surfaces ``lb`` (see Notes for fixed-fixed). [m]
    mounting : str
        One of :data:`MOUNTINGS`.

    Returns
    -------
    float
        Permissible speed set by the critical speed, 0.8 safety factor included. [rad/s]

    Notes
    -----
    THK eq. (7), in catalogue units (d1, lb in mm, N1 in min^-1):

    .. math:: N_1 = \\frac{60 \\lambda_1^2}{2 \\pi l_b^2}
              \\sqrt{\\frac{E 10^3 I}{\\gamma A}} \\cdot 0.8
              = \\lambda_2 \\frac{d_1}{l_b^2} 10^7

    with ``lambda_2`` = 3.4 / 9.7 / 15.1 / 21.9 (:data:`THK_LAMBDA2`). **lambda_2 already
    contains the 0.8 factor; do not multiply by 0.8 again** (Engineers Edge and others
    print the same numbers as "critical speed").
    The theoretical counterpart is :func:`permissible_speed` (exact roots, any E, rho);
    for THK's E and gamma the two agree to THK's rounding of ``lambda_2``: 0.1 %
    (fixed-supported, fixed-fixed) to 1.2 % (fixed-free, 3.4 for 3.44).

    Which span to pass (THK's rule for fixed-fixed screws, the nut as a support) is
    :func:`thk_span`; this function does not guess it.

    References
    ----------
    .. [2] THK General Catalog 513-1E p. A15-32, eq. (7).
    .. [3] MISUMI Economy Series e-catalog 2025 p. 1676 (worked example: F15 screw,
       fixed-supported, l = 790 mm, d = 12.5 mm -> 3024 min^-1).
    """
    _check_mounting(mounting)
    d_mm = check_positive(root_diameter_m, "root_diameter_m") * 1e3
    lb_mm = check_positive(span_m, "span_m") * 1e3
    return THK_LAMBDA2[mounting] * d_mm / lb_mm**2 * 1e7 * RAD_S_PER_RPM


def thk_span(length_m: float, mounting: str, nut_position_m: float | None = None,
             use: str = "speed") -> float:
    """The span THK's formulas take, from the bearing span and the nut position.

    Parameters
    ----------
    length_m : float
        Distance between the two supports (mounting surfaces). [m]
    mounting : str
        One of :data:`MOUNTINGS`.
    nut_position_m : float, optional
        Nut position from the motor-end support; None: not known (worst case). [m]
    use : {"speed", "buckling"}
        For :func:`permissible_speed` / :func:`catalogue_permissible_speed` or for
        :func:`buckling_load` / :func:`catalogue_buckling_load`.

    Returns
    -------
    float
        [m]

    Notes
    -----
    THK ("Method for Mounting the Ball Screw Shaft"): for a fixed-fixed screw the
    speed (and buckling) is worked out for both distances A and B from the nut to the
    supports and the smaller result taken, i.e. the span is ``max(x, L - x)``; the nut
    then counts as a support, which is only as good as the nut's stiffness, so with the
    nut position unknown the full ``L`` is used (the bearing-to-bearing span, always
    conservative). For buckling of a screw with one thrust end the span is from that
    support to the nut (the load point), ``x``. Otherwise ``L``.

    References
    ----------
    .. [2] THK General Catalog, "Method for Mounting the Ball Screw Shaft".
    """
    _check_mounting(mounting)
    length = check_positive(length_m, "length_m")
    if use not in ("speed", "buckling"):
        raise ParameterError(f"use must be 'speed' or 'buckling', got {use!r}")
    if nut_position_m is None:
        return length
    x = float(check_nut_position(
        check_positive(nut_position_m, "nut_position_m", allow_zero=True), length))
    if mounting == "fixed-fixed":
        return max(x, length - x)
    if use == "buckling" and mounting in ("fixed-free", "fixed-supported"):
        return x
    return length


def permissible_speed(
    root_diameter_m: float,
    span_m: float,
    mounting: str,
    safety_factor: float = 0.8,
    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA,
    density_kg_m3: float = STEEL_DENSITY_KG_M3,
) -> float:
    """Permissible speed from the first critical speed, the safety factor applied once.

    Parameters
    ----------
    root_diameter_m : float
        Thread root diameter. [m]
    span_m : float
        Span between the supports. [m]
    mounting : str
        One of :data:`MOUNTINGS`.
    safety_factor : float
        Fraction of the critical speed allowed, in (0, 1]; THK, MISUMI, Rexroth,
        Nook and HSK use 0.8. [1]
    youngs_modulus_pa, density_kg_m3 : float
        [Pa], [kg/m^3].

    Returns
    -------
    float
        ``safety_factor * Omega_c,1``. [rad/s]

    Notes
    -----
    ``N1 = f_a * Omega_c,1`` with ``Omega_c,1`` from :func:`critical_speeds` (exact
    ``beta_1 L``); this is THK eq. (7) before its constants were rounded into
    ``lambda_2``. The DN limit is separate (:func:`dn_limit_speed`); the speed to use is
    the smaller of the two.

    References
    ----------
    .. [2] THK General Catalog, eq. (7).
    """
    sf = check_fraction(safety_factor, "safety_factor", hint="THK and MISUMI use 0.8; "
                        "1.0 gives the undamped critical speed")
    omega = critical_speeds(root_diameter_m, span_m, mounting, youngs_modulus_pa,
                            density_kg_m3, n_modes=1)
    return float(sf * omega[0])


def dn_limit_speed(diameter_m: float, dn_value: float = THK_PRECISION_DN) -> float:
    """Speed limit of the nut's ball recirculation, ``n = DN / D``.

    Parameters
    ----------
    diameter_m : float
        The diameter the DN value refers to: THK's ball centre-to-centre diameter D,
        the ball-circle diameter dm (NSK, Nook) or the nominal diameter d0 (Thomson).
        Use the one the manufacturer's DN value was written for. [m]
    dn_value : float
        DN value, in the catalogues' unit mm x min^-1: THK 70000 for precision
        standard-lead screws (:data:`THK_PRECISION_DN`), 50000 rolled (unverified),
        Thomson 76200 / 133300 / 140000. [mm rpm]

    Returns
    -------
    float
        ``2 pi / 60 * dn_value / D[mm]``. [rad/s]

    References
    ----------
    .. [2] THK General Catalog, eqs. (8)-(17) ("N2 = 70000 / D").
    """
    d_mm = check_positive(diameter_m, "diameter_m") * 1e3
    dn = check_positive(dn_value, "dn_value", hint="the DN value is in mm x rpm (not SI), "
                        "e.g. 70000 for THK precision screws")
    return dn / d_mm * RAD_S_PER_RPM


def catalogue_buckling_load(root_diameter_m: float, span_m: float, mounting: str) -> float:
    """THK / MISUMI catalogue buckling load ``P1 = eta_2 d1^4 / la^2 10^4`` (0.5 inside).

    Parameters
    ----------
    root_diameter_m : float
        Thread root diameter. [m]
    span_m : float
        THK ``la``. [m]
    mounting : str
        One of :data:`MOUNTINGS`.

    Returns
    -------
    float
        [N]

    References
    ----------
    .. [2] THK General Catalog 514E eq. (5), eta_2 = 1.3 / 10 / 20 (supported-supported
       5, older editions).
    .. [3] MISUMI worked example: F15, fixed-supported, l = 820 mm, d = 12.5 mm -> 3630 N.
    """
    _check_mounting(mounting)
    d_mm = check_positive(root_diameter_m, "root_diameter_m") * 1e3
    la_mm = check_positive(span_m, "span_m") * 1e3
    return THK_ETA2[mounting] * d_mm**4 / la_mm**2 * 1e4
