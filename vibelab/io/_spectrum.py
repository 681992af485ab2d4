"""Files that store a spectrum, and spectra stored in dB (not public API).

A LabVIEW FFT result written by "Write To Measurement File" is an LVM whose X axis is
frequency (``X_Dimension`` ``Frequency``; ``X0`` the first bin and ``Delta_X`` the bin
spacing [Hz], which the reader takes as ``t0`` and ``1 / fs``); a spectrum waveform in
TDMS says so with ``wf_xname`` ``Frequency`` or ``wf_xunit_string`` ``Hz``. Such a clock
is marked ``meta["x_dimension"] = "frequency"``.

LabVIEW's spectral VIs can show the magnitude in dB (``20 log10(|X| / 1 unit)``) while
the file's unit label stays the signal's (``g``). Read as ``g`` such values are
multiplied by 9.80665 and a -80 dB floor becomes -785 m/s^2. So a stored spectrum in dB
-- a unit or channel name that says ``dB``, or an amplitude unit with negative values,
which a magnitude cannot have -- is converted with a reference that is stated (in the
unit, ``dB re 1 g``, ``dBg``, ``dB(V)``; or by the caller, ``db_ref="1g"``) and refused
otherwise, naming the flag.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from ..errors import FileFormatError, ParameterError
from ..units import UnitConversion, normalize_unit

__all__ = ["DbConversion", "MagnitudeConversion", "parse_db_ref", "is_spectrum_axis",
           "channel_conversion", "apply_conversions"]

#: Channel names LabVIEW's spectral measurement VIs give their outputs ("FFT - (RMS)",
#: "FFT - (Peak)", "Power Spectrum", "Amplitude Spectrum", "Auto Power Spectrum").
_LABVIEW_SPECTRUM_NAME = re.compile(
    r"^\s*(fft\b|(auto[ -]?)?power spectrum|amplitude spectrum|magnitude spectrum)", re.I)
_DB_WORD = re.compile(r"(?<![a-z])db(?![a-z])", re.I)  # "dB", "FFT (dB)", not "dbx" names
_STATED = re.compile(r"^\s*db\s*(?:re\.?\s*(?P<re>.+?)|\((?P<par>[^()]+)\)|\[(?P<br>[^\[\]]+)\]"
                     r"|(?P<suffix>v|g))\s*$", re.I)
_DENSITY = re.compile(r"(/\s*hz|psd|density|/\s*√\s*hz)", re.I)
# SI units of a magnitude: a spectrum of these cannot be negative (angles, real parts of
# dimensionless quantities and temperatures can)
_AMPLITUDE_SI = {"m/s^2", "m/s", "m", "V", "A", "N", "N m", "Pa"}
_REF_RE = re.compile(r"^\s*(?P<num>[+]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?)?\s*(?P<unit>.*?)\s*$")


@dataclass(frozen=True)
class DbConversion(UnitConversion):
    """A dB channel: ``si_value = factor * 10 ** (value / 20)`` (``factor`` the reference
    in SI)."""

    reference: str = ""  #: the reference as stated, e.g. "1 g"
    stated_by: str = ""  #: where it was stated: "db_ref=" or "the unit 'dBg'"


@dataclass(frozen=True)
class MagnitudeConversion(UnitConversion):
    """A stored spectrum's magnitude in an amplitude unit: linear, so never negative; a
    negative value means the file holds dB (checked when the values are read)."""

    channel: str = ""
    file_unit: str = ""


def parse_db_ref(text, *, path=None) -> tuple[float, str, str]:
    """``db_ref=`` (``"1g"``, ``"1 g"``, ``"1e-6 m/s^2"``, ``"V"``) as ``(reference in SI,
    SI unit, text)``; a missing number means 1.

    Raises
    ------
    ParameterError
        Not a positive finite number with a unit vibelab knows.
    """
    hint = ("give the value that 0 dB stands for, with its unit, e.g. db_ref='1g' "
            "(--db-ref 1g) for dB re 1 g, or '1V'")
    if not isinstance(text, str) or not text.strip():
        raise ParameterError(f"db_ref={text!r} is not a reference level", path=path, hint=hint)
    m = _REF_RE.match(text)
    unit = m.group("unit") if m else ""
    conv = normalize_unit(unit)
    if m is None or not unit or not conv.known or conv.unit in ("1", "s", "Hz", "rad"):
        raise ParameterError(f"db_ref={text!r} is not a reference level with an amplitude "
                             "unit", path=path, hint=hint)
    value = float(m.group("num")) if m.group("num") else 1.0
    if not (math.isfinite(value) and value > 0):
        raise ParameterError(f"db_ref={text!r}: the reference must be a positive number",
                             path=path, hint=hint)
    return value * conv.factor, conv.unit, f"{m.group('num') or '1'} {unit}"


def is_spectrum_axis(name: str, props, kind: str = "lvm") -> bool:
    """Whether a channel's X axis is frequency: LVM ``X_Dimension`` ``Frequency``, TDMS
    ``wf_xname`` ``Frequency`` / ``wf_xunit_string`` ``Hz``, or (LVM only) a LabVIEW
    spectral VI's output name (``FFT - (RMS)``) without an ``X_Dimension``. A plain CSV
    (``kind="csv"``) has a time column by definition."""
    if kind == "csv":
        return False
    props = props or {}
    dim = str(props.get("X_Dimension") or props.get("wf_xname") or "").strip().lower()
    xunit = str(props.get("wf_xunit_string") or "").strip().lower()
    if dim in ("frequency", "hz") or xunit == "hz":
        return True
    if dim or xunit or kind != "lvm":
        return False
    return bool(_LABVIEW_SPECTRUM_NAME.match(str(name)))


def _stated_reference(unit: str, path):
    """``(reference SI, SI unit, text)`` a dB unit states (``dB re 1 g``, ``dBg``,
    ``dB(V)``), None when it states none (``dB``, ``dBFS``)."""
    m = _STATED.match(unit or "")
    if m is None:
        return None
    text = m.group("re") or m.group("par") or m.group("br") or m.group("suffix")
    try:
        return parse_db_ref(text, path=path)
    except ParameterError:
        return None


def channel_conversion(name: str, unit: str, props, db_ref, path,
                       kind: str = "lvm") -> UnitConversion:
    """How one channel's file values become SI, dB spectra included.

    ``db_ref`` is the caller's parsed reference (:func:`parse_db_ref`) or None;
    ``kind`` the clock's format (``"tdms"``, ``"lvm"``, ``"csv"``). A
    channel of a stored spectrum (:func:`is_spectrum_axis`) whose unit or name says dB
    gets a :class:`DbConversion` with the stated reference (``db_ref`` wins over the
    unit's); one in an amplitude unit gets a :class:`DbConversion` when ``db_ref`` is
    given (the caller says the values are dB) and a :class:`MagnitudeConversion`
    otherwise. Every other channel: :func:`vibelab.units.normalize_unit`.

    Raises
    ------
    FileFormatError
        A stored spectrum in dB with no reference stated (the message names
        ``db_ref=`` / ``--db-ref``), or a power spectral density in dB.
    ParameterError
        ``db_ref`` in a unit of another kind than the channel's.
    """
    plain = normalize_unit(unit)
    if not is_spectrum_axis(name, props, kind):
        return plain
    unit_db = bool(_DB_WORD.search(unit or "") or _STATED.match(unit or ""))
    name_db = bool(_DB_WORD.search(name or ""))
    where = f"channel {name!r}"
    if unit_db or name_db:
        if _DENSITY.search(f"{name} {unit}"):
            raise FileFormatError(
                f"{where} is a spectral density in dB ({unit or name!r}); vibelab reads "
                "stored amplitude spectra", path=path,
                hint="export the amplitude spectrum (FFT - (RMS) or (Peak)) or linear units",
            )
        stated = None if db_ref is not None else _stated_reference(unit, path)
        ref = db_ref or stated
        if ref is None:
            raise _needs_reference(where, f"its {'unit' if unit_db else 'name'} says dB "
                                          f"({(unit if unit_db else name)!r})", path)
        by = "db_ref=" if db_ref is not None else f"the unit {unit!r}"
        return DbConversion(unit=ref[1], factor=ref[0], known=True, reference=ref[2],
                            stated_by=by)
    if not (plain.known and plain.unit in _AMPLITUDE_SI):
        return plain
    if db_ref is not None:
        if db_ref[1] != plain.unit:
            raise ParameterError(
                f"db_ref={db_ref[2]!r} is in {db_ref[1]}, but {where} is in {unit!r} "
                f"({plain.unit})", path=path,
                hint=f"give the reference in the channel's unit, e.g. db_ref='1{unit}'",
            )
        return DbConversion(unit=db_ref[1], factor=db_ref[0], known=True,
                            reference=db_ref[2], stated_by="db_ref=")
    return MagnitudeConversion(unit=plain.unit, factor=plain.factor, known=True,
                               channel=name, file_unit=unit)


def _needs_reference(where: str, why: str, path) -> FileFormatError:
    return FileFormatError(
        f"{where} is a stored spectrum in dB ({why}) and no reference is stated", path=path,
        hint="give the level 0 dB stands for: db_ref='1g' (--db-ref 1g) for dB re 1 g, "
             "as LabVIEW's dB display of a spectrum in g uses, or '1V'",
    )


def apply_conversions(data: np.ndarray, conversions, path) -> list[UnitConversion]:
    """Convert ``data``'s columns in place to SI, dB channels included; returns the
    conversions with a negative "magnitude" refused.

    Raises
    ------
    FileFormatError
        A stored spectrum in an amplitude unit with negative values and no ``db_ref``:
        it holds dB, and nothing says relative to what.
    """
    for j, c in enumerate(conversions):
        column = data[:, j]
        if isinstance(c, DbConversion):
            with np.errstate(over="ignore"):
                np.multiply(np.power(10.0, column / 20.0), c.factor, out=column)
            continue
        if isinstance(c, MagnitudeConversion):
            low = np.nanmin(column) if column.size and not np.isnan(column).all() else 0.0
            if low < 0:
                raise _needs_reference(
                    f"channel {c.channel!r}",
                    f"values down to {low:.4g} with unit {c.file_unit!r}: a magnitude "
                    "cannot be negative, so they are dB", path)
        if c.factor != 1.0:
            column *= c.factor
    return list(conversions)
