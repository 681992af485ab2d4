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
