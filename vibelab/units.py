"""SI units per quantity and the few conversions vibelab needs at its boundaries.

Inside vibelab every number is SI (README, *Reading files*). Files say their units in
many spellings (``"Volts"``, ``"g"``, ``"mm"``, ``"deg"``, ``"RPM"``, ``"Newtons"``);
:func:`normalize_unit` turns such a string into the SI unit and the factor that
converts values to it. A unit vibelab does not know is carried as given and
flagged by the caller (``known=False``), never guessed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "RAD_S_PER_RPM",
    "STANDARD_GRAVITY",
    "TIME_UNITS",
    "UnitConversion",
    "normalize_unit",
    "derivative_unit",
    "integral_unit",
    "rpm_to_rad_s",
    "rad_s_to_rpm",
    "counts_to_rad",
]

#: Standard acceleration of gravity, exact by definition (CGPM 1901). [m/s^2]
STANDARD_GRAVITY = 9.80665


@dataclass(frozen=True)
class UnitConversion:
    """How values in a file's unit become SI: ``si_value = value * factor``."""

    unit: str  #: the SI unit string vibelab uses (or the original string if unknown)
    factor: float  #: multiply file values by this to get SI values
    known: bool  #: False when the unit string was not recognised


#: One rev/min in rad/s, ``2 pi / 60``. [rad/s per rev/min]
RAD_S_PER_RPM = 2.0 * math.pi / 60.0

#: Units a time column may be given in (``time_unit=``, ``--time-unit``): seconds per unit.
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}

# Lower-cased, stripped spellings -> (SI unit, factor to SI).
_UNIT_TABLE: dict[str, tuple[str, float]] = {}


def _add(si: str, factor: float, *spellings: str) -> None:
    for s in spellings:
        _UNIT_TABLE[s.lower()] = (si, factor)


_add("1", 1.0, "", "1", "-", "none", "unitless", "dimensionless")
_add("V", 1.0, "v", "volt", "volts")
_add("V", 1e-3, "mv", "millivolt", "millivolts")
_add("A", 1.0, "a", "amp", "amps", "ampere", "amperes")
_add("A", 1e-3, "ma", "milliamp", "milliamps")
_add("m/s^2", 1.0, "m/s^2", "m/s2", "m/s²", "m s^-2", "meters per second squared")
_add("m/s^2", STANDARD_GRAVITY, "g", "gs", "g's", "gn", "g0")
_add("m/s^2", 1e-3 * STANDARD_GRAVITY, "mg")
_add("m/s", 1.0, "m/s", "meters per second")
_add("m/s", 1e-3, "mm/s")
_add("m", 1.0, "m", "meter", "meters", "metre", "metres")
_add("m", 1e-3, "mm", "millimeter", "millimeters", "millimetre", "millimetres")
_add("m", 1e-6, "um", "µm", "μm", "micron", "microns", "micrometer", "micrometers")
_add("m", 0.0254, "in", "inch", "inches")
_add("rad", 1.0, "rad", "radian", "radians")
_add("rad", math.pi / 180.0, "deg", "degree", "degrees", "°")
_add("rad", 2.0 * math.pi, "rev", "revs", "revolution", "revolutions", "turn", "turns")
_add("rad/s", 1.0, "rad/s", "radians per second")
_add("rad/s", RAD_S_PER_RPM, "rpm", "rev/min", "1/min", "min^-1", "min-1")
_add("rad/s", 2.0 * math.pi, "rev/s", "rps")
_add("rad/s", math.pi / 180.0, "deg/s")
_add("rad/s^2", 1.0, "rad/s^2", "rad/s2")
_add("N", 1.0, "n", "newton", "newtons")
_add("N m", 1.0, "n m", "nm", "n·m", "n*m", "n.m", "newton meter", "newton meters", "newton-meter")
_add("N m", 0.00706155181243, "oz-in", "oz in", "ozin", "oz·in")
_add("s", 1.0, "s", "sec", "second", "seconds")
_add("s", 1e-3, "ms", "msec", "millisecond", "milliseconds")
_add("s", 1e-6, "us", "µs", "μs", "usec", "microsecond", "microseconds")
_add("s", 1e-9, "ns", "nsec", "nanosecond", "nanoseconds")
_add("Hz", 1.0, "hz", "hertz")
_add("Pa", 1.0, "pa", "pascal")
_add("step", 1.0, "step", "steps")
_add("count", 1.0, "count", "counts", "ticks", "tick", "pulses")
_add("degC", 1.0, "degc", "°c", "deg c", "celsius")


def normalize_unit(unit: str | None) -> UnitConversion:
    """Map a unit string from a file to vibelab's SI unit.

    Parameters
    ----------
    unit : str or None
        The unit as written in the file (``unit_string``, ``Y_Unit_Label``...).
        Case and surrounding white space are ignored. ``None`` means no unit.

    Returns
    -------
    UnitConversion
        ``unit`` (SI string), ``factor`` (SI value = file value * factor) and
        ``known``. An unknown string comes back unchanged with factor 1 and
        ``known=False``, so the caller can flag it instead of guessing.

    Examples
    --------
    >>> normalize_unit("Volts")
    UnitConversion(unit='V', factor=1.0, known=True)
    >>> normalize_unit("g").factor
    9.80665
    """
    key = "" if unit is None else str(unit).strip()
    found = _UNIT_TABLE.get(key.lower())
    if found is None:
        return UnitConversion(unit=key, factor=1.0, known=False)
    si, factor = found
    return UnitConversion(unit=si, factor=factor, known=True)


_DERIVATIVE = {"rad": "rad/s", "rad/s": "rad/s^2", "m": "m/s", "m/s": "m/s^2", "count": "count/s"}
_INTEGRAL = {v: k for k, v in _DERIVATIVE.items()}


def derivative_unit(unit: str) -> str:
    """Unit of the time derivative of a quantity in ``unit`` (``rad`` -> ``rad/s``).

    Parameters
    ----------
    unit : str
        Unit of the quantity.
    """
    return _DERIVATIVE.get(unit, f"({unit})/s" if unit else "1/s")


def integral_unit(unit: str) -> str:
    """Unit of the time integral of a quantity in ``unit`` (``m/s^2`` -> ``m/s``).

    Parameters
    ----------
    unit : str
        Unit of the quantity.
    """
    return _INTEGRAL.get(unit, f"({unit}) s" if unit else "s")


def rpm_to_rad_s(speed_rpm):
    """Convert a shaft speed from rev/min to rad/s (``* 2 pi / 60``).

    Parameters
    ----------
    speed_rpm : float or array_like
        Shaft speed. [rev/min]
    """
    return speed_rpm * RAD_S_PER_RPM


def rad_s_to_rpm(speed_rad_s):
    """Convert a shaft speed from rad/s to rev/min (``* 60 / 2 pi``).

    Parameters
    ----------
    speed_rad_s : float or array_like
        Shaft speed. [rad/s]
    """
    return speed_rad_s / RAD_S_PER_RPM


def counts_to_rad(counts, counts_per_rev):
    """Convert encoder counts to shaft angle. [rad]

    ``angle = counts * 2 pi / counts_per_rev``; for a 600 PPR encoder decoded X4,
    ``counts_per_rev = 2400`` (thesis Table 4-5).

    Parameters
    ----------
    counts : array_like or int
        Encoder counts.
    counts_per_rev : float
        Counts per revolution.
    """
    return counts * (2.0 * math.pi / counts_per_rev)
