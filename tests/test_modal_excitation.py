"""The stepper's excitation lines, a layer above the generic spectra (vibelab.modal.excitation)."""

import inspect

import numpy as np
import pytest

from vibelab import spectral as sp
from vibelab.errors import ParameterError
from vibelab.modal import estimate, modes
from vibelab.modal.excitation import drive_lines, excitation_lines


def test_excitation_lines_of_a_200_step_motor():
    lines = excitation_lines(2 * np.pi * 5.0, steps_per_rev=200, microsteps=8, n_orders=3,
                                n_step_harmonics=2)
    got = dict(zip(lines.labels, lines.frequencies, strict=True))
    # 5 rev/s: orders 5/10/15 Hz, electrical 50 teeth x 5 = 250 Hz, full step 1000 Hz
    assert got == pytest.approx({"1x": 5.0, "2x": 10.0, "3x": 15.0, "electrical": 250.0,
                                 "full-step": 1000.0, "full-step x2": 2000.0,
                                 "microstep": 8000.0})
    assert lines.near(1001.0, 2.0) == "full-step" and lines.near(600.0, 2.0) is None
    assert np.all(np.diff(lines.frequencies) > 0)
    assert excitation_lines(-2 * np.pi * 5.0, fmax=20).frequencies.max() <= 20
    assert list(lines.to_frame().columns) == ["frequency_hz", "label", "kind"]
    with pytest.raises(ParameterError, match="steps_per_rev"):
        excitation_lines(1.0, steps_per_rev=0)
    with pytest.raises(ParameterError, match="microsteps"):
        excitation_lines(1.0, microsteps=0)
    with pytest.raises(ParameterError, match="finite"):
        excitation_lines(float("nan"))


def test_excitation_lines_a_closed_form_at_other_step_counts():
    # a 0.9 deg motor (400 steps/rev) at 3 rev/s: full step 1200 Hz, electrical 300 Hz
    # (N_r = 100 teeth), 16 microsteps 19200 Hz; 1x .. 2x at 3 and 6 Hz
    lines = excitation_lines(2 * np.pi * 3.0, steps_per_rev=400, microsteps=16, n_orders=2,
                             n_step_harmonics=1)
    assert dict(zip(lines.labels, lines.frequencies, strict=True)) == pytest.approx(
        {"1x": 3.0, "2x": 6.0, "electrical": 300.0, "full-step": 1200.0,
         "microstep": 19200.0})
    assert isinstance(lines, sp.ExcitationLines)


def test_the_spectral_layer_knows_no_stepper():
    # no public function or class of vibelab.spectral takes steps per rev or microsteps
    for name in sp.__all__:
        obj = getattr(sp, name)
        if callable(obj):
            params = set(inspect.signature(obj).parameters)
            assert not params & {"steps_per_rev", "microsteps"}, name


def test_the_former_spectral_name_says_where_it_went():
    with pytest.raises(AttributeError,
                       match=r"vibelab\.spectral\.excitation_lines moved to "
                             r"vibelab\.modal\.excitation\.excitation_lines"):
        sp.excitation_lines  # noqa: B018
    with pytest.raises(AttributeError, match="has no attribute 'no_such_name'"):
        sp.no_such_name  # noqa: B018
    assert "excitation_lines" not in sp.__all__


def test_the_modal_modules_re_export_the_lines():
    assert estimate.excitation_lines is excitation_lines
    assert estimate.drive_lines is drive_lines is modes.drive_lines
