"""Unit normalisation to SI: the spellings files use, and unknown units carried as given."""

import math

import pytest

from vibelab.units import (
    STANDARD_GRAVITY,
    counts_to_rad,
    derivative_unit,
    integral_unit,
    normalize_unit,
    rad_s_to_rpm,
    rpm_to_rad_s,
)


@pytest.mark.parametrize(
    "given, unit, factor",
    [
        ("Volts", "V", 1.0),
        (" volts ", "V", 1.0),
        ("mV", "V", 1e-3),
        ("g", "m/s^2", STANDARD_GRAVITY),
        ("m/s^2", "m/s^2", 1.0),
        ("mm", "m", 1e-3),
        ("deg", "rad", math.pi / 180),
        ("Degrees", "rad", math.pi / 180),
        ("rpm", "rad/s", 2 * math.pi / 60),
        ("RPM", "rad/s", 2 * math.pi / 60),
        ("Newtons", "N", 1.0),
        ("oz-in", "N m", 0.00706155181243),  # 1 ozf * 1 in = 0.278013851 N * 0.0254 m
        ("", "1", 1.0),
        (None, "1", 1.0),
        ("Amps", "A", 1.0),
        ("ticks", "count", 1.0),
    ],
)
def test_known_units(given, unit, factor):
    conv = normalize_unit(given)
    assert conv.known
    assert conv.unit == unit
    assert conv.factor == pytest.approx(factor, rel=1e-12)


def test_unknown_unit_is_kept_and_flagged():
    conv = normalize_unit("Furlongs ")
    assert conv == type(conv)(unit="Furlongs", factor=1.0, known=False)


def test_382_oz_in_is_the_thesis_holding_torque():
    assert 382 * normalize_unit("oz-in").factor == pytest.approx(2.6975, abs=1e-4)


def test_derivative_and_integral_units():
    assert derivative_unit("rad") == "rad/s"
    assert derivative_unit("rad/s") == "rad/s^2"
    assert integral_unit("m/s^2") == "m/s"
    assert integral_unit(derivative_unit("m")) == "m"
    assert derivative_unit("V") == "(V)/s"


def test_conversions():
    assert rpm_to_rad_s(60.0) == pytest.approx(2 * math.pi)
    assert rad_s_to_rpm(rpm_to_rad_s(1234.5)) == pytest.approx(1234.5)
    assert counts_to_rad(2400, 2400) == pytest.approx(2 * math.pi)
    assert counts_to_rad(1, 2400) == pytest.approx(0.00262, abs=1e-5)  # thesis: +/- 0.00262 rad


@pytest.mark.parametrize(
    "given, unit, factor",
    [
        # the NI DAQmx / LabVIEW spellings that were kept as written
        ("Degrees Celsius", "degC", 1.0),
        ("Deg C", "degC", 1.0),
        ("deg  C", "degC", 1.0),  # runs of white space
        ("\u2103", "degC", 1.0),  # the one-character degree Celsius sign
        ("Ohms", "ohm", 1.0),
        ("\u2126", "ohm", 1.0),  # the ohm sign, NFKC-equal to the Greek capital omega
        ("kOhm", "ohm", 1e3),
        ("lbf", "N", 4.4482216152605),  # 0.45359237 kg x 9.80665 m/s^2 (NIST SP 811)
        ("psi", "Pa", 6894.757293168361),  # 1 lbf / (0.0254 m)^2 (NIST SP 811: 6894.757)
        ("kgf", "N", 9.80665),
        ("mil", "m", 25.4e-6),
        ("in/s", "m/s", 0.0254),
        ("kHz", "Hz", 1e3),
        ("microstrain", "1", 1e-6),
        ("Kelvin", "K", 1.0),
    ],
)
def test_daq_spellings(given, unit, factor):
    conv = normalize_unit(given)
    assert conv.known and conv.unit == unit and not conv.ambiguous
    assert conv.factor == pytest.approx(factor, rel=1e-12)


@pytest.mark.parametrize("given, unit, word", [("C", "degC", "coulomb"),
                                               ("Pounds", "N", "mass"),
                                               ("lbs", "N", "mass")])
def test_ambiguous_spellings_say_which_reading_was_taken(given, unit, word):
    conv = normalize_unit(given)
    assert conv.known and conv.unit == unit and word in conv.ambiguous
    assert "ambiguous" not in repr(conv)  # the repr (and doctests) stay as they were


def test_an_ambiguous_unit_warns_naming_the_channel(tmp_path):
    import warnings

    from vibelab import io
    from vibelab.io import FileFormatWarning

    path = tmp_path / "temps.csv"
    path.write_text("time_s,T [C],F [Pounds],R [Ohms]\n0.0,-5,1,100\n0.5,-4,2,101\n"
                    "1.0,-3,3,102\n")
    with pytest.warns(FileFormatWarning) as caught:
        rec = io.read(path)
    texts = [str(w.message) for w in caught]
    assert any("channel 'T': unit 'C' read as degree Celsius" in t for t in texts)
    assert any("channel 'F': unit 'Pounds' read as pound-force" in t for t in texts)
    assert rec.units == ("degC", "N", "ohm")
    assert rec["F"][1] == pytest.approx(2 * 4.4482216152605, rel=1e-15)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an unambiguous unit: no warning
        path.write_text("time_s,T [Deg C]\n0.0,1\n1.0,2\n")
        assert io.read(path).units == ("degC",)


def test_the_case_of_an_si_prefix_is_its_meaning():
    """``mPa`` is 1e-3 Pa and ``MPa`` 1e6 Pa (BIPM SI brochure, prefixes milli and mega):
    the case-blind table read both as megapascals, a factor 1e9 off for a millipascal."""
    assert normalize_unit("mPa").factor == 1e-3 and normalize_unit("mPa").unit == "Pa"
    assert normalize_unit("MPa").factor == 1e6
    assert normalize_unit(" MPa ").factor == 1e6  # white space still ignored
    assert normalize_unit("kPa").factor == 1e3  # the rest still case-blind
