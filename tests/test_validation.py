"""The shared argument checks (vibelab._validation): each refusal, its class and message."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

import vibelab
from vibelab import _validation as v
from vibelab.errors import ParameterError, TimebaseError


def test_check_fs_accepts_numbers_and_returns_float():
    assert v.check_fs(np.int64(10)) == 10.0 and isinstance(v.check_fs(np.float32(2.5)), float)
    assert v.check_fs(1e-6, minimum=1e-6) == 1e-6  # the bounds are inclusive


@pytest.mark.parametrize("bad, match", [
    (True, "fs=True is not a sample rate: fs must be a number in Hz"),
    ("1000", "must be a number in Hz"),
    (0.0, "fs must be a finite positive sample rate in Hz"),
    (-1, "finite positive"),
    (math.nan, "finite positive"),
    (math.inf, "finite positive"),
])
def test_check_fs_refuses(bad, match):
    with pytest.raises(ParameterError, match=match):
        v.check_fs(bad)


def test_check_fs_error_class_bounds_and_hint():
    # a recording's or a file's clock is a time-base failure, not a bad argument
    with pytest.raises(TimebaseError, match="finite positive"):
        v.check_fs(0.0, error=TimebaseError)
    with pytest.raises(ParameterError, match=r"within \[1, 100\].*\(say so\)"):
        v.check_fs(200.0, minimum=1.0, maximum=100.0, hint="say so")


def test_array_checks():
    with pytest.raises(ParameterError, match="x is complex"):
        v.as_float(np.ones(3, complex))
    with pytest.raises(ParameterError, match="y must hold numbers"):
        v.as_float(["a"], "y")
    with pytest.raises(ParameterError, match="got a scalar"):
        v.check_array(1.0)
    with pytest.raises(ParameterError, match="NaN or inf"):
        v.check_array([1.0, np.nan])
    with pytest.raises(ParameterError, match="must be 1-D"):
        v.check_signal(np.zeros((3, 2)))
    with pytest.raises(ParameterError, match="at least 4"):
        v.check_signal(np.zeros(3), min_len=4)
    with pytest.raises(ParameterError, match="NaN or inf"):
        v.check_signal([0.0, np.inf])
    with pytest.raises(ParameterError, match="axis 2 is out of range"):
        v.check_axis(np.zeros((3, 2)), 2)
    assert v.check_axis(np.zeros((3, 2)), -1) == 1
    x = np.arange(3.0)
    assert v.check_array(x) is x  # float64 in: no copy


def test_number_checks():
    assert v.check_positive(0, "a", allow_zero=True) == 0.0
    with pytest.raises(ParameterError, match="a must be > 0, got 0.0"):
        v.check_positive(0, "a")
    with pytest.raises(ParameterError, match="a must be >= 0"):
        v.check_positive(-1, "a", allow_zero=True)
    with pytest.raises(ParameterError, match="a must be a number"):
        v.check_positive(True, "a")
    assert v.check_int(np.int32(3), "n") == 3
    with pytest.raises(ParameterError, match="n must be an integer"):
        v.check_int(2.5, "n")
    with pytest.raises(ParameterError, match="n must be an integer"):
        v.check_int(False, "n")
    with pytest.raises(ParameterError, match="n must be >= 1, got 0"):
        v.check_int(0, "n", minimum=1)
    assert v.check_range(0.5, "r", 0, 1) == 0.5
    with pytest.raises(ParameterError, match=r"r must be within \[0, 1\], got 2"):
        v.check_range(2, "r", 0, 1)
    with pytest.raises(ParameterError, match="r must be a number"):
        v.check_range("x", "r", 0, 1)


def test_the_sample_rate_check_is_written_once():
    # every module that checks fs imports the one check; none defines its own
    root = Path(vibelab.__file__).parent
    defs = [str(p.relative_to(root)) for p in root.rglob("*.py")
            for n in ast.walk(ast.parse(p.read_text(encoding="utf-8")))
            if isinstance(n, ast.FunctionDef) and n.name in ("check_fs", "_check_fs")]
    assert sorted(defs) == ["_validation.py", "io/core.py"], defs
    # io.core's is the reader's bounds (FS_MIN_HZ..FS_MAX_HZ) over the shared check
    src = (root / "io" / "core.py").read_text(encoding="utf-8")
    assert "check_fs(fs, minimum=FS_MIN_HZ, maximum=FS_MAX_HZ" in src


def test_the_checks_mechanics_and_kinematics_share():
    # the array check keeps the shape (formulas broadcast) and refuses any bad element
    np.testing.assert_array_equal(v.check_positive_array([1, 2], "d"), [1.0, 2.0])
    with pytest.raises(ParameterError, match=r"d must be positive and finite, got \[1, 0\]"):
        v.check_positive_array([1, 0], "d")
    with pytest.raises(ParameterError, match="d must hold numbers"):
        v.check_positive_array("wide", "d")
    with pytest.raises(ParameterError) as info:
        v.check_positive_array(math.nan, "d")
    assert "SI units" in info.value.hint  # the default hint says what to give
    # a count: one message for a bool, a fraction and too small
    assert v.check_count(np.int64(3), "n_modes") == 3
    for bad in (True, 2.5, 0, math.inf, "3"):
        with pytest.raises(ParameterError, match="n_modes must be a whole number >= 1"):
            v.check_count(bad, "n_modes")
    assert v.check_fraction(1, "sf") == 1.0  # (0, 1]: one is allowed, zero is not
    for bad in (0, 1.5, math.nan, True):
        with pytest.raises(ParameterError, match=r"sf must be in \(0, 1\]"):
            v.check_fraction(bad, "sf")
    np.testing.assert_array_equal(v.check_nut_position([0.0, 1.2], 1.2), [0.0, 1.2])
    with pytest.raises(ParameterError, match=r"nut_position_m must lie in \[0, length_m"):
        v.check_nut_position([0.1, 1.3], 1.2)
    with pytest.raises(ParameterError, match="length_m must be > 0"):
        v.check_nut_position(0.1, -1.0)
    assert v.check_window(5.0, 2, 1, 10) == (5, 2)
    with pytest.raises(ParameterError, match="window must be an odd integer >= 3"):
        v.check_window(4, 2, 1, 10)
    with pytest.raises(ParameterError, match=r"polyorder must be an integer with 2 <= polyorder"):
        v.check_window(5, 1, 2, 10)
    with pytest.raises(ParameterError, match=r"window \(11\) is longer than the signal"):
        v.check_window(11, 2, 1, 10)


def test_mechanics_writes_no_check_of_its_own():
    # the formulas take their argument checks from _validation, written once
    root = Path(vibelab.__file__).parent / "mechanics"
    defs = {(p.name, n.name) for p in root.glob("*.py")
            for n in ast.walk(ast.parse(p.read_text(encoding="utf-8")))
            if isinstance(n, ast.FunctionDef)
            and n.name.startswith(("_positive", "_check_modes", "_nut_positions", "check_"))}
    assert not defs, defs
