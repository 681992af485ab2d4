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


@pytest.mark.parametrize("call, match", [
    # each used to escape as a plain ValueError, TypeError or OverflowError
    (lambda: v.check_nut_position("a", 1.0), "nut_position_m must hold numbers"),
    (lambda: v.check_nut_position(True, 1.0), "nut_position_m must hold numbers"),
    (lambda: v.check_nut_position(0.1, [1.0, 2.0]), "length_m must be a number"),
    (lambda: v.check_window(None, 2, 1, 10), "window must be an odd integer"),
    (lambda: v.check_window(math.nan, 2, 1, 10), "window must be an odd integer"),
    (lambda: v.check_window(math.inf, 2, 1, 10), "window must be an odd integer"),
    (lambda: v.check_window(True, 2, 1, 10), "window must be an odd integer"),
    (lambda: v.check_window(5, None, 1, 10), "polyorder must be an integer"),
    (lambda: v.check_window(5, math.nan, 1, 10), "polyorder must be an integer"),
    (lambda: v.check_axis(np.zeros(3), "a"), "axis must be an integer, got 'a'"),
    (lambda: v.check_axis(np.zeros(3), 0.5), "axis must be an integer"),
    (lambda: v.check_axis(np.zeros(3), None), "axis must be an integer"),
    # one number means one: an array of two is not, a bool is not a quantity
    (lambda: v.check_positive(np.array([1.0, 2.0]), "a"), "a must be a number"),
    (lambda: v.check_positive(None, "a"), "a must be a number"),
    (lambda: v.check_positive_array(True, "d"), "d must hold numbers"),
    (lambda: v.check_positive_array([1.0, None], "d"), "d must hold numbers"),
    (lambda: v.check_positive_array(np.ones(2, complex), "d"), "d must hold numbers"),
    (lambda: v.check_positive(math.nan, "k", allow_inf=True),
     r"k must be positive \(> 0; inf for rigid\)"),
    (lambda: v.check_positive(-math.inf, "k", allow_inf=True), "k must be positive"),
    (lambda: v.check_positive_array([1.0, math.nan], "k", allow_inf=True),
     r"k must be positive \(inf for rigid\)"),
    (lambda: v.check_positive_array([1.0, -1.0], "j", allow_zero=True),
     "j must be >= 0 and finite"),
])
def test_the_checks_raise_only_parameter_errors(call, match):
    with pytest.raises(ParameterError, match=match):
        call()


def test_the_checks_accept_what_they_should():
    assert v.check_positive(np.array(2.5), "a") == 2.5  # a 0-d array is one number
    assert v.check_positive(np.float32(0.5), "a") == 0.5
    assert v.check_positive(math.inf, "k", allow_inf=True) == math.inf
    np.testing.assert_array_equal(v.check_positive_array([0, 1], "j", allow_zero=True), [0, 1])
    np.testing.assert_array_equal(
        v.check_positive_array([math.inf, 2.0], "k", allow_inf=True), [math.inf, 2.0])
    assert v.check_window(np.int64(7), np.int32(2), 1, 10) == (7, 2)
    assert v.check_axis(np.zeros((2, 3)), np.int64(-1)) == 1


def _mechanics_calls():
    from vibelab.mechanics import beam, catalogue, screw, stepper, torsion

    return [
        # a scalar parameter given an array: numpy's "only 0-dimensional arrays" before
        (lambda: screw.screw_inertia([0.02, 0.03], 1.0), "diameter_m must be a number"),
        (lambda: screw.reflected_inertia([1.0, 2.0], 0.02), "mass_kg must be a number"),
        (lambda: screw.kinematic_coupling([0.02, 0.01]), "lead_m must be a number"),
        (lambda: stepper.motor_stiffness([50, 50], 1.0), "rotor_teeth must be a whole number"),
        (lambda: catalogue.thk_span(1.0, "fixed-supported", nut_position_m=[0.1, 0.2]),
         "nut_position_m must be a number"),
        (lambda: screw.axial_stiffness(0.5, 1.0, "fixed-supported", 0.02,
                                       nut_stiffness_n_per_m=[1e8, 2e8]),
         "nut_stiffness_n_per_m must be a number"),
        # a bool is no quantity, in every function (kinematic_coupling(True) was 0.159)
        (lambda: screw.kinematic_coupling(True), "lead_m must be a number"),
        (lambda: stepper.peak_static_torque(1.0, 1, current_fraction=True),
         "current_fraction must be a number"),
        (lambda: stepper.torque_constant(True, 1.0), "holding_torque_nm must be a number"),
        (lambda: catalogue.dn_limit_speed(0.02, True), "dn_value must be a number"),
        (lambda: screw.series_stiffness(1e8, True), "stiffnesses must hold numbers"),
        (lambda: beam.lateral_frequencies(True, 1.0, "fixed-free"), "diameter_m must hold"),
        # None where a number belongs (the docstring: detent_torque_nm is a float)
        (lambda: stepper.motor_stiffness(50, 1.0, detent_torque_nm=None),
         "detent_torque_nm must be a number"),
        (lambda: stepper.step_rate_velocity(100.0, 200.5), "steps_per_rev must be a whole"),
        # formulas that validated nothing: a negative diameter gave a positive mass
        (lambda: screw.screw_mass(-0.02, 1.0, 7850.0), "diameter_m must be > 0"),
        (lambda: screw.screw_mass(0.02, 1.0, -7850.0), "density_kg_m3 must be > 0"),
        (lambda: screw.shaft_polar_moment(-0.02), "diameter_m must be > 0"),
        (lambda: screw.lateral_modal_mass(0.02, -1.0, 7850.0), "length_m must be > 0"),
        (lambda: screw.screw_torsional_stiffness(-0.5, 0.02, 80e9),
         "twist_length_m must be >= 0"),
        (lambda: screw.screw_torsional_stiffness(0.5, 0.02, "80e9"),
         "shear_modulus_pa must be a number"),
        (lambda: beam.unbalance_forcing(0.0, 1.0, 0.0, -1e-6), "eccentricity_m must be >= 0"),
        (lambda: beam.whirl_amplitude(1.0, 0.0, 0.1, 1e-6), "natural_frequency_hz must be > 0"),
        (lambda: beam.whirl_amplitude(1.0, 10.0, -0.1, 1e-6), "damping_ratio must be >= 0"),
        (lambda: beam.balance_grade_eccentricity(6.3, 0.0), "speed_rad_s must be > 0"),
        (lambda: beam.support_reaction(1e-6, 1.0, 10.0, support_fraction=1.5),
         r"support_fraction must be in \(0, 1\]"),
        (lambda: beam.support_reaction(1e-6, -1.0, 10.0), "modal_mass_kg must be > 0"),
        # the stiffness checks with inf for rigid, now from _validation
        (lambda: torsion.chain_frequencies([1e-4, -1.0], [10.0]), "inertias must be >= 0"),
        (lambda: torsion.chain_frequencies([1e-4, 1e-4], [math.nan]),
         r"stiffnesses must be positive \(inf for rigid\)"),
        (lambda: torsion.chain_frequencies([1e-4, 1e-4], [1.0], ground_stiffness=True),
         "ground_stiffness must be a number"),
        (lambda: torsion.torsional_frequencies(0.5, 1.0, 0.02, 0.02, 1e-4, 1.0, 1.0,
                                               coupling_stiffness_nm_per_rad=math.nan),
         "coupling_stiffness_nm_per_rad must be positive"),
        (lambda: torsion.torsional_frequencies(0.5, 1.0, 0.02, 0.02, 1e-4, None, 1.0),
         "motor_stiffness_nm_per_rad must be a number"),
    ]


@pytest.mark.parametrize("case", range(len(_mechanics_calls())))
def test_mechanics_refuses_bad_arguments_with_parameter_errors(case):
    call, match = _mechanics_calls()[case]
    with pytest.raises(ParameterError, match=match):
        call()


def test_mechanics_accepts_the_numbers_it_always_did():
    from vibelab.mechanics import beam, screw, stepper

    # rigid (inf) elements and zero detent, eccentricity and grade stay valid
    assert screw.series_stiffness(math.inf, 2e8) == 2e8
    assert stepper.motor_stiffness(50, 1.0) == 50.0  # N_r T_pk with no detent
    assert beam.balance_grade_eccentricity(0.0, 100.0) == 0.0
    assert screw.screw_torsional_stiffness(0.0, 0.02, 80e9) == math.inf  # nothing twists
    # numpy scalars and 0-d arrays are numbers
    assert screw.kinematic_coupling(np.float64(0.02)) == screw.kinematic_coupling(0.02)
    assert screw.kinematic_coupling(np.array(0.02)) == screw.kinematic_coupling(0.02)


def _sixties(source: str) -> list[int]:
    """Lines of code (docstrings aside) holding the number 60: rev/min by hand."""
    return [n.lineno for n in ast.walk(ast.parse(source))
            if isinstance(n, ast.Constant) and type(n.value) in (int, float) and n.value == 60]


def test_the_rpm_constant_is_written_only_in_units():
    # 2 pi / 60 has one home (units.RAD_S_PER_RPM); no mechanics module writes it again
    root = Path(vibelab.__file__).parent / "mechanics"
    found = [f"{p.name}:{line}" for p in sorted(root.glob("*.py"))
             for line in _sixties(p.read_text(encoding="utf-8"))]
    assert not found, found
    assert _sixties('"""2 pi / 60"""\nx = w * 60.0 / (2.0 * math.pi)\n') == [2]


#: Every ``raise`` in vibelab/mechanics, as (module, function): each refuses a relation
#: between arguments or a word outside a vocabulary, which no one-argument check of
#: _validation can see. A check of one argument goes through _validation instead, so
#: a new ``raise`` here (a hand-written "x must be > 0") fails the test below until it
#: is either moved to _validation or listed with its reason.
MECHANICS_RAISES = {
    ("beam.py", "_check_mounting"): 1,  # the mounting is one of MOUNTINGS
    ("bearing.py", "rolling_frictional_moment"): 1,  # radial or axial load, not neither
    ("bearing.py", "linear_friction_fit"): 1,  # speed_hi_rad_s > speed_lo_rad_s
    ("bearing.py", "defect_frequencies"): 1,  # ball diameter below the pitch diameter
    ("catalogue.py", "thk_span"): 1,  # use is "speed" or "buckling"
    ("screw.py", "series_stiffness"): 1,  # at least one spring
    ("stepper.py", "motor_stiffness"): 1,  # T_pk > 4 T_d (a stable rest position)
    ("torsion.py", "chain_frequencies"): 2,  # n - 1 springs; no massless node left
    ("torsion.py", "torsional_frequencies"): 1,  # n_modes within the model's freedom
}


def _raises(source: str) -> dict[tuple[str, str], int]:
    found: dict[tuple[str, str], int] = {}
    for fn in ast.walk(ast.parse(source)):
        if isinstance(fn, ast.FunctionDef):
            n = sum(isinstance(r, ast.Raise) for r in ast.walk(fn))
            if n:
                found[("", fn.name)] = n
    return found


def test_mechanics_writes_no_check_of_its_own():
    # the formulas take their argument checks from _validation, written once
    root = Path(vibelab.__file__).parent / "mechanics"
    defs = {(p.name, n.name) for p in root.glob("*.py")
            for n in ast.walk(ast.parse(p.read_text(encoding="utf-8")))
            if isinstance(n, ast.FunctionDef)
            and n.name.startswith(("_positive", "_check_modes", "_nut_positions", "check_"))}
    assert not defs, defs
    # and raises only where a relation between arguments is refused
    found = {(p.name, f): n for p in sorted(root.glob("*.py"))
             for (_, f), n in _raises(p.read_text(encoding="utf-8")).items()}
    assert found == MECHANICS_RAISES


def test_the_raise_count_sees_a_hand_written_check():
    src = ("def f(x):\n    if x <= 0:\n        raise ParameterError('x must be > 0')\n"
           "    def g():\n        raise ValueError\n    return x\n")
    assert _raises(src) == {("", "f"): 2, ("", "g"): 1}


def test_check_options_returns_the_default_for_none_and_refuses_another_type():
    from vibelab._validation import check_options
    from vibelab.spectral import PeakCriteria

    default = PeakCriteria()
    given = PeakCriteria(fmin=5.0)
    assert check_options(None, PeakCriteria, "criteria", default=default, hint="h") is default
    assert check_options(given, PeakCriteria, "criteria", default=default, hint="h") is given
    with pytest.raises(ParameterError, match=r"criteria must be a PeakCriteria or None, got dict"):
        check_options({"fmin": 5.0}, PeakCriteria, "criteria", default=default, hint="h")
