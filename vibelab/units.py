"""SI units per quantity and the few conversions vibelab needs at its boundaries.

Inside vibelab every number is SI (``docs/formats.md``, *Reading files*). Files say their units in
many spellings (``"Volts"``, ``"g"``, ``"mm"``, ``"deg"``, ``"RPM"``, ``"Newtons"``);
:func:`normalize_unit` turns such a string into the SI unit and the factor that
converts values to it. A unit vibelab does not know is carried as given and
flagged by the caller (``known=False``), never guessed.
"""

from __future__ import annotations

import math
import unicodedata
from dataclasses import dataclass, field

__all__ = [
    "NEWTON_PER_LBF",
    "PASCAL_PER_PSI",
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
    #: why the spelling is ambiguous and which reading was taken ("" when it is not):
    #: the reader warns with it
    ambiguous: str = field(default="", repr=False)


#: One rev/min in rad/s, ``2 pi / 60``. [rad/s per rev/min]
RAD_S_PER_RPM = 2.0 * math.pi / 60.0

#: Units a time column may be given in (``time_unit=``, ``--time-unit``): seconds per unit.
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}

# The one table of unit spellings: lower-cased, NFKC-normalised, white space collapsed
# -> (SI unit, factor to SI, "" or why the spelling is ambiguous and the reading taken).
_UNIT_TABLE: dict[str, tuple[str, float, str]] = {}

#: One pound-force in newtons: 0.45359237 kg (the international pound) x 9.80665 m/s^2.
#: [N/lbf]
NEWTON_PER_LBF = 0.45359237 * STANDARD_GRAVITY
#: One pound per square inch in pascals: 1 lbf / (0.0254 m)^2. [Pa/psi]
PASCAL_PER_PSI = NEWTON_PER_LBF / 0.0254**2


def _key(unit: str) -> str:
    """A spelling as the table stores it: NFKC (``℃`` -> ``°C``, ``Ω`` -> ``Ω``,
    ``µ`` -> ``μ``), lower case, runs of white space as one space."""
    return " ".join(unicodedata.normalize("NFKC", unit).lower().split())


def _add(si: str, factor: float, *spellings: str, ambiguous: str = "") -> None:
    for s in spellings:
        _UNIT_TABLE[_key(s)] = (si, factor, ambiguous)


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
_add("degC", 1.0, "degc", "°c", "deg c", "deg. c", "celsius", "degree celsius",
     "degrees celsius", "deg celsius", "degrees c", "degree c")
_add("degC", 1.0, "c", ambiguous="read as degree Celsius (a DAQ temperature unit), "
                                  "not the coulomb")
_add("K", 1.0, "k", "kelvin", "kelvins", "deg k")
_add("ohm", 1.0, "ohm", "ohms", "Ω", "Ω")
_add("ohm", 1e3, "kohm", "kohms", "kΩ", "kiloohm", "kiloohms")
_add("N", NEWTON_PER_LBF, "lbf", "lb-f", "lbsf", "pound-force", "pounds-force",
     "pound force", "pounds force")
_add("N", NEWTON_PER_LBF, "lb", "lbs", "pound", "pounds",
     ambiguous="read as pound-force (a DAQ force unit), not the pound of mass")
_add("N", STANDARD_GRAVITY, "kgf", "kilogram-force", "kilograms-force")
_add("N", 1e3, "kn", "kilonewton", "kilonewtons")
_add("Pa", 1e3, "kpa", "kilopascal", "kilopascals")
_add("Pa", 1e6, "mpa")
_add("Pa", 1e5, "bar")
_add("Pa", 1e2, "mbar", "hpa")
_add("Pa", PASCAL_PER_PSI, "psi", "lbf/in^2", "lb/in^2")
_add("Pa", 1.0, "pascals", "n/m^2")
_add("m/s^2", 1.0, "m/s/s", "m/sec^2", "m/sec2")
_add("m/s^2", 1e-3, "mm/s^2", "mm/s2")
_add("m/s", 0.0254, "in/s", "ips", "inches per second")
_add("m", 25.4e-6, "mil", "mils")
_add("Hz", 1e3, "khz", "kilohertz")
_add("V", 1e-6, "uv", "μv", "microvolt", "microvolts")
_add("A", 1e-6, "ua", "μa", "microamp", "microamps")
_add("1", 1e-6, "microstrain", "με", "ue", "μstrain")
_add("1", 1.0, "strain", "ε")


#: Spellings whose case is their meaning (the SI prefixes ``m`` milli and ``M`` mega):
#: looked up as written before the case-blind table, which reads ``mpa`` as MPa.
_CASE_SENSITIVE: dict[str, tuple[str, float, str]] = {
    "mPa": ("Pa", 1e-3, ""),
    "MPa": ("Pa", 1e6, ""),
}


def normalize_unit(unit: str | None) -> UnitConversion:
    """Map a unit string from a file to vibelab's SI unit.

    Parameters
    ----------
    unit : str or None
        The unit as written in the file (``unit_string``, ``Y_Unit_Label``...).
        Case, runs of white space and Unicode compatibility forms (``℃``, the ohm
        sign) are ignored, except where the case is an SI prefix (``mPa`` is a
        millipascal, ``MPa`` a megapascal). ``None`` means no unit.

    Returns
    -------
    UnitConversion
        ``unit`` (SI string), ``factor`` (SI value = file value * factor) and
        ``known``. An unknown string comes back unchanged with factor 1 and
        ``known=False``, so the caller can flag it instead of guessing. A spelling
        with two meanings (``C``: degree Celsius or coulomb; ``Pounds``: force or
        mass) is read as DAQ software means it, with ``ambiguous`` saying so.

    Notes
    -----
    One table of spellings (NI DAQmx's ``Volts``, ``Deg C``, ``Ohms``, ``Pounds``,
    LabVIEW's and vendors' abbreviations) rather than a units library: the files use
    a few dozen spellings, most of which a general registry does not know as written
    (``Deg C``, ``g's``), and each needs one factor to SI. Temperature stays in degC
    (an offset from kelvin is not a factor).

    References
    ----------
    .. [1] BIPM, "The International System of Units (SI)", 9th ed., 2019 (units
       and prefixes); NIST SP 811, 2008, Appendix B (pound-force 4.448222 N, psi
       6894.757 Pa, mil 25.4 um).

    Examples
    --------
    >>> normalize_unit("Volts")
    UnitConversion(unit='V', factor=1.0, known=True)
    >>> normalize_unit("g").factor
    9.80665
    """
    key = "" if unit is None else str(unit).strip()
    found = _CASE_SENSITIVE.get(" ".join(unicodedata.normalize("NFKC", key).split()))
    if found is None:
        found = _UNIT_TABLE.get(_key(key))
    if found is None:
        return UnitConversion(unit=key, factor=1.0, known=False)
    si, factor, ambiguous = found
    return UnitConversion(unit=si, factor=factor, known=True, ambiguous=ambiguous)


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
